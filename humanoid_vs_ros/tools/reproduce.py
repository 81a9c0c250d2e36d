"""
``hvs-reproduce [NAMES...] [--out DIR] [--short] [--reuse] [--processes P]``: the paper's runs.

For each experiment (default: every experiment of :data:`PAPER`, i.e. §5.1 from three starts,
§5.2.1 switching / smooth, §5.2.2 switching / smooth / with obstacle memory, and the
beyond-the-paper runs, the OP3's two among them) it runs ``hvs-experiment NAME --out DIR/NAME``
(the graph of nodes; by default every node in one process and one executor, ``--processes
single``: the lockstep makes the bag the same as one process per node, ``--processes
per_node``, for about half the CPU),
draws the per-run figures into ``DIR/NAME/figures``
(:func:`humanoid_vs_ros.analysis.figures.run_figures`) and its video ``DIR/NAME/run.mp4``
(:func:`humanoid_vs_ros.tools.video.make_video`), the side-by-side comparisons of
:data:`GROUPS` into ``DIR/comparisons`` (switching vs smooth, the three starts of Fig. 7,
exponential vs TBG), and writes the results table ``DIR/results.md`` (Markdown) and
``DIR/results.json``: one row per experiment with the paper's reported figure beside ours and the
command that reproduces the row.

``--short`` runs each experiment for ``SHORT_DURATION_S`` of simulation time with the TBG
shortened to ``SHORT_TBG_S`` (a smoke test of the whole chain, not a reproduction).
``--reuse`` keeps runs whose ``DIR/NAME/metrics.json`` already exists (and their figures when
drawn after the run), and re-tables.
"""

import argparse
from dataclasses import dataclass
import json
import math
from pathlib import Path
import sys
import time

from humanoid_vs_ros.analysis import figures
from humanoid_vs_ros.analysis.metrics import compute_metrics
from humanoid_vs_ros.bags.reader import load_bag
from humanoid_vs_ros.errors import InvalidParameterError
from humanoid_vs_ros.tools.experiment.orchestrator import Orchestrator
from humanoid_vs_ros.tools.experiment.spec import (ExperimentSpec, load_experiment,
                                                   PROCESS_LAYOUTS, resolve)
from humanoid_vs_ros.tools.video import make_video

SHORT_DURATION_S = 3.0
SHORT_TBG_S = 6.0
#: the layout of every run (``experiment.processes``); the bags do not depend on it
DEFAULT_PROCESSES = 'single'
#: |t_2% - tf| within this fraction of tf counts as "converges at tf" (the TBG's e ~ (1 - h) e0
#: falls below 2 % at h = 0.98, i.e. at 0.91 tf: "not long before, not long after").
CONVERGENCE_TF_FRACTION = 0.15
FINAL_ERROR_PAPER_M = 0.05


@dataclass(frozen=True)
class PaperRow:
    """One experiment of the table: the paper's section and what the paper reports for it."""

    name: str
    section: str
    paper: str


S51_PAPER = 'converges at tf = 39 s (Figs. 6, 7)'
PAPER = (
    PaperRow('s51_ibvs_eye_in_hand_start_a', '§5.1 start A', S51_PAPER),
    PaperRow('s51_ibvs_eye_in_hand_start_b', '§5.1 start B', S51_PAPER),
    PaperRow('s51_ibvs_eye_in_hand_start_c', '§5.1 start C', S51_PAPER),
    PaperRow('s51_ibvs_eye_in_hand_paper_law', '§5.1 start A, law as printed (L̂ = I, raw e)',
             S51_PAPER),
    PaperRow('s521_pbvs_eye_to_hand_switching', '§5.2.1 switching',
             'final error < 0.05 m; ejected from the security circle (Fig. 12a)'),
    PaperRow('s521_pbvs_eye_to_hand_smooth', '§5.2.1 smooth',
             'final error < 0.05 m; smaller /cmd_vel jump and CoP excursion than switching; '
             'leaves the circle smoothly (Figs. 9-12b)'),
    PaperRow('s522_ibvs_eye_in_hand_switching', '§5.2.2 switching',
             'converges at tf = 46 s; enters the security circle (Fig. 17a)'),
    PaperRow('s522_ibvs_eye_in_hand_smooth', '§5.2.2 smooth',
             'converges at tf = 46 s; smaller /cmd_vel jump and CoP excursion than switching '
             '(Figs. 14-17b)'),
    PaperRow('s522_ibvs_eye_in_hand_smooth_memory', '§5.2.2 smooth + memory',
             '(not in the paper; target: no longer enters the security circle)'),
    PaperRow('beyond_pbvs_eye_in_hand', 'beyond: PBVS eye-in-hand', '-'),
    PaperRow('beyond_ibvs_eye_to_hand', 'beyond: IBVS eye-to-hand', '-'),
    PaperRow('beyond_exponential_eye_in_hand', 'beyond: exponential law (7)',
             '(not in the paper; no finite-time convergence)'),
    PaperRow('op3_s51_ibvs_eye_in_hand', 'beyond: OP3, §5.1 analogue',
             '(not in the paper: a second humanoid; target: converges at tf = 39 s, final '
             '<= 0.02 m)'),
    PaperRow('op3_s522_smooth_memory', 'beyond: OP3, §5.2.2 smooth + memory',
             '(not in the paper; target: never inside d_s, final <= 0.02 m)'),
)

