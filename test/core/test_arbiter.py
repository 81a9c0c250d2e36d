# Copyright 2026 humanoid_vs_ros maintainers. BSD-3-Clause.
"""Arbiter: a planar closed loop around an obstacle, switching (24)<->(38) against smooth (39)."""

from humanoid_vs_ros.core import hierarchy, tbg
from humanoid_vs_ros.core.arbiter import (approach_during_ramp, Arbiter, ArbiterParams,
                                          ObstacleMode, VisualLaw)
from humanoid_vs_ros.core.control_laws import Configuration
from humanoid_vs_ros.core.filters import LowPass
from humanoid_vs_ros.errors import InvalidInputError, InvalidParameterError
import numpy as np
import pytest

GOAL = np.array([2.0, 0.0])
OBSTACLE = np.array([1.0, 0.06])


def _run(mode, tf=20.0, dt=0.01, law=VisualLaw.TBG, tau=0.0, margin=0.0, slide=0.0,
         obstacle=OBSTACLE, v_max=np.inf, clearance=0.0, sway=0.0, approach_limit=None):
    """Holonomic robot with fixed heading; e = robot position error, so J_v = I (e_dot = nu)."""
    params = ArbiterParams(configuration=Configuration.EYE_IN_HAND, visual_law=law,
                           tbg=tbg.TBGParams(0.0, tf, 0.001, 0.01), obstacle_mode=mode,
                           security_distance=0.3, lambda_o=0.7, transition_duration=3.0,
                           lambda_exponential=0.3, task_filter_time_constant=tau,
                           obstacle_filter_time_constant=tau, activation_margin=margin,
                           slide_gain=slide, clearance_margin=clearance,
                           # the activation margin goes with the approach limit (arbiter doc)
                           approach_limit=margin > 0 if approach_limit is None
                           else approach_limit)
    arb = Arbiter(params)
    p = np.zeros(2)
    cmds, dists, h_ts = [], [], []
    for k in range(int((tf + 2.0) / dt)):
        # the base sways sideways about its path p (gait, 1 Hz), the task and obstacle follow it
        base = p + [0.0, sway * np.sin(2 * np.pi * k * dt)]
        e = np.r_[base - GOAL, 0.0, 0.0, 0.0, 0.0]
        out = arb.step(k * dt, e, np.eye(6), obstacle - base)
        v = out.cmd[:2] * min(1.0, v_max / max(np.linalg.norm(out.cmd[:2]), 1e-12))
        cmds.append(out.cmd)
        h_ts.append(out.h_t)
        p = p + v * dt
        dists.append(np.linalg.norm(p + [0.0, sway * np.sin(2 * np.pi * (k + 1) * dt)]
                                    - obstacle))
    return np.array(cmds), np.array(dists), p, np.array(h_ts)


def test_switching_and_smooth_avoid_the_obstacle_and_converge():
    jumps = {}
    for mode in (ObstacleMode.SWITCHING, ObstacleMode.SMOOTH):
        cmds, dists, p_end, h_ts = _run(mode)
        assert np.linalg.norm(p_end - GOAL) < 0.01, mode
        jumps[mode] = np.max(np.linalg.norm(np.diff(cmds, axis=0), axis=1))
        # Switching ejects the robot at the circle; the smooth ramp lets it in further (§5.2.1).
        assert dists.min() > (0.28 if mode is ObstacleMode.SWITCHING else 0.1), mode
    cmds, dists, _, h_ts = _run(ObstacleMode.NONE)
    assert dists.min() < 0.1  # without avoidance the straight path grazes the obstacle
    # The smooth transition removes the jump of the switching law at activation.
    assert jumps[ObstacleMode.SMOOTH] < 0.5 * jumps[ObstacleMode.SWITCHING]
    _, _, _, h_ts = _run(ObstacleMode.SMOOTH)
    assert h_ts.max() > 0.9 and h_ts[-1] == 0.0  # ramped up, then back down after passing


def test_approach_during_ramp_is_the_integral_of_one_minus_h():
    """Speed * int (1 - h_t) dt over the ramp, by trapezoidal quadrature of the TBG shape (23)."""
    T = 9.0
    t = np.linspace(0.0, T, 90001)
    one_minus_h = 1.0 - tbg.h(t, tbg.TBGParams(0.0, T))
    quad = 0.045 * float(np.sum(0.5 * (one_minus_h[1:] + one_minus_h[:-1]) * np.diff(t)))
    assert approach_during_ramp(0.045, T) == pytest.approx(quad, rel=1e-8)


