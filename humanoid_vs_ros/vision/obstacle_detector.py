"""
The obstacle of one frame in the robot frame, x_o of eq. (33): eye-in-hand depth or fixed camera.

* :class:`DepthObstacleDetector` (eye-in-hand, paper §5.2.2):
  :func:`~humanoid_vs_ros.vision.obstacle_depth.detect_obstacle` on each depth frame, with the
  optional :class:`~humanoid_vs_ros.vision.obstacle_memory.ObstacleMemory`.
* :class:`FixedCameraObstacleDetector` (eye-to-hand, §5.2.1): the robot's pose from its dot
  pattern (:func:`~humanoid_vs_ros.vision.eye_to_hand.robot_on_ground`) and the obstacle from
  its colour (:func:`~humanoid_vs_ros.vision.eye_to_hand.detect_color_obstacle`).

Decisions:

* The memory moves a remembered obstacle with the odometry delta between two processed frames
  and, when the frame has one, recalls it through the drift-free base pose
  (:mod:`~humanoid_vs_ros.vision.obstacle_memory`); without fresh odometry it cannot, and drops
  it (the result says why). A remembered obstacle is reported at its conservative position
  (moved toward the robot by its error bound, ``ObstacleResult.bound_m``).
* Bad input (encoding, size, no valid depth) carries no information: the memory only ages, a
  remembered obstacle is still returned, a fabricated detection never is.
* Eye-to-hand: the base pose is the pattern pose minus its mount offset (pattern horizontal). At
  the first detection the dot ordering is chosen so that the robot's yaw is within 90 degrees of
  ``robot_yaw_hint_world`` (a symmetric grid is ambiguous by 180 degrees); then each frame is
  ordered against the previous one. No memory: the fixed camera sees the whole scene.
"""

from dataclasses import replace
import math

import cv2
from humanoid_vs_ros.config import ParamSpec
from humanoid_vs_ros.core.servo_task import head_camera_pose
from humanoid_vs_ros.core.spatial import pose_matrix
from humanoid_vs_ros.errors import InvalidInputError
from humanoid_vs_ros.vision.config import VisionConfig
from humanoid_vs_ros.vision.eye_to_hand import detect_color_obstacle, detect_dots, DotDetection
from humanoid_vs_ros.vision.eye_to_hand import robot_on_ground, RobotOnGround
from humanoid_vs_ros.vision.obstacle_depth import detect_obstacle, ObstacleObservation
from humanoid_vs_ros.vision.obstacle_depth import ObstacleStatus, point_in_view
from humanoid_vs_ros.vision.obstacle_memory import ObstacleMemory
from humanoid_vs_ros.vision.obstacle_memory import ObstacleSource, relative_pose
from humanoid_vs_ros.vision.results import Level, ObstacleResult
import numpy as np
from scipy.spatial.transform import Rotation

#: Where the eye-in-hand depth camera sits on the robot (the MuJoCo NAO standing).
DEPTH_CAMERA_SPECS = (
    ParamSpec('depth_camera_position_base', 'float_list', 'depth optical centre in the base '
              'frame (origin on the floor), the MuJoCo NAO standing', 'm', low=-2.0, high=2.0,
              length=3, default=[0.02, 0.0, 0.566]),
    ParamSpec('depth_camera_pitch', 'float', 'depth camera pitch, positive looking down', 'rad',
              low=-1.6, high=1.6, default=0.25),
    ParamSpec('depth_camera_yaw', 'float', 'depth camera yaw, positive to the left', 'rad',
              low=-3.2, high=3.2, default=0.0),
)


def depth_camera_pose(position_base, pitch: float, yaw: float) -> np.ndarray:
    """Return T_base_cam (4, 4) of the depth optical frame: pitched down, then turned by yaw."""
    T = head_camera_pose(position_base, pitch)
    Rz = Rotation.from_euler('z', yaw).as_matrix()
    return pose_matrix(Rz @ T[:3, :3], T[:3, 3])


def _yaw_rotation(yaw: float) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s], [s, c]])


