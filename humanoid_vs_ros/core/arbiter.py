"""
The TBG-hierarchy arbiter: everything from the measured task e to the robot twist nu_m (§3-§4).

:class:`Arbiter` selects the law at each control tick: the TBG law (24) or the exponential
baseline (7)/(14) for the visual task alone; with an obstacle, the paper's switching between (24)
and (38) (``switching``), the smooth transition (39)-(40) (``smooth``) or no obstacle handling
(``none``). Everything is written for the robot twist nu_m (:mod:`humanoid_vs_ros.core.hierarchy`);
the walking-generator input follows from eq. (4). :class:`ServoArbiter` wraps it with what a
controller needs between the measurements and the command: the task's arrival and staleness, the
TBG restart, both filters and the saturation; its nodes only convert messages.

Decisions where the paper is silent (measurements behind them: README, decisions):

* Switching: (38) while e_o <= 0, (24) otherwise, as §4 states.
* Smooth: h_t ramps to 1 over ``transition_duration`` with the TBG shape (23) while the robot is
  inside the circle (e_o <= 0) and the visual law alone approaches (J_o nu_visual < 0), else back
  to 0, where (39) equals the visual law: no jump either way.
* Smooth: the obstacle error is one-sided, min(e_o, 0), so the robot is never parked on the
  circle; ``approach_limit`` (beyond the paper) uses :func:`hierarchy.barrier_error` instead.
* Smooth: an obstacle lost while h_t > 0 keeps its last task for the ramp down.
* ``task_filter_time_constant`` tau (0 = off): the laws see a first-order low-pass of e and of J_v
  (:class:`~humanoid_vs_ros.core.filters.LowPass`), a lag that keeps a phase margin of
  90 deg - atan(lambda_max tau) with the TBG gain (22).
* ``obstacle_filter_time_constant`` (0 = off): the same low-pass on x_o of (33), reset when the
  obstacle is lost.
* ``activation_margin`` (beyond the paper, 0 = the paper): the smooth ramp starts at
  x_o <= d_s + margin; :func:`approach_during_ramp` bounds the margin needed.
* ``clearance_margin`` (beyond the paper, 0 = the paper): the task (32) regulates x_o to
  d_s + margin (absorbs the gait sway); d_s stays the distance a run is judged by.
* ``slide_gain`` (beyond the paper, 0 = the paper): both modes use the two-row task of
  :func:`hierarchy.slide_law` (radial row of (32)-(36) and the circle's tangent) in place of
  (38)/(39); the side (:func:`hierarchy.slide_side`) is kept while the visual law approaches.
* :class:`ServoArbiter`, a missing frame is not a lost target: a task older than
  ``stale_timeout`` (frames missed) is held up to ``hold_time``: the TBG clock runs on and the law
  gets e + de, de the integral since the task's tick of e_dot = -/+ J_v nu_w of (6)/(13)
  (:func:`predicted_error_rate`; J_v = L_hat M, nu_w the walking part (4) of the saturated
  command, held over each tick); the next task resumes with its own e, no restart. Until
  ``stale_timeout`` the task is used as is, so on-time frames give the paper's law unchanged.
* :class:`ServoArbiter`, after a stop (declared loss, a gap beyond ``hold_time``, a failure) the
  next task starts the TBG again; ``reacquisition: keep_tf`` re-anchors it on the current error:
  t0 = now, h0 = the h at which the first start's closed form (31) has ||e||
  (:func:`reanchor_progress`), so that with tf kept (31) still ends at the planned residual; tf
  is kept when tf - now >= max(T_need, T_floor), T_need the shortest duration whose closed-form
  peak speed stays within ``max_linear`` / ``max_angular`` (:func:`reanchor_duration`), T_floor
  the shortest TBG the loop's delays allow (:func:`reanchor_floor`), else tf = now + that
  (:class:`Activation` says which and why).
  ``restart`` is the paper's t0 = now, tf = now + ``tbg_duration``.
* :class:`ServoArbiter`: a task, obstacle or external twist counts from the control tick that
  first uses it (its time stamp is that tick's time), not from its arrival: the same inputs give
  the same commands whatever the transport's timing.
* :class:`ServoArbiter`: ``task_filter_window`` > 0 replaces e, on arrival, by its moving average
  over that window (:class:`~humanoid_vs_ros.core.filters.MovingAverage`, one gait cycle removes
  the head camera's sway); it restarts with the TBG, not after a hold (its trapezoid bridges the
  gap). ``task_filter_walk`` (beyond the paper) adds the change the commanded walk predicts over
  the window (:class:`~humanoid_vs_ros.core.filters.WalkAverage`, the rates of the hold's
  prediction), and the law gets e + de at every tick, on-time frames too: the prediction since
  the frame.
* :class:`ServoArbiter`: the robot stops (zero nu_m) when the task is declared lost
  (:meth:`ServoArbiter.lose_task`), older than max(``stale_timeout``, ``hold_time``), malformed,
  or when a law fails; the twist is scaled uniformly to ``max_linear`` / ``max_angular``
  (:func:`~humanoid_vs_ros.core.control_laws.saturate`).
"""

