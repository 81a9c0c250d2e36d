# Copyright 2026 humanoid_vs_ros maintainers. BSD-3-Clause.
"""Arbiter: a planar closed loop around an obstacle, switching (24)<->(38) against smooth (39)."""

from humanoid_vs_ros import hierarchy, tbg
from humanoid_vs_ros.arbiter import Arbiter, ArbiterParams, ObstacleMode, VisualLaw
from humanoid_vs_ros.control_laws import Configuration
from humanoid_vs_ros.errors import InvalidInputError, InvalidParameterError
import numpy as np
import pytest

GOAL = np.array([2.0, 0.0])
OBSTACLE = np.array([1.0, 0.06])


def _run(mode, tf=20.0, dt=0.01, law=VisualLaw.TBG):
    """Holonomic robot with fixed heading; e = robot position error, so J_v = I (e_dot = nu)."""
    params = ArbiterParams(configuration=Configuration.EYE_IN_HAND, visual_law=law,
                           tbg=tbg.TBGParams(0.0, tf, 0.001, 0.01), obstacle_mode=mode,
                           security_distance=0.3, lambda_o=0.7, transition_duration=3.0,
                           lambda_exponential=0.3)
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


def test_task_filter_keeps_the_closed_loop_convergent():
    for mode in (ObstacleMode.SWITCHING, ObstacleMode.SMOOTH):
        params = ArbiterParams(configuration=Configuration.EYE_IN_HAND,
                               tbg=tbg.TBGParams(0.0, 20.0, 0.001, 0.01), obstacle_mode=mode,
                               security_distance=0.3, lambda_o=0.7, transition_duration=3.0,
                               task_filter_time_constant=0.3)
        arb = Arbiter(params)
        p = np.zeros(2)
        dists = []
        for k in range(2200):
            out = arb.step(k * 0.01, np.r_[p - GOAL, 0.0, 0.0, 0.0, 0.0], np.eye(6),
                           OBSTACLE - p)
            p = p + out.cmd[:2] * 0.01
            dists.append(np.linalg.norm(p - OBSTACLE))
        assert np.linalg.norm(p - GOAL) < 0.01, mode
        assert min(dists) > 0.1, mode


def test_task_filter_time_constant_is_validated():
    with pytest.raises(InvalidParameterError, match='task_filter_time_constant'):
        ArbiterParams(task_filter_time_constant=-0.1)
    with pytest.raises(InvalidParameterError, match='task_filter_time_constant'):
        ArbiterParams(task_filter_time_constant=float('nan'))
