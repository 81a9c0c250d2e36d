"""
Sensor and input faults for the fault matrix: parameters and pure functions, no ROS.

Every fault is a frozen dataclass with a time window ``[start, start + duration)`` in simulation
seconds and validated parameters (:class:`~humanoid_vs_ros.errors.InvalidParameterError` names
the parameter and its valid range). The functions below apply the active faults of a schedule to
one frame; random faults draw from ``numpy.random.default_rng([seed, stamp_ns, index])``, so the
same seed and the same sim time always give the same corrupted frame (deterministic runs).

Decisions (magnitudes as the fault matrix asks for them):

* pixel noise: additive Gaussian of standard deviation ``sigma`` grey levels, rounded and clipped
  to [0, 255];
* motion blur: a normalised line kernel of ``length`` pixels at ``angle`` (rad, image x axis
  towards y), applied with border replication (energy, i.e. the kernel sum, is 1);
* brightness step: ``out = clip(gain * in + offset)``;
* occlusion: the injector does not know where the target is, so ``fraction`` of the width of a
  region of interest ``roi = [u0, v0, u1, v1]`` (px, default the whole image) is covered, from
  its left edge, with a flat grey (``fill``); 50 % of the whole image covers half of a centred
  target;
* total loss: the frame is replaced by a flat grey image (the target has left the view); with
  ``mode: drop`` no frame is published at all;
* frame drops: each frame is dropped with probability ``probability``;
* frame delay: each frame is held ``delay`` s (or a uniform random delay in [0, delay] with
  ``jitter``) before it is published, keeping its original stamp;
* wrong intrinsics: the CameraInfo's K gets ``fx, fy *= focal_scale`` and ``cx += dcx``,
  ``cy += dcy`` (the images are unchanged: the camera model is wrong, not the camera);
* depth faults: ``hole_fraction`` of the depth pixels become 0 in square blocks of ``hole_size``
  px (no data, the 16UC1 convention, also invalid in 32FC1) and ``nan_fraction`` become NaN
  (independent pixels); the block grid is drawn per frame;
* malformed messages (foreign publisher): ``wrong_encoding`` (an image labelled ``bgr16`` ...),
  ``size_mismatch`` (the data shorter than height * step), ``nan_twist`` (a /cmd_vel with NaN),
  ``extreme_twist`` (a finite but unrealisable /cmd_vel);
* phantom obstacle: an obstacle point published on /obstacle, in the robot frame.
"""

from dataclasses import dataclass, fields
import math
from typing import Any, Iterable, Mapping

import cv2
from humanoid_vs_ros.errors import InvalidParameterError
import numpy as np
import yaml

#: Largest duration accepted (a fault "until the end of the run").
FOREVER = 1e9


def _check(name: str, value: float, low: float, high: float, unit: str = '',
           low_open: bool = False) -> None:
    """Raise InvalidParameterError unless ``low <= value <= high`` (finite)."""
    ok = (isinstance(value, (int, float)) and not isinstance(value, bool)
          and math.isfinite(value) and (value > low if low_open else value >= low)
          and value <= high)
    if not ok:
        left = '(' if low_open else '['
        raise InvalidParameterError(
            f'fault parameter {name!r} = {value!r}: valid range {left}{low:g}, {high:g}] '
            f'{unit}'.strip())


@dataclass(frozen=True)
class Fault:
    """
    Base of every fault: the active window in simulation time.

    Fields: ``start`` (s, >= 0), ``duration`` (s, > 0, :data:`FOREVER` = to the end).
    """

    start: float = 0.0
    duration: float = FOREVER

    def __post_init__(self) -> None:
        """Validate the window."""
        _check('start', self.start, 0.0, 1e6, 's')
        _check('duration', self.duration, 0.0, FOREVER, 's', low_open=True)

    def active(self, t: float) -> bool:
        """Return True if the fault is active at sim time ``t`` (s)."""
        return self.start <= t < self.start + self.duration

    @property
    def kind(self) -> str:
        """Name of the fault type (the ``type`` key of a schedule entry)."""
        return _KIND_OF[type(self)]

    def describe(self) -> str:
        """Return a one-line description naming the fault and its parameters."""
        args = ', '.join(f'{f.name}={getattr(self, f.name)!r}' for f in fields(self)
                         if f.name not in ('start', 'duration'))
        end = ('end of run' if self.duration >= FOREVER
               else f't={self.start + self.duration:g} s')
        return f'{self.kind}({args}) from t={self.start:g} s to {end}'


