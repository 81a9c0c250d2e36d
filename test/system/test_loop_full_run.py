"""
The full-length §5.1 run from start A (45 s of sim time), in the default suite.

s51_ibvs_eye_in_hand_start_a against the paper's claim with this project's target.

Checked on the ground truth read from the bag with rosbags (not the package's metrics): the
planar position error to the goal stays within 2 % of its first value from tf + 3 s on (tf as
the arbiter ran it, read from /vs/arbiter_status), ends below 0.02 m, the robot never falls and
stands still after tf.
"""

import json
from pathlib import Path

from humanoid_vs_ros.ros.graph_env import isolate_this_process
from humanoid_vs_ros.tools.experiment import orchestrator
from humanoid_vs_ros.tools.experiment import spec as hx
import numpy as np
from rosbags.highlevel import AnyReader
from rosbags.typesys import get_typestore, Stores

TBG_DURATION = 39.0     # arbiter.tbg_duration of the experiment file [s]


def test_full_run_s51_start_a_converges_by_tf_and_ends_within_2_cm(tmp_path):
    res = isolate_this_process()
    try:
        spec = hx.load_experiment(hx.resolve('s51_ibvs_eye_in_hand_start_a'))
        out = Path(tmp_path) / 'full'
        assert orchestrator.Orchestrator(spec, out, quiet=True).run() == orchestrator.EXIT_OK
    finally:
        res.release()
    metrics = json.loads((out / 'metrics.json').read_text())
    rows, goal, tfs, upright = [], None, set(), []
    topics = ('/ground_truth/odom', '/ground_truth/target', '/vs/arbiter_status')
    with AnyReader([out / 'bag'], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        conns = [c for c in reader.connections if c.topic in topics]
        for conn, _, raw in reader.messages(connections=conns):
            msg = reader.deserialize(raw, conn.msgtype)
            if conn.topic == '/ground_truth/odom':
                p, q = msg.pose.pose.position, msg.pose.pose.orientation
                rows.append([msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec,
                             p.x, p.y, p.z])
                # the body's z axis against the vertical: cos(tilt) = 1 - 2 (qx^2 + qy^2)
                upright.append(1.0 - 2.0 * (q.x * q.x + q.y * q.y))
            elif conn.topic == '/ground_truth/target':
                goal = (msg.pose.position.x, msg.pose.position.y)
            else:
                values = {kv.key: kv.value for kv in msg.values}
                if values.get('law') not in (None, 'stopped'):
                    tfs.add(float(values['tbg_tf']))
    odom = np.array(rows)
    d = np.hypot(odom[:, 1] - goal[0], odom[:, 2] - goal[1])
    assert len(tfs) == 1, tfs                        # one TBG: started once, never restarted
    tf = tfs.pop()
    assert abs(tf - TBG_DURATION) < 1.0              # t0 = the first task, near t = 0
    assert d[0] > 1.0                                # start A: 1.04 m from the goal
    outside = odom[d > 0.02 * d[0], 0]
    assert outside.max() <= tf + 3.0, (outside.max(), tf)
    assert d[-1] < 0.02, d[-1]
    assert odom[:, 3].min() > 0.25                   # never fell (standing torso ~0.31 m)
    assert min(upright) > np.cos(np.radians(30.0))   # never tilted beyond 30 deg
    late = odom[odom[:, 0] > tf + 2.0]
    assert np.ptp(late[:, 1]) < 0.01 and np.ptp(late[:, 2]) < 0.01   # stands still after tf
    assert metrics['status'] == 'finished' and metrics['fell'] is False
