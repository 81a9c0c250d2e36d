"""
Eye-to-hand vision: the robot's dot pattern and the obstacle, seen by the fixed camera.

In the paper's eye-to-hand experiments (§5.2.1, Fig. 8) a fixed camera observes a pattern of
dots carried by the robot; the position-based scheme uses the homography between the current
and the desired pattern images (eq. (15)). This module gives:

* ``detect_dots``: the dot centres of ``humanoid_vs_ros.sim.texture.dot_pattern(rows, cols)``,
  ordered like the pattern (row-major, dot (i, j) at index i * cols + j), with
  ``cv2.findCirclesGrid`` (symmetric grid, clustering first as it copes with small dots and
  extra blobs, ``cv2.SimpleBlobDetector``) and, when the grid
  search fails, plain blob detection assigned to a reference layout (Hungarian assignment).
  A symmetric grid is ambiguous under a 180 degree rotation (and a square one under 90 degree
  turns): the ordering closest to ``reference_px`` (the previous frame's detection or the
  desired image's) is chosen; without a reference, the non-mirrored ordering whose first dot is
  nearest the image origin.
* ``pattern_homography``: G from the desired pattern image to the current one (core API
  convention, p_cur ~ G p_des), the 8-parameter least-squares fit of eq. (15);
  ``planar_pattern_homography``: the same G constrained to a pattern that moves parallel to the
  floor (a similarity in the floor-parallel view, 4 parameters), ``homography_model: planar``.
  Decision: ``planar`` for a robot walking on the floor; the 8-parameter fit's tilt noise
  becomes centimetres of translation (docs/decisions.md).
* ``pixels_to_ground``: rays through pixels intersected with a horizontal plane, giving the
  robot's and the obstacle's ground positions from the fixed camera's K and pose.
* ``detect_color_obstacle``: the obstacle as the largest blob of a colour range, located on the
  ground plane.
* :class:`DotPatternTracker`: the eye-to-hand tracker, G from the desired dot image to the
  current one frame after frame. Decision: each frame's dots are ordered against the previous
  frame's detection; at the first frame and after a loss by the grid directions of the desired
  dots, which pairs the right dots while the pattern's in-image orientation is within +-90
  degrees of the desired one. The desired image itself (no reference) takes the canonical
  ordering: upright, its first dot nearest the image origin. An ordering is
  accepted only with no two dots nearly coinciding, every dot within ``max_grid_residual`` of
  the homography of the pattern's layout fitted to them, and none farther than
  ``max_dot_shift`` dot spacings from the previous frame's (else the blob assignment is tried,
  else the frame has no pattern).
"""

from dataclasses import dataclass
import enum
from typing import Optional, Sequence, Tuple

import cv2
from humanoid_vs_ros.errors import InvalidInputError, InvalidParameterError
from humanoid_vs_ros.vision import features as ft
from humanoid_vs_ros.vision.checks import gray_from_image, validate_intrinsics, validate_pose
from humanoid_vs_ros.vision.results import bad_input, FrameResult, Level
import numpy as np
from scipy.optimize import linear_sum_assignment


#: ``homography_model`` values: the 8-parameter least-squares G, or the planar-motion G.
HOMOGRAPHY_MODELS = ('projective', 'planar')


class DetectionStatus(enum.Enum):
    """Result of one fixed-camera detection."""

    OK = 'ok'
    NOT_FOUND = 'not_found'
    INVALID_INPUT = 'invalid_input'


