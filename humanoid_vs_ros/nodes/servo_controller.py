"""
Homography-servo controller node: tracker homography in, task error e and L_hat out.

Topics (standard types only):

* in ``/vs/homography`` (std_msgs/Float64MultiArray): the tracker's pixel homography G (3x3,
  row-major, layout label ``G_cur_from_ref_px``; p_cur ~ G p_ref as ``cv2.findHomography(ref,
  cur)`` returns). An array with the label and no data means "target lost".
* in ``camera_info_topic`` (sensor_msgs/CameraInfo): K of the camera that sees the target.
* out ``/vs/task_error`` (Float64MultiArray, label ``e``, the 6-vector e; empty = no task),
  ``/vs/interaction_matrix`` (label ``L_hat``, 6x6), ``/vs/task`` (label ``task_e_Lhat_M``,
  13x6: row 0 is e, rows 1-6 L_hat, rows 7-12 M, published atomically for the arbiter, with
  J_v = L_hat M the task Jacobian w.r.t. the robot twist nu_m, see
  :func:`humanoid_vs_ros.core.hierarchy.visual_jacobian`), ``/vs/status``
  (diagnostic_msgs/DiagnosticStatus: OK / WARN target lost / ERROR bad input).

The computation (:func:`servo_task`) is ROS-free: H = (K^-1 G K)^-1 is the current -> target
Euclidean homography (core_api conventions); PBVS decomposes it (continuity with the previous
solution) and uses e = [t; theta u] (8)/(16) with the exact L_hat; IBVS uses e of (11)/(20) and
L_hat = I (eq. (12)) or the exact L at the goal. M maps nu_m to the twist the task is written in:
eye-in-hand the head camera twist, M = Ad(T_camera_base) (inverse of eq. (3)); eye-to-hand the
robot's twist expressed in the fixed camera C, M = Ad(T_C_base) with the current robot pose in C
from the decomposition and the desired pattern pose (eq. (18) in the core's convention, the inverse
of (19)). Decision: eye-to-hand IBVS also decomposes H, only to build M.

Beyond the paper, ``walking_projection`` (default false = the paper's law): the e sent on /vs/task
is replaced by its row-weighted projection on what walking can do,
:func:`humanoid_vs_ros.core.control_laws.walking_projection` with ``walking_projection_weights``,
so the arbiter's law (24) becomes a least-squares fit over (v_x, v_y, w_z) of eq. (4) instead of a
square 6-D solve whose roll/pitch/height components are dropped afterwards. /vs/task_error keeps
the task error e of (11)/(20) as measured.
"""

from dataclasses import dataclass, field

from diagnostic_msgs.msg import DiagnosticStatus
from humanoid_vs_ros.core import homography as hg
from humanoid_vs_ros.core import task_functions as tf
from humanoid_vs_ros.core.control_laws import Configuration, walking_projection
from humanoid_vs_ros.core.spatial import adjoint, pose_matrix
from humanoid_vs_ros.errors import InvalidInputError, InvalidParameterError
from humanoid_vs_ros.ros import conversions as cv
from humanoid_vs_ros.ros.params import ParamSpec
from humanoid_vs_ros.ros.runner import log_at_level, make_ticker, run_node, setup_node_params
import numpy as np
from rclpy.node import Node
from scipy.spatial.transform import Rotation
from sensor_msgs.msg import CameraInfo
from std_msgs.msg import Float64MultiArray

TASK_LABEL = 'task_e_Lhat_M'
ERROR_LABEL = 'e'
L_LABEL = 'L_hat'

#: Optical frame (x right, y down, z forward) in a base-aligned frame (x fwd, y left, z up).
R_BASE_OPTICAL0 = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])


def head_camera_pose(position_base, pitch: float) -> np.ndarray:
    """
    Return T_base_camera (4, 4) of an optical frame at ``position_base`` pitched down by ``pitch``.

    Positive pitch turns the optical axis toward the ground (rotation about the base y axis).
    """
    R_pitch = Rotation.from_euler('y', pitch).as_matrix()
    return pose_matrix(R_pitch @ R_BASE_OPTICAL0, np.asarray(position_base, dtype=float))


def _rpy(rpy) -> np.ndarray:
    return Rotation.from_euler('xyz', np.asarray(rpy, dtype=float)).as_matrix()


