# Copyright 2026 humanoid_vs_ros maintainers. BSD-3-Clause.
"""Eye-to-hand: dot pattern and obstacle seen by the fixed camera, against ground truth."""

import cv2
from humanoid_vs_ros.errors import InvalidInputError, InvalidParameterError
from humanoid_vs_ros.sim.texture import dot_pattern
from humanoid_vs_ros.testing import synthetic as sy
from humanoid_vs_ros.vision import features as ft
from humanoid_vs_ros.vision.eye_to_hand import (detect_color_obstacle, detect_dots,
                                                DetectionStatus, DotPatternParams,
                                                DotPatternTracker, pattern_homography,
                                                pattern_layout, pixels_to_ground,
                                                planar_pattern_homography, robot_on_ground)
import numpy as np
import pytest

K = sy.camera_matrix(640, 480, np.deg2rad(60.0))
T_WORLD_CAM = sy.look_at([-0.5, 0.0, 2.6], [1.0, 0.0, 0.0], up=(1.0, 0.0, 0.0))
PATTERN = dot_pattern()
MPT = 0.25 / PATTERN.shape[1]  # the pattern is 25 cm wide
PATTERN_HEIGHT = 0.57  # pattern on top of the robot (m)
DISC = np.zeros((101, 101, 3), np.uint8)
DISC[:] = (200, 30, 30)
DISC_MASK = cv2.circle(np.zeros((101, 101), np.uint8), (50, 50), 50, 255, -1)
OBSTACLE_XY = (1.0, 0.5)


def _scene(x, y, yaw):
    """Fixed-camera image with the robot's pattern at (x, y, yaw) and a red floor marker."""
    return sy.render_floor_scene(K, T_WORLD_CAM, [
        (DISC, DISC_MASK, OBSTACLE_XY, 0.0, 0.0, 0.1 / 101),
        (PATTERN, None, (x, y), yaw, PATTERN_HEIGHT, MPT)])


def _truth(x, y, yaw):
    """Ground-truth ordered dot pixels (12, 2) by projecting the dot centres."""
    X = sy.texel_to_world(pattern_layout(), (x, y), yaw, PATTERN_HEIGHT, MPT, PATTERN.shape)
    return sy.project(K, T_WORLD_CAM, X)


POSES = [(0.8, 0.2, 0.3), (1.2, -0.3, 2.0), (0.5, 0.0, -2.8), (1.5, 0.4, 1.2)]


@pytest.mark.parametrize('pose', POSES)
def test_dots_against_projection(pose):
    """Detected, ordered dot centres within 0.5 px of the projected dot centres."""
    truth = _truth(*pose)
    det = detect_dots(_scene(*pose), reference_px=truth + 2.0)
    assert det.ok, det.reason
    assert np.max(np.linalg.norm(det.points_px - truth, axis=1)) < 0.5
    robot = robot_on_ground(det, K, T_WORLD_CAM, PATTERN_HEIGHT)
    assert np.linalg.norm(robot.position_world - pose[:2]) < 0.01
    assert abs((robot.yaw - pose[2] + np.pi) % (2 * np.pi) - np.pi) < np.deg2rad(1.0)


def test_ordering_follows_a_turning_robot():
    """Through a 180 deg turn (symmetric-grid ambiguity) the previous frame keeps the order."""
    ref = _truth(1.0, 0.0, 0.0)
    for yaw in np.linspace(0.0, np.pi, 13)[1:]:
        det = detect_dots(_scene(1.0, 0.0, yaw), reference_px=ref)
        assert det.ok
        truth = _truth(1.0, 0.0, yaw)
        assert np.max(np.linalg.norm(det.points_px - truth, axis=1)) < 0.5
        ref = det.points_px


def test_pattern_homography_against_ground_truth():
    """G (desired -> current) from ordered dots equals the texture-mapping homography."""
    des, cur = (0.6, 0.1, 0.2), (1.3, -0.2, 0.9)
    a = detect_dots(_scene(*des), reference_px=_truth(*des))
    b = detect_dots(_scene(*cur), reference_px=_truth(*cur))
    G = pattern_homography(a.points_px, b.points_px)
    A_des = sy.horizontal_texture_to_image(K, T_WORLD_CAM, des[:2], des[2], PATTERN_HEIGHT, MPT,
                                           PATTERN.shape)
    A_cur = sy.horizontal_texture_to_image(K, T_WORLD_CAM, cur[:2], cur[2], PATTERN_HEIGHT, MPT,
                                           PATTERN.shape)
    G_gt = A_cur @ np.linalg.inv(A_des)
    grid = _truth(*des)
    err = ft.transfer(G, grid) - ft.transfer(G_gt / G_gt[2, 2], grid)
    assert np.max(np.linalg.norm(err, axis=1)) < 0.5


