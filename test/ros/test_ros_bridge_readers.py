"""
The sim bridge renders a camera and builds the scene only for a reader (real MuJoCo, rclpy).

The bridge runs alone for 0.5 s of 12 Hz head and depth frames. A reader node takes the head
camera (image and CameraInfo) and the depth CameraInfo, and in the second case the depth image
and ``/vs/scene`` as well. Counted independently of the bridge's own bookkeeping: the messages
the reader receives and the renderer calls (``RobotSim.render_*`` wrapped). Without a reader the
depth camera is never rendered while its CameraInfo still arrives with every frame, and no scene
is built; with one, every frame is rendered and published.
"""

from humanoid_vs_ros.lockstep.barrier import LOCKSTEP_QOS, wait_until
from humanoid_vs_ros.nodes import sim_bridge as sb
import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
import rclpy.utilities
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import CameraInfo, Image
from visualization_msgs.msg import MarkerArray

T_END = 0.5


@pytest.mark.parametrize('depth_reader', [False, True])
def test_unread_cameras_and_scene_are_not_rendered(domain, depth_reader):
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=domain)
    nodes, ex = [], None
    try:
        reader = rclpy.create_node('reader', context=ctx)
        nodes.append(reader)
        got = {k: [] for k in ('front', 'front_info', 'depth', 'depth_info', 'scene')}
        reader.create_subscription(Image, '/camera/front/image_raw', got['front'].append, 20)
        reader.create_subscription(CameraInfo, '/camera/front/camera_info',
                                   got['front_info'].append, 20)
        reader.create_subscription(CameraInfo, '/camera/depth/camera_info',
                                   got['depth_info'].append, 20)
        reader.create_subscription(Clock, '/clock', lambda _m: None, LOCKSTEP_QOS)  # wait_for
        if depth_reader:
            reader.create_subscription(Image, '/camera/depth/image_raw', got['depth'].append, 20)
            reader.create_subscription(MarkerArray, '/vs/scene', got['scene'].append, 20)
        bridge = sb.SimBridgeNode(context=ctx, cli_args=[
            '--ros-args', '-p', 'scene:=poster', '-p', 'wait_for:=[reader]',
            '-p', f't_end:={T_END}', '-p', 'camera_rate:=12.0', '-p', 'depth_rate:=12.0',
            '-p', 'target_view:=none', '-p', 'settle_time:=0.5'])
        nodes.append(bridge)
        renders = {'rgb': 0, 'depth': 0}
        for kind in renders:
            original = getattr(bridge.sim, f'render_{kind}')

            def counted(*args, _kind=kind, _fn=original, **kwargs):
                renders[_kind] += 1
                return _fn(*args, **kwargs)
            setattr(bridge.sim, f'render_{kind}', counted)
        ex = SingleThreadedExecutor(context=ctx)
        for n in nodes:
            ex.add_node(n)
        assert wait_until(ex, lambda: bridge.clock.finished, timeout=120.0)
        # every instant is a frame of both cameras: as many as the bridge has published
        frames = bridge.clock.ticks
        wait_until(ex, lambda: min(len(got['depth_info']), len(got['front']), len(
            got['depth']) if depth_reader else frames) >= frames, 5.0)
    finally:
        if ex is not None:
            ex.shutdown()
        for n in nodes:
            n.destroy_node()
        rclpy.utilities.try_shutdown(context=ctx)
    assert frames >= 5
    assert len(got['front']) == len(got['front_info']) == renders['rgb'] == frames
    assert len(got['depth_info']) == frames                # CameraInfo with every frame
    if depth_reader:
        assert len(got['depth']) == renders['depth'] == frames
        assert got['scene'] and all(m.markers for m in got['scene'])
    else:
        assert renders['depth'] == 0 and got['depth'] == []
