"""
The walking generator's command of a lockstep tick does not depend on the transport's timing.

A hand-driven graph (real rclpy): ``/clock`` published by the test, and a stand-in ``arbiter``
that publishes ``/cmd_vel`` and acknowledges ticks. The source's command of tick t_1 reaches the
walking generator before ``/clock`` t_1 does (what a loaded machine can do): with
``command_source: arbiter`` tick t_1 still uses the command the source sent before acknowledging
t_0; with no source it uses the latest command.
"""

from builtin_interfaces.msg import Time
from geometry_msgs.msg import Twist
from humanoid_vs_ros.config import dump_params_file
from humanoid_vs_ros.nodes.walking_generator import WalkingGeneratorNode
from humanoid_vs_ros.ros.lockstep import ACK_TOPIC, CLOCK_TOPIC, LOCKSTEP_QOS, wait_until
import numpy as np
import pytest
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Header

A = (0.05, 0.0, 0.0)
B = (0.08, 0.01, 0.0)


def _twist(v):
    msg = Twist()
    msg.linear.x, msg.linear.y, msg.angular.z = v
    return msg


@pytest.mark.parametrize('source, expected', [('arbiter', A), ('', B)])
def test_a_tick_uses_the_command_its_source_sent_before_acknowledging_the_previous_tick(
        graph, tmp_path, source, expected):
    make, ex = graph
    params = tmp_path / 'wg.yaml'
    dump_params_file(params, 'walking_generator', {'command_source': source, 'scene': 'poster'})
    wg = WalkingGeneratorNode(context=make('anchor').context,
                              cli_args=['--ros-args', '--params-file', str(params)])
    ex.add_node(wg)
    arbiter = make('arbiter')
    clock_pub = make('master').create_publisher(Clock, CLOCK_TOPIC, LOCKSTEP_QOS)
    cmd_pub = arbiter.create_publisher(Twist, '/cmd_vel', 10)
    ack_pub = arbiter.create_publisher(Header, ACK_TOPIC, LOCKSTEP_QOS)
    arbiter.create_subscription(Clock, CLOCK_TOPIC, lambda m: None, LOCKSTEP_QOS)  # on /clock
    try:
        assert wait_until(ex, lambda: clock_pub.get_subscription_count() >= 2
                          and cmd_pub.get_subscription_count() >= 1
                          and (not source or ack_pub.get_subscription_count() >= 1), 20.0)

        def tick(t_ns):
            clock_pub.publish(Clock(clock=Time(sec=0, nanosec=t_ns)))
            assert wait_until(ex, lambda: wg.ticker.last_tick is not None
                              and round(wg.ticker.last_tick * 1e9) == t_ns, 10.0)

        tick(0)
        cmd_pub.publish(_twist(A))                                   # the command of t_0
        ack_pub.publish(Header(stamp=Time(sec=0, nanosec=0), frame_id='arbiter'))
        cmd_pub.publish(_twist(B))                                   # t_1's, delivered early
        assert wait_until(ex, lambda: wg._cmd_seq == 2, 10.0)
        tick(10_000_000)
        np.testing.assert_array_equal(wg.ref.at(0.01), expected)
        if source:
            assert wg.ref.time == 0.0                                # dated by the source's tick
    finally:
        ex.remove_node(wg)
        wg.destroy_node()
