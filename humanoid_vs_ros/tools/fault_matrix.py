"""
``hvs-faults [NAMES...] [--full] [--json FILE] [--list] [--out DIR]``: the fault matrix.

Each case runs ``hvs-experiment`` (a subprocess, so Ctrl-C, kills and stalls are real signals)
on the short §5.1 experiment (``s51_ibvs_eye_in_hand_short``: IBVS eye-in-hand + TBG, 4 s) or,
with ``--full``, its full-run variant (cases with one) on the full §5.1 experiment
(``s51_ibvs_eye_in_hand_start_a``, 45 s, tf = 39 s: the faults for the whole run, or at
t = 20 s for the transient ones), with a
:mod:`~humanoid_vs_ros.nodes.fault_injector` inserted between the sim bridge and perception (the
bridge's camera topics remapped to ``*_clean``) and the case's overlay: a fault schedule, node
parameters, or an action on a process at a sim time (SIGINT to hvs-experiment, SIGKILL of a
node, SIGSTOP/SIGCONT of the bridge). The baseline ``none`` has the injector but no fault.

Columns (decisions):

* survived: hvs-experiment did not crash (exit 0, or 130 for the Ctrl-C case, or 2 with the
  parameter and range named for the invalid-parameter case), no NaN in any float field of any
  recorded non-image message (the topic a foreign publisher floods with NaN on purpose is left
  out: its NaN is the fault, not an output; depth images may hold NaN = no return), the robot
  did not fall, the bag is readable and its last ``/clock`` reaches the fault time (the end of
  the run, or the Ctrl-C), and, when the target is declared lost (an empty ``/vs/task``: the
  tracker reports it lost or the frame is unusable; a missing or re-initialising frame is held by
  the arbiter instead), the first ``/cmd_vel`` at or after the loss is zero and arrives within one
  control period, and ``/cmd_vel`` stays zero while it is lost;
* converged, 4 s runs: the run got at least half as far as the fault-free baseline of the same
  duration: ``||e_T|| / ||e_0|| <= 1 - 0.5 (1 - r_baseline)`` (4 s are far from the 2 %
  criterion); full runs: the ground-truth position within 2 % of its first error by the planned
  tf + 3 s (``position_convergence_time_2pct_s``) and a final position error below 0.02 m;
* final error: final position error to the goal from ground truth (m); full runs also report the
  TBG restarts, the held frames, the longest hold and whether tf was kept (metrics.json);
* minimum obstacle distance: the smallest ``|(x, y)|`` of ``/obstacle`` (robot frame, the
  perceived obstacle; m), else the metrics' ground-truth value, ``-`` when there was none;
* notes: perception losses (an empty task error) and how fast /cmd_vel went to zero, arbiter
  laws other than the visual ones, WPG statuses other than ok, node deaths and restarts.
"""

import argparse
import copy
from dataclasses import dataclass, field, replace
import json
import math
import os
from pathlib import Path
import re
import signal
import subprocess
import sys
import threading
import time

from humanoid_vs_ros.bags.reader import deserialize, messages, stamp_seconds
from humanoid_vs_ros.config import find_config
from humanoid_vs_ros.faults import parse_schedule
from humanoid_vs_ros.tools.lifetime import die_with_parent
import yaml

BASE_EXPERIMENT = 's51_ibvs_eye_in_hand_short'
#: the full §5.1 run of the full-run variants
FULL_EXPERIMENT = 's51_ibvs_eye_in_hand_start_a'
#: full runs: converged = position within 2 % by tf + FULL_SETTLE_MARGIN and final error below
FULL_SETTLE_MARGIN = 3.0
FULL_FINAL_ERROR = 0.02
#: when the transient faults of the full-run variants start (s): mid-walk, h(20 s) ~ 0.5
FULL_FAULT_AT = 20.0
#: bridge topic -> clean topic the fault injector reads.
BRIDGE_REMAP = {'/camera/front/image_raw': '/camera/front/image_raw_clean',
                '/camera/front/camera_info': '/camera/front/camera_info_clean',
                '/camera/depth/image_raw': '/camera/depth/image_raw_clean'}