@dataclass(frozen=True)
class ServoConfig:
    """Parameters of :func:`servo_task` (SI units; frames as in the module docstring)."""

    configuration: Configuration = Configuration.EYE_IN_HAND
    scheme: str = 'pbvs'
    d_target: float = 1.0
    normal_prior: tuple = (0.0, 0.0, 1.0)
    target_normal: tuple = (0.0, 0.0, 1.0)
    m_star: tuple = (0.0, 0.0)
    ibvs_interaction: str = 'identity'
    T_base_camera: np.ndarray = field(default_factory=lambda: head_camera_pose(
        (0.0587, 0.0, 0.502), 0.0209))
    T_base_pattern: np.ndarray = field(default_factory=lambda: np.eye(4))
    T_camera_pattern_desired: np.ndarray = field(default_factory=lambda: np.eye(4))
    walking_projection: bool = False
    walking_projection_weights: tuple = (1.0, 1.0, 1.0, 1.0, 1.0, 1.0)

    def __post_init__(self) -> None:
        """Validate choices and ranges (InvalidParameterError names the parameter)."""
        object.__setattr__(self, 'configuration', Configuration(self.configuration))
        if self.scheme not in ('pbvs', 'ibvs'):
            raise InvalidParameterError(f'scheme must be pbvs or ibvs, got {self.scheme!r}')
        if self.ibvs_interaction not in ('identity', 'at_goal'):
            raise InvalidParameterError(
                f'ibvs_interaction must be identity or at_goal, got {self.ibvs_interaction!r}')
        if not (np.isfinite(self.d_target) and self.d_target > 0):
            raise InvalidParameterError(f'd_target must be > 0 m, got {self.d_target}')
        w = np.asarray(self.walking_projection_weights, dtype=float)
        if w.shape != (6,) or not np.all(np.isfinite(w)) or np.any(w < 0) \
                or np.count_nonzero(w) < 3:
            raise InvalidParameterError(
                'walking_projection_weights must be 6 finite values >= 0 with at least 3 > 0, '
                f'got {self.walking_projection_weights!r}')


@dataclass(frozen=True)
class ServoOutput:
    """
    Task of one homography: e (6,), L_hat (6, 6), M (6, 6) and the decomposition used.

    ``e_law`` (6,) is the e sent to the law on /vs/task: e itself, or its walking projection
    (module docstring) when ``walking_projection`` is set; None means e.
    """

    e: np.ndarray
    L_hat: np.ndarray
    M: np.ndarray
    decomposition: hg.HomographyDecomposition | None
    e_law: np.ndarray | None = None


def servo_task(G_px: np.ndarray, K: np.ndarray, cfg: ServoConfig,
               previous: hg.HomographyDecomposition | None = None) -> ServoOutput:
    """
    Return e, L_hat and M for the tracker homography ``G_px`` (3, 3) and intrinsics K (3, 3).

    Raises InvalidInputError / DegenerateGeometryError for bad or degenerate input.
    """
    H_track = hg.normalize_homography(G_px, K)
    H = hg.invert_homography(H_track)  # current -> target (core_api)
    eye_to_hand = cfg.configuration is Configuration.EYE_TO_HAND
    dec = None
    if cfg.scheme == 'pbvs' or eye_to_hand:
        dec = hg.decompose_homography(H, normal_prior=cfg.normal_prior, previous=previous)
    if cfg.scheme == 'pbvs':
        t = tf.metric_translation(dec, cfg.d_target)
        e = tf.pbvs_error(dec.R, t)
        L_hat = tf.pbvs_interaction_matrix(dec.R)
    else:
        m_star = np.array([cfg.m_star[0], cfg.m_star[1], 1.0])
        e = tf.ibvs_error(hg.scale_euclidean(H), m_star)
        if cfg.ibvs_interaction == 'identity':
            L_hat = np.eye(6)
        else:
            n = np.asarray(cfg.target_normal, dtype=float)
            L_hat = tf.ibvs_interaction_at_goal(n / np.linalg.norm(n) / cfg.d_target, m_star)
    if not eye_to_hand:
        M = adjoint(np.linalg.inv(cfg.T_base_camera))
    else:
        # X_des = R_bar X_cur + t_bar in C  =>  T_C_pattern_cur = T_bar^-1 T_C_pattern_des.
        t_bar = tf.metric_translation(dec, cfg.d_target)
        T_bar = pose_matrix(dec.R, t_bar)
        T_C_pattern = np.linalg.solve(T_bar, cfg.T_camera_pattern_desired)
        T_C_base = T_C_pattern @ np.linalg.inv(cfg.T_base_pattern)
        M = adjoint(T_C_base)
    e_law = e
    if cfg.walking_projection:
        e_law = walking_projection(e, L_hat @ M, cfg.walking_projection_weights)
    for name, a in (('e', e), ('L_hat', L_hat), ('M', M), ('e_law', e_law)):
        if not np.all(np.isfinite(a)):
            raise InvalidInputError(f'servo task {name} is not finite')
    return ServoOutput(e=e, L_hat=L_hat, M=M, decomposition=dec, e_law=e_law)


