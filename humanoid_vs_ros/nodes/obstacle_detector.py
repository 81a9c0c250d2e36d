"""
Obstacle detector node: depth or fixed-camera image in; obstacle in the robot base frame out.

Wraps :class:`humanoid_vs_ros.vision.obstacle_detector.DepthObstacleDetector` (eye-in-hand, paper
§5.2.2) and :class:`~humanoid_vs_ros.vision.obstacle_detector.FixedCameraObstacleDetector`
(eye-to-hand, §5.2.1): one ``update`` per processed image.

Topics (standard types only):

* eye-in-hand, in ``depth_topic`` (sensor_msgs/Image, 32FC1 metres or 16UC1 millimetres as a
  robot's camera driver sends; 0 / NaN = no return), ``depth_info_topic`` (CameraInfo), optionally
  ``depth_camera_pose_topic`` (geometry_msgs/PoseStamped, the depth optical frame in the base
  frame; otherwise the fixed head-mount parameters) and ``odom_topic`` (nav_msgs/Odometry, and
  its batch ``<odom_topic>/batch``, trajectory_msgs/MultiDOFJointTrajectory; used only with
  ``memory: true`` to carry a remembered obstacle with the robot's motion) and ``base_pose_topic``
  (geometry_msgs/PoseStamped, the servo controller's drift-free base pose in the target view's
  base frame; with ``memory: true`` the pose stamped with the depth frame's stamp anchors the
  remembered obstacle, :mod:`humanoid_vs_ros.vision.obstacle_memory`; in lockstep the servo
  controller in ``upstream`` makes it there at the frame's tick, otherwise the odometry carries
  the obstacle, with its larger bound).
* eye-to-hand, in ``fixed_image_topic`` (Image rgb8 / bgr8), ``fixed_info_topic`` (CameraInfo),
  optionally ``fixed_camera_pose_topic`` (PoseStamped, the fixed optical frame in the world).
* out ``/obstacle`` (geometry_msgs/PointStamped, ``base_frame``, z = 0: the obstacle centre
  x_o of eq. (33) on the floor), published ONLY while an obstacle is known (seen this frame or
  remembered), once per processed frame.
* out ``/vs/scene`` (visualization_msgs/MarkerArray, namespace ``perceived_obstacle``, frame
  ``world``), once per processed frame while someone subscribes: the obstacle as perceived,
  placed in the world with the odometry of ``odom_topic`` (of an earlier tick, by stamp, as the
  memory); remembered ones grey and translucent; deleted while nothing is known or without
  odometry.
* out ``/obstacle/status`` (diagnostic_msgs/DiagnosticStatus): ``message`` starts with
  ``visible``, ``remembered``, ``not visible`` or ``bad input``; level OK, except bad input
  (ERROR) and, eye-to-hand, robot pattern not found (WARN); ``values`` hold ``state``,
  ``x_m``, ``y_m``, ``distance_m``, ``radius_m``, ``age_s``, ``reason``, ``image_stamp`` and
  ``bound_m`` (a remembered obstacle's error bound: /obstacle is its position moved toward the
  robot by it).

The node is due at its camera's frames (``tick_on: [auto]``); ``latency_frames`` pipelines it as
the tracker (:mod:`humanoid_vs_ros.nodes.tracker`): the obstacle of frame n, computed with the
tick time of frame n, is published at the tick of frame n + k.
"""

from bisect import bisect_left, insort
import math

