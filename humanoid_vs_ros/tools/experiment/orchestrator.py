"""
``hvs-experiment NAME [--out DIR] [--in-process] [--list]``: run one experiment of the node graph.

Loads ``config/experiments/NAME.yaml`` (or a path to a YAML file), starts every node of its
``nodes`` section -- each in its own process (``python -m <module> --ros-args -r __node:=<name>
--params-file DIR/params/<name>.yaml``, like a launch file) or all in one executor with
``--in-process`` -- plus a rosbag2 recorder, on its own ROS_DOMAIN_ID (reserved with a lock so
parallel runs never clash) with discovery confined to this machine
(``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``). It prints progress, stops at the sim-time limit, on
convergence (``||e||`` below ``convergence_ratio`` of its initial value for ``convergence_hold``
seconds), at the wall-time limit or on Ctrl-C, and writes ``DIR/bag`` (readable whatever
happened) and ``DIR/metrics.json``. If a node dies it publishes zero ``/cmd_vel`` (stopping the
robot), reports which node died and why (exit status, signal, last log lines from
``DIR/logs/<name>.log``), restarts it if the experiment allows it, or stops the run.

Plugging in a node: give it an entry in :data:`REGISTRY` (or a ``module:`` key in the YAML). A
node module provides ``NODE`` (an rclpy Node class built as ``NODE(context=, name=,
cli_args=)``), ``SPECS`` (its :class:`~humanoid_vs_ros.ros.params.ParamSpec` tuple) and ``main``.
Its role decides what the orchestrator injects: a ``clock_master`` (the sim bridge, or
:mod:`humanoid_vs_ros.nodes.clock`) receives ``participants``, ``wait_for``, ``lockstep_mode``,
``tick_period``, ``ack_timeout`` and ``t_end``; a ``participant`` acknowledges every tick.
Exit codes: 0 finished or converged, 2 invalid experiment/parameter, 3 a node died, 130 Ctrl-C.
"""

import argparse
from dataclasses import dataclass, field
import importlib
import json
import os
from pathlib import Path
import signal
import subprocess
import sys
import time
from typing import Any

from humanoid_vs_ros.errors import InvalidParameterError
from humanoid_vs_ros.ros import params as hvs_params
from humanoid_vs_ros.ros.graph_env import reserve_domain_id
from humanoid_vs_ros.ros.metrics import compute_metrics
import numpy as np
import yaml


def _die_with_parent() -> None:
    """
    Ask Linux to SIGTERM this child when the orchestrator dies, even by SIGKILL.

    Without it a killed hvs-experiment leaves its nodes running forever (they have their own
    session so that Ctrl-C reaches only the orchestrator). No-op where prctl is unavailable.
    """
    try:
        import ctypes
        ctypes.CDLL(None, use_errno=True).prctl(1, int(signal.SIGTERM))  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass


#: entry name -> (module, role). Modules marked (later) are written from the other helpers' work.
REGISTRY = {
    'clock': ('humanoid_vs_ros.nodes.clock', 'clock_master'),
    'sim_bridge': ('humanoid_vs_ros.nodes.sim_bridge', 'clock_master'),                # (later)
    'walking_generator': ('humanoid_vs_ros.nodes.walking_generator', 'participant'),  # (later)
    'tracker': ('humanoid_vs_ros.nodes.tracker', 'participant'),                      # (later)
    'obstacle_detector': ('humanoid_vs_ros.nodes.obstacle_detector', 'participant'),  # (later)
    'servo_controller': ('humanoid_vs_ros.nodes.servo_controller', 'participant'),
    'arbiter': ('humanoid_vs_ros.nodes.arbiter', 'participant'),
    'twist_source': ('humanoid_vs_ros.nodes.twist_source', 'participant'),
    'fault_injector': ('humanoid_vs_ros.nodes.fault_injector', 'participant'),
    'recorder': ('humanoid_vs_ros.ros.bag_writer', 'recorder'),
}
ROLES = ('clock_master', 'participant', 'passive', 'recorder')
MONITOR_NAME = 'hvs_experiment'
EXIT_OK, EXIT_INVALID, EXIT_NODE_DIED, EXIT_INTERRUPTED = 0, 2, 3, 130

