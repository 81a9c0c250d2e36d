"""
A foreign /cmd_vel publisher sending NaN: zero walking reference, the robot keeps standing.

Sim bridge + walking generator in one executor, lockstep, on a real rclpy graph.
"""

import math

from geometry_msgs.msg import Twist
from humanoid_vs_ros.lockstep.barrier import LOCKSTEP_QOS, wait_until
from humanoid_vs_ros.nodes.sim_bridge import SimBridgeNode
from humanoid_vs_ros.nodes.walking_generator import WalkingGeneratorNode
from humanoid_vs_ros.ros.graph_env import isolate_this_process
import numpy as np
import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
import rclpy.utilities
from rosgraph_msgs.msg import Clock

T_END = 2.0
START = (0.0, -0.3, 0.17)


@pytest.fixture
def graph():
    res = isolate_this_process()
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=res.domain_id)
    common = ['-p', 'scene:=poster', '-p', f'start_pose:=[{START[0]}, {START[1]}, {START[2]}]']
    bridge = SimBridgeNode(context=ctx, cli_args=[
        '--ros-args', *common, '-p', 'participants:=[walking_generator]',
        '-p', 'wait_for:=[nan_source]', '-p', f't_end:={T_END}', '-p', 'camera_rate:=0.0',
        '-p', 'depth_rate:=0.0', '-p', 'target_view:=none', '-p', 'goal_pose:=[1.0, 0.0, 0.0]'])
    wg = WalkingGeneratorNode(context=ctx, cli_args=['--ros-args', *common])
    foreign = rclpy.create_node('nan_source', context=ctx)
    pub = foreign.create_publisher(Twist, '/cmd_vel', 10)
    nan = float('nan')

    def on_clock(_msg) -> None:
        msg = Twist()
        msg.linear.x, msg.linear.y, msg.angular.z = nan, 0.05, nan
        pub.publish(msg)

    foreign.create_subscription(Clock, '/clock', on_clock, LOCKSTEP_QOS)
    ex = SingleThreadedExecutor(context=ctx)
    for n in (bridge, wg, foreign):
        ex.add_node(n)
    yield bridge, wg, ex
    for n in (bridge, wg, foreign):
        ex.remove_node(n)
        n.destroy_node()
    ex.shutdown()
    rclpy.utilities.try_shutdown(context=ctx)
    res.release()


def test_nan_twist_gives_zero_reference_and_the_robot_stands(graph):
    """Send NaN /cmd_vel every tick for 2 s: zero WPG reference, no step, no motion, no fall."""
    bridge, wg, ex = graph
    x0, y0, _ = bridge.sim.base_pose2d()
    z0 = bridge.sim.torso_pose()[2, 3]
    assert wait_until(ex, lambda: bridge.clock.finished, timeout=120.0)
    assert bridge.clock.time == pytest.approx(T_END)
    assert wg.ref.time is not None  # the NaN messages did arrive
    assert np.array_equal(wg.reference(bridge.clock.time), np.zeros(3))
    assert np.array_equal(wg.wpg.applied_reference, np.zeros(3))
    assert wg.wpg.landed_footsteps == ()
    x, y, _ = bridge.sim.base_pose2d()
    assert math.hypot(x - x0, y - y0) < 0.01
    assert abs(bridge.sim.torso_pose()[2, 3] - z0) < 0.02
    # the targets the generator sent were all finite (none rejected by the bridge)
    assert bridge.rejected == 0 and bridge.ticks == int(round(T_END / 0.01)) + 1
