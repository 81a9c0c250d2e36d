"""
Obstacle avoidance as the higher-priority task: eqs. (32)-(40) of §4.

Frame of both tasks (the paper says "a common reference frame ... e.g. F*" and takes
J_o = (g_o 0_1x4), which is only right when the first two components of the twist are the
ground-plane translation). We express both tasks in the robot frame m (x forward, y left, z up,
origin on the ground between the feet, as in eq. (4)): the decision variable is the robot twist
nu_m = [v_x, v_y, v_z, w_x, w_y, w_z], whose first two components ARE the ground-plane translation,
so (36) holds exactly. The visual task enters with J_v = L_hat M, where M maps nu_m to the twist
the visual task is written in (the inverse of eq. (3) eye-in-hand, of (19) and the pattern mount
eye-to-hand); see :func:`visual_jacobian`.

The robot is the origin of m, so x_r = 0 and the obstacle position x_o (2,) of (33) is measured in
m. A rotation of m leaves the robot-obstacle distance unchanged, which is why J_o has zeros for w.
"""

from dataclasses import dataclass

from humanoid_vs_ros.core.control_laws import check_conditioning, Configuration
from humanoid_vs_ros.core.spatial import as_matrix
from humanoid_vs_ros.errors import (DegenerateGeometryError, InvalidInputError,
                                    InvalidParameterError)
import numpy as np

_RCOND = 1e-10


@dataclass(frozen=True)
class ObstacleTask:
    """
    The obstacle task of eqs. (32)-(37).

    Fields:
        distance: x_o = ||x_r - x_o|| (33) (m).
        e_o: x_o - d_s (32) (m); the task is active when e_o <= 0.
        g_o: gradient (x_r - x_o)^T / x_o (34), shape (2,).
        J_o: Jacobian (g_o 0_1x4) (36), shape (1, 6).
        Q_o: null-space projector I - J_o^T J_o (37), shape (6, 6).
    """

    distance: float
    e_o: float
    g_o: np.ndarray
    J_o: np.ndarray
    Q_o: np.ndarray


def obstacle_task(p_obstacle, d_s: float, p_robot=(0.0, 0.0)) -> ObstacleTask:
    """
    Build the obstacle task from the obstacle position ``p_obstacle`` (2,), robot frame (m).

    ``d_s`` is the security distance (m). Raises DegenerateGeometryError if robot and obstacle
    coincide (the gradient (34) is undefined there).
    """
    if not (np.isfinite(d_s) and d_s > 0):
        raise InvalidParameterError(f'd_s must be > 0 m, got {d_s}')
    x_o = as_matrix(p_obstacle, (2,), 'p_obstacle')
    x_r = as_matrix(p_robot, (2,), 'p_robot')
    diff = x_r - x_o
    dist = float(np.linalg.norm(diff))
    if dist < 1e-9:
        raise DegenerateGeometryError('robot and obstacle positions coincide: no gradient (34)')
    g_o = diff / dist
    J_o = np.zeros((1, 6))
    J_o[0, :2] = g_o
    return ObstacleTask(distance=dist, e_o=dist - d_s, g_o=g_o, J_o=J_o,
                        Q_o=np.eye(6) - J_o.T @ J_o)


def visual_jacobian(L_hat, M) -> np.ndarray:
    """
    Return J_v = L_hat M (6, 6): the visual task's Jacobian w.r.t. the robot twist nu_m.

    ``M`` (6, 6) maps nu_m to the twist in which the task's kinematics are written (see module
    doc).
    """
    return as_matrix(L_hat, (6, 6), 'L_hat') @ as_matrix(M, (6, 6), 'M')


def _check(e, J_v, lambda_o, lambda_v):
    """Validate the inputs of a law; J_v must pass :func:`control_laws.check_conditioning`."""
    e = as_matrix(e, (6,), 'e')
    J_v = check_conditioning(J_v, 'J_v = L_hat M')
    if not lambda_o > 0:
        raise InvalidParameterError(f'lambda_o must be > 0 (1/s), got {lambda_o}')
    if not (np.isfinite(lambda_v) and lambda_v > 0):
        raise InvalidInputError(f'lambda_v must be finite and > 0 (1/s), got {lambda_v}')
    return e, J_v


def visual_law(e, J_v, lambda_v: float, config: Configuration) -> np.ndarray:
    """
    Return nu_m = J_v^-1 (-/+ lambda_v e) (6,): eq. (24) (or (7)/(14)) written for nu_m.

    Every law here refuses (DegenerateGeometryError) a J_v below the conditioning rule of
    :func:`~humanoid_vs_ros.core.control_laws.check_conditioning`.
    """
    e, J_v = _check(e, J_v, 1.0, lambda_v)
    return np.linalg.lstsq(J_v, Configuration(config).sign * lambda_v * e, rcond=None)[0]


