"""
Filters of the task error against closed forms and a dense resampling.

The gait-cycle moving average, and its walk-compensated form on a kinematic robot walking a
constant twist (the SE(2) exponential: an arc) while its pattern sways with the gait period.
"""

import math

from humanoid_vs_ros.core import homography as hg
from humanoid_vs_ros.core import servo_task as sc
from humanoid_vs_ros.core.control_laws import Configuration
from humanoid_vs_ros.core.filters import MovingAverage, WalkAverage
from humanoid_vs_ros.core.prediction import predicted_error_rate
from humanoid_vs_ros.core.spatial import pose_matrix
from humanoid_vs_ros.errors import InvalidInputError, InvalidParameterError
from humanoid_vs_ros.testing.planar_servo import base_pose, step_pose
import numpy as np
import pytest


def _irregular_times(rng, t_end, mean_dt=1.0 / 12.0):
    dts = rng.uniform(0.5 * mean_dt, 1.5 * mean_dt, size=int(2 * t_end / mean_dt))
    t = np.concatenate([[0.0], np.cumsum(dts)])
    return t[t <= t_end]


def test_ramp_comes_out_delayed_by_half_the_window():
    # Closed form: the boxcar mean of a + b t over [t - W, t] is a + b (t - W / 2).
    rng = np.random.default_rng(1)
    a, b, W = np.array([0.4, -0.1, 0.0]), np.array([-0.02, 0.05, 0.3]), 1.4
    f = MovingAverage(W)
    for t in _irregular_times(rng, 6.0):
        out = f.update(t, a + b * t)
        if t >= W:
            np.testing.assert_allclose(out, a + b * (t - W / 2), atol=1e-12)
        else:  # only the history since the first sample (t = 0) is averaged
            np.testing.assert_allclose(out, a + b * t / 2, atol=1e-12)


def test_sway_of_one_gait_period_is_removed():
    # Closed form of the boxcar mean of A sin(w s) over [t - W, t]; W = 2 pi / w nulls it.
    W, A = 1.4, 0.06
    w = 2 * math.pi / W
    t_grid = np.arange(0.0, 3.0, 0.002)
    f = MovingAverage(W)
    for t in t_grid:
        out = f.update(t, [0.1 + A * math.sin(w * t)])
    assert out[0] == pytest.approx(0.1, abs=1e-5)
    # At the paper's 12 Hz frame rate (window not a multiple of the frame period) the residual
    # is bounded by the trapezoid error (w dt)^2 / 12 plus one frame of the window edge.
    f12 = MovingAverage(W)
    dt = 1.0 / 12.0
    outs = [f12.update(t, [A * math.sin(w * t)])[0] for t in np.arange(0.0, 8.0, dt)]
    resid = np.max(np.abs(outs[int(W / dt) + 1:]))
    # Linear interpolation of A sin(w t) errs by at most A (w dt)^2 / 8.
    assert resid < A * (w * dt) ** 2 / 8


def test_irregular_samples_match_a_dense_resampled_integral():
    # Second method: integrate the linear interpolant resampled on a fine grid.
    rng = np.random.default_rng(7)
    W = 0.9
    ts = _irregular_times(rng, 4.0)
    xs = rng.normal(size=(len(ts), 6))
    f = MovingAverage(W)
    for k, (t, x) in enumerate(zip(ts, xs)):
        out = f.update(t, x)
        lo = max(t - W, ts[0])
        if t == lo:
            np.testing.assert_allclose(out, x)
            continue
        grid = np.linspace(lo, t, 4001)
        dense = np.stack([np.interp(grid, ts[:k + 1], xs[:k + 1, j]) for j in range(6)], axis=1)
        ref = np.trapezoid(dense, grid, axis=0) / (t - lo)
        np.testing.assert_allclose(out, ref, atol=1e-6)


def test_zero_window_passes_through_and_reset_forgets():
    f = MovingAverage(0.0)
    for t, x in ((0.0, [1.0, 2.0]), (0.1, [3.0, -1.0])):
        np.testing.assert_array_equal(f.update(t, x), x)
    g = MovingAverage(1.0)
    g.update(0.0, [1.0])
    g.update(0.5, [3.0])
    g.reset()
    assert len(g) == 0
    np.testing.assert_array_equal(g.update(0.6, [5.0]), [5.0])
    # a repeated time replaces the sample
    np.testing.assert_array_equal(g.update(0.6, [7.0]), [7.0])
    assert len(g) == 1


def test_bad_input_and_parameters_are_rejected():
    for bad in (-0.1, math.nan, math.inf, 61.0):
        with pytest.raises(InvalidParameterError, match='window'):
            MovingAverage(bad)
    f = MovingAverage(1.0)
    f.update(1.0, [0.0, 0.0])
    with pytest.raises(InvalidInputError, match='before'):
        f.update(0.5, [0.0, 0.0])
    with pytest.raises(InvalidInputError, match='length'):
        f.update(1.5, [0.0])
    with pytest.raises(InvalidInputError, match='finite'):
        f.update(1.5, [math.nan, 0.0])


