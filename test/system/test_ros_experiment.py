"""Orchestrator: config validation, a killed node stops the robot and is reported, Ctrl-C."""

import json
import os
from pathlib import Path
import signal
import subprocess
import sys
import time

from geometry_msgs.msg import Twist
from humanoid_vs_ros.errors import InvalidParameterError
from humanoid_vs_ros.lockstep.barrier import wait_until
from humanoid_vs_ros.ros.executors import make_executor
from humanoid_vs_ros.ros.graph_env import isolate_this_process
from humanoid_vs_ros.tools.experiment import orchestrator
from humanoid_vs_ros.tools.experiment import spec as hx
import pytest
import rclpy
import rclpy.utilities
from rosbags.highlevel import AnyReader
from rosbags.typesys import get_typestore, Stores
from rosgraph_msgs.msg import Clock
import yaml

ROOT = Path(__file__).resolve().parents[2]


def _write(tmp_path, nodes, **settings):
    exp = {'experiment': {'description': 'test', 'duration': 1000.0, 'wall_timeout': 90.0,
                          **settings}, 'nodes': nodes}
    path = tmp_path / 'exp.yaml'
    path.write_text(yaml.safe_dump(exp))
    return path


WALK = {'clock': {'entry': 'clock'},
        'twist_source': {'params': {'twist': [0.05, 0.0, 0.0, 0.0, 0.0, 0.1]}},
        'arbiter': {'params': {'law': 'external', 'stale_timeout': 0.05}}}


def test_invalid_experiments_fail_before_starting_naming_the_problem(tmp_path):
    bad = dict(WALK, arbiter={'params': {'law': 'external', 'security_distance': -2.0}})
    spec = hx.load_experiment(_write(tmp_path, bad))
    with pytest.raises(InvalidParameterError, match=r"'arbiter\.security_distance'.*valid"):
        orchestrator.prepare(spec, tmp_path / 'o1')
    for bad in ({'restart': -1}, {'restart': 1.5}, {'restart': 1, 'restart_delay': -0.1},
                {'restart': 1, 'restart_delay': 'soon'}):
        with pytest.raises(InvalidParameterError, match=f"node 'twist_source': {list(bad)[-1]}"):
            hx.load_experiment(_write(tmp_path, dict(WALK, twist_source=dict(
                WALK['twist_source'], **bad))))
    with pytest.raises(InvalidParameterError, match='unknown entry'):
        hx.load_experiment(_write(tmp_path, dict(WALK, x={'entry': 'nope'})))
    with pytest.raises(InvalidParameterError, match="'experiment.duration'"):
        hx.load_experiment(_write(tmp_path, WALK, duration=-1.0))
    with pytest.raises(InvalidParameterError, match='exactly one clock master'):
        hx.load_experiment(_write(tmp_path, {'arbiter': {}}))
    spec = hx.load_experiment(_write(tmp_path, {'clock': {}, 'arbiter': {}, 'x': {
        'module': 'humanoid_vs_ros.nodes.not_written_yet', 'role': 'participant'}}))
    with pytest.raises(InvalidParameterError, match='not available in this build'):
        orchestrator.prepare(spec, tmp_path / 'o2')
    # every packaged experiment parses
    names = [n for n, _ in hx.list_experiments()]
    assert 'open_loop_walk' in names
    for n in names:
        hx.load_experiment(hx.resolve(n))


@pytest.fixture(scope='module')
def isolated():
    res = isolate_this_process()
    yield
    res.release()


class Observer:
    """A node in the orchestrator's domain watching /cmd_vel and /clock."""

    def __init__(self, domain_id):
        self.ctx = rclpy.Context()
        rclpy.init(context=self.ctx, domain_id=domain_id)
        self.node = rclpy.create_node('observer', context=self.ctx)
        self.ex = make_executor(self.ctx)
        self.ex.add_node(self.node)
        self.cmd = []
        self.t = None
        self.node.create_subscription(Twist, '/cmd_vel', lambda m: self.cmd.append(
            (m.linear.x, m.linear.y, m.angular.z)), 1000)
        self.node.create_subscription(Clock, '/clock', self._clock, 10)

    def _clock(self, m):
        self.t = m.clock.sec + m.clock.nanosec * 1e-9

    def close(self):
        self.ex.shutdown()
        self.node.destroy_node()
        rclpy.utilities.try_shutdown(context=self.ctx)