def base_pose_from_pattern(robot: RobotOnGround, pattern_xy_base,
                           pattern_yaw_base: float) -> tuple[np.ndarray, float]:
    """
    Return (p_base_world (2,), yaw_base_world) from the pattern's ground pose.

    The pattern centre sits at ``pattern_xy_base`` (2,) in the base frame with its columns
    turned by ``pattern_yaw_base`` from the base x axis: yaw_b = yaw_pattern - pattern_yaw_base,
    p_b = c_pattern - R(yaw_b) pattern_xy_base.
    """
    yaw = robot.yaw - pattern_yaw_base
    yaw = (yaw + math.pi) % (2 * math.pi) - math.pi
    p = np.asarray(robot.position_world, float) - _yaw_rotation(yaw) @ np.asarray(
        pattern_xy_base, float)
    return p, yaw


def world_to_base(p_world, p_base_world, yaw_base_world: float) -> np.ndarray:
    """Return the ground point ``p_world`` (2,) in the base frame: R(yaw)^T (p - p_base)."""
    return _yaw_rotation(yaw_base_world).T @ (np.asarray(p_world, float)
                                              - np.asarray(p_base_world, float))


class DepthObstacleDetector:
    """
    Eye-in-hand obstacle, frame by frame (module docstring).

    ``T_base_cam`` (4, 4) is the depth optical frame in the base frame (an attribute: a node may
    update it from a pose topic).
    """

    def __init__(self, vision: VisionConfig, memory: bool, T_base_cam: np.ndarray) -> None:
        """Configure the detector and its memory (``memory`` False: off)."""
        self.vision = vision
        self.memory = ObstacleMemory(replace(vision.memory, enabled=memory))
        self.T_base_cam = T_base_cam
        self._odom_prev = None     # odometry (x, y, yaw) at the previous processed frame

    def update(self, depth: np.ndarray | None, K: np.ndarray, size_wh: tuple[int, int],
               t: float, odom_xy_yaw: np.ndarray | None, bad_reason: str = '',
               base_pose: np.ndarray | None = None) -> ObstacleResult:
        """
        Return the obstacle of one depth frame (never raises on data).

        ``depth`` (h, w) float32 m, or None with ``bad_reason`` when the message was unusable;
        ``size_wh`` the image size; ``t`` the frame time (s); ``odom_xy_yaw`` (3,) the fresh
        odometry pose, or None when there is none (the memory then drops what it holds);
        ``base_pose`` (3,) the drift-free base pose (x, y, yaw) of this frame in a fixed frame,
        or None (the memory's anchor).
        """
        if depth is None:
            obs = ObstacleObservation(ObstacleStatus.INVALID_INPUT, reason=bad_reason)
        else:
            try:
                obs = detect_obstacle(depth, K, self.T_base_cam, self.vision.depth)
            except InvalidInputError as exc:
                obs = ObstacleObservation(ObstacleStatus.INVALID_INPUT, reason=str(exc))
        d = self.vision.depth
        reason = obs.reason
        rem = None
        if self.memory.params.enabled:
            if odom_xy_yaw is not None:
                cur = np.asarray(odom_xy_yaw, float)
                if self._odom_prev is not None:
                    self.memory.propagate(relative_pose(self._odom_prev, cur))
                self._odom_prev = cur
                rem = self.memory.update(obs, t, lambda p: point_in_view(
                    p, K, size_wh, self.T_base_cam, d.min_range_m, d.max_range_m), base_pose)
            else:
                self._odom_prev = None
                self.memory.reset()
                if not obs.visible:
                    reason = (reason + '; ' if reason else '') + 'memory idle: no fresh odometry'
        kept = rem is not None and rem.source is ObstacleSource.REMEMBERED
        if obs.visible and not kept:
            return ObstacleResult(Level.OK, 'visible', np.array(obs.position_base),
                                  obs.distance_m, obs.radius_m, 0.0,
                                  reason='truncated at the image border' if obs.truncated
                                  else '')
        bad = obs.status is ObstacleStatus.INVALID_INPUT
        if kept:  # out of view, or a nearer out-of-view obstacle kept over a farther sighting
            pos = np.array(rem.conservative_position())
            r = rem.radius_m
            dist = float(np.linalg.norm(pos)) - (r if np.isfinite(r) else 0.0)
            how = 'anchored' if rem.anchored else 'odometry'
            return ObstacleResult(Level.ERROR if bad else Level.OK,
                                  'bad input' if bad else 'remembered', pos, dist, r, rem.age_s,
                                  reason=(reason + '; ' if bad else '')
                                  + f'remembered obstacle ({how})', bound_m=rem.bound_m)
        return ObstacleResult(Level.ERROR if bad else Level.OK,
                              'bad input' if bad else 'not visible', reason=reason)


