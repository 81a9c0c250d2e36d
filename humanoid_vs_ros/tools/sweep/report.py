"""
The results of a sweep directory: ``sweep.json``, ``sweep.md`` and ``figures/`` (ROS-free).

``sweep.json``: ``sweep`` (the spec), ``runs`` (per sample: ``id``, ``overrides``, ``axes``,
``start_pose``, ``exit_code``, ``wall_time_s``, ``metrics`` = every value of its
``metrics.json``, ``success`` and ``why_not``) and ``summary``
(:func:`humanoid_vs_ros.analysis.sweep.summarize`). Figures: ``basin.png`` when a start-pose axis
exists, ``histograms.png`` always, ``obstacle_distance.png`` when an ``obstacles.*`` axis exists.
A sample without ``metrics.json`` (not run yet) is a failure "run ended: missing".
"""

import json
from pathlib import Path

from humanoid_vs_ros.analysis import sweep as sweep_analysis
from humanoid_vs_ros.errors import InvalidParameterError
from humanoid_vs_ros.sim import scene as scene_mod
from humanoid_vs_ros.tools.experiment import spec as experiment_spec
from humanoid_vs_ros.tools.sweep.spec import SweepSpec

START_KEYS = ('start_pose', 'geometry.start_pose')
#: the layout of a sweep directory (module docstring of :mod:`humanoid_vs_ros.tools.sweep.runner`)
RUNS = 'runs'
SAMPLE_FILE = 'sample.json'
DONE_FILE = 'done.json'
LOG_FILE = 'hvs-experiment.log'


def read_json(path: Path) -> dict:
    """Return a JSON file's data, or {} when it is missing or broken."""
    try:
        return json.loads(path.read_text(encoding='utf-8'))
    except (OSError, ValueError):
        return {}


def collect(spec: SweepSpec, out: Path) -> list:
    """Return one row per sample of ``spec`` from ``out/runs/<id>`` (module docstring)."""
    base = experiment_spec.load_experiment(spec.experiment_path, spec.fixed)
    rows = []
    for s in spec.samples():
        d = Path(out) / RUNS / s.sample_id
        metrics = read_json(d / 'metrics.json') or {'status': 'missing', 'reason': 'not run'}
        done = read_json(d / DONE_FILE)
        ok, why = sweep_analysis.judge(metrics, spec.criteria)
        start = next((s.overrides[k] for k in START_KEYS if k in s.overrides),
                     base.geometry.get('start_pose'))
        rows.append({'id': s.sample_id, 'overrides': s.overrides, 'axes': s.axes,
                     'start_pose': start, 'exit_code': done.get('exit_code'),
                     'wall_time_s': done.get('wall_time_s'), 'metrics': metrics,
                     'success': ok, 'why_not': why, 'dir': str(d)})
    return rows


def _success_text(c: dict) -> str:
    parts = [f'final error <= {c["final_position_error_max"]:g} m',
             f'{c["convergence"]} 2 % time <= tf + {c["converged_within_s_of_tf"]:g} s']
    if c['no_fall']:
        parts.append('no fall')
    if c['outside_security_distance']:
        parts.append('never inside d_s')
    return ', '.join(parts) + ', normal end of run'


def figures(spec: SweepSpec, rows: list, out: Path) -> list:
    """Draw the sweep's figures into ``out/figures``; return their paths."""
    fig_dir = Path(out) / 'figures'
    fig_dir.mkdir(parents=True, exist_ok=True)
    base = experiment_spec.load_experiment(spec.experiment_path, spec.fixed)
    scene = None
    try:
        scene = (scene_mod.scene_from_dict(base.scene_params) if base.scene_params is not None
                 else scene_mod.load_scene(base.geometry['scene'])
                 if base.geometry.get('scene') else None)
    except (InvalidParameterError, KeyError):
        scene = None
    d_s = next((r['metrics'].get('security_distance_m') for r in rows
                if isinstance(r['metrics'].get('security_distance_m'), (int, float))), None)
    written = [sweep_analysis.histogram_figure(rows, fig_dir, spec.criteria)]
    keys = [a.key for a in spec.axes]
    if any(k in START_KEYS for k in keys):
        box = next(((a.low, a.high) for a in spec.axes if a.key in START_KEYS
                    and a.kind == 'uniform' and isinstance(a.low, list)), None)
        written.append(sweep_analysis.basin_figure(
            rows, fig_dir, scene=scene, goal_pose=base.geometry.get('goal_pose'),
            obstacles=base.geometry.get('obstacles') or [], security_distance=d_s,
            run_dirs={r['id']: r['dir'] for r in rows}, region=box))
    obstacle_axes = [a for a in spec.axes if a.key.startswith('obstacles.') and _scalar(a)]
    if obstacle_axes:
        group = next((a.key for a in spec.axes if a.kind == 'values'
                      and a.key != obstacle_axes[0].key), None)
        written.append(sweep_analysis.obstacle_figure(rows, fig_dir, obstacle_axes[0].key,
                                                      group, d_s))
    return written


def _scalar(axis) -> bool:
    """Return True when every value of ``axis`` is one number."""
    if axis.kind == 'uniform':
        return not isinstance(axis.low, list)
    return all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in axis.values)


def write_report(spec: SweepSpec, out: Path) -> dict:
    """Write ``sweep.json``, ``sweep.md`` and the figures of ``out``; return the JSON data."""
    out = Path(out)
    rows = collect(spec, out)
    summary = sweep_analysis.summarize(rows, spec.criteria, spec.values_axes())
    info = {'name': spec.name, 'experiment': spec.experiment, 'runs': spec.runs,
            'seed': spec.seed, 'criteria': spec.criteria, 'set': spec.fixed,
            'axes': [{'key': a.key, 'kind': a.kind, 'low': a.low, 'high': a.high,
                      'values': list(a.values)} for a in spec.axes],
            'description': spec.description, 'success_text': _success_text(spec.criteria)}
    data = {'sweep': info, 'runs': rows, 'summary': summary}
    tmp = out / 'sweep.json.tmp'
    tmp.write_text(json.dumps(data, indent=1, default=str), encoding='utf-8')
    tmp.replace(out / 'sweep.json')
    (out / 'sweep.md').write_text(sweep_analysis.markdown(info, summary, rows),
                                  encoding='utf-8')
    data['figures'] = [str(p) for p in figures(spec, rows, out)]
    return data
