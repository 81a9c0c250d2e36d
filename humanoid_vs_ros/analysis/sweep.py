"""
The results of a sweep (``hvs-sweep``): success of each run, rates, percentiles and figures.

ROS-free: it reads each run's ``metrics.json`` (:func:`humanoid_vs_ros.analysis.metrics.
compute_metrics`) and, for the basin figure, the ground-truth path from its bag. Decisions:

* success (:data:`SUCCESS_SPECS`): the run ended normally (status finished or converged, bag
  readable), did not fall, its final position error is at most ``final_position_error_max``, it
  converged (the 2 % time of the ground-truth position, or of the task error with
  ``convergence: task``) no later than ``converged_within_s_of_tf`` after the TBG's tf, and with
  obstacles it never came within d_s of an obstacle centre (``min_obstacle_distance_m`` against
  ``security_distance_m``, the security circle of eq. (32)); each failed check is one reason;
* success rate with the Wilson score interval (95 %, z = 1.959964): the interval of p whose
  score test ``|k/n - p| / sqrt(p (1 - p) / n) <= z`` accepts k successes in n runs;
* percentiles are numpy's linear interpolation; the convergence percentiles are over the runs
  that converged (the others are counted as ``never``).
"""

import math
from pathlib import Path

from humanoid_vs_ros.config import ParamSpec, validate_params
import numpy as np
import yaml

#: z of a two-sided 95 % normal interval
Z95 = 1.959963984540054
SUCCESS_SPECS = (
    ParamSpec('final_position_error_max', 'float', 'largest final ground-truth distance to '
              'the goal', 'm', low=0.0, high=100.0, low_open=True, default=0.02),
    ParamSpec('converged_within_s_of_tf', 'float', 'the 2 % time at most this long after tf',
              's', low=0.0, high=1e4, default=3.0),
    ParamSpec('convergence', 'str', 'which 2 % time: ground-truth position or task error',
              choices=('position', 'task'), default='position'),
    ParamSpec('no_fall', 'bool', 'a fall is a failure', default=True),
    ParamSpec('outside_security_distance', 'bool', 'entering the security circle d_s of an '
              'obstacle is a failure', default=True),
)
PERCENTILES = (50, 90, 95)
CONVERGENCE_KEYS = {'position': 'position_convergence_time_2pct_s',
                    'task': 'convergence_time_2pct_s'}
NORMAL_STATUS = ('finished', 'converged')


def success_criteria(values: dict | None) -> dict:
    """Return the validated success criteria (defaults filled in); raises naming the key."""
    out = {s.name: s.default_value() for s in SUCCESS_SPECS}
    if values is not None and not isinstance(values, dict):
        raise ValueError(f'success must be a mapping, got {values!r}')
    out.update(values or {})
    return validate_params(SUCCESS_SPECS, out, 'success')


def _finite(x) -> float | None:
    if isinstance(x, bool) or not isinstance(x, (int, float)) or not math.isfinite(x):
        return None
    return float(x)


def judge(metrics: dict, criteria: dict) -> tuple[bool, list[str]]:
    """
    Return (success, reasons it failed) of one run's metrics under ``criteria``.

    Each reason reads ``kind: detail`` (kinds: run ended, bag unreadable, fell, no ground
    truth, final error, no tf, never converged, converged late, inside d_s).
    """
    why = []
    status = metrics.get('status')
    if status not in NORMAL_STATUS:
        why.append(f'run ended: {status or "unfinished"} ({metrics.get("reason", "-")})')
    if metrics.get('bag_error'):
        why.append(f'bag unreadable: {metrics["bag_error"]}')
    if criteria['no_fall'] and metrics.get('fell'):
        why.append('fell: the base fell')
    err = _finite(metrics.get('final_position_error_m'))
    limit = criteria['final_position_error_max']
    if err is None:
        why.append('no ground truth: no final position error')
    elif err > limit:
        why.append(f'final error: {err:.3g} m > {limit:g} m')
    t_conv = _finite(metrics.get(CONVERGENCE_KEYS[criteria['convergence']]))
    tf = _finite(metrics.get('tbg_tf_s'))
    what = 'position' if criteria['convergence'] == 'position' else 'task error'
    slack = criteria['converged_within_s_of_tf']
    if tf is None:
        why.append('no tf: the law is not the TBG')
    elif t_conv is None:
        why.append(f'never converged: {what} never stays within 2 %')
    elif t_conv > tf + slack:
        why.append(f'converged late: {what} within 2 % at {t_conv:.1f} s > tf + {slack:g} s '
                   f'= {tf + slack:.1f} s')
    d, d_s = (_finite(metrics.get('min_obstacle_distance_m')),
              _finite(metrics.get('security_distance_m')))
    if criteria['outside_security_distance'] and d is not None and d_s is not None and d < d_s:
        why.append(f'inside d_s: {d:.3f} m < {d_s:g} m')
    return not why, why