def test_activation_margin_keeps_the_smooth_law_out_of_the_circle():
    """
    With the ramp started at d_s + margin the robot never enters the circle (no margin: it does).

    The margin is the bound approach_during_ramp of the fastest approach of the visual law alone
    (measured in the obstacle-free run), plus 10 %.
    """
    d_s = 0.3
    _, dists0, _, _ = _run(ObstacleMode.SMOOTH)
    assert dists0.min() < d_s - 0.05  # the paper's smooth law enters the circle during the ramp
    cmds, _, _, _ = _run(ObstacleMode.NONE)
    speed = float(np.max(np.linalg.norm(cmds[:, :2], axis=1)))
    margin = 1.1 * approach_during_ramp(speed, 3.0)
    cmds_m, dists_m, _, h_ts = _run(ObstacleMode.SMOOTH, margin=margin)
    assert dists_m.min() >= d_s
    assert h_ts.max() > 0.99  # the obstacle task did take over
    # and the command stays continuous (no switching jump)
    cmds_s, _, _, _ = _run(ObstacleMode.SWITCHING)
    jump = np.max(np.linalg.norm(np.diff(cmds_m, axis=0), axis=1))
    assert jump < 0.5 * np.max(np.linalg.norm(np.diff(cmds_s, axis=0), axis=1))
    with pytest.raises(InvalidParameterError, match='activation_margin'):
        ArbiterParams(activation_margin=-0.1)


def test_slide_passes_an_obstacle_right_in_front_of_the_goal():
    """
    Goal straight behind the obstacle (1 cm offset), speed saturated at 0.12 m/s (the WPG limit).

    The one-row task (38)/(39) leaves the robot only the visual law's tiny tangential speed, so it
    passes late and misses the goal at tf; the slide task (slide_gain = 1) keeps the approach speed
    along the circle. Both stay out of the circle (smooth law with the activation margin).
    """
    obstacle, d_s = np.array([1.0, 0.01]), 0.3
    runs = {k: _run(ObstacleMode.SMOOTH, tf=30.0, dt=0.02, margin=0.3, slide=k,
                    obstacle=obstacle, v_max=0.12) for k in (0.0, 1.0)}
    for k, (_, dists, p_end, _) in runs.items():
        assert dists.min() >= d_s, k
    err = {k: np.linalg.norm(r[2] - GOAL) for k, r in runs.items()}
    assert err[1.0] < 0.005 and err[1.0] < 0.5 * err[0.0]
    _, dists_sw, p_sw, _ = _run(ObstacleMode.SWITCHING, tf=30.0, dt=0.02, slide=1.0,
                                obstacle=obstacle, v_max=0.12)
    assert np.linalg.norm(p_sw - GOAL) < 0.005 and dists_sw.min() > d_s - 0.01
    with pytest.raises(InvalidParameterError, match='slide_gain'):
        ArbiterParams(slide_gain=-1.0)


def test_clearance_margin_absorbs_the_gait_sway():
    """
    A base swaying 4 cm sideways about its path enters a circle regulated to exactly d_s.

    With clearance_margin >= the sway amplitude the swaying base stays outside d_s.
    """
    obstacle, d_s, sway = np.array([1.0, 0.01]), 0.3, 0.04
    kw = {'tf': 30.0, 'dt': 0.02, 'margin': 0.3, 'slide': 1.0, 'obstacle': obstacle,
          'v_max': 0.12, 'sway': sway}
    _, dists0, _, _ = _run(ObstacleMode.SMOOTH, **kw)
    assert dists0.min() < d_s - 0.5 * sway
    _, dists1, p_end, _ = _run(ObstacleMode.SMOOTH, clearance=1.25 * sway, **kw)
    assert dists1.min() >= d_s
    assert np.linalg.norm(p_end - GOAL) < sway + 0.005  # up to the sway itself
    with pytest.raises(InvalidParameterError, match='clearance_margin'):
        ArbiterParams(clearance_margin=-0.01)