def pack_task(out: ServoOutput | None) -> Float64MultiArray:
    """Return the /vs/task message (13x6: e; L_hat; M), empty when ``out`` is None."""
    if out is None:
        return cv.numpy_to_float64_array(None, TASK_LABEL, (13, 6))
    e = out.e if out.e_law is None else out.e_law
    return cv.numpy_to_float64_array(np.vstack([e[None, :], out.L_hat, out.M]), TASK_LABEL)


def unpack_task(msg: Float64MultiArray) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """Return (e (6,), L_hat (6, 6), M (6, 6)) of a /vs/task message, or None if empty."""
    a = cv.float64_array_to_numpy(msg, TASK_LABEL, (13, 6))
    if a is None:
        return None
    return a[0].copy(), a[1:7].copy(), a[7:13].copy()


SPECS = (
    ParamSpec('configuration', 'str', 'camera configuration (Fig. 1)',
              choices=('eye_in_hand', 'eye_to_hand')),
    ParamSpec('scheme', 'str', 'visual task: PBVS (8)/(16) or IBVS (11)/(20)',
              choices=('pbvs', 'ibvs')),
    ParamSpec('homography_topic', 'str', 'input homography topic'),
    ParamSpec('camera_info_topic', 'str', 'CameraInfo of the camera that sees the target'),
    ParamSpec('d_target', 'float', 'plane distance from the camera at the target view', 'm',
              low=0.0, high=100.0, low_open=True),
    ParamSpec('normal_prior', 'float_list', 'expected plane normal, current view', '-',
              low=-1.0, high=1.0, length=3),
    ParamSpec('target_normal', 'float_list', 'plane normal in the target view', '-',
              low=-1.0, high=1.0, length=3),
    ParamSpec('m_star', 'float_list', 'normalized target point (x, y) of eq. (11)', '-',
              low=-5.0, high=5.0, length=2),
    ParamSpec('ibvs_interaction', 'str', 'IBVS interaction-matrix estimate',
              choices=('identity', 'at_goal')),
    ParamSpec('walking_projection', 'bool', 'send the law the row-weighted projection of e on '
              'the walking twist (v_x, v_y, w_z) of (4) instead of e (false: the paper)'),
    ParamSpec('walking_projection_weights', 'float_list', 'row weights of e for '
              'walking_projection (e_v, e_w)', '-', low=0.0, high=1e6, length=6),
    ParamSpec('camera_position_base', 'float_list', 'head camera centre in base', 'm',
              low=-2.0, high=2.0, length=3),
    ParamSpec('camera_pitch', 'float', 'head camera pitch (down positive)', 'rad',
              low=-1.6, high=1.6),
    ParamSpec('pattern_position_base', 'float_list', 'eye-to-hand pattern origin in base', 'm',
              low=-2.0, high=2.0, length=3),
    ParamSpec('pattern_rpy_base', 'float_list', 'eye-to-hand pattern roll-pitch-yaw in base',
              'rad', low=-7.0, high=7.0, length=3),
    ParamSpec('desired_pattern_position_camera', 'float_list',
              't*: desired pattern origin in the fixed camera', 'm', low=-50.0, high=50.0,
              length=3),
    ParamSpec('desired_pattern_rpy_camera', 'float_list',
              'R*: desired pattern roll-pitch-yaw in the fixed camera', 'rad', low=-7.0,
              high=7.0, length=3),
    ParamSpec('tick_source', 'str', 'what drives the node', choices=('clock', 'timer')),
    ParamSpec('control_period', 'float', 'minimum time between task computations (0: every '
              'tick; timer mode needs > 0)', 's', low=0.0, high=1.0),
    ParamSpec('upstream', 'str_list', 'nodes whose lockstep ack is awaited each tick'),
    ParamSpec('ready_timeout', 'float', 'longest wait for upstream acks per tick', 's',
              low=0.0, high=10.0, low_open=True),
)


