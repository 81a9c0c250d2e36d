"""Obstacle detector node on the real rclpy graph: closed-form depth of a tube, fixed camera."""

import math

import cv2
from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import PointStamped, PoseStamped
from humanoid_vs_ros.lockstep.barrier import LockstepClock, wait_until
from humanoid_vs_ros.nodes import obstacle_detector as od
from humanoid_vs_ros.robot.profiles import load_profile
from humanoid_vs_ros.ros import conversions as msgs
from humanoid_vs_ros.ros import interfaces
from humanoid_vs_ros.sim.texture import dot_pattern
from humanoid_vs_ros.testing import synthetic as sy
from humanoid_vs_ros.vision.obstacle_memory import MemoryParams
from nav_msgs.msg import Odometry
import numpy as np
import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
import rclpy.utilities
from scipy.spatial.transform import Rotation
from sensor_msgs.msg import CameraInfo, Image

NAO = load_profile('nao')

PERIOD = 0.05
SIZE = (320, 240)
K = sy.camera_matrix(SIZE[0], SIZE[1], NAO.camera('depth').hfov)
PITCH = math.radians(20.0)
T_BASE_CAM = sy.depth_camera_pose(height=0.52, pitch_down=PITCH, x=0.05)
DEPTH_PARAMS = ['depth_camera_position_base:=[0.05, 0.0, 0.52]',
                f'depth_camera_pitch:={PITCH!r}']
WALL = sy.Wall((-1.0, 0.0), -3.0)  # target wall 3 m ahead of the start pose
RNG = np.random.default_rng(4)


class Rig:
    """Detector under test + a foreign sensor node + a lockstep clock master."""

    def __init__(self, domain, overrides, frames, image_topic, info_topic, info, odom=None,
                 pose=None, base_poses=None):
        """
        Publish ``frames`` (Image messages) one every second tick.

        ``odom``: base poses (x, y, yaw) per frame on /odom; ``pose``: (topic, PoseStamped)
        published every tick; ``base_poses``: per frame (x, y, yaw) or None, published on
        /vs/base_pose a tick before the frame with the frame's stamp.
        """
        self.ctx = rclpy.Context()
        rclpy.init(context=self.ctx, domain_id=domain)
        self.ex = SingleThreadedExecutor(context=self.ctx)
        args = ['--ros-args'] + sum((['-p', o] for o in overrides), [])
        self.node = od.ObstacleDetectorNode(context=self.ctx, cli_args=args)
        self.io = rclpy.create_node('sensors', context=self.ctx)
        self.master = rclpy.create_node('master', context=self.ctx)
        for n in (self.node, self.io, self.master):
            self.ex.add_node(n)
        self.pubs = [self.io.create_publisher(Image, image_topic, 10),
                     self.io.create_publisher(CameraInfo, info_topic, 10)]
        if odom is not None:
            self.pubs.append(self.io.create_publisher(Odometry, '/odom', 10))
        if pose is not None:
            pub_pose = self.io.create_publisher(PoseStamped, pose[0], 10)
            self.pubs.append(pub_pose)
        if base_poses is not None:
            pub_base = self.io.create_publisher(PoseStamped, interfaces.BASE_POSE, 10)
            self.pubs.append(pub_base)
        self.O, self.S = [], []
        self.io.create_subscription(PointStamped, '/obstacle', self.O.append, 100)
        self.io.create_subscription(DiagnosticStatus, '/obstacle/status', self.S.append, 100)
        self.frames = frames
        self.stamps = []

        def script(t):
            k = round(t / PERIOD)
            f = k // 2
            self.pubs[1].publish(info)
            if pose is not None:
                pub_pose.publish(pose[1])
            if base_poses is not None and k % 2 == 0 and f < len(base_poses) and base_poses[f]:
                x, y, yaw = base_poses[f]
                pub_base.publish(msgs.numpy_to_pose_stamped(sy.rot_z(yaw), [x, y, 0.0],
                                                            t + PERIOD, 'target_base'))
            if odom is not None and f < len(odom):
                x, y, yaw = odom[f]
                self.pubs[2].publish(msgs.numpy_to_odometry(sy.rot_z(yaw), [x, y, 0.0],
                                                            np.zeros(6), t, 'odom'))
            if k % 2 == 1 and f < len(frames):
                frames[f].header.stamp = msgs.time_from_sec(t)
                self.stamps.append(round(t, 6))
                self.pubs[0].publish(frames[f])
            return True

        self.clock = LockstepClock(self.master, PERIOD, script,
                                   participants=['obstacle_detector'], ack_timeout=10.0,
                                   t_end=PERIOD * 2 * len(frames))

    def run(self):
        for pub in self.pubs + [self.clock._pub]:
            assert wait_until(self.ex, lambda: pub.get_subscription_count() > 0, 20.0)
        self.clock.start()
        assert wait_until(self.ex, lambda: self.clock.finished, 120.0)
        wait_until(self.ex, lambda: len(self.S) >= len(self.frames), 2.0)
        assert len(self.S) == len(self.frames)
        obstacles = {}
        for m in self.O:
            p, t, frame = msgs.point_stamped_to_numpy(m)
            assert frame == 'base_link'
            obstacles[self.stamps.index(round(t, 6))] = p
        return obstacles

    def close(self):
        self.ex.shutdown()
        for n in (self.node, self.io, self.master):
            n.destroy_node()
        rclpy.utilities.try_shutdown(context=self.ctx)


