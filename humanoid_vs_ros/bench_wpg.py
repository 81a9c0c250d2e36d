"""
``hvs-bench wpg``: the walking generator's QPs on ProxSuite (warm / cold), quadprog and daqp.

A 60 s walking run (forward, lateral, turning, combined, stops) records every re-plan QP with
the generator's own timings (whole re-plan, and the solve inside it). The recorded sequence is
then solved again, on identical matrices, by (a) ProxSuite warm-started as the generator does
(shifted primal/dual guess, active-set polish), (b) ProxSuite cold (fresh instance: init +
solve + the same polish; its unpolished answer is reported too), (c) quadprog and (d) daqp cold
through qpsolvers (two-sided rows split into ``G x <= h``, conversion not timed). Solutions are
compared with daqp's, in the decision vector and in the previewed ZMP/CoM and footsteps (m).
"""

import argparse
import json
import platform
import sys
import time

from humanoid_vs_ros.walking import WalkingPatternGenerator, WPGParams
from humanoid_vs_ros.walking.mpc import HerdtQP, make_solver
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


def record(params: WPGParams, duration: float) -> dict:
    """Run the generator; record each QP, its schedule, state, and the re-plan/solve timings."""
    gen = WalkingPatternGenerator(params)
    rec = {'problems': [], 'scheds': [], 'states': [], 'k': [], 'solve_s': [], 'replan_s': [],
           'x': [], 'proxsuite_s': [], 'polish_s': []}
    mpc = gen.mpc
    solve = mpc.solve

    def timed_solve(problem, sched=None, k_now=0):
        t0 = time.perf_counter()
        x, ok = solve(problem, sched, k_now)
        rec['solve_s'].append(time.perf_counter() - t0)
        rec['proxsuite_s'].append(mpc.timing['proxsuite_s'])
        rec['polish_s'].append(mpc.timing['polish_s'])
        rec['problems'].append(problem.copy())
        rec['scheds'].append(sched)
        rec['states'].append(gen.state.copy())
        rec['k'].append(k_now)
        rec['x'].append(np.array(x))
        return x, ok

    mpc.solve = timed_solve
    replan = gen._replan

    def timed_replan(v):
        t0 = time.perf_counter()
        out = replan(v)
        rec['replan_s'].append(time.perf_counter() - t0)
        return out

    gen._replan = timed_replan
    dt = params.control_period
    for k in range(int(round(duration / dt))):
        gen.step(reference(k * dt))
    rec['retries'] = mpc.retries
    rec['statuses_ok'] = gen.status.value
    return rec


def _inequalities(problem) -> tuple:
    """Split ``l <= C x <= u`` into ``G x <= h`` without the disabled (infinite) rows."""
    hi = problem.u < 1e19
    lo = problem.l > -1e19
    G = np.vstack([problem.C[hi], -problem.C[lo]])
    h = np.concatenate([problem.u[hi], -problem.l[lo]])
    return G, h


def _stats(seconds) -> dict:
    """Median and p99 in microseconds."""
    arr = np.asarray(seconds) * 1e6
    return {'median_us': float(np.median(arr)), 'p99_us': float(np.percentile(arr, 99)),
            'mean_us': float(np.mean(arr))}


def run_solvers(rec: dict, params: WPGParams) -> dict:
    """Solve the recorded sequence with every solver; return timings and solutions."""
    import qpsolvers  # benchmark-only dependency
    probs = rec['problems']
    out = {}
    # (a) ProxSuite warm, exactly the generator's path (shifted guess), fresh instance.
    mpc = HerdtQP(params)
    xs, ts, ts_ps, its = [], [], [], []
    for p, sched, k in zip(probs, rec['scheds'], rec['k']):
        t0 = time.perf_counter()
        x, ok = mpc.solve(p, sched, k)
        ts.append(time.perf_counter() - t0)
        ts_ps.append(mpc.timing['proxsuite_s'])
        its.append(mpc.qp.results.info.iter)
        xs.append(np.array(x))
    out['proxsuite_warm'] = {'x': xs, 't': ts, 't_solve_only': ts_ps, 'retries': mpc.retries,
                             'iterations_median': float(np.median(its))}
    # (b) ProxSuite cold: a fresh instance per QP (init + solve), no initial guess, then the
    # generator's acceptance check and polish; the raw ProxSuite answer is kept as well.
    checker = HerdtQP(params)
    xs, xs_raw, ts, ts_solve = [], [], [], []
    for p in probs:
        t0 = time.perf_counter()
        qp = make_solver(p, params)
        t1 = time.perf_counter()
        qp.solve()
        x, ok = checker._check(qp, p)
        t2 = time.perf_counter()
        ts.append(t2 - t0)
        ts_solve.append(t2 - t1)
        xs.append(np.array(x))
        xs_raw.append(np.array(qp.results.x))
    out['proxsuite_cold'] = {'x': xs, 't': ts, 't_solve_only': ts_solve}
    out['proxsuite_cold_unpolished'] = {'x': xs_raw, 't': ts}
    # (c), (d) quadprog and daqp via qpsolvers, cold.
    for name in ('quadprog', 'daqp'):
        xs, ts = [], []
        for p in probs:
            G, h = _inequalities(p)
            t0 = time.perf_counter()
            x = qpsolvers.solve_qp(p.H, p.g, G, h, solver=name)
            ts.append(time.perf_counter() - t0)
            xs.append(np.full(p.H.shape[0], np.nan) if x is None else np.asarray(x))
        out[name] = {'x': xs, 't': ts}
    return out


