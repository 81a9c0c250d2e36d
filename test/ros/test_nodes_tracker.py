"""Tracker node on the real rclpy graph: synthetic views at known poses, eq. (10) ground truth."""

import cv2
from diagnostic_msgs.msg import DiagnosticStatus
from humanoid_vs_ros.config import find_config
from humanoid_vs_ros.errors import InvalidParameterError
from humanoid_vs_ros.lockstep.barrier import LockstepClock, wait_until
from humanoid_vs_ros.nodes import tracker as tn
from humanoid_vs_ros.ros import conversions as msgs
from humanoid_vs_ros.ros import interfaces
from humanoid_vs_ros.sim.texture import dot_pattern, poster
from humanoid_vs_ros.testing import synthetic as sy
from humanoid_vs_ros.vision import features as ft
from humanoid_vs_ros.vision.eye_to_hand import pattern_layout
import numpy as np
import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
import rclpy.utilities
from sensor_msgs.msg import CameraInfo, Image
from std_msgs.msg import Float64MultiArray
import yaml

PERIOD = 0.05
K = sy.camera_matrix()
POSTER = sy.Poster(poster(), 1.2)
TARGET = sy.camera_pose(0.0, 0.0, 1.55, np.deg2rad(10.0))  # the paper: 1.55 m, 10 degrees