from dataclasses import dataclass, field, replace
from enum import Enum
import math
from typing import Mapping, Optional

from humanoid_vs_ros.config import defaults, ParamSpec, spec_table
from humanoid_vs_ros.core import hierarchy
from humanoid_vs_ros.core import tbg as tbg_mod
from humanoid_vs_ros.core.control_laws import (Configuration, saturate, WALKING_COLUMNS,
                                               wpg_input)
from humanoid_vs_ros.core.filters import LowPass, MovingAverage, WalkAverage
from humanoid_vs_ros.core.spatial import as_matrix
from humanoid_vs_ros.errors import InvalidInputError, InvalidParameterError
import numpy as np

#: The arbiter's parameters (the arbiter node declares the same specs).
ARBITER_SPECS = (
    ParamSpec('configuration', 'str', 'camera configuration: sign of (24)',
              choices=('eye_in_hand', 'eye_to_hand'), default='eye_in_hand'),
    ParamSpec('law', 'str', 'tbg (22)-(24) | exponential (7)/(14) | external (twist in)',
              choices=('tbg', 'exponential', 'external'), default='tbg'),
    ParamSpec('obstacle_mode', 'str', 'none | switching (24)<->(38) | smooth (39)-(40)',
              choices=('none', 'switching', 'smooth'), default='smooth'),
    ParamSpec('tbg_duration', 'float', 't_f - t_0 of the TBG, t_0 = activation of the task',
              's', low=0.0, high=3600.0, low_open=True, default=39.0),
    ParamSpec('tbg_delta', 'float', 'delta of eq. (22)', '-', low=0.0, high=0.0999,
              low_open=True, default=0.001),
    ParamSpec('tbg_lambda0', 'float', 'lambda_0 of eq. (22)', '1/s', low=0.0, high=10.0,
              low_open=True, default=0.01),
    ParamSpec('lambda_exponential', 'float', 'gain of the exponential law (7)', '1/s',
              low=0.0, high=10.0, low_open=True, default=0.15),
    ParamSpec('security_distance', 'float', 'd_s of eq. (32)', 'm', low=0.0, high=10.0,
              low_open=True, default=0.5),
    ParamSpec('lambda_o', 'float', 'obstacle-task gain of (38)-(40)', '1/s', low=0.0,
              high=10.0, low_open=True, default=0.7),
    ParamSpec('transition_duration', 'float', 'duration of the smooth transition h_t', 's',
              low=0.0, high=600.0, low_open=True, default=9.0),
    ParamSpec('task_filter_time_constant', 'float', 'tau of the low-pass of e and J_v fed to '
              'the laws, 0 = off', 's', low=0.0, high=60.0, default=0.0),
    ParamSpec('obstacle_filter_time_constant', 'float', 'tau of the low-pass of the obstacle '
              'position x_o of (33), 0 = off', 's', low=0.0, high=60.0, default=0.0),
    ParamSpec('activation_margin', 'float', 'smooth law: the h_t ramp starts at x_o <= d_s + '
              'margin; 0 = the paper', 'm', low=0.0, high=10.0, default=0.0),
    ParamSpec('slide_gain', 'float', '> 0: two-row obstacle task (radial and tangent) in place '
              'of (38)/(39); 0 = the paper', '-', low=0.0, high=10.0, default=0.0),
    ParamSpec('clearance_margin', 'float', 'the obstacle task (32) uses d_s + margin; 0 = the '
              'paper', 'm', low=0.0, high=10.0, default=0.0),
    ParamSpec('approach_limit', 'bool', 'smooth law: outside the circle limit the approach to '
              'e_o_dot >= -lambda_o e_o instead of min(e_o, 0)', default=False),
    ParamSpec('stale_timeout', 'float', 'a task older than this is late (frames missed): its e '
              'is predicted until hold_time, then the robot stops; an external twist older '
              'than this stops the robot', 's', low=0.0, high=10.0, low_open=True, default=0.1),
    ParamSpec('hold_time', 'float', 'longest a late task is held (predicted with the commanded '
              'twist) before the robot stops; <= stale_timeout: stop at stale_timeout', 's',
              low=0.0, high=10.0, default=0.5),
    ParamSpec('reacquisition', 'str', 'the TBG on the first task after a stop: keep_tf '
              '(re-anchored on the current error, tf kept when feasible) | restart (t0 = now, '
              'tf = now + tbg_duration)', choices=('keep_tf', 'restart'), default='keep_tf'),
    ParamSpec('tbg_min_duration', 'float', 'shortest tf - t0 of a re-anchored TBG (and 20 x the '
              'delay of the filters on e; at most tbg_duration)', 's', low=0.0, high=3600.0,
              low_open=True, default=5.0),
    ParamSpec('obstacle_timeout', 'float', 'obstacle older than this is forgotten', 's',
              low=0.0, high=10.0, low_open=True, default=0.3),
    ParamSpec('max_linear', 'float', 'saturation of |(v_x, v_y)| (scales the whole twist)',
              'm/s', low=0.0, high=1.0, low_open=True, default=0.1),
    ParamSpec('max_angular', 'float', 'saturation of |w_z| (scales the whole twist)', 'rad/s',
              low=0.0, high=5.0, low_open=True, default=0.5),
    ParamSpec('task_filter_window', 'float', 'moving average of e before the law (gait sway), '
              '0 = off', 's', low=0.0, high=10.0, default=0.0),
    ParamSpec('task_filter_walk', 'bool', 'compensate the lag of the average with the commanded '
              'walk and predict e with it between frames (needs task_filter_window > 0; false: '
              'the plain average)', default=False),
)
_SPEC = spec_table(ARBITER_SPECS)


