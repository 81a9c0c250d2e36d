"""
Obstacle detector node: depth or fixed-camera image in; obstacle in the robot base frame out.

Thin wrapper of :func:`humanoid_vs_ros.vision.obstacle_depth.detect_obstacle` with the optional
:class:`humanoid_vs_ros.vision.obstacle_memory.ObstacleMemory` (eye-in-hand, paper §5.2.2) and
of :func:`humanoid_vs_ros.vision.eye_to_hand.detect_color_obstacle` with the robot pose from
the dot pattern (:func:`~humanoid_vs_ros.vision.eye_to_hand.robot_on_ground`) (eye-to-hand).

Topics (standard types only):

* eye-in-hand, in ``depth_topic`` (sensor_msgs/Image, 32FC1 metres or 16UC1 millimetres as the
  NAO driver sends; 0 / NaN = no return), ``depth_info_topic`` (CameraInfo), optionally
  ``depth_camera_pose_topic`` (geometry_msgs/PoseStamped, the depth optical frame in the base
  frame; otherwise the fixed head-mount parameters) and ``odom_topic`` (nav_msgs/Odometry, used
  only with ``memory: true`` to carry a remembered obstacle with the robot's motion).
* eye-to-hand, in ``fixed_image_topic`` (Image rgb8 / bgr8), ``fixed_info_topic`` (CameraInfo),
  optionally ``fixed_camera_pose_topic`` (PoseStamped, the fixed optical frame in the world).
* out ``/obstacle`` (geometry_msgs/PointStamped, ``base_frame``, z = 0: the obstacle centre
  x_o of eq. (33) on the floor), published ONLY while an obstacle is known (seen this frame or
  remembered), once per processed frame.
* out ``/obstacle/status`` (diagnostic_msgs/DiagnosticStatus): ``message`` starts with
  ``visible``, ``remembered``, ``not visible`` or ``bad input``; level OK, except bad input
  (ERROR) and, eye-to-hand, robot pattern not found (WARN); ``values`` hold ``state``,
  ``x_m``, ``y_m``, ``distance_m``, ``radius_m``, ``age_s``, ``reason``, ``image_stamp``.

Decisions: the memory propagates the obstacle with the odometry delta between two processed
frames; without fresh odometry (none yet, or older than ``odom_timeout``) a remembered obstacle
cannot be moved with the robot and is dropped (status says why). Bad input (encoding, size
mismatch with CameraInfo, no valid depth) carries no information: the memory only ages, a
remembered obstacle is still published, a homography-like "fabricated" detection never is.
Eye-to-hand: the base pose is the pattern pose minus its mount offset (pattern horizontal);
at the first detection the dot ordering is chosen so that the robot's yaw is within 90 degrees
of ``robot_yaw_hint_world`` (a symmetric grid is ambiguous by 180 degrees), then each frame is
ordered against the previous one. The eye-to-hand path keeps no memory (the fixed camera sees
the whole scene).
"""

from dataclasses import dataclass
import math

import cv2
from diagnostic_msgs.msg import DiagnosticStatus, KeyValue
from geometry_msgs.msg import PointStamped, PoseStamped
from humanoid_vs_ros.core.spatial import pose_matrix
from humanoid_vs_ros.errors import InvalidInputError
from humanoid_vs_ros.nodes.servo_controller import head_camera_pose
from humanoid_vs_ros.nodes.tracker import make_image_ticker
from humanoid_vs_ros.ros import conversions as cv
from humanoid_vs_ros.ros.params import ParamSpec
from humanoid_vs_ros.ros.runner import (check_image_tick, IMAGE_TICK_SPECS, log_at_level, run_node,
                                        setup_node_params)
from humanoid_vs_ros.vision.config import load_vision_config, VisionConfig
from humanoid_vs_ros.vision.eye_to_hand import detect_color_obstacle, detect_dots
from humanoid_vs_ros.vision.eye_to_hand import DotDetection, robot_on_ground, RobotOnGround
from humanoid_vs_ros.vision.obstacle_depth import detect_obstacle, ObstacleObservation
from humanoid_vs_ros.vision.obstacle_depth import ObstacleStatus, point_in_view
from humanoid_vs_ros.vision.obstacle_memory import MemoryParams, ObstacleMemory
from humanoid_vs_ros.vision.obstacle_memory import ObstacleSource, relative_pose
from nav_msgs.msg import Odometry
import numpy as np
from rclpy.node import Node
from scipy.spatial.transform import Rotation
from sensor_msgs.msg import CameraInfo, Image

