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
* out ``/vs/overlay`` (sensor_msgs/Image rgb8, with ``overlay``): each processed image with the
  current points, their desired positions, the track lines and the status
  (:func:`humanoid_vs_ros.vision.overlay.draw_overlay`); ||e|| from ``/vs/task_error``, h and h_t
  from ``/vs/tbg``. Drawn only while someone subscribes (a display: a sweep records none).
* out ``/vs/tracker_status`` (diagnostic_msgs/DiagnosticStatus): level OK (tracking), WARN
  (re-initialising, lost, waiting for the target or CameraInfo), ERROR (bad input: encoding,
  size mismatch with CameraInfo, empty or black image, unusable target image); ``message`` is
  ``<state>: <reason>`` and ``values`` hold ``state``, ``inliers``, ``rms_px``, ``reason``,
  ``reinitialised`` and ``image_stamp`` (s, the header stamp of the processed image).

One image is processed per tick (the latest one received since the previous tick; the node is
due at its camera's frames, ``tick_on: [auto]``). Decision (pipelined perception, lockstep): with
``latency_frames`` k > 0 the node acknowledges the tick of frame n at once, processes the image
after the acknowledgement -- while the simulation renders the next frames on the other core --
and publishes its result at its k-th next tick, before acknowledging that one: the homography of
the image stamped t_n is used at the tick of frame n + k, whatever the wall time it took (a
declared camera-to-command latency, deterministic). With k = 0 it is published, and the tick
acknowledged, at t_n (the zero-latency pipeline); in real time and on a wall timer results are
published as soon as they are computed. The servo controller waits for the tracker's ack (its
``upstream: [tracker]``). Bad input never raises in a callback and never yields a homography:
the "lost" array is published and one log line names the problem (once per change of state or
problem).

Decision (overlay): the overlay of an image whose result is published at the tick t_k (the
image of t_k with zero latency) is drawn after the next tick's ack, off the tick's critical
path, with the ||e||, h and h_t received by the start of that tick: in the lockstep pipeline
(servo upstream tracker, arbiter upstream servo) those of the task computed from this very
image, which the servo and the arbiter published before acknowledging t_k. The servo tells a
missing frame by the status of the frame, so the status is delivered with the homography.
"""

from dataclasses import replace

import cv2
from diagnostic_msgs.msg import DiagnosticStatus
from humanoid_vs_ros.config import ParamSpec
from humanoid_vs_ros.errors import DegenerateGeometryError, InvalidInputError
from humanoid_vs_ros.errors import InvalidParameterError
from humanoid_vs_ros.lockstep.ticker import check_tick_params, image_ready, make_ticker, poke
from humanoid_vs_ros.lockstep.ticker import tick_specs
from humanoid_vs_ros.ros import conversions as msgs
from humanoid_vs_ros.ros import interfaces
from humanoid_vs_ros.ros.cpu_account import ACCOUNT
from humanoid_vs_ros.ros.params import setup_node_params
from humanoid_vs_ros.ros.runner import log_at_level, run_node
from humanoid_vs_ros.vision.checks import load_image_file
from humanoid_vs_ros.vision.config import load_vision_config, VisionConfig
from humanoid_vs_ros.vision.eye_to_hand import DotPatternTracker
from humanoid_vs_ros.vision.overlay import draw_overlay, ServoStatus
from humanoid_vs_ros.vision.results import bad_input, FrameResult, Level
from humanoid_vs_ros.vision.tracker import FeatureTracker, track_frame
import numpy as np
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from sensor_msgs.msg import CameraInfo, Image
from std_msgs.msg import Float64MultiArray

#: Default image and CameraInfo topics of each configuration.
DEFAULT_TOPICS = {
    'eye_in_hand': interfaces.CAMERAS['front'][:2],
    'eye_to_hand': interfaces.CAMERAS['fixed'][:2],
}

SPECS = (
    ParamSpec('configuration', 'str', 'eye_in_hand (head camera, poster) | eye_to_hand (fixed '
              'camera, dots) (Fig. 1)', choices=('eye_in_hand', 'eye_to_hand'),
              default='eye_in_hand'),
    ParamSpec('image_topic', 'str', "camera image topic (empty: the configuration's)",
              default=''),
    ParamSpec('camera_info_topic', 'str', "CameraInfo topic (empty: the configuration's)",
              default=''),
    ParamSpec('target_image_topic', 'str', 'target (reference) image topic, transient_local',
              default=interfaces.TARGET_IMAGE),
    ParamSpec('target_image_file', 'str', 'target image file (png, jpg) used instead of the '
              'topic (empty: the topic)', default=''),
    ParamSpec('desired_dots_px', 'float_list', 'eye-to-hand desired dot centres u0, v0, u1, ... '
              'row-major (empty: detected in the target image)', 'px', low=-1e5, high=1e5,
              default=[]),
    ParamSpec('vision_config', 'str', 'vision parameter file (empty: config/vision.yaml)',
              default=''),
    ParamSpec('overlay', 'bool', 'publish /vs/overlay (the image with the points and status)',
              default=True),
) + tick_specs(control_period=0.0, ready_timeout=0.05, image=True)


def default_tick_on(p: dict) -> list[str]:
    """Return when the node runs (``tick_on: [auto]``): its configuration's camera frames."""
    return ['camera:fixed' if p['configuration'] == 'eye_to_hand' else 'camera:front']


