"""
The homography-servo task: configured once, then one :meth:`ServoTask.update` per tracked frame.

``update(G, K)`` turns the tracker's pixel homography G (p_cur ~ G p_ref) and the intrinsics K
into the task error e, the interaction-matrix estimate L_hat and M, the twist transform from the
robot twist nu_m to the twist the task is written in, so that J_v = L_hat M
(:func:`humanoid_vs_ros.core.hierarchy.visual_jacobian`).

* H = (K^-1 G K)^-1 is the current -> target Euclidean homography of eq. (10)
  (:mod:`humanoid_vs_ros.core.task_functions` for the frames).
* PBVS decomposes H (continuity with the previous frame's solution) and uses e = [t; theta u] of
  (8)/(16) with the exact L_hat; IBVS uses e of (11)/(20) with L_hat = I of (12) or the exact L at
  the goal (``ibvs_interaction: at_goal``).
* Eye-in-hand M = Ad(T_camera_base), the inverse of eq. (3); eye-to-hand M = Ad(T_C_base) with the
  robot pose in the fixed camera C from the decomposition and the desired pattern pose, eq. (18)
  in this convention, the inverse of (19). Decision: eye-to-hand IBVS decomposes H only for M.
* Eye-in-hand, :func:`target_base_pose` gives T_target_base, the robot base in the base frame
  of the target view, from the same H (beyond the paper: a drift-free robot pose, used by the
  obstacle memory).
* Beyond the paper, ``walking_projection`` (default false = the paper's law): the e given to the
  law is its row-weighted projection on what walking can do
  (:func:`humanoid_vs_ros.core.control_laws.walking_projection`), a least-squares fit over the
  (v_x, v_y, w_z) of eq. (4) instead of a square 6-D solve whose roll, pitch and height are
  dropped afterwards; ``e`` itself stays the task error of (11)/(20) as measured.
* IBVS also returns the frame's :class:`~humanoid_vs_ros.core.prediction.IbvsGeometry` (H, the
  plane n / d = H^T n* / d* of the current view from ``target_normal`` and ``d_target``, m*, the
  walking-projection weights), with which the arbiter predicts e between frames.

:data:`SERVO_SPECS` declares the task's parameters once (the servo controller node declares the
same specs); :func:`config_from_params` builds a :class:`ServoConfig` from their values.
"""

from dataclasses import dataclass, field

from humanoid_vs_ros.config import ParamSpec, spec_table
from humanoid_vs_ros.core import homography as hg
from humanoid_vs_ros.core import task_functions
from humanoid_vs_ros.core.control_laws import Configuration, walking_projection
from humanoid_vs_ros.core.prediction import IbvsGeometry
from humanoid_vs_ros.core.spatial import adjoint, pose_matrix
from humanoid_vs_ros.errors import InvalidInputError, InvalidParameterError
import numpy as np
from scipy.spatial.transform import Rotation

#: Optical frame (x right, y down, z forward) in a base-aligned frame (x fwd, y left, z up).
R_BASE_OPTICAL0 = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])

SERVO_SPECS = (
    ParamSpec('configuration', 'str', 'camera configuration (Fig. 1)',
              choices=('eye_in_hand', 'eye_to_hand'), default='eye_in_hand'),
    ParamSpec('scheme', 'str', 'visual task: PBVS (8)/(16) or IBVS (11)/(20)',
              choices=('pbvs', 'ibvs'), default='pbvs'),
    ParamSpec('d_target', 'float', 'plane distance from the camera at the target view', 'm',
              low=0.0, high=100.0, low_open=True, default=1.0),
    ParamSpec('normal_prior', 'float_list', 'expected plane normal in the current view '
              '(decomposition rule)', '-', low=-1.0, high=1.0, length=3,
              default=[0.0, 0.0, 1.0]),
    ParamSpec('target_normal', 'float_list', 'plane normal in the target view (IBVS at_goal '
              'L_hat)', '-', low=-1.0, high=1.0, length=3, default=[0.0, 0.0, 1.0]),
    ParamSpec('m_star', 'float_list', 'normalized target point (x, y) of eq. (11)', '-',
              low=-5.0, high=5.0, length=2, default=[0.0, 0.0]),
    ParamSpec('ibvs_interaction', 'str', 'IBVS L_hat: identity (eq. (12)) | at_goal (exact at '
              'H = I)', choices=('identity', 'at_goal'), default='identity'),
    ParamSpec('walking_projection', 'bool', 'send the law the row-weighted projection of e on '
              'the walking twist (v_x, v_y, w_z) of (4) instead of e (false: the paper)',
              default=False),
    ParamSpec('walking_projection_weights', 'float_list', 'row weights of e = (e_v, e_w) for '
              'walking_projection (at least 3 > 0)', '-', low=0.0, high=1e6, length=6,
              default=[1.0] * 6),
    ParamSpec('camera_position_base', 'float_list', 'head camera optical centre in the base '
              'frame, standing', 'm', low=-2.0, high=2.0, length=3,
              default=[0.0587, 0.0, 0.502]),
    ParamSpec('camera_pitch', 'float', 'head camera pitch, positive looking down', 'rad',
              low=-1.6, high=1.6, default=0.0209),
    ParamSpec('pattern_position_base', 'float_list', 'eye-to-hand pattern origin in the base '
              'frame', 'm', low=-2.0, high=2.0, length=3, default=[0.0, 0.0, 0.55]),
    ParamSpec('pattern_rpy_base', 'float_list', 'eye-to-hand pattern roll-pitch-yaw in the base '
              'frame', 'rad', low=-7.0, high=7.0, length=3, default=[0.0, 0.0, 0.0]),
    ParamSpec('desired_pattern_position_camera', 'float_list', 't*: desired pattern origin in '
              'the fixed camera', 'm', low=-50.0, high=50.0, length=3, default=[0.0, 0.0, 2.0]),
    ParamSpec('desired_pattern_rpy_camera', 'float_list', 'R*: desired pattern roll-pitch-yaw '
              'in the fixed camera', 'rad', low=-7.0, high=7.0, length=3,
              default=[3.14159265, 0.0, 0.0]),
)
_SPEC = spec_table(SERVO_SPECS)


