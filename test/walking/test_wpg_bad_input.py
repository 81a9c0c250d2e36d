"""Bad input and failures: rejected/saturated references, solver failure -> safe stop."""

from humanoid_vs_ros.errors import InvalidInputError
from humanoid_vs_ros.walking import WalkingPatternGenerator, WPGStatus
from humanoid_vs_ros.walking.mpc import QPProblem
import numpy as np
import pytest
import wpg_checks as chk


def _walk(gen, v, seconds):
    out = []
    for _ in range(int(round(seconds / gen.params.control_period))):
        out.append(gen.step(v))
    return out


@pytest.mark.parametrize('bad', [(np.nan, 0.0, 0.0), (0.1, np.inf, 0.0), (0.0, 0.0, -np.inf),
                                 (0.1, 0.0), 'fast', None, [[0.1, 0.0, 0.0]] * 2,
                                 {'vx': 0.1}])
def test_bad_reference_rejected_and_last_plan_kept(bad):
    gen, twin = WalkingPatternGenerator(), WalkingPatternGenerator()
    _walk(gen, (0.1, 0.0, 0.0), 2.05)
    _walk(twin, (0.1, 0.0, 0.0), 2.05)
    for k in range(30):   # across a re-plan instant
        s = gen.step(bad)
        ref = twin.step((0.1, 0.0, 0.0))
        assert gen.status == WPGStatus.REJECTED_INPUT
        assert gen.status_message
        # same as a twin fed the last valid reference (ProxSuite repeats to round-off)
        assert np.allclose(s.com_pos, ref.com_pos, atol=1e-9)
        assert np.allclose(s.zmp, ref.zmp, atol=1e-9)
        assert np.allclose(s.left_foot, ref.left_foot, atol=1e-9)
    s = gen.step((0.1, 0.0, 0.0))
    assert gen.status == WPGStatus.OK


def test_reference_beyond_capability_is_saturated():
    gen = WalkingPatternGenerator()
    samples, statuses, plans, refs = chk.run(gen, lambda t: (1.0, 0.5, 2.0), 8.0)
    assert set(statuses) == {WPGStatus.SATURATED}
    assert 'saturated' in gen.status_message
    applied = gen.applied_reference
    assert abs(applied[2]) < 2.0 and np.linalg.norm(applied[:2]) < np.linalg.norm([1.0, 0.5])
    worst, worst_k, tol = chk.zmp_violations(gen, samples)
    assert worst_k >= -1e-6 and worst >= -tol - 1e-6
    assert all(ok for _, ok in chk.step_feasible(gen.landed_footsteps))
    assert np.all(np.isfinite([s.com_pos for s in samples]))


def _infeasible_at(gen, attempts):
    """
    Make every QP of the re-plan instants ``attempts`` infeasible.

    The second ZMP row becomes a copy of the first with a disjoint interval: one linear form
    of x asked to lie in [l_0, u_0] and in [u_0 + 0.05, u_0 + 0.1].
    """
    build = gen.mpc.build

    def infeasible(*args, **kwargs):
        problem = build(*args, **kwargs)
        if gen.replan_attempts in attempts:
            C, lo, hi = problem.C.copy(), problem.l.copy(), problem.u.copy()
            C[1] = C[0]
            lo[1], hi[1] = hi[0] + 0.05, hi[0] + 0.1
            problem = QPProblem(problem.H, problem.g, C, lo, hi)
        return problem
    gen.mpc.build = infeasible


