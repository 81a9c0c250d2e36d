"""
ServoArbiter under missing frames and lost targets: hold, predict, resume, re-anchor toward tf.

Independent checks: finite differences of the task of posed homographies (the sign of the
prediction, (6) and (13)), the closed form (31) of the TBG law (the prediction while held, the
re-anchored profile, a closed loop with 30 % dropped frames), a constant saturated twist (linear
prediction), and the peak speed of the re-anchored closed form sampled on a fine grid.
"""

import math

from humanoid_vs_ros.core import servo_task as sc
from humanoid_vs_ros.core import tbg
from humanoid_vs_ros.core.control_laws import CommandLimits, Configuration
from humanoid_vs_ros.core.hierarchy import visual_jacobian
from humanoid_vs_ros.core.prediction import predicted_error_rate
from humanoid_vs_ros.core.supervisor import ServoArbiter
from humanoid_vs_ros.core.tbg_plan import (Plan, reanchor_floor, reanchor_progress,
                                           shortest_plan)
from humanoid_vs_ros.testing.planar_servo import (base_pose, OverheadScene, PosterScene,
                                                  step_pose)
from humanoid_vs_ros.testing.synthetic import pose_pixel_homography
import numpy as np
import pytest

K = np.array([[550.0, 0.0, 320.0], [0.0, 550.0, 240.0], [0.0, 0.0, 1.0]])
DT = 0.01
WALK = np.array([0.04, -0.015, 0.0, 0.0, 0.0, 0.07])   # a walking twist nu_m (4)


def _arbiter(**p):
    base = {'law': 'tbg', 'obstacle_mode': 'none', 'tbg_duration': 10.0, 'stale_timeout': 0.25,
            'hold_time': 0.5, 'max_linear': 1.0, 'max_angular': 5.0}
    base.update(p)
    return ServoArbiter(base)


# --- the sign of the prediction: finite differences of the real task -------------------------

def test_prediction_sign_eye_in_hand_matches_finite_differences():
    """PBVS eye-in-hand, exact L_hat: e_dot of the moved head camera is -/+ J_v nu_m of (6)."""
    cfg = sc.ServoConfig(d_target=1.5)
    T_wcs = base_pose((0.0, 0.0, 0.0)) @ cfg.T_base_camera   # goal camera F*

    def task(q):
        T = np.linalg.solve(T_wcs, base_pose(q) @ cfg.T_base_camera)   # F in F*
        n_cur = T[:3, :3].T @ [0.0, 0.0, 1.0]
        G = pose_pixel_homography(K, T[:3, :3], T[:3, 3], np.array([0.0, 0.0, 1.0]), 1.5)
        return sc.servo_task(G, K, sc.ServoConfig(d_target=1.5, normal_prior=tuple(n_cur)))

    q = np.array([-0.6, 0.25, -0.2])
    out = task(q)
    J_v = visual_jacobian(out.L_hat, out.M)
    cmd = WALK[[0, 1, 5]]
    h = 1e-6
    fd = (task(step_pose(q, cmd, h)).e - task(step_pose(q, cmd, -h)).e) / (2 * h)
    np.testing.assert_allclose(predicted_error_rate(J_v, WALK, Configuration.EYE_IN_HAND), fd,
                               atol=1e-6)
    assert np.linalg.norm(fd) > 0.01


def test_prediction_sign_eye_to_hand_matches_finite_differences():
    """PBVS eye-to-hand, exact L_hat: e_dot of the moved pattern is -/+ J_v nu_m of (13)."""
    scene = OverheadScene()

    def task(q):
        return scene.servo_task(q, K)

    q = np.array([-0.4, 0.3, 0.5])
    out = task(q)
    J_v = visual_jacobian(out.L_hat, out.M)
    h = 1e-6
    fd = (task(step_pose(q, WALK[[0, 1, 5]], h)).e
          - task(step_pose(q, WALK[[0, 1, 5]], -h)).e) / (2 * h)
    np.testing.assert_allclose(predicted_error_rate(J_v, WALK, Configuration.EYE_TO_HAND), fd,
                               atol=1e-6)
    assert np.linalg.norm(fd) > 0.01


