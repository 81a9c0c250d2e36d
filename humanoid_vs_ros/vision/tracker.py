"""
Feature tracker of the paper's §5.1: the pixel homography from the target image to the current.

Pipeline (paper §5.1, details decided here):

1. Initialisation / re-initialisation against the target image: Shi-Tomasi corners
   (``goodFeaturesToTrack``), a SIFT descriptor at each corner (``SIFT.compute``), matching with
   Lowe's ratio test and a cross-check, robust homography (``findHomography`` with the estimator
   chosen by measurement, ``TrackerParams.ransac_method``). The matched current positions are
   then refined by Lucas-Kanade from the target image warped by that homography, so every
   tracked point starts at the exact image of its target corner.
2. Tracking: pyramidal Lucas-Kanade (``calcOpticalFlowPyrLK``) from the previous frame with a
   forward-backward consistency check, then a per-frame robust homography from the tracked
   points' *target* coordinates to their current positions: the link to the target is kept, so
   G always maps the target image to the current one (core API convention, p_cur ~ G p_ref).
3. Re-initialisation when the inliers fall below ``min_inliers`` or the homography is
   implausible: det of the normalized H outside [1/max_scale_change, max_scale_change] or
   negative, condition number above ``max_condition``, or the target image's corners jumping
   more than ``max_jump_px`` from the previous frame.

Status (``TrackStatus``) tells the consumer whether G is usable this frame:

* ``OK``: G valid (``reinitialised`` says whether it came from re-detection this frame);
* ``REINITIALISING``: no G this frame; tracks lost, re-detection against the target runs every
  frame; fewer than ``lost_after_frames`` consecutive failures;
* ``LOST``: no G for ``lost_after_frames`` frames or more, or the frame itself is unusable
  (wrong size or encoding, empty, all black): ``reason`` names the problem.

A homography is never fabricated: when the status is not ``OK``, ``G`` and ``H`` are None.
Brightness changes are removed before LK by local contrast normalization
(``checks.local_normalize``). Under partial occlusion the tracks thin out; when the inliers fall
below ``replenish_inliers`` a re-detection is attempted (at most every ``replenish_interval``
frames) and replaces the tracks when it finds more inliers.
"""

from dataclasses import dataclass, field
import enum
from typing import Optional, Tuple

import cv2
from humanoid_vs_ros.core.homography import normalize_homography
from humanoid_vs_ros.errors import DegenerateGeometryError, InvalidInputError
from humanoid_vs_ros.errors import InvalidParameterError
from humanoid_vs_ros.vision import features as ft
from humanoid_vs_ros.vision.checks import gray_from_image, local_normalize
from humanoid_vs_ros.vision.checks import validate_intrinsics
from humanoid_vs_ros.vision.results import bad_input, FrameResult, Level
import numpy as np


class TrackStatus(enum.Enum):
    """Per-frame tracker status (see the module docstring)."""

    OK = 'ok'
    REINITIALISING = 'reinitialising'
    LOST = 'lost'


def _positive(name, value, lo=0.0, strict=True):
    """Raise InvalidParameterError unless value > lo (or >= lo when not strict)."""
    if not np.isfinite(value) or (value <= lo if strict else value < lo):
        op = '>' if strict else '>='
        raise InvalidParameterError(f'{name} must be {op} {lo}, got {value}')


