"""
Ground-truth synthetic views for the vision tests and the benchmark (no simulator needed).

* A planar poster (``humanoid_vs_ros.sim.texture.poster()``) seen by a pinhole camera at a known
  pose, rendered with ``cv2.warpPerspective``; the ground-truth homography follows eq. (10).
* A gait-like camera trajectory (bobbing, sway, head oscillation) approaching the poster.
* Image degradations: motion blur, brightness steps, noise, occlusion.
* Depth images computed in closed form: ray-plane (floor, wall) and ray-cylinder (tube).

Poster scene frame ``P``: the poster lies in the plane z = 0, its texel (u, v) at
``(u s - W/2, v s - h/2, 0)`` (s metres per texel); cameras look along +z from z < 0, optical
frame x right, y down, z forward.
"""

from dataclasses import dataclass
from typing import Iterable, List, Tuple

import cv2
from humanoid_vs_ros.robot.profiles import load_profile
import numpy as np

#: The default robot's head and depth cameras, the sizes and fields of view of the views.
HEAD_CAMERA = load_profile().camera('head')
DEPTH_CAMERA = load_profile().camera('depth')


def camera_matrix(width: int = HEAD_CAMERA.width, height: int = HEAD_CAMERA.height,
                  hfov: float = HEAD_CAMERA.hfov) -> np.ndarray:
    """Pinhole K (3, 3) with square pixels, principal point at the image centre."""
    f = 0.5 * width / np.tan(0.5 * hfov)
    return np.array([[f, 0.0, 0.5 * (width - 1)], [0.0, f, 0.5 * (height - 1)], [0, 0, 1.0]])


def rot_x(a: float) -> np.ndarray:
    """Rotation about x by ``a`` rad, (3, 3)."""
    c, s = np.cos(a), np.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def rot_y(a: float) -> np.ndarray:
    """Rotation about y by ``a`` rad, (3, 3)."""
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def rot_z(a: float) -> np.ndarray:
    """Rotation about z by ``a`` rad, (3, 3)."""
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


@dataclass(frozen=True)
class CameraPose:
    """Camera pose in the poster frame: ``R_poster_cam`` (3, 3) and centre ``c_poster`` (3,)."""

    R_poster_cam: np.ndarray
    c_poster: np.ndarray


def camera_pose(x: float, y: float, distance: float, yaw: float = 0.0, pitch: float = 0.0,
                roll: float = 0.0) -> CameraPose:
    """
    Return the pose of a camera at (x, y, -distance) in the poster frame.

    Rotated by yaw (about y, down), pitch (about x) and roll (about z, the optical axis), all
    in radians.
    """
    R = rot_y(yaw) @ rot_x(pitch) @ rot_z(roll)
    return CameraPose(R, np.array([x, y, -distance], float))


@dataclass(frozen=True)
class Poster:
    """Poster texture (h, w, 3) uint8 of physical width ``width_m`` (metres)."""

    texture: np.ndarray
    width_m: float

    @property
    def metres_per_texel(self) -> float:
        """Texel size in metres."""
        return self.width_m / self.texture.shape[1]

    @property
    def height_m(self) -> float:
        """Physical height in metres."""
        return self.metres_per_texel * self.texture.shape[0]


def texture_to_image(poster: Poster, K: np.ndarray, pose: CameraPose) -> np.ndarray:
    """Homography (3, 3) from poster texels to image pixels for a camera at ``pose``."""
    s = poster.metres_per_texel
    R_cam_poster = pose.R_poster_cam.T
    origin = np.array([-0.5 * poster.width_m, -0.5 * poster.height_m, 0.0])
    A = np.column_stack([R_cam_poster[:, 0] * s, R_cam_poster[:, 1] * s,
                         R_cam_poster @ (origin - pose.c_poster)])
    return K @ A