class FixedCameraObstacleDetector:
    """
    Eye-to-hand obstacle, frame by frame (module docstring).

    ``T_world_fixed`` (4, 4) is the fixed optical frame in the world (an attribute: a node may
    update it from a pose topic); ``pattern_position_base`` (3,) the dot pattern centre in the
    base frame (z: its height above the floor), ``pattern_yaw_base`` its column axis yaw.
    """

    def __init__(self, vision: VisionConfig, T_world_fixed: np.ndarray, pattern_position_base,
                 pattern_yaw_base: float, robot_yaw_hint_world: float) -> None:
        """Configure the detector; no previous dot detection yet."""
        self.vision = vision
        self.T_world_fixed = T_world_fixed
        self.pattern_position_base = [float(v) for v in pattern_position_base]
        self.pattern_yaw_base = float(pattern_yaw_base)
        self.robot_yaw_hint_world = float(robot_yaw_hint_world)
        self._dots_prev = None

    def _robot(self, det: DotDetection, K) -> RobotOnGround | None:
        rows, cols = self.vision.dot_pattern.rows, self.vision.dot_pattern.cols
        height = self.pattern_position_base[2]
        robot = robot_on_ground(det, K, self.T_world_fixed, height, rows, cols)
        if robot is None or self._dots_prev is not None:
            return robot
        dyaw = (robot.yaw - self.pattern_yaw_base - self.robot_yaw_hint_world + math.pi) % (
            2 * math.pi) - math.pi
        if abs(dyaw) > math.pi / 2:
            det = DotDetection(det.status, det.points_px[::-1].copy())
            robot = robot_on_ground(det, K, self.T_world_fixed, height, rows, cols)
        self._dots_prev = None if robot is None else det.points_px
        return robot

    def update(self, image: np.ndarray | None, K: np.ndarray,
               bad_reason: str = '') -> ObstacleResult:
        """Return the obstacle of one RGB frame (h, w, 3), or of an unusable one (None)."""
        if image is None:
            self._dots_prev = None
            return ObstacleResult(Level.ERROR, 'bad input', reason=bad_reason)
        try:
            det = detect_dots(image, self.vision.dot_pattern, self._dots_prev)
            first = self._dots_prev is None
            robot = self._robot(det, K) if det.ok else None
            if det.ok and not first:
                self._dots_prev = det.points_px
            if robot is None:
                self._dots_prev = None
                bad = det.status.value == 'invalid_input'
                return ObstacleResult(Level.ERROR if bad else Level.WARN,
                                      'bad input' if bad else 'not visible',
                                      reason='robot dot pattern not found: '
                                      f'{det.reason or "not on the ground plane"}')
            obst = detect_color_obstacle(image, K, self.T_world_fixed, self.vision.eye_to_hand)
        except (InvalidInputError, cv2.error) as exc:
            self._dots_prev = None
            return ObstacleResult(Level.ERROR, 'bad input', reason=str(exc))
        if not obst.status.value == 'ok':
            bad = obst.status.value == 'invalid_input'
            return ObstacleResult(Level.ERROR if bad else Level.OK,
                                  'bad input' if bad else 'not visible', reason=obst.reason)
        p_b, yaw_b = base_pose_from_pattern(robot, self.pattern_position_base[:2],
                                            self.pattern_yaw_base)
        pos = world_to_base(obst.position_world, p_b, yaw_b)
        return ObstacleResult(Level.OK, 'visible', pos, float(np.linalg.norm(pos)))
