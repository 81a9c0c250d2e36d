"""
The eye-to-hand dot pattern on images rendered by the fixed camera, against the simulator.

Scene ``eye_to_hand`` (camera 2.4 m above the floor, 640 x 480, the §5.2.1 set-up); the robot
stands at poses along and around the §5.2.1 path, then walks. Independent computations: the dot
centres against the projection (K, camera pose) of the simulator's dot positions
(``RobotSim.pattern_points_world``), and the robot pose the servo task derives from the tracker's G
(decomposition, metric translation with ``d_target``, eq. (18)) against the simulator's torso
pose in the camera frame.
"""

import math

from humanoid_vs_ros.core import servo_task as sc
from humanoid_vs_ros.core import task_functions as tf
from humanoid_vs_ros.core.spatial import pose_matrix
from humanoid_vs_ros.robot import model as robot_model
from humanoid_vs_ros.sim import scene as scene_mod
from humanoid_vs_ros.sim import sensors
from humanoid_vs_ros.sim.executor import WalkingExecutor
from humanoid_vs_ros.sim.scene import FIXED_CAMERA
from humanoid_vs_ros.sim.simulator import RobotSim
from humanoid_vs_ros.sim.standing import stand_sample
from humanoid_vs_ros.sim.target_view import render_target_view
from humanoid_vs_ros.tools.experiment import spec as hx
from humanoid_vs_ros.vision.config import load_vision_config
from humanoid_vs_ros.vision.eye_to_hand import detect_dots, DotPatternTracker, pattern_homography
from humanoid_vs_ros.walking import WalkingPatternGenerator
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

GOAL = (1.6, 0.0, 0.0)
POSES = [(0.0, 0.0, 0.0), (0.4, 0.25, 0.2), (0.8, -0.3, -0.3), (1.2, 0.15, 0.35),
         (1.5, -0.05, -0.1), (1.65, 0.02, 0.03)]


def _servo_config():
    spec = hx.load_experiment(hx.resolve('s521_pbvs_eye_to_hand_smooth'))
    servo = {n.name: n.params for n in spec.nodes}['servo_controller']
    p = {s.name: s.default for s in sc.SERVO_SPECS}
    p.update({k: v for k, v in servo.items() if k in p})
    return sc.config_from_params({k: (list(v) if isinstance(v, tuple) else v)
                                  for k, v in p.items()})


@pytest.fixture(scope='module')
def scene():
    sim = RobotSim('eye_to_hand', cameras=(FIXED_CAMERA,))
    target = render_target_view(sim, GOAL, 'fixed')
    K = sim.intrinsics(FIXED_CAMERA)
    T_world_cam = sim.camera_pose(FIXED_CAMERA)
    T_cam_goal = np.linalg.solve(T_world_cam, sim.torso_pose())
    params = load_vision_config(None).dot_pattern
    tracker = DotPatternTracker.from_target_image(target, params, params.min_contrast, K)
    truth = sensors.project(K, T_world_cam, sim.pattern_points_world())
    # the tracker's order of the dots (canonical in the target image) against the simulator's
    order = np.argmin(np.linalg.norm(tracker.desired_px[:, None] - truth[None], axis=2), axis=1)
    assert sorted(order) == list(range(len(order)))
    yield sim, tracker, K, T_world_cam, T_cam_goal, order
    sim.close()


def _torso_in_camera(sim, T_world_cam):
    return np.linalg.solve(T_world_cam, sim.torso_pose())


def _estimated_torso_in_camera(G, K, cfg, T_cam_goal):
    """Return the pose the servo derives from G: X_des = R_bar X_cur + t_bar, eq. (18)."""
    out = sc.servo_task(G, K, cfg)
    T_bar = pose_matrix(out.decomposition.R, tf.metric_translation(out.decomposition,
                                                                   cfg.d_target))
    return np.linalg.solve(T_bar, T_cam_goal)


def _pose_error(T_est, T_true, point):
    """Error of a body point (3,) position (m) and of the yaw about the optical axis (rad)."""
    p_est = T_est[:3, :3] @ point + T_est[:3, 3]
    p_true = T_true[:3, :3] @ point + T_true[:3, 3]
    rot = Rotation.from_matrix(T_true[:3, :3].T @ T_est[:3, :3]).as_rotvec()
    return np.linalg.norm(p_est - p_true), abs(float((T_true[:3, :3] @ rot)[2]))