class Rig:
    """Tracker under test + a foreign node (camera, bridge) + a lockstep clock master."""

    def __init__(self, domain, overrides, frames, info_topic, image_topic, target=None):
        """``frames``: list of Image messages, published one every second tick."""
        self.ctx = rclpy.Context()
        rclpy.init(context=self.ctx, domain_id=domain)
        self.ex = SingleThreadedExecutor(context=self.ctx)
        args = ['--ros-args'] + sum((['-p', o] for o in overrides), [])
        self.node = tn.TrackerNode(context=self.ctx, cli_args=args)
        self.io = rclpy.create_node('camera', context=self.ctx)
        self.master = rclpy.create_node('master', context=self.ctx)
        for n in (self.node, self.io, self.master):
            self.ex.add_node(n)
        self.pub_img = self.io.create_publisher(Image, image_topic, 10)
        self.pub_info = self.io.create_publisher(CameraInfo, info_topic, 10)
        self.pub_target = self.io.create_publisher(Image, '/vs/target_image',
                                                   interfaces.TARGET_QOS)
        if target is not None:
            self.pub_target.publish(msgs.numpy_to_image(target, 'rgb8', 0.0, 'camera'))
        self.H, self.C, self.S = [], [], []
        self.io.create_subscription(Float64MultiArray, '/vs/homography', self.H.append, 100)
        self.io.create_subscription(Float64MultiArray, '/vs/correspondences', self.C.append, 100)
        self.io.create_subscription(DiagnosticStatus, '/vs/tracker_status', self.S.append, 100)
        self.frames = frames
        self.info = None

        def script(t):
            k = round(t / PERIOD)
            if self.info is not None:
                self.pub_info.publish(self.info)
            if k % 2 == 1 and k // 2 < len(self.frames):
                msg = self.frames[k // 2]
                msg.header.stamp = msgs.time_from_sec(t)
                self.pub_img.publish(msg)
            return True

        self.clock = LockstepClock(self.master, PERIOD, script, participants=['tracker'],
                                   ack_timeout=10.0, t_end=PERIOD * 2 * len(frames))

    def run(self):
        for pub in (self.pub_img, self.pub_info, self.clock._pub):
            assert wait_until(self.ex, lambda: pub.get_subscription_count() > 0, 20.0)
        self.clock.start()
        assert wait_until(self.ex, lambda: self.clock.finished, 120.0)
        wait_until(self.ex, lambda: len(self.S) >= len(self.frames), 2.0)
        assert len(self.S) == len(self.H) == len(self.C) == len(self.frames)

    def close(self):
        self.ex.shutdown()
        for n in (self.node, self.io, self.master):
            n.destroy_node()
        rclpy.utilities.try_shutdown(context=self.ctx)


def _values(status):
    return {kv.key: kv.value for kv in status.values}


def _poster_corners_in_target():
    """Poster corners (4, 2) in target-image pixels (where the homography holds)."""
    A = sy.texture_to_image(POSTER, K, TARGET)
    h, w = POSTER.texture.shape[:2]
    return ft.transfer(A, np.array([[0, 0], [w - 1, 0], [w - 1, h - 1], [0, h - 1]], float))


def _transfer_error(G, pose):
    """Max |G p - G_gt p| (px) over the poster corners; G_gt = K (R + t n*^T / d*) K^-1."""
    R, t, n, d = sy.ground_truth_motion(TARGET, pose)
    G_gt = K @ (R + np.outer(t, n) / d) @ np.linalg.inv(K)   # eq. (10), written out here
    c = _poster_corners_in_target()
    return float(np.max(np.linalg.norm(ft.transfer(G, c) - ft.transfer(G_gt, c), axis=1)))


def _image(pose, encoding='rgb8'):
    img = sy.render(POSTER, K, pose)
    if encoding == 'bgr8':
        img = np.ascontiguousarray(img[..., ::-1])
    elif encoding == 'mono8':
        img = cv2.cvtColor(img, cv2.COLOR_RGB2GRAY)
    return msgs.numpy_to_image(img, encoding, 0.0, 'camera')


def test_eye_in_hand_homography_correspondences_and_bad_input(domain):
    poses = [sy.camera_pose(0.12 - 0.01 * k, -0.02 + 0.004 * k, 1.9 - 0.02 * k,
                            np.deg2rad(4.0 + k)) for k in range(4)]
    good = [_image(poses[0]), _image(poses[1], 'bgr8'), _image(poses[2], 'mono8'),
            _image(poses[3])]
    black = msgs.numpy_to_image(np.zeros((480, 640, 3), np.uint8), 'rgb8', 0.0, 'camera')
    small = msgs.numpy_to_image(sy.render(POSTER, K, poses[3], size=(320, 240)), 'rgb8', 0.0,
                                'camera')
    depth = msgs.numpy_to_image(np.ones((480, 640), np.float32), '32FC1', 0.0, 'camera')
    short = _image(poses[3])
    short.data = bytes(short.data)[:1000]
    bad = [black, small, depth, short]
    rig = Rig(domain, [], good + bad + [_image(poses[3])], '/camera/front/camera_info',
              '/camera/front/image_raw', target=sy.render(POSTER, K, TARGET))
    rig.info = msgs.camera_info_from_k(K, 640, 480, 0.0, 'camera')
    try:
        rig.run()
        for i, pose in enumerate(poses + [poses[3]]):
            j = i if i < 4 else 8
            v = _values(rig.S[j])
            assert rig.S[j].level == DiagnosticStatus.OK and v['state'] == 'ok', v
            G = msgs.msg_to_homography(rig.H[j])
            assert _transfer_error(G, pose) < 2.0, (i, _transfer_error(G, pose))
            corr = msgs.msg_to_correspondences(rig.C[j])
            assert corr.shape == (int(v['inliers']), 4) and corr.shape[0] >= 30
            # rows are (target, current) pairs of the true motion: |G_gt p_ref - p_cur| small
            G_gt, _ = sy.ground_truth_homography(K, TARGET, pose)
            err = np.linalg.norm(ft.transfer(G_gt, corr[:, :2]) - corr[:, 2:], axis=1)
            assert np.median(err) < 1.0 and float(v['rms_px']) < 2.0
        words = ['black', 'CameraInfo size 640x480', "encoding '32FC1'", 'data']
        for j, word in zip(range(4, 8), words):
            v = _values(rig.S[j])
            assert rig.S[j].level == DiagnosticStatus.ERROR and v['state'] == 'bad_input'
            assert word in v['reason'], v['reason']
            assert msgs.msg_to_homography(rig.H[j]) is None      # lost, nothing fabricated
            assert msgs.msg_to_correspondences(rig.C[j]).shape == (0, 4)
    finally:
        rig.close()


FIX_K = sy.camera_matrix(640, 480, np.deg2rad(60.0))
FIX_T = sy.look_at([-0.5, 0.0, 2.6], [1.0, 0.0, 0.0], up=(1.0, 0.0, 0.0))
PATTERN = dot_pattern()
MPT = 0.25 / PATTERN.shape[1]
HEIGHT = 0.57


def _fixed_view(x, y, yaw):
    return sy.render_floor_scene(FIX_K, FIX_T, [(PATTERN, None, (x, y), yaw, HEIGHT, MPT)])


def _vision_config(tmp_path, floor_normal_camera):
    """Return the path of config/vision.yaml with this camera's floor normal (planar G)."""
    doc = yaml.safe_load(find_config('vision.yaml').read_text(encoding='utf-8'))
    dots = doc['feature_tracker']['ros__parameters']['dot_pattern']
    assert dots['homography_model'] == 'planar'
    dots['plane_normal_camera'] = [float(v) for v in floor_normal_camera]
    path = tmp_path / 'vision.yaml'
    path.write_text(yaml.safe_dump(doc), encoding='utf-8')
    return path


@pytest.mark.parametrize('source', ['target_image', 'parameter'])
def test_eye_to_hand_dot_homography(domain, source, tmp_path):
    # This camera looks obliquely at the floor: the planar-motion G needs the floor's normal in
    # its frame (the world's downward z seen from the camera), given in the vision config.
    normal = FIX_T[:3, :3].T @ np.array([0.0, 0.0, -1.0])
    overrides = [f'vision_config:={_vision_config(tmp_path, normal)}']
    desired = (0.6, 0.1, 0.2)
    current = [(1.3, -0.2, 0.5), (1.25, -0.15, 0.45), (1.2, -0.1, 0.4)]
    frames = [msgs.numpy_to_image(_fixed_view(*c), 'rgb8', 0.0, 'fixed')
              for c in current]
    frames.append(msgs.numpy_to_image(np.full((480, 640, 3), 3, np.uint8), 'rgb8', 0.0, 'fixed'))
    A_des = sy.horizontal_texture_to_image(FIX_K, FIX_T, desired[:2], desired[2], HEIGHT, MPT,
                                           PATTERN.shape)
    grid = ft.transfer(A_des, pattern_layout())   # desired dot centres (px)
    if source == 'parameter':   # the true dot centres, ordered like the canonical detection
        overrides += [f'desired_dots_px:={grid[::-1].ravel().tolist()}',
                      f'image_period:={2 * PERIOD}']   # camera every 2nd tick: wait for it
        target = None
    else:
        target = _fixed_view(*desired)
    rig = Rig(domain, ['configuration:=eye_to_hand'] + overrides, frames,
              '/fixed_camera/camera_info', '/fixed_camera/image_raw', target=target)
    rig.info = msgs.camera_info_from_k(FIX_K, 640, 480, 0.0, 'fixed')
    try:
        rig.run()
        for j, c in enumerate(current):
            assert _values(rig.S[j])['state'] == 'ok'
            A_cur = sy.horizontal_texture_to_image(FIX_K, FIX_T, c[:2], c[2], HEIGHT, MPT,
                                                   PATTERN.shape)
            G_gt = A_cur @ np.linalg.inv(A_des)
            G = msgs.msg_to_homography(rig.H[j])
            err = np.linalg.norm(ft.transfer(G, grid) - ft.transfer(G_gt / G_gt[2, 2], grid), 1)
            # exact desired dots: the current detection's sub-pixel bias no longer cancels
            assert np.max(err) < (0.5 if source == 'target_image' else 1.0), err
            corr = msgs.msg_to_correspondences(rig.C[j])
            assert corr.shape == (12, 4)
            # every desired dot is a true dot centre, paired with its true current image
            d = np.linalg.norm(corr[:, None, :2] - grid[None], axis=2)
            assert np.max(d.min(axis=1)) < 0.5
            pair = ft.transfer(G_gt / G_gt[2, 2], corr[:, :2]) - corr[:, 2:]
            assert np.max(np.linalg.norm(pair, axis=1)) < 0.5
        assert _values(rig.S[3])['state'] == 'bad_input' and rig.S[3].level == \
            DiagnosticStatus.ERROR
        assert msgs.msg_to_homography(rig.H[3]) is None
    finally:
        rig.close()


def test_missing_target_file_fails_at_start_up(domain):
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=domain)
    try:
        with pytest.raises(InvalidParameterError, match='target_image_file'):
            tn.TrackerNode(context=ctx, cli_args=['--ros-args', '-p',
                                                  'target_image_file:=/nonexistent/x.png'])
    finally:
        rclpy.utilities.try_shutdown(context=ctx)