# --- hold and predict -------------------------------------------------------------------------

def test_prediction_under_a_constant_saturated_twist_is_linear():
    """Saturated at max_linear the twist is constant: the held e moves linearly, e1 + e_dot t."""
    scene = PosterScene()
    L, M = scene.L_goal(), scene.M()
    J_v = visual_jacobian(L, M)
    for config in (Configuration.EYE_IN_HAND, Configuration.EYE_TO_HAND):
        arb = _arbiter(configuration=config.value, max_linear=0.05, stale_timeout=0.02,
                       hold_time=0.6)
        e1 = J_v @ np.array([8.0, 3.0, 0.0, 0.0, 0.0, 0.0])   # a walking displacement
        arb.set_task(e1, L, M)
        cmds = [arb.step(k * DT) for k in range(50)]
        nu = cmds[0].nu_m
        assert np.hypot(nu[0], nu[1]) == pytest.approx(0.05)           # saturated
        e_dot = -config.sign * J_v @ nu                                 # (6) / (13), by hand
        for k, c in enumerate(cmds):
            np.testing.assert_allclose(c.nu_m, nu, atol=1e-12)        # constant twist
            if k * DT > 0.02 + 1e-9:
                assert c.held
                np.testing.assert_allclose(c.e, e1 + e_dot * k * DT, atol=1e-12)
            else:
                assert not c.held
                np.testing.assert_array_equal(c.e, e1)


def test_held_prediction_follows_the_tbg_closed_form():
    """With no frame after t1 the predicted e obeys e_dot = -lambda(t) e: (31) from (t1, e1)."""
    dt = 1e-3
    arb = _arbiter(stale_timeout=1e-4, hold_time=2.0)
    e1 = np.array([0.3, -0.2, 0.0, 0.0, 0.0, 0.1])    # J_v = I: nu_m = -lambda e, all walkable
    arb.set_task(e1 * 0.0 + e1, np.eye(6), np.eye(6))
    t1 = 3.0
    for k in range(int(round(t1 / dt))):            # the task is refreshed until t1
        arb.set_task(e1, np.eye(6), np.eye(6))
        arb.step(k * dt)
    prof = tbg.TBGParams(0.0, 10.0, 0.001, 0.01)
    ts, es = [], []
    for k in range(int(round(t1 / dt)), int(round((t1 + 1.9) / dt))):
        if k == int(round(t1 / dt)):
            arb.set_task(e1, np.eye(6), np.eye(6))
        c = arb.step(k * dt)
        assert not c.stopped
        ts.append(k * dt)
        es.append(c.e)
    es = np.array(es)
    ratio = tbg.closed_form_error(np.array(ts), 1.0, prof) / tbg.closed_form_error(t1, 1.0, prof)
    # explicit Euler of e_dot = -lambda e with dt = 1 ms: relative error ~ lambda^2 dt t / 2
    np.testing.assert_allclose(es, ratio[:, None] * e1, rtol=2e-3, atol=1e-9)
    assert ratio[-1] < 0.9                           # it did move


def _frames(t_end, rate=12.0, gap=None):
    """Return the ticks (int) with a frame at ``rate`` Hz on the 10 ms grid, minus ``gap``."""
    ticks = [k for k in range(int(round(t_end / DT)))
             if k == 0 or int(k * DT * rate + 1e-9) > int((k - 1) * DT * rate + 1e-9)]
    if gap:
        ticks = [k for k in ticks if not gap[0] <= k * DT < gap[1]]
    return set(ticks)