def wilson_interval(k: int, n: int, z: float = Z95) -> tuple[float, float]:
    """Return the Wilson score interval (low, high) of a rate of ``k`` successes in ``n`` runs."""
    if n <= 0:
        return (float('nan'), float('nan'))
    if not 0 <= k <= n:
        raise ValueError(f'successes k={k} must be in [0, n={n}]')
    p = k / n
    z2 = z * z
    centre = (p + z2 / (2 * n)) / (1 + z2 / n)
    half = z / (1 + z2 / n) * math.sqrt(p * (1 - p) / n + z2 / (4 * n * n))
    # k = 0 and k = n put a bound exactly at 0 and 1 (the rounding of centre -/+ half would not)
    return (0.0 if k == 0 else max(0.0, centre - half), 1.0 if k == n else min(1.0, centre + half))


def _percentiles(values) -> dict:
    v = np.array([x for x in (_finite(x) for x in values) if x is not None])
    if not len(v):
        return {f'p{q}': None for q in PERCENTILES} | {'min': None, 'max': None, 'mean': None}
    out = {f'p{q}': float(np.percentile(v, q)) for q in PERCENTILES}
    out.update(min=float(v.min()), max=float(v.max()), mean=float(v.mean()))
    return out


def summarize_rows(rows: list, criteria: dict) -> dict:
    """Return n, successes, rate, Wilson 95 % interval and percentiles of ``rows``."""
    n = len(rows)
    k = sum(1 for r in rows if r['success'])
    key = CONVERGENCE_KEYS[criteria['convergence']]
    conv = [r['metrics'].get(key) for r in rows]
    lo, hi = wilson_interval(k, n)
    moves = [_finite(r['metrics'].get('tbg_tf_final_s')) - _finite(r['metrics'].get(
        'tbg_tf_first_s')) for r in rows if _finite(r['metrics'].get('tbg_tf_final_s'))
        is not None and _finite(r['metrics'].get('tbg_tf_first_s')) is not None]
    moved = [m for m in moves if abs(m) > 1e-6]
    failures: dict = {}
    for r in rows:
        for reason in r['why_not']:
            kind = reason.split(':')[0]
            failures[kind] = failures.get(kind, 0) + 1
    return {'n': n, 'successes': k, 'success_rate': (k / n) if n else None,
            'wilson95': [lo, hi] if n else None,
            'final_position_error_m': _percentiles(
                [r['metrics'].get('final_position_error_m') for r in rows]),
            'convergence_time_s': _percentiles(conv) | {
                'never': sum(1 for c in conv if _finite(c) is None)},
            'min_obstacle_distance_m': _percentiles(
                [r['metrics'].get('min_obstacle_distance_m') for r in rows]),
            'run_wall_time_s': _percentiles([r.get('wall_time_s') for r in rows]),
            'tf_moved': {'runs': len(moved), 'of': len(moves)} | _percentiles(moved),
            'failures': failures}


def value_label(value) -> str:
    """Return the compact YAML text of an axis value (the key of its per-value summary)."""
    text = yaml.safe_dump(value, default_flow_style=True, width=1000).strip()
    return text[:-4].strip() if text.endswith('...') else text


