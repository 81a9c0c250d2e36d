"""Footstep geometry: support rectangles, feasible step regions, yaw planning, saturation.

Decisions (the paper and Herdt et al. 2010 leave them open):
  * The ZMP constraint uses one rectangle shared by both feet, the intersection of the left and
    right outlines in their sole frames, ``x -0.047..0.110, y -0.038..0.038`` (NAO), shrunk by the
    security margin. In double support the ZMP region is ``(1-s) c_a + s c_b + (R_a P & R_b P)``
    with ``s`` the transfer phase: a subset of the convex hull of both feet (each point is a convex
    combination of a point of each foot), and linear in the footstep positions.
  * The feasible region of a footstep is a box in the previous (stance) foot's sole frame:
    forward in ``[step_forward_min, step_forward_max]``, lateral spacing in
    ``[step_lateral_min, step_lateral_max]`` to the foot's own side.
  * Foot yaws are planned before the position QP: the yaw of the trunk reference
    ``theta(t) = theta_now + omega_z (t - t_now)`` at the landing time, clamped to within
    ``step_turn_max`` of the previous foot.
"""

from dataclasses import dataclass
import math

from humanoid_vs_ros import nao
import numpy as np


def rotation(yaw: float) -> np.ndarray:
    """2-D rotation matrix of ``yaw`` (rad), shape (2, 2)."""
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s], [s, c]])


def side_sign(side: str) -> float:
    """+1 for the left foot, -1 for the right foot."""
    return 1.0 if side == 'left' else -1.0


def other_side(side: str) -> str:
    """Return the opposite foot name."""
    return 'right' if side == 'left' else 'left'


def support_rectangle(margin: float) -> tuple:
    """Return ``(x_min, x_max, y_min, y_max)`` of the shared ZMP rectangle in a sole frame, m."""
    xl0, xl1, yl0, yl1 = nao.foot_outline('left')
    xr0, xr1, yr0, yr1 = nao.foot_outline('right')
    return (max(xl0, xr0) + margin, min(xl1, xr1) - margin,
            max(yl0, yr0) + margin, min(yl1, yr1) - margin)


def support_centre() -> np.ndarray:
    """Centre of the shared support rectangle in the sole frame (ZMP reference), shape (2,)."""
    x0, x1, y0, y1 = support_rectangle(0.0)
    return np.array([(x0 + x1) / 2.0, (y0 + y1) / 2.0])


def foot_corners(pose: np.ndarray, side: str, margin: float = 0.0) -> np.ndarray:
    """World corners of the real outline of a foot at ``pose = [x, y, (z,) yaw]``, shape (4, 2)."""
    pose = np.asarray(pose, dtype=float)
    x0, x1, y0, y1 = nao.foot_outline(side)
    local = np.array([[x0 + margin, y0 + margin], [x1 - margin, y0 + margin],
                      [x1 - margin, y1 - margin], [x0 + margin, y1 - margin]])
    return pose[:2] + local @ rotation(pose[-1]).T


@dataclass(frozen=True)
class StepBounds:
    """Box of the feasible region in the previous foot's frame: forward and lateral, m."""

    forward: tuple
    lateral: tuple


def step_bounds(new_side: str, params) -> StepBounds:
    """Feasible region of a ``new_side`` footstep relative to the other (stance) foot."""
    if new_side == 'left':
        lateral = (params.step_lateral_min, params.step_lateral_max)
    else:
        lateral = (-params.step_lateral_max, -params.step_lateral_min)
    return StepBounds((params.step_forward_min, params.step_forward_max), lateral)


def in_feasible_region(prev_pose, new_pose, new_side: str, params, tol: float = 1e-6) -> bool:
    """True if ``new_pose [x, y, yaw]`` lies in the feasible region of ``prev_pose``."""
    prev_pose = np.asarray(prev_pose, dtype=float)
    new_pose = np.asarray(new_pose, dtype=float)
    rel = rotation(prev_pose[-1]).T @ (new_pose[:2] - prev_pose[:2])
    b = step_bounds(new_side, params)
    dyaw = math.remainder(new_pose[-1] - prev_pose[-1], 2.0 * math.pi)
    return (b.forward[0] - tol <= rel[0] <= b.forward[1] + tol
            and b.lateral[0] - tol <= rel[1] <= b.lateral[1] + tol
            and abs(dyaw) <= params.step_turn_max + tol)


def side_by_side(stance_pose, stance_side: str, spacing: float) -> np.ndarray:
    """Pose ``[x, y, yaw]`` of the other foot placed beside the stance foot (stop step)."""
    stance_pose = np.asarray(stance_pose, dtype=float)
    offset = rotation(stance_pose[-1]) @ np.array([0.0, -side_sign(stance_side) * spacing])
    return np.array([stance_pose[0] + offset[0], stance_pose[1] + offset[1], stance_pose[-1]])