_EXPERIMENT_SPECS = (
    hvs_params.ParamSpec('description', 'str', 'one-line description'),
    hvs_params.ParamSpec('mode', 'str', 'clock mode', choices=('lockstep', 'realtime')),
    hvs_params.ParamSpec('tick_period', 'float', 'simulation tick', 's', low=0.0, high=1.0,
                         low_open=True),
    hvs_params.ParamSpec('duration', 'float', 'simulation-time limit', 's', low=0.0,
                         high=1e5, low_open=True),
    hvs_params.ParamSpec('wall_timeout', 'float', 'wall-time limit', 's', low=0.0, high=1e5,
                         low_open=True),
    hvs_params.ParamSpec('ack_timeout', 'float', 'lockstep ack timeout', 's', low=0.0,
                         high=60.0, low_open=True),
    hvs_params.ParamSpec('convergence_ratio', 'float', 'convergence threshold on ||e||/||e0||',
                         '-', low=0.0, high=1.0, low_open=True),
    hvs_params.ParamSpec('convergence_hold', 'float', 'time below the threshold to stop '
                         'early, 0 = never', 's', low=0.0, high=1e5),
    hvs_params.ParamSpec('record', 'str_list', 'extra "/topic:pkg/msg/Type" to record'),
)
_EXPERIMENT_DEFAULTS = {'description': '', 'mode': 'lockstep', 'tick_period': 0.01,
                        'duration': 10.0, 'wall_timeout': 600.0, 'ack_timeout': 1.0,
                        'convergence_ratio': 0.02, 'convergence_hold': 0.0, 'record': []}


@dataclass
class NodeSpec:
    """One node of an experiment."""

    name: str
    module: str
    role: str
    params: dict = field(default_factory=dict)
    required: bool = True
    restart: int = 0
    #: wall seconds between a death and the restart (launch's ``respawn_delay``)
    restart_delay: float = 0.0
    remap: dict = field(default_factory=dict)

    def remap_args(self) -> list[str]:
        """Return the ``-r from:=to`` ROS arguments of the ``remap:`` mapping."""
        out = []
        for src, dst in self.remap.items():
            out += ['-r', f'{src}:={dst}']
        return out


@dataclass
class ExperimentSpec:
    """A parsed and validated experiment file."""

    name: str
    settings: dict
    nodes: list


def experiments_dir() -> Path:
    """Return the directory of the packaged experiment files."""
    return hvs_params.find_config('experiments')


def resolve(name: str) -> Path:
    """Return the YAML path of experiment ``name`` (a name in config/experiments or a path)."""
    if name.endswith(('.yaml', '.yml')) or os.sep in name:
        return Path(name)
    return experiments_dir() / f'{name}.yaml'