@dataclass(frozen=True)
class TrackerParams:
    """Tracker parameters (``config/vision.yaml``, node ``feature_tracker``), pixels."""

    image_width: int = 640
    image_height: int = 480
    min_contrast: float = 4.0
    ref_max_corners: int = 800
    max_corners: int = 500
    corner_quality: float = 0.01
    corner_min_distance_px: float = 7.0
    corner_block_size_px: int = 5
    sift_ref_sizes_px: Tuple[float, ...] = (3.0, 4.5, 6.75)
    sift_size_px: float = 4.5
    ratio: float = 0.8
    cross_check: bool = True
    ransac_method: str = 'USAC_ACCURATE'
    ransac_threshold_px: float = 2.5
    ransac_confidence: float = 0.999
    ransac_max_iters: int = 2000
    refine_after_match: bool = True
    lcn_window_px: int = 15
    lk_win_size_px: int = 15
    lk_max_level: int = 4
    lk_max_iters: int = 20
    lk_epsilon: float = 0.03
    fb_max_level: int = 1
    fb_threshold_px: float = 1.0
    track_ransac_threshold_px: float = 2.0
    min_inliers: int = 50
    replenish_inliers: int = 150
    replenish_interval: int = 6
    min_init_inliers: int = 30
    max_tracked: int = 250
    max_scale_change: float = 4.0
    max_condition: float = 8.0
    max_jump_px: float = 120.0
    lost_after_frames: int = 3

    def __post_init__(self):
        """Validate ranges; raise InvalidParameterError naming the parameter."""
        for name in ('image_width', 'image_height', 'ref_max_corners', 'max_corners',
                     'corner_block_size_px', 'ransac_max_iters', 'lk_win_size_px',
                     'lk_max_iters', 'max_tracked', 'lost_after_frames', 'replenish_interval'):
            _positive(name, getattr(self, name))
        for name in ('corner_min_distance_px', 'sift_size_px', 'ransac_threshold_px',
                     'lk_epsilon', 'fb_threshold_px', 'track_ransac_threshold_px',
                     'max_jump_px'):
            _positive(name, getattr(self, name))
        _positive('min_contrast', self.min_contrast, strict=False)
        _positive('lk_max_level', self.lk_max_level, strict=False)
        _positive('fb_max_level', self.fb_max_level, strict=False)
        if not 0.0 < self.corner_quality < 1.0:
            raise InvalidParameterError(
                f'corner_quality must be in (0, 1), got {self.corner_quality}')
        if not 0.0 < self.ratio <= 1.0:
            raise InvalidParameterError(f'ratio must be in (0, 1], got {self.ratio}')
        if not 0.0 < self.ransac_confidence < 1.0:
            raise InvalidParameterError(
                f'ransac_confidence must be in (0, 1), got {self.ransac_confidence}')
        if self.ransac_method not in ft.RANSAC_METHODS:
            raise InvalidParameterError(
                f'ransac_method must be one of {sorted(ft.RANSAC_METHODS)}, '
                f'got {self.ransac_method!r}')
        if len(self.sift_ref_sizes_px) < 1 or min(self.sift_ref_sizes_px) <= 0:
            raise InvalidParameterError('sift_ref_sizes_px must be a non-empty list of sizes > 0')
        if self.min_init_inliers < 4 or self.min_inliers < 4:
            raise InvalidParameterError('min_inliers and min_init_inliers must be >= 4')
        if self.max_scale_change <= 1.0:
            raise InvalidParameterError(
                f'max_scale_change must be > 1, got {self.max_scale_change}')
        if self.max_condition <= 1.0:
            raise InvalidParameterError(f'max_condition must be > 1, got {self.max_condition}')
        if self.lk_win_size_px < 5:
            raise InvalidParameterError(f'lk_win_size_px must be >= 5, got {self.lk_win_size_px}')

    @property
    def corner_params(self) -> ft.CornerParams:
        """Corner detection parameters for current images."""
        return ft.CornerParams(self.max_corners, self.corner_quality, self.corner_min_distance_px,
                               self.corner_block_size_px)


def _readonly(a: Optional[np.ndarray]) -> Optional[np.ndarray]:
    """Return a read-only float64 copy of ``a`` (None stays None)."""
    if a is None:
        return None
    a = np.array(a, np.float64)
    a.flags.writeable = False
    return a


_EMPTY = np.zeros((0, 2))
_EMPTY.flags.writeable = False


@dataclass(frozen=True)
class TrackerOutput:
    """
    Tracker result for one frame.

    ``G``: (3, 3) pixel homography target -> current (p_cur ~ G p_ref), G[2, 2] = 1, or None.
    ``H``: (3, 3) normalized homography K^-1 G K (middle singular value 1), or None.
    ``points_target`` / ``points_current``: (N, 2) inlier correspondences in pixels.
    ``inlier_count``: N. ``rms_px``: RMS of |G p_ref - p_cur| over the inliers (pixels).
    ``reinitialised``: G came from re-detection against the target this frame.
    """

    status: TrackStatus
    frame_index: int
    G: Optional[np.ndarray] = None
    H: Optional[np.ndarray] = None
    points_target: np.ndarray = field(default_factory=lambda: _EMPTY)
    points_current: np.ndarray = field(default_factory=lambda: _EMPTY)
    inlier_count: int = 0
    rms_px: float = float('nan')
    reinitialised: bool = False
    reason: str = ''

    @property
    def ok(self) -> bool:
        """Return True when G and H are valid for this frame."""
        return self.status is TrackStatus.OK