RUN_TIMEOUT = 900.0


@dataclass(frozen=True)
class Case:
    """
    One row of the matrix.

    Fields: ``name``; ``description``; ``faults`` (fault-injector schedule entries, see
    :func:`humanoid_vs_ros.faults.parse_schedule`); ``params`` (node -> parameter
    overrides); ``action`` ('' | 'sigint' | 'kill' | 'stall') at sim time ``action_at`` (s) on
    ``target`` (node name); ``restart`` (node -> restarts allowed); ``nan_exempt`` (topics flooded
    with NaN on purpose); ``duration`` (s); ``expect_invalid`` (the parameter the start-up must
    name); ``remap`` (node -> extra topic remappings); ``cmd_topic`` (the arbiter's command topic,
    on which the zero-on-loss check is made); ``full`` (None: no full-run variant; else the
    fields the full-run variant replaces, e.g. its fault schedule, :func:`full_case`).
    """

    name: str
    description: str
    faults: tuple = ()
    params: dict = field(default_factory=dict)
    action: str = ''
    action_at: float = 0.0
    target: str = ''
    restart: dict = field(default_factory=dict)
    nan_exempt: tuple = ()
    duration: float = 4.0
    expect_invalid: str = ''
    remap: dict = field(default_factory=dict)
    cmd_topic: str = '/cmd_vel'
    full: dict | None = None


def _whole(*faults) -> dict:
    """Return the ``full`` overlay of a case whose faults last the whole full run."""
    return {'faults': tuple(dict(f, start=0.0) for f in faults)}


def _at(*faults, **fields) -> dict:
    """Return the ``full`` overlay of transient faults moved to t = FULL_FAULT_AT (+ offset)."""
    return dict({'faults': tuple(dict(f, start=FULL_FAULT_AT + f.get('start', 0.0))
                                 for f in faults)}, **fields)


_DROP30 = {'type': 'frame_drop', 'probability': 0.3}
_NOISE5 = {'type': 'pixel_noise', 'sigma': 5.0}
_INTRINSICS = {'type': 'wrong_intrinsics', 'focal_scale': 1.1, 'dcx': 20.0, 'dcy': -20.0}
_WRONG_ENCODING = {'type': 'malformed', 'what': 'wrong_encoding', 'duration': 0.5}
_SIZE_MISMATCH = {'type': 'malformed', 'what': 'size_mismatch', 'duration': 0.5}

