"""
Fast subset of the fault matrix, real hvs-experiment subprocesses on the short §5.1 run.

Target loss and recovery + a NaN twist from a foreign publisher (one 2 s run), Ctrl-C in the middle
with a readable bag, an invalid parameter failing at start-up. The checks read the bag with
:func:`humanoid_vs_ros.bags.reader.load_bag` (sim time of the latest /clock), a second path
independent of hvs-faults' own rosbags scan.
"""

import json
import math

from humanoid_vs_ros.bags.reader import load_bag
from humanoid_vs_ros.tools import fault_matrix as fm
import numpy as np
import pytest

LOSS = (0.4, 0.8)      # start, duration of the total loss [s]
NAN = (1.5, 0.3)       # start, duration of the foreign NaN /cmd_vel [s]
FRAME_RATE = 12.0      # head camera of the short run [Hz]


@pytest.fixture(scope='module')
def loss_run(tmp_path_factory):
    case = fm.Case('fast_loss_nan', 'total loss 0.4-1.2 s, NaN /cmd_vel 1.5-1.8 s',
                   faults=({'type': 'total_loss', 'start': LOSS[0], 'duration': LOSS[1]},
                           {'type': 'malformed', 'what': 'nan_twist', 'start': NAN[0],
                            'duration': NAN[1]}),
                   nan_exempt=('/cmd_vel',), duration=2.2)
    out = tmp_path_factory.mktemp('faults')
    row = fm.run_case(case, out)
    return row, out / case.name / 'run'


def test_target_loss_stops_the_robot_and_recovers(loss_run):
    """Zero /cmd_vel while the target is lost, the task comes back after, one log line."""
    row, run = loss_run
    assert row['survived'], row
    rec = load_bag(run / 'bag')
    e = rec.get('/vs/task_error')
    lost = np.isnan(e.data).all(axis=1)     # empty task error rows (load_bag pads with NaN)
    # Before the tracker's first homography the task is empty too (start-up, slower under load):
    # the fault's loss is the first empty row after the task has been valid.
    t_valid = e.t[~lost].min()
    t_first_lost = e.t[lost & (e.t > t_valid)].min()
    # the first blank frame (12 Hz), used one declared perception latency later
    latency = rec.config['settings']['perception_latency'] / FRAME_RATE
    assert LOSS[0] - 1e-6 <= t_first_lost <= LOSS[0] + 1.0 / FRAME_RATE + latency + 1e-6
    assert (~lost[e.t > LOSS[0] + LOSS[1] + 0.2 + latency]).all()        # the target is back
    cmd = rec.get('/cmd_vel')
    during = (cmd.t > t_first_lost + 0.011) & (cmd.t < LOSS[0] + LOSS[1])
    # the arbiter runs at least at the walking generator's 10 Hz re-plans
    assert during.sum() >= 10 * (LOSS[0] + LOSS[1] - t_first_lost) - 2
    assert np.all(cmd.data[during] == 0.0)
    after = (cmd.t > LOSS[0] + LOSS[1] + 0.1) & (cmd.t < NAN[0])
    assert np.any(np.abs(cmd.data[after]) > 0.0)               # the walk resumed
    log = (run / 'logs' / 'fault_injector.log').read_text()
    assert sum('FAULT START' in ln and 'total_loss' in ln for ln in log.splitlines()) == 1


def test_nan_twist_from_a_foreign_publisher(loss_run):
    """A NaN /cmd_vel reached the bag, yet the walking outputs stay finite and nobody fell."""
    row, run = loss_run
    rec = load_bag(run / 'bag')
    cmd = rec.get('/cmd_vel')
    assert np.isnan(cmd.data).any()                            # the fault did happen
    for topic in ('/wpg/com', '/wpg/zmp', '/ground_truth/odom'):
        assert np.isfinite(rec.get(topic).data).all(), topic
    odom = rec.get('/ground_truth/odom').data
    assert odom[:, 2].min() > odom[0, 2] - 0.05                 # torso height kept: no fall
    metrics = json.loads((run / 'metrics.json').read_text())
    assert metrics['fell'] is False and not metrics['node_failures']


def test_ctrl_c_leaves_a_readable_bag(tmp_path):
    """SIGINT to hvs-experiment at t = 0.6 s: exit 130, bag readable up to it, robot stopped."""
    case = fm.Case('fast_ctrl_c', 'SIGINT at 0.6 s', action='sigint', action_at=0.6,
                   duration=3.0)
    row = fm.run_case(case, tmp_path)
    assert row['exit_code'] == 130 and row['survived'], row
    rec = load_bag(tmp_path / case.name / 'run' / 'bag')
    t_clock = rec.get('/clock').data[:, 0]
    assert 0.6 - 0.2 <= t_clock.max() < 3.0
    assert np.all(np.diff(t_clock) > 0)                        # complete: no tick missing
    assert np.allclose(np.diff(t_clock), 0.01, atol=1e-6)
    assert np.all(rec.get('/cmd_vel').data[-1] == 0.0)        # last command: stop
    metrics = json.loads((tmp_path / case.name / 'run' / 'metrics.json').read_text())
    assert metrics['status'] == 'interrupted' and 'bag_error' not in metrics


def test_invalid_parameter_fails_at_start_up(tmp_path):
    """tbg_duration = -1 s: exit 2 before anything starts, the message names it and its range."""
    row = fm.run_case(fm.CASES_BY_NAME['invalid_param'], tmp_path)
    assert row['exit_code'] == 2 and row['survived'], row
    assert 'tbg_duration' in row['notes'] and '(0, 3600] s' in row['notes']
    assert not (tmp_path / 'invalid_param' / 'run' / 'bag').exists()
    assert math.isfinite(row['wall_time_s'])