def test_pixels_to_ground_inverts_projection():
    """Ground intersection of projected ground points gives the points back."""
    X = np.array([[0.3, -0.4, 0.1], [1.5, 0.7, 0.1], [2.0, 0.0, 0.1]])
    xy, ok = pixels_to_ground(sy.project(K, T_WORLD_CAM, X), K, T_WORLD_CAM, 0.1)
    assert ok.all()
    np.testing.assert_allclose(xy, X[:, :2], atol=1e-9)
    # a ray above the horizon never meets the floor
    T_level = sy.look_at([0.0, 0.0, 1.0], [5.0, 0.0, 1.0])
    _, ok = pixels_to_ground(np.array([[320.0, 10.0]]), K, T_level, 0.0)
    assert not ok[0]


def test_color_obstacle_on_ground():
    """The red floor marker is located on the ground within 1 cm."""
    obs = detect_color_obstacle(_scene(0.8, 0.2, 0.3), K, T_WORLD_CAM)
    assert obs.status is DetectionStatus.OK
    assert np.linalg.norm(obs.position_world - OBSTACLE_XY) < 0.01


def test_bad_input():
    """Black or pattern-free images give a status; malformed K or reference raise."""
    black = np.zeros((480, 640, 3), np.uint8)
    assert detect_dots(black).status is DetectionStatus.INVALID_INPUT
    floor = sy.render_floor_scene(K, T_WORLD_CAM, [(DISC, DISC_MASK, OBSTACLE_XY, 0.0, 0.0,
                                                    0.1 / 101)])
    assert detect_dots(floor).status is DetectionStatus.NOT_FOUND
    assert detect_dots(floor, reference_px=_truth(1.0, 0.0, 0.0)).status is \
        DetectionStatus.NOT_FOUND
    assert detect_color_obstacle(black, K, T_WORLD_CAM).status is DetectionStatus.NOT_FOUND
    assert detect_color_obstacle(black[..., 0], K, T_WORLD_CAM).status is \
        DetectionStatus.INVALID_INPUT
    with pytest.raises(InvalidInputError):
        detect_dots(floor, reference_px=np.zeros((5, 2)))
    with pytest.raises(InvalidInputError):
        pixels_to_ground(np.zeros((1, 2)), np.eye(4), T_WORLD_CAM)


T_DOWN = sy.look_at([0.8, 0.0, 2.4], [0.8, 0.0, 0.0], up=(1.0, 0.0, 0.0))   # §5.2.1 camera


def _down(x, y, yaw, height=PATTERN_HEIGHT, pattern=PATTERN):
    return sy.render_floor_scene(K, T_DOWN, [(pattern, None, (x, y), yaw, height, MPT)])


def _down_truth(x, y, yaw, height=PATTERN_HEIGHT):
    X = sy.texel_to_world(pattern_layout(), (x, y), yaw, height, MPT, PATTERN.shape)
    return sy.project(K, T_DOWN, X)


@pytest.mark.parametrize('cur', [(1.0, -0.2, 0.4, PATTERN_HEIGHT), (0.5, 0.3, -0.6, 0.59),
                                 (0.9, 0.05, 2.5, 0.55)])
def test_planar_homography_is_the_texture_mapping_of_a_pattern_moving_on_the_floor(cur):
    # Second method: the composition of the two texture-to-image homographies of the pattern at
    # the desired and the current pose (horizontal, any yaw, a height change), exact for exact
    # dots; from rendered dots, within the centroid error.
    des = (1.2, 0.0, 0.0, PATTERN_HEIGHT)
    A = [sy.horizontal_texture_to_image(K, T_DOWN, q[:2], q[2], q[3], MPT, PATTERN.shape)
         for q in (des, cur)]
    G_gt = A[1] @ np.linalg.inv(A[0])
    G_gt /= G_gt[2, 2]
    a, b = _down_truth(*des), _down_truth(*cur)
    np.testing.assert_allclose(planar_pattern_homography(a, b, K), G_gt, atol=1e-9)
    # any normal: the floor's normal in a tilted camera's frame gives the same for that camera
    T_tilt = sy.look_at([0.0, -0.5, 2.4], [0.9, 0.1, 0.0], up=(1.0, 0.0, 0.0))
    n_cam = T_tilt[:3, :3].T @ np.array([0.0, 0.0, -1.0])  # floor normal, camera to floor
    A_t = [sy.horizontal_texture_to_image(K, T_tilt, q[:2], q[2], q[3], MPT, PATTERN.shape)
           for q in (des, cur)]
    G_t = A_t[1] @ np.linalg.inv(A_t[0])
    pts = [sy.project(K, T_tilt, sy.texel_to_world(pattern_layout(), q[:2], q[2], q[3], MPT,
                                                   PATTERN.shape)) for q in (des, cur)]
    np.testing.assert_allclose(planar_pattern_homography(*pts, K, n_cam), G_t / G_t[2, 2],
                               atol=1e-9)
    # rendered images: the transfer of the grid within 0.1 px
    da = detect_dots(_down(*des), reference_px=a)
    db = detect_dots(_down(*cur), reference_px=b)
    assert da.ok and db.ok
    G = planar_pattern_homography(da.points_px, db.points_px, K)
    err = ft.transfer(G, a) - ft.transfer(G_gt, a)
    assert np.max(np.linalg.norm(err, axis=1)) < 0.1


