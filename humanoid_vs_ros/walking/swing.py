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
        q, dq, ddq = [], [], []
        for c0, c1, c2, c3, c4, c5 in self.coef.T.tolist():   # Horner, per component
            q.append(c0 + tau * (c1 + tau * (c2 + tau * (c3 + tau * (c4 + tau * c5)))))
            dq.append(c1 + tau * (2.0 * c2 + tau * (3.0 * c3 + tau * (4.0 * c4 + tau * 5.0 * c5))))
            ddq.append(2.0 * c2 + tau * (6.0 * c3 + tau * (12.0 * c4 + tau * 20.0 * c5)))
        return np.array(q), np.array(dq), np.array(ddq)


def quintic_to_rest(t0: float, duration: float, q0, v0, a0, q1) -> Quintic:
    """
    Quintic from state ``(q0, v0, a0)`` at ``t0`` to ``q1`` at rest after ``duration`` s.

    ``c3..c5`` solve ``q(T) = q1, q'(T) = 0, q''(T) = 0``, in closed form: with the remaining
    ``d = q1 - q0 - v0 T - a0 T^2 / 2``, ``e = -(v0 + a0 T)``, ``f = -a0``,
    ``c3 = (10 d - 4 e T + f T^2 / 2) / T^3``, ``c4 = (-15 d + 7 e T - f T^2) / T^4``,
    ``c5 = (6 d - 3 e T + f T^2 / 2) / T^5``.
    """
    q0, v0, a0, q1 = (np.atleast_1d(np.asarray(v, dtype=float)) for v in (q0, v0, a0, q1))
    T = float(duration)
    if T <= 0.0:
        coef = np.zeros((6, q0.size))
        coef[0] = q1
        return Quintic(t0, 0.0, coef)
    T2 = T * T
    rows = []
    for p0, p1, p2, p3 in zip(q0.tolist(), v0.tolist(), a0.tolist(), q1.tolist()):
        d = p3 - (p0 + p1 * T + p2 * T2 / 2.0)
        e = -(p1 + p2 * T)
        f = -p2
        rows.append((p0, p1, p2 / 2.0, (10.0 * d - 4.0 * e * T + f * T2 / 2.0) / (T2 * T),
                     (-15.0 * d + 7.0 * e * T - f * T2) / (T2 * T2),
                     (6.0 * d - 3.0 * e * T + f * T2 / 2.0) / (T2 * T2 * T)))
    return Quintic(t0, T, np.array(rows).T.copy())


def lift_height(phase: float, height: float) -> float:
    """Swing-foot height ``64 h s^3 (1-s)^3`` at swing phase ``s`` (clamped to [0, 1]), m."""
    s = min(max(phase, 0.0), 1.0)
    return 64.0 * height * s ** 3 * (1.0 - s) ** 3
