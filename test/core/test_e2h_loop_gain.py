"""
Eye-to-hand IBVS (20) with the TBG law (24): the robot-level loop gain, by finite differences.

The fixed camera C and the robot are placed as in ``config/experiments/beyond_ibvs_eye_to_hand``
(camera 2.4 m above the floor looking down, the pattern plane d_target below it). Homographies are
built from poses (no interaction-matrix formula), turned into the tracker's pixel homography and
fed through the servo's own :func:`servo_task` and the arbiter's law; the planar pose q = (x, y,
yaw) of the robot relative to the goal is differentiated numerically, giving A in q_dot =
-lambda A q. The TBG needs A = I (eq. (31): the TBG leaves (delta / (1 + delta))^a of a mode of
eigenvalue a at tf). Closed forms checked:

* eq. (12)'s L_hat = I: e_v = t / d and e_w = e3 x t / d for a pattern translated by t in its
  plane, the spatial twist (24) moves the base (depth Z in C) at v = (1 + Z) t / d, and the yaw
  row vex(R - R^T) = 2 sin(psi): eigenvalues (1 + Z) / d, (1 + Z) / d, 2 -- about twice what the
  TBG assumes, so its gain near tf is doubled.
* L_hat = L(H = I) needs the plane normal with n^T X = d > 0, i.e. (0, 0, 1) for a camera
  looking down at the pattern; the opposite normal flips the translation rows (eigenvalue -1).
* The decomposition's normal prior must be that normal too, otherwise the other solution gives a
  robot pose in C (hence the twist transform M of (18)-(19)) off by the whole distance.
"""

import math

import cv2
from humanoid_vs_ros.config import defaults, find_config, validate_params
from humanoid_vs_ros.core import hierarchy
from humanoid_vs_ros.core import homography as hg
from humanoid_vs_ros.core import servo_task as sc
from humanoid_vs_ros.core.control_laws import Configuration, walking_projection
from humanoid_vs_ros.core.spatial import adjoint, pose_matrix
import numpy as np
import pytest
from scipy.spatial.transform import Rotation
import yaml

EXPERIMENT = yaml.safe_load(
    find_config('experiments/beyond_ibvs_eye_to_hand.yaml').read_text(encoding='utf-8'))
SERVO = EXPERIMENT['nodes']['servo_controller']['params']
DETECTOR = EXPERIMENT['nodes']['obstacle_detector']['params']
R_WORLD_CAM = Rotation.from_euler('xyz', DETECTOR['fixed_camera_rpy_world']).as_matrix()
T_WORLD_CAM = pose_matrix(R_WORLD_CAM, np.array(DETECTOR['fixed_camera_position_world']))
D = SERVO['d_target']
F_PX = 240.0 / math.tan(math.radians(30.0))      # 640 x 480, fovy 60 deg (scene eye_to_hand)
K = np.array([[F_PX, 0.0, 320.0], [0.0, F_PX, 240.0], [0.0, 0.0, 1.0]])


def _config(**override) -> sc.ServoConfig:
    p = defaults(sc.SERVO_SPECS)
    p.update(validate_params(sc.SERVO_SPECS, {k: v for k, v in {**SERVO, **override}.items()
                                              if k in p}, 'servo_controller',
                             require_all=False))
    return sc.config_from_params(p)


CFG = _config()
T_CAM_BASE_GOAL = CFG.T_camera_pattern_desired      # pattern frame := base frame (config)
T_WORLD_GOAL = T_WORLD_CAM @ T_CAM_BASE_GOAL
Z_BASE = float(T_CAM_BASE_GOAL[2, 3])               # depth of the base origin in C (m)


def _T_cam_base(q) -> np.ndarray:
    c, s = math.cos(q[2]), math.sin(q[2])
    T_goal_base = pose_matrix(np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]),
                              np.array([q[0], q[1], 0.0]))
    return np.linalg.solve(T_WORLD_CAM, T_WORLD_GOAL @ T_goal_base)


def _pixel_homography(q) -> np.ndarray:
    """Return the tracker's G (target image -> current image) for the robot at q."""
    T_cur = _T_cam_base(q)
    T_bar = T_CAM_BASE_GOAL @ np.linalg.inv(T_cur)   # X_des = R_bar X_cur + t_bar in C
    n = np.array([0.0, 0.0, 1.0])                    # horizontal plane, depth D in C
    H = hg.homography_from_pose(T_bar[:3, :3], T_bar[:3, 3], n, D)
    return K @ np.linalg.inv(H) @ np.linalg.inv(K)


def _command(q, cfg) -> np.ndarray:
    out = sc.servo_task(_pixel_homography(q), K, cfg)
    e = out.e if out.e_law is None else out.e_law
    nu = hierarchy.visual_law(e, hierarchy.visual_jacobian(out.L_hat, out.M), 1.0,
                              Configuration.EYE_TO_HAND)
    return nu[[0, 1, 5]]


