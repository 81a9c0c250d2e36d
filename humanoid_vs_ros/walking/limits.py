"""
The walking generator's velocity limits: which references (v_x, v_y, w_z) it walks unchanged.

One model of the walker, used by the walking generator to saturate its reference
(:meth:`WalkingLimits.saturate`) and by the arbiter to plan with the same limits
(:meth:`WalkingLimits.max_scale`, given to
:class:`~humanoid_vs_ros.core.control_laws.CommandLimits`).

Decisions (Herdt et al. 2010 leave them open):
  * ``w_z`` is bounded by ``capability_factor * step_turn_max / step_period``.
  * In steady walking under a constant twist (trunk displacement ``d`` over one step period, feet
    at ``+-foot_spacing/2`` of the trunk), the forward step of either foot,
    ``d_x -+ sin(w_z T_s) spacing/2``, stays within ``capability_factor`` times the forward range,
    and ``|d_y|`` within ``capability_factor (lat_max - lat_min) / 2``: lateral walking
    alternates a wide and a narrow step (two steps move the trunk by ``s_wide - s_narrow``).
  * The saturation of the walking generator keeps ``w_z`` (clipped) and scales ``(v_x, v_y)`` by
    one factor; the arbiter scales the whole command by one factor (its direction, hence the visual
    task's decoupling, is kept). Both stop at the same boundary.
"""

from dataclasses import dataclass
import math

import numpy as np


def _twist_displacement(vx: float, vy: float, wz: float, duration: float) -> tuple:
    """Displacement over ``duration`` of a frame moving with the body twist, in its start frame."""
    phi = wz * duration
    if abs(phi) < 1e-9:
        return vx * duration, vy * duration
    s, c = math.sin(phi), math.cos(phi)
    return (s * vx + (c - 1.0) * vy) / wz, ((1.0 - c) * vx + s * vy) / wz


@dataclass(frozen=True)
class WalkingLimits:
    """
    The step limits that bound the reference, in SI units (see the module docstring).

    Fields: ``step_forward`` (min, max) forward step in the previous foot's frame (m),
    ``step_lateral`` (min, max) lateral foot spacing (m), ``step_turn_max`` (rad), ``step_period``
    single + double support (s), ``foot_spacing`` standing spacing (m), ``capability_factor``
    the fraction of the limits the reference may use (-).
    """

    step_forward: tuple
    step_lateral: tuple
    step_turn_max: float
    step_period: float
    foot_spacing: float
    capability_factor: float

    @classmethod
    def from_params(cls, params) -> 'WalkingLimits':
        """Return the limits of a :class:`~humanoid_vs_ros.walking.params.WPGParams`."""
        return cls((params.step_forward_min, params.step_forward_max),
                   (params.step_lateral_min, params.step_lateral_max), params.step_turn_max,
                   params.step_period, params.foot_spacing, params.capability_factor)

    @property
    def max_turn_rate(self) -> float:
        """Largest |w_z| (rad/s)."""
        return self.capability_factor * self.step_turn_max / self.step_period

    def _scale(self, vx: float, vy: float, wz: float) -> float:
        """Return the factor (<= 1) on (v_x, v_y) that fits the steps of a twist with |w_z| ok."""
        k = self.capability_factor
        ts = self.step_period
        rot_x = abs(math.sin(wz * ts)) * self.foot_spacing / 2.0
        fwd_lo, fwd_hi = k * self.step_forward[0], k * self.step_forward[1]
        lat_budget = k * (self.step_lateral[1] - self.step_lateral[0]) / 2.0
        dx, dy = _twist_displacement(vx, vy, wz, ts)
        scale = 1.0
        if dx > 1e-12:
            scale = min(scale, max(0.0, (fwd_hi - rot_x) / dx))
        elif dx < -1e-12:
            scale = min(scale, max(0.0, (fwd_lo + rot_x) / dx))
        if abs(dy) > 1e-12:
            scale = min(scale, lat_budget / abs(dy))
        return scale

    def saturate(self, v_ref_base) -> tuple:
        """
        Return ``(v_sat (3,), changed)``: the reference (v_x, v_y, w_z) the generator walks.

        ``w_z`` is clipped to :attr:`max_turn_rate`, then ``(v_x, v_y)`` is scaled by one factor
        so that the steady steps fit the limits (module docstring).
        """
        vx, vy, wz = (float(v) for v in v_ref_base)
        w_max = self.max_turn_rate
        wz_s = max(-w_max, min(w_max, wz))
        scale = self._scale(vx, vy, wz_s)
        v_sat = (vx * scale, vy * scale, wz_s)
        changed = max(abs(v_sat[0] - vx), abs(v_sat[1] - vy), abs(wz_s - wz)) > 1e-12
        return np.array(v_sat), changed

    def feasible(self, v_ref_base) -> bool:
        """Tell whether the walking generator walks ``(v_x, v_y, w_z)`` unchanged."""
        vx, vy, wz = (float(v) for v in v_ref_base)
        return abs(wz) <= self.max_turn_rate and self._scale(vx, vy, wz) >= 1.0

    def max_scale(self, v_ref_base) -> float:
        """
        Return the largest k >= 0 such that k (v_x, v_y, w_z) is walked unchanged (inf for 0).

        Bisection on k in [0, k_hi] (k_hi from the linear bounds), 32 halvings (2e-10 of k_hi):
        the feasible scales of a direction form an interval [0, k_max] for the turn rates of
        the limits (|w_z T_s| <= capability_factor step_turn_max < pi / 2, checked by
        ``test/walking/test_walking_limits.py`` against :meth:`saturate`).
        """
        vx, vy, wz = (float(v) for v in v_ref_base)
        if vx == 0.0 and vy == 0.0 and wz == 0.0:
            return math.inf
        k = self.capability_factor
        ts = self.step_period
        reach = max(k * self.step_forward[1], -k * self.step_forward[0],
                    k * (self.step_lateral[1] - self.step_lateral[0]) / 2.0) / ts
        bounds = [self.max_turn_rate / abs(wz)] if wz != 0.0 else []
        lin = math.hypot(vx, vy)
        if lin > 0.0:
            # the trunk moves at least |v| T_s sinc(w T_s / 2) >= |v| T_s / 2 per step
            bounds.append(2.0 * reach / lin + 1e-9)
        hi = min(bounds)
        if self.feasible((hi * vx, hi * vy, hi * wz)):
            return hi
        lo = 0.0
        for _ in range(32):
            mid = 0.5 * (lo + hi)
            if self.feasible((mid * vx, mid * vy, mid * wz)):
                lo = mid
            else:
                hi = mid
        return lo
