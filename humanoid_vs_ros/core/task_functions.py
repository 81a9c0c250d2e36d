"""
Visual task functions and their interaction matrices: PBVS (8)/(16), IBVS (11)/(20).

Decisions (the paper leaves frames and directions implicit; these make its printed laws (9), (12),
(17), (21), (24) stable with the printed signs, and the tests check them by finite differences):

* The task homography maps the CURRENT view A to the TARGET view B, m_B ~ H m_A, with H = R + (t/d)
  n^T and X_B = R X_A + t (:mod:`humanoid_vs_ros.core.homography`). The tracker's pixel homography
  (target -> current) is inverted before use.
* Eye-in-hand: A is the current camera F, B the target camera F*, so (R, t) is the pose of F in F*
  (t "expressed in F*", §2.3.1). nu is the camera twist [v; w] in F. Then e_dot = +L nu, eq. (6).
* Eye-to-hand: A and B are the fixed camera C observing the robot's pattern at its current and its
  desired pose; (R_bar, t_bar) maps current pattern points to desired ones in C coordinates,
  X_des = R_bar X_cur + t_bar. nu_bar is the robot's spatial twist expressed in C. Then
  e_dot = -L nu_bar, eq. (13).

With these, L is the same function in both configurations: PBVS L = blockdiag(R, L_theta_u), which
is the paper's blockdiag(I, L_theta_a) near the goal (R -> I); IBVS L is given in closed form
below.
"""

from humanoid_vs_ros.core.homography import HomographyDecomposition
from humanoid_vs_ros.core.spatial import as_matrix, l_theta_u, rotation_to_theta_u, skew, vex
from humanoid_vs_ros.errors import InvalidInputError
import numpy as np


def pbvs_error(R, t) -> np.ndarray:
    """
    Return the PBVS task e = s = [t; theta u(R)] (6,), eq. (8) eye-in-hand, (16) eye-to-hand.

    ``R`` (3, 3), ``t`` (3,) in metres, as described in the module docstring; s* = 0 so e = s.
    """
    R = as_matrix(R, (3, 3), 'R')
    t = as_matrix(t, (3,), 't')
    return np.concatenate([t, rotation_to_theta_u(R)])


def pbvs_interaction_matrix(R) -> np.ndarray:
    """
    Return the exact PBVS interaction matrix blockdiag(R, L_theta_u) (6, 6), eqs. (8)/(16).

    Eye-in-hand: e_dot = L nu (6); eye-to-hand: e_dot = -L nu_bar (13). Its inverse applied to e
    gives [R^T t; theta u] because L_theta_u^-1 theta u = theta u (§2.3.1), so eq. (9) is recovered
    when R -> I.
    """
    R = as_matrix(R, (3, 3), 'R')
    L = np.zeros((6, 6))
    L[:3, :3] = R
    L[3:, 3:] = l_theta_u(rotation_to_theta_u(R))
    return L


def metric_translation(dec: HomographyDecomposition, d_target: float) -> np.ndarray:
    """
    Return the metric t (3,) of a decomposition, given the plane distance ``d_target`` (m).

    The decomposition gives t/d_A; with n_B = R n_A the plane distances satisfy d_B = d_A + n_B^T
    t, hence d_A = d_B / (1 + n_B^T (t/d_A)). For the servo B is the target view, whose distance to
    the plane is known when the reference image is taken (eye-in-hand: the camera-poster distance
    at the goal; eye-to-hand: the fixed camera to the pattern at the desired pose).
    """
    if not d_target > 0:
        raise InvalidInputError(f'd_target must be > 0 m, got {d_target}')
    if dec.rotation_only:
        return np.zeros(3)
    n_b = dec.R @ dec.n
    denom = 1.0 + float(n_b @ dec.t_over_d)
    if denom <= 1e-9:
        raise InvalidInputError('decomposition puts the plane behind the current camera')
    return dec.t_over_d * (d_target / denom)


def ibvs_error(H, m_star) -> np.ndarray:
    """
    Return the IBVS task e = [e_v; e_w] (6,) of eq. (11) / (20).

    e_v = (H - I) m*, [e_w]x = H - H^T. ``H`` (3, 3) is the Euclidean task homography (current ->
    target, scaled, :func:`humanoid_vs_ros.core.homography.scale_euclidean`); ``m_star`` (3,) a
    normalized target point [x, y, 1] on the plane. e = 0 if and only if H = I.
    """
    H = as_matrix(H, (3, 3), 'H')
    m_star = as_matrix(m_star, (3,), 'm_star')
    return np.concatenate([(H - np.eye(3)) @ m_star, vex(H - H.T)])


def ibvs_interaction_matrix(H, n_over_d, m_star) -> np.ndarray:
    """
    Return the exact IBVS interaction matrix L (6, 6) of e in eq. (11)/(20).

    With H = R + t n^T / d (n/d of the plane in the current view A, ``n_over_d`` (3,) in 1/m) the
    kinematics of the module docstring give H_dot = H (v n^T / d + [w]x) for the eye-in-hand camera
    twist, so e_dot_v = H((n^T m*/d) v - [m*]x w) and e_dot_w = vex(H_dot - H_dot^T); L stacks
    these linear maps. Eye-to-hand reverses the twist (e_dot = -L nu_bar).
    """
    H = as_matrix(H, (3, 3), 'H')
    nd = as_matrix(n_over_d, (3,), 'n_over_d')
    m_star = as_matrix(m_star, (3,), 'm_star')
    L = np.zeros((6, 6))
    for k in range(6):
        nu = np.zeros(6)
        nu[k] = 1.0
        H_dot = H @ (np.outer(nu[:3], nd) + skew(nu[3:]))
        L[:3, k] = H_dot @ m_star
        L[3:, k] = vex(H_dot - H_dot.T)
    return L


def ibvs_interaction_at_goal(n_over_d, m_star) -> np.ndarray:
    """
    Return L of :func:`ibvs_interaction_matrix` at H = I (6, 6): an estimate usable for (24).

    L = [[(n^T m*/d) I, -[m*]x], [[n]x / d, 2 I]]. The paper's eq. (12) instead uses L_hat = I
    (Benhimane and Malis, 2007), available as ``numpy.eye(6)``.
    """
    nd = as_matrix(n_over_d, (3,), 'n_over_d')
    m_star = as_matrix(m_star, (3,), 'm_star')
    return ibvs_interaction_matrix(np.eye(3), nd, m_star)


def eye_to_hand_robot_pose(R_bar, t_bar, R_des, t_des) -> tuple:
    """
    Return the current robot pose (R, t) in the fixed camera frame C, eq. (18).

    ``(R_des, t_des)`` = (R*, t*) is the desired robot (pattern) pose in C. With our displacement
    convention X_des = R_bar X_cur + t_bar, the paper's (18) ("current pose = displacement composed
    with the desired pose") reads R = R_bar^T R*, t = R_bar^T (t* - t_bar).
    """
    R_bar = as_matrix(R_bar, (3, 3), 'R_bar')
    t_bar = as_matrix(t_bar, (3,), 't_bar')
    R_des = as_matrix(R_des, (3, 3), 'R_des')
    t_des = as_matrix(t_des, (3,), 't_des')
    return R_bar.T @ R_des, R_bar.T @ (t_des - t_bar)