#: Side-by-side comparisons: (file prefix, [(label, experiment name)]).
GROUPS = (
    ('s51_three_starts', [('start A', 's51_ibvs_eye_in_hand_start_a'),
                          ('start B', 's51_ibvs_eye_in_hand_start_b'),
                          ('start C', 's51_ibvs_eye_in_hand_start_c')]),
    ('s521_switching_vs_smooth', [('switching (24)/(38)', 's521_pbvs_eye_to_hand_switching'),
                                  ('smooth (39)', 's521_pbvs_eye_to_hand_smooth')]),
    ('s522_switching_vs_smooth', [('switching (24)/(38)', 's522_ibvs_eye_in_hand_switching'),
                                  ('smooth (39)', 's522_ibvs_eye_in_hand_smooth'),
                                  ('smooth + memory', 's522_ibvs_eye_in_hand_smooth_memory')]),
    ('s51_paper_law_vs_ours', [('L_hat = I (12), raw e', 's51_ibvs_eye_in_hand_paper_law'),
                               ('L_hat at the goal, gait-cycle average',
                                's51_ibvs_eye_in_hand_start_a')]),
    ('exponential_vs_tbg', [('exponential (7)', 'beyond_exponential_eye_in_hand'),
                            ('TBG (24)', 's51_ibvs_eye_in_hand_start_a')]),
)
#: Pairs (switching, smooth) whose /cmd_vel jump and CoP excursion the paper compares.
SMOOTH_PAIRS = (('s521_pbvs_eye_to_hand_switching', 's521_pbvs_eye_to_hand_smooth'),
                ('s522_ibvs_eye_in_hand_switching', 's522_ibvs_eye_in_hand_smooth'))


def shorten(spec: ExperimentSpec, duration: float = SHORT_DURATION_S,
            tbg: float = SHORT_TBG_S) -> ExperimentSpec:
    """Return ``spec`` cut to ``duration`` s of sim time, the arbiter's TBG to ``tbg`` s."""
    spec.settings['duration'] = min(duration, spec.settings['duration'])
    for n in spec.nodes:
        if n.module.endswith('.arbiter'):
            n.params['tbg_duration'] = min(tbg, float(n.params.get('tbg_duration', tbg)))
    spec.name = spec.name + '_short'
    return spec


def run_experiment(name: str, out: Path, short: bool = False, quiet: bool = False,
                   processes: str = DEFAULT_PROCESSES) -> int:
    """Run one experiment into ``out`` (bag, metrics.json) laid out as ``processes``; exit code."""
    spec = load_experiment(resolve(name), {'experiment.processes': processes})
    if short:
        spec = shorten(spec)
    return Orchestrator(spec, out, quiet=quiet).run()


def _num(m: dict, key: str) -> float:
    v = m.get(key)
    return float(v) if isinstance(v, (int, float)) and not isinstance(v, bool) else math.nan


def _fmt(v: float, digits: int = 3) -> str:
    return '-' if not math.isfinite(v) else f'{v:.{digits}g}'


