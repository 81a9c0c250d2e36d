# Copyright 2026 humanoid_vs_ros maintainers. BSD-3-Clause.
"""
Task functions (8), (11), (16), (20) and their interaction matrices, by finite differences.

The task homography is computed here independently of eq. (10): from projected 3D points of the
plane with a DLT, then the pose is moved with an exact SE(3)
exponential. The finite difference of e must match +L nu (eye-in-hand, eq. (6)) or -L nu
(eye-to-hand, eq. (13)), which pins the signs of both configurations.
"""

from humanoid_vs_ros.core.homography import (decompose_homography, homography_from_pose,
                                             scale_euclidean)
from humanoid_vs_ros.core.spatial import (pose_matrix, rotation_to_theta_u, se3_exp,
                                          theta_u_to_rotation)
from humanoid_vs_ros.core.task_functions import (eye_to_hand_robot_pose, ibvs_error,
                                                 ibvs_interaction_at_goal, ibvs_interaction_matrix,
                                                 metric_translation, pbvs_error,
                                                 pbvs_interaction_matrix)
import numpy as np
import pytest

# Target plane (a poster) in the target camera frame F*: z = 1.5 m, facing the camera.
N_STAR = np.array([0.0, 0.0, 1.0])
D_STAR = 1.5
PLANE_PTS_STAR = np.array([[x, y, D_STAR] for x in (-0.4, -0.1, 0.2, 0.4)
                           for y in (-0.3, 0.0, 0.3)])


def _dlt_homography(X_from, X_to):
    """Direct linear transform (SVD null vector) from >= 4 point pairs, in float64."""
    a = X_from[:, :2] / X_from[:, 2:]
    b = X_to[:, :2] / X_to[:, 2:]
    rows = []
    for (x, y), (u, v) in zip(a, b):
        rows.append([x, y, 1, 0, 0, 0, -u * x, -u * y, -u])
        rows.append([0, 0, 0, x, y, 1, -v * x, -v * y, -v])
    return scale_euclidean(np.linalg.svd(np.array(rows))[2][-1].reshape(3, 3))


def _eye_in_hand_task_h(T_star_cur):
    """Return the current -> target homography from the plane points (T_star_cur: F in F*)."""
    X_cur = (PLANE_PTS_STAR - T_star_cur[:3, 3]) @ T_star_cur[:3, :3]
    return _dlt_homography(X_cur, PLANE_PTS_STAR)


def _random_pose(rng, rot=0.15, trans=0.2):
    return pose_matrix(theta_u_to_rotation(rng.normal(size=3) * rot), rng.normal(size=3) * trans)


def test_ibvs_error_is_zero_iff_homography_is_identity():
    m_star = np.array([0.05, -0.02, 1.0])
    np.testing.assert_array_equal(ibvs_error(np.eye(3), m_star), np.zeros(6))
    rng = np.random.default_rng(0)
    for _ in range(200):
        T = _random_pose(rng, rot=0.05, trans=0.05)
        H = _eye_in_hand_task_h(T)
        assert np.linalg.norm(ibvs_error(H, m_star)) > 1e-6
        assert np.linalg.norm(H - np.eye(3)) > 1e-6


@pytest.mark.parametrize('seed', range(5))
def test_ibvs_eye_in_hand_finite_difference(seed):
    rng = np.random.default_rng(seed)
    T = _random_pose(rng)
    nu = rng.normal(size=6) * [0.1, 0.1, 0.1, 0.2, 0.2, 0.2]
    m_star = PLANE_PTS_STAR[4] / PLANE_PTS_STAR[4, 2]
    dt = 1e-5
    e_plus = ibvs_error(_eye_in_hand_task_h(T @ se3_exp(nu * dt)), m_star)
    e_minus = ibvs_error(_eye_in_hand_task_h(T @ se3_exp(-nu * dt)), m_star)
    H = _eye_in_hand_task_h(T)
    n_cur = T[:3, :3].T @ N_STAR
    d_cur = D_STAR - N_STAR @ T[:3, 3]
    L = ibvs_interaction_matrix(H, n_cur / d_cur, m_star)
    np.testing.assert_allclose((e_plus - e_minus) / (2 * dt), L @ nu, atol=1e-6)


@pytest.mark.parametrize('seed', range(5))
def test_pbvs_eye_in_hand_finite_difference(seed):
    rng = np.random.default_rng(seed)
    T = _random_pose(rng, rot=0.5)
    nu = rng.normal(size=6) * 0.2
    dt = 1e-6
    e = [pbvs_error(Tk[:3, :3], Tk[:3, 3]) for Tk in (T @ se3_exp(nu * dt), T @ se3_exp(-nu * dt))]
    L = pbvs_interaction_matrix(T[:3, :3])
    np.testing.assert_allclose((e[0] - e[1]) / (2 * dt), L @ nu, atol=1e-6)