def _linear_loop(arb, t_end, frames, e0):
    """Plant e_dot = +J nu (J = I, eye-in-hand (6)) driven by ``arb``; return commands, e."""
    e = np.array(e0, float)
    cmds, errs = [], []
    for k in range(int(round(t_end / DT))):
        if k in frames:
            arb.set_task(e, np.eye(6), np.eye(6))
        c = arb.step(k * DT)
        cmds.append(c)
        errs.append(e.copy())
        nu = np.zeros(6)
        nu[[0, 1, 5]] = c.cmd
        e = e + nu * DT
    return cmds, np.array(errs)


def test_a_gap_shorter_than_the_hold_time_keeps_the_tbg_and_resumes_without_a_jump():
    e0 = np.array([0.5, 0.2, 0.0, 0.0, 0.0, -0.1])
    gap = (3.0, 3.4)
    arb = _arbiter()
    cmds, errs = _linear_loop(arb, 10.5, _frames(10.5, gap=gap), e0)
    assert len(arb.activations) == 1 and arb.activations[0].kind == 'start'
    assert all(not c.stopped for c in cmds)
    assert {c.tbg_t0 for c in cmds} == {0.0} and {c.tbg_tf for c in cmds} == {10.0}
    held = [k for k, c in enumerate(cmds) if c.held]
    assert held and all(gap[0] < k * DT < gap[1] + 0.1 for k in held)
    assert arb.holds == 1 and 0.40 <= arb.longest_hold <= 0.5
    # with the exact model the predicted e is the true e: no jump when the next frame arrives
    k_resume = min(k for k in _frames(10.5) if k * DT >= gap[1])
    np.testing.assert_allclose(cmds[k_resume].e, errs[k_resume], atol=1e-12)
    np.testing.assert_allclose(cmds[k_resume - 1].e, errs[k_resume - 1], atol=1e-12)
    # converged at tf as without the gap, (31): e(tf) = e0 exp(-lambda0 tf) delta / (1 + delta)
    _, ref = _linear_loop(_arbiter(), 10.5, _frames(10.5), e0)
    i_tf = int(round(10.0 / DT))
    assert np.linalg.norm(errs[i_tf]) < 3 * 0.001 * np.linalg.norm(e0)
    assert np.linalg.norm(errs[i_tf] - ref[i_tf]) < 0.002 * np.linalg.norm(e0)


def test_a_gap_longer_than_the_hold_time_stops_then_reanchors_and_keeps_tf():
    e0 = np.array([0.5, 0.2, 0.0, 0.0, 0.0, -0.1])
    gap = (3.0, 4.0)
    arb = _arbiter()
    frames = _frames(10.5, gap=gap)
    cmds, errs = _linear_loop(arb, 10.5, frames, e0)
    k_last = max(k for k in frames if k * DT < gap[0])
    k_next = min(k for k in frames if k * DT >= gap[1])
    stopped = [k for k, c in enumerate(cmds) if c.stopped]
    # stopped from the first tick whose task is older than hold_time to the next frame
    assert stopped == list(range(k_last + 51, k_next))
    assert all(not np.any(cmds[k].cmd) for k in stopped)
    assert 'hold_time' in cmds[stopped[0]].reason
    act = cmds[k_next].activation
    assert act is not None and act.kind == 'reanchor' and act.tf_kept
    assert act.tbg.t0 == pytest.approx(k_next * DT) and act.tbg.tf == 10.0
    # h0: the h of the first start's closed form (31) at the current error (solved by hand)
    first = tbg.TBGParams(0.0, 10.0, 0.001, 0.01)
    r = np.linalg.norm(errs[k_next]) / np.linalg.norm(e0)
    h0 = 1.001 * (1.0 - r * math.exp(0.01 * k_next * DT))
    assert act.tbg.h0 == pytest.approx(h0, rel=1e-9)
    # the robot stood still from the hold's end: h0 is the planned h of that moment
    t_stop = stopped[0] * DT
    assert h0 == pytest.approx(float(tbg.h(t_stop, first)), abs=0.01)
    assert h0 < float(tbg.h(k_next * DT, first)) - 0.05
    # ... so the re-anchored closed form ends at the first start's planned residual at tf
    i_tf = int(round(10.0 / DT))
    planned = np.linalg.norm(e0) * math.exp(-0.01 * 10.0) * 0.001 / 1.001
    assert np.linalg.norm(errs[i_tf]) < 2.0 * planned
    # the restart of the paper instead converges tbg_duration after the reacquisition
    arb_r = _arbiter(reacquisition='restart')
    cmds_r, errs_r = _linear_loop(arb_r, 10.5, frames, e0)
    act_r = cmds_r[k_next].activation
    assert act_r.kind == 'restart' and act_r.tbg.tf == pytest.approx(k_next * DT + 10.0)
    assert np.linalg.norm(errs_r[i_tf]) > 50 * np.linalg.norm(errs[i_tf])