CASES = (
    Case('none', 'baseline: fault injector in the loop, no fault', full={}),
    Case('pixel_noise', 'Gaussian pixel noise sigma = 5 grey levels from t = 1 s',
         faults=(dict(_NOISE5, start=1.0),), full=_whole(_NOISE5)),
    Case('motion_blur', 'motion blur 9 px horizontal from t = 1 s',
         faults=({'type': 'motion_blur', 'length': 9, 'angle': 0.0, 'start': 1.0},),
         full=_whole({'type': 'motion_blur', 'length': 9, 'angle': 0.0})),
    Case('brightness', 'brightness step +60 grey levels, t = 1 to 2.5 s',
         faults=({'type': 'brightness', 'offset': 60.0, 'start': 1.0, 'duration': 1.5},),
         full=_at({'type': 'brightness', 'offset': 60.0, 'duration': 1.5})),
    Case('frame_drop_10', '10 % random frame drops from t = 0.5 s',
         faults=({'type': 'frame_drop', 'probability': 0.1, 'start': 0.5},),
         full=_whole({'type': 'frame_drop', 'probability': 0.1})),
    Case('frame_drop', '30 % random frame drops from t = 0.5 s',
         faults=(dict(_DROP30, start=0.5),), full=_whole(_DROP30)),
    Case('frame_delay', 'frames delayed by 200 ms from t = 0.5 s',
         faults=({'type': 'frame_delay', 'delay': 0.2, 'start': 0.5},),
         full=_whole({'type': 'frame_delay', 'delay': 0.2})),
    Case('occlusion', '50 % of the image occluded for 2 s from t = 1 s',
         faults=({'type': 'occlusion', 'fraction': 0.5, 'start': 1.0, 'duration': 2.0},),
         full=_at({'type': 'occlusion', 'fraction': 0.5, 'duration': 2.0})),
    Case('target_loss', 'total loss of the target for 3 s (t = 0.5 to 3.5 s), then recovery',
         faults=({'type': 'total_loss', 'start': 0.5, 'duration': 3.0},),
         full=_at({'type': 'total_loss', 'duration': 3.0})),
    Case('wrong_intrinsics', 'CameraInfo focal +10 %, principal point (+20, -20) px',
         faults=(_INTRINSICS,), full=_whole(_INTRINSICS)),
    Case('noise_drops_intrinsics', 'pixel noise sigma = 5, 30 % frame drops and focal +10 %, '
         'principal point (+20, -20) px from t = 0.5 s',
         faults=tuple(dict(f, start=0.5) for f in (_NOISE5, _DROP30, _INTRINSICS)),
         full=_whole(_NOISE5, _DROP30, _INTRINSICS)),
    Case('depth_holes', 'depth: 20 % zero blocks and 5 % NaN pixels',
         faults=({'type': 'depth_holes', 'hole_fraction': 0.2, 'nan_fraction': 0.05},),
         full=_whole({'type': 'depth_holes', 'hole_fraction': 0.2, 'nan_fraction': 0.05})),
    Case('malformed_image', 'foreign images: wrong encoding (t = 1-1.5 s), size mismatch '
         '(t = 1.5-2 s)',
         faults=(dict(_WRONG_ENCODING, start=1.0), dict(_SIZE_MISMATCH, start=1.5)),
         full=_at(_WRONG_ENCODING, dict(_SIZE_MISMATCH, start=0.5))),
    Case('nan_twist', 'foreign publisher: NaN /cmd_vel every tick, t = 1 to 2 s',
         faults=({'type': 'malformed', 'what': 'nan_twist', 'start': 1.0, 'duration': 1.0},),
         nan_exempt=('/cmd_vel',),
         full=_at({'type': 'malformed', 'what': 'nan_twist', 'duration': 1.0})),
    Case('extreme_reference', 'only a foreign /cmd_vel of 5 m/s, 5 rad/s (infeasible for the '
         'walking QP) reaches the walking generator, t = 1 to 2 s (the arbiter is remapped away)',
         faults=({'type': 'malformed', 'what': 'extreme_twist', 'start': 1.0, 'duration': 1.0},),
         remap={'arbiter': {'/cmd_vel': '/arbiter/cmd_vel_unused'}},
         params={'walking_generator': {'ready_timeout': 0.005}},  # no same-tick /cmd_vel
         cmd_topic='/arbiter/cmd_vel_unused'),
    Case('obstacle_inside_ds', 'an obstacle appears 0.3 m ahead (d_s = 0.5 m) at t = 1 s',
         faults=({'type': 'phantom_obstacle', 'x': 0.3, 'y': 0.0, 'start': 1.0},),
         params={'arbiter': {'obstacle_mode': 'smooth', 'security_distance': 0.5}}),
    Case('node_killed', 'servo_controller SIGKILLed at t = 1.5 s, restarted once',
         action='kill', action_at=1.5, target='servo_controller',
         restart={'servo_controller': 1}, full={'action_at': FULL_FAULT_AT}),
    Case('bridge_stall', 'sim bridge SIGSTOPped for 3 s wall at t = 1.5 s, then SIGCONT',
         action='stall', action_at=1.5, target='sim_bridge', full={'action_at': FULL_FAULT_AT}),
    Case('ctrl_c', 'SIGINT to hvs-experiment at t = 2 s', action='sigint', action_at=2.0),
    Case('invalid_param', 'arbiter tbg_duration = -1 s (invalid YAML parameter)',
         params={'arbiter': {'tbg_duration': -1.0}}, expect_invalid='tbg_duration'),
)
CASES_BY_NAME = {c.name: c for c in CASES}


