"""
Homography-servo controller node: tracker homography in, task error e and L_hat out.

Wraps :class:`humanoid_vs_ros.core.servo_task.ServoTask` (one ``update`` per new homography).

Topics (standard types only):

* in ``/vs/homography`` (std_msgs/Float64MultiArray): the tracker's pixel homography G (3x3,
  row-major, layout label ``G_cur_from_ref_px``; p_cur ~ G p_ref as ``cv2.findHomography(ref,
  cur)`` returns). An array with the label and no data means "target lost".
* in ``camera_info_topic`` (sensor_msgs/CameraInfo): K of the camera that sees the target.
* in ``tracker_status_topic`` (``/vs/tracker_status``, diagnostic_msgs/DiagnosticStatus with a
  ``state`` value): tells a missing frame from a lost target (below).
* out ``/vs/task_error`` (Float64MultiArray, label ``e``, the 6-vector e; empty = no task),
  ``/vs/interaction_matrix`` (label ``L_hat``, 6x6), ``/vs/task`` (label ``task_e_Lhat_M``,
  13x6: row 0 the e of the law, rows 1-6 L_hat, rows 7-12 M, published atomically for the
  arbiter; IBVS 17x6, rows 13-16 the frame's geometry with which the arbiter predicts e between
  frames, :data:`~humanoid_vs_ros.ros.interfaces.TASK_LABEL`), ``/vs/status``
  (diagnostic_msgs/DiagnosticStatus: OK / WARN target lost / ERROR bad input).
* out ``/vs/base_pose`` (geometry_msgs/PoseStamped, frame ``target_base``), eye-in-hand, with
  each task: the robot base in the target view's base frame
  (:func:`humanoid_vs_ros.core.servo_task.target_base_pose`), stamped with the tracker status's
  ``image_stamp`` (the frame it was computed from; the tick without one). The obstacle memory's
  drift-free pose; delivered before the ack, like ``/vs/task``.

In lockstep the node is due with its upstream node (``tick_on: [auto]``: the tracker's frames)
and processes the homography received since its previous tick.

A homography-less frame is a missing frame, not a lost target, when the tracker's status of that
frame (the latest one at the tick: in lockstep the tracker delivers its homography and its status
before acknowledging the frame, and two topics may arrive in either order) says
``reinitialising`` (:class:`humanoid_vs_ros.vision.tracker.TrackStatus`: re-detection runs, fewer
than ``lost_after_frames`` failures): the empty ``/vs/task_error`` records it, but nothing goes on
``/vs/task``, so the arbiter holds its last task. Any other frame without a task (tracker state
``lost`` or ``no_target``, no status, bad input, a task that cannot be computed) publishes the
empty ``/vs/task``: a declared loss, on which the arbiter stops at once.
"""

from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import PoseStamped
from humanoid_vs_ros.config import ParamSpec
from humanoid_vs_ros.core.servo_task import config_from_params, SERVO_SPECS, ServoTask
from humanoid_vs_ros.errors import InvalidInputError
from humanoid_vs_ros.lockstep.ticker import check_tick_params, make_ticker, tick_specs
from humanoid_vs_ros.ros import conversions as msgs
from humanoid_vs_ros.ros import interfaces as topics
from humanoid_vs_ros.ros.params import setup_node_params
from humanoid_vs_ros.ros.runner import log_at_level, run_node
import numpy as np
from rclpy.node import Node
from sensor_msgs.msg import CameraInfo
from std_msgs.msg import Float64MultiArray

SPECS = SERVO_SPECS + (
    ParamSpec('homography_topic', 'str', 'input homography topic', default=topics.HOMOGRAPHY),
    ParamSpec('camera_info_topic', 'str', 'CameraInfo of the camera that sees the target',
              default=topics.CAMERAS['front'][1]),
    ParamSpec('tracker_status_topic', 'str', 'tracker status (state reinitialising = a missing '
              'frame, not a lost target)', default=topics.TRACKER_STATUS),
) + tick_specs(control_period=0.0, ready_timeout=0.5)
#: Tracker state of a frame without a homography that is a missing frame, not a lost target.
MISSING_FRAME_STATE = 'reinitialising'


def default_tick_on(p: dict) -> list[str]:
    """Return when the node runs (``tick_on: [auto]``): with its upstream (the tracker)."""
    return [f'node:{u}' for u in p['upstream'] if u] or ['node:tracker']


