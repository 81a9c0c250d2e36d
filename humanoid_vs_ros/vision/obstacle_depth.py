"""
Eye-in-hand obstacle from a depth image (paper §5.2.2: RGB-D sensor on the head).

Input: a z-depth image (h, w) float32 in metres (NaN or 0 = no return), the depth camera's K
and its pose ``T_base_cam`` (4, 4) in the robot base frame (x forward, y left, z up; camera
optical frame x right, y down, z forward). Output: the nearest obstacle's position in the base
frame, i.e. the robot-relative obstacle position x_o of eq. (33), with its extent, or
"not visible".

Pipeline (decisions where the paper, which used OpenNI + OpenCV, is silent):

1. Back-project every ``stride_px``-th pixel, keep returns within [min_range_m, max_range_m]
   (range along the ray, the sensor's operating range).
2. Floor removal: points lower than ``floor_margin_m`` above the floor. The floor is z = 0 of the
   base frame (``floor_method='pose'``) or a RANSAC plane fitted near it
   (``floor_method='ransac'``), which absorbs the camera pitch/height errors of the gait.
3. Target wall removal: vertical planes are lines in the ground projection; a RANSAC line whose
   inliers form a contiguous run (gaps < ``wall_max_gap_m``) at least ``wall_min_width_m`` long
   holding ``wall_min_fraction`` of the points is a wall and is removed (up to ``max_walls``).
   A wide flat obstacle face would be removed too: the detector is meant for compact obstacles
   (the paper's tube).
4. Clustering: the remaining points are binned on a ground grid (``cell_m``) and grouped by
   8-connected components; components with at least ``min_points`` points are obstacles, the
   one with the nearest point to the base origin is returned.
5. Position: the centre of a circle fitted (algebraic least squares) to the component's ground
   projection, without its top ``top_exclusion_m`` (a top face lies inside the circle), when
   the fit is consistent (the visible arc of a tube); otherwise the centroid.
   ``distance_m`` is the distance from the base origin to the nearest obstacle point: from the
   fitted circle when accepted (|c| - r), else the 2nd percentile of the point distances.
"""

from dataclasses import dataclass
import enum
from typing import Optional

import cv2
from humanoid_vs_ros.errors import InvalidParameterError
from humanoid_vs_ros.vision.checks import validate_intrinsics, validate_pose
import numpy as np


class ObstacleStatus(enum.Enum):
    """Result of one depth frame."""

    VISIBLE = 'visible'
    NOT_VISIBLE = 'not_visible'
    INVALID_INPUT = 'invalid_input'


@dataclass(frozen=True)
class DepthObstacleParams:
    """Depth obstacle detector parameters (``config/vision.yaml``, node ``obstacle_detector``)."""

    min_range_m: float = 0.5
    max_range_m: float = 3.5
    stride_px: int = 2
    floor_method: str = 'ransac'
    floor_margin_m: float = 0.04
    floor_search_m: float = 0.12
    floor_max_tilt_rad: float = 0.15
    max_height_m: float = 1.5
    wall_removal: bool = True
    wall_margin_m: float = 0.05
    wall_min_width_m: float = 0.8
    wall_max_gap_m: float = 0.25
    wall_min_fraction: float = 0.15
    max_walls: int = 2
    ransac_iters: int = 120
    ransac_sample: int = 3000
    cell_m: float = 0.04
    min_points: int = 25
    min_valid_fraction: float = 0.01
    max_radius_m: float = 0.5
    top_exclusion_m: float = 0.03
    border_px: int = 3
    seed: int = 0

    def __post_init__(self):
        """Validate ranges; raise InvalidParameterError naming the parameter."""
        if not 0.0 <= self.min_range_m < self.max_range_m:
            raise InvalidParameterError(
                f'min_range_m/max_range_m must satisfy 0 <= min < max, got '
                f'{self.min_range_m}, {self.max_range_m}')
        if self.floor_method not in ('pose', 'ransac'):
            raise InvalidParameterError(
                f"floor_method must be 'pose' or 'ransac', got {self.floor_method!r}")
        for name in ('stride_px', 'floor_margin_m', 'floor_search_m', 'floor_max_tilt_rad',
                     'max_height_m', 'wall_margin_m', 'wall_min_width_m', 'wall_max_gap_m',
                     'ransac_iters',
                     'ransac_sample', 'cell_m', 'min_points', 'max_radius_m',
                     'top_exclusion_m'):
            v = getattr(self, name)
            if not np.isfinite(v) or v <= 0:
                raise InvalidParameterError(f'{name} must be > 0, got {v}')
        for name in ('wall_min_fraction', 'min_valid_fraction'):
            v = getattr(self, name)
            if not 0.0 <= v < 1.0:
                raise InvalidParameterError(f'{name} must be in [0, 1), got {v}')
        if self.max_walls < 0 or self.border_px < 0:
            raise InvalidParameterError('max_walls and border_px must be >= 0')
        if self.floor_search_m <= self.floor_margin_m:
            raise InvalidParameterError(
                f'floor_search_m ({self.floor_search_m}) must exceed floor_margin_m '
                f'({self.floor_margin_m})')


