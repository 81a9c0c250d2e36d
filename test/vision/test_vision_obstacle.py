# Copyright 2026 humanoid_vs_ros maintainers. BSD-3-Clause.
"""Eye-in-hand obstacle detection on closed-form depth images (ray-cylinder, ray-plane)."""

from humanoid_vs_ros.errors import InvalidInputError, InvalidParameterError
from humanoid_vs_ros.robot.profiles import load_profile
from humanoid_vs_ros.testing import synthetic as sy
from humanoid_vs_ros.vision.obstacle_depth import (DepthObstacleParams, detect_obstacle,
                                                   ObstacleStatus, point_in_view)
import numpy as np
import pytest

NAO = load_profile('nao')

SIZE = (640, 480)
K = sy.camera_matrix(SIZE[0], SIZE[1], NAO.camera('depth').hfov)
T_BASE_CAM = sy.depth_camera_pose(height=0.52, pitch_down=np.deg2rad(20.0))
WALL = sy.Wall((-1.0, 0.0), -3.0)  # target wall 3 m ahead: -x = -3


def _nearest_distance(cyl):
    """Closed-form distance from the base origin to the tube surface in the ground plane."""
    return np.hypot(cyl.x, cyl.y) - cyl.radius


def test_depth_renderer_closed_form():
    """Floor pixels back-project onto z = 0 and wall pixels onto x = 3 m (renderer check)."""
    D = sy.render_depth(K, SIZE, T_BASE_CAM, [], [WALL])
    v, u = 470, 320
    ray = np.array([(u - K[0, 2]) / K[0, 0], (v - K[1, 2]) / K[1, 1], 1.0]) * D[v, u]
    p = T_BASE_CAM[:3, :3] @ ray + T_BASE_CAM[:3, 3]
    assert abs(p[2]) < 1e-5
    v = 60
    ray = np.array([(u - K[0, 2]) / K[0, 0], (v - K[1, 2]) / K[1, 1], 1.0]) * D[v, u]
    p = T_BASE_CAM[:3, :3] @ ray + T_BASE_CAM[:3, 3]
    assert abs(p[0] - 3.0) < 1e-5


@pytest.mark.parametrize('floor_method', ['pose', 'ransac'])
@pytest.mark.parametrize('cyl', [
    sy.Cylinder(0.9, 0.0, 0.05, 0.44),  # the paper's tube at 0.9 m
    sy.Cylinder(0.7, 0.15, 0.04, 0.44),
    sy.Cylinder(1.6, -0.5, 0.08, 0.5),
    sy.Cylinder(2.5, 0.3, 0.06, 0.5),
])
def test_distance_error_within_range(cyl, floor_method):
    """Distance and centre errors < 3 cm with 5 mm depth noise, floor and wall present."""
    D = sy.render_depth(K, SIZE, T_BASE_CAM, [cyl], [WALL])
    rng = np.random.default_rng(1)
    D = D + rng.normal(0.0, 0.005, D.shape).astype(np.float32)
    obs = detect_obstacle(D, K, T_BASE_CAM, DepthObstacleParams(floor_method=floor_method))
    assert obs.status is ObstacleStatus.VISIBLE, obs.reason
    assert abs(obs.distance_m - _nearest_distance(cyl)) < 0.03
    assert np.linalg.norm(obs.position_base - [cyl.x, cyl.y]) < 0.03
    assert abs(obs.height_m - cyl.height) < 0.03
    assert abs(obs.width_m - 2 * cyl.radius) < 0.03
    assert obs.position_base.shape == (2,) and not obs.truncated


def test_nearest_of_two():
    """Of two tubes the nearer one is returned."""
    a, b = sy.Cylinder(1.8, 0.2, 0.05, 0.44), sy.Cylinder(1.1, -0.2, 0.05, 0.44)
    obs = detect_obstacle(sy.render_depth(K, SIZE, T_BASE_CAM, [a, b], [WALL]), K, T_BASE_CAM)
    assert np.linalg.norm(obs.position_base - [b.x, b.y]) < 0.03


