"""
The TBG-hierarchy arbiter: everything from the measured task e to the robot twist nu_m (§3-§4).

:class:`Arbiter` selects the law at each control tick: the TBG law (24) or the exponential
baseline (7)/(14) for the visual task alone; with an obstacle, the paper's switching between (24)
and (38) (``switching``), the smooth transition (39)-(40) (``smooth``) or no obstacle handling
(``none``). Everything is written for the robot twist nu_m (:mod:`humanoid_vs_ros.core.hierarchy`);
the walking-generator input follows from eq. (4).
:class:`~humanoid_vs_ros.core.supervisor.ServoArbiter` wraps it with what a controller needs
between the measurements and the command (the task stream's supervision).

Decisions where the paper is silent (measurements behind them: docs/control.md,
docs/decisions.md):

* Switching: (38) while e_o <= 0, (24) otherwise, as §4 states.
* Smooth: h_t ramps to 1 over ``transition_duration`` with the TBG shape (23) while the robot is
  inside the circle (e_o <= 0) and the visual law alone approaches (J_o nu_visual < 0), else back
  to 0, where (39) equals the visual law: no jump either way.
* Smooth: the obstacle error is one-sided, min(e_o, 0), so the robot is never parked on the
  circle; ``approach_limit`` (beyond the paper) uses :func:`hierarchy.barrier_error` instead.
* Smooth: an obstacle lost while h_t > 0 keeps its last task for the ramp down, with e_o no
  lower than 0: it holds the robot off the remembered circle, it never pushes it away (a
  forgotten obstacle's last e_o < 0 pushed for the whole ramp down).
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
"""

from dataclasses import dataclass, field, replace
from enum import Enum
from typing import Mapping, Optional

from humanoid_vs_ros.config import ParamSpec, spec_table
from humanoid_vs_ros.core import hierarchy
from humanoid_vs_ros.core import tbg as tbg_mod
from humanoid_vs_ros.core.control_laws import Configuration, wpg_input
from humanoid_vs_ros.core.filters import LowPass
from humanoid_vs_ros.core.spatial import as_matrix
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
              low=0.0, high=10.0, default=1.0),
    ParamSpec('reacquisition', 'str', 'the TBG on the first task after a stop: keep_tf '
              '(re-anchored on the current error, tf kept when feasible) | restart (t0 = now, '
              'tf = now + tbg_duration)', choices=('keep_tf', 'restart'), default='keep_tf'),
    ParamSpec('tbg_min_duration', 'float', 'shortest tf - t0 of a re-anchored TBG (and 20 x the '
              'delay of the filters on e; at most tbg_duration)', 's', low=0.0, high=3600.0,
              low_open=True, default=5.0),
    ParamSpec('retime', 'bool', 're-time the TBG when the walking limits cannot deliver what '
              'its plan asks, and after tf while ||e|| is above convergence_fraction; false = '
              'the paper (the TBG runs open-loop in time)', default=True),
    ParamSpec('convergence_fraction', 'float', '||e|| / ||e(t0)|| within which the task has '
              'converged; above it after tf a short TBG starts', '-', low=0.0, high=1.0,
              low_open=True, default=0.025),
    ParamSpec('retime_dwell', 'float', 'how long the plan must ask too much (or the error stay '
              'above convergence_fraction after tf) before the TBG is re-timed', 's', low=0.0,
              high=60.0, default=1.0),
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
    """
    One control tick: robot twist nu_m (6,), WPG input (v_x, v_y, w_z) (3,), and diagnostics.

    ``e`` (6,) and ``J_v`` (6, 6) are the task the laws used (after the low-pass, if any).
    """

    nu_m: np.ndarray
    cmd: np.ndarray
    lambda_v: float
    h_t: float
    law: str
    obstacle: Optional[hierarchy.ObstacleTask]
    e: Optional[np.ndarray] = None
    J_v: Optional[np.ndarray] = None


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

    def step(self, t: float, e, J_v, p_obstacle=None, lam: float | None = None) -> ArbiterOutput:
        """
        Return the command at time t for task error e (6,), J_v (6, 6), obstacle (2,) or None.

        e is low-passed first when ``task_filter_time_constant`` > 0 (module doc). ``lam`` (1/s)
        replaces the visual gain :meth:`lambda_v` (the supervisor's TBG plan). Raises
        InvalidInputError for NaN/inf inputs (callers stop the robot).
        """
        p = self.params
        cfg = p.configuration
        lam = self.lambda_v(t) if lam is None else float(lam)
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
                if task is None:
                    e_o = max(e_o, 0.0)  # a lost obstacle holds the robot off, never pushes it
                one_sided = replace(used, e_o=e_o)
                if p.slide_gain > 0.0:
                    nu = self._slide(e, J_v, used, one_sided, nu_vis, lam, h_t)
                else:
                    nu = hierarchy.smooth_transition_law(e, J_v, one_sided, p.lambda_o, lam,
                                                         h_t, cfg)
                law = 'smooth'
        return ArbiterOutput(nu_m=nu, cmd=wpg_input(nu, check=False), lambda_v=lam, h_t=h_t,
                             law=law, obstacle=task, e=e, J_v=J_v)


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