def test_exponential_baseline_runs_through_the_same_arbiter():
    cmds, _, p_end, _ = _run(ObstacleMode.SMOOTH, law=VisualLaw.EXPONENTIAL)
    assert np.linalg.norm(p_end - GOAL) < 0.1
    # The exponential law starts with its largest command (the discontinuity TBG avoids, §3).
    assert np.linalg.norm(cmds[0]) == pytest.approx(0.3 * np.linalg.norm(GOAL), rel=1e-6)


def test_arbiter_rejects_bad_input_and_parameters():
    arb = Arbiter(ArbiterParams())
    with pytest.raises(InvalidInputError):
        arb.step(0.0, np.full(6, np.nan), np.eye(6), None)
    with pytest.raises(InvalidParameterError, match='lambda_o'):
        ArbiterParams(lambda_o=-1.0)
    with pytest.raises(ValueError):
        ArbiterParams(obstacle_mode='sometimes')


def _filtered_arbiter(tau):
    return Arbiter(ArbiterParams(configuration=Configuration.EYE_IN_HAND,
                                 visual_law=VisualLaw.EXPONENTIAL, lambda_exponential=0.5,
                                 obstacle_mode=ObstacleMode.NONE,
                                 task_filter_time_constant=tau))


def test_task_filter_matches_the_first_order_closed_form_for_any_tick_spacing():
    # e jumps from e_a to e_b at the instant t1 it is given (a zero-order hold of each input from
    # its instant): e_f(t) = e_b + (e_a - e_b) exp(-(t - t1) / tau) for t >= t1, whatever the
    # (irregular) instants at which the filter is evaluated -- every 10 ms tick or only at frames.
    tau = 0.3
    arb = _filtered_arbiter(tau)
    e_a = np.array([0.4, -0.2, 0.1, 0.0, 0.05, -0.3])
    e_b = np.array([-0.1, 0.3, 0.0, 0.2, 0.0, 0.1])
    assert np.array_equal(arb.filtered_error(0.0, e_a), e_a)  # starts at the first e
    ts = np.cumsum(np.random.default_rng(3).uniform(0.001, 0.2, 40))
    np.testing.assert_allclose(arb.filtered_error(float(ts[0]), e_b), e_a, atol=1e-12)
    for t in ts[1:]:
        got = arb.filtered_error(float(t), e_b)
        np.testing.assert_allclose(got, e_b + (e_a - e_b) * np.exp(-(t - ts[0]) / tau),
                                   atol=1e-12)


def test_task_filter_off_is_the_plain_law_and_on_spreads_a_measurement_step():
    # tau = 0: the command is the law (7) on the raw e (second method: hierarchy.visual_law).
    rng = np.random.default_rng(5)
    arb0 = _filtered_arbiter(0.0)
    for k in range(5):
        e = rng.normal(size=6)
        np.testing.assert_allclose(arb0.step(0.01 * k, e, np.eye(6)).nu_m,
                                   hierarchy.visual_law(e, np.eye(6), 0.5,
                                                        Configuration.EYE_IN_HAND))
    # tau > 0: a step of the measurement given at t = dt (held from then on) reaches the command
    # as lambda (1 - exp(-dt / tau)) of the step per control tick dt, instead of all at once.
    tau, dt, lam = 0.3, 0.01, 0.5
    arb = _filtered_arbiter(tau)
    e0 = np.array([0.2, 0.0, 0.0, 0.0, 0.0, 0.0])
    step = np.array([0.0, 0.05, 0.0, 0.0, 0.0, 0.0])
    arb.step(0.0, e0, np.eye(6))
    prev = arb.step(dt, e0 + step, np.eye(6)).nu_m
    cur = arb.step(2 * dt, e0 + step, np.eye(6)).nu_m
    jump = np.linalg.norm(cur - prev)
    assert jump == pytest.approx(lam * (1.0 - np.exp(-dt / tau)) * 0.05, rel=1e-9)
    assert jump < 0.05 * lam * np.linalg.norm(step)