def render(poster: Poster, K: np.ndarray, pose: CameraPose, size=(640, 480),
           background: int = 96, supersample: int = 2) -> np.ndarray:
    """
    Render the poster seen from ``pose``: RGB uint8 (h, w, 3), plain wall around it.

    Rendered at ``supersample`` times the resolution and area-averaged down, as a camera
    integrates light over each pixel (no aliasing of the fine texture).
    """
    s = int(supersample)
    A = texture_to_image(poster, K, pose)
    if s > 1:
        # pixel centres: x_big = s x + (s - 1) / 2
        A = np.array([[s, 0, 0.5 * (s - 1)], [0, s, 0.5 * (s - 1)], [0, 0, 1.0]]) @ A
    big = cv2.warpPerspective(poster.texture, A, (size[0] * s, size[1] * s),
                              flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT,
                              borderValue=(background, background, background))
    if s == 1:
        return big
    return cv2.resize(big, tuple(size), interpolation=cv2.INTER_AREA)


def ground_truth_motion(target: CameraPose, current: CameraPose):
    """
    Eq. (10) quantities between the target camera F* and the current camera F.

    Returns ``(R, t, n_star, d_star)`` with X_F = R X_F* + t, ``n_star`` the poster's unit normal
    in F* and ``d_star`` > 0 its distance from F* (n*^T X* = d* on the plane).
    """
    R = current.R_poster_cam.T @ target.R_poster_cam
    t = current.R_poster_cam.T @ (target.c_poster - current.c_poster)
    n_star = target.R_poster_cam.T @ np.array([0.0, 0.0, 1.0])
    d_star = -float(target.c_poster[2])
    return R, t, n_star, d_star


def ground_truth_homography(K: np.ndarray, target: CameraPose, current: CameraPose):
    """
    Ground truth ``(G_px, H)``: H = R + t n*^T / d* (eq. (10)), G = K H K^-1 / G[2, 2].

    G maps target pixels to current pixels (core API convention).
    """
    R, t, n, d = ground_truth_motion(target, current)
    H = R + np.outer(t, n) / d
    G = K @ H @ np.linalg.inv(K)
    return G / G[2, 2], H


def gait_sequence(n_frames: int = 240, rate_hz: float = 12.0, start=(0.35, -0.05, 2.6, -0.12),
                  end=(0.0, 0.0, 1.55, 0.0), bob_m: float = 0.015, sway_m: float = 0.02,
                  step_hz: float = 2.0, head_rad: float = np.deg2rad(1.5),
                  seed: int = 0) -> List[CameraPose]:
    """
    Camera poses of a walking-like approach to the poster, sampled at ``rate_hz``.

    ``start``/``end`` = (x, y, distance, yaw). The centre moves with a smooth (cosine) profile;
    on top: vertical bobbing ``bob_m`` at the step frequency ``step_hz``, lateral sway
    ``sway_m`` at half of it, head pitch/roll/yaw oscillations of amplitude ``head_rad`` and
    small random jitter (jerky gait).
    """
    rng = np.random.default_rng(seed)
    poses = []
    for k in range(n_frames):
        t = k / rate_hz
        a = 0.5 - 0.5 * np.cos(np.pi * k / max(n_frames - 1, 1))
        x, y, dist, yaw = (s + a * (e - s) for s, e in zip(start, end))
        ph = 2 * np.pi * step_hz * t
        x += sway_m * np.sin(0.5 * ph)
        y += bob_m * np.cos(ph) + rng.normal(0, 0.002)
        pitch = head_rad * np.sin(ph + 0.5) + rng.normal(0, np.deg2rad(0.2))
        roll = head_rad * np.sin(0.5 * ph)
        yaw += 0.7 * head_rad * np.sin(0.5 * ph + 1.0)
        poses.append(camera_pose(x, y, dist, yaw, pitch, roll))
    return poses


def motion_blur(image: np.ndarray, length_px: int, angle_rad: float) -> np.ndarray:
    """Linear motion blur of ``length_px`` pixels along ``angle_rad``."""
    if length_px <= 1:
        return image
    k = np.zeros((length_px, length_px), np.float32)
    c = (length_px - 1) / 2
    dx, dy = np.cos(angle_rad) * c, np.sin(angle_rad) * c
    cv2.line(k, (int(round(c - dx)), int(round(c - dy))), (int(round(c + dx)), int(round(c + dy))),
             1.0, 1)
    k /= k.sum()
    return cv2.filter2D(image, -1, k)