def _default(name: str):
    return _SPEC[name].default


class VisualLaw(str, Enum):
    """Gain of the visual task."""

    TBG = 'tbg'                  # lambda(t) of eq. (22) in (24)
    EXPONENTIAL = 'exponential'  # constant lambda, eq. (7)/(14)


class ObstacleMode(str, Enum):
    """How the obstacle task is combined with the visual task."""

    NONE = 'none'
    SWITCHING = 'switching'  # (24) <-> (38)
    SMOOTH = 'smooth'        # (39)-(40)


@dataclass(frozen=True)
class ArbiterParams:
    """Parameters of :class:`Arbiter` (SI units; defaults and ranges: :data:`ARBITER_SPECS`)."""

    configuration: Configuration = Configuration(_default('configuration'))
    visual_law: VisualLaw = VisualLaw.TBG
    tbg: tbg_mod.TBGParams = field(default_factory=tbg_mod.TBGParams)
    lambda_exponential: float = _default('lambda_exponential')
    obstacle_mode: ObstacleMode = ObstacleMode(_default('obstacle_mode'))
    security_distance: float = _default('security_distance')
    lambda_o: float = _default('lambda_o')
    transition_duration: float = _default('transition_duration')
    task_filter_time_constant: float = _default('task_filter_time_constant')
    obstacle_filter_time_constant: float = _default('obstacle_filter_time_constant')
    activation_margin: float = _default('activation_margin')
    slide_gain: float = _default('slide_gain')
    clearance_margin: float = _default('clearance_margin')
    approach_limit: bool = _default('approach_limit')

    def __post_init__(self):
        """Validate with :data:`ARBITER_SPECS`; the enums accept their string values."""
        object.__setattr__(self, 'configuration', Configuration(self.configuration))
        object.__setattr__(self, 'visual_law', VisualLaw(self.visual_law))
        object.__setattr__(self, 'obstacle_mode', ObstacleMode(self.obstacle_mode))
        for name in ('lambda_exponential', 'security_distance', 'lambda_o', 'transition_duration',
                     'task_filter_time_constant', 'obstacle_filter_time_constant',
                     'activation_margin', 'slide_gain', 'clearance_margin', 'approach_limit'):
            _SPEC[name].validate(getattr(self, name))


@dataclass(frozen=True)
class ArbiterOutput:
    """One control tick: robot twist nu_m (6,), WPG input (v_x, v_y, w_z) (3,), and diagnostics."""

    nu_m: np.ndarray
    cmd: np.ndarray
    lambda_v: float
    h_t: float
    law: str
    obstacle: Optional[hierarchy.ObstacleTask]


def approach_during_ramp(speed: float, transition_duration: float) -> float:
    """
    Return how far (m) the robot still approaches the obstacle during a full ramp of h_t.

    With the one-sided error at 0, (40) gives d x_o / dt = -(1 - h_t(t)) ``speed`` for a constant
    approach speed ``speed`` = -J_o nu_visual (m/s), so the distance covered over the ramp of
    ``transition_duration`` (s) is speed * int_0^T (1 - h_t) dt = speed * T / 2 (the TBG shape (23)
    is point-symmetric about T / 2). A lower bound for ``activation_margin``.
    """
    return 0.5 * float(speed) * float(transition_duration)


