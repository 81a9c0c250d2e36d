"""
One conditioning rule for every law; the arbiter stops the robot and says why.

Each law ((7)/(14), (24), (38), (39)-(40), the slide law) gets L_hat = 0, a rank-5 L_hat, one
just below and one just above the stated threshold (sigma_min / sigma_max, built from chosen
singular values), NaN and inf. Accepted matrices are checked against the inverse written from
their SVD, an independent computation of L_hat^-1.
"""

import math

from humanoid_vs_ros.core import hierarchy, tbg
from humanoid_vs_ros.core.control_laws import (check_conditioning, Configuration,
                                               exponential_law, MIN_RECIPROCAL_CONDITION,
                                               tbg_law)
from humanoid_vs_ros.core.supervisor import ServoArbiter
from humanoid_vs_ros.errors import DegenerateGeometryError, InvalidInputError
import numpy as np
import pytest

CFG = Configuration.EYE_IN_HAND
E = np.array([0.3, -0.2, 0.1, 0.02, -0.05, 0.1])
RNG = np.random.default_rng(7)
U, _ = np.linalg.qr(RNG.normal(size=(6, 6)))
V, _ = np.linalg.qr(RNG.normal(size=(6, 6)))


def _with_singular_values(s) -> np.ndarray:
    """Return U diag(s) V^T: a matrix whose singular values are exactly ``s`` (6,)."""
    return U @ np.diag(s) @ V.T


RANK5 = _with_singular_values([2.0, 1.5, 1.0, 0.7, 0.3, 0.0])
BELOW = _with_singular_values([2.0, 1.0, 1.0, 1.0, 1.0, 2.0 * 0.5 * MIN_RECIPROCAL_CONDITION])
ABOVE = _with_singular_values([2.0, 1.0, 1.0, 1.0, 1.0, 2.0 * 2.0 * MIN_RECIPROCAL_CONDITION])
TASK = hierarchy.obstacle_task([0.4, 0.1], 0.5)     # inside the circle: e_o < 0
T_O = hierarchy.slide_tangent(TASK, 1.0)


def _laws():
    """Each law as f(J) -> nu (6,), J the matrix it inverts (L_hat or J_v)."""
    p = tbg.TBGParams(0.0, 10.0, 0.001, 0.01)
    return {
        'exponential (7)': lambda J, e=E: exponential_law(e, J, 0.5, CFG),
        'tbg (24)': lambda J, e=E: tbg_law(e, J, 3.0, p, CFG),
        'visual (24) in nu_m': lambda J, e=E: hierarchy.visual_law(e, J, 0.5, CFG),
        'hierarchical (38)': lambda J, e=E: hierarchy.hierarchical_law(
            e, J, TASK, 0.7, 0.5, CFG),
        'smooth (39)': lambda J, e=E: hierarchy.smooth_transition_law(
            e, J, TASK, 0.7, 0.5, 0.4, CFG),
        'slide': lambda J, e=E: hierarchy.slide_law(e, J, TASK, T_O, 0.05, 0.7, 0.5, 0.4, CFG),
    }


LAWS = _laws()


@pytest.mark.parametrize('law', LAWS)
@pytest.mark.parametrize('J, match', [(np.zeros((6, 6)), 'is zero'),
                                      (RANK5, 'singular or nearly'),
                                      (BELOW, 'singular or nearly')])
def test_every_law_refuses_a_zero_rank_deficient_or_near_singular_matrix(law, J, match):
    with pytest.raises(DegenerateGeometryError, match=match):
        LAWS[law](J)


@pytest.mark.parametrize('law', LAWS)
@pytest.mark.parametrize('bad', [math.nan, math.inf, -math.inf])
def test_every_law_refuses_nan_and_inf_in_the_matrix_and_in_e(law, bad):
    J = np.eye(6)
    J[2, 4] = bad
    with pytest.raises(InvalidInputError, match='NaN or inf'):
        LAWS[law](J)
    e = E.copy()
    e[1] = bad
    with pytest.raises(InvalidInputError, match='NaN or inf'):
        LAWS[law](np.eye(6), e)


def test_just_above_the_threshold_the_visual_laws_invert_exactly():
    """sigma_min / sigma_max = 2e-6: accepted; nu equals -lambda V diag(1/s) U^T e."""
    s = np.array([2.0, 1.0, 1.0, 1.0, 1.0, 2.0 * 2.0 * MIN_RECIPROCAL_CONDITION])
    inverse = V @ np.diag(1.0 / s) @ U.T
    for name in ('exponential (7)', 'visual (24) in nu_m'):
        nu = LAWS[name](ABOVE)
        np.testing.assert_allclose(nu, -0.5 * inverse @ E, rtol=1e-6)
    assert check_conditioning(ABOVE, 'J') is not None


def _arbiter(**p) -> ServoArbiter:
    base = {'law': 'tbg', 'obstacle_mode': 'none', 'tbg_duration': 10.0,
            'stale_timeout': 0.1, 'hold_time': 0.0}
    base.update(p)
    return ServoArbiter(base)


@pytest.mark.parametrize('L_hat, match', [(np.zeros((6, 6)), 'J_v = L_hat M is zero'),
                                          (RANK5, 'singular or nearly'),
                                          (BELOW, 'singular or nearly')])
@pytest.mark.parametrize('mode', ['none', 'switching', 'smooth'])
def test_the_arbiter_stops_with_the_reason_then_moves_on_a_good_task(L_hat, match, mode):
    arb = _arbiter(obstacle_mode=mode)
    arb.set_obstacle([0.3, 0.1])            # inside d_s = 0.5: (38) / (39) would act
    arb.set_task(E, np.eye(6), np.eye(6))
    assert not arb.step(0.0).stopped
    arb.set_task(E, L_hat, np.eye(6))
    cmd = arb.step(0.01)
    assert cmd.stopped and np.all(cmd.nu_m == 0.0) and np.all(cmd.cmd == 0.0)
    assert match in cmd.reason and 'the law refuses' in cmd.reason
    arb.set_obstacle([0.3, 0.1])
    arb.set_task(E, np.eye(6), np.eye(6))
    again = arb.step(0.02)
    assert not again.stopped and np.all(np.isfinite(again.nu_m)) and again.reason == ''


@pytest.mark.parametrize('bad', [math.nan, math.inf, -math.inf])
def test_a_non_finite_external_twist_stops_the_robot_and_says_so(bad):
    arb = _arbiter(law='external')
    arb.set_external([0.05, 0.0, 0.0, 0.0, 0.0, 0.1])
    good = arb.step(0.0)
    assert not good.stopped and good.cmd[0] == pytest.approx(0.05)
    twist = np.array([0.05, 0.0, 0.0, 0.0, 0.0, 0.1])
    twist[5] = bad
    arb.set_external(twist)
    cmd = arb.step(0.01)
    assert cmd.stopped and np.all(cmd.nu_m == 0.0) and np.all(cmd.cmd == 0.0)
    assert 'external twist nu_m contains NaN or inf' in cmd.reason
    arb.set_external([0.05, 0.0, 0.0, 0.0, 0.0, 0.1])
    assert not arb.step(0.02).stopped
