"""
One model of the walker: the arbiter's limits are the walking generator's own saturation.

:meth:`WalkingLimits.max_scale` (the arbiter's) against :meth:`WalkingLimits.saturate` (the walking
generator's), and both against the step-box arithmetic of the default parameters.
"""

import math

from humanoid_vs_ros.core.control_laws import CommandLimits
from humanoid_vs_ros.walking.params import WPGParams
import numpy as np
import pytest

P = WPGParams()
LIMITS = P.limits


def test_straight_lines_saturate_at_the_step_box_divided_by_the_step_period():
    """Forward 0.9 x 0.08 m and sideways 0.9 x (0.16 - 0.088) / 2 m per 0.7 s step."""
    ts = P.single_support + P.double_support
    forward = P.capability_factor * P.step_forward_max / ts
    backward = -P.capability_factor * P.step_forward_min / ts
    sideways = P.capability_factor * (P.step_lateral_max - P.step_lateral_min) / 2.0 / ts
    assert sideways == pytest.approx(0.0463, abs=1e-4)
    assert LIMITS.max_scale((1.0, 0.0, 0.0)) == pytest.approx(forward, rel=1e-8)
    assert LIMITS.max_scale((-1.0, 0.0, 0.0)) == pytest.approx(backward, rel=1e-8)
    assert LIMITS.max_scale((0.0, 1.0, 0.0)) == pytest.approx(sideways, rel=1e-8)
    # the walking generator's saturation of (0, 0.1, 0) and (0.07, 0.07, 0)
    np.testing.assert_allclose(LIMITS.saturate((0.0, 0.1, 0.0))[0], (0.0, sideways, 0.0))
    np.testing.assert_allclose(LIMITS.saturate((0.07, 0.07, 0.0))[0], (sideways, sideways, 0.0))
    assert LIMITS.max_scale((0.0, 0.0, 1.0)) == pytest.approx(
        P.capability_factor * P.step_turn_max / ts)
    assert math.isinf(LIMITS.max_scale((0.0, 0.0, 0.0)))


def test_max_scale_is_the_boundary_of_what_the_walking_generator_walks_unchanged():
    rng = np.random.default_rng(4)
    for _ in range(300):
        v = rng.uniform([-0.3, -0.2, -1.0], [0.3, 0.2, 1.0])
        k = LIMITS.max_scale(v)
        inside, changed_in = LIMITS.saturate(v * k * (1.0 - 1e-7))
        assert not changed_in, (v, k)
        np.testing.assert_allclose(inside, v * k * (1.0 - 1e-7))
        assert LIMITS.saturate(v * k * (1.0 + 1e-5))[1], (v, k)
        # the feasible scales of a direction are the interval [0, k]
        for f in np.linspace(0.0, 1.0, 15):
            assert LIMITS.feasible(v * k * f * (1.0 - 1e-7)), (v, k, f)


def test_the_arbiter_saturates_to_what_the_walker_walks():
    """Saturated with the walker's limits, the twist passes the walking generator unchanged."""
    limits = CommandLimits(0.1, 0.5, LIMITS.max_scale)
    rng = np.random.default_rng(5)
    for _ in range(200):
        nu = np.zeros(6)
        nu[[0, 1, 5]] = rng.uniform([-0.3, -0.3, -1.5], [0.3, 0.3, 1.5])
        nu[[2, 3, 4]] = rng.normal(size=3)
        sat = limits.saturate(nu)
        k = limits.scale(nu)
        np.testing.assert_allclose(sat, k * nu)                     # the direction is kept
        cmd = sat[[0, 1, 5]]
        assert np.hypot(cmd[0], cmd[1]) <= 0.1 + 1e-12 and abs(cmd[2]) <= 0.5 + 1e-12
        assert not LIMITS.saturate(cmd * (1.0 - 1e-9))[1]
    # without the walker: the isotropic bounds alone (another walk engine)
    iso = CommandLimits(0.1, 0.5)
    np.testing.assert_allclose(iso.saturate(np.array([0.0, 0.2, 0, 0, 0, 0.0]))[:2], (0.0, 0.1))
