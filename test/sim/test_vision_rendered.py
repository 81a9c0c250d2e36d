# Copyright 2026 humanoid_vs_ros maintainers. BSD-3-Clause.
"""
The tracker on images rendered by the MuJoCo NAO, against the ground truth of eq. (10).

Cameras 1.6-1.85 m from the poster (the target range is 1-2 m). Measured once outside the test: at
2.0 m (base at x = 0.55) the vertical translation error grows to 2.1 cm.
"""

from humanoid_vs_ros.core.homography import decompose_homography, invert_homography
from humanoid_vs_ros.core.spatial import rotation_to_theta_u
from humanoid_vs_ros.core.task_functions import metric_translation
from humanoid_vs_ros.sim.simulator import RobotSim
from humanoid_vs_ros.sim.standing import stand_sample
from humanoid_vs_ros.testing.synthetic import plane_in_camera
from humanoid_vs_ros.vision.tracker import FeatureTracker
import numpy as np
import pytest

GOAL = (1.0, 0.0, 0.0)  # base pose at the goal: head camera about 1.55 m from the poster


@pytest.fixture(scope='module')
def scene():
    s = RobotSim('poster', cameras=('CameraTop',))
    s.reset(stand_sample(*GOAL))
    target = s.render_rgb('CameraTop')
    T_w_target = s.camera_pose('CameraTop')
    yield s, target, T_w_target
    s.close()


@pytest.mark.parametrize('pose', [(0.7, -0.15, 0.10), (0.85, 0.10, -0.08), (0.8, 0.0, 0.0)])
def test_rendered_homography_gives_pbvs_pose_within_1cm_and_half_a_degree(scene, pose):
    s, target, T_w_target = scene
    K = s.intrinsics('CameraTop')
    s.reset(stand_sample(*pose))
    current = s.render_rgb('CameraTop')
    T_w_cur = s.camera_pose('CameraTop')
    out = FeatureTracker(target, K).update(current)
    assert out.ok and out.inlier_count >= 30
    # Ground truth: the current camera's pose in the target frame (the servo's convention).
    T_target_cur = np.linalg.inv(T_w_target) @ T_w_cur
    n_target, d_target = plane_in_camera(T_w_target, s.poster_corners_world())
    n_cur, _ = plane_in_camera(T_w_cur, s.poster_corners_world())
    H_task = invert_homography(out.H)  # current -> target
    dec = decompose_homography(H_task, normal_prior=n_cur)
    t_est = metric_translation(dec, d_target)
    t_err = np.linalg.norm(t_est - T_target_cur[:3, 3])
    r_err = np.rad2deg(np.linalg.norm(rotation_to_theta_u(dec.R @ T_target_cur[:3, :3].T)))
    distance = float(np.linalg.norm(T_target_cur[:3, 3]) + d_target)
    assert 1.0 < d_target < 2.0 and distance < 2.0  # the target range: 1-2 m
    assert t_err < 0.01, f't error {t_err:.4f} m'
    assert r_err < 0.5, f'R error {r_err:.3f} deg'
    assert n_target @ dec.R @ dec.n > 0.99