@dataclass(frozen=True)
class DotPatternParams:
    """
    Dot pattern detection (``config/vision.yaml``, ``feature_tracker.dot_pattern``).

    ``max_dot_shift``: largest move of one dot from the reference, in dot spacings (the nearest
    neighbour distance in the reference), for an ordering to be accepted; ``max_grid_residual``:
    largest distance of a dot from the homography of the pattern's own layout fitted to all of
    them, in dot spacings; ``lost_after_frames``: consecutive frames without the pattern before
    :class:`DotPatternTracker` reports ``lost`` (before: ``reinitialising``, a missing frame).
    ``homography_model`` and ``plane_normal_camera``: :func:`planar_pattern_homography` (module
    docstring).
    """

    rows: int = 3
    cols: int = 4
    min_area_px: float = 12.0
    max_area_px: float = 20000.0
    min_circularity: float = 0.6
    min_contrast: float = 1.0
    max_reference_error_px: float = 80.0
    max_dot_shift: float = 2.0
    max_grid_residual: float = 0.1
    lost_after_frames: int = 3
    homography_model: str = 'planar'
    plane_normal_camera: Tuple[float, float, float] = (0.0, 0.0, 1.0)

    def __post_init__(self):
        """Validate ranges; raise InvalidParameterError naming the parameter."""
        if self.homography_model not in HOMOGRAPHY_MODELS:
            raise InvalidParameterError(
                f'homography_model must be one of {HOMOGRAPHY_MODELS}, got '
                f'{self.homography_model!r}')
        n = np.asarray(self.plane_normal_camera, np.float64)
        if n.shape != (3,) or not np.all(np.isfinite(n)) or not np.linalg.norm(n) > 0.0:
            raise InvalidParameterError('plane_normal_camera must be 3 finite values, not all '
                                        f'0, got {self.plane_normal_camera!r}')
        if not 0.0 < self.max_dot_shift <= 5.0:
            raise InvalidParameterError(
                f'max_dot_shift must be in (0, 5] dot spacings, got {self.max_dot_shift}')
        if not 0.0 < self.max_grid_residual <= 1.0:
            raise InvalidParameterError('max_grid_residual must be in (0, 1] dot spacings, got '
                                        f'{self.max_grid_residual}')
        if self.lost_after_frames < 1:
            raise InvalidParameterError(
                f'lost_after_frames must be >= 1, got {self.lost_after_frames}')
        if self.rows < 2 or self.cols < 2:
            raise InvalidParameterError(
                f'rows and cols must be >= 2, got {self.rows}, {self.cols}')
        if not 0 < self.min_area_px < self.max_area_px:
            raise InvalidParameterError('min_area_px must be in (0, max_area_px)')
        if not 0.0 <= self.min_circularity < 1.0:
            raise InvalidParameterError(
                f'min_circularity must be in [0, 1), got {self.min_circularity}')
        if self.max_reference_error_px <= 0:
            raise InvalidParameterError('max_reference_error_px must be > 0')


@dataclass(frozen=True)
class DotDetection:
    """Ordered dot centres ``points_px`` (rows * cols, 2) or None, with status and reason."""

    status: DetectionStatus
    points_px: Optional[np.ndarray] = None
    reason: str = ''

    @property
    def ok(self) -> bool:
        """Return True when all dots were found and ordered."""
        return self.status is DetectionStatus.OK


def pattern_layout(rows: int = 3, cols: int = 4, pitch_px: int = 60,
                   margin_px: int = 40) -> np.ndarray:
    """Dot centres of ``texture.dot_pattern`` in its own pixels, (rows * cols, 2), row-major."""
    i, j = np.mgrid[0:rows, 0:cols]
    return np.column_stack([margin_px + j.ravel() * pitch_px,
                            margin_px + i.ravel() * pitch_px]).astype(np.float64)


def _blob_detector(p: DotPatternParams):
    """Return a SimpleBlobDetector for dark, round dots."""
    bp = cv2.SimpleBlobDetector_Params()
    # thresholds below mid-grey only: at high thresholds the blurred gaps between neighbouring
    # dots fall below the threshold and groups of dots merge into one round blob
    bp.minThreshold = 30
    bp.maxThreshold = 150
    bp.thresholdStep = 15
    bp.minDistBetweenBlobs = 3.0  # dots of a distant pattern are ~10 px apart
    bp.filterByColor = True
    bp.blobColor = 0
    bp.filterByArea = True
    bp.minArea = p.min_area_px
    bp.maxArea = p.max_area_px
    bp.filterByCircularity = True
    bp.minCircularity = p.min_circularity
    bp.filterByConvexity = True
    bp.minConvexity = 0.85
    bp.filterByInertia = True
    bp.minInertiaRatio = 0.3  # rejects two neighbouring dots merged into one blob
    return cv2.SimpleBlobDetector_create(bp)


