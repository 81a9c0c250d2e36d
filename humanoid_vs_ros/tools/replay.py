"""
``hvs-replay BAG [--params FILE] [--out DIR]``: re-run perception and control on a recorded run.

The bag of an ``hvs-experiment`` run is played back into a fresh node graph on its recorded
clock: the replay is the graph's clock master and, tick by tick (the recorded ``/clock``
grid), publishes every recorded input stamped at or before the tick -- head camera, depth and
fixed-camera images with their CameraInfo, ``/ground_truth/odom``, ``/odom`` -- as the raw CDR
bytes of the bag (``Publisher.publish(bytes)``), waits until every image has reached its
subscribers, publishes ``/clock`` and waits (lockstep) for every node's ack. The nodes are the
perception and control nodes of the recorded run (tracker, obstacle detector, servo controller,
arbiter; whatever of them the run had), built in-process with the run's recorded parameters
(``/experiment/config``) overridden by ``--params FILE`` (ROS 2 layout ``<node>:
ros__parameters: {...}``). Their outputs are recorded to ``DIR/bag`` (the default recorder
topics without the images), and the recomputed task error ``/vs/task_error`` is compared with
the recorded one.

Decisions:

* The reference image ``/vs/target_image`` is published once (transient_local) by the sim bridge
  and is not in the bag (the recorder's subscriptions are volatile). The replay renders it again
  exactly as the bridge did: the recorded scene, the robot standing at the recorded
  ``goal_pose``, the bridge's camera and encoding (same MuJoCo model and renderer, so the same
  pixels), unless the tracker has a ``target_image_file`` or ``desired_dots_px``.
* Comparison: the recorded and replayed task errors (one sample per processed image, 12 Hz)
  are paired in publication order when both have as many samples; otherwise samples match when
  their times differ by at most ``MATCH_WINDOW_S`` = 40 ms (half the shortest image gap, 80 ms),
  in order. The samples carry no stamp and their bag time is the recorder's clock, which lags in
  bursts on a loaded machine (seen: three samples of 0.75-0.92 s recorded within 5 ms at
  0.65 s), so nearest-time matching would pair neighbouring images. The report gives
  max_t ||e_replay(t) - e_recorded(t)|| and its RMS over the matched samples (the Euclidean norm
  of the 6-vector difference), with the numbers of unmatched samples on each side.
"""

import argparse
from dataclasses import asdict, dataclass
import json
import math
from pathlib import Path
import sys
import time

from humanoid_vs_ros.bags.reader import load_bag, messages, topic_types
from humanoid_vs_ros.config import defaults, dump_params_file, validate_params
from humanoid_vs_ros.errors import InvalidParameterError
import numpy as np
import yaml

#: Node modules re-run by the replay (perception, servo, arbiter), in pipeline order.
REPLAY_MODULES = ('humanoid_vs_ros.nodes.tracker', 'humanoid_vs_ros.nodes.obstacle_detector',
                  'humanoid_vs_ros.nodes.servo_controller', 'humanoid_vs_ros.nodes.arbiter')
#: Recorded inputs played back (topic -> message type).
INPUT_TOPICS = {
    '/camera/front/image_raw': 'sensor_msgs/msg/Image',
    '/camera/front/camera_info': 'sensor_msgs/msg/CameraInfo',
    '/camera/depth/image_raw': 'sensor_msgs/msg/Image',
    '/camera/depth/camera_info': 'sensor_msgs/msg/CameraInfo',
    '/fixed_camera/image_raw': 'sensor_msgs/msg/Image',
    '/fixed_camera/camera_info': 'sensor_msgs/msg/CameraInfo',
    '/ground_truth/odom': 'nav_msgs/msg/Odometry',
    '/ground_truth/target': 'geometry_msgs/msg/PoseStamped',
    '/ground_truth/obstacles': 'geometry_msgs/msg/PoseArray',
    '/cop': 'geometry_msgs/msg/PointStamped',
    '/wpg/support_foot': 'geometry_msgs/msg/PointStamped',
    '/odom': 'nav_msgs/msg/Odometry',
}
MATCH_WINDOW_S = 0.04
REPLAY_MASTER = 'hvs_replay'