def full_case(case: Case) -> Case:
    """
    Return the full-run variant of ``case`` (name ``<name>_full``, duration of the base, 0).

    Raises ValueError if the case has none (``case.full`` None).
    """
    if case.full is None:
        raise ValueError(f'case {case.name!r} has no full-run variant')
    faults = case.full.get('faults', case.faults)
    what = '; '.join(f.describe() for f in parse_schedule(faults)) or 'no fault'
    if case.action:
        what = f'{case.action} {case.target} at t = {case.full.get("action_at", 0.0):g} s'
    return replace(case, **dict(case.full, name=f'{case.name}_full', full=None, duration=0.0,
                                description=f'full §5.1 run: {what}'))


def build_experiment(case: Case, seed: int = 0, base: str = BASE_EXPERIMENT) -> dict:
    """
    Return the experiment dict of ``case``: the base, the injector and the overlay.

    ``case.duration`` 0 keeps the base experiment's duration.
    """
    path = find_config(f'experiments/{base}.yaml')
    exp = copy.deepcopy(yaml.safe_load(path.read_text(encoding='utf-8')))
    if case.duration > 0:
        exp['experiment']['duration'] = case.duration
    exp['experiment']['description'] = f'hvs-faults {case.name}: {case.description}'
    nodes = exp['nodes']
    nodes['sim_bridge']['remap'] = dict(BRIDGE_REMAP)
    nodes['fault_injector'] = {'params': {
        'faults': yaml.safe_dump([dict(f) for f in case.faults], default_flow_style=True,
                                 width=10000).strip(),
        'seed': seed}}
    tracker = nodes.setdefault('tracker', {}).setdefault('params', {})
    tracker['upstream'] = ['fault_injector']
    tracker['ready_timeout'] = 1.0
    for node, values in case.params.items():
        nodes.setdefault(node, {}).setdefault('params', {}).update(values)
    for node, n in case.restart.items():
        nodes[node]['restart'] = n
    for node, remap in case.remap.items():
        nodes[node].setdefault('remap', {}).update(remap)
    if case.cmd_topic != '/cmd_vel':
        exp['experiment'].setdefault('record', []).append(
            f'{case.cmd_topic}:geometry_msgs/msg/Twist')
    return exp


def _float_fields(msg, prefix: str = ''):
    """Yield (field path, value) of every float in a deserialised rosbags message."""
    if isinstance(msg, float):
        yield prefix, msg
        return
    if isinstance(msg, (str, bytes, int, bool)) or msg is None:
        return
    if hasattr(msg, 'dtype'):  # numpy array
        if msg.dtype.kind == 'f':
            for i, v in enumerate(msg.ravel().tolist()):
                yield f'{prefix}[{i}]', v
        return
    if isinstance(msg, (list, tuple)):
        for i, v in enumerate(msg):
            yield from _float_fields(v, f'{prefix}[{i}]')
        return
    for name in getattr(msg, '__dataclass_fields__', {}):
        yield from _float_fields(getattr(msg, name), f'{prefix}.{name}' if prefix else name)