def verdicts(name: str, m: dict, all_metrics: dict) -> list:
    """Return the checks of one run against the paper's targets, as short strings."""
    out = []
    tf, t2 = _num(m, 'tbg_tf_s'), _num(m, 'convergence_time_2pct_s')
    if not math.isfinite(_num(m, 'final_task_error_norm')):
        # an empty (lost) task error is NaN in the bag's series: t_2% is then meaningless
        out.append('target lost at the end (t_2% void)')
    elif math.isfinite(tf):
        if not math.isfinite(t2):
            out.append('task error not within 2 %')
        else:
            ok = abs(t2 - tf) <= CONVERGENCE_TF_FRACTION * tf
            out.append(f'{"converges at" if ok else "NOT at"} tf ({t2 - tf:+.1f} s)')
    tp = _num(m, 'position_convergence_time_2pct_s')
    if math.isfinite(tf) and not math.isfinite(t2):
        if math.isfinite(tp):
            ok = abs(tp - tf) <= CONVERGENCE_TF_FRACTION * tf
            out.append(f'position {"converges at" if ok else "NOT at"} tf ({tp - tf:+.1f} s)')
        else:
            out.append('position not within 2 %')
    ef = _num(m, 'final_position_error_m')
    if math.isfinite(ef):
        out.append(f'final error {"<" if ef < FINAL_ERROR_PAPER_M else ">="} 0.05 m')
    dmin, ds = _num(m, 'min_obstacle_distance_m'), _num(m, 'security_distance_m')
    if math.isfinite(dmin) and math.isfinite(ds):
        out.append('enters the security circle' if dmin < ds else 'stays out of the circle')
    for sw, sm in SMOOTH_PAIRS:
        if name == sm and sw in all_metrics:
            o = all_metrics[sw]
            for key, label in (('max_cmd_vel_jump', '/cmd_vel jump'),
                               ('rms_cop_zmp_deviation_m', 'CoP-ZMP rms')):
                a, b = _num(m, key), _num(o, key)
                if math.isfinite(a) and math.isfinite(b):
                    out.append(f'{label} {"<" if a < b else ">="} switching')
    if m.get('fell'):
        out.append('FELL')
    return out


def results_table(rows: list, all_metrics: dict, out_arg: str, short: bool) -> str:
    """Return the Markdown results table (one row per experiment present in ``all_metrics``)."""
    head = ('| Experiment | Paper reports | t_2% [s] task / position (tf) | '
            'final \\|e\\|/\\|e0\\| | '
            'final pos. error [m] | min obstacle dist. [m] (d_s) | max /cmd_vel jump | '
            'CoP exc. peak [m] | CoP-ZMP rms [m] | checks | reproduce |')
    lines = [head, '|' + '---|' * 11]
    for row in rows:
        m = all_metrics.get(row.name)
        if m is None:
            continue
        dmin = _num(m, 'min_obstacle_distance_m')
        obst = (f'{_fmt(dmin)} ({_fmt(_num(m, "security_distance_m"))})'
                if math.isfinite(dmin) else '-')
        ratio = _num(m, 'final_task_error_norm') / _num(m, 'initial_task_error_norm')
        cmd = f'`hvs-reproduce {row.name} --out {out_arg}{" --short" if short else ""}`'
        lines.append(
            f'| {row.section} | {row.paper} | {_fmt(_num(m, "convergence_time_2pct_s"))} / '
            f'{_fmt(_num(m, "position_convergence_time_2pct_s"))} '
            f'({_fmt(_num(m, "tbg_tf_s"))}) | {_fmt(ratio, 2)} | '
            f'{_fmt(_num(m, "final_position_error_m"))} | {obst} | '
            f'{_fmt(_num(m, "max_cmd_vel_jump"))} | {_fmt(_num(m, "peak_cop_excursion_m"))} | '
            f'{_fmt(_num(m, "rms_cop_zmp_deviation_m"))} | '
            f'{"; ".join(verdicts(row.name, m, all_metrics)) or "-"} | {cmd} |')
    return '\n'.join(lines) + '\n'


def draw(name: str, run_dir: Path) -> list:
    """Draw the per-run figures of ``run_dir/bag`` into ``run_dir/figures``; return paths."""
    return figures.run_figures(load_bag(run_dir / 'bag'), run_dir / 'figures')


def comparisons(out: Path, available: set) -> list:
    """Draw every comparison of :data:`GROUPS` whose runs are all available; return paths."""
    written = []
    for prefix, members in GROUPS:
        have = [(label, n) for label, n in members if n in available]
        if len(have) < 2:
            continue
        runs = [(label, load_bag(out / n / 'bag')) for label, n in have]
        written += figures.comparison_figures(runs, out / 'comparisons', name=prefix)
    return written