@dataclass(frozen=True)
class ReplayReport:
    """
    Recomputed against recorded task error.

    Fields: ``bag`` and ``out`` paths, ``nodes`` re-run, ``matched`` sample count,
    ``unmatched_recorded`` / ``unmatched_replayed`` counts, ``lost_disagreements`` (matched
    samples lost on one side only), ``max_error`` and ``rms_error``
    (max and RMS over matched times of ||e_replay - e_recorded||, task-error units),
    ``max_recorded_norm`` (max ||e_recorded||, for scale), ``ticks`` played,
    ``lockstep_timeouts`` (the logged lockstep stalls: waits never give up) and ``wall_time_s``.
    """

    bag: str
    out: str
    nodes: list
    matched: int
    unmatched_recorded: int
    unmatched_replayed: int
    lost_disagreements: int
    max_error: float
    rms_error: float
    max_recorded_norm: float
    ticks: int
    lockstep_timeouts: int
    wall_time_s: float


def compare_task_errors(t_rec, e_rec, t_rep, e_rep, window: float = MATCH_WINDOW_S) -> dict:
    """
    Align the recorded and replayed task errors in order and measure their difference.

    ``t_rec`` (N,), ``e_rec`` (N, 6), ``t_rep`` (M,), ``e_rep`` (M, 6); NaN rows are "target
    lost" samples. Both series come in publication order (one sample per processed image): with
    as many samples on both sides they are paired in that order (the bag times of these
    unstamped messages are the recorders' clocks, which lag in bursts on a loaded machine, so
    they are not trusted); otherwise they are aligned monotonically (two pointers): samples i
    and j match when their times differ by at most ``window``, else the earlier one is unmatched.
    Returns ``matched``, ``unmatched_recorded``, ``unmatched_replayed``,
    ``lost_disagreements`` (matched pairs where one side is lost and the other not),
    ``max_error`` and ``rms_error`` of ||e_rep - e_rec|| over matched pairs that are finite on
    both sides (NaN when there is none).
    """
    t_rec, t_rep = np.asarray(t_rec, float), np.asarray(t_rep, float)
    e_rec = np.asarray(e_rec, float).reshape(len(t_rec), -1)
    e_rep = np.asarray(e_rep, float).reshape(len(t_rep), -1)
    i = j = matched = lost = 0
    diffs = []
    same_count = len(t_rec) == len(t_rep)
    while i < len(t_rec) and j < len(t_rep):
        if same_count or abs(t_rec[i] - t_rep[j]) <= window:
            a_ok, b_ok = bool(np.all(np.isfinite(e_rec[i]))), bool(np.all(np.isfinite(e_rep[j])))
            if a_ok and b_ok:
                diffs.append(float(np.linalg.norm(e_rep[j] - e_rec[i])))
            elif a_ok != b_ok:
                lost += 1
            matched += 1
            i, j = i + 1, j + 1
        elif t_rec[i] < t_rep[j]:
            i += 1
        else:
            j += 1
    d = np.asarray(diffs)
    return {'matched': matched, 'unmatched_recorded': len(t_rec) - matched,
            'unmatched_replayed': len(t_rep) - matched, 'lost_disagreements': lost,
            'max_error': float(d.max()) if len(d) else float('nan'),
            'rms_error': float(np.sqrt(np.mean(d ** 2))) if len(d) else float('nan')}


def compare_bags(recorded_bag, replayed_bag) -> dict:
    """
    Return :func:`compare_task_errors` of two bags' ``/vs/task_error``, + ``max_recorded_norm``.

    ``max_recorded_norm`` is max ||e_recorded|| over finite samples (the scale of the errors).
    """
    def series(path):
        rec = load_bag(path, topics=('/vs/task_error',))
        s = rec.get('/vs/task_error') if rec.has('/vs/task_error') else None
        if s is None or s.data.shape[1] != 6:
            return np.zeros(0), np.zeros((0, 6))
        return s.t, s.data

    tr, er = series(recorded_bag)
    tp, ep = series(replayed_bag)
    out = compare_task_errors(tr, er, tp, ep)
    norms = np.linalg.norm(er, axis=1)
    norms = norms[np.isfinite(norms)]
    out['max_recorded_norm'] = float(norms.max()) if len(norms) else math.nan
    return out


def load_overrides(path) -> dict:
    """Return {node: {param: value}} of a ROS 2 params file (``<node>: ros__parameters:``)."""
    try:
        data = yaml.safe_load(Path(path).read_text(encoding='utf-8')) or {}
    except (OSError, yaml.YAMLError) as exc:
        raise InvalidParameterError(f'--params {path}: {exc}') from None
    if not isinstance(data, dict):
        raise InvalidParameterError(f'--params {path}: expected "<node>: ros__parameters: {{}}"')
    out = {}
    for node, body in data.items():
        if not isinstance(body, dict) or not isinstance(body.get('ros__parameters'), dict):
            raise InvalidParameterError(f'--params {path}: node {node!r} needs a '
                                        f'"ros__parameters" mapping')
        out[str(node).lstrip('/')] = dict(body['ros__parameters'])
    return out


