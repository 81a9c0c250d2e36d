"""
Scripted twist source (hvs-twist-source): open-loop commands and fault injection.

Publishes a constant robot twist (geometry_msgs/TwistStamped, base frame) on every ``/clock``
tick, to the arbiter's external input by default. From ``nan_from`` on it publishes NaN twists
(a malformed foreign publisher, issue 8) and from ``silent_from`` on nothing (a stalled source).
It is a lockstep participant like every other node.
"""

import math

from geometry_msgs.msg import TwistStamped
from humanoid_vs_ros.ros import conversions as cv
from humanoid_vs_ros.ros.params import ParamSpec
from humanoid_vs_ros.ros.runner import make_ticker, run_node, setup_node_params
from rclpy.node import Node

SPECS = (
    ParamSpec('topic', 'str', 'output topic'),
    ParamSpec('frame_id', 'str', 'frame of the twist'),
    ParamSpec('twist', 'float_list', '[v; w] in the base frame', 'm/s, rad/s', low=-5.0,
              high=5.0, length=6),
    ParamSpec('nan_from', 'float', 'NaN twists from this time, < 0 never', 's', low=-1.0,
              high=1e6),
    ParamSpec('silent_from', 'float', 'silence from this time, < 0 never', 's', low=-1.0,
              high=1e6),
    ParamSpec('period', 'float', 'minimum time between messages', 's', low=0.0, high=10.0),
)


class TwistSourceNode(Node):
    """See module docstring."""

    def __init__(self, *, context=None, name: str = 'twist_source', cli_args=None) -> None:
        """Declare parameters and start publishing on ticks."""
        super().__init__(name, context=context, cli_args=cli_args,
                         use_global_arguments=cli_args is None)
        self.p = p = setup_node_params(self, SPECS, 'twist_source')
        self._pub = self.create_publisher(TwistStamped, p['topic'], 10)
        self._announced = set()
        self.ticker = make_ticker(self, self.on_tick, p['period'], 'clock')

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
        msg = cv.numpy_to_twist_stamped(p['twist'], t, p['frame_id'])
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
