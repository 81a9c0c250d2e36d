"""
Scripted twist source (hvs-twist-source): open-loop commands and fault injection.

Publishes a constant robot twist (geometry_msgs/TwistStamped, base frame) on every ``/clock``
tick, to the arbiter's external input by default. From ``nan_from`` on it publishes NaN twists
(a malformed foreign publisher) and from ``silent_from`` on nothing (a stalled source).
It is a lockstep participant like every other node.
"""

import math

from geometry_msgs.msg import TwistStamped
from humanoid_vs_ros.config import ParamSpec
from humanoid_vs_ros.lockstep.ticker import make_ticker
from humanoid_vs_ros.ros import conversions as msgs
from humanoid_vs_ros.ros.params import setup_node_params
from humanoid_vs_ros.ros.runner import run_node
from rclpy.node import Node

SPECS = (
    ParamSpec('topic', 'str', 'output topic (geometry_msgs/TwistStamped)',
              default='/arbiter/twist_in'),
    ParamSpec('frame_id', 'str', 'frame of the twist', default='base_link'),
    ParamSpec('twist', 'float_list', '[v_x, v_y, v_z, w_x, w_y, w_z] in the base frame',
              'm/s, rad/s', low=-5.0, high=5.0, length=6,
              default=[0.05, 0.0, 0.0, 0.0, 0.0, 0.0]),
    ParamSpec('nan_from', 'float', 'publish NaN twists from this sim time on, < 0 never', 's',
              low=-1.0, high=1e6, default=-1.0),
    ParamSpec('silent_from', 'float', 'publish nothing from this sim time on, < 0 never', 's',
              low=-1.0, high=1e6, default=-1.0),
    ParamSpec('period', 'float', 'minimum time between messages, 0 = every tick', 's', low=0.0,
              high=10.0, default=0.0),
)


class TwistSourceNode(Node):
    """See module docstring."""

    def __init__(self, *, context=None, name: str = 'twist_source', cli_args=None) -> None:
        """Declare parameters and start publishing on ticks."""
        super().__init__(name, context=context, cli_args=cli_args,
                         use_global_arguments=cli_args is None)
        self.p = p = setup_node_params(self, SPECS)
        self._pub = self.create_publisher(TwistStamped, p['topic'], 10)
        self._announced = set()
        self.ticker = make_ticker(self, self.on_tick, 'clock', p['period'], deliver=[self._pub])

    def _announce(self, what: str, t: float) -> None:
        if what not in self._announced:
            self._announced.add(what)
            self.get_logger().warning(f'fault injection: {what} from t={t:.3f} s')

    def on_tick(self, t: float) -> None:
        """Publish this tick's twist (or a NaN one, or nothing)."""
        p = self.p
        if 0.0 <= p['silent_from'] <= t:
            self._announce('silence', t)
            return
        msg = msgs.numpy_to_twist_stamped(p['twist'], t, p['frame_id'])
        if 0.0 <= p['nan_from'] <= t:
            self._announce('NaN twist', t)
            msg.twist.linear.x = math.nan
        self._pub.publish(msg)


NODE = TwistSourceNode


def main(argv=None) -> int:
    """Console script ``hvs-twist-source``."""
    return run_node(TwistSourceNode, argv)


if __name__ == '__main__':
    raise SystemExit(main())
