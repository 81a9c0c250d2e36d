# Copyright 2026 humanoid_vs_ros maintainers. BSD-3-Clause.
"""Control laws (7), (14), (24) in closed loop, and the twist transforms (3), (19) and (4)."""

from humanoid_vs_ros.core import tbg
from humanoid_vs_ros.core.control_laws import (Configuration, exponential_law,
                                               spatial_motion_transform, tbg_law, wpg_input)
from humanoid_vs_ros.core.spatial import pose_matrix, se3_exp, theta_u_to_rotation
from humanoid_vs_ros.core.task_functions import pbvs_error, pbvs_interaction_matrix
from humanoid_vs_ros.errors import DegenerateGeometryError, InvalidInputError
import numpy as np
import pytest


def _se3_log_small(T):
    """First-order log of a near-identity transform (enough for a finite difference)."""
    R, t = T[:3, :3], T[:3, 3]
    w = 0.5 * np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    return np.concatenate([t, w])


def test_spatial_motion_transform_eq3_rigidly_attached_camera():
    """nu_m = mT_c nu_c: the base's body twist when the rigidly attached camera moves with nu_c."""
    rng = np.random.default_rng(0)
    T_m_c = pose_matrix(theta_u_to_rotation(rng.normal(size=3)), rng.normal(size=3))
    T_c_m = np.linalg.inv(T_m_c)
    nu_c = rng.normal(size=6)
    dt = 1e-7
    T_w_c = pose_matrix(theta_u_to_rotation(rng.normal(size=3)), rng.normal(size=3))
    T_w_m0 = T_w_c @ T_c_m
    T_w_m1 = T_w_c @ se3_exp(nu_c * dt) @ T_c_m
    nu_m_fd = _se3_log_small(np.linalg.inv(T_w_m0) @ T_w_m1) / dt
    nu_m = spatial_motion_transform(T_c_m[:3, :3], T_c_m[:3, 3]) @ nu_c
    np.testing.assert_allclose(nu_m, nu_m_fd, atol=1e-5)


def test_spatial_motion_transform_eq19_fixed_camera_to_robot():
    """nu_c = FT_C nu_bar: a spatial twist given in C re-expressed as the robot's body twist."""
    rng = np.random.default_rng(1)
    T_C_F = pose_matrix(theta_u_to_rotation(rng.normal(size=3)), rng.normal(size=3))
    nu_bar = rng.normal(size=6)
    dt = 1e-7
    nu_fd = _se3_log_small(np.linalg.inv(T_C_F) @ se3_exp(nu_bar * dt) @ T_C_F) / dt
    nu = spatial_motion_transform(T_C_F[:3, :3], T_C_F[:3, 3]) @ nu_bar
    np.testing.assert_allclose(nu, nu_fd, atol=1e-5)


def test_wpg_input_eq4_selects_planar_components():
    nu = np.arange(6.0) + 1
    np.testing.assert_array_equal(wpg_input(nu), [1.0, 2.0, 6.0])


def _closed_loop_pbvs(config, law, T0, t_end, dt=2e-3):
    """Integrate the eye-in-hand camera pose (or eye-to-hand displacement) under the law."""
    T = T0.copy()
    errs = []
    for k in range(int(round(t_end / dt)) + 1):
        t = k * dt
        e = pbvs_error(T[:3, :3], T[:3, 3])
        errs.append(e)
        L = pbvs_interaction_matrix(T[:3, :3])
        # Midpoint (RK2) step of the pose under the law's twist.
        nu = law(t, e, L)
        if config is Configuration.EYE_IN_HAND:
            Th = T @ se3_exp(nu * dt / 2)
            nu = law(t + dt / 2, pbvs_error(Th[:3, :3], Th[:3, 3]),
                     pbvs_interaction_matrix(Th[:3, :3]))
            T = T @ se3_exp(nu * dt)
        else:
            # T is the displacement T_bar = T_des T_cur^-1; the robot moves by the spatial twist
            # nu.
            Th = T @ se3_exp(-nu * dt / 2)
            nu = law(t + dt / 2, pbvs_error(Th[:3, :3], Th[:3, 3]),
                     pbvs_interaction_matrix(Th[:3, :3]))
            T = T @ se3_exp(-nu * dt)
    return np.array(errs)


@pytest.mark.parametrize('config', list(Configuration))
def test_tbg_law_converges_at_tf_from_three_starts(config):
    """Closed loop with the exact L_hat: e(t) follows the closed form (31) and vanishes at tf."""
    p = tbg.TBGParams(t0=0.0, tf=4.0, delta=0.001, lambda0=0.05)
    starts = [pose_matrix(theta_u_to_rotation([0.1, -0.4, 0.3]), [0.5, -0.2, 1.0]),
              pose_matrix(theta_u_to_rotation([0.0, 0.2, 0.0]), [-0.3, 0.0, 0.4]),
              pose_matrix(theta_u_to_rotation([0.5, 0.1, -0.2]), [0.05, 0.6, -0.8])]
    for T0 in starts:
        errs = _closed_loop_pbvs(config, lambda t, e, L: tbg_law(e, L, t, p, config), T0, p.tf)
        t = np.arange(len(errs)) * 2e-3
        np.testing.assert_allclose(errs, tbg.closed_form_error(t, errs[0], p), atol=2e-5)
        assert np.linalg.norm(errs[-1]) <= p.delta / (1 + p.delta) * np.linalg.norm(errs[0]) * 1.01


def test_exponential_law_decays_exponentially():
    lam = 0.8
    T0 = pose_matrix(theta_u_to_rotation([0.2, -0.1, 0.3]), [0.4, 0.1, -0.2])
    cfg = Configuration.EYE_IN_HAND
    errs = _closed_loop_pbvs(cfg, lambda t, e, L: exponential_law(e, L, lam, cfg), T0, 3.0)
    t = np.arange(len(errs)) * 2e-3
    np.testing.assert_allclose(errs, np.exp(-lam * t)[:, None] * errs[0], atol=1e-5)


def test_laws_reject_bad_input():
    p = tbg.TBGParams()
    with pytest.raises(InvalidInputError, match='NaN'):
        tbg_law(np.full(6, np.nan), np.eye(6), 1.0, p, Configuration.EYE_IN_HAND)
    with pytest.raises(DegenerateGeometryError, match='L_hat is zero'):
        tbg_law(np.ones(6), np.zeros((6, 6)), 1.0, p, Configuration.EYE_IN_HAND)
    with pytest.raises(InvalidInputError, match='shape'):
        exponential_law(np.ones(5), np.eye(6), 0.5, Configuration.EYE_TO_HAND)
    with pytest.raises(ValueError, match='lam'):
        exponential_law(np.ones(6), np.eye(6), 0.0, Configuration.EYE_TO_HAND)
    with pytest.raises(InvalidInputError, match='t must be finite'):
        tbg_law(np.ones(6), np.eye(6), float('nan'), p, Configuration.EYE_IN_HAND)