def hierarchical_law(e, J_v, task: ObstacleTask, lambda_o: float, lambda_v: float,
                     config: Configuration) -> np.ndarray:
    """
    Return nu = nu_o + nu_v|o (6,) of eq. (38).

    nu_o = -lambda_o J_o^+ e_o; nu_v|o = (J_v Q_o)^+ (-/+ lambda_v e - J_v nu_o). Because the range
    of (J_v Q_o)^+ lies in the null space of J_o, J_o nu = -lambda_o e_o exactly.
    """
    e, J_v = _check(e, J_v, lambda_o, lambda_v)
    J_o_pinv = task.J_o.T  # (J_o J_o^T)^-1 = 1 since ||g_o|| = 1, eq. (49)
    nu_o = -lambda_o * J_o_pinv[:, 0] * task.e_o
    rhs = Configuration(config).sign * lambda_v * e - J_v @ nu_o
    return nu_o + np.linalg.pinv(J_v @ task.Q_o, rcond=_RCOND) @ rhs


def smooth_transition_law(e, J_v, task: ObstacleTask, lambda_o: float, lambda_v: float,
                          h_t: float, config: Configuration) -> np.ndarray:
    """
    Return nu' = nu'_o + nu'_v|o (6,) of eq. (39) with the intermediate value (40).

    e'_o_dot = -lambda_o h_t e_o -/+ (1 - h_t) J_o J_v^+ lambda_v e. At h_t = 0 this is the visual
    law alone (continuity at activation); at h_t = 1 it is eq. (38).
    """
    e, J_v = _check(e, J_v, lambda_o, lambda_v)
    if not (np.isfinite(h_t) and 0.0 <= h_t <= 1.0):
        raise InvalidInputError(f'h_t must be in [0, 1], got {h_t}')
    sign = Configuration(config).sign
    J_v_pinv = np.linalg.pinv(J_v, rcond=_RCOND)
    e_o_dot = (-lambda_o * h_t * task.e_o
               + sign * (1.0 - h_t) * lambda_v * float((task.J_o @ J_v_pinv @ e)[0]))
    nu_o = task.J_o.T[:, 0] * e_o_dot
    rhs = sign * lambda_v * e - J_v @ nu_o
    return nu_o + np.linalg.pinv(J_v @ task.Q_o, rcond=_RCOND) @ rhs


def transition_matrix_m(task: ObstacleTask, L_s, L_hat, lambda_o: float, lambda_v: float,
                        h_t: float, config: Configuration) -> np.ndarray:
    """
    Return M (7, 7) of eq. (52) with V_dot = -e'^T M e', for checking the proof of Theorem 1.

    M = [[lambda_o h_t, +/- lambda_v (1 - h_t) J_o L_hat^+], [0, lambda_v L_s L_hat^-1]], upper
    sign eye-in-hand, as printed. Its first row (M_a, M_b of (51)) is exact for every h_t and the
    whole matrix is exact at h_t = 0. For h_t > 0 identity (48) does not hold (rank 5 against rank
    6): with L_hat = L_s = I the true closed loop has M_c = +/- lambda_o h_t J_o^T and
    M_d = lambda_v (I - h_t J_o^T J_o) (the visual error along J_o yields to the obstacle task).
    ``test_hierarchy.py`` checks both statements against the law itself.
    """
    L_s = as_matrix(L_s, (6, 6), 'L_s')
    L_hat = as_matrix(L_hat, (6, 6), 'L_hat')
    sign = -Configuration(config).sign  # "+/-": upper sign (+) eye-in-hand
    M = np.zeros((7, 7))
    M[0, 0] = lambda_o * h_t
    M[0, 1:] = sign * lambda_v * (1.0 - h_t) * (task.J_o @ np.linalg.pinv(L_hat))[0]
    M[1:, 1:] = lambda_v * L_s @ np.linalg.inv(L_hat)
    return M


def slide_tangent(task: ObstacleTask, side: float) -> np.ndarray:
    """
    Return the unit tangent t_o (2,) of the security circle: g_o of (34) turned by +/-90 deg.

    ``side`` = +1 turns g_o counter-clockwise ((g_x, g_y) -> (-g_y, g_x)), -1 clockwise. Beyond
    the paper (see :func:`slide_law`).
    """
    if side not in (1.0, -1.0):
        raise InvalidInputError(f'side must be +1 or -1, got {side}')
    return side * np.array([-task.g_o[1], task.g_o[0]])


