# Copyright 2026 humanoid_vs_ros maintainers. BSD-3-Clause.
"""Obstacle hierarchy (32)-(40) and the proof's identities (47)-(52), checked numerically."""

from humanoid_vs_ros.core import hierarchy as hi
from humanoid_vs_ros.core.control_laws import Configuration
from humanoid_vs_ros.errors import DegenerateGeometryError, InvalidParameterError
import numpy as np
import pytest


def _random_case(rng):
    J_v = rng.normal(size=(6, 6)) + 3 * np.eye(6)
    e = rng.normal(size=6)
    p_obs = rng.normal(size=2) * 0.4
    return J_v, e, hi.obstacle_task(p_obs, 0.5)


def test_obstacle_task_eq32_to_37_against_finite_differences():
    rng = np.random.default_rng(0)
    p_obs = np.array([0.6, -0.3])
    task = hi.obstacle_task(p_obs, 0.5)
    assert task.distance == pytest.approx(np.hypot(0.6, 0.3))
    assert task.e_o == pytest.approx(np.hypot(0.6, 0.3) - 0.5)
    # e_o_dot = J_o nu: move the robot (origin of m) by v dt, the obstacle stays put in the world.
    nu = rng.normal(size=6)
    dt = 1e-7
    d_plus = np.linalg.norm(nu[:2] * dt - p_obs)
    d_minus = np.linalg.norm(-nu[:2] * dt - p_obs)
    assert (task.J_o @ nu)[0] == pytest.approx((d_plus - d_minus) / (2 * dt), rel=1e-6)
    np.testing.assert_allclose(task.Q_o @ task.Q_o, task.Q_o, atol=1e-15)


@pytest.mark.parametrize('config', list(Configuration))
def test_hierarchical_law_eq38_priority_and_null_space(config):
    rng = np.random.default_rng(1)
    for _ in range(50):
        J_v, e, task = _random_case(rng)
        nu = hi.hierarchical_law(e, J_v, task, 0.7, 0.4, config)
        assert (task.J_o @ nu)[0] == pytest.approx(-0.7 * task.e_o, abs=1e-12)
        nu_o = -0.7 * task.J_o.T[:, 0] * task.e_o
        assert (task.J_o @ (nu - nu_o))[0] == pytest.approx(0.0, abs=1e-12)
        # The visual task is met as well as the primary task allows: least-squares residual
        # of J_v nu = -/+ lambda e over the null space of J_o (compare with lstsq on a basis of
        # it).
        basis = np.linalg.svd(task.Q_o)[0][:, :5]
        target = config.sign * 0.4 * e - J_v @ nu_o
        z = np.linalg.lstsq(J_v @ basis, target, rcond=None)[0]
        np.testing.assert_allclose(nu - nu_o, basis @ z, atol=1e-10)


def test_identities_47_49_50():
    rng = np.random.default_rng(2)
    for _ in range(50):
        J_v, _, task = _random_case(rng)
        J_o, Q_o = task.J_o, task.Q_o
        J_o_pinv = np.linalg.pinv(J_o)
        # (47): J_o (L_hat Q_o)^+ = J_o Q_o L_hat^-1 (both vanish).
        np.testing.assert_allclose(J_o @ np.linalg.pinv(J_v @ Q_o, rcond=1e-10), 0, atol=1e-12)
        np.testing.assert_allclose(J_o @ Q_o @ np.linalg.inv(J_v), 0, atol=1e-12)
        # (49): J_o J_o^+ = J_o J_o^T = 1; (50): J_o Q_o = 0.
        assert (J_o @ J_o_pinv)[0, 0] == pytest.approx(1.0)
        assert (J_o @ J_o.T)[0, 0] == pytest.approx(1.0)
        np.testing.assert_allclose(J_o @ Q_o, 0, atol=1e-15)


def test_identity_48_holds_only_in_the_null_space():
    """
    (48) as printed, L_s (L_hat Q_o)^+ = L_s L_hat^-1, cannot hold (rank 5 vs rank 6).

    What does hold, for L_hat orthogonal up to scale (e.g. the identity of eq. (12)), is
    (L_hat Q_o)^+ = Q_o L_hat^-1, i.e. (48) restricted to the null space of J_o.
    """
    rng = np.random.default_rng(3)
    _, _, task = _random_case(rng)
    Q_o = task.Q_o
    L_s = rng.normal(size=(6, 6)) + 3 * np.eye(6)
    for L_hat in (np.eye(6), 2.5 * np.linalg.qr(rng.normal(size=(6, 6)))[0]):
        lhs = L_s @ np.linalg.pinv(L_hat @ Q_o, rcond=1e-10)
        assert np.linalg.matrix_rank(lhs, tol=1e-9) == 5
        assert not np.allclose(lhs, L_s @ np.linalg.inv(L_hat), atol=1e-3)
        np.testing.assert_allclose(lhs, L_s @ Q_o @ np.linalg.inv(L_hat), atol=1e-10)


