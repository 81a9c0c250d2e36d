"""
30 s walking runs of the generator over reference schedules (acceptance tests).

Every check is against an independent computation: NAO foot outlines and scipy hulls for the
ZMP, the NAO step table for footsteps, numpy integrals of the reference for velocity and yaw,
``p = c x`` with ``c`` written out here, and a fine RK4 cart-table integration for the dynamics.
"""

from humanoid_vs_ros.robot.profiles import load_profile
from humanoid_vs_ros.walking import WalkingPatternGenerator, WPGStatus
import numpy as np
import pytest
import wpg_checks as chk

NAO = load_profile('nao')
GRAVITY = 9.81  # m/s^2

SCHEDULES = {  # (t_start, t_end, (vx, vy, wz)); 30 s each, walking segments of 6 s
    'straight_lateral_turn_combined': [
        (0.0, 1.0, (0.0, 0.0, 0.0)),
        (1.0, 7.0, (0.1, 0.0, 0.0)),
        (7.0, 13.0, (0.0, 0.04, 0.0)),
        (13.0, 19.0, (0.0, 0.0, 0.3)),
        (19.0, 25.0, (0.05, 0.02, 0.2)),
        (25.0, 30.0, (0.0, 0.0, 0.0)),
    ],
    'diagonal_backward_combined': [
        (0.0, 1.0, (0.0, 0.0, 0.0)),
        (1.0, 7.0, (0.05, 0.02, 0.0)),
        (7.0, 13.0, (-0.04, 0.0, 0.0)),
        (13.0, 19.0, (0.06, 0.0, 0.2)),
        (19.0, 25.0, (0.0, -0.03, -0.3)),
        (25.0, 30.0, (0.0, 0.0, 0.0)),
    ],
}
# Steady window: the last three gait cycles (2 steps each) of a segment, 4.2 s >= 4 s, so the
# lateral sway (one period per gait cycle) cancels in the mean instead of aliasing into it.
WINDOW = 3 * 2 * (0.5 + 0.2)


def _schedule(segments):
    def f(t):
        for t0, t1, v in segments:
            if t0 <= t < t1:
                return v
        return (0.0, 0.0, 0.0)
    return f


@pytest.fixture(scope='module', params=sorted(SCHEDULES))
def walk(request):
    gen = WalkingPatternGenerator()
    assert WINDOW == pytest.approx(6 * gen.params.step_period)
    samples, statuses, plans, refs = chk.run(gen, _schedule(SCHEDULES[request.param]), 30.0)
    return gen, samples, statuses, plans, refs, SCHEDULES[request.param]


def test_statuses_ok(walk):
    gen, samples, statuses, plans, refs, segments = walk
    assert set(statuses) == {WPGStatus.OK}
    for s in samples:
        for arr in (s.com_pos, s.com_vel, s.com_acc, s.zmp, s.left_foot, s.right_foot):
            assert np.all(np.isfinite(arr))


def test_zmp_inside_support_polygon(walk):
    gen, samples, *_ = walk
    worst, worst_k, tol = chk.zmp_violations(gen, samples)
    assert worst_k >= -1e-6, f'ZMP outside polygon minus margin at a sampling instant: {worst_k}'
    assert worst >= -tol - 1e-6, f'ZMP {worst} outside by more than the intersample bound {tol}'
    assert tol < gen.params.zmp_margin  # so the ZMP never leaves the real foot outline


def test_footsteps_in_feasible_region(walk):
    gen, *_ = walk
    steps = chk.step_feasible(gen.landed_footsteps)
    assert len(steps) > 30
    bad = [f for f, ok in steps if not ok]
    assert not bad, bad[:3]


def _yaw_integral(refs, dt):
    return np.concatenate([[0.0], np.cumsum(refs[:, 2] * dt)])


def test_mean_velocity_tracks_reference(walk):
    gen, samples, statuses, plans, refs, segments = walk
    dt = gen.params.control_period
    com = np.array([[0.0, 0.0]] + [s.com_pos[:2] for s in samples])  # index k = time k dt
    com[0] = samples[0].com_pos[:2]
    yaw = _yaw_integral(refs, dt)
    for t0, t1, v in segments[1:-1]:
        k0, k1 = int(round((t1 - WINDOW) / dt)), int(round(t1 / dt))
        mean = (com[k1] - com[k0]) / WINDOW
        th = yaw[k0:k1]
        ref_world = np.stack([np.cos(th) * v[0] - np.sin(th) * v[1],
                              np.sin(th) * v[0] + np.cos(th) * v[1]], 1).mean(0)
        tol = max(0.1 * np.linalg.norm(ref_world), 0.01)
        assert np.linalg.norm(mean - ref_world) <= tol, (v, mean, ref_world)