@dataclass(frozen=True)
class ObstacleObservation:
    """
    Obstacle seen in one depth frame (base frame, metres).

    ``position_base`` (2,): obstacle centre (x forward, y left) = x_o of eq. (33).
    ``nearest_base`` (2,): nearest obstacle point; ``distance_m`` = its norm.
    ``radius_m``: fitted radius (NaN when the circle fit was rejected); ``width_m``: extent across
    the line of sight; ``height_m``: top above the floor; ``n_points``: supporting pixels (at the
    detector's stride); ``truncated``: the obstacle touches the image border (partly outside the
    field of view, position less reliable).
    """

    status: ObstacleStatus
    position_base: Optional[np.ndarray] = None
    nearest_base: Optional[np.ndarray] = None
    distance_m: float = float('nan')
    radius_m: float = float('nan')
    width_m: float = float('nan')
    height_m: float = float('nan')
    n_points: int = 0
    truncated: bool = False
    reason: str = ''

    @property
    def visible(self) -> bool:
        """Return True when an obstacle was found."""
        return self.status is ObstacleStatus.VISIBLE


def _frozen(a):
    """Read-only float64 copy."""
    a = np.array(a, np.float64)
    a.flags.writeable = False
    return a


def _ransac_floor(P: np.ndarray, p: DepthObstacleParams, rng) -> Optional[np.ndarray]:
    """Fit the floor plane (a, b, c, d), unit normal up, near z = 0; None when not found."""
    cand = P[np.abs(P[:, 2]) < p.floor_search_m]
    if len(cand) < 50:
        return None
    sample = cand[rng.choice(len(cand), min(len(cand), p.ransac_sample), replace=False)]
    idx = rng.integers(0, len(sample), (p.ransac_iters, 3))
    a, b, c = sample[idx[:, 0]], sample[idx[:, 1]], sample[idx[:, 2]]
    n = np.cross(b - a, c - a)
    norm = np.linalg.norm(n, axis=1)
    good = norm > 1e-9
    n[good] /= norm[good, None]
    n *= np.sign(n[:, 2:3] + 1e-12)
    good &= n[:, 2] > np.cos(p.floor_max_tilt_rad)
    if not np.any(good):
        return None
    n, a = n[good], a[good]
    d = -np.einsum('ij,ij->i', n, a)
    score = (np.abs(sample @ n.T + d) < 0.5 * p.floor_margin_m).sum(0)
    k = int(np.argmax(score))
    inl = np.abs(sample @ n[k] + d[k]) < 0.5 * p.floor_margin_m
    if inl.sum() < 30:
        return None
    q = sample[inl]
    centroid = q.mean(0)
    _, _, vt = np.linalg.svd(q - centroid, full_matrices=False)
    normal = vt[2] * np.sign(vt[2][2] + 1e-12)
    if normal[2] < np.cos(p.floor_max_tilt_rad):
        return None
    return np.append(normal, -normal @ centroid)


def _ransac_wall(xy: np.ndarray, p: DepthObstacleParams, rng) -> Optional[np.ndarray]:
    """Find a wall line in the ground projection; return the inlier mask over ``xy`` or None."""
    n_all = len(xy)
    if n_all < 2 * p.min_points:
        return None
    sample = xy[rng.choice(n_all, min(n_all, p.ransac_sample), replace=False)]
    idx = rng.integers(0, len(sample), (p.ransac_iters, 2))
    a, b = sample[idx[:, 0]], sample[idx[:, 1]]
    dirs = b - a
    length = np.linalg.norm(dirs, axis=1)
    good = length > 0.2
    if not np.any(good):
        return None
    dirs = dirs[good] / length[good, None]
    a = a[good]
    normals = np.stack([-dirs[:, 1], dirs[:, 0]], 1)
    offs = np.einsum('ij,ij->i', normals, a)
    score = (np.abs(sample @ normals.T - offs) < p.wall_margin_m).sum(0)
    k = int(np.argmax(score))
    inl = np.abs(xy @ normals[k] - offs[k]) < p.wall_margin_m
    if inl.sum() < p.wall_min_fraction * n_all:
        return None
    # the wall is the longest contiguous run of inliers along the line (gaps < wall_max_gap_m):
    # separate objects that happen to be aligned (two tubes) do not make a wall
    idx = np.flatnonzero(inl)
    along = xy[idx] @ dirs[k]
    order = np.argsort(along)
    a_sorted = along[order]
    breaks = np.flatnonzero(np.diff(a_sorted) > p.wall_max_gap_m)
    starts = np.concatenate([[0], breaks + 1])
    ends = np.concatenate([breaks, [len(a_sorted) - 1]])
    j = int(np.argmax(a_sorted[ends] - a_sorted[starts]))
    if a_sorted[ends[j]] - a_sorted[starts[j]] < p.wall_min_width_m:
        return None
    run = np.zeros(n_all, bool)
    run[idx[order[starts[j]:ends[j] + 1]]] = True
    if run.sum() < p.wall_min_fraction * n_all:
        return None
    return run