class ServoControllerNode(Node):
    """rclpy wrapper of :class:`ServoTask` (see module docstring for topics)."""

    def __init__(self, *, context=None, name: str = 'servo_controller', cli_args=None) -> None:
        """Declare parameters, subscribe to homography and CameraInfo, create publishers."""
        super().__init__(name, context=context, cli_args=cli_args,
                         use_global_arguments=cli_args is None)
        p = setup_node_params(self, SPECS)
        check_tick_params(p, name)
        self.cfg = config_from_params(p)
        self.task = ServoTask(self.cfg)
        self._K = None
        self._G = None
        self._lost = False
        self._fresh = False
        self._missing_frame = False  # the tracker's latest status says "reinitialising"
        self._image_stamp = None     # the tracker's latest status's image_stamp (s)
        self._last_status = None
        self.create_subscription(Float64MultiArray, p['homography_topic'], self._on_h, 10)
        self.create_subscription(DiagnosticStatus, p['tracker_status_topic'],
                                 self._on_tracker_status, 10)
        self.create_subscription(CameraInfo, p['camera_info_topic'], self._on_info, 10)
        self._pub_task = self.create_publisher(Float64MultiArray, topics.TASK, 10)
        self._pub_e = self.create_publisher(Float64MultiArray, topics.TASK_ERROR, 10)
        self._pub_L = self.create_publisher(Float64MultiArray, topics.INTERACTION_MATRIX, 10)
        self._pub_status = self.create_publisher(DiagnosticStatus, topics.SERVO_STATUS, 10)
        self._pub_pose = self.create_publisher(PoseStamped, topics.BASE_POSE, 10)
        self.ticker = make_ticker(self, self.on_tick, p['tick_source'], p['control_period'],
                                  p['upstream'], p['ready_timeout'],
                                  deliver=[self._pub_task, self._pub_pose])

    def _on_info(self, msg: CameraInfo) -> None:
        try:
            self._K = msgs.camera_info_k(msg)
        except InvalidInputError as exc:
            self._K = None
            self._status(DiagnosticStatus.ERROR, f'bad CameraInfo: {exc}')

    def _on_h(self, msg: Float64MultiArray) -> None:
        try:
            G = msgs.msg_to_homography(msg)
        except InvalidInputError as exc:
            self._G, self._fresh, self._lost = None, True, True
            self._missing_frame = False
            self._status(DiagnosticStatus.ERROR, f'bad homography message: {exc}')
            return
        self._G, self._fresh, self._lost = G, True, G is None

    def _on_tracker_status(self, msg: DiagnosticStatus) -> None:
        # the latest frame's state, whether it arrived before or after the homography
        values = {kv.key: kv.value for kv in msg.values}
        self._missing_frame = values.get('state', '') == MISSING_FRAME_STATE
        try:
            self._image_stamp = float(values['image_stamp'])
        except (KeyError, ValueError):
            self._image_stamp = None

    def _status(self, level, text: str) -> None:
        if (level, text) != self._last_status:
            log_at_level(self.get_logger(), level, text)
            self._last_status = (level, text)
        self._pub_status.publish(msgs.diagnostic_status_cdr(level, self.get_name(), text))

    def _publish_none(self) -> None:
        self._pub_task.publish(msgs.task_cdr(None))
        self._pub_e.publish(msgs.float64_array_cdr(None, topics.ERROR_LABEL, (6,)))

    def on_tick(self, t: float) -> None:
        """Process the homography received since the last tick (never raises)."""
        if not self._fresh:
            return
        self._fresh = False
        missing_frame = self._missing_frame
        if self._G is None:
            self.task.reset()
            if self._lost and missing_frame:
                self._pub_e.publish(msgs.float64_array_cdr(None, topics.ERROR_LABEL, (6,)))
                self._status(DiagnosticStatus.WARN, 'tracker reinitialising: a frame without '
                             'a task (not a lost target)')
                return
            self._publish_none()
            if self._lost:
                self._status(DiagnosticStatus.WARN, 'target lost: no task')
            return
        if self._K is None:
            self._publish_none()
            self._status(DiagnosticStatus.WARN, 'waiting for CameraInfo')
            return
        try:
            out = self.task.update(self._G, self._K)
        except (InvalidInputError, np.linalg.LinAlgError) as exc:
            self._publish_none()
            self._status(DiagnosticStatus.ERROR, f'task not computable: {exc}')
            return
        # CDR straight from the arrays, published raw (ros.conversions)
        self._pub_task.publish(msgs.task_cdr(out.law_error, out.L_hat, out.M, out.geometry))
        self._pub_e.publish(msgs.float64_array_cdr(out.e, topics.ERROR_LABEL))
        self._pub_L.publish(msgs.float64_array_cdr(out.L_hat, topics.L_LABEL))
        if out.T_target_base is not None:
            stamp = t if self._image_stamp is None else self._image_stamp
            self._pub_pose.publish(msgs.pose_stamped_cdr(
                out.T_target_base[:3, :3], out.T_target_base[:3, 3], stamp,
                topics.TARGET_BASE_FRAME))
        self._status(DiagnosticStatus.OK, 'tracking')


NODE = ServoControllerNode


def main(argv=None) -> int:
    """Console script ``hvs-servo-controller``."""
    return run_node(ServoControllerNode, argv)


if __name__ == '__main__':
    raise SystemExit(main())
