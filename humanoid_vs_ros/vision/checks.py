"""
Input checks shared by the vision modules.

Two kinds of checks, as the package's bad-input policy asks:

* caller errors (a K that is not 3x3, a pose that is not a rigid transform) raise
  ``humanoid_vs_ros.errors.InvalidInputError`` naming the argument, at the boundary;
* per-frame data problems (wrong image size or encoding, empty or all-black image, depth full
  of NaNs) return a reason string instead, so the processing loops report a status and never
  raise.
"""

from pathlib import Path
from typing import Optional, Tuple

import cv2
from humanoid_vs_ros.core.homography import check_intrinsics
from humanoid_vs_ros.errors import InvalidInputError, InvalidParameterError
import numpy as np


def validate_intrinsics(K, name: str = 'K') -> np.ndarray:
    """Return ``K`` as a float64 (3, 3) pinhole matrix or raise ``InvalidInputError`` naming it."""
    return check_intrinsics(K, name)


def validate_pose(T, name: str = 'T') -> np.ndarray:
    """Return ``T`` as a float64 (4, 4) rigid transform or raise ``InvalidInputError``."""
    try:
        T = np.asarray(T, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise InvalidInputError(f'{name} must be a numeric 4x4 matrix: {exc}') from None
    if T.shape != (4, 4):
        raise InvalidInputError(f'{name} must be 4x4, got shape {T.shape}')
    if not np.all(np.isfinite(T)):
        raise InvalidInputError(f'{name} has non-finite entries')
    R = T[:3, :3]
    if not np.allclose(R.T @ R, np.eye(3), atol=1e-6) or np.linalg.det(R) < 0:
        raise InvalidInputError(f'{name} rotation block is not a rotation matrix')
    if not np.allclose(T[3], [0.0, 0.0, 0.0, 1.0]):
        raise InvalidInputError(f'{name} last row must be [0, 0, 0, 1]')
    return T


def gray_from_image(image, expected_size: Optional[Tuple[int, int]] = None,
                    min_contrast: float = 2.0) -> Tuple[Optional[np.ndarray], str]:
    """
    Convert a camera image to 8-bit gray, or explain why it cannot be used.

    ``image``: (h, w) or (h, w, 3) / (h, w, 4) RGB(A), dtype uint8 (uint16 and float in [0, 1]
    are not accepted: the encoding must be explicit). ``expected_size`` = (width, height) or
    None. ``min_contrast``: minimum standard deviation of the gray values (grey levels) below
    which the image is considered empty / all-black / saturated.

    Returns ``(gray (h, w) uint8, '')`` or ``(None, reason)``. Never raises.
    """
    if not isinstance(image, np.ndarray):
        return None, f'image is not an array (got {type(image).__name__})'
    if image.size == 0:
        return None, 'image is empty'
    if image.dtype != np.uint8:
        return None, f'image encoding must be 8-bit (uint8), got dtype {image.dtype}'
    if image.ndim == 3 and image.shape[2] in (3, 4):
        gray = cv2.cvtColor(image, cv2.COLOR_RGB2GRAY if image.shape[2] == 3
                            else cv2.COLOR_RGBA2GRAY)
    elif image.ndim == 2:
        gray = image
    else:
        return None, f'image must be (h, w) mono or (h, w, 3|4) colour, got shape {image.shape}'
    h, w = gray.shape
    if expected_size is not None and (w, h) != tuple(expected_size):
        return None, (f'image size {w}x{h} differs from the expected '
                      f'{expected_size[0]}x{expected_size[1]}')
    gray = np.ascontiguousarray(gray)
    # one pass in OpenCV (numpy's std took 0.4 ms of a 640 x 480 frame; the two agree to 1e-15)
    mean, std = (float(v[0, 0]) for v in cv2.meanStdDev(gray))
    if std < min_contrast:
        if mean < 10.0:
            return None, 'image is all black'
        return None, f'image has no contrast (std {std:.2f} < {min_contrast})'
    return gray, ''


def local_normalize(gray: np.ndarray, window_px: int = 15, floor: float = 4.0) -> np.ndarray:
    """
    Local contrast normalization of ``gray`` (h, w) uint8; returns uint8 (h, w).

    ``out = 128 + 32 (g - mean_w) / (std_w + floor)`` with box-window (``window_px``) local mean
    and standard deviation: invariant to brightness gain/offset changes that are smooth over the
    window (exposure steps, shading), and unaffected by an occluder elsewhere in the image, so
    Lucas-Kanade's brightness constancy holds between frames. ``floor`` (grey levels) keeps the
    noise of flat areas from being amplified.
    """
    g = gray.astype(np.float32)
    k = (window_px, window_px)
    mu = cv2.blur(g, k)
    var = cv2.blur(np.multiply(g, g), k)
    var -= np.multiply(mu, mu)                 # in place: the same float32 operations, fewer
    np.maximum(var, 0.0, out=var)              # 1.2 MB temporaries (1.9 -> 1.5 ms a frame)
    np.sqrt(var, out=var)
    var += floor
    g -= mu
    g /= var
    return cv2.convertScaleAbs(g, alpha=32.0, beta=128.0)


def load_image_file(path: str, name: str = 'target_image_file') -> np.ndarray:
    """Return an image file as RGB uint8 (h, w, 3); raise InvalidParameterError naming ``name``."""
    img = cv2.imread(str(path), cv2.IMREAD_COLOR) if Path(path).is_file() else None
    if img is None:
        raise InvalidParameterError(f'parameter {name} = {path!r}: not a readable image file')
    return cv2.cvtColor(img, cv2.COLOR_BGR2RGB)