def load_experiment(path: Path) -> ExperimentSpec:
    """
    Parse (``yaml.safe_load``, data only) and validate an experiment file.

    Raises InvalidParameterError naming the experiment key or node parameter that is wrong.
    """
    try:
        data = yaml.safe_load(Path(path).read_text(encoding='utf-8')) or {}
    except (OSError, yaml.YAMLError) as exc:
        raise InvalidParameterError(f'experiment file {path}: {exc}') from None
    if not isinstance(data, dict) or not isinstance(data.get('nodes'), dict):
        raise InvalidParameterError(f'{path}: needs a "nodes" mapping (and optional '
                                    f'"experiment" settings)')
    settings = dict(_EXPERIMENT_DEFAULTS)
    settings.update(data.get('experiment') or {})
    scene = settings.pop('scene', None) or {}
    if not isinstance(scene, dict):
        raise InvalidParameterError(f'{path}: experiment.scene must be a mapping')
    settings = hvs_params.validate_params(_EXPERIMENT_SPECS, settings, 'experiment')
    settings['scene'] = scene
    nodes = []
    for name, entry in data['nodes'].items():
        entry = entry or {}
        if not isinstance(entry, dict):
            raise InvalidParameterError(f'{path}: node {name!r} must be a mapping')
        key = entry.get('entry', name)
        module, role = REGISTRY.get(key, (entry.get('module'), entry.get('role', 'participant')))
        module = entry.get('module', module)
        role = entry.get('role', role)
        if module is None:
            raise InvalidParameterError(
                f'node {name!r}: unknown entry {key!r}; known: {sorted(REGISTRY)} '
                f'(or give "module:" and "role:")')
        if role not in ROLES:
            raise InvalidParameterError(f'node {name!r}: role {role!r} not in {list(ROLES)}')
        remap = entry.get('remap') or {}
        if not isinstance(remap, dict) or not all(
                isinstance(k, str) and isinstance(v, str) and k and v and ':=' not in k + v
                for k, v in remap.items()):
            raise InvalidParameterError(f'node {name!r}: remap must map topic names to topic '
                                        f'names, got {remap!r}')
        restart, delay = entry.get('restart', 0), entry.get('restart_delay', 0.0)
        if isinstance(restart, bool) or not isinstance(restart, int) or restart < 0:
            raise InvalidParameterError(f'node {name!r}: restart must be an integer >= 0 '
                                        f'(restarts allowed), got {restart!r}')
        if (isinstance(delay, bool) or not isinstance(delay, (int, float))
                or not 0.0 <= delay <= 600.0):
            raise InvalidParameterError(f'node {name!r}: restart_delay must be in [0, 600] s '
                                        f'(wall time before a restart), got {delay!r}')
        nodes.append(NodeSpec(name=name, module=module, role=role,
                              params=dict(entry.get('params') or {}),
                              required=bool(entry.get('required', True)),
                              restart=restart, restart_delay=float(delay), remap=dict(remap)))
    masters = [n.name for n in nodes if n.role == 'clock_master']
    if len(masters) != 1:
        raise InvalidParameterError(f'{path}: exactly one clock master (clock or sim_bridge) is '
                                    f'needed, got {masters}')
    if any(n.role == 'recorder' for n in nodes):
        raise InvalidParameterError(f'{path}: the recorder is added by hvs-experiment itself')
    return ExperimentSpec(name=Path(path).stem, settings=settings, nodes=nodes)


def _node_module(spec: NodeSpec):
    try:
        return importlib.import_module(spec.module)
    except ModuleNotFoundError as exc:
        if exc.name and spec.module.startswith(exc.name):
            raise InvalidParameterError(f'node {spec.name!r}: module {spec.module} is not '
                                        f'available in this build') from None
        raise


def prepare(spec: ExperimentSpec, out: Path) -> list:
    """
    Inject the orchestrator's parameters, validate every node's and write the params files.

    Returns the node list with the recorder appended. Files go to ``out/params/<name>.yaml``.
    """
    s = spec.settings
    nodes = list(spec.nodes)
    recorder_defaults = hvs_params.load_yaml_params(hvs_params.find_config('recorder.yaml'),
                                                    'recorder')
    topics = list(recorder_defaults['topics']) + [t for t in s['record'] if t]
    nodes.append(NodeSpec(name='recorder', module=REGISTRY['recorder'][0], role='recorder',
                          params={'out': str(out / 'bag'), 'topics': topics}))
    participants = [n.name for n in nodes if n.role == 'participant']
    (out / 'params').mkdir(parents=True, exist_ok=True)
    (out / 'logs').mkdir(exist_ok=True)
    for n in nodes:
        if n.role == 'participant':
            # first tick only once our writers reach the recorder (see ros/lockstep.py)
            n.params.setdefault('lockstep_await', ['recorder'])
        if n.role == 'clock_master':
            n.params.update({'participants': participants or [''], 'lockstep_mode': s['mode'],
                             'tick_period': s['tick_period'], 'ack_timeout': s['ack_timeout'],
                             'wait_for': ['recorder', MONITOR_NAME],
                             't_end': s['duration']})
        module = _node_module(n)
        specs = getattr(module, 'SPECS', None)
        values = dict(n.params)
        if specs is not None:
            values = hvs_params.validate_params(specs, values, n.name, require_all=False)
        values.setdefault('use_sim_time', n.role != 'clock_master')
        values = {k: v for k, v in values.items() if v != []}  # rcl cannot type empty lists
        hvs_params.dump_params_file(out / 'params' / f'{n.name}.yaml', n.name, values)
    return nodes


