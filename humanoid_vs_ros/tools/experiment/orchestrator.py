"""
The orchestrator of ``hvs-experiment``: start, watch and stop the node graph of one experiment.

Every node of the experiment -- each in its own process (``python -m <module> --ros-args -r
__node:=<name> --params-file DIR/params/<name>.yaml``, like a launch file), the light ones
together in one process with ``processes: shared`` (:func:`process_units`,
:mod:`~humanoid_vs_ros.tools.experiment.container`), or all in one executor with
``in_process`` -- plus a rosbag2 recorder, on its own ROS_DOMAIN_ID (reserved with a lock so
parallel runs never clash) with discovery confined to this machine
(``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``). It prints progress, stops at the sim-time limit, on
convergence (``||e||`` below ``convergence_ratio`` of its initial value for ``convergence_hold``
seconds), at the wall-time limit or on Ctrl-C, and writes ``DIR/bag`` (readable up to the last
flush after Ctrl-C, a SIGKILL of any node or a full disk) and ``DIR/metrics.json``. If a node
dies it publishes zero ``/cmd_vel`` (stopping the robot), reports which node died and why (exit
status, signal, last log lines from ``DIR/logs/<name>.log``, the process's name), restarts it if
the experiment allows it (a shared process: if every node in it allows it), or stops the run.

Plugging in a node: give it an entry in :data:`~humanoid_vs_ros.tools.experiment.spec.REGISTRY`
(or ``module:`` and ``role:`` in the YAML). A node module provides ``NODE`` (an rclpy Node class
built as ``NODE(context=, name=, cli_args=)``), ``SPECS`` (its
:class:`~humanoid_vs_ros.config.ParamSpec` tuple) and ``main``. Its role decides what the
orchestrator injects: a ``clock_master`` receives ``participants``, ``wait_for``,
``lockstep_mode``, ``tick_period``, ``ack_timeout`` and ``t_end``; a ``participant``
acknowledges every tick.
Exit codes: 0 finished or converged, 2 invalid experiment/parameter, 3 a node died or failed (also
while stopping: e.g. the recorder on a full disk, whose ``[FATAL]`` line names the file system;
``metrics.json`` then says ``node_died`` and the node in ``node_failures``), 4 the lockstep
stalled (no new tick for ``stall_timeout`` wall seconds), 5 ``metrics.json`` could not be
written, 130 Ctrl-C. ``metrics.json`` says
how many lockstep waits were logged and given up (``lockstep``: a run with ``gave_up`` > 0 is
not deterministic), the CPU seconds per simulated second of every process and the load average.
"""

import importlib
import json
import os
from pathlib import Path
import signal
import subprocess
import sys
import time
from typing import Any

from humanoid_vs_ros.analysis.metrics import compute_metrics, METRIC_TOPICS
from humanoid_vs_ros.bags.files import describe_filesystem
from humanoid_vs_ros.bags.reader import load_bag
from humanoid_vs_ros.config import defaults, dump_params_file, load_yaml_params, spec_table
from humanoid_vs_ros.config import validate_params
from humanoid_vs_ros.errors import InvalidParameterError
from humanoid_vs_ros.lockstep.barrier import format_schedule_table, schedule_table
from humanoid_vs_ros.lockstep.schedule import EVERY_TICK, resolve_schedules
from humanoid_vs_ros.lockstep.ticker import AUTO
from humanoid_vs_ros.nodes import recorder
from humanoid_vs_ros.ros import fastdds
from humanoid_vs_ros.ros.executors import make_executor
from humanoid_vs_ros.ros.graph_env import reserve_domain_id
from humanoid_vs_ros.ros.interfaces import batch_topic, BATCHED, SCENE
from humanoid_vs_ros.ros.process import (freeze_startup_objects, thaw_startup_objects,
                                         tune_process)
