"""
Why §5.1 used L_hat at the goal: the robot-level closed loop of (24), by finite differences.

The IBVS error (11) of a walking robot is differentiated numerically with respect to its planar
pose (x, y, yaw) -- homographies built from poses, no interaction-matrix formula -- and compared
with what the law (24) assumes, L_hat M. With L_hat = L(H = I) the loop matrix is the identity
(every mode converges at tf, as the TBG requires); with eq. (12)'s L_hat = I one mode is slow.
"""

import math

from humanoid_vs_ros.core import homography as hg
from humanoid_vs_ros.core import task_functions
from humanoid_vs_ros.core.servo_task import head_camera_pose
from humanoid_vs_ros.core.spatial import adjoint, pose_matrix
import numpy as np

D_GOAL = 1.55                      # camera-poster distance at the goal (m)
T_BASE_CAM = head_camera_pose((0.059, 0.0, 0.48), 0.0)
M_STAR = np.array([0.0, 0.0, 1.0])


def _T_world_base(q):
    c, s = math.cos(q[2]), math.sin(q[2])
    return pose_matrix(np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]),
                       np.array([q[0], q[1], 0.0]))


def _error(q):
    """Return e of eq. (11) for the robot at planar pose q relative to the goal pose."""
    T_wc = _T_world_base(q) @ T_BASE_CAM
    T_wcs = T_BASE_CAM                       # goal: base at the origin
    T = np.linalg.solve(T_wcs, T_wc)         # pose of the current camera F in F*
    wall = T_wcs[0, 3] + D_GOAL
    n_cur = T_wc[:3, :3].T @ np.array([1.0, 0.0, 0.0])
    H = hg.homography_from_pose(T[:3, :3], T[:3, 3], n_cur, wall - T_wc[0, 3])
    return task_functions.ibvs_error(hg.scale_euclidean(H), M_STAR)


def _loop_matrix(L_hat):
    """Return A (3, 3) with q_dot = -lambda A q for the law (24) restricted to (4)'s inputs."""
    h = 1e-6
    J = np.stack([(_error(h * k) - _error(-h * k)) / (2 * h) for k in np.eye(3)], axis=1)
    M = adjoint(np.linalg.inv(T_BASE_CAM))
    rows = [0, 1, 5]                          # eq. (4): v_x, v_y, w_z of nu_m
    return np.linalg.solve(L_hat @ M, J)[rows]


def test_l_hat_at_the_goal_makes_every_mode_converge_at_tf():
    L_goal = task_functions.ibvs_interaction_at_goal(np.array([0.0, 0.0, 1.0]) / D_GOAL, M_STAR)
    np.testing.assert_allclose(_loop_matrix(L_goal), np.eye(3), atol=1e-6)


def test_identity_l_hat_of_eq_12_leaves_a_slow_mode():
    A = _loop_matrix(np.eye(6))
    lam = np.sort(np.linalg.eigvals(A).real)
    # With q_dot = -lambda(t) a q the TBG leaves (delta / (1 + delta))^a of the error at tf
    # (eq. (31) with the exponent a); a < 0.3 leaves more than 12 %, the 0.10 m measured in §5.1.
    assert lam[0] < 0.3
    assert (0.001 / 1.001) ** lam[0] > 0.12
    # the slow mode mixes the sideways offset and the yaw (they cancel in e_v,x)
    w, V = np.linalg.eig(A)
    v = V[:, np.argmin(w.real)].real
    assert abs(v[0]) < 1e-6 and abs(v[1]) > 0.1 and abs(v[2]) > 0.1