def head_camera_pose(position_base, pitch: float) -> np.ndarray:
    """
    Return T_base_camera (4, 4) of an optical frame at ``position_base`` pitched down by ``pitch``.

    Positive pitch turns the optical axis toward the ground (rotation about the base y axis).
    """
    R_pitch = Rotation.from_euler('y', pitch).as_matrix()
    return pose_matrix(R_pitch @ R_BASE_OPTICAL0, np.asarray(position_base, dtype=float))


def rpy_matrix(rpy) -> np.ndarray:
    """Return the rotation (3, 3) of extrinsic roll-pitch-yaw angles (3,) in rad."""
    return Rotation.from_euler('xyz', np.asarray(rpy, dtype=float)).as_matrix()


def _default(name: str):
    return _SPEC[name].default


@dataclass(frozen=True)
class ServoConfig:
    """Parameters of :class:`ServoTask` (SI units; frames as in the module docstring)."""

    configuration: Configuration = Configuration(_default('configuration'))
    scheme: str = _default('scheme')
    d_target: float = _default('d_target')
    normal_prior: tuple = _default('normal_prior')
    target_normal: tuple = _default('target_normal')
    m_star: tuple = _default('m_star')
    ibvs_interaction: str = _default('ibvs_interaction')
    T_base_camera: np.ndarray = field(default_factory=lambda: head_camera_pose(
        _default('camera_position_base'), _default('camera_pitch')))
    T_base_pattern: np.ndarray = field(default_factory=lambda: np.eye(4))
    T_camera_pattern_desired: np.ndarray = field(default_factory=lambda: np.eye(4))
    walking_projection: bool = _default('walking_projection')
    walking_projection_weights: tuple = _default('walking_projection_weights')

    def __post_init__(self) -> None:
        """Validate with :data:`SERVO_SPECS` (InvalidParameterError names the parameter)."""
        object.__setattr__(self, 'configuration', Configuration(self.configuration))
        for name in ('scheme', 'ibvs_interaction', 'd_target', 'walking_projection_weights'):
            value = getattr(self, name)
            _SPEC[name].validate(list(value) if isinstance(value, tuple) else value)
        if np.count_nonzero(self.walking_projection_weights) < 3:
            raise InvalidParameterError(
                'walking_projection_weights must have at least 3 values > 0 (they determine '
                f'v_x, v_y, w_z), got {self.walking_projection_weights!r}')


def config_from_params(p: dict) -> ServoConfig:
    """Build the ServoConfig of validated :data:`SERVO_SPECS` values ``p``."""
    T_cam_pat = pose_matrix(rpy_matrix(p['desired_pattern_rpy_camera']),
                            np.asarray(p['desired_pattern_position_camera']))
    return ServoConfig(
        configuration=p['configuration'], scheme=p['scheme'], d_target=p['d_target'],
        normal_prior=tuple(p['normal_prior']), target_normal=tuple(p['target_normal']),
        m_star=tuple(p['m_star']), ibvs_interaction=p['ibvs_interaction'],
        walking_projection=p['walking_projection'],
        walking_projection_weights=tuple(p['walking_projection_weights']),
        T_base_camera=head_camera_pose(p['camera_position_base'], p['camera_pitch']),
        T_base_pattern=pose_matrix(rpy_matrix(p['pattern_rpy_base']),
                                   np.asarray(p['pattern_position_base'])),
        T_camera_pattern_desired=T_cam_pat)


@dataclass(frozen=True)
class ServoOutput:
    """
    Task of one homography: e (6,), L_hat (6, 6), M (6, 6) and the decomposition used.

    ``e_law`` (6,) is the e given to the law: e itself, or its walking projection (module
    docstring) when ``walking_projection`` is set; None means e. ``geometry`` (IBVS) predicts
    e_law in a displaced view; None for PBVS. ``T_target_base`` (4, 4): eye-in-hand,
    :func:`target_base_pose` (None eye-to-hand or when H gives no admissible pose).
    """

    e: np.ndarray
    L_hat: np.ndarray
    M: np.ndarray
    decomposition: hg.HomographyDecomposition | None
    e_law: np.ndarray | None = None
    geometry: IbvsGeometry | None = None
    T_target_base: np.ndarray | None = None

    @property
    def law_error(self) -> np.ndarray:
        """Return the e the law uses (``e_law`` if set, else ``e``)."""
        return self.e if self.e_law is None else self.e_law