from humanoid_vs_ros.ros.runner import EXIT_NODE_FAILED, NodeFailure
from humanoid_vs_ros.tools.experiment.monitor import Monitor, MONITOR_NAME
from humanoid_vs_ros.tools.experiment.spec import ExperimentSpec, NodeSpec, REGISTRY, write_scene
from humanoid_vs_ros.tools.experiment.spec import OWN_PROCESS_MODULES, SHARED_PROCESS
from humanoid_vs_ros.tools.lifetime import die_with_parent
import numpy as np
import rclpy
from rclpy.node import Node
import rclpy.signals
import rclpy.utilities

EXIT_OK, EXIT_INVALID, EXIT_NODE_DIED, EXIT_STALLED, EXIT_INTERRUPTED = 0, 2, 3, 4, 130
EXIT_OUTPUT = 5


def process_cpu_s(pid: int) -> float | None:
    """Return the CPU time (user + system, s) of process ``pid`` so far (None if unreadable)."""
    try:
        with open(f'/proc/{pid}/stat', encoding='ascii') as f:
            fields = f.read().rsplit(')', 1)[1].split()
    except (OSError, IndexError):
        return None
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def node_module(spec: NodeSpec):
    """Import a node's module; InvalidParameterError if it is not part of this build."""
    try:
        return importlib.import_module(spec.module)
    except ModuleNotFoundError as exc:
        if exc.name and spec.module.startswith(exc.name):
            raise InvalidParameterError(f'node {spec.name!r}: module {spec.module} is not '
                                        f'available in this build') from None
        raise


def _full_params(module, values: dict) -> dict:
    """Return a node's validated values over its specs' defaults."""
    specs = getattr(module, 'SPECS', None)
    return {**(defaults(specs) if specs is not None else {}), **values}


def lockstep_schedule(spec: ExperimentSpec, nodes: list, values: dict) -> dict[str, str]:
    """
    Return ``{participant: schedule text}`` of the experiment.

    The rules are those of :mod:`humanoid_vs_ros.lockstep.schedule`; ``values`` maps node names
    to their validated parameters. A participant whose module has no ``tick_on`` parameter is due
    at every tick.
    """
    master = next(n for n in nodes if n.role == 'clock_master')
    mp = _full_params(node_module(master), values[master.name])
    rate_params = getattr(node_module(master), 'RATE_PARAMS', {})
    cameras = {k: float(mp.get(v, 0.0)) for k, v in rate_params.items()}
    tick_on, sources = {}, {}
    for n in nodes:
        if n.role != 'participant':
            continue
        module = node_module(n)
        p = _full_params(module, values[n.name])
        items = list(p.get('tick_on') or [EVERY_TICK])
        if spec.settings['timing'] == 'every_tick':
            items = [EVERY_TICK]
        if AUTO in items:
            fn = getattr(module, 'default_tick_on', None)
            auto = fn(p) if fn is not None else [EVERY_TICK]
            items = [i for i in items if i != AUTO] + list(auto)
        tick_on[n.name] = items
        if p.get('command_source') and p.get('tick_source', 'clock') == 'clock':
            sources[n.name] = p['command_source']
    return resolve_schedules(tick_on, cameras, sources)


