"""
Run metrics (issue: node graph / reproduce the paper), computed from a :class:`RunRecord`.

All metrics use ground truth where the issue asks for it (final errors, obstacle distance, fall)
and the recorded commands otherwise. Units: metres, radians, seconds, m/s.
"""

import math

from humanoid_vs_ros.analysis.bag import RunRecord
import numpy as np

FALL_HEIGHT_FRACTION = 0.6  # base below this fraction of its initial height = fallen
FALL_TILT = math.radians(45.0)  # or the base tilted by more than this from the vertical


def wrap_angle(a):
    """Return ``a`` wrapped to (-pi, pi]."""
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi


def settling_time(t, err_norm, frac: float = 0.02) -> float:
    """
    Return the first time after which ``err_norm`` stays below ``frac`` of its first value.

    NaN if it never does (or the series is empty).
    """
    t = np.asarray(t, dtype=float)
    err_norm = np.asarray(err_norm, dtype=float)
    if len(t) == 0 or not err_norm[0] > 0:
        return float('nan')
    above = np.nonzero(err_norm > frac * err_norm[0])[0]
    if len(above) == 0:
        return float(t[0])
    if above[-1] == len(t) - 1:
        return float('nan')
    return float(t[above[-1] + 1])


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
    ``/wpg/support_foot``, the centre of the planned support polygon (issue 6's "CoP excursion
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


def compute_metrics(rec: RunRecord, wall_time_s: float = float('nan')) -> dict:
    """Return the metrics dict of a run (keys documented in the README's results section)."""
    cfg = rec.config or {}
    out = {}
    odom = rec.get('/ground_truth/odom')
    xy = odom.data[:, :2]
    if rec.has('/ground_truth/target'):
        tgt = rec.get('/ground_truth/target').data[-1]
        out['final_position_error_m'] = float(np.linalg.norm(xy[-1] - tgt[:2]))
        # the physical counterpart of the 2 % time: the task error also holds components the
        # walking robot cannot change (eye-to-hand pattern height and tilt, the head's gait sway)
        out['position_convergence_time_2pct_s'] = settling_time(
            odom.t, np.linalg.norm(xy - tgt[:2], axis=1))
        out['final_yaw_error_rad'] = float(abs(wrap_angle(odom.data[-1, 3] - tgt[3])))
    if rec.has('/vs/task_error'):
        te = rec.get('/vs/task_error')
        out['convergence_time_2pct_s'] = settling_time(te.t, np.linalg.norm(te.data, axis=1))
        out['initial_task_error_norm'] = float(np.linalg.norm(te.data[0]))
        out['final_task_error_norm'] = float(np.linalg.norm(te.data[-1]))
    tbg = cfg.get('tbg', {})
    out['tbg_t0_s'] = float(tbg.get('t0', float('nan')))
    out['tbg_tf_s'] = float(tbg.get('tf', float('nan')))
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
        out['max_cmd_vel_jump'] = max_consecutive_jump(rec.get('/cmd_vel').data[:, [0, 1, 5]])
    if rec.has('/cop') and rec.has('/wpg/support_foot'):
        # issue 6's definition: from the centre of the planned support (foot or feet)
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