def brightness(image: np.ndarray, gain: float, offset: float) -> np.ndarray:
    """Return ``clip(gain * image + offset)``, uint8."""
    return np.clip(image.astype(np.float32) * gain + offset, 0, 255).astype(np.uint8)


def add_noise(image: np.ndarray, sigma: float, rng: np.random.Generator) -> np.ndarray:
    """Add Gaussian noise of standard deviation ``sigma`` grey levels, uint8."""
    noisy = image.astype(np.float32) + rng.normal(0.0, sigma, image.shape).astype(np.float32)
    return np.clip(noisy, 0, 255).astype(np.uint8)


def occlude(image: np.ndarray, x0: int, y0: int, x1: int, y1: int,
            value: Tuple[int, int, int] = (40, 60, 40)) -> np.ndarray:
    """Return a copy of ``image`` with the pixel rectangle [x0, x1) x [y0, y1) painted over."""
    out = image.copy()
    out[y0:y1, x0:x1] = value
    return out


# ---------------------------------------------------------------------------- depth images


@dataclass(frozen=True)
class Cylinder:
    """Vertical tube standing on the floor: centre (x, y) in the base frame, radius, height (m)."""

    x: float
    y: float
    radius: float
    height: float


@dataclass(frozen=True)
class Wall:
    """Vertical wall ``n . p = offset`` in the base frame (n horizontal unit normal, (2,))."""

    normal: Tuple[float, float]
    offset: float


def depth_camera_pose(height: float = 0.52, pitch_down: float = np.deg2rad(20.0),
                      x: float = 0.05, yaw: float = 0.0) -> np.ndarray:
    """
    Pose T_base_cam (4, 4) of an optical-frame depth camera on the head.

    The camera sits at (x, 0, height) in the base frame, looks forward (base +x), is pitched
    down by ``pitch_down`` and yawed by ``yaw`` (rad, left positive).
    """
    R_base_opt0 = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])
    c, s = np.cos(pitch_down), np.sin(pitch_down)
    R_pitch = np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])  # about base y
    T = np.eye(4)
    T[:3, :3] = rot_z(yaw) @ R_pitch @ R_base_opt0
    T[:3, 3] = [x, 0.0, height]
    return T


def render_depth(K: np.ndarray, size, T_base_cam: np.ndarray, cylinders: Iterable[Cylinder] = (),
                 walls: Iterable[Wall] = (), floor: bool = True,
                 max_range: float = DEPTH_CAMERA.depth_range[1],
                 min_range: float = DEPTH_CAMERA.depth_range[0]) -> np.ndarray:
    """
    Closed-form z-depth image (h, w) float32 metres; NaN where nothing is hit within range.

    Rays through every pixel centre are intersected with the floor (z = 0), the walls and the
    cylinders' lateral surfaces and top discs; the nearest hit wins.
    """
    w, h = size
    u, v = np.meshgrid(np.arange(w, dtype=np.float64), np.arange(h, dtype=np.float64))
    rays_cam = np.stack([(u - K[0, 2]) / K[0, 0], (v - K[1, 2]) / K[1, 1], np.ones_like(u)], -1)
    R, o = T_base_cam[:3, :3], T_base_cam[:3, 3]
    d = rays_cam @ R.T  # base-frame direction, scaled so that its optical z component is 1
    best = np.full((h, w), np.inf)
    if floor:
        with np.errstate(divide='ignore', invalid='ignore'):
            s = -o[2] / d[..., 2]
        best = np.where((s > 0) & np.isfinite(s), np.minimum(best, s), best)
    for wall in walls:
        n = np.array([wall.normal[0], wall.normal[1], 0.0])
        with np.errstate(divide='ignore', invalid='ignore'):
            s = (wall.offset - n @ o) / (d @ n)
        best = np.where((s > 0) & np.isfinite(s), np.minimum(best, s), best)
    for cyl in cylinders:
        ox, oy = o[0] - cyl.x, o[1] - cyl.y
        a = d[..., 0] ** 2 + d[..., 1] ** 2
        b = 2 * (ox * d[..., 0] + oy * d[..., 1])
        c = ox * ox + oy * oy - cyl.radius ** 2
        disc = b * b - 4 * a * c
        with np.errstate(invalid='ignore', divide='ignore'):
            s = (-b - np.sqrt(disc)) / (2 * a)
        z = o[2] + s * d[..., 2]
        hit = (disc >= 0) & (s > 0) & (z >= 0) & (z <= cyl.height)
        best = np.where(hit, np.minimum(best, s), best)
        with np.errstate(divide='ignore', invalid='ignore'):
            s_top = (cyl.height - o[2]) / d[..., 2]
        px, py = ox + s_top * d[..., 0], oy + s_top * d[..., 1]
        top = (s_top > 0) & (px * px + py * py <= cyl.radius ** 2)
        best = np.where(top, np.minimum(best, s_top), best)
    rng_m = best * np.linalg.norm(rays_cam, axis=-1)
    depth = np.where(np.isfinite(best) & (rng_m <= max_range) & (rng_m >= min_range), best, np.nan)
    return depth.astype(np.float32)


