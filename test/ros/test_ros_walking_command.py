"""
The walking generator's command of a lockstep tick does not depend on the transport's timing.

A hand-driven graph (real rclpy): ``/clock`` published by the test, and a stand-in ``arbiter``
that publishes ``/cmd_vel`` and acknowledges ticks. The source's command of tick t_1 reaches the
walking generator before ``/clock`` t_1 does (what a loaded machine can do): tick by tick, with
``command_source: arbiter`` tick t_1 still uses the command the source sent before acknowledging
t_0; with no source it uses the latest command. With trajectory chunks the re-plan at t_0 waits
for the source's ack of t_0 and uses the command the source sent before it.
"""

from builtin_interfaces.msg import Time
from geometry_msgs.msg import Twist
from humanoid_vs_ros.config import dump_params_file
from humanoid_vs_ros.lockstep.barrier import ACK_TOPIC, CLOCK_TOPIC, LOCKSTEP_QOS, wait_until
from humanoid_vs_ros.nodes.walking_generator import WalkingGeneratorNode
from humanoid_vs_ros.ros import conversions as msgs
import numpy as np
import pytest
from rclpy.duration import Duration
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Header
from trajectory_msgs.msg import JointTrajectory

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
    dump_params_file(params, 'walking_generator',
                     {'command_source': source, 'scene': 'poster', 'trajectory_chunk': False})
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
        assert cmd_pub.wait_for_all_acked(Duration(seconds=10))     # as a participant does
        ack_pub.publish(Header(stamp=Time(sec=0, nanosec=0), frame_id='arbiter'))
        if source:
            assert wait_until(ex, lambda: wg.ticker.peer_acked('arbiter', 0.0), 10.0)
        cmd_pub.publish(_twist(B))                                   # t_1's, delivered early
        assert wait_until(ex, lambda: wg._cmd_seq == 2, 10.0)
        tick(10_000_000)
        np.testing.assert_array_equal(wg.ref.at(0.01), expected)
        if source:
            assert wg.ref.time == 0.0                                # dated by the source's tick
    finally:
        ex.remove_node(wg)
        wg.destroy_node()


def test_a_chunk_uses_the_command_its_source_acknowledged_at_the_replan_instant(graph, tmp_path):
    make, ex = graph
    params = tmp_path / 'wg.yaml'
    dump_params_file(params, 'walking_generator', {'command_source': 'arbiter', 'scene': 'poster'})
    wg = WalkingGeneratorNode(context=make('anchor2').context,
                              cli_args=['--ros-args', '--params-file', str(params)])
    ex.add_node(wg)
    arbiter = make('arbiter')
    clock_pub = make('master').create_publisher(Clock, CLOCK_TOPIC, LOCKSTEP_QOS)
    cmd_pub = arbiter.create_publisher(Twist, '/cmd_vel', 10)
    ack_pub = arbiter.create_publisher(Header, ACK_TOPIC, LOCKSTEP_QOS)
    arbiter.create_subscription(Clock, CLOCK_TOPIC, lambda m: None, LOCKSTEP_QOS)
    chunks = []
    make('bridge').create_subscription(JointTrajectory, '/joint_trajectory', chunks.append, 10)
    try:
        assert wait_until(ex, lambda: clock_pub.get_subscription_count() >= 2
                          and cmd_pub.get_subscription_count() >= 1
                          and ack_pub.get_subscription_count() >= 1, 20.0)
        clock_pub.publish(Clock(clock=Time(sec=0, nanosec=0)))
        cmd_pub.publish(_twist(B))
        cmd_pub.publish(_twist(A))                                   # the command of t_0
        assert cmd_pub.wait_for_all_acked(Duration(seconds=10))     # as a participant does
        # the re-plan waits for the source's ack of t_0 ...
        assert not wait_until(ex, lambda: len(chunks) > 0, 0.2)
        ack_pub.publish(Header(stamp=Time(sec=0, nanosec=0), frame_id='arbiter'))
        assert wait_until(ex, lambda: len(chunks) == 1, 10.0)
        np.testing.assert_array_equal(wg.ref.at(0.0), A)
        assert wg.ref.time == 0.0
        # one point per control tick up to the next re-plan, stamped 0, 0.01, ... 0.09 s
        names, times, q = msgs.joint_trajectory_to_numpy(chunks[0])
        assert times == [10_000_000 * i for i in range(10)] and q.shape == (10, len(names))
        assert wg.wpg.tick == 10
    finally:
        ex.remove_node(wg)
        wg.destroy_node()
