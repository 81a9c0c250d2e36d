"""
Camera / feature tracker node: image + CameraInfo in; homography, correspondences, status out.

Thin wrapper of :class:`humanoid_vs_ros.vision.tracker.FeatureTracker` (eye-in-hand, paper
§5.1) and of :func:`humanoid_vs_ros.vision.eye_to_hand.detect_dots` /
:func:`~humanoid_vs_ros.vision.eye_to_hand.pattern_homography` (eye-to-hand, §5.2.1).

Topics (standard types only):

* in ``image_topic`` (sensor_msgs/Image, rgb8 / bgr8 / mono8) and ``camera_info_topic``
  (sensor_msgs/CameraInfo); empty topic parameters mean the configuration's defaults:
  ``/camera/front/*`` (eye-in-hand, head camera) or ``/fixed_camera/*`` (eye-to-hand).
* in ``target_image_topic`` (sensor_msgs/Image, transient_local QoS: the sim bridge publishes
  it once): eye-in-hand the camera view at the goal pose (I*), eye-to-hand the fixed camera's
  view of the robot at the desired pose (its dots are the desired dots). Alternatively
  ``target_image_file`` (any image file OpenCV reads) or, eye-to-hand, ``desired_dots_px``.
* out ``/vs/homography`` (std_msgs/Float64MultiArray): G, p_cur ~ G p_ref, 3x3 row-major,
  layout label ``G_cur_from_ref_px`` (the format of
  :func:`humanoid_vs_ros.ros.conversions.homography_to_msg`); an array with the label and no
  data means "target lost" (also for bad input and while no target is known).
* out ``/vs/correspondences`` (Float64MultiArray, layout [N, 4], label ``uv_ref_uv_cur_px``):
  one row [u_target, v_target, u_current, v_current] (pixels) per inlier; N = 0 when lost.
* out ``/vs/tracker_status`` (diagnostic_msgs/DiagnosticStatus): level OK (tracking), WARN
  (re-initialising, lost, waiting for the target or CameraInfo), ERROR (bad input: encoding,
  size mismatch with CameraInfo, empty or black image, unusable target image); ``message`` is
  ``<state>: <reason>`` and ``values`` hold ``state``, ``inliers``, ``rms_px``, ``reason``,
  ``reinitialised`` and ``image_stamp`` (s, the header stamp of the processed image).

One image is processed per tick (the latest one received since the previous tick), so in
lockstep the homography of the image stamped t_k is published, and the tick acknowledged, at
t_k; the servo controller waits for that ack (its ``upstream: [tracker]``). Bad input never
raises in a callback and never yields a homography: the "lost" array is published and one log
line names the problem (once per change of state or problem).

Eye-to-hand decision: dots are ordered (:func:`detect_dots`) against the previous frame's
detection; at the first frame and after a loss, without a reference (the canonical ordering,
the same rule as for the desired image), which pairs the right dots while the pattern's
in-image orientation is within +-90 degrees of the desired one. All ``rows * cols`` dots are
correspondences; ``rms_px`` is the residual of the least-squares G on them.
"""

from dataclasses import dataclass, replace
from pathlib import Path
from typing import Callable

import cv2
from diagnostic_msgs.msg import DiagnosticStatus, KeyValue
from humanoid_vs_ros.errors import DegenerateGeometryError, InvalidInputError
from humanoid_vs_ros.errors import InvalidParameterError
from humanoid_vs_ros.ros import conversions as cv
from humanoid_vs_ros.ros.lockstep import LockstepParticipant
from humanoid_vs_ros.ros.params import ParamSpec
from humanoid_vs_ros.ros.runner import (check_image_tick, IMAGE_TICK_SPECS, log_at_level,
                                        make_ticker, run_node, setup_node_params)
from humanoid_vs_ros.vision import features as ft
from humanoid_vs_ros.vision.checks import gray_from_image
from humanoid_vs_ros.vision.config import load_vision_config, VisionConfig
from humanoid_vs_ros.vision.eye_to_hand import detect_dots, DotPatternParams
from humanoid_vs_ros.vision.eye_to_hand import pattern_homography
from humanoid_vs_ros.vision.tracker import FeatureTracker, TrackStatus
import numpy as np
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import CameraInfo, Image
from std_msgs.msg import Float64MultiArray

