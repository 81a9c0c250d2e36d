"""
The active-set polish: ProxSuite at a loose tolerance + polish gives quadprog's exact optimum.

Every expected solution is quadprog's (an independent active-set solver); the multipliers the
polish returns are checked against the KKT conditions directly.
"""

import dataclasses

from humanoid_vs_ros.errors import InvalidParameterError
from humanoid_vs_ros.walking import WalkingPatternGenerator, WPGParams
from humanoid_vs_ros.walking.mpc import HerdtQP, make_solver, polish, spd_inverse
import numpy as np
import pytest
import qpsolvers

REFERENCES = [(0.0, 0.0, 0.0)] * 5 + [(0.1, 0.0, 0.2)] * 25 + [(0.0, 0.04, -0.3)] * 20


def _problems():
    """Return the QPs of a short walk (start, forward + turn, lateral + turn), as built."""
    gen = WalkingPatternGenerator()
    problems = []
    for v in REFERENCES:
        for _ in range(gen.params.ticks_per_sample):
            gen.step(v)
        problems.append(gen.last_problem.copy())
    return problems


@pytest.fixture(scope='module')
def problems():
    return _problems()


def _quadprog(p):
    hi, lo = p.u < 1e19, p.l > -1e19
    G = np.vstack([p.C[hi], -p.C[lo]])
    h = np.concatenate([p.u[hi], -p.l[lo]])
    return qpsolvers.solve_qp(p.H, p.g, G, h, solver='quadprog')


def _assert_kkt(p, x, z, tol=1e-7):
    """Stationarity, feasibility, dual signs and complementarity of ``(x, z)``."""
    assert np.max(np.abs(p.H @ x + p.g + p.C.T @ z)) <= tol
    cx = p.C @ x
    assert np.all(cx <= p.u + 1e-9) and np.all(cx >= p.l - 1e-9)
    assert np.all(np.abs(cx[z > 0] - p.u[z > 0]) <= 1e-9)
    assert np.all(np.abs(cx[z < 0] - p.l[z < 0]) <= 1e-9)


def test_polish_turns_proxsuite_into_quadprogs_optimum(problems):
    """Even at eps_abs 1e-9 ProxSuite is off in the weakly curved jerks; the polish is exact."""
    n_active, raw = 0, 0.0
    for p in problems:
        x_ref = _quadprog(p)
        qp = make_solver(p, 1e-9, 1000, warm=False)
        qp.solve()
        x, z = np.array(qp.results.x), np.array(qp.results.z)
        raw = max(raw, float(np.max(np.abs(x - x_ref))))
        half = p.H.shape[0] // 2
        for block in (None, spd_inverse(p.H[:half, :half])):
            xp, zp, certified = polish(p, x, z, block_inverse=block)
            assert certified
            assert np.max(np.abs(xp - x_ref)) <= 1e-8
            _assert_kkt(p, xp, zp)
        n_active += int(np.count_nonzero(zp))
    assert n_active > 0     # the walk does press the ZMP / the steps against their bounds
    assert raw > 1e-8       # so the polish had something to correct


def test_polish_fixes_or_refuses_a_wrong_active_set(problems):
    for p in problems[::5]:
        x_ref = _quadprog(p)
        qp = make_solver(p, 1e-9, 1000, warm=False)
        qp.solve()
        x, z = np.array(qp.results.x), np.array(qp.results.z)
        wrong = -z                                   # every active row at the wrong bound
        wrong[np.flatnonzero(z == 0.0)[:3]] = 1.0    # and a few spurious rows at the upper
        xp, zp, certified = polish(p, x, wrong)
        if certified:
            assert np.max(np.abs(xp - x_ref)) <= 1e-8
            _assert_kkt(p, xp, zp)
        else:
            assert xp is x and zp is wrong


def test_cold_solves_at_the_loose_default_are_exact(problems):
    """Without a warm start (no schedule given) every solve is cold, hence tight, then exact."""
    prm = WPGParams()
    assert prm.qp_eps_abs >= 1e-5      # the exactness comes from the polish, not ProxSuite
    mpc = HerdtQP(prm)
    for p in problems:
        x, ok = mpc.solve(p)
        assert ok
        assert np.max(np.abs(x - _quadprog(p))) <= 1e-8
        _assert_kkt(p, x, mpc.last_z)


def test_warm_started_generator_plans_are_exact():
    """The generator's own warm-started loose solves, re-plan by re-plan, are quadprog's."""
    gen = WalkingPatternGenerator()
    worst = 0.0
    for v in REFERENCES:
        for _ in range(gen.params.ticks_per_sample):
            gen.step(v)
        p = gen.last_problem
        worst = max(worst, float(np.max(np.abs(gen.mpc.last_x - _quadprog(p)))))
        _assert_kkt(p, gen.mpc.last_x, gen.mpc.last_z)
    assert worst <= 1e-8
    assert gen.mpc.retries == 0


def test_unpolished_loose_solution_is_not_exact(problems):
    """Control: without the polish, the loose tolerance is visibly inaccurate."""
    mpc = HerdtQP(dataclasses.replace(WPGParams(), qp_polish=False))
    worst = max(float(np.max(np.abs(mpc.solve(p)[0] - _quadprog(p)))) for p in problems)
    assert worst > 1e-6


def test_resolve_tolerance_validated():
    with pytest.raises(InvalidParameterError, match='qp_eps_abs_resolve'):
        WPGParams(qp_eps_abs=1e-6, qp_eps_abs_resolve=1e-5)
    with pytest.raises(InvalidParameterError, match='qp_eps_abs_resolve'):
        WPGParams(qp_eps_abs_resolve=0.0)