OK, WARN, ERROR = DiagnosticStatus.OK, DiagnosticStatus.WARN, DiagnosticStatus.ERROR


@dataclass(frozen=True)
class ObstacleResult:
    """
    Outcome of one frame.

    Fields: ``level`` (DiagnosticStatus level), ``state`` (visible, remembered, not visible,
    bad input), ``position_base`` (2,) metres or None, ``distance_m``, ``radius_m``,
    ``age_s`` (time since the last sighting), ``reason``.
    """

    level: bytes
    state: str
    position_base: np.ndarray | None = None
    distance_m: float = float('nan')
    radius_m: float = float('nan')
    age_s: float = float('nan')
    reason: str = ''


def depth_from_msg(msg: Image, size: tuple[int, int] | None) -> np.ndarray:
    """
    Return a depth image (h, w) float32 in metres (NaN / 0 = no return).

    32FC1 is metres, 16UC1 millimetres (0 = no return). ``size`` = (width, height) of
    CameraInfo (None: not checked). Raises InvalidInputError naming the problem.
    """
    if msg.encoding not in ('32FC1', '16UC1'):
        raise InvalidInputError(f'depth encoding {msg.encoding!r} is not 32FC1 (m) or '
                                '16UC1 (mm)')
    if size is not None and (int(msg.width), int(msg.height)) != tuple(size):
        raise InvalidInputError(f'depth image size {msg.width}x{msg.height} differs from the '
                                f'CameraInfo size {size[0]}x{size[1]}')
    a = cv.image_to_numpy(msg)
    if msg.encoding == '16UC1':
        return (a.astype(np.float32) * np.float32(1e-3))
    return a.astype(np.float32, copy=False)


def rgb_from_msg(msg: Image, size: tuple[int, int] | None) -> np.ndarray:
    """Return a fixed-camera colour image as RGB (h, w, 3) uint8; raise InvalidInputError."""
    if msg.encoding not in ('rgb8', 'bgr8'):
        raise InvalidInputError(f'fixed camera encoding {msg.encoding!r} is not rgb8 or bgr8 '
                                '(the obstacle is found by its colour)')
    if size is not None and (int(msg.width), int(msg.height)) != tuple(size):
        raise InvalidInputError(f'image size {msg.width}x{msg.height} differs from the '
                                f'CameraInfo size {size[0]}x{size[1]}')
    a = cv.image_to_numpy(msg)
    return np.ascontiguousarray(a[..., ::-1]) if msg.encoding == 'bgr8' else a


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


def _rpy(rpy) -> np.ndarray:
    return Rotation.from_euler('xyz', np.asarray(rpy, dtype=float)).as_matrix()


SPECS = (
    ParamSpec('configuration', 'str', 'camera configuration (Fig. 1)',
              choices=('eye_in_hand', 'eye_to_hand')),
    ParamSpec('depth_topic', 'str', 'eye-in-hand depth image topic'),
    ParamSpec('depth_info_topic', 'str', 'eye-in-hand depth CameraInfo topic'),
    ParamSpec('depth_camera_position_base', 'float_list', 'depth optical centre in base', 'm',
              low=-2.0, high=2.0, length=3),
    ParamSpec('depth_camera_pitch', 'float', 'depth camera pitch (down positive)', 'rad',
              low=-1.6, high=1.6),
    ParamSpec('depth_camera_yaw', 'float', 'depth camera yaw (left positive)', 'rad',
              low=-3.2, high=3.2),
    ParamSpec('depth_camera_pose_topic', 'str', 'PoseStamped of the depth camera in base '
              '(empty: the parameters)'),
    ParamSpec('memory', 'bool', 'keep an obstacle that left the field of view'),
    ParamSpec('odom_topic', 'str', 'odometry topic for the memory'),
    ParamSpec('odom_timeout', 'float', 'odometry age beyond which the memory is dropped', 's',
              low=0.0, high=10.0, low_open=True),
    ParamSpec('fixed_image_topic', 'str', 'eye-to-hand fixed camera image topic'),
    ParamSpec('fixed_info_topic', 'str', 'eye-to-hand fixed camera CameraInfo topic'),
    ParamSpec('fixed_camera_position_world', 'float_list', 'fixed optical centre in world',
              'm', low=-100.0, high=100.0, length=3),
    ParamSpec('fixed_camera_rpy_world', 'float_list', 'fixed optical frame roll-pitch-yaw in '
              'world', 'rad', low=-7.0, high=7.0, length=3),
    ParamSpec('fixed_camera_pose_topic', 'str', 'PoseStamped of the fixed camera in world '
              '(empty: the parameters)'),
    ParamSpec('pattern_position_base', 'float_list', 'dot pattern centre in base (z: height '
              'above the floor)', 'm', low=-2.0, high=2.0, length=3),
    ParamSpec('pattern_yaw_base', 'float', 'pattern column axis yaw from base x', 'rad',
              low=-3.2, high=3.2),
    ParamSpec('robot_yaw_hint_world', 'float', 'robot yaw expected at the first detection',
              'rad', low=-3.2, high=3.2),
    ParamSpec('base_frame', 'str', 'frame_id of /obstacle'),
    ParamSpec('vision_config', 'str', 'vision parameter file (empty: config/vision.yaml)'),
) + IMAGE_TICK_SPECS