def test_yaw_follows_integral_of_omega(walk):
    gen, samples, statuses, plans, refs, segments = walk
    dt = gen.params.control_period
    yaw = _yaw_integral(refs, dt)
    trunk = np.array([s.trunk_yaw for s in samples])
    assert np.max(np.abs(trunk - yaw[1:])) < 1e-9
    # Footsteps landing while omega is steady take the integrated yaw at their landing time.
    steady = [(t1 - WINDOW, t1) for t0, t1, v in segments[1:-1]]
    checked = 0
    for step in gen.landed_footsteps:
        f = step.footstep
        if any(a <= f.t_land <= b for a, b in steady):
            k = int(round(f.t_land / dt))
            assert abs(f.yaw - yaw[k]) < 1e-6
            checked += 1
    assert checked > 10
    total = yaw[-1]
    assert total == pytest.approx(sum((t1 - t0) * v[2] for t0, t1, v in segments))
    feet_yaw = [samples[-1].left_foot[3], samples[-1].right_foot[3]]
    assert np.all(np.abs(np.array(feet_yaw) - total) <= NAO.walking['step_turn_max'])


def test_planned_zmp_is_c_times_state(walk):
    gen, samples, statuses, plans, refs, segments = walk
    c = np.array([1.0, 0.0, -NAO.walking['com_height'] / GRAVITY])
    tps = gen.params.ticks_per_sample
    for s in samples:
        state = np.stack([s.com_pos[:2], s.com_vel[:2], s.com_acc[:2]])
        assert np.allclose(c @ state, s.zmp, atol=1e-12)
    for j, plan in enumerate(plans[:-1]):
        state = np.stack([plan.com_pos, plan.com_vel, plan.com_acc], 1)  # (N, 3, 2)
        assert np.allclose(np.einsum('k,nkd->nd', c, state), plan.zmp, atol=1e-12)
        executed = samples[(j + 1) * tps - 1]  # the control sample at the plan's first instant
        assert executed.t == pytest.approx(plan.times[0])
        assert np.allclose(executed.zmp, plan.zmp[0], atol=1e-9)
        assert np.allclose(executed.com_pos[:2], plan.com_pos[0], atol=1e-9)


def test_cart_table_reproduces_planned_com(walk):
    """RK4 (0.5 ms) of x'' = g/h (x - p) driven by the planned ZMP, over whole horizons."""
    gen, samples, statuses, plans, refs, segments = walk
    h, g = NAO.walking['com_height'], GRAVITY
    T = gen.params.sampling_period
    sub = 200
    for plan in plans[20::37]:
        t_plan = plan.t
        k = int(round(t_plan / gen.params.control_period))
        start = samples[k - 1] if k > 0 else samples[0]
        assert start.t == pytest.approx(t_plan)
        # Planned state at the samples (start + previews), jerk per interval from accelerations.
        pos = np.vstack([start.com_pos[:2], plan.com_pos])
        vel = np.vstack([start.com_vel[:2], plan.com_vel])
        acc = np.vstack([start.com_acc[:2], plan.com_acc])
        jerk = np.diff(acc, axis=0) / T

        def zmp_at(tau):
            i = min(int(tau // T), len(jerk) - 1)
            s = tau - i * T
            c = pos[i] + vel[i] * s + acc[i] * s * s / 2 + jerk[i] * s ** 3 / 6
            a = acc[i] + jerk[i] * s
            return c - h / g * a

        x, v = pos[0].copy(), vel[0].copy()
        dt = T / sub
        err = 0.0
        for i in range(len(jerk)):
            for q in range(sub):
                tau = (i * sub + q) * dt

                def f(tt, xx, vv):
                    return vv, g / h * (xx - zmp_at(tt))
                k1 = f(tau, x, v)
                k2 = f(tau + dt / 2, x + dt / 2 * k1[0], v + dt / 2 * k1[1])
                k3 = f(tau + dt / 2, x + dt / 2 * k2[0], v + dt / 2 * k2[1])
                k4 = f(tau + dt, x + dt * k3[0], v + dt * k3[1])
                x = x + dt / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0])
                v = v + dt / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
            err = max(err, float(np.max(np.abs(x - pos[i + 1]))))
        assert err < 0.01
