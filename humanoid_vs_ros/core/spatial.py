"""
Small SO(3)/SE(3) helpers: skew matrices, angle-axis, L_theta_u, twist transforms.

Twists are 6-vectors [v; w] (linear first), as in the paper's nu = [v; w].
Rotations use scipy.spatial.transform for the angle-axis (Rodrigues) conversions.
"""

from humanoid_vs_ros.errors import InvalidInputError
import numpy as np
from scipy.spatial.transform import Rotation


def as_matrix(a, shape: tuple, name: str) -> np.ndarray:
    """Return ``a`` as a finite float array of ``shape``, or raise InvalidInputError naming it."""
    try:
        arr = np.asarray(a, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InvalidInputError(f'{name} must be numeric with shape {shape}: {exc}') from None
    if arr.shape != shape:
        raise InvalidInputError(f'{name} must have shape {shape}, got {arr.shape}')
    if not np.all(np.isfinite(arr)):
        raise InvalidInputError(f'{name} contains NaN or inf')
    return arr


def skew(w) -> np.ndarray:
    """Return [w]x (3, 3) such that [w]x a = w x a."""
    w = np.asarray(w, dtype=float)
    return np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])


def vex(m) -> np.ndarray:
    """Return the vector w (3,) whose skew matrix [w]x is the antisymmetric part of m."""
    m = np.asarray(m, dtype=float)
    return 0.5 * np.array([m[2, 1] - m[1, 2], m[0, 2] - m[2, 0], m[1, 0] - m[0, 1]])


def rotation_to_theta_u(R) -> np.ndarray:
    """Return the angle-axis vector theta*u (3,) of rotation R (Rodrigues), theta in [0, pi]."""
    return Rotation.from_matrix(np.asarray(R, dtype=float)).as_rotvec()


def theta_u_to_rotation(theta_u) -> np.ndarray:
    """Return the rotation matrix (3, 3) of the angle-axis vector theta*u."""
    return Rotation.from_rotvec(np.asarray(theta_u, dtype=float)).as_matrix()


def is_rotation(R, tol: float = 1e-6) -> bool:
    """Return True if R is a proper rotation matrix within ``tol``."""
    R = np.asarray(R, dtype=float)
    return (R.shape == (3, 3) and np.allclose(R.T @ R, np.eye(3), atol=tol)
            and abs(np.linalg.det(R) - 1.0) < tol)


def l_theta_u(theta_u) -> np.ndarray:
    """
    Return L_theta_u (3, 3): d(theta u)/dt = L_theta_u w for R_dot = R [w]x.

    L = I + theta/2 [u]x + (1 - sinc(theta)/sinc^2(theta/2)) [u]x^2 with sinc(x) = sin(x)/x: the
    form of Chaumette and Hutchinson (2006) for a rotation differentiated on the right (body
    angular velocity w); for R_dot = [w]x R the middle sign flips. L^-1 theta u = theta u (used by
    eq. (9)). The sign is pinned by a finite-difference test.
    """
    theta_u = np.asarray(theta_u, dtype=float)
    theta = float(np.linalg.norm(theta_u))
    if theta < 1e-12:
        return np.eye(3)
    u = skew(theta_u / theta)
    sinc = np.sinc(theta / np.pi)
    sinc_half = np.sinc(theta / (2.0 * np.pi))
    return np.eye(3) + 0.5 * theta * u + (1.0 - sinc / sinc_half ** 2) * (u @ u)


def pose_matrix(R, t) -> np.ndarray:
    """Return the 4x4 homogeneous matrix of rotation R (3, 3) and translation t (3,)."""
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = t
    return T


def se3_exp(twist) -> np.ndarray:
    """Return exp([twist]) (4, 4) for a twist [v; w] (6,) (closed form, Rodrigues for SE(3))."""
    twist = np.asarray(twist, dtype=float)
    v, w = twist[:3], twist[3:]
    theta = float(np.linalg.norm(w))
    W = skew(w)
    if theta < 1e-12:
        R, V = np.eye(3) + W, np.eye(3) + 0.5 * W
    else:
        a = np.sin(theta) / theta
        b = (1.0 - np.cos(theta)) / theta ** 2
        c = (theta - np.sin(theta)) / theta ** 3
        R = np.eye(3) + a * W + b * (W @ W)
        V = np.eye(3) + b * W + c * (W @ W)
    return pose_matrix(R, V @ v)


def adjoint(T) -> np.ndarray:
    """
    Return Ad_T (6, 6) mapping a twist expressed in frame b to frame a, for T = T_a_b.

    Ad_T = [[R, [t]x R], [0, R]] for twists ordered [v; w].
    """
    T = np.asarray(T, dtype=float)
    R, t = T[:3, :3], T[:3, 3]
    A = np.zeros((6, 6))
    A[:3, :3] = R
    A[:3, 3:] = skew(t) @ R
    A[3:, 3:] = R
    return A
