"""
The metrics of a run, computed from its bag (:class:`~humanoid_vs_ros.bags.reader.RunRecord`).

:func:`compute_metrics` is the one entry point (``metrics.json``, ``hvs-figures``,
``hvs-reproduce``): :func:`graph_metrics` (what the graph's own topics say) and, when the bag has
ground truth, :func:`run_metrics` (final errors, obstacle distance and fall from ground truth).
Units: metres, radians, seconds, m/s. Decisions:

* convergence: :func:`settling_time`, the first time after which a signal stays within a fraction
  of its first valid value until the end; a lost sample (empty task error: NaN) is not within.
* TBG t0 and tf: one source, what the arbiter published on ``/vs/arbiter_status``: t0 its first
  ``tbg_t0``, tf its last ``tbg_tf`` (the planned tf, or the one a re-anchoring or re-timing
  chose); only a bag without an arbiter status falls back on the run configuration's plan.
* holds and restarts (:func:`hold_metrics`, from ``/vs/arbiter_status``): ``tbg_restarts`` the
  TBG (re)starts after the first (a stopped tick followed by a moving one: every stop ends the
  TBG), ``tbg_tf_kept`` whether the last tf is the first one; a frame arrives at a tick whose
  task stamp (tick - ``task_age``) is later than the previous tick's, and ``held_frames`` counts
  the frames missing between two arrivals while the robot kept moving (gap / median gap,
  rounded, minus 1), ``longest_hold_s`` the largest task age commanded from.
* perceived obstacle distance: min ||(x, y)|| of ``/obstacle`` (robot frame), as the detector saw
  it; the ground-truth clearance is ``min_obstacle_distance_m``.
"""

import math

from humanoid_vs_ros.bags.reader import RunRecord
from humanoid_vs_ros.core.control_laws import WALKING_COLUMNS
import numpy as np

#: every topic :func:`compute_metrics` reads (``load_bag(path, METRIC_TOPICS)`` reads only these,
#: their batches, ``/clock`` and the run configuration: a third of the time of the whole bag)
METRIC_TOPICS = ('/clock', '/cmd_vel', '/cop', '/ground_truth/obstacles', '/ground_truth/odom',
                 '/ground_truth/target', '/obstacle', '/vs/arbiter_status', '/vs/task_error',
                 '/vs/tbg', '/wpg/support_foot', '/wpg/zmp')

FALL_HEIGHT_FRACTION = 0.6  # base below this fraction of its initial height = fallen
FALL_TILT = math.radians(45.0)  # or the base tilted by more than this from the vertical


def wrap_angle(a):
    """Return ``a`` wrapped to (-pi, pi]."""
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi


def settling_time(t, values, frac: float = 0.02) -> float | None:
    """
    Return the first time after which ``values`` stay within ``frac`` of the first valid value.

    ``t`` (N,) s, ``values`` (N,) >= 0 (norms); None or NaN entries are lost samples, never
    within. None when it never settles (or there is no positive first value).
    """
    v = np.array([np.nan if x is None else x for x in values], dtype=float)
    valid = v[np.isfinite(v)]
    if not len(valid) or not valid[0] > 0:
        return None
    inside = np.isfinite(v) & (v <= frac * valid[0])
    outside = np.nonzero(~inside)[0]
    if len(outside) == 0:
        return float(t[0])
    if outside[-1] == len(v) - 1:
        return None
    return float(t[outside[-1] + 1])


def _nan(x: float | None) -> float:
    return float('nan') if x is None else float(x)


def max_consecutive_jump(values) -> float:
    """Return max_k ||values[k+1] - values[k]|| over the rows of ``values`` (N, k); 0 if N < 2."""
    values = np.asarray(values, dtype=float)
    if len(values) < 2:
        return 0.0
    return float(np.max(np.linalg.norm(np.diff(values, axis=0), axis=1)))


def _distance_to(rec: RunRecord, topic: str) -> np.ndarray:
    """
    Return the horizontal distance (N,) in m from ``/cop`` to ``topic`` at the CoP's times.

    Two references (the paper plots the CoP, Figs. 10-11 and 15-16, without a scalar):
    ``/wpg/support_foot``, the centre of the planned support polygon (the "CoP excursion
    from the support-foot centre"; it includes the CoP's legitimate travel between the feet in
    double support and any lag of the real contacts behind the plan), and ``/wpg/zmp``, the
    planned ZMP of eq. (1) (``*_cop_zmp_deviation_m``: how far the real balance strays from the
    plan, the figure that compares switching with smooth transitions).
    """
    cop = rec.get('/cop')
    ref = rec.get(topic)
    rx = np.interp(cop.t, ref.t, ref.data[:, 0])
    ry = np.interp(cop.t, ref.t, ref.data[:, 1])
    return np.hypot(cop.data[:, 0] - rx, cop.data[:, 1] - ry)