class _Monitor:
    """The orchestrator's own rclpy node: progress, convergence, zero /cmd_vel."""

    def __init__(self, context, settings: dict) -> None:
        from diagnostic_msgs.msg import DiagnosticStatus
        from geometry_msgs.msg import Twist
        from humanoid_vs_ros.ros.lockstep import LOCKSTEP_QOS
        import rclpy
        from rosgraph_msgs.msg import Clock
        from std_msgs.msg import Float64MultiArray, String
        self._twist = Twist
        self._string = String
        self.tbg_t0 = None
        self.node = rclpy.create_node(MONITOR_NAME, context=context)
        self.settings = settings
        self.sim_time = None
        self.first_tick_wall = None
        self.e0 = None
        self.e_norm = None
        self.below_since = None
        self.converged_at = None
        self.cmd_pub = self.node.create_publisher(Twist, '/cmd_vel', 10)
        self.node.create_subscription(Clock, '/clock', self._on_clock, LOCKSTEP_QOS)
        self.node.create_subscription(Float64MultiArray, '/vs/task_error', self._on_e, 10)
        self.node.create_subscription(DiagnosticStatus, '/vs/arbiter_status', self._on_arb, 10)
        from geometry_msgs.msg import TwistStamped
        self.node.create_subscription(TwistStamped, '/vs/camera_twist', self._on_twist, 100)
        self._tick_wall: dict[int, float] = {}
        from std_msgs.msg import Header
        self.acks: dict[str, float] = {}
        self.node.create_subscription(Header, '/lockstep/ack', self._on_ack, LOCKSTEP_QOS)
        self.latencies: list[float] = []
        self.config_pub = self.node.create_publisher(String, '/experiment/config', 10)

    def _on_ack(self, msg) -> None:
        self.acks[msg.frame_id.lstrip('/')] = msg.stamp.sec + msg.stamp.nanosec * 1e-9

    def _on_twist(self, msg) -> None:
        """Tick -> command latency: wall time from /clock t_k to the nu_c stamped t_k."""
        key = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        t_tick = self._tick_wall.pop(key, None)
        if t_tick is not None:
            self.latencies.append(time.monotonic() - t_tick)

    def _on_arb(self, msg) -> None:
        law = {kv.key: kv.value for kv in msg.values}.get('law')
        if self.tbg_t0 is None and law and law != 'stopped':
            self.tbg_t0 = self.sim_time

    def publish_config(self, config: dict) -> None:
        """Publish the run configuration as YAML on /experiment/config (recorded in the bag)."""
        self.config_pub.publish(self._string(data=yaml.safe_dump(config, sort_keys=False)))

    def _on_clock(self, msg) -> None:
        self.sim_time = msg.clock.sec + msg.clock.nanosec * 1e-9
        self._tick_wall[msg.clock.sec * 1_000_000_000 + msg.clock.nanosec] = time.monotonic()
        if len(self._tick_wall) > 1000:
            for k in sorted(self._tick_wall)[:500]:
                del self._tick_wall[k]
        if self.first_tick_wall is None:
            self.first_tick_wall = time.monotonic()

    def _on_e(self, msg) -> None:
        if not len(msg.data):
            self.e_norm, self.below_since = None, None
            return
        n = float(sum(x * x for x in msg.data) ** 0.5)
        if n != n:  # NaN
            return
        self.e_norm = n
        if self.e0 is None:
            self.e0 = n
        hold = self.settings['convergence_hold']
        if self.e0 > 0 and n <= self.settings['convergence_ratio'] * self.e0:
            if self.below_since is None:
                self.below_since = self.sim_time
            elif (hold > 0 and self.sim_time is not None
                  and self.sim_time - self.below_since >= hold):
                self.converged_at = self.converged_at or self.sim_time
        else:
            self.below_since = None

    def stop_robot(self) -> None:
        """Publish a zero /cmd_vel."""
        self.cmd_pub.publish(self._twist())


