# Copyright 2026 humanoid_vs_ros maintainers. BSD-3-Clause.
"""Arbiter: a planar closed loop around an obstacle, switching (24)<->(38) against smooth (39)."""

from humanoid_vs_ros import hierarchy, tbg
from humanoid_vs_ros.arbiter import Arbiter, ArbiterParams, ObstacleMode, VisualLaw
from humanoid_vs_ros.control_laws import Configuration
from humanoid_vs_ros.errors import InvalidInputError, InvalidParameterError
from humanoid_vs_ros.task_filter import LowPass
import numpy as np
import pytest

GOAL = np.array([2.0, 0.0])
OBSTACLE = np.array([1.0, 0.06])


def _run(mode, tf=20.0, dt=0.01, law=VisualLaw.TBG, tau=0.0):
    """Holonomic robot with fixed heading; e = robot position error, so J_v = I (e_dot = nu)."""
    params = ArbiterParams(configuration=Configuration.EYE_IN_HAND, visual_law=law,
                           tbg=tbg.TBGParams(0.0, tf, 0.001, 0.01), obstacle_mode=mode,
                           security_distance=0.3, lambda_o=0.7, transition_duration=3.0,
                           lambda_exponential=0.3, task_filter_time_constant=tau,
                           obstacle_filter_time_constant=tau)
    arb = Arbiter(params)
    p = np.zeros(2)
    cmds, dists, h_ts = [], [], []
    for k in range(int((tf + 2.0) / dt)):
        e = np.r_[p - GOAL, 0.0, 0.0, 0.0, 0.0]
        out = arb.step(k * dt, e, np.eye(6), OBSTACLE - p)
        cmds.append(out.cmd)
        h_ts.append(out.h_t)
        p = p + out.cmd[:2] * dt
        dists.append(np.linalg.norm(p - OBSTACLE))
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
    # e jumps from e_a to e_b at t = 0: e_f(t) = e_b + (e_a - e_b) exp(-t / tau), whatever the
    # (irregular) instants at which the filter is evaluated.
    tau = 0.3
    arb = _filtered_arbiter(tau)
    e_a = np.array([0.4, -0.2, 0.1, 0.0, 0.05, -0.3])
    e_b = np.array([-0.1, 0.3, 0.0, 0.2, 0.0, 0.1])
    assert np.array_equal(arb.filtered_error(0.0, e_a), e_a)  # starts at the first e
    ts = np.cumsum(np.random.default_rng(3).uniform(0.001, 0.2, 40))
    for t in ts:
        got = arb.filtered_error(float(t), e_b)
        np.testing.assert_allclose(got, e_b + (e_a - e_b) * np.exp(-t / tau), atol=1e-12)


def test_task_filter_off_is_the_plain_law_and_on_spreads_a_measurement_step():
    # tau = 0: the command is the law (7) on the raw e (second method: hierarchy.visual_law).
    rng = np.random.default_rng(5)
    arb0 = _filtered_arbiter(0.0)
    for k in range(5):
        e = rng.normal(size=6)
        np.testing.assert_allclose(arb0.step(0.01 * k, e, np.eye(6)).nu_m,
                                   hierarchy.visual_law(e, np.eye(6), 0.5,
                                                        Configuration.EYE_IN_HAND))
    # tau > 0: a step of the measurement reaches the command as lambda (1 - exp(-dt / tau)) of
    # the step per control tick dt, instead of all at once.
    tau, dt, lam = 0.3, 0.01, 0.5
    arb = _filtered_arbiter(tau)
    e0 = np.array([0.2, 0.0, 0.0, 0.0, 0.0, 0.0])
    step = np.array([0.0, 0.05, 0.0, 0.0, 0.0, 0.0])
    prev = arb.step(0.0, e0, np.eye(6)).nu_m
    cur = arb.step(dt, e0 + step, np.eye(6)).nu_m
    jump = np.linalg.norm(cur - prev)
    assert jump == pytest.approx(lam * (1.0 - np.exp(-dt / tau)) * 0.05, rel=1e-9)
    assert jump < 0.05 * lam * np.linalg.norm(step)


def test_task_filter_also_smooths_an_outlier_jacobian():
    # One outlier image gives an outlier pose, so J_v = L_hat M jumps too: the law sees
    # J_a + (1 - exp(-dt / tau)) (J_b - J_a), the closed form of the filter after one tick.
    tau, dt = 0.3, 0.01
    rng = np.random.default_rng(11)
    J_a = np.eye(6) + 0.1 * rng.normal(size=(6, 6))
    J_b = np.eye(6) + 0.5 * rng.normal(size=(6, 6))
    e = rng.normal(size=6)
    arb = _filtered_arbiter(tau)
    arb.step(0.0, e, J_a)
    got = arb.step(dt, e, J_b).nu_m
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
    # a new position is approached with the closed form of the first-order filter
    out = arb.step(0.2, e, np.eye(6), [0.4, 0.3])
    assert out.obstacle.distance == pytest.approx(
        np.hypot(0.4, 0.3 * (1.0 - np.exp(-0.2 / 0.3))), rel=1e-12)
    assert arb.step(0.3, e, np.eye(6), None).obstacle is None
    assert arb.step(0.4, e, np.eye(6), [0.0, -0.6]).obstacle.distance == pytest.approx(0.6)


def test_task_filter_time_constant_is_validated():
    with pytest.raises(InvalidParameterError, match='task_filter_time_constant'):
        ArbiterParams(task_filter_time_constant=-0.1)
    with pytest.raises(InvalidParameterError, match='task_filter_time_constant'):
        ArbiterParams(task_filter_time_constant=float('nan'))
    with pytest.raises(InvalidParameterError, match='obstacle_filter_time_constant'):
        ArbiterParams(obstacle_filter_time_constant=61.0)
