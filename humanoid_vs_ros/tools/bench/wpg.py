"""
``hvs-bench wpg``: the walking generator's re-plans and QPs, ProxSuite against quadprog and daqp.

A walking run (forward, lateral, turning, combined, stops; 60 s, 600 re-plans by default) is
made three times with the same references, so the same QPs: (1) recording a copy of every QP
and schedule (not timed); (2) timing each whole re-plan and the solve inside it, with
quadprog (called directly) solving the same QP right after each re-plan, so both medians come
from one stretch of time; (3) replaying the recorded QPs, all solvers interleaved QP by QP:
ProxSuite warm-started exactly as the generator does (shifted primal/dual guess, duality gap
verified, cold retry), quadprog called directly and through qpsolvers, daqp through qpsolvers
(two-sided rows split into ``G x <= h``); then ProxSuite cold (a fresh instance per QP: init
+ solve) in a pass of its own. Input preparation (copies, the split) is outside the timed
regions, made just before each call (in the generator, too, the QP is in cache). Solutions
are compared with daqp's, in the decision vector and in the previewed ZMP/CoM and footsteps.
"""

import argparse
import json
import platform
import sys
import time

from humanoid_vs_ros.walking import WalkingPatternGenerator, WPGParams
from humanoid_vs_ros.walking.mpc import HerdtQP, make_solver, QPProblem
import numpy as np

SEGMENTS = [  # (duration s, (vx, vy, wz))
    (1.0, (0.0, 0.0, 0.0)), (8.0, (0.1, 0.0, 0.0)), (6.0, (0.0, 0.04, 0.0)),
    (6.0, (0.0, 0.0, 0.3)), (6.0, (0.05, 0.02, 0.2)), (3.0, (0.0, 0.0, 0.0)),
    (6.0, (-0.04, 0.0, -0.3)), (6.0, (0.08, -0.02, 0.0)), (6.0, (0.0, 0.0, -0.5)),
    (6.0, (0.06, 0.0, 0.4)), (6.0, (0.0, 0.0, 0.0)),
]


def reference(t: float) -> tuple:
    """Return the benchmark schedule's reference ``(vx, vy, wz)`` at time ``t`` (s)."""
    start = 0.0
    for duration, v in SEGMENTS:
        if t < start + duration:
            return v
        start += duration
    return (0.0, 0.0, 0.0)