def test_a_declared_loss_stops_at_once_and_hold_time_zero_is_the_old_stop():
    arb = _arbiter()
    arb.set_task(np.full(6, 0.1), np.eye(6), np.eye(6))
    assert not arb.step(0.0).stopped
    arb.lose_task('target lost')
    assert arb.step(0.01).stopped and arb.step(0.02).reason == 'target lost'
    arb = _arbiter(hold_time=0.0)
    arb.set_task(np.full(6, 0.1), np.eye(6), np.eye(6))
    assert not arb.step(0.0).stopped and not arb.step(0.25).stopped
    c = arb.step(0.26)
    assert c.stopped and 'stale_timeout 0.25' in c.reason
    # a non-finite task while holding: a stop, never an exception or a NaN command
    arb = _arbiter()
    arb.set_task(np.full(6, 0.1), np.eye(6), np.eye(6))
    arb.step(0.0)
    L_bad = np.eye(6)
    L_bad[2, 2] = np.nan
    arb.set_task(np.full(6, 0.1), L_bad, np.eye(6))
    for k in range(1, 40):
        c = arb.step(k * DT)
        assert c.stopped and np.all(c.nu_m == 0.0)


# --- re-anchoring: feasibility -------------------------------------------------------------

def _sampled_peak_speed(dist, prof):
    """Return max |(v_x, v_y)| of the closed form (31) of ``prof`` from a distance ``dist``."""
    t = np.linspace(prof.t0, prof.tf, 200001)
    g = tbg.closed_form_error(t, 1.0, prof)
    return dist * float(np.max(np.abs(np.gradient(g, t))))