def summarize(rows: list, criteria: dict, values_axes: dict) -> dict:
    """Return the sweep summary: all runs, and per value of each ``values`` axis."""
    out = summarize_rows(rows, criteria)
    out['per_value'] = {}
    for key, values in values_axes.items():
        out['per_value'][key] = {
            value_label(v): summarize_rows([r for r in rows if r['axes'].get(key) == v],
                                           criteria) for v in values}
    return out


def _f(x, digits: int = 3) -> str:
    x = _finite(x)
    return '-' if x is None else f'{x:.{digits}g}'


def _summary_cells(s: dict) -> str:
    rate = '-' if s['success_rate'] is None else (
        f'{100 * s["success_rate"]:.0f} % [{100 * s["wilson95"][0]:.0f}, '
        f'{100 * s["wilson95"][1]:.0f}]')
    e, c = s['final_position_error_m'], s['convergence_time_s']
    return (f'{s["n"]} | {s["successes"]} | {rate} | {_f(e["p50"])} / {_f(e["p90"])} / '
            f'{_f(e["max"])} | {_f(c["p50"])} / {_f(c["p90"])} / {_f(c["max"])} | '
            f'{c["never"]} | {_f(s["min_obstacle_distance_m"]["min"])}')


HEADER = ('| n | successes | rate [Wilson 95 %] | final error p50 / p90 / max [m] | '
          '2 % time p50 / p90 / max [s] | never converged | min obstacle dist. [m] |')


def markdown(info: dict, summary: dict, rows: list) -> str:
    """Return ``sweep.md``: the sweep, its summary, per-value tables and every run."""
    lines = [f'# Sweep {info["name"]}', '',
             f'Base experiment `{info["experiment"]}`, {summary["n"]} runs, seed '
             f'{info["seed"]}. Success: {info["success_text"]}.', '',
             '## All runs', '', HEADER, '|---|---|---|---|---|---|---|',
             '| ' + _summary_cells(summary) + ' |', '']
    wall = summary.get('run_wall_time_s') or {}
    if wall.get('p50') is not None:
        lines += [f'Wall time per run: median {wall["p50"]:.0f} s, max {wall["max"]:.0f} s.', '']
    moved = summary.get('tf_moved') or {}
    if moved.get('of'):
        lines += [f'tf moved (re-anchored or re-timed) in {moved["runs"]} of {moved["of"]} runs'
                  + (f', by {_f(moved["min"])} to {_f(moved["max"])} s (median '
                     f'{_f(moved["p50"])} s).' if moved['runs'] else '.'), '']
    if summary['failures']:
        lines += ['Failures by reason: ' + ', '.join(
            f'{k}: {v}' for k, v in sorted(summary['failures'].items())) + '.', '']
    for key, per in summary['per_value'].items():
        lines += [f'## Per value of `{key}`', '', '| value ' + HEADER,
                  '|---|---|---|---|---|---|---|---|']
        lines += [f'| `{v}` | {_summary_cells(s)} |' for v, s in per.items()]
        lines.append('')
    lines += ['## Runs', '', '| id | overrides | final error [m] | 2 % time [s] | '
              'tf (published) [s] | min obstacle dist. [m] | success | why not |',
              '|---|---|---|---|---|---|---|---|']
    key = CONVERGENCE_KEYS[info['criteria']['convergence']]
    for r in rows:
        m = r['metrics']
        ov = ', '.join(f'{k}={value_label(v)}' for k, v in r['axes'].items())
        lines.append(f'| {r["id"]} | {ov} | {_f(m.get("final_position_error_m"))} | '
                     f'{_f(m.get(key))} | {_f(m.get("tbg_tf_s"))} | '
                     f'{_f(m.get("min_obstacle_distance_m"))} | '
                     f'{"yes" if r["success"] else "no"} | {"; ".join(r["why_not"])} |')
    return '\n'.join(lines) + '\n'


# --- figures ------------------------------------------------------------------------------

def _plt():
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    return plt


