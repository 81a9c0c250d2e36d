"""Sensors of the simulated NAO: camera K, depth, texture orientation, standing CoP and FSR."""

import dataclasses
import math
import os
import subprocess
import sys

import cv2
from humanoid_vs_ros.errors import InvalidInputError
from humanoid_vs_ros.robot.profiles import load_profile
from humanoid_vs_ros.sim import scene as sc
from humanoid_vs_ros.sim import sensors
from humanoid_vs_ros.sim import texture
from humanoid_vs_ros.sim.simulator import RobotSim
import numpy as np
import pytest

NAO = load_profile('nao')


def _red_centroids(img, n):
    """Return the centroids (u, v) of the ``n`` largest red blobs, sorted by u."""
    mask = ((img[..., 0] > 120) & (img[..., 1] < 60) & (img[..., 2] < 60)).astype(np.uint8)
    k, lab, stats, cent = cv2.connectedComponentsWithStats(mask)
    order = np.argsort(-stats[1:, cv2.CC_STAT_AREA])[:n] + 1
    pts = []
    for i in order:
        vv, uu = np.nonzero(lab == i)
        pts.append((uu.mean(), vv.mean()))
    return np.array(sorted(pts))


def test_top_camera_k_matches_nao_field_of_view():
    """K from MuJoCo's fovy reproduces NAO's 60.9 x 47.6 deg and is centred."""
    sim = RobotSim('empty')
    K = sim.intrinsics('CameraTop')
    w, h = NAO.camera('head').width, NAO.camera('head').height
    assert math.degrees(2 * math.atan(h / 2 / K[1, 1])) == pytest.approx(47.6, abs=1e-9)
    assert math.degrees(2 * math.atan(w / 2 / K[0, 0])) == pytest.approx(60.9, abs=0.1)
    assert K[0, 2] == pytest.approx((w - 1) / 2) and K[1, 2] == pytest.approx((h - 1) / 2)


def test_rendered_markers_land_on_projected_pixels():
    """Small spheres at known 3D points appear at K [R|t] p within 1 px (also off-centre)."""
    base = RobotSim('empty')
    T = base.camera_pose('CameraTop')
    R, t = T[:3, :3], T[:3, 3]
    offsets = [(0.0, 0.0, 1.2), (-0.35, 0.22, 1.5), (0.4, -0.25, 1.3), (0.25, 0.3, 0.9)]
    pts = np.array([t + R @ np.array(o) for o in offsets])
    scene = sc.SceneConfig(markers=tuple((p[0], p[1], p[2], 0.008) for p in pts))
    sim = RobotSim(scene)
    T2 = sim.camera_pose('CameraTop')
    np.testing.assert_allclose(T2, T, atol=1e-9)
    img = sim.render_rgb('CameraTop')
    assert img.shape == (480, 640, 3)
    found = _red_centroids(img, len(pts))
    expected = sensors.project(sim.intrinsics('CameraTop'), T2, pts)
    nearest = np.array([found[np.argmin(np.linalg.norm(found - e, axis=1))] for e in expected])
    np.testing.assert_allclose(nearest, expected, atol=1.0)
    # Sub-pixel: the principal point convention (W - 1) / 2 leaves no half-pixel bias.
    assert np.all(np.abs((nearest - expected).mean(axis=0)) < 0.2)


def test_optical_frame_convention():
    """The optical z axis of the top camera looks forward and slightly down, x to the right."""
    sim = RobotSim('empty')
    T = sim.camera_pose('CameraTop')
    assert T[0, 2] > 0.99 and T[2, 2] < 0.0
    assert T[1, 0] < -0.99  # image x points to the robot's right (world -y)
    assert T[2, 1] < -0.99  # image y points down