def test_reanchor_keeps_tf_when_feasible_and_chooses_the_shortest_tf_otherwise():
    first = tbg.TBGParams(0.0, 39.0, 0.001, 0.01)
    e0 = np.array([0.9, -0.3, 0.0, 0.0, 0.0, 0.0])   # J_v = I: |(v_x, v_y)| = dist |g_dot|

    def reanchor(t1, e1, **p):
        arb = _arbiter(tbg_duration=39.0, max_linear=0.1, max_angular=0.5, **p)
        arb.set_task(e0, np.eye(6), np.eye(6))
        arb.step(0.0)
        arb.lose_task('target lost')
        arb.step(t1 - DT)
        arb.set_task(e1, np.eye(6), np.eye(6))
        return arb.step(t1).activation

    # half way, half the error left: 16 s remain, the re-anchored walk peaks below 0.1 m/s
    e1 = 0.5 * e0
    act = reanchor(23.0, e1)
    assert act.kind == 'reanchor' and act.tf_kept and act.tbg.tf == 39.0
    assert act.tbg.h0 == pytest.approx(reanchor_progress(np.linalg.norm(e1),
                                                         np.linalg.norm(e0), 23.0, first))
    dist = float(np.hypot(*e1[:2]))
    assert _sampled_peak_speed(dist, act.tbg) <= 0.1
    assert act.peak_speed >= _sampled_peak_speed(dist, act.tbg)   # a bound
    # the re-anchored closed form ends at the first start's planned residual (31)
    assert tbg.closed_form_error(39.0, np.linalg.norm(e1), act.tbg) == pytest.approx(
        tbg.closed_form_error(39.0, np.linalg.norm(e0), first), rel=1e-9)
    # late, with the whole error left: 4 s cannot do it at 0.1 m/s, a new tf is chosen
    act = reanchor(35.0, e0)
    assert act.kind == 'reanchor' and not act.tf_kept and act.tbg.tf > 39.0
    dist = float(np.hypot(*e0[:2]))
    peak = _sampled_peak_speed(dist, act.tbg)
    # the shortest walkable plan: at the limit
    assert peak <= 0.1 + 1e-9 and peak > 0.099
    assert 'chose tf' in act.note
    # a profile 20 % shorter exceeds the limit
    shorter = tbg.TBGParams(35.0, 35.0 + 0.8 * (act.tbg.tf - 35.0), 0.001, 0.01, act.tbg.h0)
    assert _sampled_peak_speed(dist, shorter) > 0.1
    # tbg_min_duration: never shorter than that, even when the speed would allow it
    act = reanchor(38.0, 0.01 * e0, tbg_min_duration=5.0)
    assert not act.tf_kept and act.tbg.tf == pytest.approx(43.0)
    # the paper's restart option
    act = reanchor(35.0, e0, reacquisition='restart')
    assert act.kind == 'restart' and act.tbg.tf == pytest.approx(74.0) and act.tbg.h0 == 0.0


def test_the_shortest_reanchored_tbg_is_twenty_filter_delays():
    """
    Behind the gait-cycle average (1.4 s, delay 0.7 s), a TBG of 20 delays converges at tf.

    The kinematic robot: a TBG of the floor (20 x 0.7 = 14 s) reaches the goal within 2.5 % at
    tf, one of 5 s does not.
    """
    p = {'tbg_min_duration': 5.0, 'task_filter_window': 1.4, 'task_filter_time_constant': 0.0,
         'tbg_duration': 39.0}
    assert reanchor_floor(p) == pytest.approx(14.0)
    assert reanchor_floor(dict(p, tbg_duration=10.0)) == 10.0          # never above the full
    assert reanchor_floor(dict(p, task_filter_window=0.0)) == 5.0
    q0 = (-0.3, -0.1, 0.05)
    for T, ok in ((14.0, True), (5.0, False)):
        arb = _arbiter(tbg_duration=T, task_filter_window=1.4, max_linear=0.1, max_angular=0.5)
        _, _, q = _robot_loop(arb, q0, T)
        assert (np.hypot(q[0], q[1]) / np.hypot(q0[0], q0[1]) < 0.025) == ok, T


def test_the_shortest_plan_meets_the_walking_limit_within_the_analytic_bound():
    """
    shortest_plan against the sampled closed form and the bound lambda0 + c / T.

    c = (1 - h0) pi / 2 / (1 + delta - h0): h_dot of (23) peaks at (1 - h0) pi / (2 T), so the
    closed form's speed never exceeds dist (lambda0 + c / T); the duration that bound gives is
    therefore long enough, and the shortest plan is no longer than it.
    """
    for h0 in (0.0, 0.3, 0.9):
        unit = np.array([0.6, 0.2, 0.0, 0.0, 0.0, 0.4])     # |(v_x, v_y)| 0.632 m, w_z 0.4 rad
        dist = np.hypot(0.6, 0.2)
        k_max = CommandLimits(0.1, 0.5).max_scale(unit[[0, 1, 5]])
        assert k_max == pytest.approx(min(0.1 / dist, 0.5 / 0.4))
        start = Plan(tbg.TBGParams(0.0, 1.0, 0.001, 0.01, h0), float(dist))
        plan = shortest_plan(start, k_max, 1.0, 3600.0)
        c = (1.0 - h0) * 0.5 * math.pi / (1.001 - h0)
        assert plan.tbg.tf <= c / (k_max - 0.01) + 1e-3                  # within the bound
        assert _sampled_peak_speed(dist, plan.tbg) <= 0.1 + 1e-9         # walkable
        assert _sampled_peak_speed(dist, plan.tbg) >= 0.099              # and the shortest
    # lambda0 alone exceeds 0.1 m/s from 20 m: no plan
    far = Plan(tbg.TBGParams(0.0, 1.0, 0.001, 0.01), 20.0)
    assert shortest_plan(far, CommandLimits(0.1, 0.5).max_scale([20.0, 0, 0]), 1.0, 3600.0) \
        is None


