"""
Clock master without a simulator (hvs-clock): ``/clock`` ticks in lockstep or real time.

It follows the clock master's contract of :mod:`humanoid_vs_ros.lockstep.clock_master`, so the
MuJoCo sim bridge can replace this node in an experiment; its ticks do nothing else.
"""

from humanoid_vs_ros.lockstep.clock_master import CLOCK_SPECS, ClockMaster
from humanoid_vs_ros.ros.params import setup_node_params
from humanoid_vs_ros.ros.runner import run_node
from rclpy.node import Node

SPECS = CLOCK_SPECS


class ClockNode(Node):
    """Publish /clock; see module docstring."""

    def __init__(self, *, context=None, name: str = 'clock', cli_args=None) -> None:
        """Declare parameters and create the clock; ticking starts when the graph is up."""
        super().__init__(name, context=context, cli_args=cli_args,
                         use_global_arguments=cli_args is None)
        self.p = setup_node_params(self, SPECS, use_sim_time=False)
        self.master = ClockMaster(self, self.p)
        self.clock = self.master.clock

    def on_shutdown(self) -> None:
        """Stop ticking."""
        self.master.stop()


NODE = ClockNode


def main(argv=None) -> int:
    """Console script ``hvs-clock``."""
    return run_node(ClockNode, argv)


if __name__ == '__main__':
    raise SystemExit(main())