@pytest.mark.parametrize('cyl', [
    sy.Cylinder(1.0, 1.4, 0.05, 0.44),   # left, outside the 58 deg field of view
    sy.Cylinder(1.0, -1.4, 0.05, 0.44),  # right
    sy.Cylinder(4.2, 0.0, 0.05, 0.44),   # beyond the 3.5 m range
    sy.Cylinder(0.25, 0.0, 0.05, 0.44),  # under the 0.5 m minimum range
    sy.Cylinder(-1.0, 0.0, 0.05, 0.44),  # behind
])
def test_not_visible_outside_fov_or_range(cyl):
    """Outside the field of view or the range: NOT_VISIBLE, and floor/wall are not obstacles."""
    D = sy.render_depth(K, SIZE, T_BASE_CAM, [cyl], [sy.Wall((-1.0, 0.0), -3.3)])
    obs = detect_obstacle(D, K, T_BASE_CAM)
    assert obs.status is ObstacleStatus.NOT_VISIBLE and obs.position_base is None
    assert not point_in_view([cyl.x, cyl.y, 0.5 * cyl.height], K, SIZE, T_BASE_CAM)


def test_point_in_view_matches_detection():
    """point_in_view agrees with what the detector sees."""
    cyl = sy.Cylinder(1.2, 0.2, 0.05, 0.44)
    assert point_in_view([cyl.x, cyl.y, 0.2], K, SIZE, T_BASE_CAM)
    assert detect_obstacle(sy.render_depth(K, SIZE, T_BASE_CAM, [cyl]), K, T_BASE_CAM).visible


def test_truncated_at_the_border():
    """A tube half outside the field of view is still seen but flagged truncated."""
    half_fov = 0.5 * NAO.camera('depth').hfov
    x = 1.2
    cyl = sy.Cylinder(x, x * np.tan(half_fov) + 0.02, 0.06, 0.44)
    obs = detect_obstacle(sy.render_depth(K, SIZE, T_BASE_CAM, [cyl]), K, T_BASE_CAM)
    assert obs.visible and obs.truncated


@pytest.mark.parametrize('depth, status, words', [
    (np.full((480, 640), np.nan, np.float32), ObstacleStatus.INVALID_INPUT, 'valid'),
    (np.zeros((480, 640), np.float32), ObstacleStatus.INVALID_INPUT, 'valid'),
    (np.zeros((480, 640), np.uint16), ObstacleStatus.INVALID_INPUT, 'encoding'),
    (np.zeros((480, 640, 3), np.float32), ObstacleStatus.INVALID_INPUT, '(h, w)'),
    (np.zeros((0, 0), np.float32), ObstacleStatus.INVALID_INPUT, 'non-empty'),
    (np.full((480, 640), 9.0, np.float32), ObstacleStatus.NOT_VISIBLE, 'range'),
])
def test_bad_depth_gives_status(depth, status, words):
    """Bad depth frames give a status naming the problem, never an exception."""
    obs = detect_obstacle(depth, K, T_BASE_CAM)
    assert obs.status is status and words in obs.reason and obs.position_base is None


def test_boundary_errors():
    """Malformed K or pose raise InvalidInputError; bad parameters InvalidParameterError."""
    D = np.full((480, 640), 1.0, np.float32)
    with pytest.raises(InvalidInputError, match='K'):
        detect_obstacle(D, np.eye(2), T_BASE_CAM)
    bad = T_BASE_CAM.copy()
    bad[:3, :3] *= 2.0
    with pytest.raises(InvalidInputError, match='T_base_cam'):
        detect_obstacle(D, K, bad)
    with pytest.raises(InvalidParameterError, match='floor_method'):
        DepthObstacleParams(floor_method='magic')
    with pytest.raises(InvalidParameterError, match='min_range_m'):
        DepthObstacleParams(min_range_m=4.0)
