"""
Euclidean homography: estimation from pixels, normalisation by K, decomposition (§2.3.1).

With the plane known in one of the two views, :func:`pose_from_plane` gives the one pose.

Convention (eq. (10)): a homography ``H`` maps normalized points of a frame A to a frame B, m_B ~ H
m_A, with H = R + (t / d) n^T where X_B = R X_A + t for every 3D point, ``n`` is the plane's unit
normal expressed in A and ``d`` > 0 the plane's distance from A's origin (n^T X_A = d on the
plane). This is also the convention of ``cv2.decomposeHomographyMat``. For the servo, A is the
current view and B the target view (see :mod:`humanoid_vs_ros.core.task_functions`); the tracker's
pixel homography maps the target image to the current one and is inverted there.
"""

from dataclasses import dataclass
from typing import Optional

import cv2
from humanoid_vs_ros.core.spatial import as_matrix
from humanoid_vs_ros.errors import DegenerateGeometryError, InvalidInputError
import numpy as np

_MIN_SINGULAR = 1e-9


def check_intrinsics(K, name: str = 'K') -> np.ndarray:
    """Return K (3, 3) as float after checking it is a finite, invertible pinhole matrix."""
    K = as_matrix(K, (3, 3), name)
    if not (K[0, 0] > 0 and K[1, 1] > 0):
        raise InvalidInputError(
            f'{name} focal lengths must be > 0, got fx={K[0, 0]}, fy={K[1, 1]}')
    k20, k21, k22 = K[2].tolist()   # np.allclose(K[2], [0, 0, 1]): atol 1e-8, rtol 1e-5
    if not (abs(k20) <= 1e-8 and abs(k21) <= 1e-8 and abs(k22 - 1.0) <= 1e-8 + 1e-5) \
            or abs(K[1, 0]) > 1e-12:
        raise InvalidInputError(
            f'{name} must be upper triangular with last row [0, 0, 1], got {K.tolist()}')
    return K


def pixel_to_normalized(p_px, K) -> np.ndarray:
    """Return homogeneous normalized points (N, 3) = K^-1 [u, v, 1] for pixels ``p_px`` (N, 2)."""
    K = check_intrinsics(K)
    p = np.asarray(p_px, dtype=float)
    if p.ndim != 2 or p.shape[1] != 2:
        raise InvalidInputError(f'points must have shape (N, 2), got {p.shape}')
    if not np.all(np.isfinite(p)):
        raise InvalidInputError('points contain NaN or inf')
    ph = np.column_stack([p, np.ones(len(p))])
    return np.linalg.solve(K, ph.T).T


def scale_euclidean(H) -> np.ndarray:
    """
    Return H scaled to a Euclidean homography: middle singular value 1 and det(H) > 0.

    For H = R + t n^T / d the middle singular value is 1 (Malis and Vargas, 2007); det(H) > 0 holds
    when the plane is in front of both cameras, which fixes the sign.
    """
    H = as_matrix(H, (3, 3), 'H')
    s = np.linalg.svd(H, compute_uv=False)
    if s[2] < _MIN_SINGULAR * max(s[0], 1.0) or s[1] <= 0.0:
        raise DegenerateGeometryError(f'homography is singular (singular values {s.tolist()})')
    H = H / s[1]
    return -H if np.linalg.det(H) < 0 else H


def normalize_homography(G_px, K) -> np.ndarray:
    """Return the Euclidean homography H = K^-1 G K (scaled) of a pixel homography (3, 3)."""
    K = check_intrinsics(K)
    G = as_matrix(G_px, (3, 3), 'G_px')
    return scale_euclidean(np.linalg.solve(K, G @ K))


def invert_homography(H) -> np.ndarray:
    """Return the inverse homography (the map from B to A), scaled Euclidean."""
    H = scale_euclidean(H)
    return scale_euclidean(np.linalg.inv(H))


def homography_from_pose(R, t, n, d: float) -> np.ndarray:
    """Return H = R + (t / d) n^T of eq. (10) (3, 3), for X_B = R X_A + t and plane n^T X_A = d."""
    R = as_matrix(R, (3, 3), 'R')
    t = as_matrix(t, (3,), 't')
    n = as_matrix(n, (3,), 'n')
    if not d > 0:
        raise InvalidInputError(f'plane distance d must be > 0, got {d}')
    return R + np.outer(t, n) / d


def plane_in_source_view(H, n_over_d_b) -> np.ndarray:
    """
    Return n_A / d_A (3,) (1/m) of the plane in view A from n_B / d_B (3,) and the Euclidean H.

    For the plane's points H X_A = R X_A + t (n_A^T X_A / d_A) = X_B, so n_B^T X_B = d_B reads
    (H^T n_B / d_B)^T X_A = 1: n_A / d_A = H^T n_B / d_B, no decomposition needed. ``H`` (3, 3)
    must be the Euclidean-scaled A -> B homography (:func:`scale_euclidean`).
    """
    H = as_matrix(H, (3, 3), 'H')
    return H.T @ as_matrix(n_over_d_b, (3,), 'n_over_d_b')