def _orderings(grid: np.ndarray) -> list:
    """Candidate orderings of a (rows, cols, 2) grid: identity, flips, 180 deg (and 90s)."""
    rows, cols = grid.shape[:2]
    cands = [grid, grid[::-1, ::-1], grid[::-1, :], grid[:, ::-1]]
    if rows == cols:
        t = grid.transpose(1, 0, 2)
        cands += [t, t[::-1, ::-1], t[::-1, :], t[:, ::-1]]
    return [c.reshape(-1, 2) for c in cands]


def _signed_area(pts: np.ndarray, rows: int, cols: int) -> float:
    """Orientation of the ordered grid: cross product of its row and column directions."""
    g = pts.reshape(rows, cols, 2)
    a = g[0, -1] - g[0, 0]
    b = g[-1, 0] - g[0, 0]
    return float(a[0] * b[1] - a[1] * b[0])


def detect_dots(image: np.ndarray, params: DotPatternParams = DotPatternParams(),
                reference_px: Optional[np.ndarray] = None,
                orientation_px: Optional[np.ndarray] = None) -> DotDetection:
    """
    Find and order the dot pattern in ``image`` ((h, w) or (h, w, 3) uint8); never raises.

    ``reference_px`` (rows * cols, 2): expected ordered positions (previous detection or the
    desired image) used to resolve the symmetric-grid ambiguity and the blob fallback.
    Without it, ``orientation_px`` (rows * cols, 2, e.g. the desired dots) resolves the ambiguity
    by the grid's directions alone: the ordering of the same handedness whose row and column
    directions are nearest the reference's (right while the pattern turned by less than 90
    degrees in the image). Without either, the canonical ordering (module docstring).
    """
    p = params
    gray, reason = gray_from_image(image, None, p.min_contrast)
    if gray is None:
        return DotDetection(DetectionStatus.INVALID_INPUT, reason=reason)
    n = p.rows * p.cols
    ref = _ordered_points(reference_px, n, 'reference_px')
    orient = _ordered_points(orientation_px, n, 'orientation_px')
    det = _blob_detector(p)
    found, centres = False, None
    for flags in (cv2.CALIB_CB_SYMMETRIC_GRID | cv2.CALIB_CB_CLUSTERING,
                  cv2.CALIB_CB_SYMMETRIC_GRID):
        try:
            found, centres = cv2.findCirclesGrid(gray, (p.cols, p.rows), flags=flags,
                                                 blobDetector=det)
        except cv2.error:
            found, centres = False, None
        if found:
            break
    if found and centres is not None and len(centres) == n:
        pts = refine_centres(gray, centres.reshape(-1, 2))
        if _well_formed(pts, p):
            cands = _orderings(pts.reshape(p.rows, p.cols, 2))
            if ref is not None:
                errs = [np.sqrt(np.mean(np.sum((c - ref) ** 2, 1))) for c in cands]
                k = int(np.argmin(errs))
                if errs[k] > p.max_reference_error_px:
                    return DotDetection(DetectionStatus.NOT_FOUND,
                                        reason=f'pattern {errs[k]:.1f} px from the reference')
                if _max_shift(cands[k], ref) <= p.max_dot_shift:
                    return DotDetection(DetectionStatus.OK, _ro(cands[k]))
            elif orient is not None:
                return DotDetection(DetectionStatus.OK,
                                    _ro(_nearest_orientation(cands, orient, p.rows, p.cols)))
            else:
                upright = [c for c in cands if _signed_area(c, p.rows, p.cols) > 0] or cands
                best = min(upright, key=lambda c: float(c[0, 0] + c[0, 1]))
                return DotDetection(DetectionStatus.OK, _ro(best))
    if ref is None:
        return DotDetection(DetectionStatus.NOT_FOUND, reason='grid not found (no reference)')
    kps = det.detect(gray)
    if len(kps) < n:
        return DotDetection(DetectionStatus.NOT_FOUND,
                            reason=f'{len(kps)} blobs found, pattern has {n}')
    blobs = np.array([k.pt for k in kps], np.float64)
    cost = np.linalg.norm(ref[:, None, :] - blobs[None, :, :], axis=2)
    r_idx, c_idx = linear_sum_assignment(cost)
    if cost[r_idx, c_idx].max() > p.max_reference_error_px:
        return DotDetection(DetectionStatus.NOT_FOUND, reason='blobs do not match the reference')
    pts = np.empty((n, 2))
    pts[r_idx] = blobs[c_idx]
    pts = refine_centres(gray, pts)
    if not _well_formed(pts, p) or _max_shift(pts, ref) > p.max_dot_shift:
        return DotDetection(DetectionStatus.NOT_FOUND,
                            reason='blobs do not form the pattern near the reference')
    return DotDetection(DetectionStatus.OK, _ro(pts))


