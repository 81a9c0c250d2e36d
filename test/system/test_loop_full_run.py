"""
The full-length §5.1 run (s51_ibvs_eye_in_hand, 45 s of sim time): slow, deselected by default.

Checks with ground truth read from the bag: the robot ends much closer to the goal than it
started, does not fall, stops walking after the TBG's t_f, and the task error shrank.
"""

import json
from pathlib import Path

from humanoid_vs_ros.ros.graph_env import isolate_this_process
from humanoid_vs_ros.tools.experiment import orchestrator
from humanoid_vs_ros.tools.experiment import spec as hx
import numpy as np
import pytest
from rosbags.highlevel import AnyReader
from rosbags.typesys import get_typestore, Stores


@pytest.mark.slow
def test_full_s51_run_reaches_the_goal_region_and_stops(tmp_path):
    """Start 1.04 m from the goal: end within 0.2 m, upright, standing still after t_f + 2 s."""
    res = isolate_this_process()
    try:
        spec = hx.load_experiment(hx.resolve('s51_ibvs_eye_in_hand'))
        out = Path(tmp_path) / 'full'
        assert orchestrator.Orchestrator(spec, out, quiet=True).run() == orchestrator.EXIT_OK
    finally:
        res.release()
    metrics = json.loads((out / 'metrics.json').read_text())
    rows, goal, e = [], None, []
    with AnyReader([out / 'bag'], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        conns = [c for c in reader.connections
                 if c.topic in ('/ground_truth/odom', '/ground_truth/target', '/vs/task_error')]
        for conn, _, raw in reader.messages(connections=conns):
            msg = reader.deserialize(raw, conn.msgtype)
            if conn.topic == '/ground_truth/odom':
                p = msg.pose.pose.position
                rows.append([msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec,
                             p.x, p.y, p.z])
            elif conn.topic == '/ground_truth/target':
                goal = (msg.pose.position.x, msg.pose.position.y)
            elif len(msg.data):
                e.append(np.linalg.norm(msg.data))
    odom = np.array(rows)
    d = np.hypot(odom[:, 1] - goal[0], odom[:, 2] - goal[1])
    assert d[0] > 1.0 and d[-1] < 0.2, (d[0], d[-1])
    assert odom[:, 3].min() > 0.25            # never fell (standing torso ~0.31 m)
    late = odom[odom[:, 0] > 41.0]
    assert np.ptp(late[:, 1]) < 0.01 and np.ptp(late[:, 2]) < 0.01   # stands still after t_f
    assert e[-1] < 0.35 * e[0]
    assert metrics['fell'] is False