def test_task_filter_also_smooths_an_outlier_jacobian():
    # One outlier image gives an outlier pose, so J_v = L_hat M jumps too: one tick after it is
    # given the law sees J_a + (1 - exp(-dt / tau)) (J_b - J_a), the filter's closed form.
    tau, dt = 0.3, 0.01
    rng = np.random.default_rng(11)
    J_a = np.eye(6) + 0.1 * rng.normal(size=(6, 6))
    J_b = np.eye(6) + 0.5 * rng.normal(size=(6, 6))
    e = rng.normal(size=6)
    arb = _filtered_arbiter(tau)
    arb.step(0.0, e, J_a)
    arb.step(dt, e, J_b)
    got = arb.step(2 * dt, e, J_b).nu_m
    J_f = J_a + (1.0 - np.exp(-dt / tau)) * (J_b - J_a)
    np.testing.assert_allclose(got, hierarchy.visual_law(e, J_f, 0.5, Configuration.EYE_IN_HAND),
                               atol=1e-12)
    raw = hierarchy.visual_law(e, J_b, 0.5, Configuration.EYE_IN_HAND)
    first = hierarchy.visual_law(e, J_a, 0.5, Configuration.EYE_IN_HAND)
    assert np.linalg.norm(got - first) < 0.2 * np.linalg.norm(raw - first)


def test_filters_keep_the_loop_convergent_and_the_switching_jump():
    # With both low-passes (tau = 0.3 s) the planar loop still converges around the obstacle,
    # and the jump of the switching law at e_o = 0 (the visual velocity along J_o) is kept.
    jumps = {}
    for mode in (ObstacleMode.SWITCHING, ObstacleMode.SMOOTH):
        cmds, dists, p_end, _ = _run(mode, tau=0.3)
        assert np.linalg.norm(p_end - GOAL) < 0.01, mode
        assert dists.min() > 0.1, mode
        jumps[mode] = np.max(np.linalg.norm(np.diff(cmds, axis=0), axis=1))
    assert jumps[ObstacleMode.SMOOTH] < 0.5 * jumps[ObstacleMode.SWITCHING]
    raw, _, _, _ = _run(ObstacleMode.SWITCHING)
    assert jumps[ObstacleMode.SWITCHING] > 0.5 * np.max(np.linalg.norm(np.diff(raw, axis=0),
                                                                       axis=1))


def test_lowpass_follows_the_continuous_frequency_response():
    # Steady state of x_f_dot = (x - x_f) / tau for x = sin(w t): amplitude 1 / sqrt(1 + (w
    # tau)^2), phase -atan(w tau) (closed form), from the discrete filter sampled finely.
    tau, w, dt = 0.3, 2.0 * np.pi / 1.4, 1e-3
    lp = LowPass(tau)
    ts = np.arange(0.0, 12.0, dt)
    out = np.array([lp.update(t, np.sin(w * t)) for t in ts])
    expect = np.sin(w * ts - np.arctan(w * tau)) / np.hypot(1.0, w * tau)
    late = ts > 8.0
    np.testing.assert_allclose(out[late], expect[late], atol=2e-3)
    lp0 = LowPass(0.0)
    assert lp0.update(1.0, 3.0) == 3.0 and lp0.update(2.0, -1.0) == -1.0


def test_obstacle_filter_restarts_when_the_obstacle_is_lost():
    arb = Arbiter(ArbiterParams(configuration=Configuration.EYE_IN_HAND,
                                obstacle_mode=ObstacleMode.SWITCHING,
                                obstacle_filter_time_constant=0.3))
    e = np.r_[0.5, 0.0, 0.0, 0.0, 0.0, 0.0]
    assert arb.step(0.0, e, np.eye(6), [0.4, 0.0]).obstacle.distance == pytest.approx(0.4)
    # a new position, held from the instant it is given, is approached with the closed form of
    # the first-order filter
    assert arb.step(0.2, e, np.eye(6), [0.4, 0.3]).obstacle.distance == pytest.approx(0.4)
    out = arb.step(0.4, e, np.eye(6), [0.4, 0.3])
    assert out.obstacle.distance == pytest.approx(
        np.hypot(0.4, 0.3 * (1.0 - np.exp(-0.2 / 0.3))), rel=1e-12)
    assert arb.step(0.5, e, np.eye(6), None).obstacle is None
    assert arb.step(0.6, e, np.eye(6), [0.0, -0.6]).obstacle.distance == pytest.approx(0.6)


def test_task_filter_time_constant_is_validated():
    with pytest.raises(InvalidParameterError, match='task_filter_time_constant'):
        ArbiterParams(task_filter_time_constant=-0.1)
    with pytest.raises(InvalidParameterError, match='task_filter_time_constant'):
        ArbiterParams(task_filter_time_constant=float('nan'))
    with pytest.raises(InvalidParameterError, match='obstacle_filter_time_constant'):
        ArbiterParams(obstacle_filter_time_constant=61.0)
