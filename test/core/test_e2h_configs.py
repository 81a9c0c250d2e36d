"""
Every packaged eye-to-hand experiment's servo parameters give the true robot pose.

The §5.2.1 configs once set the decomposition's normal prior against the code's convention
(n^T X = d > 0), so the other homography solution was taken: the PBVS task carried a 1.46 m
height and 0.84 rad roll error at the start and the twist transform (18)-(19) was off. Here each
experiment file in ``config/experiments`` with ``configuration: eye_to_hand`` is checked against
poses built independently: the file's desired pattern pose in C and a robot pose q = (x, y, yaw)
relative to the goal give the pixel homography of eq. (10) (homography_from_pose, no
decomposition); the servo's own ``servo_task`` must return M = Ad(T_C_base) of the true pose and,
for PBVS (16), the true pose error's shape (planar: no height, roll or pitch; the rotation is the
relative yaw).
"""

import math

from humanoid_vs_ros.config import defaults, validate_params
from humanoid_vs_ros.core import homography as hg
from humanoid_vs_ros.core import servo_task as sc
from humanoid_vs_ros.core.spatial import adjoint, pose_matrix
from humanoid_vs_ros.tools.experiment import spec as hx
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

F_PX = 240.0 / math.tan(math.radians(30.0))      # 640 x 480, fovy 60 deg (scene eye_to_hand)
K = np.array([[F_PX, 0.0, 320.0], [0.0, F_PX, 240.0], [0.0, 0.0, 1.0]])


def _eye_to_hand_experiments():
    out = []
    for name, _ in hx.list_experiments():
        spec = hx.load_experiment(hx.resolve(name))   # the orchestrator's own parsing
        nodes = {n.name: n.params for n in spec.nodes}
        servo = nodes.get('servo_controller') or {}
        if servo.get('configuration') == 'eye_to_hand':
            out.append(pytest.param(servo, spec.geometry, id=name))
    return out


EXPERIMENTS = _eye_to_hand_experiments()


def _servo_config(params: dict):
    """Return the servo task's configuration of an experiment's servo parameters."""
    p = defaults(sc.SERVO_SPECS)
    p.update(validate_params(sc.SERVO_SPECS, {k: v for k, v in params.items() if k in p},
                             'servo_controller', require_all=False))
    return sc.config_from_params(p)


def test_the_eye_to_hand_experiments_are_found():
    ids = {p.id for p in EXPERIMENTS}
    assert {'s521_pbvs_eye_to_hand_switching', 's521_pbvs_eye_to_hand_smooth',
            'beyond_ibvs_eye_to_hand'} <= ids


@pytest.mark.parametrize('servo, scene', EXPERIMENTS)
def test_servo_config_gives_the_true_pose_and_twist_transform(servo, scene):
    cfg = _servo_config(servo)
    T_cam_goal = pose_matrix(Rotation.from_euler('xyz', servo['desired_pattern_rpy_camera'])
                             .as_matrix(), np.array(servo['desired_pattern_position_camera']))
    start = np.array(scene['start_pose'], dtype=float)
    goal = np.array(scene['goal_pose'], dtype=float)
    d_start = start - goal                      # both yaw 0 in the packaged scenes
    for q in ((d_start[0], d_start[1], start[2]), (0.5 * d_start[0], 0.15, 0.1),
              (-0.2, -0.1, -0.05)):
        c, s = math.cos(q[2]), math.sin(q[2])
        T_goal_base = pose_matrix(np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]),
                                  np.array([q[0], q[1], 0.0]))
        T_cam_base = T_cam_goal @ T_goal_base
        # eq. (10) between the current and the desired view of the pattern plane (horizontal,
        # d_target below the camera): X_des = R_bar X_cur + t_bar
        T_bar = T_cam_goal @ np.linalg.inv(T_cam_base)
        H = hg.homography_from_pose(T_bar[:3, :3], T_bar[:3, 3], np.array([0.0, 0.0, 1.0]),
                                    servo['d_target'])
        G = K @ np.linalg.inv(H) @ np.linalg.inv(K)
        out = sc.servo_task(G, K, cfg)
        np.testing.assert_allclose(out.M, adjoint(T_cam_base), atol=1e-6)
        if servo['scheme'] == 'pbvs':
            # the pose error seen from C is planar: no height, roll or pitch part, and its
            # rotation is the robot's yaw relative to the goal
            np.testing.assert_allclose(out.e[[2, 3, 4]], 0.0, atol=1e-6)
            assert abs(out.e[5]) == pytest.approx(abs(q[2]), abs=1e-6)