@dataclass(frozen=True)
class PixelNoise(Fault):
    """Additive Gaussian pixel noise, ``sigma`` in (0, 5] grey levels."""

    sigma: float = 2.0

    def __post_init__(self) -> None:
        """Validate."""
        super().__post_init__()
        _check('sigma', self.sigma, 0.0, 5.0, 'grey levels', low_open=True)


@dataclass(frozen=True)
class MotionBlur(Fault):
    """Linear motion blur: ``length`` in [1, 41] px, ``angle`` in [-pi, pi] rad."""

    length: int = 9
    angle: float = 0.0

    def __post_init__(self) -> None:
        """Validate."""
        super().__post_init__()
        if isinstance(self.length, bool) or not isinstance(self.length, int):
            raise InvalidParameterError(f'fault parameter "length" = {self.length!r}: '
                                        f'expected an integer in [1, 41] px')
        _check('length', self.length, 1, 41, 'px')
        _check('angle', self.angle, -math.pi, math.pi, 'rad')


@dataclass(frozen=True)
class Brightness(Fault):
    """Brightness step ``out = gain * in + offset``: gain [0.25, 4], offset [-255, 255]."""

    offset: float = 40.0
    gain: float = 1.0

    def __post_init__(self) -> None:
        """Validate."""
        super().__post_init__()
        _check('offset', self.offset, -255.0, 255.0, 'grey levels')
        _check('gain', self.gain, 0.25, 4.0)


@dataclass(frozen=True)
class Occlusion(Fault):
    """Cover ``fraction`` (0, 1] of the width of ``roi`` (px; empty = whole image) with grey."""

    fraction: float = 0.5
    roi: tuple = ()
    fill: int = 128
    duration: float = 2.0

    def __post_init__(self) -> None:
        """Validate."""
        super().__post_init__()
        _check('fraction', self.fraction, 0.0, 1.0, low_open=True)
        _check('fill', self.fill, 0, 255, 'grey levels')
        if self.roi and (len(self.roi) != 4 or not all(
                isinstance(v, (int, float)) and 0 <= v <= 1e5 for v in self.roi)
                or self.roi[2] <= self.roi[0] or self.roi[3] <= self.roi[1]):
            raise InvalidParameterError(f'fault parameter "roi" = {self.roi!r}: expected '
                                        f'[u0, v0, u1, v1] px with u1 > u0 >= 0, v1 > v0 >= 0')


@dataclass(frozen=True)
class TotalLoss(Fault):
    """Total loss of the target: flat grey frames (``mode: blank``) or none (``drop``)."""

    mode: str = 'blank'
    fill: int = 128
    duration: float = 3.0

    def __post_init__(self) -> None:
        """Validate."""
        super().__post_init__()
        if self.mode not in ('blank', 'drop'):
            raise InvalidParameterError(f'fault parameter "mode" = {self.mode!r}: valid '
                                        f'range one of ["blank", "drop"]')
        _check('fill', self.fill, 0, 255, 'grey levels')


@dataclass(frozen=True)
class FrameDrop(Fault):
    """Drop each frame with ``probability`` in [0, 1]."""

    probability: float = 0.3

    def __post_init__(self) -> None:
        """Validate."""
        super().__post_init__()
        _check('probability', self.probability, 0.0, 1.0)


@dataclass(frozen=True)
class FrameDelay(Fault):
    """Hold each frame ``delay`` in [0, 0.2] s (uniform in [0, delay] with ``jitter``)."""

    delay: float = 0.2
    jitter: bool = False

    def __post_init__(self) -> None:
        """Validate."""
        super().__post_init__()
        _check('delay', self.delay, 0.0, 0.2, 's')
        if not isinstance(self.jitter, bool):
            raise InvalidParameterError(f'fault parameter "jitter" = {self.jitter!r}: '
                                        f'expected true or false')


@dataclass(frozen=True)
class WrongIntrinsics(Fault):
    """Wrong CameraInfo: focal_scale in [0.9, 1.1], dcx, dcy in [-20, 20] px."""

    focal_scale: float = 1.1
    dcx: float = 20.0
    dcy: float = -20.0

    def __post_init__(self) -> None:
        """Validate."""
        super().__post_init__()
        _check('focal_scale', self.focal_scale, 0.9, 1.1)
        _check('dcx', self.dcx, -20.0, 20.0, 'px')
        _check('dcy', self.dcy, -20.0, 20.0, 'px')