# ---------------------------------------------------------------------------- fixed camera


def look_at(eye, target, up=(0.0, 0.0, 1.0)) -> np.ndarray:
    """
    Pose T_world_cam (4, 4) of an optical-frame camera at ``eye`` looking at ``target``.

    ``up`` is the world direction that appears upward in the image (must not be parallel to
    the line of sight).
    """
    eye, target, up = (np.asarray(v, np.float64) for v in (eye, target, up))
    z = target - eye
    z /= np.linalg.norm(z)
    x = np.cross(z, up)
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    T = np.eye(4)
    T[:3, :3] = np.column_stack([x, y, z])
    T[:3, 3] = eye
    return T


def horizontal_texture_to_image(K: np.ndarray, T_world_cam: np.ndarray, centre_xy, yaw: float,
                                height_m: float, metres_per_texel: float,
                                texture_shape) -> np.ndarray:
    """
    Homography (3, 3) from the texels of a horizontal texture to image pixels.

    The texture lies at height ``height_m``, centred at ``centre_xy`` (world), its u axis along
    the world direction (cos yaw, sin yaw) and its v axis along (sin yaw, -cos yaw) (v down in
    the texture = to the right of u, seen from above).
    """
    h, w = texture_shape[:2]
    eu = np.array([np.cos(yaw), np.sin(yaw), 0.0])
    ev = np.array([np.sin(yaw), -np.cos(yaw), 0.0])
    s = metres_per_texel
    origin = (np.array([centre_xy[0], centre_xy[1], height_m])
              - eu * s * 0.5 * (w - 1) - ev * s * 0.5 * (h - 1))
    T_cam_world = np.linalg.inv(T_world_cam)
    R, t = T_cam_world[:3, :3], T_cam_world[:3, 3]
    return K @ np.column_stack([R @ eu * s, R @ ev * s, R @ origin + t])


def texel_to_world(uv, centre_xy, yaw: float, height_m: float, metres_per_texel: float,
                   texture_shape) -> np.ndarray:
    """World points (N, 3) of texels ``uv`` (N, 2) of the texture placed as above."""
    h, w = texture_shape[:2]
    uv = np.asarray(uv, np.float64).reshape(-1, 2)
    eu = np.array([np.cos(yaw), np.sin(yaw), 0.0])
    ev = np.array([np.sin(yaw), -np.cos(yaw), 0.0])
    s = metres_per_texel
    origin = (np.array([centre_xy[0], centre_xy[1], height_m])
              - eu * s * 0.5 * (w - 1) - ev * s * 0.5 * (h - 1))
    return origin + s * (uv[:, :1] * eu + uv[:, 1:] * ev)