def _fit_circle(xy: np.ndarray):
    """Algebraic (Kasa) circle fit; return (centre (2,), radius) or None."""
    if len(xy) < 5:
        return None
    A = np.column_stack([xy, np.ones(len(xy))])
    rhs = (xy ** 2).sum(1)
    sol, *_ = np.linalg.lstsq(A, rhs, rcond=None)
    centre = 0.5 * sol[:2]
    r2 = sol[2] + centre @ centre
    if not np.isfinite(r2) or r2 <= 0:
        return None
    return centre, float(np.sqrt(r2))


def detect_obstacle(depth: np.ndarray, K: np.ndarray, T_base_cam: np.ndarray,
                    params: DepthObstacleParams = DepthObstacleParams()) -> ObstacleObservation:
    """
    Detect the nearest obstacle in ``depth`` (h, w) float32 metres; see the module docstring.

    ``K`` (3, 3) and ``T_base_cam`` (4, 4) are caller inputs: malformed ones raise
    ``InvalidInputError``. Depth data problems return ``ObstacleStatus.INVALID_INPUT`` with a
    reason, never an exception.
    """
    K = validate_intrinsics(K)
    T_base_cam = validate_pose(T_base_cam, 'T_base_cam')
    p = params
    if not isinstance(depth, np.ndarray) or depth.ndim != 2 or depth.size == 0:
        shape = getattr(depth, 'shape', None)
        return ObstacleObservation(ObstacleStatus.INVALID_INPUT,
                                   reason=f'depth must be a non-empty (h, w) array, got {shape}')
    if depth.dtype not in (np.float32, np.float64):
        return ObstacleObservation(ObstacleStatus.INVALID_INPUT,
                                   reason=f'depth encoding must be float32 metres, got '
                                          f'{depth.dtype}')
    h, w = depth.shape
    s = p.stride_px
    d = depth[::s, ::s].astype(np.float64)
    vv, uu = np.mgrid[0:h:s, 0:w:s]
    with np.errstate(invalid='ignore'):
        valid = np.isfinite(d) & (d > 0)
    if valid.mean() < p.min_valid_fraction:
        return ObstacleObservation(ObstacleStatus.INVALID_INPUT,
                                   reason=f'depth has {100 * valid.mean():.2f} % valid returns '
                                          f'(NaN/0 elsewhere)')
    z = d[valid]
    u, v = uu[valid].astype(np.float64), vv[valid].astype(np.float64)
    x_n = (u - K[0, 2]) / K[0, 0]
    y_n = (v - K[1, 2]) / K[1, 1]
    rng_m = z * np.sqrt(x_n * x_n + y_n * y_n + 1.0)
    keep = (rng_m >= p.min_range_m) & (rng_m <= p.max_range_m)
    if not np.any(keep):
        return ObstacleObservation(ObstacleStatus.NOT_VISIBLE, reason='no return within range')
    z, u, v, x_n, y_n = z[keep], u[keep], v[keep], x_n[keep], y_n[keep]
    P_cam = np.column_stack([x_n * z, y_n * z, z])
    P = P_cam @ T_base_cam[:3, :3].T + T_base_cam[:3, 3]
    rng = np.random.default_rng(p.seed)
    height = P[:, 2]
    if p.floor_method == 'ransac':
        plane = _ransac_floor(P, p, rng)
        if plane is not None:
            height = P @ plane[:3] + plane[3]
    above = (height > p.floor_margin_m) & (height < p.max_height_m)
    P, u, v, height = P[above], u[above], v[above], height[above]
    if len(P) < p.min_points:
        return ObstacleObservation(ObstacleStatus.NOT_VISIBLE,
                                   reason='nothing above the floor in the field of view')
    xy = P[:, :2]
    if p.wall_removal:
        for _ in range(p.max_walls):
            inl = _ransac_wall(xy, p, rng)
            if inl is None:
                break
            xy, u, v, height = xy[~inl], u[~inl], v[~inl], height[~inl]
    if len(xy) < p.min_points:
        return ObstacleObservation(ObstacleStatus.NOT_VISIBLE,
                                   reason='only floor and walls in the field of view')
    return _nearest_cluster(xy, u, v, height, (w, h), p)