def _bearing(xy_base, radius):
    """Return (|bearing|, angular radius) (rad) of a tube seen from the depth camera centre."""
    dx, dy = xy_base[0] - T_BASE_CAM[0, 3], xy_base[1] - T_BASE_CAM[1, 3]
    return abs(math.atan2(dy, dx)), math.asin(radius / math.hypot(dx, dy))


def _outside_fov(xy_base, radius):
    """Return True when the tube is clearly (10 deg margin) outside the horizontal FOV."""
    b, r = _bearing(xy_base, radius)
    return b - r > NAO.camera('depth').hfov / 2 + math.radians(10.0)


def _inside_fov(xy_base, radius):
    """Return True when the tube is clearly (5 deg margin) inside the horizontal FOV."""
    b, r = _bearing(xy_base, radius)
    return b + r < NAO.camera('depth').hfov / 2 - math.radians(5.0)


def _values(status):
    return {kv.key: kv.value for kv in status.values}


def _depth_msg(cylinders, encoding='32FC1', size=SIZE, K_=K):
    D = sy.render_depth(K_, size, T_BASE_CAM, cylinders, [WALL])
    D = D + RNG.normal(0.0, 0.005, D.shape).astype(np.float32)   # 5 mm sensor noise
    if encoding == '16UC1':
        D = np.where(np.isfinite(D), np.round(D * 1000.0), 0).astype(np.uint16)
    return msgs.numpy_to_image(D, encoding, 0.0, 'depth')


INFO = msgs.camera_info_from_k(K, SIZE[0], SIZE[1], 0.0, 'depth')


def test_depth_obstacle_only_while_visible_and_bad_input(domain):
    tube = sy.Cylinder(1.5, 0.1, 0.1, 0.6)
    aside = sy.Cylinder(1.2, 1.6, 0.1, 0.6)    # 53 deg to the left: outside the 58 deg FOV
    assert _outside_fov((aside.x, aside.y), aside.radius)
    nan = msgs.numpy_to_image(np.full(SIZE[::-1], np.nan, np.float32), '32FC1', 0.0, 'depth')
    rgb = msgs.numpy_to_image(np.zeros((SIZE[1], SIZE[0], 3), np.uint8), 'rgb8', 0.0, 'depth')
    small = _depth_msg([tube], size=(160, 120),
                       K_=sy.camera_matrix(160, 120, NAO.camera('depth').hfov))
    frames = [_depth_msg([tube]), _depth_msg([tube], '16UC1'), _depth_msg([aside]), rgb, nan,
              small, _depth_msg([tube])]
    rig = Rig(domain, DEPTH_PARAMS, frames, '/camera/depth/image_raw',
              '/camera/depth/camera_info', INFO)
    try:
        obstacles = rig.run()
        assert sorted(obstacles) == [0, 1, 6]
        for j in (0, 1, 6):
            assert np.linalg.norm(obstacles[j][:2] - [tube.x, tube.y]) < 0.03, obstacles[j]
            assert _values(rig.S[j])['state'] == 'visible'
        v = _values(rig.S[2])
        assert v['state'] == 'not visible' and rig.S[2].level == DiagnosticStatus.OK
        for j, word in ((3, "encoding 'rgb8'"), (4, 'valid returns'), (5, 'CameraInfo size')):
            v = _values(rig.S[j])
            assert rig.S[j].level == DiagnosticStatus.ERROR and v['state'] == 'bad input'
            assert word in v['reason'], v['reason']
    finally:
        rig.close()