def _closed_loop_matrix(task, L_s, J_v, h_t, config, lambda_o=0.7, lambda_v=0.3):
    """Return A (7, 7) with e'_dot = A e' under eq. (39), column by column from the law itself."""
    A = np.zeros((7, 7))
    for k in range(7):
        ep = np.zeros(7)
        ep[k] = 1.0
        tk = hi.ObstacleTask(task.distance, ep[0], task.g_o, task.J_o, task.Q_o)
        nu = hi.smooth_transition_law(ep[1:], J_v, tk, lambda_o, lambda_v, h_t, config)
        A[0, k] = (task.J_o @ nu)[0]
        A[1:, k] = -config.sign * L_s @ nu  # e_dot = +L nu eye-in-hand, -L nu eye-to-hand
    return A


@pytest.mark.parametrize('config', list(Configuration))
def test_matrix_m_eq52(config):
    """
    V_dot = -e'^T M e' (44): the first row of M (M_a, M_b of (51)) holds for every h_t.

    The whole of (52) holds at h_t = 0. For h_t > 0 the true closed loop (with L_hat = L_s = I,
    where the paper's identities are most favourable) has M_c = +/- lambda_o h_t J_o^T and
    M_d = lambda_v (I - h_t J_o^T J_o): the visual error along J_o is traded for the obstacle task,
    which the paper's M_c = 0 omits. The obstacle error still decays (M_a > 0) and, once h_t
    returns to 0, (52) holds again.
    """
    rng = np.random.default_rng(4)
    _, _, task = _random_case(rng)
    I6 = np.eye(6)
    for h_t in (0.0, 0.3, 1.0):
        A = _closed_loop_matrix(task, I6, I6, h_t, config)
        M = hi.transition_matrix_m(task, I6, I6, 0.7, 0.3, h_t, config)
        np.testing.assert_allclose(-A[0], M[0], atol=1e-12)
        # M_c = +/- lambda_o h_t J_o^T (upper sign eye-in-hand).
        np.testing.assert_allclose(-A[1:, 0], -config.sign * 0.7 * h_t * task.J_o.T[:, 0],
                                   atol=1e-12)
        np.testing.assert_allclose(-A[1:, 1:], 0.3 * (I6 - h_t * task.J_o.T @ task.J_o),
                                   atol=1e-12)
        if h_t == 0.0:
            np.testing.assert_allclose(-A, M, atol=1e-12)
    # With a general L_s = L_hat, the first row still matches (51) exactly.
    L = rng.normal(size=(6, 6)) + 3 * I6
    for h_t in (0.0, 0.6, 1.0):
        A = _closed_loop_matrix(task, L, L, h_t, config)
        M = hi.transition_matrix_m(task, L, L, 0.7, 0.3, h_t, config)
        np.testing.assert_allclose(-A[0], M[0], atol=1e-10)


@pytest.mark.parametrize('config', list(Configuration))
def test_smooth_law_is_continuous_at_activation_and_switching_jumps(config):
    rng = np.random.default_rng(5)
    J_v, e, _ = _random_case(rng)
    task = hi.obstacle_task(np.array([0.45, 0.1]), 0.5)  # just inside the circle: e_o < 0
    lam = 0.3
    nu_visual = hi.visual_law(e, J_v, lam, config)
    nu_smooth0 = hi.smooth_transition_law(e, J_v, task, 0.7, lam, 0.0, config)
    nu_switch = hi.hierarchical_law(e, J_v, task, 0.7, lam, config)
    jump_smooth = np.linalg.norm(nu_smooth0 - nu_visual)
    jump_switch = np.linalg.norm(nu_switch - nu_visual)
    assert jump_smooth < 1e-12
    assert jump_switch > 1e-3
    # At h_t = 1 the smooth law is the hierarchical law (38).
    np.testing.assert_allclose(hi.smooth_transition_law(e, J_v, task, 0.7, lam, 1.0, config),
                               nu_switch, atol=1e-12)


def test_obstacle_task_bad_input():
    with pytest.raises(DegenerateGeometryError, match='coincide'):
        hi.obstacle_task([0.0, 0.0], 0.5)
    with pytest.raises(InvalidParameterError, match='d_s'):
        hi.obstacle_task([1.0, 0.0], 0.0)
    with pytest.raises(ValueError, match='NaN'):
        hi.obstacle_task([np.nan, 0.0], 0.5)