class FeatureTracker:
    """
    Track the target image in a camera stream; one ``update(image)`` per frame.

    ``target_image``: (h, w) gray or (h, w, 3) RGB uint8, the reference image I*.
    ``K``: (3, 3) camera intrinsics (pixels). Raises ``InvalidInputError`` at construction when
    the target image or K is unusable; ``update`` never raises on data.
    """

    def __init__(self, target_image: np.ndarray, K: np.ndarray,
                 params: TrackerParams = TrackerParams()):
        """Detect and describe the target image's corners."""
        self.params = params
        self.K = validate_intrinsics(K)
        gray, reason = gray_from_image(target_image, (params.image_width, params.image_height),
                                       params.min_contrast)
        if gray is None:
            raise InvalidInputError(f'target_image: {reason}')
        self._target_gray = gray
        cp = ft.CornerParams(params.ref_max_corners, params.corner_quality,
                             params.corner_min_distance_px, params.corner_block_size_px)
        pts = ft.detect_corners(self._target_gray, cp)
        self._target = ft.describe(self._target_gray, pts, params.sift_ref_sizes_px)
        if len(self._target.points) < params.min_init_inliers:
            raise InvalidInputError(
                f'target_image: only {len(self._target.points)} usable corners '
                f'(need >= {params.min_init_inliers})')
        w, h = params.image_width, params.image_height
        self._frame_corners = np.array([[0, 0], [w - 1, 0], [w - 1, h - 1], [0, h - 1]], float)
        self._lk_crit = (cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_COUNT, params.lk_max_iters,
                         params.lk_epsilon)
        self.reset()

    @property
    def target_points(self) -> np.ndarray:
        """(N, 2) target corners with descriptors (pixels)."""
        return self._target.points.copy()

    @property
    def target_features(self) -> ft.Features:
        """Target corners and their multi-size SIFT descriptors (read by the benchmark)."""
        return self._target

    def reset(self) -> None:
        """Forget the tracks; the next frame re-initialises against the target."""
        self._prev = None
        self._pts_ref = np.zeros((0, 2), np.float32)
        self._pts_cur = np.zeros((0, 2), np.float32)
        self._G_prev = None
        self._fails = 0
        self._frame = -1
        self._since_detect = 0

    # ------------------------------------------------------------------ public loop entry

    def update(self, image: np.ndarray, validated: bool = False) -> TrackerOutput:
        """
        Process one frame; return its ``TrackerOutput``. Never raises on image data.

        ``validated``: ``image`` is already the output of
        :func:`~humanoid_vs_ros.vision.checks.gray_from_image` with this tracker's size and
        ``min_contrast`` (the tracker node checks every frame first), so the same checks --
        which would pass again and return the same array -- are skipped (~1.5 ms a frame).
        """
        self._frame += 1
        try:
            return self._update(image, validated)
        except cv2.error as exc:  # defensive: OpenCV failure on odd data
            self.reset_tracks()
            return self._fail(f'OpenCV error: {str(exc).strip().splitlines()[-1]}', hard=True)
        except (DegenerateGeometryError, np.linalg.LinAlgError) as exc:  # defensive: singular G
            self.reset_tracks()
            return self._fail(f'degenerate homography: {exc}')

    def reset_tracks(self) -> None:
        """Drop the current tracks but keep the frame counter."""
        self._prev = None
        self._pts_ref = np.zeros((0, 2), np.float32)
        self._pts_cur = np.zeros((0, 2), np.float32)
        self._G_prev = None

    # ------------------------------------------------------------------ internals

    def _update(self, image, validated: bool = False) -> TrackerOutput:
        """Validate, track, check, re-initialise when needed."""
        p = self.params
        if validated:
            gray, reason = image, ''
        else:
            gray, reason = gray_from_image(image, (p.image_width, p.image_height),
                                           p.min_contrast)
        if gray is None:
            return self._fail(f'invalid image: {reason}', hard=True)
        why = 'no tracks'
        if self._prev is not None and len(self._pts_cur) >= 4:
            cur = self._normalized(gray)
            result, why = self._track(cur)
            if result is not None:
                self._prev = cur
                self._since_detect += 1
                if (result.inlier_count < self.params.replenish_inliers
                        and self._since_detect >= self.params.replenish_interval):
                    result = self._replenish(gray, result)
                return result
        result, why_init = self._reinitialise(gray)
        if result is not None:
            return result
        self._prev = None
        return self._fail(f'{why}; re-initialisation failed: {why_init}')

    def _replenish(self, gray, tracked: TrackerOutput) -> TrackerOutput:
        """Re-detect against the target; keep whichever of the two has more inliers."""
        saved = (self._prev, self._pts_ref, self._pts_cur, self._G_prev)
        self._since_detect = 0
        result, _ = self._reinitialise(gray)
        if result is not None and result.inlier_count > tracked.inlier_count:
            return result
        self._prev, self._pts_ref, self._pts_cur, self._G_prev = saved
        return tracked

    def _normalized(self, gray):
        """Image handed to LK: local contrast normalization (brightness invariance)."""
        return local_normalize(gray, self.params.lcn_window_px)

    def _lk(self, img_a, img_b, pts, init=None, max_level=None):
        """LK from image a to image b; return (points (N, 2), ok (N,) bool)."""
        w = self.params.lk_win_size_px
        max_level = self.params.lk_max_level if max_level is None else max_level
        p0 = pts.reshape(-1, 1, 2).astype(np.float32)
        flags = 0
        nxt = None
        if init is not None:
            nxt = init.reshape(-1, 1, 2).astype(np.float32).copy()
            flags = cv2.OPTFLOW_USE_INITIAL_FLOW
        p1, st, _ = cv2.calcOpticalFlowPyrLK(img_a, img_b, p0, nxt, winSize=(w, w),
                                             maxLevel=max_level,
                                             criteria=self._lk_crit, flags=flags)
        if p1 is None:
            return pts.copy(), np.zeros(len(pts), bool)
        return p1.reshape(-1, 2), st.ravel().astype(bool)

    def _lk_fb(self, img_a, img_b, pts, init=None):
        """
        Forward-backward LK; return (forward points, ok mask).

        The backward pass starts at the original points (the expected answer) and so needs
        ``fb_max_level`` pyramid levels only.
        """
        fwd, ok_f = self._lk(img_a, img_b, pts, init)
        back, ok_b = self._lk(img_b, img_a, fwd, pts, self.params.fb_max_level)
        err = np.linalg.norm(back - pts, axis=1)
        h, w = self.params.image_height, self.params.image_width
        inside = ((fwd[:, 0] >= 0) & (fwd[:, 0] <= w - 1) & (fwd[:, 1] >= 0)
                  & (fwd[:, 1] <= h - 1))
        return fwd, ok_f & ok_b & (err < self.params.fb_threshold_px) & inside

    def _track(self, cur_img):
        """LK tracking + per-frame homography; return (output or None, reason)."""
        p = self.params
        cur, ok = self._lk_fb(self._prev, cur_img, self._pts_cur)
        ref = self._pts_ref[ok]
        cur = cur[ok]
        if len(ref) < p.min_inliers:
            return None, f'{len(ref)} points survived LK (< {p.min_inliers})'
        G, inl = ft.robust_homography(ref, cur, p.ransac_method, p.track_ransac_threshold_px,
                                      p.ransac_confidence, p.ransac_max_iters)
        if G is None:
            return None, 'tracking homography failed'
        n = int(inl.sum())
        if n < p.min_inliers:
            return None, f'{n} tracking inliers (< {p.min_inliers})'
        why = self._implausible(G, check_jump=True)
        if why:
            return None, f'implausible tracking homography: {why}'
        return self._accept(G, ref[inl], cur[inl], reinitialised=False), ''

    def _reinitialise(self, gray):
        """Detect + SIFT + match + RANSAC against the target; return (output or None, reason)."""
        p = self.params
        pts = ft.detect_corners(gray, p.corner_params)
        cur = ft.describe(gray, pts, (p.sift_size_px,))
        ic, it = ft.match(cur, self._target, p.ratio, p.cross_check)
        if len(ic) < p.min_init_inliers:
            return None, f'{len(ic)} matches (< {p.min_init_inliers})'
        ref_pts = self._target.points[it]
        cur_pts = cur.points[ic]
        G, inl = ft.robust_homography(ref_pts, cur_pts, p.ransac_method, p.ransac_threshold_px,
                                      p.ransac_confidence, p.ransac_max_iters)
        if G is None or inl.sum() < p.min_init_inliers:
            n = 0 if G is None else int(inl.sum())
            return None, f'{n} RANSAC inliers (< {p.min_init_inliers})'
        why = self._implausible(G, check_jump=False)
        if why:
            return None, f'implausible homography: {why}'
        cur_img = self._normalized(gray)
        if p.refine_after_match:
            ref_in, cur_in, G_ref = self._refine(cur_img, G, self._target.points, p)
        if not p.refine_after_match or ref_in is None or len(ref_in) < inl.sum():
            ref_in, cur_in = ref_pts[inl], cur_pts[inl]
        else:
            G = G_ref
        self._prev = cur_img
        return self._accept(G, ref_in, cur_in, reinitialised=True), ''

    def _refine(self, cur_img, G, ref_all, p):
        """
        Refine the correspondences of a re-initialisation.

        Every target corner is placed at G p_ref in the current frame and refined by LK from the
        target image warped by G (exact start); forward-backward consistent points give a new G.
        Returns (ref (N, 2), cur (N, 2), G) or (None, None, None).
        """
        w, h = p.image_width, p.image_height
        warped = self._normalized(cv2.warpPerspective(self._target_gray, G, (w, h),
                                                      flags=cv2.INTER_LINEAR,
                                                      borderMode=cv2.BORDER_REPLICATE))
        pred = ft.transfer(G, ref_all).astype(np.float32)
        margin = p.lk_win_size_px
        inside = ((pred[:, 0] > margin) & (pred[:, 0] < w - 1 - margin) & (pred[:, 1] > margin)
                  & (pred[:, 1] < h - 1 - margin))
        pred, ref_all = pred[inside], ref_all[inside]
        if len(pred) < p.min_init_inliers:
            return None, None, None
        cur, ok = self._lk_fb(warped, cur_img, pred)
        ref, cur = ref_all[ok], cur[ok]
        G2, inl = ft.robust_homography(ref, cur, p.ransac_method, p.track_ransac_threshold_px,
                                       p.ransac_confidence, p.ransac_max_iters)
        if G2 is None or inl.sum() < p.min_init_inliers or self._implausible(G2, False):
            return None, None, None
        return ref[inl], cur[inl], G2

    def _implausible(self, G, check_jump: bool) -> str:
        """Return a reason when G is implausible (det, condition, jump), '' otherwise."""
        p = self.params
        if not np.all(np.isfinite(G)):
            return 'non-finite'
        H = np.linalg.solve(self.K, G @ self.K)
        s = np.linalg.svd(H, compute_uv=False)
        if s[2] <= 0 or s[1] <= 0:
            return 'singular'
        det = float(np.linalg.det(H / s[1]))
        if det <= 0:
            return f'orientation flip (det {det:.3g})'
        if not 1.0 / p.max_scale_change <= det <= p.max_scale_change:
            return f'scale change det {det:.3g} outside [1/{p.max_scale_change}, ' \
                   f'{p.max_scale_change}]'
        if s[0] / s[2] > p.max_condition:
            return f'condition {s[0] / s[2]:.3g} > {p.max_condition}'
        if check_jump and self._G_prev is not None:
            a = ft.transfer(self._G_prev, self._frame_corners)
            b = ft.transfer(G, self._frame_corners)
            jump = float(np.max(np.linalg.norm(a - b, axis=1)))
            if not np.isfinite(jump) or jump > p.max_jump_px:
                return f'jump {jump:.3g} px > {p.max_jump_px}'
        return ''

    def _accept(self, G, ref, cur, reinitialised: bool) -> TrackerOutput:
        """Store the new tracks and build an OK output."""
        p = self.params
        if len(ref) > p.max_tracked:
            keep = np.linspace(0, len(ref) - 1, p.max_tracked).astype(int)
            ref, cur = ref[keep], cur[keep]
        self._pts_ref = np.asarray(ref, np.float32)
        self._pts_cur = np.asarray(cur, np.float32)
        self._G_prev = G
        self._fails = 0
        if reinitialised:
            self._since_detect = 0
        return TrackerOutput(status=TrackStatus.OK, frame_index=self._frame, G=_readonly(G),
                             H=_readonly(normalize_homography(G, self.K)),
                             points_target=_readonly(ref), points_current=_readonly(cur),
                             inlier_count=len(ref), rms_px=ft.reprojection_rms(G, ref, cur),
                             reinitialised=reinitialised)

    def _fail(self, reason: str, hard: bool = False) -> TrackerOutput:
        """Build a no-homography output; LOST after ``lost_after_frames`` failures or when hard."""
        self._fails += 1
        self._G_prev = None
        lost = hard or self._fails >= self.params.lost_after_frames
        status = TrackStatus.LOST if lost else TrackStatus.REINITIALISING
        return TrackerOutput(status=status, frame_index=self._frame, reason=reason)


def track_frame(tracker: FeatureTracker, image: np.ndarray) -> FrameResult:
    """Run one tracker update on an RGB or mono image and return its :class:`FrameResult`."""
    p = tracker.params
    gray, reason = gray_from_image(image, (p.image_width, p.image_height), p.min_contrast)
    if gray is None:
        tracker.reset_tracks()
        return bad_input(reason)
    out = tracker.update(gray, validated=True)  # gray passed the tracker's own checks
    if out.ok:
        return FrameResult(Level.OK, 'ok', G=np.array(out.G),
                           points_target=np.array(out.points_target),
                           points_current=np.array(out.points_current), rms_px=out.rms_px,
                           reinitialised=out.reinitialised, reason='tracking')
    state = 'lost' if out.status is TrackStatus.LOST else 'reinitialising'
    return FrameResult(Level.WARN, state, reason=out.reason)
