"""
Lockstep determinism under load: two runs of one experiment started together on the same cores.

Each run is its own ``hvs-experiment`` process tree (one process per node, its own ROS domain),
so the two compete for the CPU and every wait of one is stretched by the other. The check is
independent of the code under test: the recorded ``/cmd_vel`` and ``/vs/task_error`` messages
are read back from the two bags (serialized bytes, bag order) and must be identical, and each
run's metrics.json must report no lockstep wait that gave up.
"""

import json
import os
from pathlib import Path
import subprocess
import sys

from humanoid_vs_ros.bags.reader import messages
import pytest

SHORT = 's51_ibvs_eye_in_hand_short'


def _stream(bag: Path, topic: str) -> list[bytes]:
    return [bytes(m.raw) for m in messages(bag, [topic], deserialize=False)]


def _strip_trailing_zero_twists(raw: list[bytes]) -> list[bytes]:
    """Drop the zero commands the orchestrator sends after the run (wall-timed, any count)."""
    zero = None
    for i in range(len(raw) - 1, -1, -1):
        if raw[i][4:] == bytes(len(raw[i]) - 4):  # 4-byte CDR header, then six 0.0 doubles
            zero = i
        else:
            break
    return raw if zero is None else raw[:zero]


@pytest.mark.slow
@pytest.mark.parametrize('latency, processes', [(0, 'per_node'), (1, 'per_node'), (0, 'shared'),
                                                (0, 'single')])
def test_two_runs_started_together_give_identical_commands_and_task_errors(
        tmp_path, latency, processes):
    # the zero-latency and the pipelined perception; one process per node, the light nodes
    # sharing one process, and every node in one process
    env = dict(os.environ)
    cmd = [sys.executable, '-m', 'humanoid_vs_ros.tools.experiment.cli', SHORT,
           '--set', f'experiment.perception_latency={latency}',
           f'experiment.processes={processes}', '--out']
    procs = [subprocess.Popen(cmd + [str(tmp_path / n)], env=env, stdout=subprocess.DEVNULL,
                              stderr=subprocess.STDOUT) for n in ('a', 'b')]
    codes = [p.wait(timeout=1800) for p in procs]
    assert codes == [0, 0]
    metrics = [json.loads((tmp_path / n / 'metrics.json').read_text()) for n in ('a', 'b')]
    for m in metrics:
        assert m['status'] in ('finished', 'converged'), m['status']
        assert m['lockstep']['gave_up'] == 0, m['lockstep']
    bags = [tmp_path / n / 'bag' for n in ('a', 'b')]
    errors = [_stream(b, '/vs/task_error') for b in bags]
    assert len(errors[0]) > 10
    assert errors[0] == errors[1]
    cmds = [_strip_trailing_zero_twists(_stream(b, '/cmd_vel')) for b in bags]
    assert len(cmds[0]) > 10
    assert cmds[0] == cmds[1]


def test_one_process_per_node_and_one_process_for_all_record_the_same_bag(tmp_path):
    # hvs-sweep and hvs-reproduce run every node in one process (processes: single) for the
    # bag that one process per node records: images, commands, task, odometry, byte for byte
    topics = ('/camera/front/image_raw', '/vs/overlay', '/vs/task_error', '/vs/task',
              '/vs/homography', '/ground_truth/odom', '/wpg/com', '/joint_states/batch')
    bags = {}
    for layout in ('per_node', 'single'):
        out = tmp_path / layout
        cmd = [sys.executable, '-m', 'humanoid_vs_ros.tools.experiment.cli', SHORT, '--set',
               f'experiment.processes={layout}', '--out', str(out)]
        run = subprocess.run(cmd, capture_output=True, text=True, timeout=1800)
        assert run.returncode == 0, run.stderr[-3000:]
        assert 'leaked' not in run.stdout + run.stderr      # no binding outlives its node
        metrics = json.loads((out / 'metrics.json').read_text())
        assert metrics['lockstep']['gave_up'] == 0, metrics['lockstep']
        bags[layout] = out / 'bag'
    assert set(json.loads((tmp_path / 'single' / 'metrics.json').read_text())
               ['cpu_s_per_sim_s']) == {'hvs_experiment', 'total'}     # one process
    for topic in topics:
        a, b = (_stream(bags[k], topic) for k in ('per_node', 'single'))
        assert len(a) > 10, topic
        assert a == b, topic
    a, b = (_strip_trailing_zero_twists(_stream(bags[k], '/cmd_vel')) for k in bags)
    assert len(a) > 10 and a == b