class Arbiter:
    """Stateful selector of the control law (keeps the smooth transition's ramp)."""

    def __init__(self, params: ArbiterParams):
        """Create an arbiter with h_t = 0 (visual task alone)."""
        self.params = params
        self._ramp = (0.0, 0.0, 0.0)  # (t_start, h_start, h_target)
        self._last_task: Optional[hierarchy.ObstacleTask] = None
        self._e_filter = LowPass(params.task_filter_time_constant)
        self._j_filter = LowPass(params.task_filter_time_constant)
        self._o_filter = LowPass(params.obstacle_filter_time_constant)
        self._side: Optional[float] = None  # side of the slide tangent (+1 / -1), one activation

    def filtered_error(self, t: float, e) -> np.ndarray:
        """
        Return the low-passed task error e_f (6,) at t after feeding e (6,) (see module doc).

        With ``task_filter_time_constant`` = 0, or at the first call, e itself.
        """
        return self._e_filter.update(t, e)

    def h_t(self, t: float) -> float:
        """Return the current transition value (h_t of eq. (40)) at t, in [0, 1]."""
        t0, h0, target = self._ramp
        shape = tbg_mod.TBGParams(t0=t0, tf=t0 + self.params.transition_duration)
        return float(h0 + (target - h0) * tbg_mod.h(t, shape))

    def _ramp_to(self, t: float, target: float):
        if self._ramp[2] != target:
            self._ramp = (t, self.h_t(t), target)

    def lambda_v(self, t: float) -> float:
        """Return the visual gain at t: lambda(t) (22) or the constant exponential gain."""
        p = self.params
        if p.visual_law is VisualLaw.TBG:
            return float(tbg_mod.gain(t, p.tbg))
        return p.lambda_exponential

    def _slide(self, e, J_v, task, task_used, nu_vis, lam: float, h_t: float) -> np.ndarray:
        """Return the two-row law (hierarchy.slide_law) on this activation's side."""
        p = self.params
        if self._side is None:
            self._side = hierarchy.slide_side(task)
        t_o = hierarchy.slide_tangent(task, self._side)
        v_t = hierarchy.slide_speed(task, t_o, nu_vis, p.slide_gain, p.lambda_o)
        return hierarchy.slide_law(e, J_v, task_used, t_o, v_t, p.lambda_o, lam, h_t,
                                   p.configuration)

    def step(self, t: float, e, J_v, p_obstacle=None) -> ArbiterOutput:
        """
        Return the command at time t for task error e (6,), J_v (6, 6), obstacle (2,) or None.

        e is low-passed first when ``task_filter_time_constant`` > 0 (module doc). Raises
        InvalidInputError for NaN/inf inputs (callers stop the robot).
        """
        p = self.params
        cfg = p.configuration
        lam = self.lambda_v(t)
        e = self.filtered_error(t, as_matrix(e, (6,), 'e'))
        J_v = self._j_filter.update(t, as_matrix(J_v, (6, 6), 'J_v'))
        nu_vis = hierarchy.visual_law(e, J_v, lam, cfg)
        task = None
        if p_obstacle is None:
            self._o_filter.reset()
        elif p.obstacle_mode is not ObstacleMode.NONE:
            p_obstacle = self._o_filter.update(t, as_matrix(p_obstacle, (2,), 'p_obstacle'))
            task = hierarchy.obstacle_task(p_obstacle, p.security_distance + p.clearance_margin)
        nu, law, h_t = nu_vis, 'visual', 0.0
        if task is None or float((task.J_o @ nu_vis)[0]) >= 0.0:
            self._side = None
        if p.obstacle_mode is ObstacleMode.SWITCHING and task is not None and task.e_o <= 0:
            if p.slide_gain > 0.0:
                nu = self._slide(e, J_v, task, task, nu_vis, lam, 1.0)
            else:
                nu = hierarchy.hierarchical_law(e, J_v, task, p.lambda_o, lam, cfg)
            law, h_t = 'hierarchical', 1.0
        elif p.obstacle_mode is ObstacleMode.SMOOTH:
            if task is not None:
                self._last_task = task
                approaching = float((task.J_o @ nu_vis)[0]) < 0.0
                near = task.e_o <= p.activation_margin
                self._ramp_to(t, 1.0 if (near and approaching) else 0.0)
            else:
                self._ramp_to(t, 0.0)
            h_t = self.h_t(t)
            used = task if task is not None else self._last_task
            if h_t > 0.0 and used is not None:
                e_o = (hierarchy.barrier_error(used, nu_vis, p.lambda_o) if p.approach_limit
                       else min(used.e_o, 0.0))
                one_sided = replace(used, e_o=e_o)
                if p.slide_gain > 0.0:
                    nu = self._slide(e, J_v, used, one_sided, nu_vis, lam, h_t)
                else:
                    nu = hierarchy.smooth_transition_law(e, J_v, one_sided, p.lambda_o, lam,
                                                         h_t, cfg)
                law = 'smooth'
        return ArbiterOutput(nu_m=nu, cmd=wpg_input(nu, check=False), lambda_v=lam, h_t=h_t,
                             law=law, obstacle=task)


