"""
Discrete ZMP-CoM (cart-table) model of eq. (1) and its horizon prediction matrices.

Per horizontal axis the state is ``[c, c_dot, c_ddot]`` (m, m/s, m/s^2) and the input the CoM jerk
(m/s^3), held constant over a sampling period. The paper prints ``A[2, 2] = T``; that is an
extraction typo (the model is a triple integrator of the jerk), so ``A[2, 2] = 1`` here, as in
Kajita et al. (2003) and Herdt et al. (2010).
"""

from dataclasses import dataclass

import numpy as np


def transition(dt: float) -> tuple:
    """Return ``(A (3,3), B (3,))`` of eq. (1) for a jerk held constant over ``dt`` seconds."""
    A = np.array([[1.0, dt, dt * dt / 2.0], [0.0, 1.0, dt], [0.0, 0.0, 1.0]])
    B = np.array([dt ** 3 / 6.0, dt * dt / 2.0, dt])
    return A, B


def zmp_row(com_height: float, gravity: float) -> np.ndarray:
    """Return the output row ``c = [1, 0, -h/g]`` of eq. (1), shape (3,)."""
    return np.array([1.0, 0.0, -com_height / gravity])


def zmp(state: np.ndarray, com_height: float, gravity: float) -> np.ndarray:
    """ZMP ``p = c x`` (eq. (1)) of states ``state`` shaped (..., 3) -> shape (...)."""
    return np.asarray(state) @ zmp_row(com_height, gravity)


@dataclass(frozen=True)
class Prediction:
    """
    Horizon matrices: ``X_{k+1..k+N} = Ps x_k + Pu U`` for position, velocity, accel. and ZMP.

    ``*s`` matrices have shape (N, 3), ``*u`` matrices shape (N, N) (lower triangular).
    """

    pos_s: np.ndarray
    pos_u: np.ndarray
    vel_s: np.ndarray
    vel_u: np.ndarray
    acc_s: np.ndarray
    acc_u: np.ndarray
    zmp_s: np.ndarray
    zmp_u: np.ndarray


def prediction_matrices(period: float, horizon: int, com_height: float,
                        gravity: float) -> Prediction:
    """Build the N-step prediction of eq. (1) by stacking ``A^i`` and ``A^(i-1-j) B``."""
    A, B = transition(period)
    rows_s = np.zeros((horizon, 3, 3))
    rows_u = np.zeros((horizon, 3, horizon))
    power = np.eye(3)
    powers = []
    for i in range(horizon):
        powers.append(power)
        power = A @ power
        rows_s[i] = power
    for i in range(horizon):
        for j in range(i + 1):
            rows_u[i, :, j] = powers[i - j] @ B
    c = zmp_row(com_height, gravity)
    return Prediction(
        pos_s=rows_s[:, 0, :], pos_u=rows_u[:, 0, :],
        vel_s=rows_s[:, 1, :], vel_u=rows_u[:, 1, :],
        acc_s=rows_s[:, 2, :], acc_u=rows_u[:, 2, :],
        zmp_s=np.einsum('k,ikl->il', c, rows_s), zmp_u=np.einsum('k,ikj->ij', c, rows_u))