def _ordered_points(points, n: int, name: str) -> Optional[np.ndarray]:
    """Return ``points`` as a finite (n, 2) float array, None for None; else raise."""
    if points is None:
        return None
    a = np.asarray(points, np.float64)
    if a.shape != (n, 2) or not np.all(np.isfinite(a)):
        raise InvalidInputError(f'{name} must be finite ({n}, 2), got {a.shape}')
    return a


def _directions(pts: np.ndarray, rows: int, cols: int) -> tuple:
    """Return the unit mean row (along j) and column (along i) directions of an ordered grid."""
    g = pts.reshape(rows, cols, 2)
    a = (g[:, -1] - g[:, 0]).mean(axis=0)
    b = (g[-1, :] - g[0, :]).mean(axis=0)
    return a / np.linalg.norm(a), b / np.linalg.norm(b)


def _nearest_orientation(cands: list, orient: np.ndarray, rows: int, cols: int) -> np.ndarray:
    """
    Return the candidate ordering whose grid directions are nearest those of ``orient``.

    Decision: among the orderings of the reference's handedness, the largest sum of the cosines
    of the row and the column directions. The earlier rule (the first dot nearest the image
    origin) took the 180-degree turned ordering when the grid's diagonal lay along the image's
    anti-diagonal: from the fixed camera, a robot started 0.2 rad off the goal's heading walked
    away from the goal.
    """
    side = np.sign(_signed_area(orient, rows, cols))
    same = [c for c in cands if np.sign(_signed_area(c, rows, cols)) == side] or cands
    a_ref, b_ref = _directions(orient, rows, cols)

    def score(c):
        a, b = _directions(c, rows, cols)
        return float(a @ a_ref + b @ b_ref)
    return max(same, key=score)


def _nearest_distances(pts: np.ndarray) -> np.ndarray:
    """Distance of each point (N, 2) to its nearest other point (N,)."""
    dist = np.linalg.norm(pts[:, None] - pts[None], axis=2)
    np.fill_diagonal(dist, np.inf)
    return dist.min(axis=1)


def _well_formed(pts: np.ndarray, p: DotPatternParams) -> bool:
    """
    Return True when the ordered dot centres (N, 2) are the image of the pattern's grid.

    Decisions: no dot nearer its neighbour than half the median neighbour distance, and no dot
    farther than ``max_grid_residual`` dot spacings from the least-squares homography of the
    pattern's layout (:func:`pattern_layout`) to them. Seen from 2.4 m, the grid search and the
    blob fallback sometimes returned a grid with one blob twice, or the robot's head next to the
    pattern in place of a dot (the ordering then up to 3 spacings off); measured over 1,600
    walking frames: correct grids <= 0.011 spacings from the fit, those >= 0.7.
    """
    nn = _nearest_distances(pts)
    spacing = float(np.median(nn))
    if not (np.all(np.isfinite(pts)) and nn.min() >= 0.5 * spacing):
        return False
    layout = pattern_layout(p.rows, p.cols)
    G, _ = cv2.findHomography(layout, pts, 0)
    if G is None or not np.all(np.isfinite(G)):
        return False
    fit = ft.transfer(G, layout)
    return bool(np.max(np.linalg.norm(fit - pts, axis=1)) <= p.max_grid_residual * spacing)


def _max_shift(pts: np.ndarray, ref: np.ndarray) -> float:
    """Largest distance of an ordered dot (N, 2) from its reference (N, 2), in dot spacings."""
    return float(np.max(np.linalg.norm(pts - ref, axis=1)) / np.min(_nearest_distances(ref)))


