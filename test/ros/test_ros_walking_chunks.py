"""
A walk sent as trajectory chunks reproduces the walk sent tick by tick (100 Hz).

Sim bridge (real MuJoCo) + walking generator (real ProxSuite WPG and IK) in one executor,
lockstep, on a real rclpy graph, twice with the same constant /cmd_vel: once with
``trajectory_chunk`` (the generator runs at its 10 Hz re-plan instants only and sends the
targets up to the next re-plan as one JointTrajectory; the bridge integrates every tick of the
chunk with the sample stamped at it), once tick by tick (``/joint_targets`` every 10 ms). The
WPG uses the reference only at its re-plans and the bridge applies the sample of each tick
either way, so the two ground-truth torso paths must agree; the stated tolerance is 1 mm on the
torso position at every tick of a 2 s walk (measured: identical).
"""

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
TOLERANCE_M = 1e-3


def _walk(chunk: bool) -> tuple[np.ndarray, int]:
    """Run the graph; return the torso positions (N, 3) of every tick and the bridge's instants."""
    res = isolate_this_process()
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=res.domain_id)
    common = ['-p', 'scene:=poster', '-p', f'start_pose:=[{START[0]}, {START[1]}, {START[2]}]']
    table = (['-p', "lockstep_schedule:=['@tick=0.01', 'walking_generator=10']"]
             if chunk else [])
    nodes = []
    ex = None
    try:
        bridge = SimBridgeNode(context=ctx, cli_args=[
            '--ros-args', *common, *table, '-p', 'participants:=[walking_generator]',
            '-p', 'wait_for:=[twist_source]', '-p', f't_end:={T_END}', '-p', 'camera_rate:=0.0',
            '-p', 'depth_rate:=0.0', '-p', 'target_view:=none',
            '-p', 'goal_pose:=[1.0, 0.0, 0.0]'])
        nodes.append(bridge)
        wg = WalkingGeneratorNode(context=ctx, cli_args=[
            '--ros-args', *common, *table, '-p', f'trajectory_chunk:={str(chunk).lower()}',
            '-p', "command_source:=''", '-p', 'use_sim_time:=true'])
        nodes.append(wg)
        source = rclpy.create_node('twist_source', context=ctx)
        nodes.append(source)
        pub = source.create_publisher(Twist, '/cmd_vel', 10)
        cmd = Twist()
        cmd.linear.x, cmd.linear.y, cmd.angular.z = 0.08, 0.02, 0.1
        # the same command all along, from before the first tick (wall timer): never stale
        source.create_timer(0.02, lambda: pub.publish(cmd))
        source.create_subscription(Clock, '/clock', lambda _m: pub.publish(cmd), LOCKSTEP_QOS)
        ex = SingleThreadedExecutor(context=ctx)
        for n in nodes:
            ex.add_node(n)
        torso = []
        original = bridge.sim.step

        def step(*args, **kwargs):
            # the torso position after every integrated tick
            out = original(*args, **kwargs)
            torso.append(bridge.sim.torso_pose()[:3, 3].copy())
            return out

        bridge.sim.step = step
        assert wait_until(ex, lambda: bridge.clock.finished, timeout=300.0)
        instants = bridge.clock.ticks
        assert bridge.rejected == 0
        return np.array(torso), instants
    finally:
        if ex is not None:
            ex.shutdown()
        for n in nodes:
            n.destroy_node()
        rclpy.utilities.try_shutdown(context=ctx)
        res.release()


@pytest.fixture(scope='module')
def walks():
    return _walk(chunk=True), _walk(chunk=False)


def test_chunked_walk_reproduces_the_tick_by_tick_walk(walks):
    (chunked, n_chunked), (per_tick, n_per_tick) = walks
    ticks = int(round(T_END / 0.01))
    assert len(chunked) == len(per_tick) == ticks
    # the robot walked (else the comparison would be trivially 0 = 0)
    assert np.linalg.norm(per_tick[-1, :2] - per_tick[0, :2]) > 0.05
    assert np.max(np.linalg.norm(chunked - per_tick, axis=1)) <= TOLERANCE_M
    # the chunked graph synchronised only at the 10 Hz re-plans, the other at every tick
    assert n_chunked == int(round(T_END * 10)) + 1
    assert n_per_tick == ticks + 1