@dataclass(frozen=True)
class DepthHoles(Fault):
    """Depth: ``hole_fraction`` [0, 1] zero blocks of ``hole_size`` px, ``nan_fraction`` NaN."""

    hole_fraction: float = 0.2
    hole_size: int = 16
    nan_fraction: float = 0.05

    def __post_init__(self) -> None:
        """Validate."""
        super().__post_init__()
        _check('hole_fraction', self.hole_fraction, 0.0, 1.0)
        _check('nan_fraction', self.nan_fraction, 0.0, 1.0)
        if isinstance(self.hole_size, bool) or not isinstance(self.hole_size, int):
            raise InvalidParameterError(f'fault parameter "hole_size" = {self.hole_size!r}: '
                                        f'expected an integer in [1, 256] px')
        _check('hole_size', self.hole_size, 1, 256, 'px')


@dataclass(frozen=True)
class Malformed(Fault):
    """
    A foreign publisher sending malformed messages.

    ``what``: ``wrong_encoding`` or ``size_mismatch`` (sensor_msgs/Image on ``topic``) or
    ``nan_twist`` (geometry_msgs/Twist with NaN on ``topic``, default /cmd_vel) or
    ``extreme_twist`` (a finite Twist of 5 m/s forward and 5 rad/s, far beyond what the walking
    QP can realise).
    """

    what: str = 'nan_twist'
    topic: str = ''

    def __post_init__(self) -> None:
        """Validate."""
        super().__post_init__()
        if self.what not in MALFORMED:
            raise InvalidParameterError(f'fault parameter "what" = {self.what!r}: valid '
                                        f'range one of {list(MALFORMED)}')
        if not isinstance(self.topic, str):
            raise InvalidParameterError(f'fault parameter "topic" = {self.topic!r}: '
                                        f'expected a topic name')

    def topic_name(self) -> str:
        """Return the topic to publish on (default per ``what``)."""
        return self.topic or MALFORMED[self.what]


#: malformed message kind -> default topic.
MALFORMED = {'wrong_encoding': '/camera/front/image_raw',
             'size_mismatch': '/camera/front/image_raw', 'nan_twist': '/cmd_vel',
             'extreme_twist': '/cmd_vel'}


@dataclass(frozen=True)
class PhantomObstacle(Fault):
    """
    An obstacle appearing at ``(x, y)`` in the robot base frame (m, each in [-5, 5]).

    Published as geometry_msgs/PointStamped on ``/obstacle`` (the detector's output) every tick
    while active: the arbiter sees an obstacle suddenly inside its security distance.
    """

    x: float = 0.3
    y: float = 0.0

    def __post_init__(self) -> None:
        """Validate."""
        super().__post_init__()
        _check('x', self.x, -5.0, 5.0, 'm')
        _check('y', self.y, -5.0, 5.0, 'm')


#: schedule ``type`` -> class.
FAULT_TYPES: dict[str, type] = {
    'pixel_noise': PixelNoise, 'motion_blur': MotionBlur, 'brightness': Brightness,
    'occlusion': Occlusion, 'total_loss': TotalLoss, 'frame_drop': FrameDrop,
    'frame_delay': FrameDelay, 'wrong_intrinsics': WrongIntrinsics, 'depth_holes': DepthHoles,
    'malformed': Malformed, 'phantom_obstacle': PhantomObstacle}
_KIND_OF = {cls: name for name, cls in FAULT_TYPES.items()}
#: faults that act on the head-camera image stream, in the order they are applied.
IMAGE_FAULTS = (Brightness, MotionBlur, PixelNoise, Occlusion, TotalLoss)


def parse_schedule(entries: Iterable[Mapping[str, Any]] | None) -> tuple[Fault, ...]:
    """
    Return the faults of a schedule: a list of mappings ``{type: <name>, <field>: value}``.

    Raises InvalidParameterError naming the entry, an unknown type or field, or a bad value.
    """
    out = []
    for i, entry in enumerate(entries or ()):
        if not isinstance(entry, Mapping) or 'type' not in entry:
            raise InvalidParameterError(f'fault #{i}: expected a mapping with a "type" key, '
                                        f'got {entry!r}')
        entry = dict(entry)
        kind = entry.pop('type')
        cls = FAULT_TYPES.get(kind)
        if cls is None:
            raise InvalidParameterError(f'fault #{i}: unknown type {kind!r}; valid: '
                                        f'{sorted(FAULT_TYPES)}')
        names = {f.name for f in fields(cls)}
        unknown = sorted(set(entry) - names)
        if unknown:
            raise InvalidParameterError(f'fault #{i} ({kind}): unknown parameter(s) {unknown}; '
                                        f'valid: {sorted(names)}')
        if 'roi' in entry:
            entry['roi'] = tuple(entry['roi'] or ())
        for key in ('start', 'duration', 'sigma', 'angle', 'offset', 'gain', 'fraction',
                    'probability', 'delay', 'focal_scale', 'dcx', 'dcy', 'hole_fraction',
                    'nan_fraction', 'x', 'y'):
            if isinstance(entry.get(key), int) and not isinstance(entry.get(key), bool):
                entry[key] = float(entry[key])
        try:
            out.append(cls(**entry))
        except InvalidParameterError as exc:
            raise InvalidParameterError(f'fault #{i} ({kind}): {exc}') from None
    return tuple(out)