def test_depth_of_wall_matches_ray_plane_intersection():
    """Depth of a poster face at 1.5 m equals the ray/plane depth within 1 cm per pixel."""
    wall_x = 1.5
    scene = sc.SceneConfig(poster=sc.PosterConfig(x=wall_x, z=0.5, width=1.5, height=1.0))
    sim = RobotSim(scene)
    depth = sim.render_depth('CameraDepth')
    K = sim.intrinsics('CameraDepth')
    T = sim.camera_pose('CameraDepth')
    h, w = depth.shape
    uu, vv = np.meshgrid(np.arange(w), np.arange(h))
    rays = np.stack([(uu - K[0, 2]) / K[0, 0], (vv - K[1, 2]) / K[1, 1], np.ones_like(uu, float)],
                    -1)
    dirs = rays @ T[:3, :3].T
    z_wall = (wall_x - T[0, 3]) / dirs[..., 0]
    hit = T[2, 3] + z_wall * dirs[..., 2]
    on_wall = (hit > 0.05) & (hit < 0.95) & (np.abs(T[1, 3] + z_wall * dirs[..., 1]) < 0.7)
    assert on_wall.mean() > 0.5
    err = np.abs(depth[on_wall] - z_wall[on_wall])
    assert np.nanmax(err) < 0.01
    assert not np.any(np.isnan(depth[on_wall]))


def test_depth_outside_range_is_nan():
    """A wall closer than the minimum range gives no return (NaN) everywhere it is seen."""
    scene = sc.SceneConfig(poster=sc.PosterConfig(x=0.35, z=0.5, width=2.0, height=1.2))
    sim = RobotSim(scene)
    depth = sim.render_depth()
    assert np.isnan(depth).mean() > 0.95
    far = RobotSim(sc.SceneConfig(), depth_range=(0.5, 1.0)).render_depth()
    assert np.all(np.isnan(far) | ((far >= 0.5) & (far <= 1.0)))


def test_poster_texture_orientation_matches_reference_image():
    """The head camera sees texture.poster() un-mirrored (corner-homography warp matches)."""
    scene = sc.SceneConfig(poster=sc.PosterConfig(x=1.6, z=0.48, width=0.8, height=0.6))
    sim = RobotSim(scene)
    img = sim.render_rgb('CameraTop')
    corners = sensors.project(sim.intrinsics(), sim.camera_pose('CameraTop'),
                              sim.poster_corners_world())
    ref = texture.poster(seed=scene.poster.seed)
    rh, rw = ref.shape[:2]
    src = np.array([[-0.5, -0.5], [rw - 0.5, -0.5], [rw - 0.5, rh - 0.5], [-0.5, rh - 0.5]])
    G = cv2.getPerspectiveTransform(src.astype(np.float32), corners.astype(np.float32))
    warped = cv2.warpPerspective(ref, G, (img.shape[1], img.shape[0]))
    mask = cv2.warpPerspective(np.ones(ref.shape[:2], np.uint8), G, (img.shape[1], img.shape[0]))
    mask = cv2.erode(mask, np.ones((5, 5), np.uint8)) > 0
    a = cv2.cvtColor(img, cv2.COLOR_RGB2GRAY)[mask].astype(float)
    b = cv2.cvtColor(warped, cv2.COLOR_RGB2GRAY)[mask].astype(float)
    corr = np.corrcoef(a, b)[0, 1]
    flipped = cv2.warpPerspective(ref[:, ::-1].copy(), G, (img.shape[1], img.shape[0]))
    corr_flip = np.corrcoef(a, cv2.cvtColor(flipped, cv2.COLOR_RGB2GRAY)[mask].astype(float))[0, 1]
    assert corr > 0.8 > corr_flip


def test_pattern_dots_seen_by_fixed_camera_at_their_ground_truth():
    """Dot centres of the eye-to-hand pattern project where the fixed camera sees them (+-1 px)."""
    sim = RobotSim('eye_to_hand')
    img = sim.render_rgb('FixedTop')
    pts = sim.pattern_points_world()
    uv = sensors.project(sim.intrinsics('FixedTop'), sim.camera_pose('FixedTop'), pts)
    gray = cv2.cvtColor(img, cv2.COLOR_RGB2GRAY)
    n, lab, stats, cent = cv2.connectedComponentsWithStats((gray < 70).astype(np.uint8))
    blobs = np.array([cent[i] for i in range(1, n) if 4 <= stats[i, cv2.CC_STAT_AREA] < 400])
    assert len(blobs) >= len(uv)
    for p in uv:
        assert np.min(np.linalg.norm(blobs - p, axis=1)) < 1.0, p
    spacing = np.linalg.norm(uv[1] - uv[0])
    assert spacing > 6.0