from diagnostic_msgs.msg import DiagnosticStatus, KeyValue
from geometry_msgs.msg import PointStamped, PoseStamped
from humanoid_vs_ros.config import ParamSpec
from humanoid_vs_ros.core.servo_task import rpy_matrix
from humanoid_vs_ros.core.spatial import pose_matrix
from humanoid_vs_ros.errors import InvalidInputError
from humanoid_vs_ros.lockstep.ticker import check_tick_params, image_ready, make_ticker, poke
from humanoid_vs_ros.lockstep.ticker import tick_specs
from humanoid_vs_ros.ros import conversions as msgs
from humanoid_vs_ros.ros import interfaces
from humanoid_vs_ros.ros.params import setup_node_params
from humanoid_vs_ros.ros.runner import log_at_level, run_node
from humanoid_vs_ros.sim.scene_markers import perceived_obstacle_items
from humanoid_vs_ros.vision.config import load_vision_config, VisionConfig
from humanoid_vs_ros.vision.obstacle_detector import depth_camera_pose, DEPTH_CAMERA_SPECS
from humanoid_vs_ros.vision.obstacle_detector import DepthObstacleDetector
from humanoid_vs_ros.vision.obstacle_detector import FixedCameraObstacleDetector
from humanoid_vs_ros.vision.results import Level, ObstacleResult
from nav_msgs.msg import Odometry
import numpy as np
from rclpy.node import Node
from sensor_msgs.msg import CameraInfo, Image
from trajectory_msgs.msg import MultiDOFJointTrajectory
from visualization_msgs.msg import MarkerArray

#: odometry samples kept for the memory (0.4 s at 100 Hz)
_ODOM_SAMPLES = 40
#: base poses kept for the memory (one per camera frame)
_POSE_SAMPLES = 10

SPECS = (
    ParamSpec('configuration', 'str', 'eye_in_hand (head depth camera) | eye_to_hand (fixed '
              'camera) (Fig. 1)', choices=('eye_in_hand', 'eye_to_hand'),
              default='eye_in_hand'),
    ParamSpec('depth_topic', 'str', 'eye-in-hand depth image topic',
              default=interfaces.CAMERAS['depth'][0]),
    ParamSpec('depth_info_topic', 'str', 'eye-in-hand depth CameraInfo topic',
              default=interfaces.CAMERAS['depth'][1]),
) + DEPTH_CAMERA_SPECS + (
    ParamSpec('depth_camera_pose_topic', 'str', 'PoseStamped of the depth optical frame in '
              'base_frame, overriding the three above (empty: off)', default=''),
    ParamSpec('memory', 'bool', 'keep an obstacle that left the field of view, anchored on the '
              'base pose, else moved with the odometry (beyond the paper)', default=False),
    ParamSpec('odom_topic', 'str', 'robot odometry (world frame) for the memory and the '
              'perceived obstacle on /vs/scene', default='/odom'),
    ParamSpec('odom_timeout', 'float', 'odometry older than this cannot move the memory (the '
              'remembered obstacle is dropped)', 's', low=0.0, high=10.0, low_open=True,
              default=0.5),
    ParamSpec('base_pose_topic', 'str', 'drift-free base pose (PoseStamped, a fixed frame) '
              'anchoring the memory (empty: odometry only)', default=interfaces.BASE_POSE),
    ParamSpec('base_pose_tolerance', 'float', 'a base pose anchors the depth frame whose stamp '
              'is this close to its own (the same frame)', 's', low=0.0, high=1.0,
              default=0.001),
    ParamSpec('fixed_image_topic', 'str', 'eye-to-hand fixed camera image topic',
              default=interfaces.CAMERAS['fixed'][0]),
    ParamSpec('fixed_info_topic', 'str', 'eye-to-hand fixed camera CameraInfo topic',
              default=interfaces.CAMERAS['fixed'][1]),
    ParamSpec('fixed_camera_position_world', 'float_list', 'fixed camera optical centre in the '
              'world', 'm', low=-100.0, high=100.0, length=3, default=[-0.5, 0.0, 2.6]),
    ParamSpec('fixed_camera_rpy_world', 'float_list', 'fixed optical frame roll-pitch-yaw in '
              'the world', 'rad', low=-7.0, high=7.0, length=3,
              default=[3.14159265, 0.0, -1.5707963]),
    ParamSpec('fixed_camera_pose_topic', 'str', 'PoseStamped of the fixed optical frame in the '
              'world, overriding the two above (empty: off)', default=''),
    ParamSpec('pattern_position_base', 'float_list', 'dot pattern centre in the base frame, z '
              'its height above the floor', 'm', low=-2.0, high=2.0, length=3,
              default=[0.0, 0.0, 0.55]),
    ParamSpec('pattern_yaw_base', 'float', "yaw of the pattern's column axis from the base x "
              'axis', 'rad', low=-3.2, high=3.2, default=0.0),
    ParamSpec('robot_yaw_hint_world', 'float', 'robot yaw expected at the first detection '
              "(resolves the grid's 180 deg ambiguity)", 'rad', low=-3.2, high=3.2,
              default=0.0),
    ParamSpec('base_frame', 'str', 'frame_id of /obstacle (x forward, y left, z up)',
              default='base_link'),
    ParamSpec('vision_config', 'str', 'vision parameter file (empty: config/vision.yaml)',
              default=''),
) + tick_specs(control_period=0.0, ready_timeout=0.05, image=True)