@pytest.mark.parametrize('config', list(Configuration))
def test_slide_law_two_row_priority_null_space_and_continuity(config):
    """Two-row obstacle task (beyond the paper): rows met exactly, visual task by least squares."""
    rng = np.random.default_rng(7)
    for _ in range(30):
        J_v, e, task = _random_case(rng)
        side = float(rng.choice([-1.0, 1.0]))
        t_o = hi.slide_tangent(task, side)
        v_t = float(rng.normal()) * 0.05
        nu = hi.slide_law(e, J_v, task, t_o, v_t, 0.7, 0.4, 1.0, config)
        np.testing.assert_allclose(nu[:2] @ task.g_o, -0.7 * task.e_o, atol=1e-12)
        np.testing.assert_allclose(nu[:2] @ t_o, v_t, atol=1e-12)
        # the rest minimises |J_v nu -/+ lambda e| over the 4 free components (basis: e_3..e_6)
        nu_o = np.r_[-0.7 * task.e_o * task.g_o + v_t * t_o, np.zeros(4)]
        basis = np.eye(6)[:, 2:]
        z = np.linalg.lstsq(J_v @ basis, config.sign * 0.4 * e - J_v @ nu_o, rcond=None)[0]
        np.testing.assert_allclose(nu, nu_o + basis @ z, atol=1e-10)
        # h_t = 0: the visual law alone (solved independently)
        nu0 = hi.slide_law(e, J_v, task, t_o, v_t, 0.7, 0.4, 0.0, config)
        np.testing.assert_allclose(nu0, np.linalg.solve(J_v, config.sign * 0.4 * e), atol=1e-10)


def test_slide_tangent_keeps_the_distance_and_side_follows_the_visual_law():
    """Moving along t_o leaves x_o (33) unchanged to first order (central finite difference)."""
    p_obs = np.array([0.66, 0.07])
    task = hi.obstacle_task(p_obs, 0.5)
    for side in (1.0, -1.0):
        t_o = hi.slide_tangent(task, side)
        h = 1e-6
        rate = (np.linalg.norm(p_obs - h * t_o) - np.linalg.norm(p_obs + h * t_o)) / (2 * h)
        assert rate == pytest.approx(0.0, abs=1e-9)
        assert np.linalg.norm(t_o) == pytest.approx(1.0)
    # obstacle ahead-left: slide to the right (negative y); ahead-right: to the left; behind-left
    # (x < 0): to the right as well
    for p, lateral_sign in (((0.66, 0.07), -1), ((0.66, -0.07), 1), ((-0.3, 0.2), -1)):
        tk = hi.obstacle_task(np.array(p), 0.5)
        assert np.sign(hi.slide_tangent(tk, hi.slide_side(tk))[1]) == lateral_sign, p
    # v_t = visual tangential speed + gain * blocked approach (closed form; inside the circle)
    near = hi.obstacle_task(np.array([0.45, 0.0]), 0.5)
    t_n = hi.slide_tangent(near, 1.0)
    v = np.array([0.03, 0.01, 0, 0, 0, 0.0])
    assert hi.slide_speed(near, t_n, v, 2.0, 0.7) == pytest.approx(t_n @ v[:2] + 2.0 * 0.03)
    # outside, the approach allowed by the barrier (lambda_o e_o) is not blocked
    far = hi.obstacle_task(np.array([0.6, 0.0]), 0.5)
    t_f = hi.slide_tangent(far, 1.0)
    blocked = 0.03 - 0.7 * 0.1
    expected = t_f @ v[:2] + 2.0 * max(blocked, 0.0)
    assert hi.slide_speed(far, t_f, v, 2.0, 0.7) == pytest.approx(expected)
    with pytest.raises(ValueError):
        hi.slide_tangent(task, 0.5)


def test_barrier_error_closed_loop_against_piecewise_closed_form():
    """
    Robot walking straight at an obstacle at constant speed a, obstacle task at h_t = 1.

    Closed form: x_o(t) = x0 - a t until e_o = a / lambda_o, then e_o decays as
    exp(-lambda_o (t - t1)); the robot never enters the circle. Integrated here with the
    smooth law (39) at h_t = 1 and the barrier error, semi-analytically per step.
    """
    d_s, lam_o, a, x0 = 0.5, 0.7, 0.05, 1.0
    J_v, e_vis = np.eye(6), np.array([-a, 0, 0, 0, 0, 0.0]) / 0.1  # visual law: v_x = a
    t1 = (x0 - d_s - a / lam_o) / a
    dt, x, t = 1e-2, x0, 0.0
    xs, expected = [], []
    while t < 12.0:
        task = hi.obstacle_task(np.array([x, 0.0]), d_s)
        nu_vis = hi.visual_law(e_vis, J_v, 0.1, Configuration.EYE_IN_HAND)
        assert nu_vis[0] == pytest.approx(a)
        eff = hi.barrier_error(task, nu_vis, lam_o)
        used = hi.ObstacleTask(task.distance, eff, task.g_o, task.J_o, task.Q_o)
        nu = hi.smooth_transition_law(e_vis, J_v, used, lam_o, 0.1, 1.0,
                                      Configuration.EYE_IN_HAND)
        x -= nu[0] * dt
        t += dt
        xs.append(x)
        expected.append(x0 - a * t if t <= t1 else d_s + a / lam_o * np.exp(-lam_o * (t - t1)))
    np.testing.assert_allclose(xs, expected, atol=1e-3)  # Euler, dt = 10 ms
    assert min(xs) > d_s and t > t1 + 3.0
    # inside the circle the barrier error is e_o itself (pushed out at lambda_o)
    inside = hi.obstacle_task(np.array([0.4, 0.0]), d_s)
    assert hi.barrier_error(inside, np.zeros(6), lam_o) == pytest.approx(-0.1)