def test_one_infeasible_replan_stops_the_robot_then_it_walks_on():
    """One re-plan's QP infeasible (real ProxSuite): stop, stand, then walk on by itself."""
    gen = WalkingPatternGenerator()
    tps = gen.params.ticks_per_sample
    v = (0.1, 0.0, 0.0)
    samples = _walk(gen, v, 3.0)            # 30 re-plans
    bad = gen.replan_attempts + 1
    _infeasible_at(gen, {bad})
    x_fail = samples[-1].com_pos[0]
    log = []                                # (re-plan attempt, status, applied vx, phase)
    later, solver, message = [], {}, {}
    for _ in range(int(round(12.0 / gen.params.control_period))):
        s = gen.step(v)
        later.append(s)
        if gen.tick % tps == 1:             # the tick of a re-plan
            log.append((gen.replan_attempts, gen.status, gen.applied_reference[0],
                        gen.phase.phase.value))
            solver[gen.replan_attempts] = str(gen.mpc.last_status)
            message[gen.replan_attempts] = gen.status_message
    status_of = {a: st for a, st, _, _ in log}
    assert status_of[bad] == WPGStatus.SOLVER_FAILED_STOPPING
    assert not solver[bad].endswith('SOLVED') and 'ProxSuite failed' in message[bad]
    assert all(v.endswith('SOLVED') for a, v in solver.items() if a != bad)
    assert gen.solver_failures == 1 and gen.recoveries == 1 and not gen.latched
    # stopping: zero reference from the failure until the robot stands
    stand = next(a for a, _, _, ph in log if a > bad and ph == 'standing')
    assert all(vx == 0.0 for a, _, vx, _ in log if bad <= a <= stand)
    # stopping until then; the first solve while standing clears the fault
    assert all(st == WPGStatus.SOLVER_FAILED_STOPPING for a, st, _, _ in log if bad <= a < stand)
    assert status_of[stand] == WPGStatus.OK
    k_stand = (stand - 1) * tps - len(samples)
    standing = later[k_stand]
    assert np.linalg.norm(standing.com_vel[:2]) < 0.05
    d = standing.right_foot[:2] - standing.left_foot[:2]
    assert np.linalg.norm(d) == pytest.approx(gen.params.foot_spacing, abs=1e-6)
    # then it walks on with the reference given, with no further failure
    assert all(st in (WPGStatus.OK, WPGStatus.SATURATED) and vx > 0.0
               for a, st, vx, _ in log if a > stand)
    end = later[-1]
    assert end.com_pos[0] - standing.com_pos[0] > 0.3          # > 4 s of walking at ~0.1 m/s
    assert standing.com_pos[0] > x_fail                         # it stopped forward, no jump back
    worst, worst_k, tol = chk.zmp_violations(gen, samples + later)
    assert worst_k >= -1e-6 and worst >= -tol - 1e-6
    assert all(ok for _, ok in chk.step_feasible(gen.landed_footsteps))


def test_failures_in_a_row_latch_at_the_stated_limit():
    """Every re-plan failing: stop at once, latched after solver_failure_limit, reset clears."""
    gen = WalkingPatternGenerator()
    limit = gen.params.solver_failure_limit
    tps = gen.params.ticks_per_sample
    samples = _walk(gen, (0.1, 0.0, 0.0), 3.0)
    gen.mpc.qp.settings.max_iter = 1   # the real ProxSuite instance can no longer converge
    first = gen.replan_attempts + 1
    statuses, later = {}, []
    for _ in range(int(round(5.0 / gen.params.control_period))):
        later.append(gen.step((0.1, 0.0, 0.0)))
        if gen.tick % tps == 1:
            statuses[gen.replan_attempts] = (gen.status, gen.consecutive_failures)
    for k in range(limit - 1):
        assert statuses[first + k] == (WPGStatus.SOLVER_FAILED_STOPPING, k + 1)
    assert statuses[first + limit - 1] == (WPGStatus.SOLVER_FAILED_LATCHED, limit)
    assert gen.status == WPGStatus.SOLVER_FAILED_LATCHED and gen.latched
    assert 'ProxSuite' in gen.status_message and f'limit {limit}' in gen.status_message
    assert gen.recoveries == 0
    end = later[-1]
    assert end.support.value == 'double'
    assert np.linalg.norm(end.com_vel[:2]) < 1e-3
    d = end.right_foot[:2] - end.left_foot[:2]
    assert np.linalg.norm(d) == pytest.approx(gen.params.foot_spacing, abs=1e-6)
    worst, worst_k, tol = chk.zmp_violations(gen, samples + later)
    assert worst_k >= -1e-6 and worst >= -tol - 1e-6
    gen.reset()
    assert not gen.latched and gen.consecutive_failures == 0
    gen.step((0.1, 0.0, 0.0))
    assert gen.status == WPGStatus.OK


def test_reset_rejects_malformed_poses():
    gen = WalkingPatternGenerator()
    with pytest.raises(InvalidInputError, match='left_foot'):
        gen.reset([np.nan, 0.0, 0.0], [0.0, -0.05, 0.0])
    with pytest.raises(InvalidInputError, match='right_foot'):
        gen.reset([0.0, 0.05, 0.0], [0.0, 0.0])
    with pytest.raises(InvalidInputError, match='com'):
        gen.reset(com=[0.0, np.inf])
