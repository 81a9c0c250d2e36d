"""
The eye-in-hand experiments' geometry parameters against the MuJoCo scene they run in.

The servo controller is told the camera-to-poster distance at the goal (``d_target``, the d of
eq. (10) that scales PBVS translations and L(H = I)) and where the head camera sits in the base
frame (``camera_position_base``, ``camera_pitch``: the twist transform M of eq. (3)); the
obstacle detector where the depth camera sits (x_o of eq. (33) from the depth points). All were
once off (d_target 1.55 m for 1.512 m: the torso's 2.9 cm offset from the goal point left out;
the head camera 2.2 cm too low; the depth camera 3 cm ahead, 4.6 cm low and pitched 20 deg for
14.3 deg, which put the tube 2.5 cm nearer at 0.87 m). Here they are measured in the simulator
itself: the robot standing at each experiment's goal, the poster plane from its corners in the
head camera's frame, and the cameras' poses relative to the base frame (torso ground point,
trunk yaw), each with the experiment's robot (``geometry.robot``).
"""

from humanoid_vs_ros.config import defaults, validate_params
from humanoid_vs_ros.core import servo_task as sc
from humanoid_vs_ros.core.spatial import pose_matrix, rotation_to_theta_u
from humanoid_vs_ros.robot import model_file
from humanoid_vs_ros.robot.profiles import DEFAULT_ROBOT, load_profile
from humanoid_vs_ros.sim.simulator import RobotSim
from humanoid_vs_ros.sim.standing import stand_sample
from humanoid_vs_ros.tools.experiment import spec as hx
from humanoid_vs_ros.vision.obstacle_detector import DEPTH_CAMERA_SPECS
import numpy as np
import pytest
from scipy.spatial.transform import Rotation


def _eye_in_hand_experiments():
    out = []
    for name, _ in hx.list_experiments():
        spec = hx.load_experiment(hx.resolve(name))   # the orchestrator's own parsing
        nodes = {n.name: n.params for n in spec.nodes}
        servo, bridge = nodes.get('servo_controller') or {}, nodes.get('sim_bridge') or {}
        if servo.get('configuration') == 'eye_in_hand' and bridge.get('scene'):
            out.append(pytest.param(servo, bridge, nodes.get('obstacle_detector'), id=name))
    return out


EXPERIMENTS = _eye_in_hand_experiments()


def _servo_config(params: dict):
    """Return the servo task's configuration of an experiment's servo parameters."""
    p = defaults(sc.SERVO_SPECS)
    p.update(validate_params(sc.SERVO_SPECS, {k: v for k, v in params.items() if k in p},
                             'servo_controller', require_all=False))
    return sc.config_from_params(p)


def test_the_eye_in_hand_experiments_are_found():
    ids = {p.id for p in EXPERIMENTS}
    assert {'s51_ibvs_eye_in_hand_start_a', 's522_ibvs_eye_in_hand_smooth',
            'beyond_pbvs_eye_in_hand'} <= ids


def _same_pose(T_cfg, T_true, what):
    np.testing.assert_allclose(T_cfg[:3, 3], T_true[:3, 3], atol=0.002, err_msg=what)
    dR = T_cfg[:3, :3].T @ T_true[:3, :3]
    assert np.linalg.norm(rotation_to_theta_u(dR)) < np.deg2rad(0.2), what


@pytest.mark.parametrize('servo, bridge, detector', EXPERIMENTS)
def test_servo_and_depth_geometry_match_the_scene_at_the_goal(servo, bridge, detector):
    cfg = _servo_config(servo)
    profile = load_profile(bridge.get('robot', DEFAULT_ROBOT))
    if profile.mjcf == 'file' and not model_file.available(profile):
        pytest.skip(f'robot {profile.name!r}: {profile.model_file.install} is not installed')
    head, depth = profile.camera('head').name, profile.camera('depth').name
    s = RobotSim(bridge['scene'], cameras=(head, depth), profile=profile)
    try:
        s.reset(stand_sample(*bridge['goal_pose'], profile))
        T_w_cam = s.camera_pose(head)
        x, y, yaw = s.base_pose2d()
        c, sn = np.cos(yaw), np.sin(yaw)
        T_w_base = pose_matrix(np.array([[c, -sn, 0.0], [sn, c, 0.0], [0.0, 0.0, 1.0]]),
                               np.array([x, y, 0.0]))
        X = (s.poster_corners_world() - T_w_cam[:3, 3]) @ T_w_cam[:3, :3]  # camera frame
        T_base_depth = np.linalg.inv(T_w_base) @ s.camera_pose(depth)
    finally:
        s.close()
    n = np.cross(X[1] - X[0], X[3] - X[0])
    n /= np.linalg.norm(n)
    d = abs(float(n @ X[0]))
    assert cfg.d_target == pytest.approx(d, abs=0.002), f'poster {d:.4f} m from the camera'
    _same_pose(cfg.T_base_camera, np.linalg.inv(T_w_base) @ T_w_cam, 'head camera')
    if detector is not None and detector.get('configuration', 'eye_in_hand') == 'eye_in_hand':
        q = defaults(DEPTH_CAMERA_SPECS)
        q.update(validate_params(DEPTH_CAMERA_SPECS, {k: v for k, v in detector.items()
                                                      if k in q}, 'obstacle_detector',
                                 require_all=False))
        T = sc.head_camera_pose(q['depth_camera_position_base'], q['depth_camera_pitch'])
        Rz = Rotation.from_euler('z', q['depth_camera_yaw']).as_matrix()
        _same_pose(pose_matrix(Rz @ T[:3, :3], T[:3, 3]), T_base_depth, 'depth camera')
