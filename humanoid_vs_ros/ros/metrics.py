"""
Run metrics computed from the recorded bag (no rclpy: the bag is the single source of truth).

Every metric is ``None`` when the topics it needs are absent from the bag (e.g. no simulator in
the graph yet). Times are bag timestamps (simulation time with ``use_sim_time``) in seconds.

These are the graph-level metrics (what the nodes said, read with rosbags); the metrics that need
ground truth (final pose errors, fall, obstacle clearance, /cmd_vel jump, CoP excursion) are
computed once, by :func:`humanoid_vs_ros.analysis.metrics.compute_metrics`, and hvs-experiment
merges both into ``metrics.json``.

Definitions (decisions where issue 6 leaves room):

* convergence time: first time after which ``||e||`` of ``/vs/task_error`` stays below
  ``convergence_ratio`` (2 %) of the first non-empty ``||e||`` until the end of the bag; an
  empty task (target lost) counts as not converged.
* TBG t0: first ``/vs/arbiter_status`` whose law is not ``stopped``; tf = t0 + ``tbg_duration``
  (both None when ``tbg_duration`` is None, i.e. the arbiter does not run the TBG law).
* minimum perceived obstacle distance: min ||(x, y)|| of ``/obstacle`` (robot frame), i.e. as
  the obstacle detector saw it (the ground-truth clearance is ``min_obstacle_distance_m``).
* /cmd_vel: number of commands and the last one (a stopped robot ends on zeros).
"""

import math
from pathlib import Path
from typing import Any

import numpy as np
from rosbags.highlevel import AnyReader
from rosbags.typesys import get_typestore, Stores


def _read(bag: Path, topics: set[str]) -> dict[str, list[tuple[float, Any]]]:
    out: dict[str, list[tuple[float, Any]]] = {t: [] for t in topics}
    with AnyReader([Path(bag)], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        conns = [c for c in reader.connections if c.topic in topics]
        for conn, ts, raw in reader.messages(connections=conns):
            out[conn.topic].append((ts * 1e-9, reader.deserialize(raw, conn.msgtype)))
    return out


def convergence_time(times: list[float], norms: list[float | None],
                     ratio: float = 0.02) -> float | None:
    """Return the time after which the norm stays below ratio * first valid norm (or None)."""
    valid = [n for n in norms if n is not None]
    if not valid or valid[0] <= 0:
        return None
    bound = ratio * valid[0]
    t_conv = None
    for t, n in zip(times, norms):
        if n is not None and n <= bound:
            if t_conv is None:
                t_conv = t
        else:
            t_conv = None
    return t_conv


def compute_metrics(bag: str | Path, tbg_duration: float | None = None,
                    security_distance: float | None = None,
                    convergence_ratio: float = 0.02) -> dict[str, Any]:
    """Return the metrics dictionary of the bag at ``bag`` (see module docstring)."""
    topics = {'/vs/task_error', '/cmd_vel', '/obstacle', '/vs/arbiter_status', '/clock'}
    data = _read(Path(bag), topics)
    m: dict[str, Any] = {}
    errs = data['/vs/task_error']
    norms = [float(np.linalg.norm(e.data)) if len(e.data) else None for _, e in errs]
    m['convergence_time_s'] = convergence_time([t for t, _ in errs], norms, convergence_ratio)
    m['task_error_initial'] = next((n for n in norms if n is not None), None)
    m['task_error_final'] = norms[-1] if norms else None
    t0 = None
    for t, st in (data['/vs/arbiter_status'] if tbg_duration else []):
        law = {kv.key: kv.value for kv in st.values}.get('law')
        if law and law != 'stopped':
            t0 = t
            break
    m['tbg_t0_s'] = t0
    m['tbg_tf_s'] = t0 + tbg_duration if (t0 is not None and tbg_duration) else None
    obst = data['/obstacle']
    m['min_perceived_obstacle_distance_m'] = (
        min(math.hypot(o.point.x, o.point.y) for _, o in obst) if obst else None)
    m['security_distance_m'] = security_distance
    cmds = np.array([[c.linear.x, c.linear.y, c.angular.z] for _, c in data['/cmd_vel']])
    m['cmd_vel_count'] = int(len(cmds))
    m['last_cmd_vel'] = cmds[-1].tolist() if len(cmds) else None
    clock = data['/clock']
    m['sim_time_s'] = (clock[-1][1].clock.sec + clock[-1][1].clock.nanosec * 1e-9
                       if clock else None)
    return m