def displaced_homography(H, n_over_d, T_a_a2) -> tuple[np.ndarray, np.ndarray]:
    """
    Return (H2 (3, 3), n2 / d2 (3,)): the homography of a displaced view A2 to B and its plane.

    ``H`` (3, 3) the Euclidean A -> B homography, ``n_over_d`` (3,) n / d of the plane in A,
    ``T_a_a2`` (4, 4) the pose of A2 in A (X_A = R_d X_A2 + t_d). With X_B = R X_A + t the view
    A2 has X_B = R R_d X_A2 + (R t_d + t) and the plane n2 = R_d^T n, d2 = d - n^T t_d, so
    H2 = R R_d + (R t_d + t) n2^T / d2 = H (R_d + t_d n2^T / d2) (expand H and use
    d2 + n^T t_d = d), with n2 / d2 = R_d^T (n / d) / (1 - (n / d)^T t_d). Raises
    DegenerateGeometryError when A2 is on or beyond the plane (d2 <= 0).
    """
    H = as_matrix(H, (3, 3), 'H')
    nd = as_matrix(n_over_d, (3,), 'n_over_d')
    T = as_matrix(T_a_a2, (4, 4), 'T_a_a2')
    R_d, t_d = T[:3, :3], T[:3, 3]
    ratio = 1.0 - float(nd @ t_d)  # d2 / d
    if not ratio > _MIN_SINGULAR:
        raise DegenerateGeometryError(f'the displaced view is on or beyond the plane (d2 / d = '
                                      f'{ratio:.3g})')
    nd2 = R_d.T @ nd / ratio
    return H @ (R_d + np.outer(t_d, nd2)), nd2


def pose_from_plane(H, n_b, d_b: float) -> tuple[np.ndarray, np.ndarray]:
    """
    Return (R (3, 3), t (3,)), X_B = R X_A + t, from H (A -> B) and the plane known in B.

    The plane n_b^T X_B = d_b (``n_b`` (3,) any length, ``d_b`` > 0 m) is known in B. With Q = [a,
    b, n_b] orthonormal, the plane -> A map is H^-1 Q ~ [R'q1, R'q2, R'q3 + t'/d_b] where X_A = R'
    X_B + t' (Zhang's planar pose): R' from its first two columns (nearest rotation), t' from the
    third, the sign of H from d_A > 0 (both views on the plane's same side). Decision: one
    solution, where the decomposition leaves two that merge, ill-conditioned, as A moves along
    the plane normal.
    """
    n = as_matrix(n_b, (3,), 'n_b')
    if not np.linalg.norm(n) > 0 or not d_b > 0:
        raise InvalidInputError(f'plane must have a normal and d_b > 0, got n={n}, d_b={d_b}')
    n = n / np.linalg.norm(n)
    a = np.cross([0.0, 1.0, 0.0] if abs(n[1]) < 0.9 else [1.0, 0.0, 0.0], n)
    a /= np.linalg.norm(a)
    Q = np.column_stack([a, np.cross(n, a), n])
    M = np.linalg.inv(scale_euclidean(H)) @ Q
    scale = 0.5 * (np.linalg.norm(M[:, 0]) + np.linalg.norm(M[:, 1]))
    if not scale > _MIN_SINGULAR:
        raise DegenerateGeometryError('homography maps the plane to a line')
    # the plane's distance from A, d_b det(C) / |c1 x c2|, is > 0 (A sees B's side): the sign
    C = (1.0 if np.linalg.det(M) > 0 else -1.0) * M / scale
    U, _, Vt = np.linalg.svd(np.column_stack([C[:, 0], C[:, 1], np.cross(C[:, 0], C[:, 1])]))
    S = U @ np.diag([1.0, 1.0, np.linalg.det(U @ Vt)]) @ Vt      # R' Q, the nearest rotation
    R_ab = S @ Q.T                                                # R'
    t_ab = d_b * (C[:, 2] - S[:, 2])                              # t'
    return R_ab.T, -R_ab.T @ t_ab


@dataclass(frozen=True)
class HomographyEstimate:
    """
    Result of :func:`estimate_homography`.

    Fields:
        H: Euclidean homography of normalized points (3, 3), A -> B.
        G_px: pixel homography (3, 3), A -> B (p_B ~ G p_A).
        inliers: boolean mask (N,) of RANSAC inliers.
        rms_px: reprojection RMS over the inliers (px).
    """

    H: np.ndarray
    G_px: np.ndarray
    inliers: np.ndarray
    rms_px: float