def refine_centres(gray: np.ndarray, points_px: np.ndarray) -> np.ndarray:
    """
    Refine dot centres (N, 2) to the darkness-weighted centroid of each dot.

    Around each dot, a window of radius 0.45 x the distance to its nearest neighbour is
    thresholded at mid-level between its darkest and brightest pixel; the centre is the
    centroid, weighted by (threshold - intensity), of the dark component under the dot. This
    removes the bias of the blob detector's multi-threshold average (neighbouring dots merging
    at some thresholds). Points whose window is degenerate are returned unchanged.
    """
    pts = np.asarray(points_px, np.float64).copy()
    if len(pts) < 2:
        return pts
    dist = np.linalg.norm(pts[:, None] - pts[None], axis=2)
    np.fill_diagonal(dist, np.inf)
    h, w = gray.shape
    for _ in range(2):
        for k in range(len(pts)):
            pts[k] = _dark_centroid(gray, pts[k], max(2.0, 0.45 * dist[k].min()), w, h)
    return pts


def _dark_centroid(gray, pt, r, w, h):
    """Darkness-weighted centroid of the dark component nearest ``pt`` in a window of radius r."""
    x, y = pt
    x0, x1 = int(max(0, np.floor(x - r))), int(min(w, np.ceil(x + r) + 1))
    y0, y1 = int(max(0, np.floor(y - r))), int(min(h, np.ceil(y + r) + 1))
    roi = gray[y0:y1, x0:x1].astype(np.float64)
    if roi.size < 9 or roi.max() - roi.min() < 10:
        return pt
    thr = 0.5 * (roi.max() + roi.min())
    n, lab = cv2.connectedComponents((roi < thr).astype(np.uint8), connectivity=8)
    if n <= 1:
        return pt
    yy, xx = np.mgrid[y0:y1, x0:x1]
    d2 = (xx - x) ** 2 + (yy - y) ** 2
    best = min(range(1, n), key=lambda c: d2[lab == c].min())
    wgt = np.where(lab == best, thr - roi, 0.0)
    total = wgt.sum()
    if total <= 0:
        return pt
    return np.array([(wgt * xx).sum() / total, (wgt * yy).sum() / total])


def pattern_homography(desired_px: np.ndarray, current_px: np.ndarray) -> Optional[np.ndarray]:
    """
    Least-squares homography G (3, 3), p_cur ~ G p_des, G[2, 2] = 1; None when degenerate.

    ``desired_px``, ``current_px``: ordered (N, 2) dot centres, N >= 4.
    """
    a = np.asarray(desired_px, np.float64)
    b = np.asarray(current_px, np.float64)
    if a.shape != b.shape or a.ndim != 2 or a.shape[1] != 2 or len(a) < 4:
        raise InvalidInputError(f'need two (N >= 4, 2) point sets, got {a.shape} and {b.shape}')
    G, _ = cv2.findHomography(a, b, 0)
    if G is None or not np.all(np.isfinite(G)) or abs(G[2, 2]) < 1e-12:
        return None
    return G / G[2, 2]