def _nearest_cluster(xy, u, v, height, size, p: DepthObstacleParams) -> ObstacleObservation:
    """Group points on a ground grid and describe the nearest large-enough component."""
    lo = xy.min(0) - p.cell_m
    cells = np.floor((xy - lo) / p.cell_m).astype(np.int64)
    shape = cells.max(0) + 2
    occ = np.zeros((int(shape[1]), int(shape[0])), np.uint8)
    occ[cells[:, 1], cells[:, 0]] = 1
    n_lab, labels = cv2.connectedComponents(occ, connectivity=8)
    lab = labels[cells[:, 1], cells[:, 0]]
    counts = np.bincount(lab, minlength=n_lab)
    dist = np.linalg.norm(xy, axis=1)
    best, best_d = -1, np.inf
    for k in range(1, n_lab):
        if counts[k] < p.min_points:
            continue
        dk = dist[lab == k].min()
        if dk < best_d:
            best, best_d = k, dk
    if best < 0:
        return ObstacleObservation(ObstacleStatus.NOT_VISIBLE,
                                   reason=f'no cluster of >= {p.min_points} points')
    m = lab == best
    q = xy[m]
    dq = dist[m]
    # robust nearest point: the 2nd percentile of the distances (the minimum of noisy depth
    # samples is biased toward the robot)
    k_near = int(np.argsort(dq)[int(0.02 * (len(dq) - 1))])
    nearest, best_d = q[k_near], float(dq[k_near])
    radius = float('nan')
    centre = q.mean(0)
    hm = height[m]
    side = hm < hm.max() - p.top_exclusion_m  # lateral surface only: a top face is inside
    fit = _fit_circle(q[side] if side.sum() >= 5 else q)
    if fit is not None:
        c, r = fit
        # consistent: radius plausible and the centre behind the visible surface
        if r <= p.max_radius_m and np.linalg.norm(c) - r >= 0.5 * best_d:
            centre, radius = c, r
            # the fitted circle gives the nearest surface point of a tube without noise bias
            best_d = float(np.linalg.norm(c) - r)
            nearest = c * (best_d / max(np.linalg.norm(c), 1e-9))
    bearing = centre / max(np.linalg.norm(centre), 1e-9)
    across = q @ np.array([-bearing[1], bearing[0]])
    w, h = size
    b = p.border_px + p.stride_px
    truncated = bool(np.any((u[m] < b) | (u[m] > w - 1 - b) | (v[m] < b) | (v[m] > h - 1 - b)))
    return ObstacleObservation(ObstacleStatus.VISIBLE, position_base=_frozen(centre),
                               nearest_base=_frozen(nearest), distance_m=float(best_d),
                               radius_m=radius, width_m=float(across.max() - across.min()),
                               height_m=float(hm.max()), n_points=int(m.sum()),
                               truncated=truncated)


def point_in_view(p_base, K: np.ndarray, size, T_base_cam: np.ndarray,
                  min_range_m: float = 0.5, max_range_m: float = 3.5,
                  margin_px: float = 10.0) -> bool:
    """
    Return True when the base-frame point ``p_base`` is seen by the depth camera.

    ``p_base``: (2,) on the floor or (3,). Seen = projects inside the image (``size`` = (w, h),
    ``margin_px`` inside the border) within the sensor's range [min_range_m, max_range_m].
    """
    q = np.zeros(3)
    pb = np.asarray(p_base, np.float64).ravel()
    q[:len(pb)] = pb[:3]
    T_cam_base = np.linalg.inv(T_base_cam)
    X = T_cam_base[:3, :3] @ q + T_cam_base[:3, 3]
    if X[2] <= 1e-6:
        return False
    r = float(np.linalg.norm(X))
    if not min_range_m <= r <= max_range_m:
        return False
    u = K[0, 0] * X[0] / X[2] + K[0, 2]
    v = K[1, 1] * X[1] / X[2] + K[1, 2]
    w, h = size
    return bool(margin_px <= u <= w - 1 - margin_px and margin_px <= v <= h - 1 - margin_px)