CORRESPONDENCES_LABEL = 'uv_ref_uv_cur_px'
TRACKER_ENCODINGS = ('rgb8', 'bgr8', 'mono8')
DEFAULT_TOPICS = {
    'eye_in_hand': ('/camera/front/image_raw', '/camera/front/camera_info'),
    'eye_to_hand': ('/fixed_camera/image_raw', '/fixed_camera/camera_info'),
}

#: QoS of the target image: published once by the sim bridge, kept for late subscribers.
TARGET_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                        reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.TRANSIENT_LOCAL)

OK, WARN, ERROR = DiagnosticStatus.OK, DiagnosticStatus.WARN, DiagnosticStatus.ERROR


@dataclass(frozen=True)
class FrameResult:
    """
    Outcome of one frame.

    Fields: ``level`` (DiagnosticStatus level), ``state`` (ok, reinitialising, lost,
    bad_input, no_target), ``G`` (3, 3) or None (never set unless state is ok),
    ``points_target`` / ``points_current`` (N, 2) pixels, ``rms_px``, ``reinitialised``,
    ``reason``.
    """

    level: bytes
    state: str
    G: np.ndarray | None = None
    points_target: np.ndarray | None = None
    points_current: np.ndarray | None = None
    rms_px: float = float('nan')
    reinitialised: bool = False
    reason: str = ''

    @property
    def inliers(self) -> int:
        """Return the number of correspondences."""
        return 0 if self.points_target is None else len(self.points_target)


def bad_input(reason: str) -> FrameResult:
    """Return the ERROR result of an unusable input (no homography)."""
    return FrameResult(ERROR, 'bad_input', reason=reason)


def image_from_msg(msg: Image, size: tuple[int, int] | None) -> np.ndarray:
    """
    Return the pixels of a tracker image: (h, w, 3) RGB or (h, w) mono uint8.

    ``size`` = (width, height) announced by CameraInfo (None: not checked). Raises
    InvalidInputError naming the problem (encoding, layout, size mismatch).
    """
    if msg.encoding not in TRACKER_ENCODINGS:
        raise InvalidInputError(f'image encoding {msg.encoding!r} is not one of '
                                f'{list(TRACKER_ENCODINGS)}')
    if size is not None and (int(msg.width), int(msg.height)) != tuple(size):
        raise InvalidInputError(f'image size {msg.width}x{msg.height} differs from the '
                                f'CameraInfo size {size[0]}x{size[1]}')
    a = cv.image_to_numpy(msg)
    if msg.encoding == 'bgr8':
        a = np.ascontiguousarray(a[..., ::-1])
    return a


def load_image_file(path: str) -> np.ndarray:
    """Return an image file as RGB uint8 (h, w, 3); raise InvalidParameterError if unreadable."""
    img = cv2.imread(str(path), cv2.IMREAD_COLOR) if Path(path).is_file() else None
    if img is None:
        raise InvalidParameterError(f'parameter target_image_file = {path!r}: not a readable '
                                    'image file')
    return cv2.cvtColor(img, cv2.COLOR_BGR2RGB)


def correspondences_msg(points_target: np.ndarray | None,
                        points_current: np.ndarray | None) -> Float64MultiArray:
    """Return the /vs/correspondences array (N, 4): [u_t, v_t, u_c, v_c] rows (N may be 0)."""
    if points_target is None or len(points_target) == 0:
        return cv.numpy_to_float64_array(np.zeros((0, 4)), CORRESPONDENCES_LABEL)
    rows = np.hstack([np.asarray(points_target, float).reshape(-1, 2),
                      np.asarray(points_current, float).reshape(-1, 2)])
    return cv.numpy_to_float64_array(rows, CORRESPONDENCES_LABEL)


def correspondences_from_msg(msg: Float64MultiArray) -> np.ndarray:
    """Return the (N, 4) rows of a /vs/correspondences message (N = 0 when lost)."""
    dims = msg.layout.dim
    if len(dims) != 2 or dims[0].label != CORRESPONDENCES_LABEL or dims[1].size != 4:
        raise InvalidInputError('not a correspondences array (label '
                                f'{CORRESPONDENCES_LABEL!r}, [N, 4])')
    n = int(dims[0].size)
    a = cv.float64_array_to_numpy(msg, CORRESPONDENCES_LABEL, (n, 4))
    return np.zeros((0, 4)) if a is None else a


