"""
The §5.2.1 eye-to-hand run on the multi-rate lockstep (45 s of sim time): slow, not by default.

Checks with ground truth read from the bag (rosbags, not metrics.json): the packaged experiment
runs multi-rate (no ``timing: every_tick``), the robot converges at tf: its position within 2 %
of the start distance from tf + 2 s on, within 0.01 m at the end, the recorded task error within
2 % of its first value from tf + 3 s on, and it does not fall.
"""

from pathlib import Path

from humanoid_vs_ros.ros.graph_env import isolate_this_process
from humanoid_vs_ros.tools.experiment import orchestrator
from humanoid_vs_ros.tools.experiment import spec as hx
import numpy as np
import pytest
from rosbags.highlevel import AnyReader
from rosbags.typesys import get_typestore, Stores

TF = 39.0


@pytest.mark.slow
@pytest.mark.parametrize('name', ['s521_pbvs_eye_to_hand_smooth'])
def test_eye_to_hand_multirate_run_converges_at_tf(tmp_path, name):
    spec = hx.load_experiment(hx.resolve(name))
    assert spec.settings['timing'] == 'multirate'
    res = isolate_this_process()
    try:
        out = Path(tmp_path) / 'run'
        assert orchestrator.Orchestrator(spec, out, quiet=True).run() == orchestrator.EXIT_OK
    finally:
        res.release()
    odom, goal, err, clock = [], None, [], []
    topics = ('/ground_truth/odom', '/ground_truth/target', '/vs/task_error', '/clock')
    with AnyReader([out / 'bag'], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        conns = [c for c in reader.connections if c.topic in topics]
        for conn, t_bag, raw in reader.messages(connections=conns):
            msg = reader.deserialize(raw, conn.msgtype)
            if conn.topic == '/clock':
                clock.append((t_bag, msg.clock.sec + 1e-9 * msg.clock.nanosec))
            elif conn.topic == '/ground_truth/odom':
                p = msg.pose.pose.position
                odom.append([msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec,
                             p.x, p.y, p.z])
            elif conn.topic == '/ground_truth/target':
                goal = (msg.pose.position.x, msg.pose.position.y)
            elif len(msg.data):
                err.append((t_bag, float(np.linalg.norm(msg.data))))
    odom = np.array(odom)
    d = np.hypot(odom[:, 1] - goal[0], odom[:, 2] - goal[1])
    assert d[0] > 1.5 and d[-1] <= 0.01, (d[0], d[-1])
    assert np.all(d[odom[:, 0] >= TF + 2.0] <= 0.02 * d[0])
    assert odom[:, 3].min() > 0.25            # never fell (standing torso ~0.31 m)
    # the task error (unstamped) at the simulation time of the latest /clock before it
    clock = np.array(sorted(clock))
    err = np.array(sorted(err))
    t_err = clock[np.maximum(np.searchsorted(clock[:, 0], err[:, 0], side='right') - 1, 0), 1]
    late = err[t_err >= TF + 3.0, 1]
    assert len(late) > 24 and np.all(late <= 0.02 * err[0, 1]), late.max() / err[0, 1]