def test_depth_camera_pose_from_topic_overrides_the_parameters(domain):
    tube = sy.Cylinder(1.2, -0.2, 0.08, 0.5)
    pose = msgs.numpy_to_pose_stamped(T_BASE_CAM[:3, :3], T_BASE_CAM[:3, 3], 0.0, 'base_link')
    wrong = ['depth_camera_position_base:=[0.0, 0.0, 0.3]', 'depth_camera_pitch:=0.0',
             'depth_camera_pose_topic:=/camera/depth/pose']
    rig = Rig(domain, wrong, [_depth_msg([tube])] * 2, '/camera/depth/image_raw',
              '/camera/depth/camera_info', INFO, pose=('/camera/depth/pose', pose))
    try:
        obstacles = rig.run()
        assert sorted(obstacles) == [0, 1]
        for j in (0, 1):
            assert np.linalg.norm(obstacles[j][:2] - [tube.x, tube.y]) < 0.03, obstacles[j]
    finally:
        rig.close()


def _base_of(p_world, pose):
    x, y, yaw = pose
    return sy.rot_z(-yaw)[:2, :2] @ (np.asarray(p_world) - [x, y])


def test_memory_keeps_the_tube_out_of_view_while_odometry_moves(domain):
    tube_world = np.array([1.5, 0.1])
    poses = [(0.0, 0.0, 0.0), (0.05, 0.0, 0.05), (0.1, 0.0, 0.2), (0.15, 0.02, 0.9),
             (0.2, 0.05, 1.0), (0.25, 0.08, 1.1)]
    truth = [_base_of(tube_world, p) for p in poses]
    frames = [_depth_msg([sy.Cylinder(b[0], b[1], 0.1, 0.6)]) for b in truth]
    seen = [_inside_fov(b, 0.1) for b in truth]
    assert seen == [True] * 3 + [False] * 3
    assert all(_outside_fov(b, 0.1) for b in truth[3:])
    rig = Rig(domain, DEPTH_PARAMS + ['memory:=true', f'image_period:={2 * PERIOD}'], frames,
              '/camera/depth/image_raw',
              '/camera/depth/camera_info', INFO, odom=poses)
    bound = MemoryParams()   # no base pose: the odometry bound a + k * path since the sighting
    try:
        obstacles = rig.run()
        assert sorted(obstacles) == list(range(6))
        for j in range(6):
            v = _values(rig.S[j])
            assert v['state'] == ('visible' if seen[j] else 'remembered')
            path = sum(math.dist(poses[i][:2], poses[i + 1][:2]) for i in range(2, j))
            b = 0.0 if seen[j] else bound.odometry_bound_m + bound.odometry_bound_per_m * path
            assert float(v['bound_m']) == pytest.approx(b, abs=1e-4)
            r = np.linalg.norm(truth[j])
            expected = truth[j] * (r - b) / r      # moved toward the base by the bound
            assert np.linalg.norm(obstacles[j][:2] - expected) < 0.03, (j, obstacles[j])
    finally:
        rig.close()