class DotPatternTracker:
    """
    Eye-to-hand tracker: G from the desired dot image to the current one (ROS-free).

    ``desired_px`` (rows * cols, 2): ordered desired dot centres (pixels). ``update(image)``
    never raises on data (see the module docstring for the ordering rule).
    """

    def __init__(self, desired_px: np.ndarray, params: DotPatternParams,
                 min_contrast: float) -> None:
        """Keep the desired dots; no previous detection yet."""
        n = params.rows * params.cols
        desired = np.asarray(desired_px, float)
        if desired.shape != (n, 2) or not np.all(np.isfinite(desired)):
            raise InvalidInputError(f'desired dots must be {n} finite (u, v) pairs, got '
                                    f'shape {desired.shape}')
        self.desired_px = desired
        self.params = params
        self.min_contrast = min_contrast
        self._previous = None

    @classmethod
    def from_target_image(cls, image: np.ndarray, params: DotPatternParams,
                          min_contrast: float) -> 'DotPatternTracker':
        """Detect the desired dots in the target image; InvalidInputError if not found."""
        det = detect_dots(image, params)
        if not det.ok:
            raise InvalidInputError(f'dot pattern not found in the target image: {det.reason}')
        return cls(det.points_px, params, min_contrast)

    def update(self, image: np.ndarray) -> FrameResult:
        """Detect the dots in ``image`` and return G desired -> current (or a status)."""
        gray, reason = gray_from_image(image, None, self.min_contrast)
        if gray is None:
            self._previous = None
            return bad_input(reason)
        det = detect_dots(gray, self.params, self._previous)
        if not det.ok:
            self._previous = None
            return FrameResult(WARN, 'lost', reason=f'dot pattern not found: {det.reason}')
        G = pattern_homography(self.desired_px, det.points_px)
        if G is None:
            self._previous = None
            return FrameResult(WARN, 'lost', reason='degenerate dot homography')
        self._previous = det.points_px
        return FrameResult(OK, 'ok', G=G, points_target=self.desired_px,
                           points_current=np.array(det.points_px),
                           rms_px=ft.reprojection_rms(G, self.desired_px, det.points_px))


def track_frame(tracker: FeatureTracker, image: np.ndarray) -> FrameResult:
    """Run one eye-in-hand tracker update and map its output to a :class:`FrameResult`."""
    p = tracker.params
    gray, reason = gray_from_image(image, (p.image_width, p.image_height), p.min_contrast)
    if gray is None:
        tracker.reset_tracks()
        return bad_input(reason)
    out = tracker.update(gray, validated=True)  # gray passed the tracker's own checks
    if out.ok:
        return FrameResult(OK, 'ok', G=np.array(out.G), points_target=np.array(out.points_target),
                           points_current=np.array(out.points_current), rms_px=out.rms_px,
                           reinitialised=out.reinitialised, reason='tracking')
    state = 'lost' if out.status is TrackStatus.LOST else 'reinitialising'
    return FrameResult(WARN, state, reason=out.reason)


def make_image_ticker(node, on_tick: Callable[[float], None], p: dict,
                      last_image_stamp: Callable[[], float | None]):
    """
    Return :func:`make_ticker`'s ticker, waiting in clock mode for the image of the tick.

    With ``tick_source: clock`` and ``image_period`` > 0 the tick t runs once an image stamped
    after t - image_period has arrived (at most ``ready_timeout`` wall seconds, then with the
    latest one), on top of the ``upstream`` acks; before the first image it does not wait. The
    camera's header stamps must then be simulation time (the sim bridge stamps them t_k), which
    makes lockstep runs independent of transport delays. Otherwise (``image_period`` 0 or timer
    mode) this is :func:`make_ticker` unchanged.
    """
    if p['tick_source'] != 'clock' or p['image_period'] <= 0:
        return make_ticker(node, on_tick, p['control_period'], p['tick_source'], p['upstream'],
                           p['ready_timeout'])
    names = [u for u in p['upstream'] if u]
    holder = []

    def ready(t: float) -> bool:
        s = last_image_stamp()
        fresh = s is None or s > t - p['image_period'] + 1e-6
        return fresh and all(holder[0].peer_acked(u, t) for u in names)

    holder.append(LockstepParticipant(node, on_tick, period=p['control_period'], ready=ready,
                                      ready_timeout=p['ready_timeout']))
    return holder[0]