def arbiter_params(p: Mapping, t0: float) -> ArbiterParams:
    """Return the :class:`ArbiterParams` of validated :data:`ARBITER_SPECS` values, TBG from t0."""
    return ArbiterParams(
        configuration=p['configuration'],
        visual_law=('exponential' if p['law'] == 'exponential' else 'tbg'),
        tbg=tbg_mod.TBGParams(t0=t0, tf=t0 + p['tbg_duration'], delta=p['tbg_delta'],
                              lambda0=p['tbg_lambda0']),
        lambda_exponential=p['lambda_exponential'], obstacle_mode=p['obstacle_mode'],
        security_distance=p['security_distance'], lambda_o=p['lambda_o'],
        transition_duration=p['transition_duration'],
        task_filter_time_constant=p['task_filter_time_constant'],
        obstacle_filter_time_constant=p['obstacle_filter_time_constant'],
        activation_margin=p['activation_margin'], slide_gain=p['slide_gain'],
        clearance_margin=p['clearance_margin'], approach_limit=p['approach_limit'])


@dataclass(frozen=True)
class Activation:
    """
    How the TBG (re)started at one tick of :class:`ServoArbiter` (module doc, re-anchoring).

    ``kind``: ``start`` (first task), ``restart`` (t0 = t, tf = t + ``tbg_duration``: the paper,
    or a law without TBG), ``reanchor`` (after a loss, ``reacquisition: keep_tf``). ``tbg`` the new
    profile (t0 = now, tf, h0), ``tf_kept`` whether tf is the one planned at the first start,
    ``required_duration`` the shortest tf - t0 within the walking limits (s, inf: none),
    ``peak_speed`` the bound on |(v_x, v_y)| of the re-anchored closed form (m/s), ``note`` one
    line for the log.
    """

    kind: str
    t: float
    tbg: tbg_mod.TBGParams
    tf_kept: bool = True
    required_duration: float = 0.0
    peak_speed: float = 0.0
    note: str = ''


@dataclass(frozen=True)
class ArbiterCommand:
    """
    One control tick of :class:`ServoArbiter`.

    ``nu_m`` (6,) the saturated robot twist (zeros when stopped), ``cmd`` (3,) its (v_x, v_y, w_z)
    of eq. (4), ``nu_task`` (6,) = M nu_m the twist in the task's frame (zeros when stopped),
    ``law`` (``visual``, ``hierarchical``, ``smooth``, ``external`` or ``stopped``), ``lambda_v``,
    ``h_t``, ``h`` and ``h_dot`` of eqs. (22), (23), (40), ``reason`` why the robot is stopped
    (empty while moving), ``activated``: True at the tick the TBG (re)started (``activation``
    says how), ``task_age`` the age of the task used (s, NaN without one), ``held``: True when
    that task is late and its e was predicted (module doc), ``e`` (6,) the e the law used (None
    when stopped), ``tbg_t0`` / ``tbg_tf`` of the running TBG (NaN without one).
    """

    nu_m: np.ndarray
    cmd: np.ndarray
    nu_task: np.ndarray
    law: str
    lambda_v: float = 0.0
    h_t: float = 0.0
    h: float = 0.0
    h_dot: float = 0.0
    reason: str = ''
    activated: bool = False
    activation: Optional[Activation] = None
    task_age: float = math.nan
    held: bool = False
    e: Optional[np.ndarray] = None
    tbg_t0: float = math.nan
    tbg_tf: float = math.nan

    @property
    def stopped(self) -> bool:
        """Return True when the robot must stand still."""
        return self.law == 'stopped'


def predicted_error_rate(J_v, nu_m, config: Configuration) -> np.ndarray:
    """
    Return e_dot (6,) of the task under the robot twist nu_m (6,): -/+ J_v nu_m of (6)/(13).

    With J_v = L_hat M (6, 6) and nu_task = M nu_m, eye-in-hand e_dot = +L nu (6) and eye-to-hand
    e_dot = -L nu_bar (13): e_dot = -sign J_v nu_m with the sign of
    :class:`~humanoid_vs_ros.core.control_laws.Configuration` (-1 / +1).
    """
    return -Configuration(config).sign * (as_matrix(J_v, (6, 6), 'J_v')
                                          @ as_matrix(nu_m, (6,), 'nu_m'))


def walking_part(nu_m) -> np.ndarray:
    """Return nu_m (6,) with the components walking cannot realise set to 0 (eq. (4))."""
    out = np.zeros(6)
    cols = list(WALKING_COLUMNS)
    out[cols] = np.asarray(nu_m, dtype=float)[cols]
    return out


def reanchor_progress(e_norm: float, e0_norm: float, t: float, plan: tbg_mod.TBGParams) -> float:
    """
    Return h_hat: the h at which the planned closed form (31) has the error ``e_norm``.

    (31) from ``plan`` (t0, delta, lambda0) and ||e(t0)|| = ``e0_norm``: ||e(t)|| = e0_norm
    exp(-lambda0 (t - t0)) (1 - h / (1 + delta)), solved for h at time ``t``; clipped to
    [0, 1 - delta] (an error larger than the first one re-anchors at 0, one below the planned
    residual near 1). A TBG re-anchored at (t, h_hat) with tf kept ends at the planned residual
    e0_norm exp(-lambda0 (tf - t0)) delta / (1 + delta) (:func:`tbg.closed_form_error`).
    """
    if not e0_norm > 0.0:
        return 0.0
    r = e_norm / e0_norm * math.exp(plan.lambda0 * (t - plan.t0))
    return float(min(max((1.0 + plan.delta) * (1.0 - r), 0.0), 1.0 - plan.delta))