def planar_pattern_homography(desired_px: np.ndarray, current_px: np.ndarray, K: np.ndarray,
                              normal_camera=(0.0, 0.0, 1.0)) -> Optional[np.ndarray]:
    """
    Homography G (3, 3), p_cur ~ G p_des, G[2, 2] = 1, of a pattern moving parallel to a plane.

    Beyond the paper's 8-parameter G (eq. (15) from the dots alone): the pattern rides on a robot
    walking on flat ground, so between the desired and the current view it turns about the plane
    normal ``normal_camera`` (3,) (in the camera frame; the floor's, any length) and translates:
    X_cur = R_n(psi) X_des + t. In a virtual camera turned by R_v (R_v n = z, the least rotation)
    both pattern images are then related by a similarity m_cur = s R(psi) m_des + c (4
    parameters; s = d / (d + n^T t) takes a height change), fitted in closed form (least squares
    over the dots, Umeyama without reflection); G = K R_v^T S R_v K^-1. Decision: from 2.4 m the
    12-dot pattern spans ~30 px, and its tilt (the perspective part of the 8-parameter G) is
    measured to +-0.05-0.1 rad, which the decomposition turned into a translation error of the
    displacement of distance x tilt (the pattern centre ~2 m from the camera); the similarity has
    no tilt to get wrong. ``desired_px``, ``current_px``: ordered (N, 2) dot centres, N >= 2;
    ``K`` (3, 3). None when degenerate (coincident desired dots).
    """
    a = np.asarray(desired_px, np.float64)
    b = np.asarray(current_px, np.float64)
    if a.shape != b.shape or a.ndim != 2 or a.shape[1] != 2 or len(a) < 2:
        raise InvalidInputError(f'need two (N >= 2, 2) point sets, got {a.shape} and {b.shape}')
    K = validate_intrinsics(K)
    R_v = _rotation_to_z(np.asarray(normal_camera, np.float64))
    Kv = K @ R_v.T
    za, zb = (_virtual_normalized(x, np.linalg.inv(Kv)) for x in (a, b))
    ma, mb = za.mean(), zb.mean()
    da, db = za - ma, zb - mb
    den = float(np.real(np.vdot(da, da)))
    if not den > 1e-18:
        return None
    z = np.vdot(da, db) / den          # s e^{i psi}
    c = mb - z * ma
    S = np.array([[z.real, -z.imag, c.real], [z.imag, z.real, c.imag], [0.0, 0.0, 1.0]])
    G = Kv @ S @ np.linalg.inv(Kv)
    if not np.all(np.isfinite(G)) or abs(G[2, 2]) < 1e-12:
        return None
    return G / G[2, 2]


def _rotation_to_z(n: np.ndarray) -> np.ndarray:
    """Least rotation R (3, 3) with R n / |n| = z (Rodrigues; n = -z: a half turn about x)."""
    n = n / np.linalg.norm(n)
    z = np.array([0.0, 0.0, 1.0])
    v, c = np.cross(n, z), float(n @ z)
    if c < -1.0 + 1e-12:
        return np.diag([1.0, -1.0, -1.0])
    vx = np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])
    return np.eye(3) + vx + vx @ vx / (1.0 + c)


def _virtual_normalized(px: np.ndarray, Kv_inv: np.ndarray) -> np.ndarray:
    """Pixels (N, 2) as complex normalized coordinates x + i y of the virtual camera (N,)."""
    m = np.column_stack([px, np.ones(len(px))]) @ Kv_inv.T
    return m[:, 0] / m[:, 2] + 1j * m[:, 1] / m[:, 2]


def pixels_to_ground(points_px: np.ndarray, K: np.ndarray, T_world_cam: np.ndarray,
                     plane_height_m: float = 0.0) -> Tuple[np.ndarray, np.ndarray]:
    """
    Intersect the rays through ``points_px`` (N, 2) with the plane z = ``plane_height_m``.

    Returns ``(xy_world (N, 2), ok (N,) bool)``; rows with ``ok`` False (ray parallel to or
    pointing away from the plane) are zero.
    """
    K = validate_intrinsics(K)
    T = validate_pose(T_world_cam, 'T_world_cam')
    uv = np.asarray(points_px, np.float64).reshape(-1, 2)
    rays = np.column_stack([(uv[:, 0] - K[0, 2]) / K[0, 0], (uv[:, 1] - K[1, 2]) / K[1, 1],
                            np.ones(len(uv))]) @ T[:3, :3].T
    o = T[:3, 3]
    with np.errstate(divide='ignore', invalid='ignore'):
        s = (plane_height_m - o[2]) / rays[:, 2]
    ok = np.isfinite(s) & (s > 0)
    xy = np.zeros((len(uv), 2))
    xy[ok] = o[:2] + s[ok, None] * rays[ok, :2]
    return xy, ok


@dataclass(frozen=True)
class RobotOnGround:
    """Robot position (x, y) (2,) and yaw (rad) in the world frame from the dot pattern."""

    position_world: np.ndarray
    yaw: float


