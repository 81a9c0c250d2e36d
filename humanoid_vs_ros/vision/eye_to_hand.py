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
  convention, p_cur ~ G p_des).
* ``pixels_to_ground``: rays through pixels intersected with a horizontal plane, giving the
  robot's and the obstacle's ground positions from the fixed camera's K and pose.
* ``detect_color_obstacle``: the obstacle as the largest blob of a colour range, located on the
  ground plane.
* :class:`DotPatternTracker`: the eye-to-hand tracker, G from the desired dot image to the
  current one frame after frame. Decision: each frame's dots are ordered against the previous
  frame's detection; at the first frame and after a loss without a reference (the canonical
  ordering, the same rule as for the desired image), which pairs the right dots while the
  pattern's in-image orientation is within +-90 degrees of the desired one.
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


class DetectionStatus(enum.Enum):
    """Result of one fixed-camera detection."""

    OK = 'ok'
    NOT_FOUND = 'not_found'
    INVALID_INPUT = 'invalid_input'


@dataclass(frozen=True)
class DotPatternParams:
    """Dot pattern detection (``config/vision.yaml``, ``feature_tracker.dot_pattern``)."""

    rows: int = 3
    cols: int = 4
    min_area_px: float = 12.0
    max_area_px: float = 20000.0
    min_circularity: float = 0.6
    min_contrast: float = 1.0
    max_reference_error_px: float = 80.0

    def __post_init__(self):
        """Validate ranges; raise InvalidParameterError naming the parameter."""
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
                reference_px: Optional[np.ndarray] = None) -> DotDetection:
    """
    Find and order the dot pattern in ``image`` ((h, w) or (h, w, 3) uint8); never raises.

    ``reference_px`` (rows * cols, 2): expected ordered positions (previous detection or the
    desired image) used to resolve the symmetric-grid ambiguity and the blob fallback.
    """
    p = params
    gray, reason = gray_from_image(image, None, p.min_contrast)
    if gray is None:
        return DotDetection(DetectionStatus.INVALID_INPUT, reason=reason)
    n = p.rows * p.cols
    ref = None
    if reference_px is not None:
        ref = np.asarray(reference_px, np.float64)
        if ref.shape != (n, 2) or not np.all(np.isfinite(ref)):
            raise InvalidInputError(f'reference_px must be finite ({n}, 2), got {ref.shape}')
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
        grid = refine_centres(gray, centres.reshape(-1, 2)).reshape(p.rows, p.cols, 2)
        cands = _orderings(grid)
        if ref is not None:
            errs = [np.sqrt(np.mean(np.sum((c - ref) ** 2, 1))) for c in cands]
            k = int(np.argmin(errs))
            if errs[k] > p.max_reference_error_px:
                return DotDetection(DetectionStatus.NOT_FOUND,
                                    reason=f'pattern {errs[k]:.1f} px from the reference')
            return DotDetection(DetectionStatus.OK, _ro(cands[k]))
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
    return DotDetection(DetectionStatus.OK, _ro(refine_centres(gray, pts)))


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

    ``desired_px`` (rows * cols, 2): ordered desired dot centres (pixels). ``update(image)``
    never raises on data; ``rms_px`` is the residual of the least-squares G on all dots.
    """

    def __init__(self, desired_px: np.ndarray, params: DotPatternParams,
                 min_contrast: float) -> None:
        """Keep the desired dots; no previous detection yet."""
        n = params.rows * params.cols
        desired = np.asarray(desired_px, float)
        if desired.shape != (n, 2) or not np.all(np.isfinite(desired)):
            raise InvalidInputError(f'desired dots must be {n} finite (u, v) pairs, got '
                                    f'shape {desired.shape}')
        self.desired_px = desired
        self.params = params
        self.min_contrast = min_contrast
        self._previous = None

    @classmethod
    def from_target_image(cls, image: np.ndarray, params: DotPatternParams,
                          min_contrast: float) -> 'DotPatternTracker':
        """Detect the desired dots in the target image; InvalidInputError if not found."""
        det = detect_dots(image, params)
        if not det.ok:
            raise InvalidInputError(f'dot pattern not found in the target image: {det.reason}')
        return cls(det.points_px, params, min_contrast)

    def update(self, image: np.ndarray) -> FrameResult:
        """Detect the dots in ``image`` and return G desired -> current (or a status)."""
        gray, reason = gray_from_image(image, None, self.min_contrast)
        if gray is None:
            self._previous = None
            return bad_input(reason)
        det = detect_dots(gray, self.params, self._previous)
        if not det.ok:
            self._previous = None
            return FrameResult(Level.WARN, 'lost', reason=f'dot pattern not found: {det.reason}')
        G = pattern_homography(self.desired_px, det.points_px)
        if G is None:
            self._previous = None
            return FrameResult(Level.WARN, 'lost', reason='degenerate dot homography')
        self._previous = det.points_px
        return FrameResult(Level.OK, 'ok', G=G, points_target=self.desired_px,
                           points_current=np.array(det.points_px),
                           rms_px=ft.reprojection_rms(G, self.desired_px, det.points_px))