def agreement(rec: dict, out: dict, params: WPGParams) -> dict:
    """Max deviation from daqp: decision vector, and previewed ZMP/CoM (m), per solver."""
    mpc = HerdtQP(params)
    n, m = mpc.n, mpc.m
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
    res['sizes'] = {'n_var': 2 * (n + m), 'n_in': int(rec['problems'][0].C.shape[0])}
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
    out = run_solvers(rec, params)
    agree = agreement(rec, out, params)
    figures = {'n_qp': len(rec['problems']), 'sizes': agree.pop('sizes'),
               'eps_abs': params.qp_eps_abs, 'machine': platform.platform(),
               'python': sys.version.split()[0], 'solvers': {}}
    for name, data in out.items():
        entry = _stats(data['t'])
        entry.update(agree[name])
        if 't_solve_only' in data:
            entry['solve_only'] = _stats(data['t_solve_only'])
        if 'retries' in data:
            entry['retries'] = data['retries']
            entry['iterations_median'] = data['iterations_median']
        figures['solvers'][name] = entry
    figures['generator'] = {'replan': _stats(rec['replan_s']), 'solve_in_replan':
                            _stats(rec['solve_s']), 'proxsuite_in_replan':
                            _stats(rec['proxsuite_s']), 'polish_in_replan':
                            _stats(rec['polish_s']), 'retries': rec['retries']}
    compared = ['proxsuite_warm', 'proxsuite_cold', 'quadprog', 'daqp']
    warm = figures['solvers']['proxsuite_warm']['median_us']
    quad = figures['solvers']['quadprog']['median_us']
    replan = figures['generator']['replan']['median_us']
    bare = figures['generator']['solve_in_replan']['median_us']
    figures['targets'] = {
        'warm_over_quadprog_median': warm / quad,
        'warm_at_most_quadprog': bool(warm <= quad),
        'replan_over_bare_solve_median': replan / bare,
        'replan_under_2x_solve': bool(replan < 2.0 * bare),
        'all_agree': bool(all(figures['solvers'][k]['max_dx'] <= args.tolerance
                              for k in compared)),
        'all_agree_preview_m': bool(all(
            figures['solvers'][k]['max_preview_m'] <= args.tolerance
            and figures['solvers'][k]['max_footstep_m'] <= args.tolerance for k in compared)),
        'compared': compared,
        'tolerance': args.tolerance,
    }
    print(f"hvs-bench wpg: {figures['n_qp']} QPs ({figures['sizes']['n_var']} variables, "
          f"{figures['sizes']['n_in']} two-sided rows), eps_abs {params.qp_eps_abs:g}")
    print(f"{'solver':26s} {'median us':>10s} {'p99 us':>10s} {'max|dx|':>10s} "
          f"{'max dZMP m':>11s} {'max dfoot m':>11s}")
    for name, e in figures['solvers'].items():
        print(f"{name:26s} {e['median_us']:10.1f} {e['p99_us']:10.1f} {e['max_dx']:10.2e} "
              f"{e['max_preview_m']:11.2e} {e['max_footstep_m']:11.2e}")
    g = figures['generator']
    print(f"generator re-plan median {g['replan']['median_us']:.1f} us (p99 "
          f"{g['replan']['p99_us']:.1f}); solve inside it {g['solve_in_replan']['median_us']:.1f}"
          f" us (ProxSuite update+solve {g['proxsuite_in_replan']['median_us']:.1f}, polish "
          f"{g['polish_in_replan']['median_us']:.1f}); retries {g['retries']}")
    w = figures['solvers']['proxsuite_warm']
    print(f"proxsuite_warm: ProxSuite calls alone median {w['solve_only']['median_us']:.1f} us, "
          f"{w['iterations_median']:.0f} iterations median")
    t = figures['targets']
    print(f"targets: warm/quadprog = {t['warm_over_quadprog_median']:.2f} (<= 1.0: "
          f"{t['warm_at_most_quadprog']}); re-plan/solve = "
          f"{t['replan_over_bare_solve_median']:.2f} (< 2: {t['replan_under_2x_solve']}); "
          f"agree {t['tolerance']:g} on x: {t['all_agree']}, on ZMP/footsteps: "
          f"{t['all_agree_preview_m']}")
    if args.json:
        with open(args.json, 'w', encoding='utf-8') as stream:
            json.dump(figures, stream, indent=2)
    return 0


if __name__ == '__main__':
    sys.exit(main())