def test_memory_anchored_on_the_base_pose_ignores_a_biased_odometry(domain):
    """
    The drift-free base pose of each frame (/vs/base_pose) anchors the remembered tube.

    The odometry claims twice the motion and a drifting heading: carried by it alone the tube
    would be > 10 cm off (independent SE(2) check); anchored it is the truth moved toward the
    base by anchor_bound_m. The base poses are in a target frame unrelated to the odometry's.
    """
    tube_world = np.array([1.5, 0.1])
    poses = [(0.0, 0.0, 0.0), (0.05, 0.0, 0.05), (0.1, 0.0, 0.2), (0.15, 0.02, 0.9),
             (0.2, 0.05, 1.0), (0.25, 0.08, 1.1)]
    odom = [(2.0 * x, 2.0 * y, yaw + 1.5 * x) for x, y, yaw in poses]

    def se2(x, y, yaw):
        return np.array([[math.cos(yaw), -math.sin(yaw), x], [math.sin(yaw), math.cos(yaw), y],
                         [0.0, 0.0, 1.0]])

    T_target_world = se2(-1.5, 0.2, -0.3)
    base_poses = []
    for pose in poses:
        T = T_target_world @ se2(*pose)
        base_poses.append((T[0, 2], T[1, 2], math.atan2(T[1, 0], T[0, 0])))
    truth = [_base_of(tube_world, p) for p in poses]
    by_odometry = [_base_of(tube_world, poses[2]) for _ in poses]
    for j in range(3, 6):   # the tube as the biased odometry alone would carry it from frame 2
        world = np.asarray(odom[2][:2]) + sy.rot_z(odom[2][2])[:2, :2] @ truth[2]
        by_odometry[j] = _base_of(world, odom[j])
        assert np.linalg.norm(by_odometry[j] - truth[j]) > 0.1
    frames = [_depth_msg([sy.Cylinder(b[0], b[1], 0.1, 0.6)]) for b in truth]
    rig = Rig(domain, DEPTH_PARAMS + ['memory:=true', f'image_period:={2 * PERIOD}'], frames,
              '/camera/depth/image_raw', '/camera/depth/camera_info', INFO, odom=odom,
              base_poses=base_poses)
    anchor = MemoryParams().anchor_bound_m
    try:
        obstacles = rig.run()
        assert sorted(obstacles) == list(range(6))
        for j in range(3, 6):
            v = _values(rig.S[j])
            assert v['state'] == 'remembered' and 'anchored' in v['reason'], v
            assert float(v['bound_m']) == pytest.approx(anchor, abs=1e-4)
            r = np.linalg.norm(truth[j])
            expected = truth[j] * (r - anchor) / r
            assert np.linalg.norm(obstacles[j][:2] - expected) < 0.03, (j, obstacles[j])
    finally:
        rig.close()


FIX_K = sy.camera_matrix(640, 480, np.deg2rad(60.0))
FIX_T = sy.look_at([-0.5, 0.0, 2.6], [1.0, 0.0, 0.0], up=(1.0, 0.0, 0.0))
FIX_INFO = msgs.camera_info_from_k(FIX_K, 640, 480, 0.0, 'fixed')
PATTERN = dot_pattern()
MPT = 0.25 / PATTERN.shape[1]
HEIGHT = 0.57
DISC = np.zeros((101, 101, 3), np.uint8)
DISC[:] = (200, 30, 30)
DISC_MASK = cv2.circle(np.zeros((101, 101), np.uint8), (50, 50), 50, 255, -1)
OBSTACLE_WORLD = (1.0, 0.5)


def _fixed(pose):
    layers = [(DISC, DISC_MASK, OBSTACLE_WORLD, 0.0, 0.0, 0.1 / 101)]
    if pose is not None:
        layers.append((PATTERN, None, pose[:2], pose[2], HEIGHT, MPT))
    return msgs.numpy_to_image(sy.render_floor_scene(FIX_K, FIX_T, layers), 'rgb8', 0.0, 'fixed')


@pytest.mark.parametrize('poses, hint', [
    ([(0.4, -0.2, 0.3), (0.45, -0.18, 0.4), None, (0.5, 0.0, 1.2)], 0.5),
    # facing the other way: the hint picks the other of the two grid orderings
    ([(0.6, 0.1, 2.8), (0.62, 0.1, 2.9), None, (0.6, 0.0, -2.9)], 3.0),
])
def test_eye_to_hand_obstacle_in_the_robot_frame(domain, poses, hint):
    rpy = Rotation.from_matrix(FIX_T[:3, :3]).as_euler('xyz')
    overrides = ['configuration:=eye_to_hand',
                 f'fixed_camera_position_world:={FIX_T[:3, 3].tolist()}',
                 f'fixed_camera_rpy_world:={rpy.tolist()}',
                 f'pattern_position_base:=[0.0, 0.0, {HEIGHT}]', f'robot_yaw_hint_world:={hint}']
    rig = Rig(domain, overrides, [_fixed(p) for p in poses], '/fixed_camera/image_raw',
              '/fixed_camera/camera_info', FIX_INFO)
    try:
        obstacles = rig.run()
        assert sorted(obstacles) == [0, 1, 3]
        for j in (0, 1, 3):
            err = np.linalg.norm(obstacles[j][:2] - _base_of(OBSTACLE_WORLD, poses[j]))
            assert err < 0.03, (j, err)
        v = _values(rig.S[2])
        assert v['state'] == 'not visible' and 'pattern' in v['reason']
        assert rig.S[2].level == DiagnosticStatus.WARN
    finally:
        rig.close()
