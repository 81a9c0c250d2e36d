# Copyright 2026 humanoid_vs_ros maintainers. BSD-3-Clause.
"""TBG eqs. (22), (23), (25), (31): checked against RK4 integration and finite differences."""

from humanoid_vs_ros.core import tbg
from humanoid_vs_ros.errors import InvalidParameterError
import numpy as np
import pytest


def _rk4(f, y0, t_grid):
    ys = [y0]
    y = y0
    for ta, tb in zip(t_grid[:-1], t_grid[1:]):
        dt = tb - ta
        k1 = f(ta, y)
        k2 = f(ta + dt / 2, y + dt / 2 * k1)
        k3 = f(ta + dt / 2, y + dt / 2 * k2)
        k4 = f(tb, y + dt * k3)
        y = y + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        ys.append(y)
    return np.array(ys)


@pytest.mark.parametrize('p', [tbg.TBGParams(0.0, 39.0, 0.001, 0.01),
                               tbg.TBGParams(2.0, 22.0, 0.05, 0.2)])
def test_integrated_error_matches_closed_form_and_converges_at_tf(p):
    t_grid = np.linspace(p.t0, p.tf, int((p.tf - p.t0) / 1e-3) + 1)
    e0s = np.array([1.0, -3.5, 0.02])
    ys = _rk4(lambda t, e: -float(tbg.gain(t, p)) * e, e0s, t_grid)
    expected = tbg.closed_form_error(t_grid, e0s, p)
    np.testing.assert_allclose(ys, expected, rtol=1e-6, atol=0)
    bound = p.delta / (1 + p.delta) * np.abs(e0s) * (1 + 1e-6)
    assert np.all(np.abs(ys[-1]) <= bound)
    # The same fraction of the initial error remains at tf whatever e(t0): convergence time is tf.
    np.testing.assert_allclose(ys[-1] / e0s, ys[-1, 0] / e0s[0], rtol=1e-6)


def test_gain_lower_bound_and_continuity():
    p = tbg.TBGParams(1.0, 21.0, 0.001, 0.05)
    t = np.linspace(-5.0, 30.0, 350001)
    lam = tbg.gain(t, p)
    assert np.all(lam >= p.lambda0)
    assert np.all(np.isfinite(lam))
    hv, hd = tbg.h(t, p), tbg.h_dot(t, p)
    assert hv.min() >= 0.0 and hv.max() <= 1.0
    dt = t[1] - t[0]
    # Continuity: no jump between neighbouring samples beyond the local slope.
    assert np.max(np.abs(np.diff(hv))) <= np.max(np.abs(hd)) * dt * 1.0001
    assert np.max(np.abs(np.diff(hd))) < 1e-5
    assert np.max(np.abs(np.diff(lam))) < 1e-2
    # h_dot equals a central finite difference of h everywhere (h is C1 at t0 and tf).
    eps = 1e-6
    fd = (tbg.h(t + eps, p) - tbg.h(t - eps, p)) / (2 * eps)
    np.testing.assert_allclose(hd, fd, atol=1e-6)
    # Outside [t0, tf]: h = 0 before, 1 after, lambda = lambda0.
    assert tbg.h(0.0, p) == 0.0 and tbg.h(25.0, p) == 1.0
    assert tbg.gain(0.0, p) == p.lambda0 and tbg.gain(25.0, p) == p.lambda0


@pytest.mark.parametrize('kwargs, name', [
    ({'t0': 5.0, 'tf': 5.0}, 'tf'), ({'t0': 5.0, 'tf': 1.0}, 'tf'),
    ({'delta': 0.0}, 'delta'), ({'delta': 0.1}, 'delta'), ({'delta': -0.01}, 'delta'),
    ({'lambda0': 0.0}, 'lambda0'), ({'lambda0': -1.0}, 'lambda0'),
    ({'tf': float('nan')}, 'tf'),
])
def test_invalid_parameters_raise_naming_the_parameter(kwargs, name):
    with pytest.raises(ValueError, match=name) as info:
        tbg.TBGParams(**kwargs)
    assert isinstance(info.value, InvalidParameterError)