def scan_bag(bag: Path, cmd_topic: str = '/cmd_vel') -> dict:
    """
    Read every message of a bag once (rosbags): NaN fields, /clock end, task and command times.

    Returns ``{'nan': {topic: first bad field}, 'last_clock': s, 'task': [(t_bag, empty)] of
    /vs/task (empty = declared loss), 'cmd': [(t_bag, (vx, vy, wz))] of cmd_topic, 'messages': n,
    'obstacle_min': m (robot frame, from /obstacle), 'laws': {arbiter law: count}, 'wpg': {WPG
    status: count}}``; bag times in s. Raises on an unreadable bag.
    """
    out = {'nan': {}, 'last_clock': None, 'task': [], 'cmd': [], 'messages': 0,
           'obstacle_min': None, 'laws': {}, 'wpg': {}}
    for m in messages(bag, images=True, deserialize=False):
        out['messages'] += 1
        if m.msgtype.endswith('/Image'):
            continue
        msg = deserialize(m)
        t_bag = m.t_bag_ns
        if m.topic not in out['nan']:
            for path, v in _float_fields(msg):
                if not math.isfinite(v):
                    out['nan'][m.topic] = path
                    break
        if m.topic == '/clock':
            out['last_clock'] = stamp_seconds(msg.clock)
        elif m.topic == '/vs/task':
            out['task'].append((t_bag * 1e-9, len(msg.data) == 0))
        elif m.topic == cmd_topic:
            out['cmd'].append((t_bag * 1e-9, (msg.linear.x, msg.linear.y, msg.angular.z)))
        elif m.topic == '/obstacle':
            d = math.hypot(msg.point.x, msg.point.y)
            if math.isfinite(d):
                out['obstacle_min'] = min(d, out['obstacle_min'] or math.inf)
        elif m.topic in ('/vs/arbiter_status', '/wpg/status'):
            key = 'laws' if m.topic == '/vs/arbiter_status' else 'wpg'
            value = {kv.key: kv.value for kv in msg.values}.get(
                'law' if key == 'laws' else 'status', '?')
            out[key][value] = out[key].get(value, 0) + 1
    return out


def loss_response(scan: dict, tick: float) -> dict:
    """
    Return how /cmd_vel answered declared losses (empty /vs/task) in a scanned bag.

    ``losses``: number of loss episodes; ``worst_delay_s``: the largest time from a loss to the
    first zero /cmd_vel at or after it; ``moved_while_lost``: a non-zero /cmd_vel while lost
    (after that first zero); ``resumed``: a non-empty task error and a non-zero /cmd_vel after
    the last loss ended.
    """
    episodes = []
    start = None
    for t, empty in scan['task']:
        if empty and start is None:
            start = t
        elif not empty and start is not None:
            episodes.append((start, t))
            start = None
    if start is not None:
        episodes.append((start, math.inf))
    cmd = scan['cmd']
    worst, moved = 0.0, False
    for a, b in episodes:
        after = [(t, v) for t, v in cmd if t >= a - 1e-9]
        first_zero = next((t for t, v in after if not any(v)), None)
        if first_zero is None:
            worst = math.inf
            continue
        worst = max(worst, first_zero - a)
        moved = moved or any(any(v) and math.isfinite(sum(v)) for t, v in after
                             if first_zero < t < b - 1e-9 - tick)
    resumed = None
    if episodes and episodes[-1][1] < math.inf:
        end = episodes[-1][1]
        resumed = any(any(v) for t, v in cmd if t > end)
    return {'losses': len(episodes), 'worst_delay_s': worst if episodes else None,
            'moved_while_lost': moved, 'resumed': resumed,
            'within_one_period': (worst <= tick + 1e-6) if episodes else None}


class _Runner:
    """One hvs-experiment subprocess with its output watcher and action."""

    def __init__(self, case: Case, exp_path: Path, out: Path) -> None:
        self.case, self.out = case, out
        self.t_sim = 0.0
        self.lines: list[str] = []
        self.action_done_at: float | None = None
        self.proc = subprocess.Popen(
            [sys.executable, '-m', 'humanoid_vs_ros.tools.experiment', str(exp_path), '--out',
             str(out)], stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
            start_new_session=True, preexec_fn=die_with_parent('hvs-faults'))
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self) -> None:
        for line in self.proc.stdout:
            self.lines.append(line.rstrip())
            m = re.search(r't_sim=\s*([0-9.]+)', line)
            if m:
                self.t_sim = float(m.group(1))

    def _pid(self, node: str) -> int | None:
        try:
            return json.loads((self.out / 'graph.json').read_text())['pids'].get(node)
        except (OSError, ValueError, KeyError):
            return None

    def wait(self) -> int:
        wall0 = time.monotonic()
        c = self.case
        while self.proc.poll() is None:
            time.sleep(0.05)
            if c.action and self.action_done_at is None and self.t_sim >= c.action_at:
                self.action_done_at = self.t_sim
                if c.action == 'sigint':
                    self.proc.send_signal(signal.SIGINT)
                elif c.action in ('kill', 'stall'):
                    pid = self._pid(c.target)
                    if pid is not None and c.action == 'kill':
                        os.kill(pid, signal.SIGKILL)
                    elif pid is not None:
                        os.kill(pid, signal.SIGSTOP)
                        time.sleep(3.0)
                        os.kill(pid, signal.SIGCONT)
            if time.monotonic() - wall0 > RUN_TIMEOUT:
                os.killpg(self.proc.pid, signal.SIGKILL)
                self.lines.append('hvs-faults: run timed out, killed')
        self._reader.join(timeout=5.0)
        return self.proc.returncode


