"""
Clock master without a simulator: ``/clock`` ticks in lockstep or real time (hvs-clock).

Any node that owns the simulation clock follows the same contract, so the MuJoCo sim bridge can
replace this node in an experiment: it declares ``lockstep_mode``, ``tick_period``,
``participants``, ``wait_for``, ``ack_timeout``, ``start_timeout`` and ``t_end`` (the
orchestrator fills ``participants`` and ``wait_for``), owns a
:class:`~humanoid_vs_ros.ros.lockstep.LockstepClock` and starts ticking once every participant
and ``wait_for`` node subscribes to ``/clock`` (or after ``start_timeout``, logging the missing
ones). This node's ``on_tick`` does nothing else.
"""

from humanoid_vs_ros.ros.lockstep import LockstepClock, unmatched_publishers
from humanoid_vs_ros.ros.params import ParamSpec
from humanoid_vs_ros.ros.runner import run_node, setup_node_params
from rclpy.clock import Clock, ClockType
from rclpy.node import Node

#: Wall seconds waited after every awaited node is on /clock, before the first tick.
SETTLE_TIME = 0.5

SPECS = (
    ParamSpec('lockstep_mode', 'str', 'clock mode', choices=('lockstep', 'realtime')),
    ParamSpec('tick_period', 'float', 'simulation time between ticks', 's', low=0.0, high=1.0,
              low_open=True),
    ParamSpec('participants', 'str_list', 'node names whose ack is awaited each tick'),
    ParamSpec('wait_for', 'str_list', 'extra nodes awaited on /clock before the first tick'),
    ParamSpec('ack_timeout', 'float', 'wall time before a missing ack is skipped', 's',
              low=0.0, high=60.0, low_open=True),
    ParamSpec('start_timeout', 'float', 'longest wall wait for the participants', 's',
              low=0.0, high=600.0, low_open=True),
    ParamSpec('t_end', 'float', 'last tick time, 0 = until stopped', 's', low=0.0, high=1e6),
)


class ClockNode(Node):
    """Publish /clock; see module docstring."""

    def __init__(self, *, context=None, name: str = 'clock', cli_args=None,
                 on_tick=None, config_name: str = 'clock', specs=SPECS,
                 after_tick=None) -> None:
        """Declare parameters and create the clock; ticking starts when the graph is up."""
        super().__init__(name, context=context, cli_args=cli_args,
                         use_global_arguments=cli_args is None)
        self.p = p = setup_node_params(self, specs, config_name)
        self.clock = LockstepClock(
            self, p['tick_period'], on_tick or (lambda t: True),
            participants=[x for x in p['participants'] if x], mode=p['lockstep_mode'],
            ack_timeout=p['ack_timeout'], t_end=p['t_end'] or None, after_tick=after_tick)
        self._wait_for = [x for x in p['wait_for'] if x]
        self._steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._t_wait = self._steady.now().nanoseconds
        self._settled_at = None
        self._start_timer = self.create_timer(0.05, self._try_start, clock=self._steady)

    def _try_start(self) -> None:
        missing = self.clock.missing_peers(self._wait_for)
        now = self._steady.now().nanoseconds
        waited = (now - self._t_wait) * 1e-9
        if missing and waited < self.p['start_timeout']:
            return
        # Discovery is asynchronous: give the other endpoints (e.g. the recorder's) time to
        # match as well before the first tick.
        if self._settled_at is None:
            self._settled_at = now
        if (now - self._settled_at) * 1e-9 < SETTLE_TIME:
            return
        # and our own writers must have matched the awaited nodes' readers (lockstep module doc)
        unmatched = unmatched_publishers(self, self._wait_for) if not missing else []
        if unmatched and waited < self.p['start_timeout']:
            return
        if unmatched:
            self.get_logger().warning(f'starting with unmatched publishers {unmatched}')
        self._start_timer.cancel()
        if missing:
            self.get_logger().warning(f'starting without {missing} after {waited:.1f} s')
        self.get_logger().info(
            f'clock starts ({self.p["lockstep_mode"]}, {self.p["tick_period"]:g} s ticks, '
            f'participants {sorted(self.clock.participants)})')
        self.clock.start()

    def on_shutdown(self) -> None:
        """Stop ticking."""
        self._start_timer.cancel()
        self.clock.stop()


NODE = ClockNode


def main(argv=None) -> int:
    """Console script ``hvs-clock``."""
    return run_node(ClockNode, argv)


if __name__ == '__main__':
    raise SystemExit(main())
