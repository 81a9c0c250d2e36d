"""
Time-base generator (TBG): the terminal attractor that fixes the convergence time (§3).

``h(t)`` is eq. (23), ``h_dot(t)`` its derivative and ``gain(t)`` the TBG gain lambda(t) of eq.
(22). With lambda(t) in the law (24) the decoupled error obeys e_dot = -lambda(t) e (25), whose
solution is the closed form (31), :func:`closed_form_error`: e(t_f) = e(t0) exp(-lambda0 (tf - t0))
delta/(1+delta) whatever e(t0).

Outside [t0, tf] (the paper defines h only inside it) we decide:
  * t < t0: h = h0 (0), h_dot = 0, lambda = lambda0 (the task is held by the small floor gain; a
    controller normally starts the TBG at activation, t0 = activation time);
  * t > tf: h = 1, h_dot = 0, lambda = lambda0 (the paper's "0/delta" case, §3).
h and h_dot are continuous at t0 and tf (h_dot(t0) = h_dot(tf) = 0), so lambda is continuous too.

Re-anchoring (beyond the paper; :class:`humanoid_vs_ros.core.supervisor.ServoArbiter` after a lost
target): ``h0`` > 0 runs the shape (23) from h(t0) = h0 to h(tf) = 1, h = h0 + (1 - h0) h_23.
Whatever the profile h, the gain (22) gives e_dot = -lambda e (25) the solution e(t) = e(t0)
exp(-lambda0 (t - t0)) (1 + delta - h(t)) / (1 + delta - h(t0)), which is (31) at h0 = 0
(:func:`closed_form_error`): e(tf) = e(t0) exp(-lambda0 (tf - t0)) delta / (1 + delta - h0).
With h0 = 0 every value is the paper's, bit for bit.
"""

from dataclasses import dataclass
import math

from humanoid_vs_ros.errors import InvalidParameterError
import numpy as np


@dataclass(frozen=True)
class TBGParams:
    """
    Parameters of the TBG gain, eq. (22)-(23).

    Fields:
        t0: start of the transition (s).
        tf: convergence time (s), tf > t0.
        delta: 0 < delta < 0.1 (dimensionless); the residual error fraction at tf is
        delta/(1+delta).
        lambda0: floor gain lambda0 > 0 (1/s).
        h0: h(t0) in [0, 1) (dimensionless); 0 = the paper's (23), > 0 = re-anchored (module doc).
    """

    t0: float = 0.0
    tf: float = 39.0
    delta: float = 0.001
    lambda0: float = 0.01
    h0: float = 0.0

    def __post_init__(self):
        """Validate the ranges required by §3."""
        for name in ('t0', 'tf', 'delta', 'lambda0', 'h0'):
            if not math.isfinite(getattr(self, name)):
                raise InvalidParameterError(f'{name} must be finite, got {getattr(self, name)!r}')
        if not self.tf > self.t0:
            raise InvalidParameterError(f'tf must be > t0 (t0={self.t0} s), got tf={self.tf} s')
        if not 0.0 < self.delta < 0.1:
            raise InvalidParameterError(f'delta must be in (0, 0.1), got {self.delta}')
        if not self.lambda0 > 0.0:
            raise InvalidParameterError(f'lambda0 must be > 0 (1/s), got {self.lambda0}')
        if not 0.0 <= self.h0 < 1.0:
            raise InvalidParameterError(f'h0 must be in [0, 1), got {self.h0}')


def _phase(t, p: TBGParams):
    return np.clip((np.asarray(t, dtype=float) - p.t0) / (p.tf - p.t0), 0.0, 1.0)


def h(t, p: TBGParams):
    """Return the TBG profile of eq. (23), scalar or array like ``t``; h0 before t0, 1 after tf."""
    return p.h0 + (1.0 - p.h0) * 0.5 * (1.0 - np.cos(np.pi * _phase(t, p)))


def h_dot(t, p: TBGParams):
    """Return dh/dt (1/s); zero outside (t0, tf)."""
    t = np.asarray(t, dtype=float)
    inside = (t > p.t0) & (t < p.tf)
    val = (1.0 - p.h0) * 0.5 * np.pi / (p.tf - p.t0) * np.sin(np.pi * _phase(t, p))
    return np.where(inside, val, 0.0)


def gain(t, p: TBGParams):
    """Return the TBG gain lambda(t) = lambda0 + h_dot / (1 - h + delta) of eq. (22) (1/s)."""
    return p.lambda0 + h_dot(t, p) / (1.0 - h(t, p) + p.delta)


def closed_form_error(t, e0, p: TBGParams):
    """
    Return e(t) of eq. (31) for e_dot = -lambda(t) e started at e(t0) = e0 (any shape).

    Valid for t >= t0: e(t) = e0 exp(-lambda0 (t - t0)) (1 + delta - h(t)) / (1 + delta - h0),
    i.e. e0 exp(-lambda0 (t - t0)) (1 - h(t) / (1 + delta)) of (31) for h0 = 0.
    """
    t = np.asarray(t, dtype=float)
    factor = (np.exp(-p.lambda0 * (t - p.t0)) * (1.0 + p.delta - h(t, p))
              / (1.0 + p.delta - p.h0))
    return np.multiply.outer(factor, np.asarray(e0, dtype=float)) if np.ndim(e0) else factor * e0
