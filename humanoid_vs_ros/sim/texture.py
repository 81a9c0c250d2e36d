"""
Procedural images shared by the simulated scenes and the vision tests.

Nothing is downloaded: the target poster and the eye-to-hand dot pattern are generated here,
deterministically from a seed, so the simulation's wall texture and the tracker's reference image
come from the same function.
"""

import cv2
import numpy as np


def poster(width: int = 1024, height: int = 768, seed: int = 7) -> np.ndarray:
    """
    Return a richly textured RGB poster, shape (height, width, 3), dtype uint8.

    Random filled polygons, ellipses and lines of many sizes and colours over a smooth background
    give corners at every scale (good for Shi-Tomasi and SIFT) and no repetitive structure
    (unambiguous matching). The same ``seed`` always gives the same image.
    """
    if width < 64 or height < 64:
        raise ValueError(f'poster size must be at least 64 x 64, got {width} x {height}')
    rng = np.random.default_rng(seed)
    yy, xx = np.mgrid[0:height, 0:width].astype(np.float32)
    img = np.empty((height, width, 3), np.float32)
    for c in range(3):
        fx, fy, ph = rng.uniform(1, 4), rng.uniform(1, 4), rng.uniform(0, 2 * np.pi)
        img[..., c] = 128 + 60 * np.sin(2 * np.pi * (fx * xx / width + fy * yy / height) + ph)
    img = img.astype(np.uint8)
    scale = min(width, height)
    for _ in range(int(0.00025 * width * height) + 60):
        color = tuple(int(v) for v in rng.integers(0, 256, 3))
        kind = rng.integers(0, 3)
        cx, cy = int(rng.integers(0, width)), int(rng.integers(0, height))
        size = int(scale * rng.uniform(0.01, 0.12))
        if kind == 0:
            n = int(rng.integers(3, 7))
            ang = np.sort(rng.uniform(0, 2 * np.pi, n))
            rad = size * rng.uniform(0.4, 1.0, n)
            pts = np.stack([cx + rad * np.cos(ang), cy + rad * np.sin(ang)], 1).astype(np.int32)
            cv2.fillPoly(img, [pts], color)
        elif kind == 1:
            axes = (max(2, size), max(2, int(size * rng.uniform(0.3, 1.0))))
            cv2.ellipse(img, (cx, cy), axes, float(rng.uniform(0, 180)), 0, 360, color, -1)
        else:
            x2 = cx + int(rng.integers(-size, size + 1))
            y2 = cy + int(rng.integers(-size, size + 1))
            cv2.line(img, (cx, cy), (x2, y2), color, int(rng.integers(1, 6)))
    return img


def dot_pattern(rows: int = 3, cols: int = 4, pitch_px: int = 60, radius_px: int = 14,
                margin_px: int = 40) -> np.ndarray:
    """
    Return a black-on-white dot grid, RGB uint8, shape (2 m + (rows-1) p, 2 m + (cols-1) p, 3).

    ``m`` = ``margin_px`` and ``p`` = ``pitch_px``. Dot (i, j) is centred at pixel
    (u, v) = (m + j p, m + i p). Used for the eye-to-hand pattern mounted on the robot.
    """
    if rows < 2 or cols < 2 or rows * cols < 4:
        raise ValueError(f'dot pattern needs at least 2 x 2 dots, got {rows} x {cols}')
    if radius_px * 2 >= pitch_px:
        raise ValueError(f'radius_px={radius_px} must be < pitch_px/2={pitch_px / 2}')
    h = 2 * margin_px + (rows - 1) * pitch_px
    w = 2 * margin_px + (cols - 1) * pitch_px
    img = np.full((h, w, 3), 255, np.uint8)
    for i in range(rows):
        for j in range(cols):
            cv2.circle(img, (margin_px + j * pitch_px, margin_px + i * pitch_px), radius_px,
                       (0, 0, 0), -1, lineType=cv2.LINE_AA)
    return img