def _eye_to_hand_setup(rng):
    """Return a pattern, desired and current robot poses seen by a fixed camera C looking down."""
    pattern = np.array([[x, y, 0.0] for x in (-0.1, 0.0, 0.1) for y in (-0.07, 0.0, 0.07)])
    T_c_des = pose_matrix(theta_u_to_rotation([np.pi, 0, 0]), [0.0, 0.0, 2.0])
    T_c_cur = pose_matrix(theta_u_to_rotation([0, 0, rng.normal() * 0.4]) @ T_c_des[:3, :3],
                          T_c_des[:3, 3] + np.r_[rng.normal(size=2) * 0.4, 0.0])
    return pattern, T_c_des, T_c_cur


def _transform(T, P):
    return P @ T[:3, :3].T + T[:3, 3]


@pytest.mark.parametrize('seed', range(5))
def test_eye_to_hand_finite_differences_have_the_opposite_sign(seed):
    rng = np.random.default_rng(seed)
    pattern, T_c_des, T_c_cur = _eye_to_hand_setup(rng)
    nu = rng.normal(size=6) * 0.1  # robot spatial twist expressed in C
    dt = 1e-6
    X_des = _transform(T_c_des, pattern)
    m_star = X_des[4] / X_des[4, 2]

    def tasks(T_cur):
        H_bar = _dlt_homography(_transform(T_cur, pattern), X_des)  # current -> desired
        T_bar = T_c_des @ np.linalg.inv(T_cur)                      # X_des = R_bar X_cur + t_bar
        return ibvs_error(H_bar, m_star), pbvs_error(T_bar[:3, :3], T_bar[:3, 3]), H_bar, T_bar

    ib_p, pb_p, _, _ = tasks(se3_exp(nu * dt) @ T_c_cur)
    ib_m, pb_m, _, _ = tasks(se3_exp(-nu * dt) @ T_c_cur)
    _, _, H_bar, T_bar = tasks(T_c_cur)
    # Current pattern plane in C: n^T X = d.
    n_cur = T_c_cur[:3, :3] @ [0.0, 0.0, 1.0]
    d_cur = float(n_cur @ T_c_cur[:3, 3])
    L_ib = ibvs_interaction_matrix(H_bar, n_cur / d_cur, m_star)
    L_pb = pbvs_interaction_matrix(T_bar[:3, :3])
    np.testing.assert_allclose((ib_p - ib_m) / (2 * dt), -L_ib @ nu, atol=1e-6)
    np.testing.assert_allclose((pb_p - pb_m) / (2 * dt), -L_pb @ nu, atol=1e-6)


def test_eye_to_hand_pose_recovery_eq18():
    rng = np.random.default_rng(7)
    _, T_c_des, T_c_cur = _eye_to_hand_setup(rng)
    T_bar = T_c_des @ np.linalg.inv(T_c_cur)
    R, t = eye_to_hand_robot_pose(T_bar[:3, :3], T_bar[:3, 3], T_c_des[:3, :3], T_c_des[:3, 3])
    np.testing.assert_allclose(R, T_c_cur[:3, :3], atol=1e-12)
    np.testing.assert_allclose(t, T_c_cur[:3, 3], atol=1e-12)


def test_metric_translation_from_decomposition():
    rng = np.random.default_rng(3)
    T = _random_pose(rng, rot=0.05, trans=0.3)  # pose of F in F*
    H = _eye_in_hand_task_h(T)
    dec = decompose_homography(H, normal_prior=T[:3, :3].T @ N_STAR)
    np.testing.assert_allclose(dec.R, T[:3, :3], atol=1e-8)
    np.testing.assert_allclose(metric_translation(dec, D_STAR), T[:3, 3], atol=1e-8)
    e = pbvs_error(dec.R, metric_translation(dec, D_STAR))
    np.testing.assert_allclose(e[3:], rotation_to_theta_u(T[:3, :3]), atol=1e-8)


def test_interaction_at_goal_is_the_limit_of_the_exact_matrix():
    m_star = np.array([0.1, -0.05, 1.0])
    nd = N_STAR / D_STAR
    L0 = ibvs_interaction_at_goal(nd, m_star)
    # Closed form at H = I: [[(n.m*/d) I, -[m*]x], [[n]x / d, 2 I]] (independent expression).
    expected = np.zeros((6, 6))
    expected[:3, :3] = np.eye(3) * (nd @ m_star)
    expected[:3, 3:] = -np.array([[0, -1, -0.05], [1, 0, -0.1], [0.05, 0.1, 0]])
    expected[3:, :3] = np.array([[0, -nd[2], nd[1]], [nd[2], 0, -nd[0]], [-nd[1], nd[0], 0]])
    expected[3:, 3:] = 2 * np.eye(3)
    np.testing.assert_allclose(L0, expected, atol=1e-12)
    # The eq. (10) homography of a small motion gives nearly the same matrix.
    H = homography_from_pose(theta_u_to_rotation([1e-4, 0, 0]), [1e-4, 0, 0], N_STAR, D_STAR)
    np.testing.assert_allclose(ibvs_interaction_matrix(H, nd, m_star), L0, atol=1e-3)
