"""
The TBG-hierarchy arbiter: which law drives the robot at each control tick (§3-§4).

Laws: the TBG law (24) or the exponential baseline (7)/(14) for the visual task alone; with an
obstacle, either the paper's switching between (24) and (38) ("switching"), or the smooth
transition (39)-(40) ("smooth"), or no obstacle handling ("none"). Everything is expressed for the
robot twist nu_m (see :mod:`humanoid_vs_ros.core.hierarchy`), and the walking-generator input
follows from eq. (4).

Decisions where the paper is silent:
* Switching: (38) while e_o <= 0, (24) otherwise, exactly as §4 states.
* Smooth: h_t ramps from its current value to 1 over ``transition_duration`` with the TBG shape
  (23) from the instant the robot is inside the circle (e_o <= 0) while the visual law alone would
  bring it closer (J_o nu_visual < 0). The obstacle error is used one-sided, min(e_o, 0), so the
  avoidance task never pulls the robot toward the obstacle (beyond the paper, ``approach_limit``:
  e_eff = min(e_o, max(-J_o nu_visual, 0) / lambda_o), :func:`hierarchy.barrier_error`, which
  outside the circle lets the robot approach at the visual law's speed, but no faster than
  e_o_dot = -lambda_o e_o; used with ``activation_margin`` in §5.2.2). As soon
  as either condition fails (outside the circle, or the visual law itself now leads away), h_t
  ramps back to 0 over the same duration, where (39) equals the visual law again: no jump either
  way, and no robot parked on the circle, which a two-sided e_o would do. If the obstacle is lost
  while h_t > 0 the last known obstacle task is used for the ramp down.
* Task filter (``task_filter_time_constant`` tau, 0 = off): the laws (24), (38), (39)-(40)
  are fed with a first-order low-pass of the measured task, e_f_dot = (e - e_f) / tau, and the
  same for each entry of J_v (an outlier image gives an outlier pose, hence L_hat and M, too),
  discretised exactly for a piecewise-constant input (e_f += (1 - exp(-dt / tau)) (e - e_f), dt
  the time since the previous step) and started at the first e (no transient from zero). Why: the
  TBG gain (22) grows to ~2 / (t_f - t) near t_f (about 1.3 1/s for t_f - t0 = 39 s,
  delta = 0.001), so the frame-to-frame measurement noise of a new image (12 Hz; eye-to-hand the
  pattern is ~30 px wide) reached /cmd_vel as steps of up to the 0.1 m/s saturation, hiding the
  switching-vs-smooth difference of Fig. 9. The filter spreads each new measurement over the
  control ticks. It is a lag of tau inside the loop: with the largest TBG gain lambda_max the
  loop lambda / (s (1 + tau s)) keeps a phase margin of 90 deg - atan(lambda_max tau) (69 deg
  for tau = 0.3 s). :class:`humanoid_vs_ros.core.filters.LowPass` implements the filter.
* Obstacle filter (``obstacle_filter_time_constant``, 0 = off): the same low-pass applied to the
  obstacle position x_o (2,) of (33) in the robot frame, reset when the obstacle is lost. Why:
  the position comes with each image and the torso carrying the eye-to-hand pattern sways
  +/-0.04 m with the gait, so with h_t near 1 every new image moved nu'_o of (39) by a step
  (0.02-0.03 m/s measured in §5.2.1, smooth) and the sway alone made the switching law cross
  e_o = 0 at every step. It does not smooth the switching law: at the crossing e_o = 0 the
  jump of (24) -> (38) is the visual velocity's component along J_o, which stays. The lag is
  tau times the robot speed (0.03 m at 0.1 m/s, tau = 0.3 s), against d_s = 0.5 m.
* Smooth, activation margin (beyond the paper, ``activation_margin``, default 0 = the paper):
  the ramp starts when the robot is within d_s + margin (x_o <= d_s + margin) instead of d_s.
  Outside the circle, at h_t = 1, the approach is limited to e_o_dot >= -lambda_o e_o, so the
  robot reaches the circle only asymptotically. Started at d_s, the 9 s ramp lets the robot walk
  about int (1 - h_t) |J_o nu_visual| dt into the circle (0.15 m in §5.2.2); a margin at least
  that large keeps it outside (:func:`approach_during_ramp`).
* Clearance (beyond the paper, ``clearance_margin``, default 0 = the paper): the obstacle task
  (32) is built with d_s + clearance_margin, so the robot is regulated to that distance; d_s stays
  the security distance a run is judged by. A walking robot's base sways by a few centimetres
  about its mean path at the step frequency (about 5 cm when stepping sideways in §5.2.2), which a
  task regulated to exactly d_s crosses; the clearance absorbs that sway and the WPG's lag.
* Slide (beyond the paper, ``slide_gain``, default 0 = the paper's one-row task): with the goal
  behind the obstacle, (38) leaves the visual law only its small tangential component and the
  robot stalls on the circle. With ``slide_gain`` > 0 both modes use the two-row obstacle task
  of :func:`humanoid_vs_ros.core.hierarchy.slide_law` (radial row of (32)-(36) plus the circle's
  tangent at v_t = t_o . v + slide_gain * (blocked approach speed)) in place of (38) / (39). The
  side (:func:`humanoid_vs_ros.core.hierarchy.slide_side`: away from the obstacle's side of the
  forward axis) is chosen when the visual law starts approaching the obstacle and kept while it
  approaches (afterwards v_t t_o does not depend on the side).
"""