def reproduce(names: list, out: Path, short: bool = False, reuse: bool = False,
              quiet: bool = False, processes: str = DEFAULT_PROCESSES) -> dict:
    """
    Run ``names``, draw figures and comparisons, write results.md / results.json.

    Returns {'metrics': {name: metrics}, 'figures': [paths], 'table': markdown, 'exit_codes'}.
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    codes, all_metrics, written, videos = {}, {}, [], []
    for name in names:
        run_dir = out / name
        if not (reuse and (run_dir / 'metrics.json').exists()):
            if (run_dir / 'bag').exists():
                raise InvalidParameterError(f'{run_dir / "bag"} exists; use --reuse or another '
                                            f'--out')
            t0 = time.monotonic()
            codes[name] = run_experiment(name, run_dir, short=short, quiet=quiet,
                                         processes=processes)
            if not quiet:
                print(f'[hvs-reproduce] {name}: exit {codes[name]} in '
                      f'{time.monotonic() - t0:.0f} s', flush=True)
        try:
            all_metrics[name] = json.loads((run_dir / 'metrics.json').read_text())
            figs = run_dir / 'figures'
            if reuse and (figs / 'fig12_path.png').exists() and \
                    (figs / 'fig12_path.png').stat().st_mtime >= \
                    (run_dir / 'metrics.json').stat().st_mtime:
                written += sorted(figs.glob('*.png'))   # drawn after this run already
            else:
                written += draw(name, run_dir)
        except (OSError, ValueError, KeyError) as exc:
            print(f'[hvs-reproduce] {name}: no figures ({exc!r})', file=sys.stderr)
        videos += _video(name, run_dir, reuse, quiet)
    written += comparisons(out, set(all_metrics))
    rows = [r for r in PAPER if r.name in all_metrics]
    rows += [PaperRow(n, n, '-') for n in names if n not in {r.name for r in PAPER}]
    table = results_table(rows, all_metrics, str(out), short)
    (out / 'results.md').write_text('# Results (hvs-reproduce)\n\n' + table)
    (out / 'results.json').write_text(json.dumps(
        {'metrics': all_metrics, 'figures': [str(p) for p in written], 'exit_codes': codes,
         'videos': [str(p) for p in videos], 'short': short}, indent=1, default=str))
    return {'metrics': all_metrics, 'figures': written, 'table': table, 'exit_codes': codes,
            'videos': videos}


def _video(name: str, run_dir: Path, reuse: bool, quiet: bool) -> list:
    """Make ``run_dir/run.mp4`` (hvs-video) of the run; return [its path] or [] (logged)."""
    video = run_dir / 'run.mp4'
    if not (run_dir / 'bag').exists():
        return []
    if reuse and video.exists() and (run_dir / 'metrics.json').exists() and \
            video.stat().st_mtime >= (run_dir / 'metrics.json').stat().st_mtime:
        return [video]
    try:
        return [Path(make_video(run_dir / 'bag', video, progress=not quiet)['path'])]
    except (OSError, ValueError) as exc:
        print(f'[hvs-reproduce] {name}: no video ({exc!r})', file=sys.stderr)
        return []


def recompute_metrics(run_dir) -> dict:
    """Return the metrics of ``run_dir/bag`` (no wall time)."""
    return compute_metrics(load_bag(Path(run_dir) / 'bag'))


def main(argv=None) -> int:
    """Console script ``hvs-reproduce``."""
    parser = argparse.ArgumentParser(prog='hvs-reproduce', description=__doc__.split('\n')[1])
    parser.add_argument('names', nargs='*', help="experiments (default: all of the paper's "
                        'and the beyond-the-paper runs)')
    parser.add_argument('--out', type=Path, default=Path('results/reproduce'),
                        help='output directory (default results/reproduce)')
    parser.add_argument('--short', action='store_true',
                        help=f'{SHORT_DURATION_S:g} s runs with tf = {SHORT_TBG_S:g} s '
                        '(smoke test)')
    parser.add_argument('--reuse', action='store_true',
                        help='keep runs whose metrics.json exists; only redraw and re-table')
    parser.add_argument('--quiet', action='store_true', help='no progress output')
    parser.add_argument('--processes', choices=PROCESS_LAYOUTS, default=DEFAULT_PROCESSES,
                        help='experiment.processes of every run (default %(default)s: every '
                        'node in one process; the same bags as per_node)')
    args = parser.parse_args(argv)
    names = args.names or [r.name for r in PAPER]
    try:
        res = reproduce(names, args.out, short=args.short, reuse=args.reuse, quiet=args.quiet,
                        processes=args.processes)
    except InvalidParameterError as exc:
        print(f'hvs-reproduce: {exc}', file=sys.stderr)
        return 2
    print(res['table'])
    for p in res['figures'] + res['videos']:
        print(p)
    return 0 if all(c == 0 for c in res['exit_codes'].values()) else 3


if __name__ == '__main__':
    sys.exit(main())