def run_metrics(rec: RunRecord, wall_time_s: float = float('nan')) -> dict:
    """Return the ground-truth metrics of a run (keys in the README's results section)."""
    cfg = rec.config or {}
    out = {}
    odom = rec.get('/ground_truth/odom')
    xy = odom.data[:, :2]
    if rec.has('/ground_truth/target'):
        tgt = rec.get('/ground_truth/target').data[-1]
        out['final_position_error_m'] = float(np.linalg.norm(xy[-1] - tgt[:2]))
        # the physical counterpart of the 2 % time: the task error also holds components the
        # walking robot cannot change (eye-to-hand pattern height and tilt, the head's gait sway)
        out['position_convergence_time_2pct_s'] = _nan(settling_time(
            odom.t, np.linalg.norm(xy - tgt[:2], axis=1)))
        out['final_yaw_error_rad'] = float(abs(wrap_angle(odom.data[-1, 3] - tgt[3])))
    if rec.has('/vs/task_error'):
        te = rec.get('/vs/task_error')
        out['convergence_time_2pct_s'] = _nan(settling_time(
            te.t, np.linalg.norm(te.data, axis=1)))
        out['initial_task_error_norm'] = float(np.linalg.norm(te.data[0]))
        out['final_task_error_norm'] = float(np.linalg.norm(te.data[-1]))
    out['security_distance_m'] = float(cfg.get('security_distance', float('nan')))
    obstacles = [np.asarray(o['position'][:2], float) for o in cfg.get('obstacles', [])]
    if rec.has('/ground_truth/obstacles'):
        obstacles = [p[:2] for p in rec.get('/ground_truth/obstacles').ragged[-1]]
    if obstacles:
        radii = [float(o.get('radius', 0.0)) for o in cfg.get('obstacles', [])]
        radii += [0.0] * (len(obstacles) - len(radii))
        d = np.min([np.linalg.norm(xy - p, axis=1) for p in obstacles], axis=0)
        out['min_obstacle_distance_m'] = float(d.min())
        out['min_obstacle_surface_distance_m'] = float(min(
            np.min(np.linalg.norm(xy - p, axis=1)) - r for p, r in zip(obstacles, radii)))
    else:
        out['min_obstacle_distance_m'] = float('nan')
    if rec.has('/cmd_vel'):
        out['max_cmd_vel_jump'] = max_consecutive_jump(
            rec.get('/cmd_vel').data[:, list(WALKING_COLUMNS)])
    if rec.has('/cop') and rec.has('/wpg/support_foot'):
        # from the centre of the planned support (foot or feet)
        out['peak_cop_excursion_m'] = float(np.max(_distance_to(rec, '/wpg/support_foot')))
    if rec.has('/cop') and rec.has('/wpg/zmp'):
        dev = _distance_to(rec, '/wpg/zmp')
        out['peak_cop_zmp_deviation_m'] = float(np.max(dev))
        out['rms_cop_zmp_deviation_m'] = float(np.sqrt(np.mean(dev ** 2)))
    z = odom.data[:, 2]
    low = bool(np.any(z < FALL_HEIGHT_FRACTION * z[0])) if z[0] > 0 else False
    tilted = bool(np.any(odom.data[:, 7] > FALL_TILT)) if odom.data.shape[1] > 7 else False
    out['fell'] = low or tilted
    sim_duration = float(odom.t[-1] - odom.t[0]) if len(odom.t) > 1 else 0.0
    out['sim_duration_s'] = sim_duration
    out['real_time_factor'] = (sim_duration / wall_time_s
                               if wall_time_s and math.isfinite(wall_time_s) else float('nan'))
    return out


def _float(text, default=float('nan')) -> float:
    try:
        return float(text)
    except (TypeError, ValueError):
        return default


#: a task stamp later than the previous one by more than this is a new frame (s); the status
#: prints task_age to 6 significant digits, frame periods are >= 1/30 s
_NEW_FRAME_S = 1e-3