def full_converged(metrics: dict) -> bool:
    """
    Return the full-run criterion: position within 2 % by tf + 3 s, final error < 0.02 m.

    tf is the one the arbiter published last (``tbg_tf_s``; whether it kept the first one is
    ``tbg_tf_kept``, reported beside).
    """
    tf = metrics.get('tbg_tf_s')
    t2 = metrics.get('position_convergence_time_2pct_s')
    err = metrics.get('final_position_error_m')
    return (tf is not None and t2 is not None and err is not None
            and t2 <= tf + FULL_SETTLE_MARGIN and err < FULL_FINAL_ERROR)


def run_case(case: Case, out_root: Path, baseline_ratio: float | None = None,
             seed: int = 0, base: str = BASE_EXPERIMENT) -> dict:
    """
    Run one case on experiment ``base`` into ``out_root/<name>``; return its row (module doc).

    On :data:`FULL_EXPERIMENT` "converged" is :func:`full_converged`.
    """
    full = base == FULL_EXPERIMENT
    out = Path(out_root) / case.name
    out.mkdir(parents=True, exist_ok=True)
    exp_path = out / 'experiment.yaml'
    exp = build_experiment(case, seed, base)
    exp_path.write_text(yaml.safe_dump(exp, sort_keys=False))
    run_dir = out / 'run'
    if run_dir.exists():
        import shutil
        shutil.rmtree(run_dir)
    wall0 = time.monotonic()
    runner = _Runner(case, exp_path, run_dir)
    rc = runner.wait()
    row = {'fault': case.name, 'description': case.description, 'exit_code': rc,
           'survived': False, 'converged': None, 'final_error_m': None,
           'min_obstacle_distance_m': None, 'notes': '',
           'wall_time_s': round(time.monotonic() - wall0, 1), 'out': str(run_dir)}
    notes = []
    text = '\n'.join(runner.lines)
    if case.expect_invalid:
        named = case.expect_invalid in text and 'valid range' in text
        row['survived'] = rc == 2 and named and not (run_dir / 'bag').exists()
        line = next((ln for ln in runner.lines if case.expect_invalid in ln), '')
        row['notes'] = f'exit {rc}: {line.strip()[:150]}'
        return row
    expected_rc = 130 if case.action == 'sigint' else 0
    ok = rc == expected_rc
    if not ok:
        notes.append(f'exit code {rc} (expected {expected_rc})')
    metrics = {}
    try:
        metrics = json.loads((run_dir / 'metrics.json').read_text())
    except (OSError, ValueError) as exc:
        ok = False
        notes.append(f'no metrics.json ({exc})')
    tick = float(exp['experiment']['tick_period'])
    try:
        scan = scan_bag(run_dir / 'bag', case.cmd_topic)
    except Exception as exc:  # noqa: B902 - an unreadable bag is a result, not a crash
        scan = None
        ok = False
        notes.append(f'bag unreadable: {exc!r}')
    if scan is not None:
        nan = {k: v for k, v in scan['nan'].items() if k not in case.nan_exempt}
        if nan:
            ok = False
            notes.append(f'NaN on {sorted(nan)}')
        t_fault = (runner.action_done_at if case.action == 'sigint'
                   else float(exp['experiment']['duration']))
        end = scan['last_clock']
        if end is None or end < (t_fault or 0.0) - 2 * tick - 0.15:
            ok = False
            notes.append(f'bag ends at t={end} s before the fault/end t={t_fault} s')
        elif case.action == 'sigint':
            notes.append(f'SIGINT at t~{t_fault:.2f} s, bag to t={end:.2f} s '
                         f'({scan["messages"]} msgs)')
        resp = loss_response(scan, tick)
        row['perception_loss'] = resp
        if resp['losses']:
            if not resp['within_one_period'] or resp['moved_while_lost']:
                ok = False
            notes.append(f'{resp["losses"]} loss(es): zero /cmd_vel after '
                         f'{1e3 * resp["worst_delay_s"]:.0f} ms'
                         + (', moved while lost' if resp['moved_while_lost'] else '')
                         + ('' if resp['resumed'] is None else
                            ', resumed' if resp['resumed'] else ', did not resume'))
        laws = {k: v for k, v in scan['laws'].items() if k not in ('visual', 'stopped', 'tbg')}
        if laws:
            notes.append(f'arbiter laws {laws} (of {sum(scan["laws"].values())} ticks)')
        wpg = {k: v for k, v in scan['wpg'].items() if k != 'ok'}
        if wpg:
            notes.append(f'WPG status {wpg} (of {sum(scan["wpg"].values())})')
    if metrics.get('fell'):
        ok = False
        notes.append('robot fell')
    if metrics.get('node_failures'):
        notes.append('died: ' + ', '.join(f'{f["node"]} ({f["reason"]})'
                                          for f in metrics['node_failures']))
    if metrics.get('restarts'):
        notes.append(f'restarts {metrics["restarts"]}')
    e0, e1 = metrics.get('task_error_initial'), metrics.get('task_error_final')
    row['task_error_ratio'] = (e1 / e0) if (e0 and e1 is not None) else None
    for key in ('tbg_restarts', 'held_frames', 'hold_episodes', 'longest_hold_s', 'tbg_tf_kept',
                'tbg_tf_first_s', 'tbg_tf_final_s', 'tbg_h_max',
                'position_convergence_time_2pct_s'):
        row[key] = metrics.get(key)
    if case.action == 'sigint':
        row['converged'] = None
    elif full:
        row['converged'] = full_converged(metrics)
    elif row['task_error_ratio'] is not None and baseline_ratio is not None:
        row['converged'] = row['task_error_ratio'] <= 1.0 - 0.5 * (1.0 - baseline_ratio)
    elif e1 is None and e0 is not None:
        row['converged'] = False
        notes.append('no task error at the end (target lost)')
    row['final_error_m'] = metrics.get('final_position_error_m')
    row['min_obstacle_distance_m'] = (scan or {}).get('obstacle_min')
    if row['min_obstacle_distance_m'] is None:
        row['min_obstacle_distance_m'] = metrics.get('min_perceived_obstacle_distance_m')
    row['fell'] = metrics.get('fell')
    row['survived'] = ok
    row['notes'] = '; '.join(notes)
    return row


