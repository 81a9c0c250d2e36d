"""
The eye-in-hand experiments' geometry parameters against the MuJoCo scene they run in.

The servo controller is told the camera-to-poster distance at the goal (``d_target``, the d of
eq. (10) that scales PBVS translations and L(H = I)) and where the head camera sits in the base
frame (``camera_position_base``, ``camera_pitch``: the twist transform M of eq. (3)). Both were
once off (d_target 1.55 m for 1.512 m: the torso's 2.9 cm offset from the goal point left out;
the camera 2.2 cm too low). Here they are measured in the simulator itself: the robot standing at
each experiment's goal, the poster plane from its corners in the head camera's frame, and the
camera's pose relative to the base frame (torso ground point, trunk yaw).
"""

from humanoid_vs_ros import experiment as hx
from humanoid_vs_ros import sim  # noqa: F401  (sets MUJOCO_GL before mujoco is imported)
from humanoid_vs_ros.nodes import servo_controller as sc
from humanoid_vs_ros.nodes.sim_bridge import stand_sample
from humanoid_vs_ros.ros.params import default_params, validate_params
from humanoid_vs_ros.sim.simulator import NaoSim
from humanoid_vs_ros.spatial import pose_matrix, rotation_to_theta_u
import numpy as np
import pytest
import yaml


def _eye_in_hand_experiments():
    out = []
    for name, _ in hx.list_experiments():
        data = yaml.safe_load(hx.resolve(name).read_text(encoding='utf-8'))
        servo = (data['nodes'].get('servo_controller') or {}).get('params') or {}
        bridge = (data['nodes'].get('sim_bridge') or {}).get('params') or {}
        if servo.get('configuration') == 'eye_in_hand' and bridge.get('scene'):
            out.append(pytest.param(servo, bridge, id=name))
    return out


EXPERIMENTS = _eye_in_hand_experiments()


def test_the_eye_in_hand_experiments_are_found():
    ids = {p.id for p in EXPERIMENTS}
    assert {'s51_ibvs_eye_in_hand_start_a', 's522_ibvs_eye_in_hand_smooth',
            'beyond_pbvs_eye_in_hand'} <= ids


@pytest.mark.parametrize('servo, bridge', EXPERIMENTS)
def test_servo_geometry_matches_the_scene_at_the_goal(servo, bridge):
    p = default_params(sc.SPECS, 'servo_controller')
    p.update(validate_params(sc.SPECS, servo, 'servo_controller', require_all=False))
    cfg = sc.config_from_params(p)
    s = NaoSim(bridge['scene'], cameras=('CameraTop',))
    try:
        s.reset(stand_sample(*bridge['goal_pose']))
        T_w_cam = s.camera_pose('CameraTop')
        x, y, yaw = s.base_pose2d()
        c, sn = np.cos(yaw), np.sin(yaw)
        T_w_base = pose_matrix(np.array([[c, -sn, 0.0], [sn, c, 0.0], [0.0, 0.0, 1.0]]),
                               np.array([x, y, 0.0]))
        X = (s.poster_corners_world() - T_w_cam[:3, 3]) @ T_w_cam[:3, :3]  # camera frame
    finally:
        s.close()
    n = np.cross(X[1] - X[0], X[3] - X[0])
    n /= np.linalg.norm(n)
    d = abs(float(n @ X[0]))
    assert cfg.d_target == pytest.approx(d, abs=0.002), f'poster {d:.4f} m from the camera'
    T_base_cam = np.linalg.inv(T_w_base) @ T_w_cam
    np.testing.assert_allclose(cfg.T_base_camera[:3, 3], T_base_cam[:3, 3], atol=0.002)
    dR = cfg.T_base_camera[:3, :3].T @ T_base_cam[:3, :3]
    assert np.linalg.norm(rotation_to_theta_u(dR)) < np.deg2rad(0.2)