def test_planar_homography_rejects_bad_input():
    a = _down_truth(1.0, 0.0, 0.0)
    with pytest.raises(InvalidInputError):
        planar_pattern_homography(a, a[:5], K)
    with pytest.raises(InvalidInputError):
        planar_pattern_homography(a, a, np.eye(4))
    assert planar_pattern_homography(np.zeros((12, 2)), a, K) is None   # coincident dots
    for bad in ({'homography_model': 'affine'}, {'plane_normal_camera': (0.0, 0.0, 0.0)},
                {'max_dot_shift': 0.0}, {'max_grid_residual': 2.0}, {'lost_after_frames': 0}):
        with pytest.raises(InvalidParameterError, match=next(iter(bad))):
            DotPatternParams(**bad)
    with pytest.raises(InvalidInputError, match='K'):
        DotPatternTracker(a, DotPatternParams(), 1.0)


def test_a_dot_off_the_grid_is_not_the_pattern_and_a_missing_frame_is_not_a_lost_target():
    # A pattern whose dot (1, 2) is printed a third of the pitch off the grid (another blob in
    # its place: the robot's head seen next to the pattern) is not the pattern: no frame with a
    # wrong dot, and the tracker reports reinitialising before lost (lost_after_frames = 3).
    des = (1.2, 0.0, 0.0)
    params = DotPatternParams()
    tracker = DotPatternTracker.from_target_image(_down(*des), params, 1.0, K)
    assert tracker.update(_down(1.1, 0.02, 0.05)).state == 'ok'
    moved = dot_pattern()
    moved[:] = 255
    layout = pattern_layout()
    for k, (u, v) in enumerate(layout):
        du = 20 if k == 6 else 0
        cv2.circle(moved, (int(u) + du, int(v)), 14, (0, 0, 0), -1, lineType=cv2.LINE_AA)
    bad = _down(1.1, 0.02, 0.05, pattern=moved)
    assert detect_dots(bad, params, tracker.desired_px).status is DetectionStatus.NOT_FOUND
    states = [tracker.update(bad).state for _ in range(3)]
    assert states == ['reinitialising', 'reinitialising', 'lost']
    res = tracker.update(_down(1.1, 0.02, 0.05))
    assert res.state == 'ok'
    # G maps every desired dot onto its own projection (the order survives the loss)
    truth_des, truth_cur = _down_truth(*des), _down_truth(1.1, 0.02, 0.05)
    order = np.argmin(np.linalg.norm(tracker.desired_px[:, None] - truth_des[None], axis=2), 1)
    np.testing.assert_allclose(ft.transfer(res.G, tracker.desired_px), truth_cur[order],
                               atol=0.15)


@pytest.mark.parametrize('yaw', [-1.4, -0.9, -0.45, -0.21, 0.0, 0.3, 0.8, 1.4])
def test_first_frame_pairs_the_dots_for_any_heading_within_90_degrees(yaw):
    # Without a previous frame the tracker orders the dots by the desired grid's directions; the
    # G of the first frame maps each desired dot onto its own projection (ground truth). The
    # canonical rule (first dot nearest the image origin) turned the grid by 180 degrees for
    # headings where two corners are about as near the origin.
    des = (1.2, 0.0, 0.0)
    tracker = DotPatternTracker.from_target_image(_down(*des), DotPatternParams(), 1.0, K)
    order = np.argmin(np.linalg.norm(tracker.desired_px[:, None] - _down_truth(*des)[None],
                                     axis=2), axis=1)
    for x, y in ((0.3, 0.25), (0.8, -0.3), (1.0, 0.1)):
        tracker._previous = None
        res = tracker.update(_down(x, y, yaw))
        assert res.state == 'ok', res.reason
        np.testing.assert_allclose(ft.transfer(res.G, tracker.desired_px),
                                   _down_truth(x, y, yaw)[order], atol=0.3)