def _pattern_centre():
    plate = scene_mod.load_scene('eye_to_hand').pattern.dots_in_plate()
    return plate.mean(axis=0) + np.array(robot_model.PATTERN_IN_TORSO)


@pytest.mark.parametrize('pose', POSES)
def test_dot_centres_and_pose_against_the_simulator(scene, pose):
    sim, tracker, K, T_world_cam, T_cam_goal, order = scene
    sim.reset(stand_sample(*pose))
    image = sim.render_rgb(FIXED_CAMERA)
    truth = sensors.project(K, T_world_cam, sim.pattern_points_world())[order]
    det = detect_dots(image, tracker.params, truth)
    assert det.ok, det.reason
    # sub-pixel: the darkness-weighted centroids of ~5 px dots (measured rms 0.03-0.04 px)
    assert np.max(np.linalg.norm(det.points_px - truth, axis=1)) < 0.15
    cfg = _servo_config()
    T_true = _torso_in_camera(sim, T_world_cam)
    centre = _pattern_centre()
    G = tracker.homography(det.points_px)
    pos, yaw = _pose_error(_estimated_torso_in_camera(G, K, cfg, T_cam_goal), T_true, centre)
    assert pos < 0.003 and yaw < 0.003, (pos, yaw)


def test_walking_robot_pose_per_frame_planar_against_projective(scene):
    # The robot walks (dynamic simulation, the walking generator) forward and sideways: the
    # trunk sways and tilts. At 12 Hz the planar-motion G gives the pattern centre within
    # millimetres; the 8-parameter G's tilt noise costs centimetres in the displacement e.
    sim, tracker, K, T_world_cam, T_cam_goal, order = scene
    cfg = _servo_config()
    wpg = WalkingPatternGenerator()
    first = wpg.step(np.zeros(3))
    sim.reset(first)
    ex = WalkingExecutor(sim)
    centre = _pattern_centre()
    planar, projective, previous = [], [], None
    for k in range(1, 361):
        v = np.array([0.1, 0.04, 0.1]) if k > 50 else np.zeros(3)
        ex.step(wpg.step(v))
        if k % 8 or k < 75:         # 12.5 Hz from 0.75 s on (the tracker follows frame to frame)
            continue
        image = sim.render_rgb(FIXED_CAMERA)
        truth = sensors.project(K, T_world_cam, sim.pattern_points_world())[order]
        det = detect_dots(image, tracker.params, previous)
        assert det.ok, det.reason
        previous = det.points_px
        assert np.max(np.linalg.norm(det.points_px - truth, axis=1)) < 0.2
        T_true = _torso_in_camera(sim, T_world_cam)
        for G, out in ((tracker.homography(det.points_px), planar),
                       (pattern_homography(tracker.desired_px, det.points_px), projective)):
            T_est = _estimated_torso_in_camera(G, K, cfg, T_cam_goal)
            out.append(_pose_error(T_est, T_true, centre))
            # e's translation (the displacement of the base frame): its error
            T_bar_true = T_cam_goal @ np.linalg.inv(T_true)
            T_bar_est = T_cam_goal @ np.linalg.inv(T_est)
            out[-1] = out[-1] + (np.linalg.norm(T_bar_est[:3, 3] - T_bar_true[:3, 3]),)
    planar, projective = np.array(planar), np.array(projective)
    rms = {'planar': np.sqrt(np.mean(planar ** 2, axis=0)),
           'projective': np.sqrt(np.mean(projective ** 2, axis=0))}
    assert sim.torso_tilt() < 0.1 and math.hypot(*sim.base_pose2d()[:2]) > 0.1
    # measured: pattern centre 2.7 mm rms (9.7 mm max: the trunk's tilt stretches the
    # off-axis pattern image, which the similarity takes for a height change), yaw 2.3 mrad
    assert rms['planar'][0] < 0.004 and planar[:, 0].max() < 0.015
    assert rms['planar'][1] < 0.004 and planar[:, 1].max() < 0.01
    # the 8-parameter G: 4.5x the position error, 3x the error of e's translation (its tilt noise
    # x the 2 m from the camera; the planar model misses only the trunk's real tilt)
    assert rms['projective'][0] > 2 * rms['planar'][0]
    assert rms['projective'][2] > 2 * rms['planar'][2]