class Orchestrator:
    """Start, watch and stop the graph of one experiment (see module docstring)."""

    def __init__(self, spec: ExperimentSpec, out: Path, in_process: bool = False,
                 quiet: bool = False) -> None:
        """Prepare the output directory and parameter files (raises InvalidParameterError)."""
        self.spec = spec
        self.out = Path(out)
        if (self.out / 'bag').exists():
            raise InvalidParameterError(f'output {self.out / "bag"} exists already; choose '
                                        f'another --out')
        self.out.mkdir(parents=True, exist_ok=True)
        self.in_process = in_process
        self.quiet = quiet
        self.nodes = prepare(spec, self.out)
        self.failures: list[dict] = []
        self.restarts: dict[str, int] = {}
        self.procs: dict[str, subprocess.Popen] = {}
        #: node name -> monotonic time of its delayed restart
        self._due: dict[str, float] = {}
        self._interrupted = 0

    def _say(self, text: str) -> None:
        if not self.quiet:
            print(f'[hvs-experiment] {text}', flush=True)

    # --- processes ----------------------------------------------------------------------

    def _command(self, n: NodeSpec) -> list[str]:
        return [sys.executable, '-m', n.module, '--ros-args', '-r', f'__node:={n.name}',
                *n.remap_args(), '--params-file', str(self.out / 'params' / f'{n.name}.yaml')]

    def _spawn(self, n: NodeSpec) -> None:
        log = open(self.out / 'logs' / f'{n.name}.log', 'ab')
        self.procs[n.name] = subprocess.Popen(
            self._command(n), env=self.env, stdout=log, stderr=subprocess.STDOUT,
            stdin=subprocess.DEVNULL, start_new_session=True, preexec_fn=_die_with_parent)
        log.close()

    def _write_graph(self) -> None:
        """Write DIR/graph.json: domain id, node names and pids (rewritten on restarts)."""
        tmp = self.out / 'graph.json.tmp'
        tmp.write_text(json.dumps({'domain_id': self._domain_id,
                                   'pids': {k: p.pid for k, p in self.procs.items()},
                                   'restarts': self.restarts,
                                   'nodes': [n.name for n in self.nodes]}, indent=1))
        os.replace(tmp, self.out / 'graph.json')

    def _log_tail(self, name: str, lines: int = 6) -> str:
        path = self.out / 'logs' / f'{name}.log'
        try:
            text = path.read_text(errors='replace').strip().splitlines()
        except OSError:
            return ''
        return '\n'.join(text[-lines:])

    def _why(self, code: int) -> str:
        if code < 0:
            return f'killed by {signal.Signals(-code).name}'
        if code == 2:
            return 'invalid parameter (exit code 2)'
        return f'exit code {code}'

    def _check_children(self) -> bool:
        """Handle dead children; return False when the run must stop."""
        for n in self.nodes:
            proc = self.procs.get(n.name)
            if proc is None or proc.poll() is None:
                continue
            why = self._why(proc.returncode)
            tail = self._log_tail(n.name)
            self.monitor.stop_robot()
            self._say(f'node {n.name!r} died ({why}); zero /cmd_vel sent. Last log lines:\n'
                      + '\n'.join('    ' + line for line in tail.splitlines()))
            self.failures.append({'node': n.name, 'reason': why, 'returncode': proc.returncode,
                                  'sim_time_s': self.monitor.sim_time, 'log_tail': tail})
            del self.procs[n.name]
            if self.restarts.get(n.name, 0) < n.restart:
                self.restarts[n.name] = self.restarts.get(n.name, 0) + 1
                self._say(f'restarting {n.name!r} ({self.restarts[n.name]}/{n.restart})'
                          + (f' in {n.restart_delay:g} s' if n.restart_delay > 0 else ''))
                self._due[n.name] = time.monotonic() + n.restart_delay
            elif n.required or n.role in ('clock_master', 'recorder'):
                return False
        for n in self.nodes:
            if n.name in self._due and time.monotonic() >= self._due[n.name]:
                del self._due[n.name]
                self._spawn(n)
                self._write_graph()
        return True

    def _stop_children(self) -> None:
        order = [n for n in reversed(self.nodes) if n.role != 'recorder']
        order += [n for n in self.nodes if n.role == 'recorder']
        for group in (order[:-1], order[-1:]):
            for n in group:
                proc = self.procs.get(n.name)
                if proc is not None and proc.poll() is None:
                    proc.send_signal(signal.SIGINT)
            for n in group:
                proc = self.procs.get(n.name)
                if proc is None:
                    continue
                try:
                    proc.wait(timeout=10.0)
                except subprocess.TimeoutExpired:
                    self._say(f'{n.name!r} did not stop on SIGINT; killing it')
                    proc.kill()
                    proc.wait()
            if group and group[0].role != 'recorder':
                # the robot must stay stopped; let the recorder log the last zero commands
                for _ in range(3):
                    self.monitor.stop_robot()
                    self._spin(0.05)

    # --- main loop ----------------------------------------------------------------------

    def _spin(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while True:
            self.executor.spin_once(timeout_sec=max(0.0, min(0.02, end - time.monotonic())))
            if time.monotonic() >= end:
                return

    def _drain(self, t_last: float) -> None:
        """Let every participant finish (acknowledge) the last tick, at most ack_timeout."""
        names = [n.name for n in self.nodes if n.role == 'participant']
        end = time.monotonic() + self.spec.settings['ack_timeout']
        while time.monotonic() < end and not all(
                self.monitor.acks.get(n, -1.0) >= t_last - 1e-9 for n in names):
            self.executor.spin_once(timeout_sec=0.01)
        self._spin(0.05)

    def _on_sigint(self, signum, frame) -> None:
        self._interrupted += 1
        if self._interrupted > 1:
            for proc in self.procs.values():
                proc.kill()
            raise KeyboardInterrupt

    def run(self) -> int:
        """Run the experiment; return the exit code. metrics.json is written in every case."""
        from humanoid_vs_ros.ros.runner import make_executor
        import rclpy
        import rclpy.signals
        import rclpy.utilities
        s = self.spec.settings
        reservation = reserve_domain_id()
        self.env = reservation.env()
        self.env['PYTHONUNBUFFERED'] = '1'
        context = rclpy.Context()
        rclpy.init(context=context, domain_id=reservation.domain_id,
                   signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
        previous = signal.signal(signal.SIGINT, self._on_sigint)
        self.monitor = _Monitor(context, s)
        self.executor = make_executor(context)
        self.executor.add_node(self.monitor.node)
        inproc_nodes = []
        status, reason, code = 'finished', 'time limit', EXIT_OK
        wall0 = time.monotonic()
        try:
            self._say(f'experiment {self.spec.name!r}: {len(self.nodes)} nodes, '
                      f'{"one process" if self.in_process else "one process each"}, '
                      f'ROS_DOMAIN_ID={reservation.domain_id} (localhost only), out {self.out}')
            for n in self.nodes:
                if self.in_process:
                    module = _node_module(n)
                    pfile = str(self.out / 'params' / f'{n.name}.yaml')
                    node = module.NODE(context=context, name=n.name,
                                       cli_args=['--ros-args', *n.remap_args(),
                                                 '--params-file', pfile])
                    inproc_nodes.append(node)
                    self.executor.add_node(node)
                else:
                    self._spawn(n)
            self._domain_id = reservation.domain_id
            self._write_graph()
            last_print = 0.0
            config_sent = False
            while True:
                try:
                    self.executor.spin_once(timeout_sec=0.02)
                except Exception as exc:  # noqa: B902 - an in-process node raised
                    who = _node_of_traceback(exc)
                    self.monitor.stop_robot()
                    self.failures.append({'node': who, 'reason': repr(exc),
                                          'sim_time_s': self.monitor.sim_time})
                    self._say(f'node {who!r} raised {exc!r}; zero /cmd_vel sent')
                    status, reason, code = 'node_died', f'{who} raised', EXIT_NODE_DIED
                    break
                now = time.monotonic()
                if not self.in_process and not self._check_children():
                    status, reason, code = 'node_died', 'a required node died', EXIT_NODE_DIED
                    break
                if self._interrupted:
                    status, reason, code = 'interrupted', 'Ctrl-C', EXIT_INTERRUPTED
                    break
                t = self.monitor.sim_time
                if t is not None and not config_sent:
                    self.monitor.publish_config(self._run_config())
                    config_sent = True
                if t is not None and t >= s['duration'] - 1e-9:
                    self._drain(t)
                    break
                if self.monitor.converged_at is not None:
                    status, reason = 'converged', 'task error below threshold'
                    break
                if now - wall0 > s['wall_timeout']:
                    status, reason = 'timeout', 'wall-time limit'
                    break
                if now - last_print >= 1.0:
                    last_print = now
                    self._progress(now)
        finally:
            wall_end = self._wall_end = time.monotonic()
            self.monitor.stop_robot()
            self.monitor.publish_config(self._run_config())
            if self.in_process:
                # clock master first (no more ticks), then the others, the recorder last after
                # the final zero commands have reached it.
                roles = {n.name: n.role for n in self.nodes}
                order = sorted(inproc_nodes, key=lambda nd: {'clock_master': 0, 'recorder': 2}
                               .get(roles.get(nd.get_name()), 1))
                for node in order:
                    if roles.get(node.get_name()) == 'recorder':
                        for _ in range(3):
                            self.monitor.stop_robot()
                            self._spin(0.05)
                    self._shutdown_hook(node)
                self.executor.shutdown()
                for node in order:
                    node.destroy_node()
            else:
                self._stop_children()
            self.executor.shutdown()
            self.monitor.node.destroy_node()
            rclpy.utilities.try_shutdown(context=context)
            signal.signal(signal.SIGINT, previous)
            reservation.release()
        metrics = self._metrics(status, reason, wall_end - wall0)
        self._say(f'{status} ({reason}); bag {self.out / "bag"}; metrics '
                  f'{self.out / "metrics.json"}')
        if metrics.get('bag_error'):
            self._say(f'bag could not be read: {metrics["bag_error"]}')
        return code

    def _arbiter_params(self) -> dict:
        arb = next((n for n in self.nodes if n.module.endswith('.arbiter')), None)
        if arb is None:
            return {}
        defaults = hvs_params.load_yaml_params(hvs_params.find_config('arbiter.yaml'),
                                               'arbiter')
        return {**defaults, **hvs_params.load_yaml_params(
            self.out / 'params' / f'{arb.name}.yaml', arb.name)}

    def _run_config(self) -> dict:
        """Return the run configuration recorded on /experiment/config (read by hvs-figures)."""
        arb = self._arbiter_params()
        config = {'experiment': self.spec.name,
                  'settings': {k: v for k, v in self.spec.settings.items() if k != 'scene'},
                  'nodes': {n.name: {'module': n.module, 'role': n.role, 'params': n.params}
                            for n in self.nodes}}
        config.update(self.spec.settings.get('scene') or {})
        if arb:
            config['security_distance'] = arb.get('security_distance')
            t0 = self.monitor.tbg_t0
            if t0 is not None and arb.get('law') == 'tbg':
                config['tbg'] = {'t0': t0, 'tf': t0 + arb['tbg_duration'],
                                 'delta': arb.get('tbg_delta'), 'lambda0': arb.get('tbg_lambda0')}
        return config

    def _shutdown_hook(self, node) -> None:
        hook = getattr(node, 'on_shutdown', None)
        if hook is not None:
            try:
                hook()
            except Exception as exc:  # noqa: B902 - shutdown must complete
                self._say(f'{node.get_name()} on_shutdown failed: {exc!r}')

    def _progress(self, now: float) -> None:
        m = self.monitor
        if m.sim_time is None:
            self._say('waiting for /clock ...')
            return
        rtf = (m.sim_time / (now - m.first_tick_wall)) if now > m.first_tick_wall else 0.0
        if m.e_norm is None:
            e = '-'
        elif m.e0:
            e = f'{m.e_norm:.4g} ({100 * m.e_norm / m.e0:.1f} % of e0)'
        else:
            e = f'{m.e_norm:.4g}'
        alive = (len(self.nodes) if self.in_process
                 else sum(p.poll() is None for p in self.procs.values()))
        self._say(f't_sim={m.sim_time:7.2f}/{self.spec.settings["duration"]:g} s  |e|={e}  '
                  f'RTF={rtf:.2f}  nodes alive {alive}/{len(self.nodes)}')

    def _metrics(self, status: str, reason: str, wall: float) -> dict:
        """Write metrics.json: the core's run metrics (with ground truth) and graph stats."""
        arb = self._arbiter_params()
        metrics: dict[str, Any] = {'experiment': self.spec.name, 'status': status,
                                   'reason': reason, 'node_failures': self.failures,
                                   'restarts': self.restarts}
        t_first = self.monitor.first_tick_wall
        run_wall = (self._wall_end - t_first) if t_first else None
        try:
            metrics.update(compute_metrics(
                self.out / 'bag',
                tbg_duration=arb.get('tbg_duration') if arb.get('law') == 'tbg' else None,
                security_distance=arb.get('security_distance'),
                convergence_ratio=self.spec.settings['convergence_ratio']))
            from humanoid_vs_ros.analysis import metrics as run_metrics
            from humanoid_vs_ros.analysis.bag import load_bag
            rec = load_bag(self.out / 'bag')
            if rec.has('/ground_truth/odom'):
                metrics.update(run_metrics.compute_metrics(rec, wall_time_s=run_wall or 0.0))
        except Exception as exc:  # noqa: B902 - report instead of losing the run
            metrics['bag_error'] = repr(exc)
        lat = self.monitor.latencies
        metrics['tick_to_command_latency_ms'] = (
            {'median': 1e3 * float(np.median(lat)), 'p95': 1e3 * float(np.percentile(lat, 95)),
             'samples': len(lat)} if lat else None)
        sim = metrics.get('sim_time_s') or self.monitor.sim_time
        metrics['wall_time_s'] = wall
        metrics['real_time_factor'] = (sim / run_wall) if sim and run_wall else None
        clean = {k: (None if isinstance(v, float) and v != v else v) for k, v in metrics.items()}
        (self.out / 'metrics.json').write_text(json.dumps(clean, indent=1, default=str))
        return clean


def _node_of_traceback(exc: BaseException) -> str:
    """Return the name of the rclpy node whose method raised ``exc`` (or 'unknown')."""
    from rclpy.node import Node
    tb = exc.__traceback__
    name = 'unknown'
    while tb is not None:
        obj = tb.tb_frame.f_locals.get('self')
        if isinstance(obj, Node):
            name = obj.get_name()
        tb = tb.tb_next
    return name


def list_experiments() -> list[tuple[str, str]]:
    """Return (name, description) of every packaged experiment."""
    out = []
    for path in sorted(experiments_dir().glob('*.yaml')):
        try:
            desc = (yaml.safe_load(path.read_text()) or {}).get('experiment', {}).get(
                'description', '')
        except yaml.YAMLError:
            desc = '(invalid YAML)'
        out.append((path.stem, desc))
    return out


def main(argv=None) -> int:
    """Console script ``hvs-experiment``."""
    parser = argparse.ArgumentParser(prog='hvs-experiment', description=__doc__.split('\n')[1])
    parser.add_argument('name', nargs='?', help='experiment name (config/experiments) or path')
    parser.add_argument('--out', help='output directory (default runs/<name>_<time>)')
    parser.add_argument('--in-process', action='store_true', help='one executor, one process')
    parser.add_argument('--list', action='store_true', help='list the experiments and exit')
    args = parser.parse_args(argv)
    if args.list:
        for name, desc in list_experiments():
            print(f'{name:24s} {desc}')
        return EXIT_OK
    if not args.name:
        parser.error('NAME is required (or --list)')
    out = Path(args.out or f'runs/{Path(args.name).stem}_{time.strftime("%Y%m%d_%H%M%S")}')
    try:
        spec = load_experiment(resolve(args.name))
        orch = Orchestrator(spec, out, in_process=args.in_process)
    except InvalidParameterError as exc:
        print(f'hvs-experiment: {exc}', file=sys.stderr)
        return EXIT_INVALID
    return orch.run()


if __name__ == '__main__':
    sys.exit(main())