def _start(path, out, *extra):
    return subprocess.Popen([sys.executable, '-m', 'humanoid_vs_ros.tools.experiment', str(path),
                             '--out', str(out), *extra], cwd=ROOT, env=dict(os.environ),
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


def _graph(out, proc, timeout=60.0):
    end = time.monotonic() + timeout
    while not (out / 'graph.json').exists():
        assert proc.poll() is None, proc.stdout.read()
        assert time.monotonic() < end
        time.sleep(0.1)
    time.sleep(0.1)
    return json.loads((out / 'graph.json').read_text())


def _bag_cmds(out):
    with AnyReader([out / 'bag'], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as r:
        conns = [c for c in r.connections if c.topic == '/cmd_vel']
        return [r.deserialize(raw, c.msgtype).linear.x for c, _, raw in r.messages(conns)]


def test_killed_node_is_reported_and_cmd_vel_goes_to_zero(isolated, tmp_path):
    out = tmp_path / 'run'
    proc = _start(_write(tmp_path, WALK), out)
    obs = None
    try:
        graph = _graph(out, proc)
        obs = Observer(graph['domain_id'])
        assert wait_until(obs.ex, lambda: sum(c[0] == 0.05 for c in obs.cmd) >= 20, 60.0)
        os.kill(graph['pids']['arbiter'], signal.SIGKILL)
        text, _ = proc.communicate(timeout=60)
        assert proc.returncode == orchestrator.EXIT_NODE_DIED, text
        assert "node 'arbiter' died (killed by SIGKILL)" in text
        wait_until(obs.ex, lambda: False, 0.3)
        last_moving = max(i for i, c in enumerate(obs.cmd) if c != (0.0, 0.0, 0.0))
        assert obs.cmd[-1] == (0.0, 0.0, 0.0) and len(obs.cmd) > last_moving + 1
    finally:
        proc.kill()
        if obs is not None:
            obs.close()
    metrics = json.loads((out / 'metrics.json').read_text())
    assert metrics['status'] == 'node_died'
    assert metrics['node_failures'][0]['node'] == 'arbiter'
    assert metrics['node_failures'][0]['reason'] == 'killed by SIGKILL'
    assert metrics['last_cmd_vel'] == [0.0, 0.0, 0.0]
    cmds = _bag_cmds(out)
    assert 0.05 in cmds and cmds[-1] == 0.0


def test_in_process_run_stops_cleanly_on_ctrl_c_with_a_readable_bag(isolated, tmp_path):
    out = tmp_path / 'run2'
    proc = _start(_write(tmp_path, WALK), out, '--in-process')
    obs = None
    try:
        graph = _graph(out, proc)
        assert graph['pids'] == {}
        obs = Observer(graph['domain_id'])
        assert wait_until(obs.ex, lambda: obs.t is not None and obs.t >= 0.5, 60.0)
        proc.send_signal(signal.SIGINT)
        text, _ = proc.communicate(timeout=60)
        assert proc.returncode == orchestrator.EXIT_INTERRUPTED, text
    finally:
        proc.kill()
        if obs is not None:
            obs.close()
    metrics = json.loads((out / 'metrics.json').read_text())
    assert metrics['status'] == 'interrupted' and metrics['node_failures'] == []
    assert metrics['sim_time_s'] >= 0.5
    cmds = _bag_cmds(out)
    assert cmds.count(0.05) >= 40 and cmds[-1] == 0.0
    assert metrics['cmd_vel_count'] == len(cmds)


def test_killed_node_with_restart_is_restarted_and_the_run_goes_on(isolated, tmp_path):
    out = tmp_path / 'run3'
    # lockstep waits never give up: while the killed source is away (restart_delay 3 s wall)
    # no instant goes by without its ack, so simulation time stands still until the restarted
    # source acknowledges the re-sent /clock; then the walk goes on
    walk = dict(WALK, twist_source=dict(WALK['twist_source'], restart=1, restart_delay=3.0))
    proc = _start(_write(tmp_path, walk, ack_timeout=0.2), out)
    obs = None
    try:
        graph = _graph(out, proc)
        obs = Observer(graph['domain_id'])
        assert wait_until(obs.ex, lambda: sum(c[0] == 0.05 for c in obs.cmd) >= 10, 60.0)
        os.kill(graph['pids']['twist_source'], signal.SIGKILL)
        t_kill = time.monotonic()
        wait_until(obs.ex, lambda: False, 1.0)   # the kill has taken effect
        t_dead = obs.t
        seen = []

        def restarted():
            seen.append(obs.t)
            return json.loads((out / 'graph.json').read_text())['restarts'] == {
                'twist_source': 1}

        assert wait_until(obs.ex, restarted, 60.0)
        assert time.monotonic() - t_kill >= 3.0          # not spawned before restart_delay
        assert seen[-2] == t_dead                        # time stood still while it was away
        n_back = len(obs.cmd)
        assert wait_until(obs.ex, lambda: obs.t >= t_dead + 0.3
                          and any(c[0] == 0.05 for c in obs.cmd[n_back:]), 90.0)
        proc.send_signal(signal.SIGINT)
        text, _ = proc.communicate(timeout=60)
        assert proc.returncode == orchestrator.EXIT_INTERRUPTED, text
        assert "node 'twist_source' died (killed by SIGKILL)" in text
        assert "restarting 'twist_source' (1/1) in 3 s" in text
    finally:
        proc.kill()
        if obs is not None:
            obs.close()
    metrics = json.loads((out / 'metrics.json').read_text())
    assert metrics['restarts'] == {'twist_source': 1}
    assert metrics['node_failures'][0]['node'] == 'twist_source'


def _bag_twists(out):
    with AnyReader([out / 'bag'], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as r:
        conns = [c for c in r.connections if c.topic == '/vs/camera_twist']
        rows = []
        for c, _, raw in r.messages(conns):
            m = r.deserialize(raw, c.msgtype)
            rows.append((m.header.stamp.sec, m.header.stamp.nanosec, m.twist.linear.x,
                         m.twist.angular.z))
        return rows


def test_two_lockstep_runs_of_the_same_config_are_identical(isolated, tmp_path):
    # Determinism: lockstep waits never give up (metrics.json counts those that did: none).
    walk = dict(WALK, arbiter={'params': {'law': 'external', 'stale_timeout': 0.05,
                                          'upstream': ['twist_source'], 'ready_timeout': 1.0}})
    path = _write(tmp_path, walk, duration=1.0, ack_timeout=10.0)
    runs = []
    for k in range(2):
        out = tmp_path / f'det{k}'
        proc = _start(path, out, '--in-process')
        text, _ = proc.communicate(timeout=120)
        assert proc.returncode == 0, text
        m = json.loads((out / 'metrics.json').read_text())
        for key in ('wall_time_s', 'real_time_factor', 'tick_to_command_latency_ms',
                    'cpu_s_per_sim_s', 'load_average'):
            m.pop(key)
        assert m.pop('lockstep')['gave_up'] == 0   # its wall waits vary, none gave up
        runs.append((m, _bag_twists(out)))
    assert runs[0][0] == runs[1][0]
    assert runs[0][1] == runs[1][1]
    stamps = [(s, ns) for s, ns, _, _ in runs[0][1]]
    assert len(set(stamps)) == 101                      # one command per tick, t = 0 .. 1 s
    assert sum(vx == 0.05 for _, _, vx, _ in runs[0][1]) == 101


def test_nodes_exit_when_the_orchestrator_is_killed(isolated, tmp_path):
    """SIGKILL of hvs-experiment (no chance to clean up) must not leave its nodes running."""
    out = tmp_path / 'orphans'
    proc = _start(_write(tmp_path, WALK), out)
    try:
        pids = list(_graph(out, proc)['pids'].values())
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=30)
        deadline = time.monotonic() + 30.0
        alive = pids
        while alive and time.monotonic() < deadline:
            alive = [p for p in pids if _running(p)]
            time.sleep(0.2)
        assert not alive, f'nodes still running after the orchestrator died: {alive}'
    finally:
        proc.kill()


def _running(pid: int) -> bool:
    try:
        with open(f'/proc/{pid}/stat') as f:
            return f.read().split(')')[-1].split()[0] != 'Z'
    except FileNotFoundError:
        return False
