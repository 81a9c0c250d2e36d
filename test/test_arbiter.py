# Copyright 2026 humanoid_vs_ros maintainers. BSD-3-Clause.
"""Arbiter: a planar closed loop around an obstacle, switching (24)<->(38) against smooth (39)."""

from humanoid_vs_ros import tbg
from humanoid_vs_ros.arbiter import (approach_during_ramp, Arbiter, ArbiterParams, ObstacleMode,
                                     VisualLaw)
from humanoid_vs_ros.control_laws import Configuration
from humanoid_vs_ros.errors import InvalidInputError, InvalidParameterError
import numpy as np
import pytest

GOAL = np.array([2.0, 0.0])
OBSTACLE = np.array([1.0, 0.06])


def _run(mode, tf=20.0, dt=0.01, law=VisualLaw.TBG, margin=0.0, slide=0.0, obstacle=OBSTACLE,
         v_max=np.inf, clearance=0.0, sway=0.0):
    """Holonomic robot with fixed heading; e = robot position error, so J_v = I (e_dot = nu)."""
    params = ArbiterParams(configuration=Configuration.EYE_IN_HAND, visual_law=law,
                           tbg=tbg.TBGParams(0.0, tf, 0.001, 0.01), obstacle_mode=mode,
                           security_distance=0.3, lambda_o=0.7, transition_duration=3.0,
                           lambda_exponential=0.3, activation_margin=margin, slide_gain=slide,
                           clearance_margin=clearance)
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