def _path_of(run_dir: Path):
    """Return the ground-truth path (N, 2) of a run's bag, or None when it cannot be read."""
    from humanoid_vs_ros.bags.reader import load_bag
    try:
        rec = load_bag(Path(run_dir) / 'bag', topics=['/ground_truth/odom'])
        return rec.get('/ground_truth/odom').data[:, :2] if rec.has('/ground_truth/odom') \
            else None
    except Exception:  # noqa: B902 - a missing or broken bag only loses the path line
        return None


def draw_scene_top_view(ax, scene, goal_pose, obstacles, security_distance) -> None:
    """Draw the poster, the goal pose and the obstacles with their security circles (top view)."""
    plt = _plt()
    if scene is not None and scene.poster is not None:
        c, R = scene.poster.frame()
        a, b = c - R[:, 0] * scene.poster.width / 2, c + R[:, 0] * scene.poster.width / 2
        ax.plot([a[0], b[0]], [a[1], b[1]], color='purple', lw=4, label='poster')
    if goal_pose is not None:
        gx, gy, gyaw = goal_pose
        ax.plot(gx, gy, 'r*', ms=14, label='goal', zorder=5)
        ax.arrow(gx, gy, 0.12 * math.cos(gyaw), 0.12 * math.sin(gyaw), color='r',
                 head_width=0.03, zorder=5)
    for i, ob in enumerate(obstacles or []):
        x, y = ob['position'][:2]
        r = float(ob.get('radius', 0.0))
        ax.add_patch(plt.Circle((x, y), max(r, 0.01), color='k', label='obstacle' if i == 0
                                else None))
        if security_distance:
            ax.add_patch(plt.Circle((x, y), security_distance, fill=False, ls='--', color='k',
                                    label='d_s' if i == 0 else None))