def plan_yaw(prev_yaw: float, yaw_ref: float, turn_max: float) -> float:
    """Footstep yaw: the trunk reference yaw clamped within ``turn_max`` of ``prev_yaw``."""
    delta = math.remainder(yaw_ref - prev_yaw, 2.0 * math.pi)
    return prev_yaw + max(-turn_max, min(turn_max, delta))


def _twist_displacement(vx: float, vy: float, wz: float, duration: float) -> np.ndarray:
    """Displacement over ``duration`` of a frame moving with the body twist, in its start frame."""
    phi = wz * duration
    if abs(phi) < 1e-9:
        return np.array([vx, vy]) * duration
    s, c = math.sin(phi), math.cos(phi)
    integral = np.array([[s, c - 1.0], [1.0 - c, s]]) / wz
    return integral @ np.array([vx, vy])


def saturate_reference(v_ref_base, params) -> tuple:
    """Saturate ``(vx, vy, wz)`` to what the step limits allow; return ``(v_sat (3,), changed)``.

    ``wz`` is clipped to ``capability_factor * step_turn_max / step_period``. Then ``(vx, vy)`` is
    scaled by one factor so that, in steady walking, each footstep relative to the previous foot
    (the trunk displacement over one step period plus the rotated half spacings) stays inside
    ``capability_factor`` times the forward range and the lateral half range. Decision: the lateral
    budget is half the spacing range on each side of its centre, since lateral walking alternates
    a wide and a narrow step.
    """
    vx, vy, wz = (float(v) for v in v_ref_base)
    k = params.capability_factor
    ts = params.step_period
    w_max = k * params.step_turn_max / ts
    wz_s = max(-w_max, min(w_max, wz))
    half = params.foot_spacing / 2.0
    phi = wz_s * ts
    centre = (params.step_lateral_min + params.step_lateral_max) / 2.0
    lat_budget = k * (params.step_lateral_max - params.step_lateral_min) / 2.0
    fwd_lo, fwd_hi = k * params.step_forward_min, k * params.step_forward_max
    d = _twist_displacement(vx, vy, wz_s, ts)
    scale = 1.0
    for sign in (1.0, -1.0):  # new foot left (+) or right (-)
        rot = np.array([-math.sin(phi) * sign * half, sign * half * (1.0 + math.cos(phi))])
        fwd_room = (fwd_hi - rot[0]) if d[0] > 0 else (fwd_lo - rot[0])
        if abs(d[0]) > 1e-12:
            scale = min(scale, max(0.0, fwd_room / d[0]))
        lat_rot = rot[1] - sign * centre
        lat_room = (lat_budget - lat_rot) if d[1] > 0 else (-lat_budget - lat_rot)
        if abs(d[1]) > 1e-12:
            scale = min(scale, max(0.0, lat_room / d[1]))
    v_sat = np.array([vx * scale, vy * scale, wz_s])
    changed = bool(np.any(np.abs(v_sat - np.array([vx, vy, wz])) > 1e-12))
    return v_sat, changed


def convex_hull(points: np.ndarray) -> np.ndarray:
    """Counter-clockwise convex hull (Andrew's monotone chain) of ``points (K, 2)`` -> (H, 2)."""
    pts = sorted(set(map(tuple, np.round(np.asarray(points, dtype=float), 12))))
    if len(pts) <= 2:
        return np.array(pts)

    def cross(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower, upper = [], []
    for p in pts:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], p) <= 1e-15:
            lower.pop()
        lower.append(p)
    for p in reversed(pts):
        while len(upper) >= 2 and cross(upper[-2], upper[-1], p) <= 1e-15:
            upper.pop()
        upper.append(p)
    return np.array(lower[:-1] + upper[:-1])


def hull_halfplanes(pose_a, side_a: str, pose_b, side_b: str, margin: float) -> tuple:
    """Half-planes ``n . p <= d`` of the hull of two feet shrunk by ``margin``: (K, 2), (K,).

    The double-support polygon when both feet are on the ground (K <= 8).
    """
    corners = np.vstack([foot_corners(pose_a, side_a, margin),
                         foot_corners(pose_b, side_b, margin)])
    hull = convex_hull(corners)
    edges = np.roll(hull, -1, axis=0) - hull
    normals = np.stack([edges[:, 1], -edges[:, 0]], 1)
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    return normals, np.einsum('ij,ij->i', normals, hull)
