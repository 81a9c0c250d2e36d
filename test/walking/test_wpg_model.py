"""Unit checks of the model (1), the prediction matrices, geometry helpers and swing curves."""

from humanoid_vs_ros.robot.profiles import load_profile
from humanoid_vs_ros.walking import footsteps as fs
from humanoid_vs_ros.walking import gait, lipm, swing
import numpy as np
import pytest
from scipy.linalg import expm
from scipy.spatial import Delaunay
import wpg_checks as chk

NAO = load_profile('nao')
GRAVITY = 9.81  # m/s^2


def test_transition_is_exact_discretisation_of_triple_integrator():
    T = 0.1
    Ac = np.zeros((4, 4))
    Ac[0, 1] = Ac[1, 2] = Ac[2, 3] = 1.0   # augmented with the constant jerk
    E = expm(Ac * T)
    A, B = lipm.transition(T)
    assert np.allclose(A, E[:3, :3], atol=1e-14)
    assert np.allclose(B, E[:3, 3], atol=1e-14)


def test_prediction_matrices_match_recursion():
    rng = np.random.default_rng(3)
    T, N, h, g = 0.1, 16, NAO.walking['com_height'], GRAVITY
    P = lipm.prediction_matrices(T, N, h, g)
    x0 = rng.normal(size=3)
    u = rng.normal(size=N)
    A, B = lipm.transition(T)
    x = x0.copy()
    for i in range(N):
        x = A @ x + B * u[i]
        assert P.pos_s[i] @ x0 + P.pos_u[i] @ u == pytest.approx(x[0])
        assert P.vel_s[i] @ x0 + P.vel_u[i] @ u == pytest.approx(x[1])
        assert P.acc_s[i] @ x0 + P.acc_u[i] @ u == pytest.approx(x[2])
        assert P.zmp_s[i] @ x0 + P.zmp_u[i] @ u == pytest.approx(x[0] - h / g * x[2])


def test_shared_support_rectangle_inside_both_feet():
    x0, x1, y0, y1 = fs.support_rectangle(NAO.foot_outline_left, 0.0)
    for side in ('left', 'right'):
        a0, a1, b0, b1 = chk.outline(side)
        assert a0 <= x0 < x1 <= a1 and b0 <= y0 < y1 <= b1
    assert (x1 - x0) == pytest.approx(0.157)


def test_zonotope_rows_equal_hull_of_two_rectangles():
    rng = np.random.default_rng(5)
    rect = fs.support_rectangle(NAO.foot_outline_left, 0.01)
    for _ in range(5):
        yaw = rng.uniform(-np.pi, np.pi)
        ca = rng.normal(size=2) * 0.1
        cb = ca + fs.rotation(yaw) @ np.array([rng.uniform(-0.05, 0.08), rng.uniform(0.09, 0.16)])
        n, lo, hi = gait._zonotope_rows(yaw, cb - ca, rect)
        n, lo, hi = np.reshape(n, (4, 2)), np.array(lo), np.array(hi)
        local = np.array([[rect[0], rect[2]], [rect[1], rect[2]], [rect[1], rect[3]],
                          [rect[0], rect[3]]]) @ fs.rotation(yaw).T
        hull = Delaunay(np.vstack([ca + local, cb + local]))
        pts = ca + rng.uniform(-0.3, 0.3, size=(4000, 2))
        proj = (pts - ca) @ n.T
        inside_rows = np.all((proj >= lo - 1e-12) & (proj <= hi + 1e-12), axis=1)
        assert np.array_equal(inside_rows, hull.find_simplex(pts) >= 0)


def test_plan_yaw_respects_turn_limit():
    assert fs.plan_yaw(0.0, 0.3, 0.5) == pytest.approx(0.3)
    assert fs.plan_yaw(0.0, 2.0, 0.5) == pytest.approx(0.5)
    assert fs.plan_yaw(3.0, -3.0, 0.5) == pytest.approx(3.0 + (2 * np.pi - 6.0))


def test_saturation_keeps_steady_steps_inside_limits():
    """Steady steps of a constant twist (computed here by integration) fit the step box."""
    from humanoid_vs_ros.walking.params import WPGParams
    p = WPGParams()
    rng = np.random.default_rng(11)
    for _ in range(50):
        v = rng.uniform([-0.3, -0.2, -1.5], [0.3, 0.2, 1.5])
        vs, changed = p.limits.saturate(v)
        assert changed == (not np.allclose(vs, v))
        ts = p.step_period
        # trunk displacement over one step, integrated numerically
        t = np.linspace(0.0, ts, 2001)
        th = vs[2] * t
        vel = np.stack([np.cos(th) * vs[0] - np.sin(th) * vs[1],
                        np.sin(th) * vs[0] + np.cos(th) * vs[1]], 1)
        d = np.trapezoid(vel, t, axis=0)
        half = p.foot_spacing / 2
        phi = vs[2] * ts
        for sign in (1, -1):
            fwd = d[0] - sign * np.sin(phi) * half
            assert p.step_forward_min - 1e-9 <= fwd <= p.step_forward_max + 1e-9
        assert abs(d[1]) <= (p.step_lateral_max - p.step_lateral_min) / 2 + 1e-9
        assert abs(phi) <= p.step_turn_max + 1e-12
    within = (0.05, 0.02, 0.2)
    assert np.allclose(p.limits.saturate(within)[0], within)
    assert not p.limits.saturate(within)[1]


def test_quintic_boundary_conditions_by_finite_differences():
    q = swing.quintic_to_rest(1.0, 0.4, [0.1, -0.2], [0.3, 0.0], [1.0, -2.0], [0.2, 0.1])
    for t, expect in ((1.0, ([0.1, -0.2], [0.3, 0.0], [1.0, -2.0])),
                      (1.4, ([0.2, 0.1], [0.0, 0.0], [0.0, 0.0]))):
        pos, vel, acc = q.evaluate(t)
        assert np.allclose(pos, expect[0]) and np.allclose(vel, expect[1], atol=1e-9)
        assert np.allclose(acc, expect[2], atol=1e-8)
    eps = 1e-6
    p0, v0, a0 = q.evaluate(1.2)
    pp, vp, _ = q.evaluate(1.2 + eps)
    pm, vm, _ = q.evaluate(1.2 - eps)
    assert np.allclose((pp - pm) / (2 * eps), v0, atol=1e-6)
    assert np.allclose((vp - vm) / (2 * eps), a0, atol=1e-5)


def test_lift_height_profile():
    h = 0.02
    assert swing.lift_height(0.0, h) == 0.0 and swing.lift_height(1.0, h) == 0.0
    assert swing.lift_height(0.5, h) == pytest.approx(h)
    s = np.linspace(0, 1, 101)
    z = np.array([swing.lift_height(x, h) for x in s])
    assert np.all(z <= h + 1e-15) and np.all(z >= 0)
    assert z[1] < 1e-4 and z[-2] < 1e-4   # flat lift-off and touchdown (zero slope)