def reanchor_duration(unit_twist, h0: float, delta: float, lambda0: float, max_linear: float,
                      max_angular: float) -> tuple[float, float]:
    """
    Return (shortest feasible tf - t0 (s), speed factor) of a TBG re-anchored at h0.

    ``unit_twist`` (6,) is the law's twist at unit gain, nu_1 = -/+ J_v^-1 e (m, rad: the
    displacement of the linear model). The re-anchored closed form (31), e(t) = e(t0) g(t) with
    g = exp(-lambda0 s) (1 + delta - h(t)) / (1 + delta - h0), asks nu(t) = nu_1 |g_dot(t)|, and
    |g_dot| <= lambda0 + max h_dot / (1 + delta - h0) = lambda0 + c / T with c = (1 - h0) pi / 2
    / (1 + delta - h0) for a duration T (h_dot of (23) peaks at (1 - h0) pi / (2 T)). Feasible
    when the walking components of eq. (4) stay within ``max_linear`` (|(v_x, v_y)|, m/s) and
    ``max_angular`` (|w_z|, rad/s): T >= c / (k_max - lambda0), k_max = min(max_linear / |(v_x,
    v_y)|, max_angular / |w_z|) of nu_1. Returns (inf, k_max) when even lambda0 saturates.
    """
    vx, vy, wz = wpg_input(unit_twist, check=False)
    lin, ang = float(np.hypot(vx, vy)), abs(float(wz))
    k_max = min(max_linear / lin if lin > 0 else math.inf,
                max_angular / ang if ang > 0 else math.inf)
    if not k_max > lambda0:
        return math.inf, k_max
    c = (1.0 - h0) * 0.5 * math.pi / (1.0 + delta - h0)
    return c / (k_max - lambda0), k_max


#: A re-anchored TBG lasts at least this many loop delays (see :func:`reanchor_floor`).
DELAY_FACTOR = 20.0


def reanchor_floor(p: Mapping) -> float:
    """
    Return the shortest duration (s) of a re-anchored TBG for validated arbiter values ``p``.

    max(``tbg_min_duration``, DELAY_FACTOR tau_d), at most ``tbg_duration``; tau_d =
    ``task_filter_window`` / 2 + ``task_filter_time_constant`` is the delay of the filters on e.
    Decision: whatever its duration T, the TBG's gain (22) exceeds 1 / tau_d during its last
    ~2 tau_d, which a loop delayed by tau_d cannot follow, and (31) enters that phase with the
    fraction ~ (pi tau_d / T)^2 of its error: T >= 20 tau_d keeps it below 2.5 %.
    """
    tau_d = 0.5 * p['task_filter_window'] + p['task_filter_time_constant']
    return min(max(p['tbg_min_duration'], DELAY_FACTOR * tau_d), p['tbg_duration'])