def replay_nodes(config: dict, overrides: dict | None = None) -> list:
    """
    Return [(name, module, params)] of the recorded run's perception / control nodes.

    ``config`` is the run configuration of ``/experiment/config``; ``overrides`` {node: params}
    replace recorded values. Raises InvalidParameterError if the bag has no such node, or an
    override names a node that is not replayed.
    """
    nodes = (config or {}).get('nodes') or {}
    chosen = [(name, spec['module'], dict(spec.get('params') or {}))
              for name, spec in nodes.items() if spec.get('module') in REPLAY_MODULES]
    if not chosen:
        raise InvalidParameterError('the bag has no /experiment/config naming tracker, '
                                    'servo_controller, obstacle_detector or arbiter nodes')
    chosen.sort(key=lambda n: REPLAY_MODULES.index(n[1]))
    names = {n for n, _, _ in chosen}
    for node, values in (overrides or {}).items():
        if node not in names:
            raise InvalidParameterError(f'--params names node {node!r}; replayed nodes: '
                                        f'{sorted(names)}')
        for name, _, params in chosen:
            if name == node:
                params.update(values)
    return chosen


def render_target_image(config: dict):
    """
    Render the reference image the sim bridge published, or return None if there was none.

    The same function as the bridge's (:func:`humanoid_vs_ros.sim.target_view.render_target_view`,
    after the same warm-up) with the recorded scene, ``goal_pose``, view and encoding. Returns a
    sensor_msgs/Image.
    """
    from humanoid_vs_ros.nodes import sim_bridge
    from humanoid_vs_ros.robot.profiles import load_profile
    from humanoid_vs_ros.ros import conversions as msgs
    from humanoid_vs_ros.ros.interfaces import FRAMES
    from humanoid_vs_ros.sim.simulator import RobotSim
    from humanoid_vs_ros.sim.target_view import render_target_view
    bridge = ((config.get('nodes') or {}).get('sim_bridge') or {}).get('params') or {}
    p = {**defaults(sim_bridge.SPECS), **bridge}
    if p['target_view'] == 'none':
        return None
    profile = load_profile(p['robot'])
    sim = RobotSim(p['scene'], cameras=tuple(sim_bridge.sim_cameras(profile).values()),
                   profile=profile)
    try:
        sim.warmup()
        image = render_target_view(sim, p['goal_pose'], p['target_view'], p['image_encoding'])
    finally:
        sim.close()
    key = 'front' if p['target_view'] == 'head' else 'fixed'
    return msgs.numpy_to_image(image, p['image_encoding'], 0.0, FRAMES[key])


def _stamp_ns(msg) -> int | None:
    h = getattr(msg, 'header', None)
    return None if h is None else int(h.stamp.sec) * 1_000_000_000 + int(h.stamp.nanosec)


class _BagStream:
    """The recorded inputs in bag order, as (stamp_ns, topic, raw CDR bytes)."""

    def __init__(self, bag: Path, topics) -> None:
        self.types = {t: m for t, m in topic_types(bag).items() if t in topics}
        self._it = self._read(bag, topics)
        self._next = None
        self._advance()

    def _read(self, bag: Path, topics):
        for m in messages(bag, topics):
            stamp = _stamp_ns(m.msg)
            yield (m.t_bag_ns if stamp is None else stamp, m.topic, bytes(m.raw))

    def _advance(self) -> None:
        self._next = next(self._it, None)

    def until(self, t_ns: int) -> list:
        """Pop every message stamped at or before ``t_ns`` (in bag order)."""
        out = []
        while self._next is not None and self._next[0] <= t_ns:
            out.append(self._next)
            self._advance()
        return out

    def close(self) -> None:
        """Close the reader."""
        self._it.close()


def _clock_grid(bag: Path) -> np.ndarray:
    """Return the recorded /clock times (s), sorted and unique."""
    rec = load_bag(bag, topics=('/clock',))
    if not rec.has('/clock'):
        raise InvalidParameterError(f'{bag}: no /clock in the bag; nothing to replay on')
    return np.unique(rec.get('/clock').data[:, 0])


