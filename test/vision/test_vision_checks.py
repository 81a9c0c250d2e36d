"""
The per-frame image checks and the contrast normalization against direct computations.

``local_normalize``: ``128 + 32 (g - mean_w) / (std_w + floor)`` with the window statistics
computed here in float64 from an explicitly reflected (OpenCV's BORDER_REFLECT_101) padding;
the two agree to one grey level (float32 against float64 rounding). ``gray_from_image``: the
contrast threshold against numpy's standard deviation, on both sides of it.
"""

import cv2
from humanoid_vs_ros.vision.checks import gray_from_image, local_normalize
import numpy as np
import pytest


def _direct(gray: np.ndarray, window: int, floor: float) -> np.ndarray:
    r = window // 2
    g = gray.astype(np.float64)
    pad = np.pad(g, r, mode='reflect')          # reflect without repeating the edge = REFLECT_101
    h, w = g.shape
    win = np.lib.stride_tricks.sliding_window_view(pad, (window, window))[:h, :w]
    mu = win.mean(axis=(2, 3))
    sd = np.sqrt(np.maximum((win ** 2).mean(axis=(2, 3)) - mu ** 2, 0.0))
    return np.clip(np.round(128.0 + 32.0 * (g - mu) / (sd + floor)), 0, 255)


@pytest.mark.parametrize('seed', range(3))
def test_local_normalize_is_the_window_formula(seed):
    rng = np.random.default_rng(seed)
    gray = cv2.GaussianBlur(rng.integers(0, 256, (60, 80), dtype=np.uint8), (5, 5), 1.5)
    gray = np.clip(gray.astype(int) * rng.uniform(0.3, 1.2) + rng.uniform(0, 60), 0,
                   255).astype(np.uint8)
    out = local_normalize(gray, 15, 4.0)
    want = _direct(gray, 15, 4.0)
    assert out.dtype == np.uint8 and out.shape == gray.shape
    assert np.max(np.abs(out.astype(float) - want)) <= 1.0


def test_the_contrast_threshold_is_numpys_standard_deviation():
    rng = np.random.default_rng(4)
    for _ in range(20):
        lo = int(rng.integers(0, 200))
        img = rng.integers(lo, lo + int(rng.integers(1, 30)), (48, 64), dtype=np.uint8)
        std = float(img.std())
        for threshold in (std * 0.999, std * 1.001):
            gray, reason = gray_from_image(img, (64, 48), threshold)
            assert (gray is None) == (std < threshold), (std, threshold, reason)
            if gray is None:
                assert ('all black' in reason) == (img.mean() < 10.0)
            else:
                np.testing.assert_array_equal(gray, img)
