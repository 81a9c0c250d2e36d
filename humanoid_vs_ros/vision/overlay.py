"""
The servo overlay (``/vs/overlay``): the tracked image with the task's points and status, ROS-free.

What a visual-servo display shows (the paper's Figs. 8 and 13): the current feature points
(green circles), their desired positions (red crosses) and the track line joining each current
point to its desired one; the reference image's border where G maps it in the current image
(cyan); a status bar with the tracker state (ok / reinitialising / lost), the inlier count,
||e||, h(t) of eq. (22) and h_t of eq. (40). Eye-to-hand it is the fixed camera with the dots.

Decision: the desired position of a point is its position in the reference image, the camera
image at the goal: there the task is zero (H = I in eq. (10)), so every feature must reach it.
:func:`overlay_points` returns exactly the points :func:`draw_overlay` draws.
"""

from dataclasses import dataclass
import math

import cv2
from humanoid_vs_ros.vision.results import FrameResult
import numpy as np

#: colours (RGB) of the overlay
CURRENT_RGB = (40, 230, 40)
DESIRED_RGB = (255, 40, 40)
TRACK_RGB = (255, 220, 0)
BORDER_RGB = (0, 220, 255)
STATE_RGB = {'ok': (40, 230, 40), 'reinitialising': (255, 170, 0), 'lost': (255, 60, 60)}
#: at most this many points are drawn (evenly picked): 500 crosses hide the image
MAX_POINTS = 150


@dataclass(frozen=True)
class ServoStatus:
    """What the status bar shows beside the tracker: ||e||, h(t), h_t (None: not known)."""

    e_norm: float | None = None
    h: float | None = None
    h_t: float | None = None
    t: float | None = None


def overlay_points(result: FrameResult) -> tuple[np.ndarray, np.ndarray]:
    """Return (current (N, 2), desired (N, 2)) pixels drawn for ``result`` (N may be 0)."""
    if result.points_current is None or result.points_target is None:
        return np.zeros((0, 2)), np.zeros((0, 2))
    cur = np.asarray(result.points_current, float).reshape(-1, 2)
    des = np.asarray(result.points_target, float).reshape(-1, 2)
    if len(cur) > MAX_POINTS:
        keep = np.linspace(0, len(cur) - 1, MAX_POINTS).astype(int)
        cur, des = cur[keep], des[keep]
    return cur, des


def _fmt(name: str, v: float | None, digits: int = 3) -> str:
    return f'{name} -' if v is None or not math.isfinite(v) else f'{name} {v:.{digits}g}'


def draw_overlay(image: np.ndarray, result: FrameResult, status: ServoStatus = ServoStatus(),
                 reference_size: tuple[int, int] | None = None) -> np.ndarray:
    """
    Return the overlay (h, w, 3) RGB uint8 of one tracked ``image`` ((h, w) or (h, w, 3)).

    ``result`` is the tracker's outcome for this image; ``reference_size`` (width, height) of
    the reference image, whose border is drawn mapped by ``result.G`` (None: not drawn).
    """
    img = np.asarray(image)
    out = cv2.cvtColor(img, cv2.COLOR_GRAY2RGB) if img.ndim == 2 else img.copy()
    h, w = out.shape[:2]
    big = result.inliers <= 40          # few points (the dot pattern): bigger marks
    r = 6 if big else 3
    if result.G is not None and reference_size is not None:
        rw, rh = reference_size
        corners = np.array([[0, 0, 1], [rw - 1, 0, 1], [rw - 1, rh - 1, 1], [0, rh - 1, 1]],
                           float) @ np.asarray(result.G, float).T
        if np.all(np.abs(corners[:, 2]) > 1e-9):
            quad = corners[:, :2] / corners[:, 2:]
            if np.all(np.isfinite(quad)) and np.all(np.abs(quad) < 1e5):
                cv2.polylines(out, [np.round(quad).astype(np.int32)], True, BORDER_RGB, 1,
                              cv2.LINE_AA)
    cur, des = overlay_points(result)
    cur, des = np.round(cur).astype(np.int32), np.round(des).astype(np.int32)
    if len(cur):
        # one polylines call per kind draws what cv2.line and cv2.drawMarker (a cross is its
        # horizontal then its vertical 8-connected line) draw one by one, in the same order
        cv2.polylines(out, list(np.stack([cur, des], axis=1)), False, TRACK_RGB, 1,
                      cv2.LINE_AA)
        h = r + 1                                    # half of drawMarker's size 2 r + 2
        arms = np.stack([des - (h, 0), des + (h, 0), des - (0, h), des + (0, h)], axis=1)
        cv2.polylines(out, list(arms.reshape(-1, 2, 2)), False, DESIRED_RGB, 1, cv2.LINE_8)
    for uc, vc in cur.tolist():
        cv2.circle(out, (uc, vc), r, CURRENT_RGB, 1, cv2.LINE_AA)
    bar = out[:22]
    bar[:] = (bar * 0.35).astype(np.uint8)
    state = result.state
    text = (f'{state}  {result.inliers} pts  {_fmt("|e|", status.e_norm)}  '
            f'{_fmt("h", status.h)}  {_fmt("h_t", status.h_t)}')
    if status.t is not None:
        text += f'  t {status.t:.2f} s'
    cv2.putText(out, text, (6, 16), cv2.FONT_HERSHEY_SIMPLEX, 0.5,
                STATE_RGB.get(state, (255, 60, 60)), 1, cv2.LINE_AA)
    if state != 'ok' and result.reason:
        cv2.putText(out, result.reason[:80], (6, h - 8), cv2.FONT_HERSHEY_SIMPLEX, 0.4,
                    STATE_RGB.get(state, (255, 60, 60)), 1, cv2.LINE_AA)
    return out
