"""
The TBG-hierarchy arbiter: which law drives the robot at each control tick (§3-§4).

Laws: the TBG law (24) or the exponential baseline (7)/(14) for the visual task alone; with an
obstacle, either the paper's switching between (24) and (38) ("switching"), or the smooth
transition (39)-(40) ("smooth"), or no obstacle handling ("none"). Everything is expressed for the
robot twist nu_m (see :mod:`humanoid_vs_ros.hierarchy`), and the walking-generator input follows
from eq. (4).

Decisions where the paper is silent:
* Switching: (38) while e_o <= 0, (24) otherwise, exactly as §4 states.
* Smooth: h_t ramps from its current value to 1 over ``transition_duration`` with the TBG shape
  (23) from the instant the robot is inside the circle (e_o <= 0) while the visual law alone would
  bring it closer (J_o nu_visual < 0). The obstacle error is used one-sided, min(e_o, 0), so the
  avoidance task never pulls the robot toward the obstacle. As soon as either condition fails
  (outside the circle, or the visual law itself now leads away), h_t ramps back to 0 over the same
  duration, where (39)
  equals the visual law again: no jump either way, and no robot parked on the circle, which a
  two-sided e_o would do. If the obstacle is lost while h_t > 0 the last known obstacle task is
  used for the ramp down.
* Smooth, activation margin (beyond the paper, ``activation_margin``, default 0 = the paper):
  the ramp starts when the robot is within d_s + margin (x_o <= d_s + margin) instead of d_s.
  Outside the circle the one-sided error is 0, so (40) reads e'_o_dot = (1 - h_t) J_o nu_visual:
  the approach speed fades with 1 - h_t and the robot stops approaching once h_t = 1. Started at
  d_s, the 9 s ramp lets the robot walk about int (1 - h_t) |J_o nu_visual| dt into the circle
  (0.15 m in §5.2.2); a margin at least that large keeps it outside
  (:func:`approach_during_ramp`).
"""

from dataclasses import dataclass, field, replace
from enum import Enum
from typing import Optional

from humanoid_vs_ros import hierarchy
from humanoid_vs_ros import tbg as tbg_mod
from humanoid_vs_ros.control_laws import Configuration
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
    activation_margin: float = 0.0    # smooth ramp starts at x_o <= d_s + margin (m)

    def __post_init__(self):
        """Validate ranges; the enums accept their string values."""
        object.__setattr__(self, 'configuration', Configuration(self.configuration))
        object.__setattr__(self, 'visual_law', VisualLaw(self.visual_law))
        object.__setattr__(self, 'obstacle_mode', ObstacleMode(self.obstacle_mode))
        for name in ('lambda_exponential', 'security_distance', 'lambda_o', 'transition_duration'):
            val = getattr(self, name)
            if not (np.isfinite(val) and val > 0):
                raise InvalidParameterError(f'{name} must be finite and > 0, got {val}')
        if not (np.isfinite(self.activation_margin) and self.activation_margin >= 0):
            raise InvalidParameterError(
                f'activation_margin must be finite and >= 0 m, got {self.activation_margin}')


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

    def step(self, t: float, e, J_v, p_obstacle=None) -> ArbiterOutput:
        """
        Return the command at time t for task error e (6,), J_v (6, 6), obstacle (2,) or None.

        Raises InvalidInputError for NaN/inf inputs (callers stop the robot).
        """
        p = self.params
        cfg = p.configuration
        lam = self.lambda_v(t)
        nu_vis = hierarchy.visual_law(e, J_v, lam, cfg)
        task = None
        if p.obstacle_mode is not ObstacleMode.NONE and p_obstacle is not None:
            task = hierarchy.obstacle_task(p_obstacle, p.security_distance)
        nu, law, h_t = nu_vis, 'visual', 0.0
        if p.obstacle_mode is ObstacleMode.SWITCHING and task is not None and task.e_o <= 0:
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
                one_sided = replace(used, e_o=min(used.e_o, 0.0))
                nu = hierarchy.smooth_transition_law(e, J_v, one_sided, p.lambda_o, lam, h_t, cfg)
                law = 'smooth'
        return ArbiterOutput(nu_m=nu, cmd=nu[[0, 1, 5]].copy(), lambda_v=lam, h_t=h_t, law=law,
                             obstacle=task)
