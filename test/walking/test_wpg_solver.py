"""
The QP solver path: optimality verified by the duality gap, a failed warm start retried cold.

``data/wpg_wrong_active_set.npz`` holds QP 213 of the benchmark's 60 s walk (re-plan at
21.3 s: last period of a single support while walking at (0.05, 0.02, 0.2), the swing target
frozen) and the warm start the generator gives it: the previous QP's optimum
shifted by one sample, footsteps and their duals matched by landing. From that guess, after
an update (the generator's sequence), ProxSuite at ``eps_abs = 1e-9`` meets its residual
test on a wrong active set in 2 iterations. The optimum is computed independently with
quadprog (a dual active-set method).
"""

from pathlib import Path

from humanoid_vs_ros.walking import WPGParams
from humanoid_vs_ros.walking.mpc import HerdtQP, make_solver, QPProblem
import numpy as np
import pytest
import quadprog

DATA = Path(__file__).resolve().parent / 'data'


def _case():
    d = np.load(DATA / 'wpg_wrong_active_set.npz')
    return QPProblem(d['H'], d['g'], d['C'], d['l'], d['u']), (d['x0'], d['z0'])


def _quadprog(p):
    """Optimum of ``min 1/2 x'Hx + g'x, l <= Cx <= u`` (infinite bounds dropped)."""
    hi, lo = p.u < 1e19, p.l > -1e19
    C = np.vstack([-p.C[hi], p.C[lo]]).T
    b = np.concatenate([-p.u[hi], p.l[lo]])
    return quadprog.solve_qp(p.H.copy(), -p.g, C, b, 0)[0]   # it factorises H in place


def _zmp_error(p, x, x_ref):
    """Largest previewed ZMP difference (m): the ZMP rows of C carry ``n . Pzu`` per sample."""
    params = WPGParams()
    mpc = HerdtQP(params)
    jerk, _ = mpc.split(x - x_ref)
    return float(np.max(np.abs(mpc.pred.zmp_u @ jerk)))


def test_residuals_alone_accept_a_wrong_active_set():
    problem, (x0, z0) = _case()
    params = WPGParams(qp_eps_abs=1e-9)
    qp = make_solver(problem, params)
    qp.settings.check_duality_gap = False
    qp.update(g=problem.g, C=problem.C, l=problem.l, u=problem.u)
    qp.solve(x0, None, z0)
    info = qp.results.info
    x_opt = _quadprog(problem)
    assert info.status.name == 'PROXQP_SOLVED'
    assert info.pri_res <= 1e-9 and info.dua_res <= 1e-9
    assert np.max(np.abs(np.array(qp.results.x) - x_opt)) > 0.1
    assert _zmp_error(problem, np.array(qp.results.x), x_opt) > 1e-3
    assert abs(info.duality_gap) > 1e-7          # ... but the duality gap is not closed
    x, ok = HerdtQP(params)._check(qp, problem)  # and the acceptance test rejects it
    assert not ok


@pytest.mark.parametrize('eps_abs', [1e-9, 1e-10])
def test_duality_gap_check_reaches_the_optimum(eps_abs):
    problem, guess = _case()
    mpc = HerdtQP(WPGParams(qp_eps_abs=eps_abs))
    mpc.solve_from(problem)                   # the instance exists, as in the generator
    x, ok = mpc.solve_from(problem, guess)
    assert ok and not mpc.last_retried and mpc.retries == 0
    assert mpc.last_iterations > 2            # ProxSuite left the wrong active set itself
    assert np.max(np.abs(x - _quadprog(problem))) <= 1e-5
    assert abs(mpc.qp.results.info.duality_gap) <= max(eps_abs, 1e-10)


def test_failed_warm_start_is_retried_cold():
    """An iteration budget too small to leave the wrong active set: the cold retry solves it."""
    problem, guess = _case()
    mpc = HerdtQP(WPGParams(qp_max_iter=12))
    x, ok = mpc.solve_from(problem)
    assert ok and mpc.retries == 0
    x, ok = mpc.solve_from(problem, guess)
    assert ok and mpc.last_retried and mpc.retries == 1
    assert np.max(np.abs(x - _quadprog(problem))) <= 1e-5
    x, ok = mpc.solve_from(problem)           # a cold failure is not retried: it would repeat
    assert ok and not mpc.last_retried and mpc.retries == 1


def test_shared_hessian_is_not_resent_and_a_changed_one_is():
    """Recorded QPs of several support phases in turn, read-only Hessians shared per phase."""
    ref = np.load(DATA / 'wpg_reference.npz')
    hessians = []
    for H in ref['d_qp_H']:
        H = H.copy()
        H.flags.writeable = False
        hessians.append(H)
    mpc = HerdtQP(WPGParams())
    order = np.argsort(ref['d_qp_H_index'], kind='stable')   # runs of one Hessian, then others
    for j in np.concatenate([order, order[::-1]]):
        p = QPProblem(hessians[ref['d_qp_H_index'][j]], ref['d_qp_g'][j], ref['d_qp_C'][j],
                      ref['d_qp_l'][j], ref['d_qp_u'][j])
        x, ok = mpc.solve_from(p)
        assert ok
        assert np.max(np.abs(x - _quadprog(p))) <= 1e-5