def robot_on_ground(detection: DotDetection, K: np.ndarray, T_world_cam: np.ndarray,
                    pattern_height_m: float, rows: int = 3,
                    cols: int = 4) -> Optional[RobotOnGround]:
    """
    Pattern centre and heading on the ground from a detection of a horizontal dot pattern.

    The pattern is assumed horizontal at ``pattern_height_m``, centred on the robot, its columns
    (index j) pointing along the robot's x axis. None when the detection failed.
    """
    if not detection.ok:
        return None
    xy, ok = pixels_to_ground(detection.points_px, K, T_world_cam, pattern_height_m)
    if not np.all(ok):
        return None
    g = xy.reshape(rows, cols, 2)
    heading = (g[:, -1] - g[:, 0]).mean(0)
    return RobotOnGround(_ro(xy.mean(0)), float(np.arctan2(heading[1], heading[0])))


@dataclass(frozen=True)
class FixedObstacleParams:
    """Coloured obstacle seen by the fixed camera (``obstacle_detector.eye_to_hand``)."""

    hsv_low: Tuple[int, int, int] = (0, 120, 70)
    hsv_high: Tuple[int, int, int] = (10, 255, 255)
    hsv_low2: Tuple[int, int, int] = (170, 120, 70)
    hsv_high2: Tuple[int, int, int] = (180, 255, 255)
    min_area_px: float = 30.0
    centroid_height_m: float = 0.0

    def __post_init__(self):
        """Validate ranges; raise InvalidParameterError naming the parameter."""
        for name in ('hsv_low', 'hsv_high', 'hsv_low2', 'hsv_high2'):
            v = getattr(self, name)
            if len(v) != 3 or not all(0 <= c <= 255 for c in v):
                raise InvalidParameterError(f'{name} must be 3 values in [0, 255], got {v}')
        if self.min_area_px <= 0:
            raise InvalidParameterError(f'min_area_px must be > 0, got {self.min_area_px}')


@dataclass(frozen=True)
class FixedObstacle:
    """Obstacle ground position ``position_world`` (2,) or None, image centroid, status."""

    status: DetectionStatus
    position_world: Optional[np.ndarray] = None
    centroid_px: Optional[np.ndarray] = None
    area_px: float = 0.0
    reason: str = ''


def detect_color_obstacle(image_rgb: np.ndarray, K: np.ndarray, T_world_cam: np.ndarray,
                          params: FixedObstacleParams = FixedObstacleParams()) -> FixedObstacle:
    """
    Locate the obstacle as the largest blob within the HSV ranges of ``image_rgb``.

    The blob centroid's ray is intersected with the plane z = ``centroid_height_m`` (the height
    of the obstacle part seen by the camera; 0 for a marker on the floor). Data problems return
    a status; K and the pose are validated (``InvalidInputError``).
    """
    K = validate_intrinsics(K)
    validate_pose(T_world_cam, 'T_world_cam')
    p = params
    if (not isinstance(image_rgb, np.ndarray) or image_rgb.dtype != np.uint8
            or image_rgb.ndim != 3 or image_rgb.shape[2] != 3 or image_rgb.size == 0):
        return FixedObstacle(DetectionStatus.INVALID_INPUT,
                             reason='image must be (h, w, 3) RGB uint8, got '
                                    f'{getattr(image_rgb, "shape", None)} '
                                    f'{getattr(image_rgb, "dtype", None)}')
    hsv = cv2.cvtColor(image_rgb, cv2.COLOR_RGB2HSV)
    mask = cv2.inRange(hsv, _hsv(p.hsv_low), _hsv(p.hsv_high))
    mask |= cv2.inRange(hsv, _hsv(p.hsv_low2), _hsv(p.hsv_high2))
    n, labels, stats, cents = cv2.connectedComponentsWithStats(mask, connectivity=8)
    if n <= 1:
        return FixedObstacle(DetectionStatus.NOT_FOUND, reason='no pixel in the colour range')
    k = 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
    area = float(stats[k, cv2.CC_STAT_AREA])
    if area < p.min_area_px:
        return FixedObstacle(DetectionStatus.NOT_FOUND,
                             reason=f'largest blob {area:.0f} px < {p.min_area_px}')
    c = cents[k].astype(np.float64)
    xy, ok = pixels_to_ground(c[None], K, T_world_cam, p.centroid_height_m)
    if not ok[0]:
        return FixedObstacle(DetectionStatus.NOT_FOUND, centroid_px=_ro(c), area_px=area,
                             reason='centroid ray does not hit the ground plane')
    return FixedObstacle(DetectionStatus.OK, _ro(xy[0]), _ro(c), area)