def config_from_params(p: dict) -> ServoConfig:
    """Build the ServoConfig of validated node parameters."""
    T_cam_pat = pose_matrix(_rpy(p['desired_pattern_rpy_camera']),
                            np.asarray(p['desired_pattern_position_camera']))
    return ServoConfig(
        configuration=p['configuration'], scheme=p['scheme'], d_target=p['d_target'],
        normal_prior=tuple(p['normal_prior']), target_normal=tuple(p['target_normal']),
        m_star=tuple(p['m_star']), ibvs_interaction=p['ibvs_interaction'],
        walking_projection=p['walking_projection'],
        walking_projection_weights=tuple(p['walking_projection_weights']),
        T_base_camera=head_camera_pose(p['camera_position_base'], p['camera_pitch']),
        T_base_pattern=pose_matrix(_rpy(p['pattern_rpy_base']),
                                   np.asarray(p['pattern_position_base'])),
        T_camera_pattern_desired=T_cam_pat)


class ServoControllerNode(Node):
    """rclpy wrapper of :func:`servo_task` (see module docstring for topics)."""

    def __init__(self, *, context=None, name: str = 'servo_controller', cli_args=None) -> None:
        """Declare parameters, subscribe to homography and CameraInfo, create publishers."""
        super().__init__(name, context=context, cli_args=cli_args,
                         use_global_arguments=cli_args is None)
        p = setup_node_params(self, SPECS, 'servo_controller')
        if p['tick_source'] == 'timer' and p['control_period'] <= 0:
            raise InvalidParameterError(f'parameter {name}.control_period must be > 0 s with '
                                        'tick_source timer; valid range: (0, 1] s')
        self.cfg = config_from_params(p)
        self._K = None
        self._G = None
        self._lost = False
        self._fresh = False
        self._previous = None
        self._last_status = None
        self.create_subscription(Float64MultiArray, p['homography_topic'], self._on_h, 10)
        self.create_subscription(CameraInfo, p['camera_info_topic'], self._on_info, 10)
        self._pub_task = self.create_publisher(Float64MultiArray, '/vs/task', 10)
        self._pub_e = self.create_publisher(Float64MultiArray, '/vs/task_error', 10)
        self._pub_L = self.create_publisher(Float64MultiArray, '/vs/interaction_matrix', 10)
        self._pub_status = self.create_publisher(DiagnosticStatus, '/vs/status', 10)
        self.ticker = make_ticker(self, self.on_tick, p['control_period'], p['tick_source'],
                                  p['upstream'], p['ready_timeout'])

    def _on_info(self, msg: CameraInfo) -> None:
        try:
            self._K = cv.camera_info_k(msg)
        except InvalidInputError as exc:
            self._K = None
            self._status(DiagnosticStatus.ERROR, f'bad CameraInfo: {exc}')

    def _on_h(self, msg: Float64MultiArray) -> None:
        try:
            G = cv.msg_to_homography(msg)
        except InvalidInputError as exc:
            self._G, self._fresh, self._lost = None, True, True
            self._status(DiagnosticStatus.ERROR, f'bad homography message: {exc}')
            return
        self._G, self._fresh, self._lost = G, True, G is None

    def _status(self, level, text: str) -> None:
        if (level, text) != self._last_status:
            log_at_level(self.get_logger(), level, text)
            self._last_status = (level, text)
        self._pub_status.publish(DiagnosticStatus(level=level, name=self.get_name(),
                                                  message=text))

    def _publish_none(self) -> None:
        self._pub_task.publish(pack_task(None))
        self._pub_e.publish(cv.numpy_to_float64_array(None, ERROR_LABEL, (6,)))

    def on_tick(self, t: float) -> None:
        """Process the homography received since the last tick (never raises)."""
        if not self._fresh:
            return
        self._fresh = False
        if self._G is None:
            self._previous = None
            self._publish_none()
            if self._lost:
                self._status(DiagnosticStatus.WARN, 'target lost: no task')
            return
        if self._K is None:
            self._publish_none()
            self._status(DiagnosticStatus.WARN, 'waiting for CameraInfo')
            return
        try:
            out = servo_task(self._G, self._K, self.cfg, self._previous)
        except (InvalidInputError, np.linalg.LinAlgError) as exc:
            self._previous = None
            self._publish_none()
            self._status(DiagnosticStatus.ERROR, f'task not computable: {exc}')
            return
        self._previous = out.decomposition
        self._pub_task.publish(pack_task(out))
        self._pub_e.publish(cv.numpy_to_float64_array(out.e, ERROR_LABEL))
        self._pub_L.publish(cv.numpy_to_float64_array(out.L_hat, L_LABEL))
        self._status(DiagnosticStatus.OK, 'tracking')


NODE = ServoControllerNode


def main(argv=None) -> int:
    """Console script ``hvs-servo-controller``."""
    return run_node(ServoControllerNode, argv)


if __name__ == '__main__':
    raise SystemExit(main())