def default_tick_on(p: dict) -> list[str]:
    """Return when the node runs (``tick_on: [auto]``): its configuration's camera frames."""
    return ['camera:fixed' if p['configuration'] == 'eye_to_hand' else 'camera:depth']


class ObstacleDetectorNode(Node):
    """rclpy wrapper of the depth / fixed-camera obstacle detectors (see module docstring)."""

    def __init__(self, *, context=None, name: str = 'obstacle_detector', cli_args=None) -> None:
        """Declare parameters, load the vision config, wire topics."""
        super().__init__(name, context=context, cli_args=cli_args,
                         use_global_arguments=cli_args is None)
        self.p = p = setup_node_params(self, SPECS)
        check_tick_params(p, name)
        self.vision: VisionConfig = load_vision_config(p['vision_config'] or None)
        self.eye_to_hand = p['configuration'] == 'eye_to_hand'
        self.depth = DepthObstacleDetector(self.vision, p['memory'], depth_camera_pose(
            p['depth_camera_position_base'], p['depth_camera_pitch'], p['depth_camera_yaw']))
        self.fixed = FixedCameraObstacleDetector(
            self.vision, pose_matrix(rpy_matrix(p['fixed_camera_rpy_world']),
                                     np.asarray(p['fixed_camera_position_world'])),
            p['pattern_position_base'], p['pattern_yaw_base'], p['robot_yaw_hint_world'])
        self._K = None
        self._size = None
        self._info_error = ''
        self._image = None
        self._odom_t: list[float] = []            # stamps (s) of the odometry samples
        self._odom_pose: dict[float, np.ndarray] = {}  # stamp -> (x, y, yaw), odom frame
        self._base_poses: list[tuple[float, np.ndarray]] = []  # (stamp s, (x, y, yaw)), anchor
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
        # the odometry (per tick, in the walking generator's batches): memory and /vs/scene
        self.create_subscription(Odometry, p['odom_topic'], self._on_odom, 20)
        self.create_subscription(MultiDOFJointTrajectory, interfaces.batch_topic(p['odom_topic']),
                                 self._on_odom_batch, 20)
        if p['memory'] and p['base_pose_topic'] and not self.eye_to_hand:
            self.create_subscription(PoseStamped, p['base_pose_topic'], self._on_base_pose, 10)
        self._pub_o = self.create_publisher(PointStamped, interfaces.OBSTACLE, 10)
        self._pub_scene = self.create_publisher(MarkerArray, interfaces.SCENE, 5)
        self._pub_s = self.create_publisher(DiagnosticStatus, interfaces.OBSTACLE_STATUS, 10)
        self._image_stamp = None
        self._held: list[tuple] = []   # (result, image stamp s, tick s) not yet published
        self.ticker = make_ticker(self, self.on_tick, p['tick_source'], p['control_period'],
                                  p['upstream'], p['ready_timeout'],
                                  image_ready(lambda: self._image_stamp, p['image_period'])
                                  if p['tick_source'] == 'clock' else None,
                                  after_ack=self.after_ack, deliver=[self._pub_o])
        self.latency = (p['latency_frames'] if p['tick_source'] == 'clock'
                        and getattr(self.ticker, 'mode', '') == 'lockstep' else 0)

    # --- inputs -------------------------------------------------------------------------

    def _on_info(self, msg: CameraInfo) -> None:
        try:
            self._K = msgs.camera_info_k(msg)
        except InvalidInputError as exc:
            self._K, self._info_error = None, f'bad CameraInfo: {exc}'
            return
        self._info_error = ''
        self._size = (int(msg.width), int(msg.height)) if msg.width > 0 and msg.height > 0 \
            else None

    def _pose_from(self, msg: PoseStamped, frame: str, what: str) -> np.ndarray | None:
        try:
            R, p, _, frame_id = msgs.pose_stamped_to_numpy(msg)
            if frame and frame_id and frame_id != frame:
                raise InvalidInputError(f'frame_id {frame_id!r} is not {frame!r}')
        except InvalidInputError as exc:
            self.get_logger().error(f'{what} pose rejected: {exc}')
            return None
        return pose_matrix(R, p)

    def _on_depth_pose(self, msg: PoseStamped) -> None:
        T = self._pose_from(msg, self.p['base_frame'], 'depth camera')
        if T is not None:
            self.depth.T_base_cam = T

    def _on_fixed_pose(self, msg: PoseStamped) -> None:
        T = self._pose_from(msg, '', 'fixed camera')
        if T is not None:
            self.fixed.T_world_fixed = T

    def _add_odom(self, stamp: float, pose) -> None:
        if stamp not in self._odom_pose:
            insort(self._odom_t, stamp)
        self._odom_pose[stamp] = np.asarray(pose, float)
        while len(self._odom_t) > _ODOM_SAMPLES:
            del self._odom_pose[self._odom_t.pop(0)]

    def _on_odom(self, msg: Odometry) -> None:
        try:
            R, p, _, stamp = msgs.odometry_to_numpy(msg)
        except InvalidInputError as exc:
            self.get_logger().error(f'odometry rejected: {exc}')
            return
        self._add_odom(stamp, [p[0], p[1], math.atan2(R[1, 0], R[0, 0])])

    def _on_odom_batch(self, msg: MultiDOFJointTrajectory) -> None:
        try:
            times, poses = msgs.odometry_batch_to_numpy(msg)
        except InvalidInputError as exc:
            self.get_logger().error(f'odometry batch rejected: {exc}')
            return
        for t_ns, pose in zip(times, poses):
            self._add_odom(t_ns * 1e-9, pose)

    def _on_base_pose(self, msg: PoseStamped) -> None:
        try:
            R, pos, stamp, _ = msgs.pose_stamped_to_numpy(msg)
        except InvalidInputError as exc:
            self.get_logger().error(f'base pose rejected: {exc}')
            return
        self._base_poses = (self._base_poses + [(stamp, np.array(
            [pos[0], pos[1], math.atan2(R[1, 0], R[0, 0])]))])[-_POSE_SAMPLES:]

    def _base_pose_at(self, stamp: float) -> np.ndarray | None:
        """Return the base pose (x, y, yaw) stamped within base_pose_tolerance of ``stamp``."""
        tol = self.p['base_pose_tolerance'] + 1e-9
        return next((b for s, b in reversed(self._base_poses) if abs(s - stamp) <= tol), None)

    def _on_image(self, msg: Image) -> None:
        self._image = msg
        self._image_stamp = msgs.time_to_sec(msg.header.stamp)
        poke(getattr(self, 'ticker', None))

    # --- processing ---------------------------------------------------------------------

    def process(self, msg: Image, t: float) -> ObstacleResult:
        """Return the obstacle of one image message at tick ``t`` (never raises on data)."""
        if self._K is None:
            reason = self._info_error or 'waiting for CameraInfo'
            return ObstacleResult(Level.ERROR if self._info_error else Level.WARN,
                                  'bad input' if self._info_error else 'not visible',
                                  reason=reason)
        if self.eye_to_hand:
            try:
                image = msgs.camera_image_to_numpy(msg, self._size, ('rgb8', 'bgr8'))
            except InvalidInputError as exc:
                return self.fixed.update(None, self._K,
                                         f'{exc} (the obstacle is found by its colour)')
            return self.fixed.update(image, self._K)
        size = self._size or (int(msg.width), int(msg.height))
        odom = self._odom_before(t)
        pose = self._base_pose_at(msgs.time_to_sec(msg.header.stamp) or t)
        try:
            depth = msgs.depth_to_numpy(msg, self._size)
        except InvalidInputError as exc:
            return self.depth.update(None, self._K, size, t, odom, str(exc), pose)
        return self.depth.update(depth, self._K, size, t, odom, base_pose=pose)

    def _odom_before(self, t: float) -> np.ndarray | None:
        """
        Return the odometry (x, y, yaw) of an earlier tick than ``t`` if fresh, else None.

        By its stamp: the same run gives the same memory whatever the transport delivered first
        (the odometry of tick t may arrive before it).
        """
        i = bisect_left(self._odom_t, t - 1e-9)
        if i and t - self._odom_t[i - 1] <= self.p['odom_timeout'] + 1e-9:
            return self._odom_pose[self._odom_t[i - 1]]
        return None

    def on_tick(self, t: float) -> None:
        """Publish the result due at this tick (tracker module docstring: latency_frames)."""
        if self.latency == 0:
            self._process_latest(t)
        if self._held and len(self._held) >= max(1, self.latency):
            self._publish_result(*self._held.pop(0))

    def after_ack(self, t: float) -> None:
        """With a latency, process the tick's image after its acknowledgement."""
        if self.latency > 0:
            self._process_latest(t)

    def _process_latest(self, t: float) -> None:
        """Process the latest image received since the previous tick; hold its result."""
        msg, self._image = self._image, None
        if msg is None:
            return
        res = self.process(msg, t)
        self.results = (self.results + [res])[-50:]
        self._held.append((res, msgs.time_to_sec(msg.header.stamp) or t, t))

    def _publish_result(self, res: ObstacleResult, stamp: float, t: float) -> None:
        """Publish a held result (``t``: the tick of its frame, whose odometry places it)."""
        if res.position_base is not None:
            self._pub_o.publish(msgs.numpy_to_point_stamped(res.position_base, stamp,
                                                            self.p['base_frame']))
        self._publish_status(res, stamp)
        self._publish_scene(res, t, stamp)

    def _publish_scene(self, res: ObstacleResult, t: float, stamp: float) -> None:
        """Publish the perceived obstacle in the world (base frame composed with the odometry)."""
        if self._pub_scene.get_subscription_count() == 0:   # display only: skipped unread
            return
        odom = self._odom_before(t)
        world = None
        if res.position_base is not None and odom is not None:
            c, s = math.cos(odom[2]), math.sin(odom[2])
            bx, by = (float(v) for v in res.position_base[:2])
            world = (odom[0] + c * bx - s * by, odom[1] + s * bx + c * by)
        self._pub_scene.publish(msgs.scene_to_cdr(
            perceived_obstacle_items(world, res.radius_m, res.state == 'remembered'), stamp,
            interfaces.SCENE_FRAME))

    def _publish_status(self, res: ObstacleResult, stamp: float) -> None:
        key = (res.state, res.reason if res.level != Level.OK else '')
        if key != self._last_log:
            log_at_level(self.get_logger(), msgs.diagnostic_level(res.level),
                         f'obstacle {res.state}' + (f': {res.reason}' if res.reason else ''))
            self._last_log = key

        def num(x: float) -> str:
            return f'{x:.4g}' if np.isfinite(x) else 'nan'

        pos = res.position_base if res.position_base is not None else (math.nan, math.nan)
        self._pub_s.publish(DiagnosticStatus(
            level=msgs.diagnostic_level(res.level), name=self.get_name(),
            message=res.state + (f': {res.reason}' if res.reason else ''),
            values=[KeyValue(key='state', value=res.state),
                    KeyValue(key='x_m', value=num(pos[0])),
                    KeyValue(key='y_m', value=num(pos[1])),
                    KeyValue(key='distance_m', value=num(res.distance_m)),
                    KeyValue(key='radius_m', value=num(res.radius_m)),
                    KeyValue(key='age_s', value=num(res.age_s)),
                    KeyValue(key='reason', value=res.reason),
                    KeyValue(key='image_stamp', value=f'{stamp:.9f}'),
                    KeyValue(key='bound_m', value=num(res.bound_m))]))


NODE = ObstacleDetectorNode


def main(argv=None) -> int:
    """Console script ``hvs-obstacle-detector``."""
    return run_node(ObstacleDetectorNode, argv)


if __name__ == '__main__':
    raise SystemExit(main())
