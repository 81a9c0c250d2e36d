"""Graph metrics from a synthetic bag with analytically known values."""

import math

from humanoid_vs_ros.analysis.metrics import graph_metrics
from humanoid_vs_ros.analysis.metrics import settling_time as convergence_time
from humanoid_vs_ros.bags.reader import load_bag
from humanoid_vs_ros.bags.writer import CrashSafeBagWriter
from humanoid_vs_ros.ros import conversions as msgs
import numpy as np
import pytest
from rclpy.serialization import serialize_message
from scipy.spatial.transform import Rotation


def _yaw_R(yaw):
    return Rotation.from_euler('z', yaw).as_matrix()


def test_convergence_time_requires_staying_below():
    t = [0, 1, 2, 3, 4]
    assert convergence_time(t, [1.0, 0.01, 0.5, 0.01, 0.0]) == 3
    assert convergence_time(t, [1.0, 0.5, 0.5, 0.5, 0.01]) == 4
    assert convergence_time(t, [1.0, 0.01, 0.01, None, 0.01]) == 4   # loss breaks it
    assert convergence_time(t, [1.0, 0.5, 0.5, 0.5, 0.5]) is None


def test_metrics_of_a_synthetic_run(tmp_path):
    topics = [('/vs/task_error', 'std_msgs/msg/Float64MultiArray'),
              ('/cmd_vel', 'geometry_msgs/msg/Twist'),
              ('/obstacle', 'geometry_msgs/msg/PointStamped'),
              ('/ground_truth/odom', 'nav_msgs/msg/Odometry'),
              ('/ground_truth/target', 'geometry_msgs/msg/PoseStamped')]
    w = CrashSafeBagWriter(tmp_path / 'b', topics)
    e0 = np.array([0.3, -0.4, 0.0, 0.0, 0.0, 0.0])          # ||e0|| = 0.5
    for k in range(201):
        t = 0.01 * k
        ns = int(round(t * 1e9))
        e = e0 * max(0.0, 1.0 - t)                          # below 2.5 % from t = 0.975 s
        w.write('/vs/task_error', ns, serialize_message(msgs.numpy_to_float64_array(e, 'e')))
        v = 0.1 if 50 <= k < 150 else 0.0                   # one step up, one step down
        w.write('/cmd_vel', ns, serialize_message(msgs.numpy_to_twist([v, 0, 0, 0, 0, 0])))
        p = np.array([2.0 - t, 0.3])                        # closest at t = 2: 0.3 m
        w.write('/obstacle', ns, serialize_message(msgs.numpy_to_point_stamped(p, t, 'base')))
    w.write('/ground_truth/odom', 2_000_000_000, serialize_message(msgs.numpy_to_odometry(
        _yaw_R(0.2), [1.0, 2.0, 0.3], np.zeros(6), 2.0)))
    w.write('/ground_truth/target', 2_000_000_000, serialize_message(msgs.numpy_to_pose_stamped(
        _yaw_R(-0.1), [1.3, 2.4, 0.0], 2.0, 'world')))
    w.close()
    m = graph_metrics(load_bag(tmp_path / 'b'), security_distance=0.5, convergence_ratio=0.025)
    assert m['convergence_time_s'] == pytest.approx(0.98)    # first sample after 0.975 s
    assert m['task_error_initial'] == 0.5
    assert m['cmd_vel_count'] == 201
    assert math.isclose(m['min_perceived_obstacle_distance_m'], 0.3)
    assert m['security_distance_m'] == 0.5
    assert m['tbg_t0_s'] is None
    # ground-truth metrics belong to humanoid_vs_ros.analysis.metrics, computed once
    assert 'final_position_error_m' not in m and 'peak_cop_excursion_m' not in m