def _loop_matrix(cfg, q0=(0.0, 0.0, 0.0), h=1e-5) -> np.ndarray:
    q0 = np.asarray(q0, dtype=float)
    return -np.stack([(_command(q0 + h * k, cfg) - _command(q0 - h * k, cfg)) / (2 * h)
                      for k in np.eye(3)], axis=1)


def test_paper_identity_l_hat_doubles_the_loop_gain():
    A = _loop_matrix(_config(ibvs_interaction='identity', walking_projection=False,
                             m_star=[0.0, 0.0]))
    lam = np.sort(np.linalg.eigvals(A).real)
    expected = np.sort([(1.0 + Z_BASE) / D, (1.0 + Z_BASE) / D, 2.0])
    np.testing.assert_allclose(lam, expected, atol=2e-3)
    assert lam[0] > 1.8


def test_config_loop_is_the_identity_at_the_goal_and_close_along_the_path():
    np.testing.assert_allclose(_loop_matrix(CFG), np.eye(3), atol=2e-3)
    start = np.linalg.solve(T_WORLD_GOAL, pose_matrix(np.eye(3), np.zeros(3)))[:2, 3]
    for q0 in ((start[0], start[1], 0.0), (0.5 * start[0], -0.4, -0.08), (-0.3, 0.2, 0.1)):
        # q is in the goal frame, the command in the robot's: A ~ Rz(-yaw), eigenvalues
        # ~ exp(+-i yaw), modulus 1
        lam = np.linalg.eigvals(_loop_matrix(CFG, q0))
        assert np.all(np.abs(np.abs(lam) - 1.0) < 0.02), (q0, lam)
        assert np.all(np.abs(lam.imag) <= abs(q0[2]) + 0.01), (q0, lam)


def test_at_goal_with_the_normal_facing_the_camera_is_unstable():
    A = _loop_matrix(_config(target_normal=[0.0, 0.0, -1.0]))
    lam = np.sort(np.linalg.eigvals(A).real)
    np.testing.assert_allclose(lam, [-1.0, -1.0, 1.0], atol=2e-3)


@pytest.mark.parametrize('prior, ok', [([0.0, 0.0, 1.0], True), ([0.0, 0.0, -1.0], False)])
def test_decomposition_prior_gives_the_robot_pose_of_the_twist_transform(prior, ok):
    q = (-1.6, 0.0, 0.0)                             # about the start
    out = sc.servo_task(_pixel_homography(q), K, _config(normal_prior=prior))
    err = np.abs(out.M - adjoint(_T_cam_base(q))).max()
    assert (err < 1e-6) if ok else (err > 0.5)


def test_walking_projection_is_the_weighted_least_squares_over_v_x_v_y_w_z():
    rng = np.random.default_rng(3)
    J_v = rng.normal(size=(6, 6))
    e = rng.normal(size=6)
    w = np.array([1.0, 2.0, 0.0, 0.5, 0.0, 3.0])
    nu = hierarchy.visual_law(walking_projection(e, J_v, w), J_v, 1.0, Configuration.EYE_TO_HAND)
    sw = np.sqrt(w)[:, None]
    x = np.linalg.lstsq(sw * J_v[:, [0, 1, 5]], sw[:, 0] * e, rcond=None)[0]
    np.testing.assert_allclose(nu[[0, 1, 5]], x, atol=1e-9)
    np.testing.assert_allclose(nu[[2, 3, 4]], 0.0, atol=1e-9)
    e_range = J_v[:, [0, 1, 5]] @ rng.normal(size=3)
    np.testing.assert_allclose(walking_projection(e_range, J_v, w), e_range, atol=1e-9)


def test_config_keeps_pixel_noise_of_the_small_pattern_out_of_the_command():
    # 3 x 4 dots, 48 mm pitch, 2.4 m below: ~30 px wide. Same noisy images, two laws.
    rng = np.random.default_rng(0)
    pts_base = np.array([[-0.05 + (i - 1) * 0.048, (j - 1.5) * 0.048, Z_BASE - D, 1.0]
                         for i in range(3) for j in range(4)])

    def pixels(q):
        X = (_T_cam_base(q) @ pts_base.T)[:3]
        return (K @ (X / X[2]))[:2].T

    ref, q = pixels((0.0, 0.0, 0.0)), (-0.02, 0.01, 0.0)
    square = _config(walking_projection=False)
    cmds = {True: [], False: []}
    for _ in range(60):
        G, _ = cv2.findHomography(ref, pixels(q) + rng.normal(0.0, 0.1, ref.shape), 0)
        for projected, cfg in ((True, CFG), (False, square)):
            out = sc.servo_task(G, K, cfg)
            e = out.e_law if projected else out.e
            nu = hierarchy.visual_law(e, hierarchy.visual_jacobian(out.L_hat, out.M), 1.0,
                                      Configuration.EYE_TO_HAND)
            cmds[projected].append(nu[:2])
    std = {k: np.std(v, axis=0) for k, v in cmds.items()}
    assert np.all(std[True] < 0.1 * std[False]), std
    # and the projected law still points at the goal: mean command ~ -A q = (0.02, -0.01)
    np.testing.assert_allclose(np.mean(cmds[True], axis=0), [0.02, -0.01], atol=0.005)
