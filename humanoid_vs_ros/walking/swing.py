"""
Smooth swing-foot trajectories sampled at the control rate.

Horizontal position and yaw follow a quintic from the current (position, velocity, acceleration)
to the landing target with zero velocity and acceleration, re-planned whenever the target moves
(C2-continuous across re-plans). Height follows ``z(s) = 64 h s^3 (1 - s)^3`` of the swing phase
``s`` in [0, 1]: peak ``h`` at mid-swing, zero height, velocity and acceleration at lift-off and
touchdown.
"""

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Quintic:
    """Quintic ``q(t) = sum_i coef[i] (t - t0)^i`` per component; coef shape (6, D)."""

    t0: float
    duration: float
    coef: np.ndarray

    def evaluate(self, t: float) -> tuple:
        """Return ``(q, q_dot, q_ddot)`` at ``t`` (clamped to the segment), each shape (D,)."""
        tau = min(max(t - self.t0, 0.0), self.duration)
        c = self.coef
        powers = tau ** np.arange(6)
        q = powers @ c
        dq = (np.arange(1, 6) * powers[:5]) @ c[1:]
        ddq = (np.array([2.0, 6.0, 12.0, 20.0]) * powers[:4]) @ c[2:]
        return q, dq, ddq


def quintic_to_rest(t0: float, duration: float, q0, v0, a0, q1) -> Quintic:
    """Quintic from state ``(q0, v0, a0)`` at ``t0`` to ``q1`` at rest after ``duration`` s."""
    q0, v0, a0, q1 = (np.atleast_1d(np.asarray(v, dtype=float)) for v in (q0, v0, a0, q1))
    T = float(duration)
    coef = np.zeros((6, q0.size))
    coef[0], coef[1], coef[2] = q0, v0, a0 / 2.0
    if T <= 0.0:
        coef[:] = 0.0
        coef[0] = q1
        return Quintic(t0, 0.0, coef)
    # Solve for c3..c5 from q(T) = q1, q'(T) = 0, q''(T) = 0.
    M = np.array([[T ** 3, T ** 4, T ** 5],
                  [3 * T ** 2, 4 * T ** 3, 5 * T ** 4],
                  [6 * T, 12 * T ** 2, 20 * T ** 3]])
    rhs = np.vstack([q1 - (q0 + v0 * T + a0 * T * T / 2.0), -(v0 + a0 * T), -a0])
    coef[3:] = np.linalg.solve(M, rhs)
    return Quintic(t0, T, coef)


def lift_height(phase: float, height: float) -> float:
    """Swing-foot height ``64 h s^3 (1-s)^3`` at swing phase ``s`` (clamped to [0, 1]), m."""
    s = min(max(phase, 0.0), 1.0)
    return 64.0 * height * s ** 3 * (1.0 - s) ** 3