def _walk(gen, duration: float, after_replan=None) -> None:
    """Step ``gen`` over the schedule; call ``after_replan(i)`` after the i-th re-plan."""
    dt = gen.params.control_period
    tps = gen.params.ticks_per_sample
    for k in range(int(round(duration / dt))):
        gen.step(reference(k * dt))
        if after_replan is not None and k % tps == 0:
            after_replan(k // tps)


def record(params: WPGParams, duration: float) -> dict:
    """
    Run the generator; keep a copy of each QP with its schedule and re-plan index (not timed).

    Hessians are copied once per builder array and kept read-only, so the replay hands
    ProxSuite a new Hessian exactly when the generator did.
    """
    gen = WalkingPatternGenerator(params)
    rec = {'problems': [], 'scheds': [], 'k': []}
    hessians = {}
    solve = gen.mpc.solve

    def recording_solve(problem, sched=None, k_now=0):
        out = solve(problem, sched, k_now)
        kept = hessians.get(id(problem.H))
        if kept is None or kept[0] is not problem.H:
            H = problem.H.copy()
            H.flags.writeable = False
            kept = hessians[id(problem.H)] = (problem.H, H)
        copy = problem.copy()
        copy.H = kept[1]
        rec['problems'].append(copy)
        rec['scheds'].append(sched)
        rec['k'].append(k_now)
        return out

    gen.mpc.solve = recording_solve
    _walk(gen, duration)
    rec['retries'] = gen.mpc.retries
    return rec


def _fresh(p) -> QPProblem:
    """Copy ``p``'s arrays, keeping its (read-only, shared) Hessian."""
    return QPProblem(p.H, p.g.copy(), p.C.copy(), p.l.copy(), p.u.copy())


def _quadprog_inputs(p) -> tuple:
    """``quadprog.solve_qp`` arguments for ``p`` (it factorises its H argument in place)."""
    hi, lo = p.u < 1e19, p.l > -1e19
    C = np.ascontiguousarray(np.vstack([-p.C[hi], p.C[lo]]).T)
    return p.H.copy(), -p.g, C, np.concatenate([-p.u[hi], p.l[lo]]), 0


def _inequalities(p) -> tuple:
    """Split ``l <= C x <= u`` into ``G x <= h`` without the disabled (infinite) rows."""
    hi, lo = p.u < 1e19, p.l > -1e19
    return np.vstack([p.C[hi], -p.C[lo]]), np.concatenate([p.u[hi], -p.l[lo]])


def time_generator(params: WPGParams, duration: float, rec: dict) -> dict:
    """Time each re-plan and its solve; quadprog solves the recorded same QP right after."""
    import quadprog  # benchmark-only dependency
    gen = WalkingPatternGenerator(params)
    out = {'replan_s': [], 'solve_s': [], 'proxsuite_s': [], 'quadprog_s': []}
    mpc, solve, replan = gen.mpc, gen.mpc.solve, gen._replan

    def timed_solve(problem, sched=None, k_now=0):
        t0 = time.perf_counter()
        result = solve(problem, sched, k_now)
        out['solve_s'].append(time.perf_counter() - t0)
        out['proxsuite_s'].append(mpc.timing['proxsuite_s'])
        return result

    def timed_replan(v):
        t0 = time.perf_counter()
        result = replan(v)
        out['replan_s'].append(time.perf_counter() - t0)
        return result

    def quadprog_after(i):
        if i < len(rec['problems']):
            args = _quadprog_inputs(rec['problems'][i])
            t0 = time.perf_counter()
            quadprog.solve_qp(*args)
            out['quadprog_s'].append(time.perf_counter() - t0)

    mpc.solve = timed_solve
    gen._replan = timed_replan
    _walk(gen, duration, quadprog_after)
    out['retries'] = mpc.retries
    return out


def _stats(seconds) -> dict:
    """Median, p99 and mean in microseconds."""
    arr = np.asarray(seconds) * 1e6
    return {'median_us': float(np.median(arr)), 'p99_us': float(np.percentile(arr, 99)),
            'mean_us': float(np.mean(arr))}


def run_solvers(rec: dict, params: WPGParams) -> dict:
    """Solve the recorded sequence with every solver, interleaved QP by QP (cold apart)."""
    import qpsolvers  # benchmark-only dependencies
    import quadprog
    probs = rec['problems']
    names = ('proxsuite_warm', 'proxsuite_cold', 'quadprog_direct', 'quadprog_qpsolvers', 'daqp')
    out = {name: {'x': [], 't': []} for name in names}
    warm, checker = HerdtQP(params), HerdtQP(params)
    iterations, retried, verified, gaps, cold_ok, calls = [], [], [], [], [], []
    for i, p in enumerate(probs):
        # Each solver gets fresh copies of the QP made just before its call, untimed: in the
        # generator the QP is in cache, written by the build a moment before.
        # (a) ProxSuite warm: the generator's own path (shifted guess, gap check, retry).
        q = _fresh(p)
        t0 = time.perf_counter()
        x, ok = warm.solve(q, rec['scheds'][i], rec['k'][i])
        t1 = time.perf_counter()
        out['proxsuite_warm']['t'].append(t1 - t0)
        out['proxsuite_warm']['x'].append(x)
        calls.append(warm.timing['proxsuite_s'])
        iterations.append(warm.last_iterations)
        retried.append(warm.last_retried)
        verified.append(ok)
        gaps.append(abs(warm.qp.results.info.duality_gap))
        # (c) quadprog called directly, (d) quadprog and (e) daqp through qpsolvers.
        args = _quadprog_inputs(p)
        t0 = time.perf_counter()
        x = quadprog.solve_qp(*args)[0]
        t1 = time.perf_counter()
        out['quadprog_direct']['t'].append(t1 - t0)
        out['quadprog_direct']['x'].append(x)
        for name, solver in (('quadprog_qpsolvers', 'quadprog'), ('daqp', 'daqp')):
            args = (p.H.copy(), p.g.copy()) + _inequalities(p)
            t0 = time.perf_counter()
            x = qpsolvers.solve_qp(*args, solver=solver)
            t1 = time.perf_counter()
            out[name]['t'].append(t1 - t0)
            out[name]['x'].append(np.full(p.H.shape[0], np.nan) if x is None else x)
    # (b) ProxSuite cold, in a pass of its own (a fresh instance per QP: init + solve, the same
    # acceptance test); its allocations would otherwise evict the others' data between calls.
    for p in probs:
        q = _fresh(p)
        t0 = time.perf_counter()
        qp = make_solver(q, params)
        qp.solve()
        x, ok = checker._check(qp, q)
        t1 = time.perf_counter()
        out['proxsuite_cold']['t'].append(t1 - t0)
        out['proxsuite_cold']['x'].append(x)
        cold_ok.append(ok)
    its = np.array(iterations)
    out['proxsuite_warm'].update({
        'retries': warm.retries, 'retry_cases': [i for i, r in enumerate(retried) if r],
        'iterations': {'median': float(np.median(its)), 'p99': float(np.percentile(its, 99)),
                       'max': int(its.max()), 'mean': float(its.mean())},
        'verified': int(sum(verified)), 'max_abs_duality_gap': float(max(gaps)),
        'proxsuite_calls': _stats(calls)})
    out['proxsuite_cold']['verified'] = int(sum(cold_ok))
    return out


def agreement(rec: dict, out: dict, params: WPGParams) -> dict:
    """Max deviation from daqp: decision vector, and previewed ZMP/CoM (m), per solver."""
    mpc = HerdtQP(params)
    ref = out['daqp']['x']
    res = {}
    for name, data in out.items():
        dx, dzmp, dfeet = 0.0, 0.0, 0.0
        for x, xr in zip(data['x'], ref):
            d = x - xr
            dx = max(dx, float(np.max(np.abs(d))))
            jerk, feet = mpc.split(d)
            dzmp = max(dzmp, float(np.max(np.abs(mpc.pred.zmp_u @ jerk))),
                       float(np.max(np.abs(mpc.pred.pos_u @ jerk))))
            dfeet = max(dfeet, float(np.max(np.abs(feet))))
        res[name] = {'max_dx': dx, 'max_preview_m': dzmp, 'max_footstep_m': dfeet}
    return res


def main(argv=None) -> int:
    """Run the benchmark; print a table; optionally write the figures to ``--json``."""
    parser = argparse.ArgumentParser(prog='hvs-bench wpg', description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--json', metavar='FILE', help='write the figures as JSON')
    parser.add_argument('--duration', type=float, default=60.0,
                        help='walking run length in s (10 QPs per s; default 60 -> 600 QPs)')
    parser.add_argument('--tolerance', type=float, default=1e-5,
                        help='agreement tolerance on the solution (default 1e-5)')
    args = parser.parse_args(argv)
    params = WPGParams()
    rec = record(params, args.duration)
    gen = time_generator(params, args.duration, rec)
    out = run_solvers(rec, params)
    agree = agreement(rec, out, params)
    p0 = rec['problems'][0]
    figures = {'n_qp': len(rec['problems']),
               'sizes': {'n_var': int(p0.H.shape[0]), 'n_in': int(p0.C.shape[0])},
               'eps_abs': params.qp_eps_abs, 'duality_gap': params.qp_duality_gap,
               'machine': platform.platform(), 'python': sys.version.split()[0],
               'solvers': {}}
    for name, data in out.items():
        entry = _stats(data['t'])
        entry.update(agree[name])
        entry.update({k: v for k, v in data.items() if k not in ('x', 't')})
        figures['solvers'][name] = entry
    figures['generator'] = {'replan': _stats(gen['replan_s']),
                            'solve_in_replan': _stats(gen['solve_s']),
                            'proxsuite_in_replan': _stats(gen['proxsuite_s']),
                            'quadprog_between_replans': _stats(gen['quadprog_s']),
                            'retries': gen['retries'], 'retries_recording': rec['retries']}
    s, g = figures['solvers'], figures['generator']
    compared = [k for k in s if k != 'daqp']
    warm, quad = s['proxsuite_warm']['median_us'], s['quadprog_direct']['median_us']
    replan, quad_g = g['replan']['median_us'], g['quadprog_between_replans']['median_us']
    figures['targets'] = {
        'warm_over_quadprog': warm / quad,
        'warm_within_1p5x': bool(warm <= 1.5 * quad),
        'replan_over_quadprog': replan / quad_g,
        'replan_over_quadprog_replay': replan / quad,
        'replan_within_6x': bool(replan <= 6.0 * quad_g),
        'all_verified': bool(s['proxsuite_warm']['verified'] == figures['n_qp']),
        'all_agree': bool(all(s[k]['max_dx'] <= args.tolerance for k in compared)),
        'all_agree_preview_m': bool(all(
            s[k]['max_preview_m'] <= args.tolerance
            and s[k]['max_footstep_m'] <= args.tolerance for k in compared)),
        'compared': compared,
        'tolerance': args.tolerance,
    }
    print(f"hvs-bench wpg: {figures['n_qp']} QPs ({figures['sizes']['n_var']} variables, "
          f"{figures['sizes']['n_in']} two-sided rows), eps_abs {params.qp_eps_abs:g}, "
          f'duality gap {params.qp_duality_gap:g}; solvers interleaved QP by QP')
    print(f"{'solver':20s} {'median us':>10s} {'p99 us':>10s} {'max|dx|':>10s} "
          f"{'max dZMP m':>11s} {'max dfoot m':>11s}")
    for name, e in s.items():
        print(f"{name:20s} {e['median_us']:10.1f} {e['p99_us']:10.1f} {e['max_dx']:10.2e} "
              f"{e['max_preview_m']:11.2e} {e['max_footstep_m']:11.2e}")
    w = s['proxsuite_warm']
    it = w['iterations']
    print(f"proxsuite_warm: ProxSuite's update + solve alone median "
          f"{w['proxsuite_calls']['median_us']:.1f} us; iterations median {it['median']:.0f}, "
          f"p99 {it['p99']:.0f}, max "
          f"{it['max']}; verified optimal {w['verified']}/{figures['n_qp']} (max |duality gap| "
          f"{w['max_abs_duality_gap']:.1e}); cold retries {w['retries']} "
          f"(QPs {w['retry_cases']}); proxsuite_cold verified "
          f"{s['proxsuite_cold']['verified']}/{figures['n_qp']}")
    print(f"generator re-plan median {g['replan']['median_us']:.1f} us (p99 "
          f"{g['replan']['p99_us']:.1f}); solve inside it {g['solve_in_replan']['median_us']:.1f}"
          f" us (ProxSuite update+solve {g['proxsuite_in_replan']['median_us']:.1f}); quadprog "
          f"on the same QPs between re-plans {quad_g:.1f} us; retries {g['retries']}")
    t = figures['targets']
    print(f"targets: warm/quadprog = {t['warm_over_quadprog']:.2f} (<= 1.5: "
          f"{t['warm_within_1p5x']}); re-plan/quadprog = {t['replan_over_quadprog']:.2f} "
          f"(<= 6: {t['replan_within_6x']}; {t['replan_over_quadprog_replay']:.2f} against the "
          f"replay's quadprog); all verified: {t['all_verified']}; agree {t['tolerance']:g} on "
          f"x: {t['all_agree']}, on ZMP/footsteps: {t['all_agree_preview_m']}")
    if args.json:
        with open(args.json, 'w', encoding='utf-8') as stream:
            json.dump(figures, stream, indent=2)
    return 0


if __name__ == '__main__':
    sys.exit(main())