def rng_for(seed: int, stamp_ns: int, index: int) -> np.random.Generator:
    """Return the generator of fault ``index`` for the frame stamped ``stamp_ns`` (ns)."""
    return np.random.default_rng([int(seed) & 0xFFFFFFFF, int(stamp_ns), int(index)])


def add_pixel_noise(image: np.ndarray, sigma: float, rng: np.random.Generator) -> np.ndarray:
    """Return uint8 ``image`` (H, W[, C]) plus N(0, sigma^2) noise, rounded, clipped."""
    noisy = image.astype(np.float64) + rng.normal(0.0, sigma, image.shape)
    return np.clip(np.rint(noisy), 0, 255).astype(np.uint8)


def motion_blur_kernel(length: int, angle: float) -> np.ndarray:
    """
    Return the (length, length) line kernel of a motion blur, summing to 1.

    The line passes through the kernel centre at ``angle`` rad from the image x axis; it is
    drawn with ``length`` equally weighted samples rounded to the nearest pixel.
    """
    k = np.zeros((length, length), dtype=np.float64)
    c = (length - 1) / 2.0
    for s in np.linspace(-c, c, length):
        u = int(round(c + s * math.cos(angle)))
        v = int(round(c + s * math.sin(angle)))
        k[v, u] += 1.0
    return k / k.sum()


def motion_blur(image: np.ndarray, length: int, angle: float) -> np.ndarray:
    """Return uint8 ``image`` (H, W[, C]) blurred by :func:`motion_blur_kernel` (replicated)."""
    if length <= 1:
        return image.copy()
    k = motion_blur_kernel(length, angle)
    out = cv2.filter2D(image.astype(np.float32), -1, k.astype(np.float32),
                       borderType=cv2.BORDER_REPLICATE)
    return np.clip(np.rint(out), 0, 255).astype(np.uint8)


def brightness(image: np.ndarray, offset: float, gain: float = 1.0) -> np.ndarray:
    """Return ``clip(gain * image + offset)`` as uint8."""
    return np.clip(np.rint(gain * image.astype(np.float64) + offset), 0, 255).astype(np.uint8)


def occlusion_box(shape: tuple, fraction: float, roi: tuple = ()) -> tuple[int, int, int, int]:
    """Return the covered box ``(u0, v0, u1, v1)`` (px, end exclusive) of an image ``shape``."""
    h, w = shape[:2]
    u0, v0, u1, v1 = roi if roi else (0, 0, w, h)
    u0, u1 = int(max(0, min(w, u0))), int(max(0, min(w, u1)))
    v0, v1 = int(max(0, min(h, v0))), int(max(0, min(h, v1)))
    return u0, v0, u0 + int(round(fraction * (u1 - u0))), v1


def occlude(image: np.ndarray, fraction: float, roi: tuple = (), fill: int = 128) -> np.ndarray:
    """Return ``image`` with :func:`occlusion_box` filled with grey ``fill``."""
    out = image.copy()
    u0, v0, u1, v1 = occlusion_box(image.shape, fraction, roi)
    out[v0:v1, u0:u1] = fill
    return out


def wrong_intrinsics(K: np.ndarray, focal_scale: float, dcx: float, dcy: float) -> np.ndarray:
    """Return K (3, 3) with fx, fy (and the skew) scaled by ``focal_scale``, c shifted."""
    K2 = np.array(K, dtype=np.float64, copy=True)
    K2[0, 0] *= focal_scale
    K2[0, 1] *= focal_scale
    K2[1, 1] *= focal_scale
    K2[0, 2] += dcx
    K2[1, 2] += dcy
    return K2