def _hsv(v: Sequence[int]) -> np.ndarray:
    """HSV bound as uint8 array."""
    return np.array(v, np.uint8)


def _ro(a):
    """Read-only float64 copy."""
    a = np.array(a, np.float64)
    a.flags.writeable = False
    return a


class DotPatternTracker:
    """
    Eye-to-hand tracker: G from the desired dot image to the current one (module docstring).

    ``desired_px`` (rows * cols, 2): ordered desired dot centres (pixels). ``K`` (3, 3): the
    camera's intrinsics, needed by ``homography_model: planar``
    (:func:`planar_pattern_homography`). ``update(image)`` never raises on data; ``rms_px`` is
    the residual of G on all dots. Decision (as :class:`humanoid_vs_ros.vision.tracker.
    FeatureTracker`): a frame without the pattern is ``reinitialising`` (a missing frame, which
    the arbiter bridges by prediction) until ``lost_after_frames`` failures in a row, then
    ``lost``; a single rejected grid stopped the robot and re-anchored its TBG.
    """

    def __init__(self, desired_px: np.ndarray, params: DotPatternParams,
                 min_contrast: float, K: Optional[np.ndarray] = None) -> None:
        """Keep the desired dots; no previous detection yet."""
        n = params.rows * params.cols
        desired = np.asarray(desired_px, float)
        if desired.shape != (n, 2) or not np.all(np.isfinite(desired)):
            raise InvalidInputError(f'desired dots must be {n} finite (u, v) pairs, got '
                                    f'shape {desired.shape}')
        if params.homography_model == 'planar':
            if K is None:
                raise InvalidInputError('homography_model planar needs the intrinsics K')
            K = validate_intrinsics(K)
        self.desired_px = desired
        self.params = params
        self.min_contrast = min_contrast
        self.K = K
        self._previous = None
        self._fails = 0

    @classmethod
    def from_target_image(cls, image: np.ndarray, params: DotPatternParams,
                          min_contrast: float,
                          K: Optional[np.ndarray] = None) -> 'DotPatternTracker':
        """Detect the desired dots in the target image; InvalidInputError if not found."""
        det = detect_dots(image, params)
        if not det.ok:
            raise InvalidInputError(f'dot pattern not found in the target image: {det.reason}')
        return cls(det.points_px, params, min_contrast, K)

    def homography(self, current_px: np.ndarray) -> Optional[np.ndarray]:
        """Return G desired -> current (3, 3) of ordered dots (N, 2) with the model; or None."""
        if self.params.homography_model == 'planar':
            return planar_pattern_homography(self.desired_px, current_px, self.K,
                                             self.params.plane_normal_camera)
        return pattern_homography(self.desired_px, current_px)

    def _fail(self, reason: str) -> FrameResult:
        """No G this frame: ``reinitialising`` until ``lost_after_frames`` failures, then lost."""
        self._previous = None
        self._fails += 1
        state = 'lost' if self._fails >= self.params.lost_after_frames else 'reinitialising'
        return FrameResult(Level.WARN, state, reason=reason)

    def update(self, image: np.ndarray) -> FrameResult:
        """Detect the dots in ``image`` and return G desired -> current (or a status)."""
        gray, reason = gray_from_image(image, None, self.min_contrast)
        if gray is None:
            self._previous = None
            return bad_input(reason)
        det = detect_dots(gray, self.params, self._previous,
                          self.desired_px if self._previous is None else None)
        if not det.ok:
            return self._fail(f'dot pattern not found: {det.reason}')
        G = self.homography(det.points_px)
        if G is None:
            return self._fail('degenerate dot homography')
        self._previous = det.points_px
        self._fails = 0
        return FrameResult(Level.OK, 'ok', G=G, points_target=self.desired_px,
                           points_current=np.array(det.points_px),
                           rms_px=ft.reprojection_rms(G, self.desired_px, det.points_px))
