"""Gait-cycle moving average of the task error against closed forms and a dense resampling."""

import math

from humanoid_vs_ros.core.filters import MovingAverage
from humanoid_vs_ros.errors import InvalidInputError, InvalidParameterError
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