def prepare(spec: ExperimentSpec, out: Path) -> list:
    """
    Inject the orchestrator's parameters, validate every node's and write the params files.

    Returns the node list with the recorder appended. Files go to ``out/params/<name>.yaml``
    (and a derived scene to ``out/scene.yaml``). Without ``record_images`` the recorder skips
    every ``sensor_msgs/msg/Image`` topic and a node's ``overlay`` defaults to false, without
    ``record_scene`` ``/vs/scene`` (the markers are then not built at all: their publishers build
    them only for a subscriber). The
    participants and the clock master get the lockstep schedule table (:func:`lockstep_schedule`)
    and the clock mode; each participant's first tick waits until its publishers have matched the
    readers of every other lockstep node (``lockstep_await``).
    """
    s = spec.settings
    write_scene(spec, out)
    nodes = list(spec.nodes)
    topics = list(recorder.DEFAULT_TOPICS) + [t for t in s['record'] if t]
    if not s['record_images']:
        topics = [t for t in topics if not t.endswith(':sensor_msgs/msg/Image')]
    if not s['record_scene']:
        topics = [t for t in topics if not t.startswith(SCENE + ':')]
    # a recorded high-rate topic is recorded with its batch (every tick's sample)
    bases = {t.split(':', 1)[0] for t in topics}
    topics += [f'{batch_topic(b)}:{m}' for b, m in BATCHED.items()
               if b in bases and batch_topic(b) not in bases]
    nodes.append(NodeSpec(name='recorder', module=REGISTRY['recorder'][0], role='recorder',
                          params={'out': str(out / 'bag'), 'topics': topics,
                                  'storage': s['storage']}))
    participants = [n.name for n in nodes if n.role == 'participant']
    lockstep_nodes = [n.name for n in nodes if n.role in ('participant', 'clock_master',
                                                          'recorder')]
    walking = any(n.module.endswith('.walking_generator') for n in nodes)
    _scene_security_distance(nodes)
    (out / 'params').mkdir(parents=True, exist_ok=True)
    (out / 'logs').mkdir(exist_ok=True)
    values = {}
    for n in nodes:
        if n.role == 'participant':
            # first tick only once our writers reach every reader (see lockstep/barrier.py)
            n.params.setdefault('lockstep_await', [x for x in lockstep_nodes if x != n.name])
            n.params['lockstep_mode'] = s['mode']
        module = node_module(n)
        specs = getattr(module, 'SPECS', None)
        table = spec_table(specs) if specs is not None else {}
        if n.role == 'participant' and 'latency_frames' in table:
            n.params.setdefault('latency_frames', s['perception_latency'])
        if 'overlay' in table and not s['record_images']:
            # nobody records it: no overlay, nor its inputs (/vs/task_error, /vs/tbg) taken
            n.params.setdefault('overlay', False)
        if n.role == 'participant' and 'trajectory_chunk' in table \
                and s['timing'] == 'every_tick':
            n.params.setdefault('trajectory_chunk', False)
        if n.role == 'clock_master':
            n.params.update({'participants': participants or [''], 'lockstep_mode': s['mode'],
                             'tick_period': s['tick_period'], 'ack_timeout': s['ack_timeout'],
                             'wait_for': ['recorder', MONITOR_NAME],
                             't_end': s['duration']})
            if 'await_joint_targets' in table:
                # the physics waits for the targets of each tick only if someone sends them
                n.params.setdefault('await_joint_targets', walking)
        v = dict(n.params)
        if specs is not None:
            v = validate_params(specs, v, n.name, require_all=False)
        values[n.name] = v
    table = format_schedule_table(s['tick_period'], lockstep_schedule(spec, nodes, values))
    for n in nodes:
        v = values[n.name]
        if n.role in ('participant', 'clock_master'):
            v['lockstep_schedule'] = table
            n.params['lockstep_schedule'] = table
        v.setdefault('use_sim_time', n.role != 'clock_master')
        v = {k: x for k, x in v.items() if x != []}  # rcl cannot type empty lists
        dump_params_file(out / 'params' / f'{n.name}.yaml', n.name, v)
    return nodes


def _scene_security_distance(nodes: list) -> None:
    """Give the sim bridge the arbiter's d_s (when it avoids obstacles) for /vs/scene."""
    arb = next((n for n in nodes if n.module.endswith('.arbiter')), None)
    if arb is None:
        return
    values = {**defaults(node_module(arb).SPECS), **arb.params}
    if values.get('obstacle_mode', 'none') == 'none':
        return
    for n in nodes:
        if n.module.endswith('.sim_bridge'):
            n.params.setdefault('security_distance', values['security_distance'])