class ServoArbiter:
    """
    From measured tasks and obstacles to the robot twist, one :meth:`step` per control tick.

    Configure once with validated :data:`ARBITER_SPECS` values (missing ones take the spec
    defaults); feed inputs as they arrive (:meth:`set_task`, :meth:`lose_task`,
    :meth:`set_obstacle`, :meth:`set_external`, ...) and call :meth:`step` at every tick. The
    decisions are in the module docstring.
    """

    def __init__(self, params: Mapping | None = None) -> None:
        """Validate the parameters (InvalidParameterError names the wrong one)."""
        p = defaults(ARBITER_SPECS)
        p.update(params or {})
        for spec in ARBITER_SPECS:
            p[spec.name] = spec.validate(p[spec.name])
        arbiter_params(p, 0.0)  # fails now on inconsistent values, not at the first task
        if p['task_filter_walk'] and not p['task_filter_window'] > 0.0:
            raise InvalidParameterError('parameter task_filter_walk needs task_filter_window > '
                                        f'0 s, got {p["task_filter_window"]}')
        self.p = p
        self.config = Configuration(p['configuration'])
        self.core: Optional[Arbiter] = None
        self._filter = (WalkAverage(p['task_filter_window']) if p['task_filter_walk']
                        else MovingAverage(p['task_filter_window']))
        self._task = None           # (e, L_hat, M) used by the laws, or None
        self._task_time = None      # time of the tick that first used it (s)
        self._pending_task = None
        self._obstacle = None
        self._obstacle_time = None
        self._pending_obstacle = None
        self._ext = None
        self._ext_time = None
        self._pending_ext = None
        self._de = np.zeros(6)      # predicted change of e since the task's time (hold)
        self._nu_walk = np.zeros(6)  # walking part of the last command (zeros when stopped)
        self._last_t = None         # time of the last step (s)
        self._plan = None           # (TBGParams of the first start, ||e(t0)||)
        self.activations: list[Activation] = []
        self.holds = 0              # hold episodes: late tasks commanded from (predicted)
        self._holding = False
        self.longest_hold = 0.0     # largest task age commanded from (s)
        self.reason = 'no task yet'

    # --- inputs ---------------------------------------------------------------------------

    def set_task(self, e, L_hat, M) -> None:
        """Take a new task e (6,), L_hat (6, 6), M (6, 6), used from the next :meth:`step`."""
        self._pending_task = (np.asarray(e, float), np.asarray(L_hat, float),
                              np.asarray(M, float))

    def lose_task(self, reason: str) -> None:
        """Target declared lost (empty task, malformed message): stop now, until a new task."""
        self._pending_task = None
        self._task = None
        self._invalidate(reason)

    def set_obstacle(self, p_base) -> None:
        """Take a new obstacle position x_o (2,) in the robot frame, used from the next step."""
        self._pending_obstacle = np.asarray(p_base, float)[:2].copy()

    def lose_obstacle(self) -> None:
        """Forget the obstacle (malformed message)."""
        self._pending_obstacle = None
        self._obstacle = None

    def set_external(self, nu_m) -> None:
        """Take a new external robot twist nu_m (6,) (law ``external``) for the next step."""
        self._pending_ext = np.asarray(nu_m, float)

    def lose_external(self, reason: str) -> None:
        """No external twist (malformed message): stop now."""
        self._pending_ext = None
        self._ext = None
        self._invalidate(reason)

    def _invalidate(self, reason: str) -> None:
        self.core = None
        self._nu_walk = np.zeros(6)
        self.reason = reason

    # --- tick -----------------------------------------------------------------------------

    def _predict(self, t: float) -> None:
        """Integrate the last command over [last step, t] into the predicted change of e."""
        if self._task is not None and self._last_t is not None and t > self._last_t:
            try:
                J_v = hierarchy.visual_jacobian(self._task[1], self._task[2])
                rate = predicted_error_rate(J_v, self._nu_walk, self.config)
                self._de = self._de + rate * (t - self._last_t)
                if self.p['task_filter_walk']:
                    self._filter.integrate(self._last_t, t, rate)
            except InvalidInputError:
                self._de = np.zeros(6)  # a bad J_v: the law fails on it too and stops the robot
        self._last_t = t

    def _consume(self, t: float) -> None:
        if self._pending_task is not None:
            e, L_hat, M = self._pending_task
            self._pending_task = None
            if self.core is None:
                self._filter.reset()  # the average restarts with the TBG
            try:
                self._task = (self._filter.update(t, e), L_hat, M)
                self._task_time = t
                self._de = np.zeros(6)
            except InvalidInputError as exc:
                self._filter.reset()
                self._task = None
                self._invalidate(f'task filter rejected the task: {exc}')
        if self._pending_obstacle is not None:
            self._obstacle, self._obstacle_time = self._pending_obstacle, t
            self._pending_obstacle = None
        if self._pending_ext is not None:
            self._ext, self._ext_time = self._pending_ext, t
            self._pending_ext = None

    @staticmethod
    def _fresh(stamp: float | None, now: float, timeout: float) -> bool:
        return stamp is not None and now - stamp <= timeout + 1e-9

    def _stopped(self) -> ArbiterCommand:
        z = np.zeros(6)
        self._nu_walk = z.copy()
        self._holding = False
        return ArbiterCommand(nu_m=z, cmd=np.zeros(3), nu_task=z.copy(), law='stopped',
                              reason=self.reason)

    def _activate(self, t: float, e: np.ndarray, J_v: np.ndarray) -> Activation:
        """Start the TBG on the task e (6,), J_v (6, 6) at t: first start, restart or re-anchor."""
        p = self.p
        base = arbiter_params(p, t)
        plan = self._plan
        e_norm = float(np.linalg.norm(e))
        if plan is None or p['reacquisition'] == 'restart' or p['law'] != 'tbg':
            kind = 'start' if plan is None else 'restart'
            act = Activation(kind, t, base.tbg, tf_kept=plan is None,
                             note=f'TBG {kind} at t={t:.3f} s: t0={t:.3f} s, '
                                  f'tf={base.tbg.tf:.3f} s')
            if plan is None:
                self._plan = (base.tbg, e_norm)
        else:
            first, e0_norm = plan
            h0 = reanchor_progress(e_norm, e0_norm, t, first)
            unit = hierarchy.visual_law(e, J_v, 1.0, self.config)
            needed, k_max = reanchor_duration(unit, h0, first.delta, first.lambda0,
                                              p['max_linear'], p['max_angular'])
            floor = reanchor_floor(p)
            needed_eff = max(needed, floor)
            remaining = first.tf - t
            lin = float(np.hypot(*wpg_input(unit, check=False)[:2]))
            if math.isinf(needed):
                tf, kept = t + p['tbg_duration'], False
                why = (f'no tf is feasible (lambda0 alone exceeds the walking limits, k_max='
                       f'{k_max:.3g} 1/s): tf = t + tbg_duration')
            elif remaining >= needed_eff - 1e-9:
                tf, kept = first.tf, True
                why = (f'tf kept: remaining {remaining:.2f} s >= needed {needed_eff:.2f} s')
            else:
                tf, kept = t + needed_eff, False
                why = (f'remaining {remaining:.2f} s < needed {needed_eff:.2f} s (walking '
                       f'limits {p["max_linear"]:g} m/s, {p["max_angular"]:g} rad/s: '
                       f'{needed:.2f} s; shortest TBG {floor:.2f} s): chose tf={tf:.3f} s')
            prof = replace(base.tbg, tf=tf, h0=h0)
            c = (1.0 - h0) * 0.5 * math.pi / (1.0 + prof.delta - h0)
            speed = lin * (prof.lambda0 + c / (tf - t))
            act = Activation('reanchor', t, prof, tf_kept=kept, required_duration=needed_eff,
                             peak_speed=speed,
                             note=f'TBG re-anchored at t={t:.3f} s on |e|={e_norm:.4g} '
                                  f'(|e0|={e0_norm:.4g}): h0={h0:.4f}, tf={tf:.3f} s, peak '
                                  f'speed {speed:.3g} m/s; {why}')
            base = replace(base, tbg=prof)
        self.core = Arbiter(base)
        self.activations.append(act)
        return act

    def step(self, t: float) -> ArbiterCommand:
        """Return the command of the control tick at time ``t`` (s); never raises on data."""
        self._predict(t)
        self._consume(t)
        p = self.p
        activation = None
        age, held = math.nan, False
        try:
            if p['law'] == 'external':
                if self._ext is None or not self._fresh(self._ext_time, t, p['stale_timeout']):
                    if self._ext is not None:
                        self.reason = 'external twist is stale'
                    return self._stopped()
                nu_m, M, lam, h_t, law = self._ext.copy(), np.eye(6), 0.0, 0.0, 'external'
                e_used = None
            else:
                limit = max(p['stale_timeout'], p['hold_time'])
                if self._task is None or not self._fresh(self._task_time, t, limit):
                    if self._task is not None:
                        self.reason = (f'no new task for {t - self._task_time:.3f} s '
                                       f'(stale_timeout {p["stale_timeout"]:g} s, hold_time '
                                       f'{p["hold_time"]:g} s)')
                    self.core = None
                    return self._stopped()
                e, L_hat, M = self._task
                J_v = hierarchy.visual_jacobian(L_hat, M)
                age = t - self._task_time
                held = not self._fresh(self._task_time, t, p['stale_timeout'])
                if held or p['task_filter_walk']:
                    e = e + self._de  # predicted with the commanded twist, (6)/(13)
                if self.core is None:
                    activation = self._activate(t, e, J_v)
                obstacle = None
                if self._obstacle is not None and self._fresh(self._obstacle_time, t,
                                                              p['obstacle_timeout']):
                    obstacle = self._obstacle
                out = self.core.step(t, e, J_v, obstacle)
                if not np.all(np.isfinite(out.nu_m)) or not math.isfinite(out.lambda_v):
                    raise InvalidInputError('control law produced a non-finite twist')
                nu_m, lam, h_t, law = out.nu_m, out.lambda_v, out.h_t, out.law
                e_used = e
        except (InvalidInputError, np.linalg.LinAlgError) as exc:
            self._invalidate(f'control law failed: {exc}')
            return self._stopped()
        nu_m = saturate(nu_m, p['max_linear'], p['max_angular'])
        self._nu_walk = walking_part(nu_m)
        if held and not self._holding:
            self.holds += 1
        self._holding = held
        if math.isfinite(age):
            self.longest_hold = max(self.longest_hold, age)
        h = h_dot = 0.0
        t0 = tf = math.nan
        if self.core is not None and self.core.params.visual_law is VisualLaw.TBG:
            prof = self.core.params.tbg
            h, h_dot = float(tbg_mod.h(t, prof)), float(tbg_mod.h_dot(t, prof))
            t0, tf = prof.t0, prof.tf
        self.reason = ''
        return ArbiterCommand(nu_m=nu_m, cmd=wpg_input(nu_m, check=False), nu_task=M @ nu_m,
                              law=law, lambda_v=lam, h_t=h_t, h=h, h_dot=h_dot,
                              activated=activation is not None, activation=activation,
                              task_age=age, held=held, e=e_used, tbg_t0=t0, tbg_tf=tf)