def slide_side(task: ObstacleTask) -> float:
    """
    Return the side (+1 / -1 of :func:`slide_tangent`) to slide around the obstacle.

    Decided here: pass the obstacle on the side of the robot's forward axis x_m opposite to it
    (obstacle ahead-left, x_o_y >= 0: slide right), i.e. t_o's lateral component has the sign of
    -x_o_y; ties go right. The robot walks roughly toward its goal, so this is the shorter way
    round. The visual law's own tangential component is not used: with the goal behind the
    obstacle it is of the order of the tracking noise (its sign flipped between two §5.2.2 runs
    and sent the robot the long way round). The arbiter keeps the side for one activation.
    """
    x_o = -task.g_o * task.distance  # obstacle position in m (robot at the origin)
    lateral = slide_tangent(task, 1.0)[1]
    return 1.0 if lateral * x_o[1] <= 0.0 else -1.0


def slide_speed(task: ObstacleTask, t_o, nu_visual, slide_gain: float,
                lambda_o: float) -> float:
    """
    Return the tangential speed v_t (m/s) of the slide task.

    v_t = t_o . v + slide_gain max(a - lambda_o max(e_o, 0), 0), with v the ground translation
    of the visual law nu_visual (6,) and a = -J_o nu_visual its approach speed: the visual law's
    own tangential speed plus ``slide_gain`` (-) times the part of the approach speed that the
    obstacle task (rate-limited, :func:`barrier_error`) takes away.
    """
    v = as_matrix(nu_visual, (6,), 'nu_visual')[:2]
    t_o = as_matrix(t_o, (2,), 't_o')
    blocked = -float(task.g_o @ v) - lambda_o * max(task.e_o, 0.0)
    return float(t_o @ v + slide_gain * max(blocked, 0.0))


def barrier_error(task: ObstacleTask, nu_visual, lambda_o: float) -> float:
    """
    Return the one-sided obstacle error used by the smooth arbiter, min(e_o, max(a, 0) / lambda_o).

    a = -J_o nu_visual (m/s) is the visual law's approach speed. Inside the circle it is e_o of
    (32); outside, -lambda_o e_eff = max(J_o nu_visual, -lambda_o e_o): at h_t = 1 the robot
    approaches at the visual law's speed but no faster than e_o_dot = -lambda_o e_o, so it
    reaches the circle only asymptotically (and never when it is not approaching: e_eff = 0).
    """
    v = as_matrix(nu_visual, (6,), 'nu_visual')[:2]
    a = -float(task.g_o @ v)
    return float(min(task.e_o, max(a, 0.0) / lambda_o))


def slide_law(e, J_v, task: ObstacleTask, t_o, v_t: float, lambda_o: float, lambda_v: float,
              h_t: float, config: Configuration) -> np.ndarray:
    """
    Return nu (6,) of the smooth law (39)-(40) with a two-row obstacle task (beyond the paper).

    With the goal behind the obstacle, the null space of J_o leaves the visual law (38) only its
    small tangential component, and the robot stalls on the circle (§5.2.2: about 15 s). Here the
    obstacle task has a second row, the tangent t_o (2,) of the circle at its reference speed
    v_t (m/s): J_2 = [[g_o, 0_1x4], [t_o, 0_1x4]] (2, 6), orthonormal rows so J_2^+ = J_2^T,
    Q_2 = I - J_2^T J_2, and (40) becomes, row by row,
    e'_2_dot = h_t (-lambda_o e_o, v_t) -/+ (1 - h_t) J_2 J_v^+ lambda_v e,
    nu = J_2^T e'_2_dot + (J_v Q_2)^+ (-/+ lambda_v e - J_v J_2^T e'_2_dot).
    h_t = 1 is the two-row (38); h_t = 0 is the visual law alone (continuity, as for (39)).
    The visual task keeps the rotation w_z.
    """
    e, J_v = _check(e, J_v, lambda_o, lambda_v)
    if not (np.isfinite(h_t) and 0.0 <= h_t <= 1.0):
        raise InvalidInputError(f'h_t must be in [0, 1], got {h_t}')
    t_o = as_matrix(t_o, (2,), 't_o')
    if abs(float(t_o @ task.g_o)) > 1e-9 or abs(float(t_o @ t_o) - 1.0) > 1e-9:
        raise InvalidInputError(f't_o must be a unit vector orthogonal to g_o, got {t_o}')
    if not np.isfinite(v_t):
        raise InvalidInputError(f'v_t must be finite, got {v_t}')
    sign = Configuration(config).sign
    J_2 = np.zeros((2, 6))
    J_2[0, :2] = task.g_o
    J_2[1, :2] = t_o
    Q_2 = np.eye(6) - J_2.T @ J_2
    visual = sign * lambda_v * (J_2 @ np.linalg.pinv(J_v, rcond=_RCOND) @ e)
    e_2_dot = h_t * np.array([-lambda_o * task.e_o, v_t]) + (1.0 - h_t) * visual
    nu_o = J_2.T @ e_2_dot
    rhs = sign * lambda_v * e - J_v @ nu_o
    return nu_o + np.linalg.pinv(J_v @ Q_2, rcond=_RCOND) @ rhs