SPECS = (
    ParamSpec('configuration', 'str', 'camera configuration (Fig. 1)',
              choices=('eye_in_hand', 'eye_to_hand')),
    ParamSpec('image_topic', 'str', 'camera image topic (empty: configuration default)'),
    ParamSpec('camera_info_topic', 'str', 'CameraInfo topic (empty: configuration default)'),
    ParamSpec('target_image_topic', 'str', 'target image topic (transient_local)'),
    ParamSpec('target_image_file', 'str', 'target image file instead of the topic (empty: '
              'topic)'),
    ParamSpec('desired_dots_px', 'float_list', 'eye-to-hand desired dots u0, v0, u1, ... '
              '(empty: from the target image)', 'px', low=-1e5, high=1e5),
    ParamSpec('vision_config', 'str', 'vision parameter file (empty: config/vision.yaml)'),
) + IMAGE_TICK_SPECS


class TrackerNode(Node):
    """rclpy wrapper of the feature / dot-pattern trackers (see module docstring)."""

    def __init__(self, *, context=None, name: str = 'tracker', cli_args=None) -> None:
        """Declare parameters, load the vision config, wire topics."""
        super().__init__(name, context=context, cli_args=cli_args,
                         use_global_arguments=cli_args is None)
        self.p = p = setup_node_params(self, SPECS, 'tracker')
        check_image_tick(p, name)
        self.vision: VisionConfig = load_vision_config(p['vision_config'] or None)
        self.eye_to_hand = p['configuration'] == 'eye_to_hand'
        n_dots = self.vision.dot_pattern.rows * self.vision.dot_pattern.cols
        dots = p['desired_dots_px']
        if dots and len(dots) != 2 * n_dots:
            raise InvalidParameterError(
                f'parameter {name}.desired_dots_px has {len(dots)} values; valid: empty or '
                f'{2 * n_dots} (u, v of {n_dots} dots) px')
        self._desired_dots = np.array(dots, float).reshape(-1, 2) if dots else None
        self._target = load_image_file(p['target_image_file']) if p['target_image_file'] \
            else None
        image_topic, info_topic = DEFAULT_TOPICS[p['configuration']]
        self._K = None
        self._size = None
        self._core = None          # FeatureTracker or DotPatternTracker
        self._core_error = ''
        self._image = None         # latest unprocessed Image message
        self._last_log = None
        self.results: list[FrameResult] = []   # kept short; for in-process inspection
        self.create_subscription(Image, p['image_topic'] or image_topic, self._on_image, 2)
        self.create_subscription(CameraInfo, p['camera_info_topic'] or info_topic,
                                 self._on_info, 10)
        if not p['target_image_file'] and not (self.eye_to_hand and dots):
            self.create_subscription(Image, p['target_image_topic'], self._on_target,
                                     TARGET_QOS)
        self._pub_h = self.create_publisher(Float64MultiArray, '/vs/homography', 10)
        self._pub_c = self.create_publisher(Float64MultiArray, '/vs/correspondences', 10)
        self._pub_s = self.create_publisher(DiagnosticStatus, '/vs/tracker_status', 10)
        self._image_stamp = None
        self.ticker = make_image_ticker(self, self.on_tick, p, lambda: self._image_stamp)

    # --- inputs -------------------------------------------------------------------------

    def _on_info(self, msg: CameraInfo) -> None:
        try:
            K = cv.camera_info_k(msg)
        except InvalidInputError as exc:
            self._K, self._core = None, None
            self._core_error = f'bad CameraInfo: {exc}'
            return
        if self._core_error.startswith('bad CameraInfo'):
            self._core_error = ''
        size = (int(msg.width), int(msg.height)) if msg.width > 0 and msg.height > 0 else None
        if self._K is None or not np.array_equal(K, self._K) or size != self._size:
            self._K, self._size, self._core = K, size, None

    def _on_target(self, msg: Image) -> None:
        try:
            self._target = image_from_msg(msg, None)
        except InvalidInputError as exc:
            self._target = None
            self._core_error = f'bad target image message: {exc}'
        self._core = None

    def _on_image(self, msg: Image) -> None:
        self._image = msg
        self._image_stamp = cv.time_to_sec(msg.header.stamp)
        poke = getattr(getattr(self, 'ticker', None), 'poke', None)
        if poke is not None:
            poke()

    # --- processing ---------------------------------------------------------------------

    def _build_core(self) -> None:
        """Build the tracker once the target and K are known (sets ``_core_error`` if not)."""
        if self._K is None:
            self._core_error = self._core_error or 'waiting for CameraInfo'
            return
        v = self.vision
        try:
            if self.eye_to_hand:
                if self._desired_dots is not None:
                    self._core = DotPatternTracker(self._desired_dots, v.dot_pattern,
                                                   v.dot_pattern.min_contrast)
                elif self._target is not None:
                    self._core = DotPatternTracker.from_target_image(
                        self._target, v.dot_pattern, v.dot_pattern.min_contrast)
            elif self._target is not None:
                params = v.tracker
                if self._size is not None:
                    params = replace(params, image_width=self._size[0],
                                     image_height=self._size[1])
                self._core = FeatureTracker(self._target, self._K, params)
        except (InvalidInputError, InvalidParameterError, cv2.error) as exc:
            self._core = None
            self._core_error = f'unusable target: {exc}'
            self._target = None
            return
        if self._core is None:
            self._core_error = self._core_error or 'waiting for the target image'
        else:
            self._core_error = ''
            self.get_logger().info('target ready: ' + (
                f'{len(self._core.desired_px)} desired dots' if self.eye_to_hand else
                f'{len(self._core.target_points)} target corners'))

    def process(self, msg: Image) -> FrameResult:
        """Return the result of one image message (never raises on data)."""
        if self._core is None:
            self._build_core()
        if self._core is None:
            err = self._core_error
            level = ERROR if err.startswith(('bad', 'unusable')) else WARN
            return FrameResult(level, 'no_target' if level == WARN else 'bad_input', reason=err)
        try:
            image = image_from_msg(msg, self._size)
        except InvalidInputError as exc:
            if not self.eye_to_hand:
                self._core.reset_tracks()
            return bad_input(str(exc))
        try:
            if self.eye_to_hand:
                return self._core.update(image)
            return track_frame(self._core, image)
        except (InvalidInputError, DegenerateGeometryError, np.linalg.LinAlgError,
                cv2.error) as exc:
            return FrameResult(WARN, 'lost', reason=f'tracking failed: {exc}')

    def on_tick(self, t: float) -> None:
        """Process the latest image received since the previous tick and publish."""
        msg, self._image = self._image, None
        if msg is None:
            return
        res = self.process(msg)
        self.results = (self.results + [res])[-50:]
        self._pub_h.publish(cv.homography_to_msg(res.G if res.state == 'ok' else None))
        self._pub_c.publish(correspondences_msg(res.points_target, res.points_current))
        self._publish_status(res, cv.time_to_sec(msg.header.stamp))

    def _publish_status(self, res: FrameResult, stamp: float) -> None:
        key = (res.state, res.reason if res.state in ('bad_input', 'no_target') else '')
        if key != self._last_log:
            log_at_level(self.get_logger(), res.level,
                         f'{res.state}: {res.reason}' if res.reason else res.state)
            self._last_log = key
        rms = f'{res.rms_px:.4g}' if np.isfinite(res.rms_px) else 'nan'
        self._pub_s.publish(DiagnosticStatus(
            level=res.level, name=self.get_name(), message=f'{res.state}: {res.reason}',
            values=[KeyValue(key='state', value=res.state),
                    KeyValue(key='inliers', value=str(res.inliers)),
                    KeyValue(key='rms_px', value=rms),
                    KeyValue(key='reason', value=res.reason),
                    KeyValue(key='reinitialised', value=str(res.reinitialised).lower()),
                    KeyValue(key='image_stamp', value=f'{stamp:.9f}')]))


NODE = TrackerNode


def main(argv=None) -> int:
    """Console script ``hvs-tracker``."""
    return run_node(TrackerNode, argv)


if __name__ == '__main__':
    raise SystemExit(main())