def replay(bag, out, overrides: dict | None = None, ack_timeout: float = 2.0,
           quiet: bool = False) -> ReplayReport:
    """
    Play ``bag`` back into the recorded run's perception/control nodes; return the comparison.

    Writes ``out/bag`` (the replayed outputs), ``out/params/<node>.yaml`` and
    ``out/replay.json``. Raises InvalidParameterError for a bag that cannot be replayed.
    """
    import importlib

    from humanoid_vs_ros.lockstep.barrier import (LockstepClock, SCHEDULE_PARAM, schedule_table,
                                                  wait_until)
    from humanoid_vs_ros.nodes.recorder import DEFAULT_TOPICS, RecorderNode
    from humanoid_vs_ros.ros import fastdds
    from humanoid_vs_ros.ros.graph_env import reserve_domain_id
    from humanoid_vs_ros.ros.interfaces import message_class, TARGET_QOS
    from humanoid_vs_ros.ros.process import tune_process
    import rclpy
    from rclpy.duration import Duration
    from rclpy.executors import SingleThreadedExecutor
    import rclpy.signals
    import rclpy.utilities
    from sensor_msgs.msg import Image
    from std_msgs.msg import String

    bag, out = Path(bag), Path(out)
    if not (bag / 'metadata.yaml').exists():
        raise InvalidParameterError(f'{bag} is not a rosbag2 directory (no metadata.yaml)')
    if (out / 'bag').exists():
        raise InvalidParameterError(f'output {out / "bag"} exists already; choose another --out')
    say = (lambda s: None) if quiet else (lambda s: print(f'[hvs-replay] {s}', flush=True))
    original = load_bag(bag)
    nodes = replay_nodes(original.config, overrides)
    grid = _clock_grid(bag)
    names = [n for n, _, _ in nodes]
    table = {}
    for name, _, params in nodes:
        # first tick once matched with the replayed nodes (the run's other nodes are absent);
        # each is due at its recorded instants (the recorded lockstep schedule table)
        params['lockstep_await'] = [x for x in names if x != name] + ['recorder']
        table = table or schedule_table(params.get(SCHEDULE_PARAM))
    schedules = {k: v for k, v in table.items() if k in names}
    if schedules:
        period = next(iter(schedules.values())).period_ns * 1e-9
    else:
        period = float(np.median(np.diff(grid))) if len(grid) > 1 else 0.01
    (out / 'params').mkdir(parents=True, exist_ok=True)
    specs_files = []
    for name, module_name, params in nodes:
        module = importlib.import_module(module_name)
        values = validate_params(module.SPECS, params, name, require_all=False)
        values['use_sim_time'] = True
        values = {k: v for k, v in values.items() if v != []}
        path = out / 'params' / f'{name}.yaml'
        dump_params_file(path, name, values)
        specs_files.append((name, module, path))
    tracker_params = next((p for _, m, p in nodes if m.endswith('.tracker')), None)
    target = None
    if tracker_params is not None and not tracker_params.get('target_image_file') \
            and not tracker_params.get('desired_dots_px'):
        target = render_target_image(original.config)
    extra = ['/vs/correspondences:std_msgs/msg/Float64MultiArray',
             '/vs/tracker_status:diagnostic_msgs/msg/DiagnosticStatus',
             '/obstacle/status:diagnostic_msgs/msg/DiagnosticStatus']
    topics = [t for t in DEFAULT_TOPICS if not t.endswith('/Image')] + extra
    rec_params = out / 'params' / 'recorder.yaml'
    dump_params_file(rec_params, 'recorder', {'out': str(out / 'bag'), 'topics': topics,
                                              'use_sim_time': True})
    reservation = reserve_domain_id()
    context = rclpy.Context()
    tune_process()
    fastdds.use_profile(writer_heartbeat=True)  # the replay is the clock master
    rclpy.init(context=context, domain_id=reservation.domain_id,
               signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
    executor = SingleThreadedExecutor(context=context)
    built = []
    stream = _BagStream(bag, INPUT_TOPICS)
    wall0 = time.monotonic()
    clock = None
    try:
        master = rclpy.create_node(REPLAY_MASTER, context=context)
        executor.add_node(master)
        pubs = {topic: master.create_publisher(message_class(mtype), topic, 5)
                for topic, mtype in stream.types.items()}
        config_pub = master.create_publisher(String, '/experiment/config', 10)
        target_pub = None
        if target is not None:
            topic = tracker_params.get('target_image_topic') or '/vs/target_image'
            target_pub = master.create_publisher(Image, topic, TARGET_QOS)
            target_pub.publish(target)
        for name, module, path in specs_files:
            node = module.NODE(context=context, name=name,
                               cli_args=['--ros-args', '--params-file', str(path)])
            built.append(node)
            executor.add_node(node)
        recorder = RecorderNode(context=context, name='recorder',
                                cli_args=['--ros-args', '--params-file', str(rec_params)])
        built.append(recorder)
        executor.add_node(recorder)

        def on_tick(t: float) -> bool:
            t_ns = int(round(t * 1e9))
            sent = set()
            for _, topic, raw in stream.until(t_ns):
                pubs[topic].publish(raw)
                sent.add(topic)
            for topic in sent:
                if INPUT_TOPICS[topic].endswith(('/Image', '/CameraInfo')):
                    pubs[topic].wait_for_all_acked(Duration(seconds=0.5))
            return True

        participants = [name for name, _, _ in specs_files]
        clock = LockstepClock(master, period, on_tick, participants=participants,
                              mode='lockstep', ack_timeout=ack_timeout,
                              t_start=grid[0], t_end=grid[-1] + 1e-6, schedules=schedules)
        if not wait_until(executor, lambda: not clock.missing_peers(['recorder']), 30.0):
            raise InvalidParameterError('replay graph did not come up: '
                                        f'{clock.missing_peers(["recorder"])} not on /clock')
        executor.spin_once(timeout_sec=0.1)
        replay_config = dict(original.config)
        replay_config['replay_of'] = str(bag)
        replay_config['replay_overrides'] = overrides or {}
        config_pub.publish(String(data=yaml.safe_dump(replay_config, sort_keys=False)))
        clock.start()
        last = time.monotonic()
        while not clock.finished:
            executor.spin_once(timeout_sec=0.02)
            if time.monotonic() - last > 5.0:
                last = time.monotonic()
                say(f't_sim = {clock.time or 0.0:.2f} / {grid[-1]:.2f} s')
        end = time.monotonic() + ack_timeout
        while time.monotonic() < end and not clock.all_acked():
            executor.spin_once(timeout_sec=0.01)
        for _ in range(10):
            executor.spin_once(timeout_sec=0.01)
        config_pub.publish(String(data=yaml.safe_dump(replay_config, sort_keys=False)))
        for _ in range(5):
            executor.spin_once(timeout_sec=0.01)
    finally:
        stream.close()
        for node in reversed(built):
            hook = getattr(node, 'on_shutdown', None)
            if hook is not None:
                hook()
            executor.remove_node(node)
            node.destroy_node()
        executor.shutdown()
        rclpy.utilities.try_shutdown(context=context)
        reservation.release()
    wall = time.monotonic() - wall0
    cmp = compare_bags(bag, out / 'bag')
    report = ReplayReport(
        bag=str(bag), out=str(out), nodes=[n for n, _, _ in nodes],
        ticks=clock.ticks if clock else 0, lockstep_timeouts=clock.stalls if clock else 0,
        wall_time_s=wall, **cmp)
    (out / 'replay.json').write_text(json.dumps(asdict(report), indent=1))
    say(f'replayed {report.ticks} ticks in {wall:.1f} s; task error vs recorded: max '
        f'{report.max_error:.3g}, RMS {report.rms_error:.3g} over {report.matched} samples '
        f'({report.unmatched_recorded} recorded / {report.unmatched_replayed} replayed '
        f'unmatched)')
    return report


def main(argv=None) -> int:
    """Console script ``hvs-replay BAG [--params FILE] [--out DIR] [--tolerance E]``."""
    parser = argparse.ArgumentParser(prog='hvs-replay', description=__doc__.split('\n')[1])
    parser.add_argument('bag', type=Path, help='rosbag2 directory of an hvs-experiment run')
    parser.add_argument('--params', type=Path, default=None,
                        help='ROS 2 params file overriding the recorded node parameters')
    parser.add_argument('--out', type=Path, default=None,
                        help='output directory (default: <bag>_replay_<time> beside the bag)')
    parser.add_argument('--tolerance', type=float, default=None,
                        help='exit 1 if the max task-error difference exceeds this')
    args = parser.parse_args(argv)
    out = args.out or args.bag.parent / f'replay_{time.strftime("%Y%m%d_%H%M%S")}'
    try:
        overrides = load_overrides(args.params) if args.params else None
        report = replay(args.bag, out, overrides)
    except InvalidParameterError as exc:
        print(f'hvs-replay: {exc}', file=sys.stderr)
        return 2
    print(json.dumps(asdict(report), indent=1))
    if args.tolerance is not None and not report.max_error <= args.tolerance:
        return 1
    return 0


if __name__ == '__main__':
    sys.exit(main())