def test_walk_average_follows_a_ramp_without_the_average_lag():
    # e = a + b t with its rate b given: MA + the triangle-weighted rate integral is e itself,
    # from the first sample on (closed form: the MA lags by half the averaged span).
    rng = np.random.default_rng(2)
    a, b, W = np.array([0.4, -0.1, 0.0]), np.array([-0.02, 0.05, 0.3]), 1.4
    f = WalkAverage(W)
    ticks = np.round(np.arange(0.0, 6.0, 0.01), 2)
    frames = set(np.round(_irregular_times(rng, 6.0), 2))
    last = 0.0
    for t in ticks[1:]:
        f.integrate(last, t, b)
        last = t
        if t in frames:
            np.testing.assert_allclose(f.update(t, a + b * t), a + b * t, atol=1e-12)


K = np.array([[415.69, 0.0, 319.5], [0.0, 415.69, 239.5], [0.0, 0.0, 1.0]])
T_CAM_GOAL = pose_matrix(sc.rpy_matrix([math.pi, 0.0, -math.pi / 2]),
                         np.array([0.0, -0.8289, 2.4]))   # base at the goal in the fixed camera
D_TARGET = 1.7861


def _eye_to_hand_task(q, cfg):
    """PBVS task (16) of the robot at the planar pose q (relative to the goal), from poses."""
    T_cur = T_CAM_GOAL @ base_pose(q)
    T_bar = T_CAM_GOAL @ np.linalg.inv(T_cur)
    H = hg.homography_from_pose(T_bar[:3, :3], T_bar[:3, 3], np.array([0.0, 0.0, 1.0]),
                                D_TARGET)
    return sc.servo_task(K @ np.linalg.inv(H) @ np.linalg.inv(K), K, cfg)


def test_walk_average_removes_the_sway_but_not_the_walk_on_a_constant_twist_arc():
    # A kinematic robot walks the constant twist (v_x, v_y, w_z) from 1 m behind the goal: its
    # pose is the SE(2) exponential (closed form, planar_servo.step_pose) and its eye-to-hand
    # PBVS error e(t) follows. The fixed camera sees e + a sway of the gait period W (the trunk
    # carrying the pattern) at 12 Hz; the rates are the law's prediction -J_v nu of (13) at each
    # 10 ms tick. The walk average gives e(t) without the sway and without the W/2 lag of the
    # plain average (which is off by ~|e_dot| W / 2).
    cfg = sc.ServoConfig(configuration='eye_to_hand', scheme='pbvs', d_target=D_TARGET,
                         T_camera_pattern_desired=T_CAM_GOAL)
    nu = np.array([0.08, 0.02, 0.0, 0.0, 0.0, 0.05])
    W, dt = 1.4, 0.01
    sway = np.array([0.03, 0.0, 0.0, 0.0, 0.0, 0.004])   # e's share of the trunk sway
    q0 = np.array([-1.0, 0.2, -0.1])
    walk, plain = WalkAverage(W), MovingAverage(W)
    errs, lags = [], []
    t, k = 0.0, 0
    for n in range(1, 601):
        q = step_pose(q0, nu[[0, 1, 5]], t)
        out = _eye_to_hand_task(q, cfg)
        rate = predicted_error_rate(out.L_hat @ out.M, nu, Configuration.EYE_TO_HAND)
        t_next = round(n * dt, 10)
        walk.integrate(t, t_next, rate)
        t = t_next
        if t >= k / 12.0:          # a frame
            k += 1
            e = _eye_to_hand_task(step_pose(q0, nu[[0, 1, 5]], t), cfg).e
            seen = e + sway * math.sin(2 * math.pi * t / W)
            got, avg = walk.update(t, seen), plain.update(t, seen)
            if t > W + 0.1:
                errs.append(np.max(np.abs(got - e)))
                lags.append(np.max(np.abs(avg - e)))
    # ZOH rates (0.01 s) and the 12 Hz trapezoid of the sway bound the residual
    assert max(errs) < 1e-4
    assert min(lags) > 100 * max(errs)


def test_walk_average_rejects_bad_input():
    for bad in (0.0, -1.0, math.nan, 61.0):
        with pytest.raises(InvalidParameterError, match='window'):
            WalkAverage(bad)
    f = WalkAverage(1.0)
    f.integrate(0.0, 0.5, [1.0, 0.0])
    with pytest.raises(InvalidInputError, match='before'):
        f.integrate(0.2, 0.6, [1.0, 0.0])
    with pytest.raises(InvalidInputError, match='finite'):
        f.integrate(0.5, 0.6, [math.nan, 0.0])
    with pytest.raises(InvalidInputError, match='length'):
        f.update(0.1, [0.0, 0.0, 0.0])
    f.reset()
    np.testing.assert_array_equal(f.update(2.0, [1.0, 2.0]), [1.0, 2.0])