def test_no_target_and_bad_camera_info_give_lost_and_a_status(domain):
    frame = _image(sy.camera_pose(0.0, 0.0, 1.6, 0.1))
    rig = Rig(domain, [], [frame, frame], '/camera/front/camera_info',
              '/camera/front/image_raw')
    bad_info = msgs.camera_info_from_k(K, 640, 480, 0.0, 'camera')
    bad_info.k[0] = -1.0                       # negative focal length
    rig.info = bad_info
    try:
        rig.run()
        for s, h in zip(rig.S, rig.H):
            assert _values(s)['state'] == 'bad_input' and s.level == DiagnosticStatus.ERROR
            assert 'CameraInfo' in _values(s)['reason']
            assert msgs.msg_to_homography(h) is None
    finally:
        rig.close()
    rig = Rig(domain, [], [frame], '/camera/front/camera_info', '/camera/front/image_raw')
    rig.info = msgs.camera_info_from_k(K, 640, 480, 0.0, 'camera')
    try:
        rig.run()
        v = _values(rig.S[0])
        assert v['state'] == 'no_target' and rig.S[0].level == DiagnosticStatus.WARN
        assert 'target' in v['reason'] and msgs.msg_to_homography(rig.H[0]) is None
    finally:
        rig.close()


@pytest.mark.parametrize('subscribed', [False, True])
def test_the_overlay_is_drawn_only_for_a_subscriber(domain, monkeypatch, subscribed):
    """No reader of /vs/overlay: no overlay drawn; a reader: one per processed image."""
    drawn = []

    def counting(image, *args, **kwargs):
        drawn.append(np.array(image))
        return tn.draw_overlay.__wrapped__(image, *args, **kwargs)

    counting.__wrapped__ = tn.draw_overlay
    monkeypatch.setattr(tn, 'draw_overlay', counting)
    poses = [sy.camera_pose(0.1 - 0.01 * k, -0.02, 1.9 - 0.02 * k, np.deg2rad(4.0 + k))
             for k in range(4)]
    rig = Rig(domain, ['overlay:=true'], [_image(p) for p in poses],
              '/camera/front/camera_info', '/camera/front/image_raw',
              target=sy.render(POSTER, K, TARGET))
    rig.info = msgs.camera_info_from_k(K, 640, 480, 0.0, 'camera')
    overlays = []
    if subscribed:
        rig.io.create_subscription(Image, interfaces.OVERLAY, overlays.append, 10)
        assert wait_until(rig.ex, lambda: rig.node._pub_overlay.get_subscription_count() > 0,
                          20.0)
    try:
        rig.run()
        assert all(_values(s)['state'] == 'ok' for s in rig.S)
        if not subscribed:
            assert drawn == [] and overlays == []
            return
        wait_until(rig.ex, lambda: len(overlays) >= max(len(drawn), len(poses) - 1), 5.0)
        # drawn after the next tick: every image but the last one's, which the end may cut
        assert len(poses) - 1 <= len(drawn) == len(overlays) <= len(poses)
        for i, ovl in enumerate(overlays):
            pixels = msgs.image_to_numpy(ovl, 'rgb8')
            source = sy.render(POSTER, K, poses[i])
            np.testing.assert_array_equal(drawn[i], source)
            # below the status bar the drawing covers a small part of the camera image
            same = np.all(pixels[30:] == source[30:], axis=2).mean()
            assert 0.7 < same < 1.0, same
    finally:
        rig.close()
