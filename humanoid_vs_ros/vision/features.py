"""
Features of the paper's §5.1 pipeline: Shi-Tomasi corners, SIFT descriptors, matching, RANSAC.

The paper detects corners with ``goodFeaturesToTrack`` (Shi and Tomasi 1994), assigns a SIFT
descriptor (Lowe 1999) to each and matches them robustly with RANSAC (Fischler and Bolles 1981).

Decisions where the paper is silent:

* Shi-Tomasi corners carry no scale, so the descriptor support size is a parameter. The target
  image is described at several support sizes (``ref_sizes_px``) and the current image at one
  (``size_px``); a current descriptor matches a target corner through its closest size. This
  keeps matching valid over the approach (the target is seen from 2.5 m down to 1 m).
* Matching uses Lowe's ratio test (best vs second-best *corner*, not second-best size of the same
  corner) and a mutual nearest-neighbour cross-check.
* The robust estimator is chosen by measurement (``hvs-bench vision --compare-ransac``).
"""

from dataclasses import dataclass
from typing import Dict, Sequence, Tuple

import cv2
import numpy as np

RANSAC_METHODS: Dict[str, int] = {
    'RANSAC': cv2.RANSAC,
    'USAC_DEFAULT': cv2.USAC_DEFAULT,
    'USAC_MAGSAC': cv2.USAC_MAGSAC,
    'USAC_ACCURATE': cv2.USAC_ACCURATE,
}


@dataclass(frozen=True)
class CornerParams:
    """Shi-Tomasi corner detection (``cv2.goodFeaturesToTrack``) and sub-pixel refinement."""

    max_corners: int = 500
    quality_level: float = 0.01
    min_distance_px: float = 7.0
    block_size_px: int = 5
    subpix_win_px: int = 4


@dataclass(frozen=True)
class Features:
    """
    Corners with descriptors.

    ``points``: (N, 2) float32 pixel coordinates. ``descriptors``: (N * S, 128) float32 SIFT
    descriptors, S support sizes, row ``s * N + i`` describes corner ``i`` at size ``s``.
    """

    points: np.ndarray
    descriptors: np.ndarray
    n_sizes: int


def detect_corners(gray: np.ndarray, params: CornerParams, mask=None) -> np.ndarray:
    """Return Shi-Tomasi corners of ``gray`` (h, w) uint8 as (N, 2) float32, sub-pixel refined."""
    pts = cv2.goodFeaturesToTrack(gray, maxCorners=params.max_corners,
                                  qualityLevel=params.quality_level,
                                  minDistance=params.min_distance_px, mask=mask,
                                  blockSize=params.block_size_px)
    if pts is None:
        return np.zeros((0, 2), np.float32)
    pts = pts.reshape(-1, 1, 2).astype(np.float32)
    if params.subpix_win_px > 0:
        crit = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_COUNT, 20, 0.03)
        w = params.subpix_win_px
        pts = cv2.cornerSubPix(gray, pts, (w, w), (-1, -1), crit)
    return pts.reshape(-1, 2)


_SIFT = None


def _sift():
    """Return a module-wide SIFT extractor (descriptor only)."""
    global _SIFT
    if _SIFT is None:
        _SIFT = cv2.SIFT_create()
    return _SIFT


def describe(gray: np.ndarray, points: np.ndarray, sizes_px: Sequence[float]) -> Features:
    """
    SIFT descriptors of ``points`` (N, 2) in ``gray`` at every support size in ``sizes_px``.

    Keypoints are given octave 0 so that ``SIFT.compute`` builds one octave only (fast); corners
    whose descriptor window leaves the image are dropped by OpenCV, so the returned points are
    the ones kept at every size.
    """
    points = np.asarray(points, np.float32).reshape(-1, 2)
    if len(points) == 0:
        return Features(points, np.zeros((0, 128), np.float32), len(sizes_px))
    keep = np.ones(len(points), bool)
    h, w = gray.shape
    margin = 0.5 * max(sizes_px) * 1.5 + 2
    keep &= (points[:, 0] > margin) & (points[:, 0] < w - 1 - margin)
    keep &= (points[:, 1] > margin) & (points[:, 1] < h - 1 - margin)
    points = points[keep]
    descs = []
    for size in sizes_px:
        kps = [cv2.KeyPoint(float(x), float(y), float(size), -1.0, 0.0, 0, i)
               for i, (x, y) in enumerate(points)]
        kps, d = _sift().compute(gray, kps)
        if d is None or len(kps) != len(points):
            ids = [k.class_id for k in kps]
            full = np.zeros((len(points), 128), np.float32)
            if d is not None:
                full[ids] = d
            d = full
        descs.append(d.astype(np.float32))
    return Features(points, np.concatenate(descs, 0), len(sizes_px))