def _fmt(v, digits: int = 3) -> str:
    if v is None:
        return '-'
    if isinstance(v, bool):
        return 'yes' if v else 'no'
    if isinstance(v, float):
        return f'{v:.{digits}f}'
    return str(v)


def table(rows: list[dict]) -> str:
    """Return the Markdown table of ``rows`` (full-run rows add the TBG columns)."""
    full = any(r.get('fault', '').endswith('_full') for r in rows)
    head = '| fault | survived | converged | final error (m) | min obstacle dist. (m) |'
    if full:
        head += ' t_2% pos. (s) | TBG restarts | held frames | longest hold (s) | tf kept |'
    lines = [head + ' notes |', '|---' * head.count('|') + '|']
    for r in rows:
        line = (f'| {r["fault"]} | {_fmt(r["survived"])} | {_fmt(r["converged"])} | '
                f'{_fmt(r["final_error_m"])} | {_fmt(r["min_obstacle_distance_m"])} |')
        if full:
            line += (f' {_fmt(r.get("position_convergence_time_2pct_s"), 2)} | '
                     f'{_fmt(r.get("tbg_restarts"))} | {_fmt(r.get("held_frames"))} | '
                     f'{_fmt(r.get("longest_hold_s"), 2)} | {_fmt(r.get("tbg_tf_kept"))} |')
        lines.append(line + f' {r["notes"] or r["description"]} |')
    return '\n'.join(lines)