def estimate_homography(p_a_px, p_b_px, K, threshold_px: float = 2.0,
                        method: int = cv2.RANSAC) -> HomographyEstimate:
    """
    Estimate the homography from matched pixels ``p_a_px`` -> ``p_b_px`` (N, 2), N >= 4.

    Robust estimation with ``cv2.findHomography`` (``method``: cv2.RANSAC or a cv2.USAC_* flag),
    then normalisation by K. Raises InvalidInputError for NaN/inf or bad shapes or K, and
    DegenerateGeometryError for fewer than 4 correspondences or when no homography is found.
    """
    K = check_intrinsics(K)
    a = np.asarray(p_a_px, dtype=float)
    b = np.asarray(p_b_px, dtype=float)
    for name, p in (('p_a_px', a), ('p_b_px', b)):
        if p.ndim != 2 or p.shape[1] != 2:
            raise InvalidInputError(f'{name} must have shape (N, 2), got {p.shape}')
        if not np.all(np.isfinite(p)):
            raise InvalidInputError(f'{name} contains NaN or inf')
    if len(a) != len(b):
        raise InvalidInputError(f'p_a_px and p_b_px differ in length: {len(a)} vs {len(b)}')
    if len(a) < 4:
        raise DegenerateGeometryError(f'a homography needs >= 4 correspondences, got {len(a)}')
    G, mask = cv2.findHomography(a, b, method, threshold_px)
    if G is None or not np.all(np.isfinite(G)):
        raise DegenerateGeometryError('no homography found (degenerate or collinear points)')
    inliers = mask.ravel().astype(bool)
    proj = cv2.perspectiveTransform(a[inliers].reshape(-1, 1, 2), G).reshape(-1, 2)
    residual = np.sum((proj - b[inliers]) ** 2, axis=1)
    rms = float(np.sqrt(np.mean(residual))) if inliers.any() else float('inf')
    return HomographyEstimate(H=normalize_homography(G, K), G_px=G / G[2, 2], inliers=inliers,
                              rms_px=rms)


@dataclass(frozen=True)
class HomographyDecomposition:
    """
    One solution (R, t/d, n) of H = R + (t/d) n^T (conventions of this module).

    ``rotation_only`` is True when H is a pure rotation (t = 0, n undefined and returned as zeros).
    """

    R: np.ndarray
    t_over_d: np.ndarray
    n: np.ndarray
    rotation_only: bool = False


def homography_decompositions(H, points_a=None) -> list:
    """
    Return every admissible decomposition (list of HomographyDecomposition) of H.

    ``cv2.decomposeHomographyMat`` returns up to four solutions in (n, t), (-n, -t) pairs. We keep
    those with the plane in front of camera A: n_z > 0 and, if normalized ``points_a`` (N, 3) are
    given, n^T m > 0 for all of them (at most two remain in general). A pure rotation (OpenCV then
    returns a single solution with n = 0) gives one solution with t = 0 and ``rotation_only=True``.
    """
    H = scale_euclidean(H)
    count, Rs, ts, ns = cv2.decomposeHomographyMat(H, np.eye(3))
    sols = [(np.asarray(R), np.asarray(t).ravel(), np.asarray(n).ravel())
            for R, t, n in zip(Rs[:count], ts[:count], ns[:count])]
    if count == 1 or all(np.linalg.norm(t) < 1e-9 for _, t, _ in sols):
        return [HomographyDecomposition(R=sols[0][0], t_over_d=np.zeros(3), n=np.zeros(3),
                                        rotation_only=True)]
    pts = None if points_a is None else np.asarray(points_a, dtype=float).reshape(-1, 3)
    admissible = [HomographyDecomposition(R=R, t_over_d=t, n=n) for R, t, n in sols
                  if n[2] > 0 and (pts is None or np.all(pts @ n > 0))]
    if not admissible:
        raise DegenerateGeometryError('no decomposition has the plane in front of the camera')
    return admissible


def decompose_homography(H, normal_prior=(0.0, 0.0, 1.0), previous: Optional[
        HomographyDecomposition] = None, points_a=None) -> HomographyDecomposition:
    """
    Decompose a Euclidean homography into the physically admissible (R, t/d, n), §2.3.1.

    Among :func:`homography_decompositions` choose, as the paper does, the normal closest to
    ``normal_prior`` (frame A; the default (0, 0, 1) is the paper's "largest n_z" rule, right when
    the plane roughly faces camera A), or, when ``previous`` is given, the solution closest to it
    (continuity between frames). The rule cannot be right for every geometry: two solutions are
    geometrically valid (Malis and Vargas, 2007), so pass a better prior when one is known.
    """
    prior = as_matrix(normal_prior, (3,), 'normal_prior')
    sols = homography_decompositions(H, points_a)
    if len(sols) == 1:
        return sols[0]
    if previous is not None and not previous.rotation_only:
        return min(sols, key=lambda s: np.linalg.norm(s.n - previous.n)
                   + np.linalg.norm(s.R - previous.R))
    return max(sols, key=lambda s: float(s.n @ prior))
