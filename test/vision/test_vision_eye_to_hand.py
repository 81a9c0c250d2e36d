# Copyright 2026 humanoid_vs_ros maintainers. BSD-3-Clause.
"""Eye-to-hand: dot pattern and obstacle seen by the fixed camera, against ground truth."""

import cv2
from humanoid_vs_ros.errors import InvalidInputError
from humanoid_vs_ros.sim.texture import dot_pattern
from humanoid_vs_ros.testing import synthetic as sy
from humanoid_vs_ros.vision import features as ft
from humanoid_vs_ros.vision.eye_to_hand import (detect_color_obstacle, detect_dots,
                                                DetectionStatus, pattern_homography,
                                                pattern_layout, pixels_to_ground, robot_on_ground)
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