def depth_holes(depth: np.ndarray, hole_fraction: float, hole_size: int, nan_fraction: float,
                rng: np.random.Generator) -> np.ndarray:
    """
    Return float ``depth`` (H, W) with zero blocks and NaN pixels.

    The image is tiled in ``hole_size`` blocks; ``round(hole_fraction * n_blocks)`` of them, drawn
    without replacement, become 0; then each pixel becomes NaN with probability ``nan_fraction``.
    """
    out = np.array(depth, dtype=np.float32, copy=True)
    h, w = out.shape[:2]
    by, bx = -(-h // hole_size), -(-w // hole_size)
    n = int(round(hole_fraction * by * bx))
    for b in rng.choice(by * bx, size=n, replace=False):
        r, c = divmod(int(b), bx)
        out[r * hole_size:(r + 1) * hole_size, c * hole_size:(c + 1) * hole_size] = 0.0
    if nan_fraction > 0:
        out[rng.random(out.shape) < nan_fraction] = np.nan
    return out


def apply_image_faults(image: np.ndarray, t: float, faults: Iterable[Fault],
                       seed: int = 0) -> np.ndarray | None:
    """
    Apply the active image faults of ``faults`` at sim time ``t`` (s) to uint8 ``image``.

    Returns the corrupted copy (H, W[, C]), or None if the frame is dropped (frame drop, total
    loss with ``mode: drop``). Order: brightness, blur, noise, occlusion, total loss, drop.
    """
    stamp_ns = int(round(t * 1e9))
    faults = list(faults)
    out = image
    for cls in IMAGE_FAULTS + (FrameDrop,):
        for i, f in enumerate(faults):
            if type(f) is not cls or not f.active(t):
                continue
            if cls is Brightness:
                out = brightness(out, f.offset, f.gain)
            elif cls is MotionBlur:
                out = motion_blur(out, f.length, f.angle)
            elif cls is PixelNoise:
                out = add_pixel_noise(out, f.sigma, rng_for(seed, stamp_ns, i))
            elif cls is Occlusion:
                out = occlude(out, f.fraction, f.roi, f.fill)
            elif cls is TotalLoss:
                if f.mode == 'drop':
                    return None
                out = np.full_like(image, f.fill)
            elif rng_for(seed, stamp_ns, i).random() < f.probability:
                return None
    return out.copy() if out is image else out


def frame_delay(t: float, faults: Iterable[Fault], seed: int = 0) -> float:
    """Return the hold time (s) of the frame stamped ``t``: the largest active delay."""
    stamp_ns = int(round(t * 1e9))
    delay = 0.0
    for i, f in enumerate(faults):
        if isinstance(f, FrameDelay) and f.active(t):
            d = f.delay * rng_for(seed, stamp_ns, i).random() if f.jitter else f.delay
            delay = max(delay, d)
    return delay


def apply_camera_info_faults(K: np.ndarray, t: float, faults: Iterable[Fault]) -> np.ndarray:
    """Return K (3, 3) as published at sim time ``t``: the active WrongIntrinsics applied."""
    out = np.asarray(K, dtype=np.float64)
    for f in faults:
        if isinstance(f, WrongIntrinsics) and f.active(t):
            out = wrong_intrinsics(out, f.focal_scale, f.dcx, f.dcy)
    return out


def apply_depth_faults(depth: np.ndarray, t: float, faults: Iterable[Fault],
                       seed: int = 0) -> np.ndarray:
    """Return float32 ``depth`` (H, W) at sim time ``t`` with the active DepthHoles applied."""
    stamp_ns = int(round(t * 1e9))
    out = np.asarray(depth, dtype=np.float32)
    for i, f in enumerate(faults):
        if isinstance(f, DepthHoles) and f.active(t):
            out = depth_holes(out, f.hole_fraction, f.hole_size, f.nan_fraction,
                              rng_for(seed, stamp_ns, i))
    return out


def load_schedule(text: str) -> tuple[Fault, ...]:
    """Parse a schedule given as YAML text (data only, a list of mappings), or raise naming it."""
    try:
        entries = yaml.safe_load(text or '[]')
    except yaml.YAMLError as exc:
        raise InvalidParameterError(f'parameter "faults": not valid YAML: {exc}') from None
    if entries is None:
        entries = []
    if not isinstance(entries, list):
        raise InvalidParameterError(f'parameter "faults": expected a YAML list, got '
                                    f'{type(entries).__name__}')
    return parse_schedule(entries)