def hold_metrics(rec: RunRecord) -> dict:
    """
    Return the arbiter's holds and TBG restarts of a run (module doc), {} without a status.

    Keys: ``tbg_restarts``, ``tbg_retimes`` (re-timings while walking: t0 moved with no stop),
    ``tbg_tf_first_s``, ``tbg_tf_final_s``, ``tbg_tf_kept`` (None without a TBG), ``held_frames``,
    ``hold_episodes`` (runs of ticks on a predicted task), ``longest_hold_s``, ``stopped_ticks``,
    ``tbg_h_max`` (largest h of ``/vs/tbg``).
    """
    if not rec.has('/vs/arbiter_status'):
        return {}
    st = rec.get('/vs/arbiter_status')
    values = [v or {} for v in st.ragged]
    moving = np.array([v.get('law', 'stopped') != 'stopped' for v in values])
    age = np.array([_float(v.get('task_age')) for v in values])
    held = np.array([v.get('held') == 'true' for v in values])
    tfs = [x for x in (_float(v.get('tbg_tf')) for v, m in zip(values, moving) if m)
           if math.isfinite(x)]
    starts = int(np.sum(moving[1:] & ~moving[:-1]) + (moving[0] if len(moving) else 0))
    t0s = np.array([_float(v.get('tbg_t0')) for v in values])
    retimes = int(np.sum(moving[1:] & moving[:-1] & np.isfinite(t0s[1:]) & np.isfinite(t0s[:-1])
                         & (np.abs(t0s[1:] - t0s[:-1]) > 1e-6)))
    out = {'tbg_restarts': max(starts - 1, 0),
           'tbg_retimes': retimes,
           'tbg_tf_first_s': tfs[0] if tfs else None,
           'tbg_tf_final_s': tfs[-1] if tfs else None,
           'tbg_tf_kept': (abs(tfs[-1] - tfs[0]) < 1e-6) if tfs else None,
           'hold_episodes': int(np.sum(held[1:] & ~held[:-1]) + (held[0] if len(held) else 0)),
           'longest_hold_s': float(np.nanmax(age[moving])) if np.any(moving & np.isfinite(age))
           else None,
           'stopped_ticks': int(np.sum(~moving))}
    # Frame arrivals: the stamp of the task used (tick - task_age) moves on; the gap is the
    # difference of the two stamps, if the robot moved on both ticks. Decision: stamps, not a
    # fixed tick, since multi-rate ticks are irregular (camera and re-plan instants interleave).
    stamp = np.asarray(st.t, dtype=float) - age
    gaps = []
    for i in range(1, len(values)):
        if moving[i] and moving[i - 1] and np.isfinite(stamp[i]) and np.isfinite(stamp[i - 1]) \
                and stamp[i] > stamp[i - 1] + _NEW_FRAME_S:
            gaps.append(stamp[i] - stamp[i - 1])
    if gaps:
        period = float(np.median(gaps))
        out['held_frames'] = int(sum(max(int(round(g / period)) - 1, 0) for g in gaps))
    else:
        out['held_frames'] = 0
    if rec.has('/vs/tbg'):
        out['tbg_h_max'] = float(np.nanmax(rec.get('/vs/tbg').data[:, 0]))
    return out


def graph_metrics(rec: RunRecord, security_distance: float | None = None,
                  convergence_ratio: float = 0.02) -> dict:
    """
    Return the metrics of the graph's own topics (no ground truth).

    ``convergence_time_s`` (``||e||`` within ``convergence_ratio`` of its first value),
    ``task_error_initial`` / ``_final``, ``tbg_t0_s`` / ``tbg_tf_s`` (the arbiter's status,
    module doc; None without a TBG), :func:`hold_metrics`, ``min_perceived_obstacle_distance_m``,
    ``security_distance_m``, ``cmd_vel_count``, ``last_cmd_vel`` (v_x, v_y, w_z) and
    ``sim_time_s``.
    """
    m: dict = {}
    norms: list = []
    times = np.zeros(0)
    if rec.has('/vs/task_error'):
        te = rec.get('/vs/task_error')
        times = te.t
        norms = [None if r.size == 0 or not np.all(np.isfinite(r)) else
                 float(np.linalg.norm(r)) for r in te.data]
    m['convergence_time_s'] = settling_time(times, norms, convergence_ratio)
    m['task_error_initial'] = next((n for n in norms if n is not None), None)
    m['task_error_final'] = norms[-1] if norms else None
    m.update(hold_metrics(rec))
    t0s = []
    if rec.has('/vs/arbiter_status'):
        t0s = [x for x in (_float(v.get('tbg_t0')) for v in rec.get('/vs/arbiter_status').ragged)
               if math.isfinite(x)]
    m['tbg_t0_s'] = t0s[0] if t0s else None
    m['tbg_tf_s'] = m.get('tbg_tf_final_s')
    m['min_perceived_obstacle_distance_m'] = (
        min(math.hypot(x, y) for x, y in rec.get('/obstacle').data[:, :2].tolist())
        if rec.has('/obstacle') else None)
    m['security_distance_m'] = security_distance
    cmds = rec.get('/cmd_vel').data[:, list(WALKING_COLUMNS)] if rec.has('/cmd_vel') else \
        np.zeros((0, 3))
    m['cmd_vel_count'] = int(len(cmds))
    m['last_cmd_vel'] = cmds[-1].tolist() if len(cmds) else None
    m['sim_time_s'] = float(rec.get('/clock').data[-1, 0]) if rec.has('/clock') else None
    return m


def compute_metrics(rec: RunRecord, wall_time_s: float = float('nan'),
                    security_distance: float | None = None,
                    convergence_ratio: float = 0.02) -> dict:
    """
    Return :func:`graph_metrics` updated with :func:`run_metrics` when there is ground truth.

    ``tbg_t0_s`` / ``tbg_tf_s`` are the arbiter's (module doc); a bag without an arbiter status
    takes them from the run configuration's plan (``/experiment/config`` ``tbg``).
    """
    out = graph_metrics(rec, security_distance, convergence_ratio)
    if rec.has('/ground_truth/odom'):
        out.update(run_metrics(rec, wall_time_s))
    if out.get('tbg_tf_s') is None and not rec.has('/vs/arbiter_status'):
        plan = (rec.config or {}).get('tbg', {})
        out['tbg_t0_s'] = _float(plan.get('t0'), None)
        out['tbg_tf_s'] = _float(plan.get('tf'), None)
    return out