def process_units(processes: str, nodes: list) -> dict[str, list]:
    """
    Return {process name: its nodes, in order} of a ``processes`` layout (PROCESS_LAYOUTS).

    ``per_node``: every node is a process named after it. ``shared``: the clock master and the
    nodes of :data:`~humanoid_vs_ros.tools.experiment.spec.OWN_PROCESS_MODULES` keep their own;
    every other node (servo controller, arbiter, walking generator, twist source, recorder...)
    runs in the one process :data:`~humanoid_vs_ros.tools.experiment.spec.SHARED_PROCESS`, with
    the recorder last (it stops last). Decision: the light nodes are one chain in the lockstep
    (servo, arbiter, walking generator run one after the other), so one thread serves them
    without delaying the tick, and the messages between them stay in the process. ``single``:
    every node in the orchestrator's process (named as its monitor, ``hvs_experiment``).
    """
    if processes == 'single':
        return {MONITOR_NAME: sorted(nodes, key=lambda n: n.role == 'recorder')}
    units: dict[str, list] = {}
    for n in nodes:
        own = (processes == 'per_node' or n.role == 'clock_master'
               or n.module in OWN_PROCESS_MODULES)
        units.setdefault(n.name if own else SHARED_PROCESS, []).append(n)
    for members in units.values():
        members.sort(key=lambda n: n.role == 'recorder')
    return units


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
        #: every node in this process, one executor (``--in-process`` or ``processes: single``)
        self.in_process = in_process or spec.settings['processes'] == 'single'
        self.quiet = quiet
        self.nodes = prepare(spec, self.out)
        #: process name -> its nodes (:func:`process_units`)
        self.units = process_units('single' if self.in_process else spec.settings['processes'],
                                   self.nodes)
        self._unit_of = {n.name: u for u, members in self.units.items() for n in members}
        self.failures: list[dict] = []
        self.restarts: dict[str, int] = {}
        self.procs: dict[str, subprocess.Popen] = {}
        #: process name -> monotonic time of its delayed restart
        self._due: dict[str, float] = {}
        self._interrupted = 0
        #: CPU seconds per process (node name, or this process) at the first tick and the end
        self._cpu0: dict[str, float] = {}
        self._cpu1: dict[str, float] = {}
        self._sim0: float | None = None
        self._stop_reason = ''
        #: failures found while stopping (a node's error exit, a recorder's last flush)
        self._late: list[dict] = []
        self._output_error = ''

    def _say(self, text: str) -> None:
        if not self.quiet:
            print(f'[hvs-experiment] {text}', flush=True)

    # --- processes ----------------------------------------------------------------------

    def _ros_args(self, n: NodeSpec) -> list[str]:
        return ['--ros-args', '-r', f'__node:={n.name}', *n.remap_args(), '--params-file',
                str(self.out / 'params' / f'{n.name}.yaml')]

    def _command(self, unit: str) -> list[str]:
        members = self.units[unit]
        if len(members) == 1 and members[0].name == unit:
            return [sys.executable, '-m', members[0].module, *self._ros_args(members[0])]
        nodes = [[n.module, n.name, self._ros_args(n)] for n in members]
        return [sys.executable, '-m', 'humanoid_vs_ros.tools.experiment.container',
                json.dumps(nodes)]

    def _spawn(self, unit: str) -> None:
        log = open(self.out / 'logs' / f'{unit}.log', 'ab')
        self.procs[unit] = subprocess.Popen(
            self._command(unit), env=self.env, stdout=log, stderr=subprocess.STDOUT,
            stdin=subprocess.DEVNULL, start_new_session=True,
            preexec_fn=die_with_parent('hvs-experiment'))
        log.close()

    def _cpu_snapshot(self) -> dict[str, float]:
        """Return the CPU seconds used so far by every node process and by this process."""
        out = {MONITOR_NAME: process_cpu_s(os.getpid()) or 0.0}
        for name, proc in self.procs.items():
            cpu = process_cpu_s(proc.pid)
            if cpu is not None:
                out[name] = cpu
        return out

    def cpu_per_sim_second(self) -> dict[str, float]:
        """
        Return each process's CPU seconds per simulated second from the first tick to the end.

        Keys are the process names (the node names, or ``control`` for the shared process) and
        ``hvs_experiment`` (this process: the monitor, and with ``in_process`` every node);
        ``total`` sums them. CPU time, unlike wall time, hardly
        depends on what else runs on the machine.
        """
        sim = (self.monitor.sim_time or 0.0) - (self._sim0 or 0.0)
        if not self._cpu1 or sim <= 0:
            return {}
        out = {k: (v - self._cpu0.get(k, 0.0)) / sim for k, v in self._cpu1.items()}
        out['total'] = sum(out.values())
        return out

    def _write_graph(self) -> None:
        """Write DIR/graph.json: domain, nodes, processes and pids (rewritten on restarts)."""
        tmp = self.out / 'graph.json.tmp'
        pids = {n.name: self.procs[self._unit_of[n.name]].pid for n in self.nodes
                if self._unit_of[n.name] in self.procs}
        tmp.write_text(json.dumps({'domain_id': self._domain_id, 'pids': pids,
                                   'restarts': self.restarts,
                                   'nodes': [n.name for n in self.nodes],
                                   'processes': {u: [n.name for n in m]
                                                 for u, m in self.units.items()}}, indent=1))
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
        if code == EXIT_NODE_FAILED:
            return f'failed (exit code {code})'
        return f'exit code {code}'

    def _fatal_line(self, name: str) -> str:
        """Return the node's own last ``[FATAL] <why>`` line (ros.runner), or ''."""
        for line in reversed(self._log_tail(name, 40).splitlines()):
            if line.startswith('[FATAL] ') and not line.startswith('[FATAL] ['):
                return line[len('[FATAL] '):]
        return ''

    def _failure(self, unit: str, returncode: int) -> dict:
        """Record and report a process that ended on its own or with an error; return the entry."""
        names = ', '.join(n.name for n in self.units[unit])
        what = f'node {unit!r}' if names == unit else f'process {unit!r} ({names})'
        why = self._why(returncode)
        tail = self._log_tail(unit)
        fatal = self._fatal_line(unit)
        entry = {'node': unit, 'reason': why + (f': {fatal}' if fatal else ''),
                 'returncode': returncode, 'sim_time_s': self.monitor.sim_time,
                 'log_tail': tail}
        self.failures.append(entry)
        self._say(f'{what} died ({entry["reason"]}); zero /cmd_vel sent. Last log '
                  'lines:\n' + '\n'.join('    ' + line for line in tail.splitlines()))
        return entry

    def _check_children(self) -> bool:
        """Handle dead children; return False when the run must stop."""
        for unit, members in self.units.items():
            proc = self.procs.get(unit)
            if proc is None or proc.poll() is None:
                continue
            self.monitor.stop_robot()
            entry = self._failure(unit, proc.returncode)
            del self.procs[unit]
            budget = min(n.restart for n in members)
            delay = max(n.restart_delay for n in members)
            if self.restarts.get(unit, 0) < budget:
                self.restarts[unit] = self.restarts.get(unit, 0) + 1
                self._say(f'restarting {unit!r} ({self.restarts[unit]}/{budget})'
                          + (f' in {delay:g} s' if delay > 0 else ''))
                self._due[unit] = time.monotonic() + delay
            elif any(n.required or n.role in ('clock_master', 'recorder') for n in members):
                self._stop_reason = f'{unit} died: {entry["reason"]}'
                return False
        for unit in self.units:
            if unit in self._due and time.monotonic() >= self._due[unit]:
                del self._due[unit]
                self._spawn(unit)
                self._write_graph()
        return True

    def _stop_children(self) -> None:
        """Stop every process (SIGINT, the recorder's last); one that exits with an error fails."""
        last = [u for u, m in self.units.items() if any(n.role == 'recorder' for n in m)]
        order = [u for u in reversed(list(self.units)) if u not in last] + last
        for group in (order[:-1], order[-1:]):
            for unit in group:
                proc = self.procs.get(unit)
                if proc is not None and proc.poll() is None:
                    proc.send_signal(signal.SIGINT)
            for unit in group:
                proc = self.procs.get(unit)
                if proc is None:
                    continue
                try:
                    proc.wait(timeout=10.0)
                except subprocess.TimeoutExpired:
                    self._say(f'{unit!r} did not stop on SIGINT; killing it')
                    proc.kill()
                    proc.wait()
                if proc.returncode > 0:     # it failed (also in its shutdown: a full disk)
                    self._late.append(self._failure(unit, proc.returncode))
            if group and group[0] not in last:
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
        """Let every participant acknowledge its last instant (at most ack_timeout)."""
        table = {}
        master = next(n for n in self.nodes if n.role == 'clock_master')
        table = schedule_table(master.params.get('lockstep_schedule'))
        t_ns = int(round(t_last * 1e9))
        last = {}
        for n in self.nodes:
            if n.role == 'participant':
                s = table[n.name].latest_due(t_ns) if n.name in table else t_ns
                last[n.name] = -1.0 if s is None else s * 1e-9
        end = time.monotonic() + self.spec.settings['ack_timeout']
        while time.monotonic() < end and not all(
                self.monitor.acks.get(n, -1.0) >= t - 1e-9 for n, t in last.items()):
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
        s = self.spec.settings
        reservation = reserve_domain_id()
        self.env = reservation.env()
        self.env['PYTHONUNBUFFERED'] = '1'
        context = rclpy.Context()
        # the writer heartbeat for the in-process nodes (all share this process's profile)
        tune_process(child_env=self.env)
        fastdds.use_profile(writer_heartbeat=True)
        rclpy.init(context=context, domain_id=reservation.domain_id,
                   signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
        previous = signal.signal(signal.SIGINT, self._on_sigint)
        self.monitor = Monitor(context, s)
        self.executor = make_executor(context)
        self.executor.add_node(self.monitor.node)
        inproc_nodes = []
        status, reason, code = 'finished', 'time limit', EXIT_OK
        wall0 = time.monotonic()
        try:
            layout = ('one process' if self.in_process else 'one process each'
                      if len(self.units) == len(self.nodes) else f'{len(self.units)} processes')
            self._say(f'experiment {self.spec.name!r}: {len(self.nodes)} nodes, {layout}, '
                      f'ROS_DOMAIN_ID={reservation.domain_id} (localhost only), out {self.out}')
            for n in self.nodes:
                if self.in_process:
                    module = node_module(n)
                    pfile = str(self.out / 'params' / f'{n.name}.yaml')
                    node = module.NODE(context=context, name=n.name,
                                       cli_args=['--ros-args', *n.remap_args(),
                                                 '--params-file', pfile])
                    inproc_nodes.append(node)
                    self.executor.add_node(node)
                elif self._unit_of[n.name] not in self.procs:
                    self._spawn(self._unit_of[n.name])
            self._domain_id = reservation.domain_id
            self._write_graph()
            freeze_startup_objects()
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
                    status, reason, code = 'node_died', f'{who} raised: {exc}', EXIT_NODE_DIED
                    break
                now = time.monotonic()
                if not self._cpu0 and self.monitor.sim_time is not None:
                    self._cpu0, self._sim0 = self._cpu_snapshot(), self.monitor.sim_time
                if not self.in_process and not self._check_children():
                    status, reason, code = 'node_died', self._stop_reason, EXIT_NODE_DIED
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
                if now - (self.monitor.last_tick_wall or wall0) > s['stall_timeout']:
                    self._say(f'no new tick for {s["stall_timeout"]:g} s (lockstep stalled: '
                              f'{self.monitor.events[-1][2] if self.monitor.events else "?"})')
                    status, reason, code = 'stalled', 'lockstep stalled', EXIT_STALLED
                    break
                if now - last_print >= 1.0:
                    last_print = now
                    self._progress(now)
        finally:
            wall_end = self._wall_end = time.monotonic()
            self._cpu1 = self._cpu_snapshot()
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
                inproc_nodes.clear()
                order = node = None        # no reference left: the collector frees them
                thaw_startup_objects()
            else:
                self._stop_children()
            self.executor.shutdown()
            self.monitor.node.destroy_node()
            rclpy.utilities.try_shutdown(context=context)
            signal.signal(signal.SIGINT, previous)
            reservation.release()
        if self._late and code in (EXIT_OK, EXIT_STALLED):
            status, code = 'node_died', EXIT_NODE_DIED
            reason = '; '.join(f'{f["node"]} {f["reason"]}' for f in self._late)
        metrics = self._metrics(status, reason, wall_end - wall0)
        self._say(f'{status} ({reason}); bag {self.out / "bag"}; metrics '
                  f'{self.out / "metrics.json"}')
        if metrics.get('bag_error'):
            self._say(f'bag could not be read: {metrics["bag_error"]}')
        if self._output_error:
            self._say(self._output_error)
            code = code or EXIT_OUTPUT
        return code

    def _arbiter_params(self) -> dict:
        arb = next((n for n in self.nodes if n.module.endswith('.arbiter')), None)
        if arb is None:
            return {}
        return {**defaults(node_module(arb).SPECS),
                **load_yaml_params(self.out / 'params' / f'{arb.name}.yaml', arb.name)}

    def _run_config(self) -> dict:
        """Return the run configuration recorded on /experiment/config (read by hvs-figures)."""
        arb = self._arbiter_params()
        config = {'experiment': self.spec.name,
                  'settings': dict(self.spec.settings),
                  'nodes': {n.name: {'module': n.module, 'role': n.role, 'params': n.params}
                            for n in self.nodes}}
        config.update(self.spec.geometry)
        if self.spec.overrides:
            config['overrides'] = dict(self.spec.overrides)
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
            except NodeFailure as exc:
                entry = {'node': node.get_name(), 'reason': f'failed: {exc}',
                         'sim_time_s': self.monitor.sim_time}
                self.failures.append(entry)
                self._late.append(entry)
                self._say(f'node {node.get_name()!r} failed: {exc}')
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
                 else sum(len(self.units[u]) for u, p in self.procs.items() if p.poll() is None))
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
                load_bag(self.out / 'bag', METRIC_TOPICS), wall_time_s=run_wall or 0.0,
                security_distance=arb.get('security_distance'),
                convergence_ratio=self.spec.settings['convergence_ratio']))
        except Exception as exc:  # noqa: B902 - report instead of losing the run
            metrics['bag_error'] = repr(exc)
        lat = self.monitor.latencies
        metrics['tick_to_command_latency_ms'] = (
            {'median': 1e3 * float(np.median(lat)), 'p95': 1e3 * float(np.percentile(lat, 95)),
             'samples': len(lat)} if lat else None)
        sim = metrics.get('sim_time_s') or self.monitor.sim_time
        metrics['wall_time_s'] = wall
        metrics['real_time_factor'] = (sim / run_wall) if sim and run_wall else None
        metrics['cpu_s_per_sim_s'] = self.cpu_per_sim_second()
        metrics['lockstep'] = self.monitor.lockstep_summary()
        metrics['load_average'] = list(os.getloadavg())
        clean = {k: (None if isinstance(v, float) and v != v else v) for k, v in metrics.items()}
        try:
            (self.out / 'metrics.json').write_text(json.dumps(clean, indent=1, default=str))
        except OSError as exc:
            self._output_error = (f'metrics.json could not be written: {exc.strerror or exc} '
                                  f'on {describe_filesystem(self.out)}')
        return clean


def _node_of_traceback(exc: BaseException) -> str:
    """Return the name of the rclpy node whose method raised ``exc`` (or 'unknown')."""
    tb = exc.__traceback__
    name = 'unknown'
    while tb is not None:
        obj = tb.tb_frame.f_locals.get('self')
        if isinstance(obj, Node):
            name = obj.get_name()
        tb = tb.tb_next
    return name