def run_matrix(names: list[str], out_root: Path, seed: int = 0, say=print,
               full: bool = False) -> list[dict]:
    """
    Run the named cases (the baseline first when a ratio is needed); return the rows.

    ``full``: their full-run variants on :data:`FULL_EXPERIMENT` (:func:`full_case`; cases
    without one are skipped, named in ``say``).
    """
    cases = [CASES_BY_NAME[n] for n in names]
    base = BASE_EXPERIMENT
    if full:
        skipped = [c.name for c in cases if c.full is None]
        if skipped:
            say(f'[hvs-faults] no full-run variant: {skipped}')
        cases = [full_case(c) for c in cases if c.full is not None]
        base = FULL_EXPERIMENT
        rows = []
        for c in cases:
            row = run_case(c, out_root, None, seed, base)
            say(f'[hvs-faults] {c.name}: survived={row["survived"]} converged={row["converged"]} '
                f'({row["wall_time_s"]} s) {row["notes"]}')
            rows.append(row)
        return rows
    rows = []
    baseline = None
    if any(c.name != 'none' and not c.expect_invalid for c in cases):
        base_row = run_case(CASES_BY_NAME['none'], out_root, None, seed)
        baseline = base_row.get('task_error_ratio')
        base_row['converged'] = True if baseline is not None else None
        say(f'[hvs-faults] none: survived={base_row["survived"]} ratio={baseline}')
        if 'none' in names:
            rows.append(base_row)
    for c in cases:
        if c.name == 'none' and rows:
            continue
        row = run_case(c, out_root, baseline, seed)
        say(f'[hvs-faults] {c.name}: survived={row["survived"]} converged={row["converged"]} '
            f'({row["wall_time_s"]} s) {row["notes"]}')
        rows.append(row)
    return rows


def main(argv=None) -> int:
    """Console script ``hvs-faults``; exit 0 if every case survived, 1 otherwise."""
    parser = argparse.ArgumentParser(prog='hvs-faults', description=__doc__.split('\n')[1])
    parser.add_argument('names', nargs='*', help='cases to run (default: all)')
    parser.add_argument('--json', help='write the rows to this JSON file')
    parser.add_argument('--list', action='store_true', help='list the cases and exit')
    parser.add_argument('--out', default=None, help='output directory (default runs/faults_*)')
    parser.add_argument('--seed', type=int, default=0, help='seed of the random faults')
    parser.add_argument('--full', action='store_true',
                        help=f'run the full-run variants on {FULL_EXPERIMENT} (45 s each)')
    args = parser.parse_args(argv)
    if args.list:
        for c in CASES:
            extra = '' if c.full is None else '  [full: ' + full_case(c).description + ']'
            print(f'{c.name:22s} {c.description}{extra}')
        return 0
    unknown = [n for n in args.names if n not in CASES_BY_NAME]
    if unknown:
        parser.error(f'unknown case(s) {unknown}; known: {list(CASES_BY_NAME)}')
    out = Path(args.out or f'runs/faults_{time.strftime("%Y%m%d_%H%M%S")}')
    rows = run_matrix(args.names or [c.name for c in CASES], out, args.seed, full=args.full)
    print(table(rows))
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=1, default=str))
    return 0 if all(r['survived'] for r in rows) else 1


if __name__ == '__main__':
    sys.exit(main())