def project(K: np.ndarray, T_world_cam: np.ndarray, X_world: np.ndarray) -> np.ndarray:
    """Pinhole projection of world points (N, 3) to pixels (N, 2)."""
    T = np.linalg.inv(T_world_cam)
    Xc = np.asarray(X_world, np.float64) @ T[:3, :3].T + T[:3, 3]
    return (Xc[:, :2] / Xc[:, 2:3]) * [K[0, 0], K[1, 1]] + [K[0, 2], K[1, 2]]


def render_floor_scene(K: np.ndarray, T_world_cam: np.ndarray, layers, size=(640, 480),
                       floor_gray: int = 170, supersample: int = 2) -> np.ndarray:
    """
    Fixed-camera RGB image of a plain floor with horizontal textured layers.

    ``layers``: sequence of (texture (h, w, 3) uint8, mask (h, w) uint8 or None, centre_xy,
    yaw, height_m, metres_per_texel), drawn in order (later on top). Supersampled like
    ``render``.
    """
    ss = int(supersample)
    S = np.array([[ss, 0, 0.5 * (ss - 1)], [0, ss, 0.5 * (ss - 1)], [0, 0, 1.0]])
    big_size = (size[0] * ss, size[1] * ss)
    img = np.full((big_size[1], big_size[0], 3), floor_gray, np.uint8)
    for tex, mask, centre, yaw, height, mpt in layers:
        A = S @ horizontal_texture_to_image(K, T_world_cam, centre, yaw, height, mpt, tex.shape)
        warped = cv2.warpPerspective(tex, A, big_size, flags=cv2.INTER_LINEAR)
        m = np.full(tex.shape[:2], 255, np.uint8) if mask is None else mask
        wm = cv2.warpPerspective(m, A, big_size, flags=cv2.INTER_LINEAR)
        alpha = (wm.astype(np.float32) / 255.0)[..., None]
        img = (alpha * warped + (1 - alpha) * img).astype(np.uint8)
    if ss == 1:
        return img
    return cv2.resize(img, tuple(size), interpolation=cv2.INTER_AREA)


def gait_degradation(img, k: int, rng):
    """
    Return frame ``k`` of the gait sequence degraded as the tests and benchmark use it.

    Motion blur (frames 30-59), brightness steps (from frame 70), a moving occluder (110-169)
    and pixel noise (sigma 3 grey levels) on every frame.
    """
    if 30 <= k < 60:
        img = motion_blur(img, 7, 0.4 * k)
    if k >= 70:
        gain = (0.65, 1.0, 1.35)[(k // 15) % 3]
        img = brightness(img, gain, 12.0 if gain < 1 else -8.0)
    if 110 <= k < 170:
        x0 = 140 + 3 * (k - 110)
        img = occlude(img, x0, 120, x0 + 110, 330)
    return add_noise(img, 3.0, rng)


def pose_pixel_homography(K: np.ndarray, R: np.ndarray, t: np.ndarray, n_target: np.ndarray,
                          d_target: float) -> np.ndarray:
    """
    Return the tracker's pixel homography G (3, 3), target -> current, of a known camera pose.

    (R, t) is the pose of the current camera in the target camera's frame, X* = R X + t; the
    plane is n*^T X* = d* in the target frame, so n = R^T n* and d = d* - n*^T t in the current
    one, and the current -> target Euclidean homography is H = R + t n^T / d (eq. (10)).
    """
    n = R.T @ n_target
    d = d_target - n_target @ t
    H_cur_to_tgt = R + np.outer(t, n) / d
    return K @ np.linalg.inv(H_cur_to_tgt) @ np.linalg.inv(K)


def plane_in_camera(T_w_cam: np.ndarray, corners_world: np.ndarray):
    """
    Return (n, d) of a planar quad in a camera frame, n^T X = d > 0 (the convention of (10)).

    ``T_w_cam`` [4, 4] camera pose in the world; ``corners_world`` [4, 3] in order round the quad.
    """
    X = (corners_world - T_w_cam[:3, 3]) @ T_w_cam[:3, :3]
    n = np.cross(X[1] - X[0], X[3] - X[0])
    n /= np.linalg.norm(n)
    d = float(n @ X[0])
    return (n, d) if d > 0 else (-n, -d)