class ObstacleDetectorNode(Node):
    """rclpy wrapper of the depth / fixed-camera obstacle detectors (see module docstring)."""

    def __init__(self, *, context=None, name: str = 'obstacle_detector', cli_args=None) -> None:
        """Declare parameters, load the vision config, wire topics."""
        super().__init__(name, context=context, cli_args=cli_args,
                         use_global_arguments=cli_args is None)
        self.p = p = setup_node_params(self, SPECS, 'obstacle_detector')
        check_image_tick(p, name)
        self.vision: VisionConfig = load_vision_config(p['vision_config'] or None)
        self.eye_to_hand = p['configuration'] == 'eye_to_hand'
        m = self.vision.memory
        self.memory = ObstacleMemory(MemoryParams(
            enabled=p['memory'], forget_after_s=m.forget_after_s,
            max_distance_m=m.max_distance_m, unseen_in_view_frames=m.unseen_in_view_frames,
            associate_distance_m=m.associate_distance_m))
        T = head_camera_pose(p['depth_camera_position_base'], p['depth_camera_pitch'])
        Rz = Rotation.from_euler('z', p['depth_camera_yaw']).as_matrix()
        self.T_base_cam = pose_matrix(Rz @ T[:3, :3], T[:3, 3])
        self.T_world_fixed = pose_matrix(_rpy(p['fixed_camera_rpy_world']),
                                         np.asarray(p['fixed_camera_position_world']))
        self._K = None
        self._size = None
        self._info_error = ''
        self._image = None
        self._odom = None          # (x, y, yaw) in the odom frame, receipt time (s)
        self._odom_prev = None     # odometry (x, y, yaw) at the previous processed frame
        self._dots_prev = None
        self._last_log = None
        self.results: list[ObstacleResult] = []
        if self.eye_to_hand:
            self.create_subscription(Image, p['fixed_image_topic'], self._on_image, 2)
            self.create_subscription(CameraInfo, p['fixed_info_topic'], self._on_info, 10)
            if p['fixed_camera_pose_topic']:
                self.create_subscription(PoseStamped, p['fixed_camera_pose_topic'],
                                         self._on_fixed_pose, 10)
        else:
            self.create_subscription(Image, p['depth_topic'], self._on_image, 2)
            self.create_subscription(CameraInfo, p['depth_info_topic'], self._on_info, 10)
            if p['depth_camera_pose_topic']:
                self.create_subscription(PoseStamped, p['depth_camera_pose_topic'],
                                         self._on_depth_pose, 10)
            if p['memory']:
                self.create_subscription(Odometry, p['odom_topic'], self._on_odom, 20)
        self._pub_o = self.create_publisher(PointStamped, '/obstacle', 10)
        self._pub_s = self.create_publisher(DiagnosticStatus, '/obstacle/status', 10)
        self._image_stamp = None
        self.ticker = make_image_ticker(self, self.on_tick, p, lambda: self._image_stamp)

    def _now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    # --- inputs -------------------------------------------------------------------------

    def _on_info(self, msg: CameraInfo) -> None:
        try:
            self._K = cv.camera_info_k(msg)
        except InvalidInputError as exc:
            self._K, self._info_error = None, f'bad CameraInfo: {exc}'
            return
        self._info_error = ''
        self._size = (int(msg.width), int(msg.height)) if msg.width > 0 and msg.height > 0 \
            else None

    def _pose_from(self, msg: PoseStamped, frame: str, what: str) -> np.ndarray | None:
        try:
            R, p, _, frame_id = cv.pose_stamped_to_numpy(msg)
            if frame and frame_id and frame_id != frame:
                raise InvalidInputError(f'frame_id {frame_id!r} is not {frame!r}')
        except InvalidInputError as exc:
            self.get_logger().error(f'{what} pose rejected: {exc}')
            return None
        return pose_matrix(R, p)

    def _on_depth_pose(self, msg: PoseStamped) -> None:
        T = self._pose_from(msg, self.p['base_frame'], 'depth camera')
        if T is not None:
            self.T_base_cam = T

    def _on_fixed_pose(self, msg: PoseStamped) -> None:
        T = self._pose_from(msg, '', 'fixed camera')
        if T is not None:
            self.T_world_fixed = T

    def _on_odom(self, msg: Odometry) -> None:
        try:
            R, p, _, _ = cv.odometry_to_numpy(msg)
        except InvalidInputError as exc:
            self.get_logger().error(f'odometry rejected: {exc}')
            return
        self._odom = (np.array([p[0], p[1], math.atan2(R[1, 0], R[0, 0])]), self._now())

    def _on_image(self, msg: Image) -> None:
        self._image = msg
        self._image_stamp = cv.time_to_sec(msg.header.stamp)
        poke = getattr(getattr(self, 'ticker', None), 'poke', None)
        if poke is not None:
            poke()

    # --- processing ---------------------------------------------------------------------

    def process(self, msg: Image, t: float) -> ObstacleResult:
        """Return the obstacle of one image message (never raises on data)."""
        if self._K is None:
            reason = self._info_error or 'waiting for CameraInfo'
            return ObstacleResult(ERROR if self._info_error else WARN, 'bad input'
                                  if self._info_error else 'not visible', reason=reason)
        if self.eye_to_hand:
            return self._process_fixed(msg)
        return self._process_depth(msg, t)

    def _process_depth(self, msg: Image, t: float) -> ObstacleResult:
        K, size = self._K, self._size
        try:
            depth = depth_from_msg(msg, size)
            obs = detect_obstacle(depth, K, self.T_base_cam, self.vision.depth)
        except InvalidInputError as exc:
            obs = ObstacleObservation(ObstacleStatus.INVALID_INPUT, reason=str(exc))
        d = self.vision.depth
        wh = size or (int(msg.width), int(msg.height))
        reason = obs.reason
        rem = None
        if self.memory.params.enabled:
            fresh = self._odom is not None and self._now() - self._odom[1] <= \
                self.p['odom_timeout'] + 1e-9
            if fresh:
                cur = self._odom[0]
                if self._odom_prev is not None:
                    self.memory.propagate(relative_pose(self._odom_prev, cur))
                self._odom_prev = cur
                rem = self.memory.update(obs, t, lambda p: point_in_view(
                    p, K, wh, self.T_base_cam, d.min_range_m, d.max_range_m))
            else:
                self._odom_prev = None
                self.memory.reset()
                if not obs.visible:
                    reason = (reason + '; ' if reason else '') + 'memory idle: no fresh odometry'
        kept = rem is not None and rem.source is ObstacleSource.REMEMBERED
        if obs.visible and not kept:
            return ObstacleResult(OK, 'visible', np.array(obs.position_base), obs.distance_m,
                                  obs.radius_m, 0.0, reason='truncated at the image border'
                                  if obs.truncated else '')
        bad = obs.status is ObstacleStatus.INVALID_INPUT
        if kept:  # out of view, or a nearer out-of-view obstacle kept over a farther sighting
            pos = np.array(rem.position_base)
            r = rem.radius_m
            dist = float(np.linalg.norm(pos)) - (r if np.isfinite(r) else 0.0)
            return ObstacleResult(ERROR if bad else OK, 'bad input' if bad else 'remembered',
                                  pos, dist, r, rem.age_s,
                                  reason=(reason + '; ' if bad else '') + 'remembered obstacle')
        return ObstacleResult(ERROR if bad else OK, 'bad input' if bad else 'not visible',
                              reason=reason)

    def _order_dots(self, det: DotDetection, K, p) -> RobotOnGround | None:
        robot = robot_on_ground(det, K, self.T_world_fixed, p['pattern_position_base'][2],
                                self.vision.dot_pattern.rows, self.vision.dot_pattern.cols)
        if robot is None or self._dots_prev is not None:
            return robot
        dyaw = (robot.yaw - p['pattern_yaw_base'] - p['robot_yaw_hint_world'] + math.pi) % (
            2 * math.pi) - math.pi
        if abs(dyaw) > math.pi / 2:
            det = DotDetection(det.status, det.points_px[::-1].copy())
            robot = robot_on_ground(det, K, self.T_world_fixed, p['pattern_position_base'][2],
                                    self.vision.dot_pattern.rows, self.vision.dot_pattern.cols)
        self._dots_prev = None if robot is None else det.points_px
        return robot

    def _process_fixed(self, msg: Image) -> ObstacleResult:
        p, K = self.p, self._K
        try:
            image = rgb_from_msg(msg, self._size)
            det = detect_dots(image, self.vision.dot_pattern, self._dots_prev)
            first = self._dots_prev is None
            robot = self._order_dots(det, K, p) if det.ok else None
            if det.ok and not first:
                self._dots_prev = det.points_px
            if robot is None:
                self._dots_prev = None
                bad = det.status.value == 'invalid_input'
                return ObstacleResult(ERROR if bad else WARN, 'bad input' if bad else
                                      'not visible', reason='robot dot pattern not found: '
                                      f'{det.reason or "not on the ground plane"}')
            obst = detect_color_obstacle(image, K, self.T_world_fixed, self.vision.eye_to_hand)
        except (InvalidInputError, cv2.error) as exc:
            self._dots_prev = None
            return ObstacleResult(ERROR, 'bad input', reason=str(exc))
        if not obst.status.value == 'ok':
            bad = obst.status.value == 'invalid_input'
            return ObstacleResult(ERROR if bad else OK, 'bad input' if bad else 'not visible',
                                  reason=obst.reason)
        p_b, yaw_b = base_pose_from_pattern(robot, p['pattern_position_base'][:2],
                                            p['pattern_yaw_base'])
        pos = world_to_base(obst.position_world, p_b, yaw_b)
        return ObstacleResult(OK, 'visible', pos, float(np.linalg.norm(pos)))

    def on_tick(self, t: float) -> None:
        """Process the latest image received since the previous tick and publish."""
        msg, self._image = self._image, None
        if msg is None:
            return
        res = self.process(msg, t)
        self.results = (self.results + [res])[-50:]
        stamp = cv.time_to_sec(msg.header.stamp) or t
        if res.position_base is not None:
            self._pub_o.publish(cv.numpy_to_point_stamped(res.position_base, stamp,
                                                          self.p['base_frame']))
        self._publish_status(res, stamp)

    def _publish_status(self, res: ObstacleResult, stamp: float) -> None:
        key = (res.state, res.reason if res.level != OK else '')
        if key != self._last_log:
            log_at_level(self.get_logger(), res.level,
                         f'obstacle {res.state}' + (f': {res.reason}' if res.reason else ''))
            self._last_log = key

        def num(x: float) -> str:
            return f'{x:.4g}' if np.isfinite(x) else 'nan'

        pos = res.position_base if res.position_base is not None else (math.nan, math.nan)
        self._pub_s.publish(DiagnosticStatus(
            level=res.level, name=self.get_name(),
            message=res.state + (f': {res.reason}' if res.reason else ''),
            values=[KeyValue(key='state', value=res.state),
                    KeyValue(key='x_m', value=num(pos[0])),
                    KeyValue(key='y_m', value=num(pos[1])),
                    KeyValue(key='distance_m', value=num(res.distance_m)),
                    KeyValue(key='radius_m', value=num(res.radius_m)),
                    KeyValue(key='age_s', value=num(res.age_s)),
                    KeyValue(key='reason', value=res.reason),
                    KeyValue(key='image_stamp', value=f'{stamp:.9f}')]))


NODE = ObstacleDetectorNode


def main(argv=None) -> int:
    """Console script ``hvs-obstacle-detector``."""
    return run_node(ObstacleDetectorNode, argv)


if __name__ == '__main__':
    raise SystemExit(main())