from dataclasses import dataclass, field, replace
from enum import Enum
from typing import Optional

from humanoid_vs_ros.core import hierarchy
from humanoid_vs_ros.core import tbg as tbg_mod
from humanoid_vs_ros.core.control_laws import Configuration
from humanoid_vs_ros.core.filters import LowPass
from humanoid_vs_ros.core.spatial import as_matrix
from humanoid_vs_ros.errors import InvalidParameterError
import numpy as np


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
    """Arbiter parameters (SI units). See module docstring for the behaviour."""

    configuration: Configuration = Configuration.EYE_IN_HAND
    visual_law: VisualLaw = VisualLaw.TBG
    tbg: tbg_mod.TBGParams = field(default_factory=tbg_mod.TBGParams)
    lambda_exponential: float = 0.15  # 1/s
    obstacle_mode: ObstacleMode = ObstacleMode.SMOOTH
    security_distance: float = 0.5    # d_s (m)
    lambda_o: float = 0.7             # 1/s
    transition_duration: float = 9.0  # t_t,f - t_t,0 (s)
    task_filter_time_constant: float = 0.0  # tau of the task-error low-pass (s), 0 = off
    obstacle_filter_time_constant: float = 0.0  # tau of the obstacle-position low-pass (s)
    activation_margin: float = 0.0    # smooth ramp starts at x_o <= d_s + margin (m)
    slide_gain: float = 0.0           # tangential speed / approach speed of the slide task (-)
    clearance_margin: float = 0.0     # the obstacle task regulates x_o to d_s + margin (m)
    approach_limit: bool = False      # smooth: barrier_error outside the circle, not min(e_o, 0)

    def __post_init__(self):
        """Validate ranges; the enums accept their string values."""
        object.__setattr__(self, 'configuration', Configuration(self.configuration))
        object.__setattr__(self, 'visual_law', VisualLaw(self.visual_law))
        object.__setattr__(self, 'obstacle_mode', ObstacleMode(self.obstacle_mode))
        for name in ('lambda_exponential', 'security_distance', 'lambda_o', 'transition_duration'):
            val = getattr(self, name)
            if not (np.isfinite(val) and val > 0):
                raise InvalidParameterError(f'{name} must be finite and > 0, got {val}')
        for name in ('task_filter_time_constant', 'obstacle_filter_time_constant'):
            LowPass(getattr(self, name), name)  # validates the range [0, 60] s
        for name in ('activation_margin', 'slide_gain', 'clearance_margin'):
            val = getattr(self, name)
            if not (np.isfinite(val) and val >= 0):
                raise InvalidParameterError(f'{name} must be finite and >= 0, got {val}')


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
        return ArbiterOutput(nu_m=nu, cmd=nu[[0, 1, 5]].copy(), lambda_v=lam, h_t=h_t, law=law,
                             obstacle=task)