def match(current: Features, target: Features, ratio: float,
          cross_check: bool = True) -> Tuple[np.ndarray, np.ndarray]:
    """
    Match current to target features; return index arrays (M,) into ``current`` / ``target``.

    Distance between a current corner and a target corner = the smallest L2 distance over the
    target's support sizes. Ratio test: best < ``ratio`` * second-best (different target
    corners). Cross-check: the target corner's best current corner is the same one.
    """
    nc, nt = len(current.points), len(target.points)
    empty = np.zeros(0, np.int64)
    if nc < 2 or nt < 2:
        return empty, empty
    a = current.descriptors[:nc]
    b = target.descriptors
    d2 = (np.einsum('ij,ij->i', a, a)[:, None] + np.einsum('ij,ij->i', b, b)[None, :]
          - 2.0 * (a @ b.T))
    d2 = d2.reshape(nc, target.n_sizes, nt).min(axis=1)
    np.maximum(d2, 0.0, out=d2)
    two = np.argpartition(d2, 1, axis=1)[:, :2]
    rows = np.arange(nc)
    d_two = d2[rows[:, None], two]
    order = np.argsort(d_two, axis=1)
    best = two[rows, order[:, 0]]
    d_best = d_two[rows, order[:, 0]]
    d_second = d_two[rows, order[:, 1]]
    ok = d_best < (ratio ** 2) * d_second
    if cross_check:
        back = np.argmin(d2, axis=0)
        ok &= back[best] == rows
    idx_c = rows[ok]
    return idx_c, best[ok]


def robust_homography(src: np.ndarray, dst: np.ndarray, method: str, threshold_px: float,
                      confidence: float = 0.999, max_iters: int = 2000):
    """
    Robust homography ``dst ~ G src`` with an OpenCV estimator named in ``RANSAC_METHODS``.

    ``src``, ``dst``: (N, 2) pixels. Returns ``(G (3, 3) or None, inlier mask (N,) bool)``;
    None when fewer than 4 points or the estimator fails. Never raises on data.
    """
    n = len(src)
    mask0 = np.zeros(n, bool)
    if n < 4:
        return None, mask0
    try:
        G, mask = cv2.findHomography(np.asarray(src, np.float32), np.asarray(dst, np.float32),
                                     RANSAC_METHODS[method], threshold_px, maxIters=max_iters,
                                     confidence=confidence)
    except cv2.error:
        return None, mask0
    if G is None or mask is None or not np.all(np.isfinite(G)):
        return None, mask0
    return G / G[2, 2] if abs(G[2, 2]) > 1e-12 else G, mask.ravel().astype(bool)


def transfer(G: np.ndarray, pts: np.ndarray) -> np.ndarray:
    """Apply the pixel homography ``G`` (3, 3) to ``pts`` (N, 2); return (N, 2)."""
    pts = np.asarray(pts, np.float64).reshape(-1, 2)
    ph = pts @ G[:, :2].T + G[:, 2]
    return ph[:, :2] / ph[:, 2:3]


def reprojection_rms(G: np.ndarray, src: np.ndarray, dst: np.ndarray) -> float:
    """Root-mean-square of ``|G src - dst|`` in pixels over (N, 2) correspondences (0 if N=0)."""
    if len(src) == 0:
        return 0.0
    e = transfer(G, src) - np.asarray(dst, np.float64).reshape(-1, 2)
    return float(np.sqrt(np.mean(np.sum(e * e, axis=1))))