def target_base_pose(H: np.ndarray, cfg: ServoConfig) -> np.ndarray:
    """
    Return T_target_base (4, 4): the base in the target view's base frame, eye-in-hand.

    ``H`` (3, 3) current -> target (eq. (10)); (R, t), the pose of F in F*, from the plane known in
    F*: ``target_normal`` and d* (:func:`~humanoid_vs_ros.core.homography.pose_from_plane`);
    T_target_base = T_base_camera [R t] T_base_camera^-1 (the camera mount of both views).
    Decision: not the decomposition, whose two solutions merge as the robot walks straight at
    the plane (4-9 cm off in a §5.2.2 run: README, Decisions, "Obstacle memory"). Raises
    InvalidInputError (DegenerateGeometryError).
    """
    R, t = hg.pose_from_plane(H, cfg.target_normal, cfg.d_target)
    return cfg.T_base_camera @ pose_matrix(R, t) @ np.linalg.inv(cfg.T_base_camera)


def servo_task(G_px: np.ndarray, K: np.ndarray, cfg: ServoConfig,
               previous: hg.HomographyDecomposition | None = None) -> ServoOutput:
    """
    Return e, L_hat and M for the tracker homography ``G_px`` (3, 3) and intrinsics K (3, 3).

    ``previous`` is the previous frame's decomposition (continuity). Raises InvalidInputError /
    DegenerateGeometryError for bad or degenerate input.
    """
    H_track = hg.normalize_homography(G_px, K)
    H = hg.invert_homography(H_track)  # current -> target
    eye_to_hand = cfg.configuration is Configuration.EYE_TO_HAND
    dec = geometry = None
    if cfg.scheme == 'pbvs' or eye_to_hand:
        dec = hg.decompose_homography(H, normal_prior=cfg.normal_prior, previous=previous)
    if cfg.scheme == 'pbvs':
        t = task_functions.metric_translation(dec, cfg.d_target)
        e = task_functions.pbvs_error(dec.R, t)
        L_hat = task_functions.pbvs_interaction_matrix(dec.R)
    else:
        m_star = np.array([cfg.m_star[0], cfg.m_star[1], 1.0])
        H_e = hg.scale_euclidean(H)
        e = task_functions.ibvs_error(H_e, m_star)
        n = np.asarray(cfg.target_normal, dtype=float)
        n_target = n / np.linalg.norm(n) / cfg.d_target
        if cfg.ibvs_interaction == 'identity':
            L_hat = np.eye(6)
        else:
            L_hat = task_functions.ibvs_interaction_at_goal(n_target, m_star)
        weights = (np.asarray(cfg.walking_projection_weights, float) if cfg.walking_projection
                   else None)
        geometry = IbvsGeometry(H=H_e, n_over_d=hg.plane_in_source_view(H_e, n_target),
                                m_star=m_star, weights=weights)
    if not eye_to_hand:
        M = adjoint(np.linalg.inv(cfg.T_base_camera))
    else:
        # X_des = R_bar X_cur + t_bar in C  =>  T_C_pattern_cur = T_bar^-1 T_C_pattern_des.
        t_bar = task_functions.metric_translation(dec, cfg.d_target)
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
    T_target_base = None
    if not eye_to_hand:
        try:  # an extra output: its failure leaves the task as it is
            T_target_base = target_base_pose(H, cfg)
        except (InvalidInputError, np.linalg.LinAlgError):  # DegenerateGeometryError included
            T_target_base = None
        if T_target_base is not None and not np.all(np.isfinite(T_target_base)):
            T_target_base = None
    return ServoOutput(e=e, L_hat=L_hat, M=M, decomposition=dec, e_law=e_law, geometry=geometry,
                       T_target_base=T_target_base)


class ServoTask:
    """
    The servo task of a stream of frames (ViSP-style: configure once, one update per frame).

    Keeps the previous frame's decomposition for continuity; :meth:`reset` forgets it (target
    lost, bad frame).
    """

    def __init__(self, cfg: ServoConfig) -> None:
        """Configure the task; no frame seen yet."""
        self.cfg = cfg
        self._previous: hg.HomographyDecomposition | None = None

    def reset(self) -> None:
        """Forget the previous decomposition (the next frame chooses without continuity)."""
        self._previous = None

    def update(self, G_px: np.ndarray, K: np.ndarray) -> ServoOutput:
        """Return the task of one tracker homography (3, 3) with intrinsics K (3, 3)."""
        try:
            out = servo_task(G_px, K, self.cfg, self._previous)
        except (InvalidInputError, np.linalg.LinAlgError):
            self._previous = None
            raise
        self._previous = out.decomposition
        return out