def test_standing_cop_equals_com_projection_and_fsr_sum_is_weight():
    """After settling, CoP = CoM ground projection (5 mm) and FSR sum = m g (1 %)."""
    sim = RobotSim('empty')
    sim.step(1500)
    cop = sim.cop()
    np.testing.assert_allclose(cop, sim.com()[:2], atol=0.005)
    mg = float(np.sum(sim.model.body_mass[sim._robot_bodies])) * -sim.model.opt.gravity[2]
    assert mg == pytest.approx(NAO.total_mass * 9.81, rel=1e-9)
    assert sim.fsr().sum() == pytest.approx(mg, rel=0.01)
    feet = sim.foot_forces()
    for side in ('left', 'right'):
        f = feet[side]
        pts = np.array(list(NAO.fsr_left.values()))
        if side == 'right':
            pts[:, 1] *= -1
        pose = sim.sole_pose(side)
        c, s = math.cos(pose[3]), math.sin(pose[3])
        world = pose[:2] + pts @ np.array([[c, s], [-s, c]])
        np.testing.assert_allclose(f.fsr @ world / f.fsr.sum(), f.cop, atol=1e-6)
        assert f.force == pytest.approx(mg / 2, rel=0.05)


def test_fsr_distribution_invariants():
    """FSR readings sum to F and reproduce the CoP; a CoP outside the FSR hull clips to >= 0."""
    pts = np.array(list(NAO.fsr_left.values()))
    P = sensors.fsr_matrix(NAO.fsr_left, 'left')
    f = sensors.fsr_distribution(30.0, np.array([0.02, 0.004]), P)
    assert f.sum() == pytest.approx(30.0)
    np.testing.assert_allclose(f @ pts / 30.0, [0.02, 0.004], atol=1e-12)
    g = sensors.fsr_distribution(30.0, np.array([0.105, 0.0]), P)
    assert np.all(g >= 0) and g.sum() == pytest.approx(30.0)
    assert np.all(sensors.fsr_distribution(0.0, np.array([0.0, 0.0]), P) == 0)


def test_unknown_camera_lists_valid_names():
    """An unknown camera name fails with the list of valid cameras."""
    sim = RobotSim('empty')
    with pytest.raises(InvalidInputError, match='CameraTop'):
        sim.render_rgb('CameraBottomz')


def test_offscreen_buffer_is_the_largest_camera_and_a_larger_one_renders_the_same_bytes():
    """The buffer fits a fixed camera larger than the head's; its size does not change a pixel."""
    scene = dataclasses.replace(sc.load_scene('eye_to_hand'),
                                fixed_camera=sc.FixedCameraConfig(width=1024, height=768))
    images = []
    for buffer in (None, (2048, 1536)):
        sim = RobotSim(scene)
        vis = sim.model.vis.global_
        if buffer is None:
            assert (vis.offwidth, vis.offheight) == (1024, 768)
        else:
            vis.offwidth, vis.offheight = buffer
        images.append((sim.render_rgb('FixedTop'), sim.render_rgb('CameraTop'),
                       sim.render_depth('CameraDepth')))
        sim.close()
    assert images[0][0].shape == (768, 1024, 3) and images[0][1].shape == (480, 640, 3)
    for a, b in zip(*images):
        assert np.array_equal(a, b, equal_nan=True)


_RENDER_DIGEST = """
import hashlib, sys
from humanoid_vs_ros.sim.simulator import RobotSim

sim = RobotSim('eye_in_hand')
print(hashlib.sha256(sim.render_rgb('CameraTop').tobytes()
                     + sim.render_depth('CameraDepth').tobytes()).hexdigest())
"""


def test_the_image_does_not_depend_on_the_rasterizer_threads():
    """LP_NUM_THREADS 0 (the default: the calling thread), 1 and 2 give the same bytes."""
    digests = set()
    for threads in ('0', '1', '2'):
        env = {**os.environ, 'LP_NUM_THREADS': threads}
        out = subprocess.run([sys.executable, '-c', _RENDER_DIGEST], env=env, check=True,
                             capture_output=True, text=True, timeout=300)
        digests.add(out.stdout.strip().splitlines()[-1])
    assert len(digests) == 1