# --- the closed loop of the real task with 30 % dropped frames --------------------------------

def _robot_loop(arb, q0, t_end, drop=0.0, seed=0, scheme='pbvs', scene=PosterScene()):
    """Run the kinematic walking robot on the poster (PBVS exact or IBVS at the goal), 12 Hz."""
    rng = np.random.default_rng(seed)
    M = scene.M()
    q = np.array(q0, float)
    frames = _frames(t_end)
    errs, cmds = [], []
    for k in range(int(round(t_end / DT))):
        e, L = scene.pbvs(q) if scheme == 'pbvs' else (scene.error(q), scene.L_goal())
        if k in frames and rng.random() >= drop:
            arb.set_task(e, L, M)
        c = arb.step(k * DT)
        errs.append(e)
        cmds.append(c)
        q = step_pose(q, c.cmd, DT)
    return np.array(errs), cmds, q


def _ratio(errs):
    return np.linalg.norm(errs, axis=1) / np.linalg.norm(errs[0])


def test_closed_loop_with_30_percent_dropped_frames_converges_at_tf():
    """
    From 1 m off, 30 % of the 12 Hz frames dropped: one TBG start, converged at tf as (31) says.

    PBVS with its exact L: the loop is e_dot = -lambda e, so ||e(t)|| / ||e0|| is (31) up to the
    frames' zero-order hold. IBVS (L_hat at the goal): the same walk as without drops. The
    paper's stop-and-restart (hold_time 0, stale after 0.1 s) misses tf with the same drops.
    """
    tf, q0 = 20.0, (-1.0, -0.3, 0.17)
    i_tf = int(round(tf / DT))
    t = np.arange(int(round((tf + 2.0) / DT))) * DT
    closed = tbg.closed_form_error(t, 1.0, tbg.TBGParams(0.0, tf, 0.001, 0.01))
    arb = _arbiter(tbg_duration=tf)
    errs, cmds, q = _robot_loop(arb, q0, tf + 2.0, drop=0.3, seed=4)
    assert len(arb.activations) == 1 and arb.holds >= 2
    assert not any(c.stopped for c in cmds)
    ratio = _ratio(errs)
    assert np.max(np.abs(ratio - closed)) < 0.02           # the TBG's trajectory (31)
    assert ratio[i_tf] < 0.005                              # converged at tf
    assert np.hypot(q[0], q[1]) < 0.005                     # the base at the goal
    ref, _, _ = _robot_loop(_arbiter(tbg_duration=tf), q0, tf + 2.0, scheme='ibvs')
    errs_i, _, q_i = _robot_loop(_arbiter(tbg_duration=tf), q0, tf + 2.0, drop=0.3, seed=4,
                                 scheme='ibvs')
    assert np.max(np.abs(_ratio(errs_i) - _ratio(ref))) < 0.01
    assert _ratio(errs_i)[i_tf] < 0.005 and np.hypot(q_i[0], q_i[1]) < 0.005
    arb_paper = _arbiter(tbg_duration=tf, hold_time=0.0, stale_timeout=0.1)
    errs_p, _, _ = _robot_loop(arb_paper, q0, tf + 2.0, drop=0.3, seed=4)
    assert len(arb_paper.activations) > 3
    assert _ratio(errs_p)[i_tf] > 0.05