class TrackerNode(Node):
    """rclpy wrapper of the feature / dot-pattern trackers (see module docstring)."""

    def __init__(self, *, context=None, name: str = 'tracker', cli_args=None) -> None:
        """Declare parameters, load the vision config, wire topics."""
        super().__init__(name, context=context, cli_args=cli_args,
                         use_global_arguments=cli_args is None)
        self.p = p = setup_node_params(self, SPECS)
        check_tick_params(p, name)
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
                                     interfaces.TARGET_QOS)
        self._pub_h = self.create_publisher(Float64MultiArray, interfaces.HOMOGRAPHY, 10)
        self._pub_c = self.create_publisher(Float64MultiArray, interfaces.CORRESPONDENCES, 10)
        self._pub_s = self.create_publisher(DiagnosticStatus, interfaces.TRACKER_STATUS, 10)
        self._rgb = None           # the pixels of the image being processed
        self._pending = None       # (pixels, result, stamp) of the last image, overlay not drawn
        self._ready = None         # the same with its ServoStatus, drawn after this tick's ack
        self._servo = {'e_norm': None, 'h': None, 'h_t': None}
        if p['overlay']:
            self._pub_overlay = self.create_publisher(Image, interfaces.OVERLAY, 5)
            self.create_subscription(Float64MultiArray, interfaces.TASK_ERROR, self._on_error, 10)
            self.create_subscription(Float64MultiArray, interfaces.TBG, self._on_tbg, 10)
            self._overlay_timer = self.create_timer(
                1e-4, self._draw_overlay, clock=Clock(clock_type=ClockType.STEADY_TIME))
            self._overlay_timer.cancel()
        self._image_stamp = None
        self._held: list[tuple] = []   # (result, image stamp s, pixels) not yet published
        self.ticker = make_ticker(self, self.on_tick, p['tick_source'], p['control_period'],
                                  p['upstream'], p['ready_timeout'],
                                  image_ready(lambda: self._image_stamp, p['image_period'])
                                  if p['tick_source'] == 'clock' else None,
                                  after_ack=self.after_ack, deliver=[self._pub_h, self._pub_s])
        self.latency = (p['latency_frames'] if p['tick_source'] == 'clock'
                        and getattr(self.ticker, 'mode', '') == 'lockstep' else 0)

    # --- inputs -------------------------------------------------------------------------

    def _on_info(self, msg: CameraInfo) -> None:
        try:
            K = msgs.camera_info_k(msg)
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
            self._target = msgs.camera_image_to_numpy(msg, None)
        except InvalidInputError as exc:
            self._target = None
            self._core_error = f'bad target image message: {exc}'
        self._core = None

    def _on_error(self, msg: Float64MultiArray) -> None:
        try:
            e = msgs.float64_array_to_numpy(msg, interfaces.ERROR_LABEL, (6,))
        except InvalidInputError:
            e = None
        self._servo['e_norm'] = None if e is None else float(np.linalg.norm(e))

    def _on_tbg(self, msg: Float64MultiArray) -> None:
        try:
            v = msgs.float64_array_to_numpy(msg, interfaces.TBG_LABEL, (4,))
        except InvalidInputError:
            v = None
        self._servo['h'], self._servo['h_t'] = (None, None) if v is None else (v[0], v[3])

    def _on_image(self, msg: Image) -> None:
        self._image = msg
        self._image_stamp = msgs.time_to_sec(msg.header.stamp)
        poke(getattr(self, 'ticker', None))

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
                                                   v.dot_pattern.min_contrast, self._K)
                elif self._target is not None:
                    self._core = DotPatternTracker.from_target_image(
                        self._target, v.dot_pattern, v.dot_pattern.min_contrast, self._K)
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
            level = Level.ERROR if err.startswith(('bad', 'unusable')) else Level.WARN
            return FrameResult(level, 'no_target' if level == Level.WARN else 'bad_input',
                               reason=err)
        try:
            with ACCOUNT.step('image to numpy'):
                image = msgs.camera_image_to_numpy(msg, self._size)
        except InvalidInputError as exc:
            if not self.eye_to_hand:
                self._core.reset_tracks()
            return bad_input(str(exc))
        self._rgb = image
        try:
            if self.eye_to_hand:
                return self._core.update(image)
            with ACCOUNT.step('track'):
                return track_frame(self._core, image)
        except (InvalidInputError, DegenerateGeometryError, np.linalg.LinAlgError,
                cv2.error) as exc:
            return FrameResult(Level.WARN, 'lost', reason=f'tracking failed: {exc}')

    def on_tick(self, t: float) -> None:
        """Publish the result due at this tick (module docstring: latency_frames)."""
        if self._pending is not None:
            # the servo's and arbiter's outputs of the pending result are in: draw after the ack
            self._ready = self._pending + (ServoStatus(t=self._pending[2], **self._servo),)
            self._pending = None
            self._overlay_timer.reset()
        if self.latency == 0:
            self._process_latest()
        if self._held and len(self._held) >= max(1, self.latency):
            self._publish_result(*self._held.pop(0))

    def after_ack(self, t: float) -> None:
        """With a latency, process the tick's image after its acknowledgement."""
        if self.latency > 0:
            self._process_latest()

    def _process_latest(self) -> None:
        """Process the latest image received since the previous tick; hold its result."""
        msg, self._image = self._image, None
        if msg is None:
            return
        self._rgb = None
        res = self.process(msg)
        self.results = (self.results + [res])[-50:]
        self._held.append((res, msgs.time_to_sec(msg.header.stamp), self._rgb))

    def _publish_result(self, res: FrameResult, stamp: float, rgb) -> None:
        """Publish a held result (``rgb``: its image's pixels for the overlay, or None)."""
        self._pub_h.publish(msgs.homography_cdr(res.G if res.state == 'ok' else None))
        self._pub_c.publish(msgs.correspondences_cdr(res.points_target, res.points_current))
        self._publish_status(res, stamp)
        if self.p['overlay'] and rgb is not None and self._pub_overlay.get_subscription_count():
            self._pending = (rgb, res, stamp)

    def _draw_overlay(self) -> None:
        """Publish the pending overlay (a one-shot timer: runs after the tick's ack)."""
        self._overlay_timer.cancel()
        ready, self._ready = self._ready, None
        if ready is None:
            return
        rgb, res, stamp, status = ready
        ref = None
        if not self.eye_to_hand and self._target is not None:
            ref = (self._target.shape[1], self._target.shape[0])
        frame = interfaces.FRAMES['fixed' if self.eye_to_hand else 'front']
        self._pub_overlay.publish(msgs.image_cdr(draw_overlay(rgb, res, status, ref), 'rgb8',
                                                 stamp, frame))

    def _publish_status(self, res: FrameResult, stamp: float) -> None:
        key = (res.state, res.reason if res.state in ('bad_input', 'no_target') else '')
        if key != self._last_log:
            log_at_level(self.get_logger(), msgs.diagnostic_level(res.level),
                         f'{res.state}: {res.reason}' if res.reason else res.state)
            self._last_log = key
        rms = f'{res.rms_px:.4g}' if np.isfinite(res.rms_px) else 'nan'
        self._pub_s.publish(msgs.diagnostic_status_cdr(
            msgs.diagnostic_level(res.level), self.get_name(), f'{res.state}: {res.reason}',
            [('state', res.state), ('inliers', str(res.inliers)), ('rms_px', rms),
             ('reason', res.reason), ('reinitialised', str(res.reinitialised).lower()),
             ('image_stamp', f'{stamp:.9f}')]))


NODE = TrackerNode


def main(argv=None) -> int:
    """Console script ``hvs-tracker``."""
    return run_node(TrackerNode, argv)


if __name__ == '__main__':
    raise SystemExit(main())