def basin_figure(rows: list, out: Path, scene=None, goal_pose=None, obstacles=(),
                 security_distance=None, run_dirs: dict | None = None,
                 region: tuple | None = None) -> Path:
    """
    Draw the convergence basin: start poses on the scene's top view, by success and final error.

    Each start is an arrow of its heading; the marker colour is the final error (log scale), a
    filled circle a success, a cross a failure; thin grey lines are the ground-truth paths;
    ``region`` = (low, high) start poses (x, y, yaw) draws the sampled box.
    """
    plt = _plt()
    from matplotlib.colors import LogNorm
    fig, ax = plt.subplots(figsize=(7.5, 6))
    draw_scene_top_view(ax, scene, goal_pose, obstacles, security_distance)
    if region is not None:
        (x0, y0), (x1, y1) = region[0][:2], region[1][:2]
        ax.add_patch(plt.Rectangle((x0, y0), x1 - x0, y1 - y0, fill=False, ls=':',
                                   color='tab:blue', label='sampled starts (x, y)'))
    starts = [(r, r['start_pose']) for r in rows if r.get('start_pose') is not None]
    for r, _ in starts:
        path = _path_of(run_dirs[r['id']]) if run_dirs and r['id'] in run_dirs else None
        if path is not None:
            ax.plot(path[:, 0], path[:, 1], color='0.6', lw=0.6, zorder=1)
    errs = [_finite(r['metrics'].get('final_position_error_m')) for r, _ in starts]
    known = [e for e in errs if e is not None and e > 0]
    norm = LogNorm(vmin=min(known), vmax=max(max(known), min(known) * 1.5)) if known else None
    cmap = plt.get_cmap('viridis')
    for (r, (x, y, yaw)), e in zip(starts, errs):
        colour = cmap(norm(e)) if (norm is not None and e is not None and e > 0) else 'red'
        ax.arrow(x, y, 0.08 * math.cos(yaw), 0.08 * math.sin(yaw), color='0.3',
                 head_width=0.02, zorder=3)
        if r['success']:
            ax.scatter([x], [y], s=50, color=colour, edgecolors='k', zorder=4)
        else:
            ax.scatter([x], [y], s=70, color=colour, marker='X', edgecolors='r',
                       linewidths=0.8, zorder=4)
    if norm is not None:
        sm = plt.cm.ScalarMappable(norm=norm, cmap=cmap)
        fig.colorbar(sm, ax=ax, label='final position error [m]')
    ax.scatter([], [], s=50, color='0.7', edgecolors='k', label='start, success')
    ax.scatter([], [], s=70, color='0.7', marker='X', edgecolors='r', label='start, failure')
    k = sum(1 for r, _ in starts if r['success'])
    ax.set_title(f'convergence basin: {k} / {len(starts)} starts succeed')
    ax.set_xlabel('x [m]')
    ax.set_ylabel('y [m]')
    ax.set_aspect('equal', adjustable='datalim')
    ax.grid(True, alpha=0.4)
    ax.legend(fontsize=7, loc='best')
    path = Path(out) / 'basin.png'
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def histogram_figure(rows: list, out: Path, criteria: dict) -> Path:
    """Histograms of the final position error and of the 2 % time (with tf and the limits)."""
    plt = _plt()
    fig, ax = plt.subplots(1, 2, figsize=(10, 3.8))
    errs = [e for e in (_finite(r['metrics'].get('final_position_error_m')) for r in rows)
            if e is not None]
    key = CONVERGENCE_KEYS[criteria['convergence']]
    conv = [c for c in (_finite(r['metrics'].get(key)) for r in rows) if c is not None]
    tfs = sorted({t for t in (_finite(r['metrics'].get('tbg_tf_s')) for r in rows)
                  if t is not None})
    if errs:
        ax[0].hist(errs, bins=max(5, min(30, len(errs))), color='tab:blue')
    ax[0].axvline(criteria['final_position_error_max'], color='r', ls='--', label='limit')
    ax[0].set_xlabel('final position error [m]')
    ax[0].set_ylabel('runs')
    ax[0].legend(fontsize=7)
    if conv:
        ax[1].hist(conv, bins=max(5, min(30, len(conv))), color='tab:green')
    for i, tf in enumerate(tfs):
        ax[1].axvline(tf, color='k', label='tf' if i == 0 else None)
        ax[1].axvline(tf + criteria['converged_within_s_of_tf'], color='r', ls='--',
                      label='tf + limit' if i == 0 else None)
    never = len(rows) - len(conv)
    ax[1].set_xlabel(f'{criteria["convergence"]} 2 % time [s] ({never} never)')
    ax[1].legend(fontsize=7)
    for a in ax:
        a.grid(True, alpha=0.4)
    path = Path(out) / 'histograms.png'
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def obstacle_figure(rows: list, out: Path, axis_key: str, group_key: str | None = None,
                    security_distance: float | None = None) -> Path:
    """Minimum distance to the obstacle centre against the ``axis_key`` value, with d_s."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7, 4))
    groups = {}
    for r in rows:
        label = value_label(r['axes'].get(group_key)) if group_key else 'runs'
        groups.setdefault(label, []).append(r)
    for label, rs in groups.items():
        pts = [(r['axes'][axis_key], _finite(r['metrics'].get('min_obstacle_distance_m')), r)
               for r in rs if isinstance(r['axes'].get(axis_key), (int, float))]
        pts = [(x, d, r) for x, d, r in pts if d is not None]
        if not pts:
            continue
        name = f'{group_key} = {label}' if group_key else label
        sc = ax.scatter([p[0] for p in pts], [p[1] for p in pts], label=name, s=30)
        bad = [(x, d) for x, d, r in pts if not r['success']]
        if bad:
            ax.scatter([b[0] for b in bad], [b[1] for b in bad], marker='x', s=60,
                       color=sc.get_facecolor()[0])
    if security_distance:
        ax.axhline(security_distance, color='r', ls='--', label=f'd_s = {security_distance:g} m')
    ax.set_xlabel(f'{axis_key} [m]')
    ax.set_ylabel('min distance to the obstacle centre [m]')
    ax.set_title('closest approach (x: failed run)')
    ax.grid(True, alpha=0.4)
    ax.legend(fontsize=7)
    path = Path(out) / 'obstacle_distance.png'
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path
