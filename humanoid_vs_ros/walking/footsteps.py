"""
Footstep geometry: support rectangles, feasible step regions, yaw planning, saturation.

Decisions (the paper and Herdt et al. 2010 leave them open):
  * In single support the ZMP stays in the stance foot's outline shrunk by the security margin.
    Transfers use one rectangle P shared by both feet, the intersection of the left and right
    outlines in their sole frames (``outline``: the left foot's (x_min, x_max, y_min, y_max),
    :attr:`~humanoid_vs_ros.walking.params.WPGParams.foot_outline`), shrunk by the security
    margin. In double support with a previewed (variable) foot the ZMP region is
    ``(1-s) c_a + s c_b + (R_a P & R_b P)`` with ``s`` the transfer phase: a subset of the convex
    hull of both feet (each point is a convex combination of a point of each foot), and linear in
    the footstep positions. With both feet on the ground and one yaw it is the whole hull of the
    two rectangles (see ``gait``).
  * The feasible region of a footstep is a box in the previous (stance) foot's sole frame:
    forward in ``[step_forward_min, step_forward_max]``, lateral spacing in
    ``[step_lateral_min, step_lateral_max]`` to the foot's own side.
  * Foot yaws are planned before the position QP: the yaw of the trunk reference
    ``theta(t) = theta_now + omega_z (t - t_now)`` at the landing time, clamped to within
    ``step_turn_max`` of the previous foot.
  * The reference is saturated to the step limits by :mod:`humanoid_vs_ros.walking.limits`.
"""

from dataclasses import dataclass
import math

from humanoid_vs_ros.robot.profiles import side_outline
from humanoid_vs_ros.robot.walking_types import Support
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


def support_rectangle(outline, margin: float) -> tuple:
    """Return ``(x_min, x_max, y_min, y_max)`` of the shared ZMP rectangle in a sole frame, m."""
    xl0, xl1, yl0, yl1 = side_outline(outline, 'left')
    xr0, xr1, yr0, yr1 = side_outline(outline, 'right')
    return (max(xl0, xr0) + margin, min(xl1, xr1) - margin,
            max(yl0, yr0) + margin, min(yl1, yr1) - margin)


def foot_rectangle(outline, side: str, margin: float) -> tuple:
    """``(x_min, x_max, y_min, y_max)`` of one foot's own outline shrunk by ``margin``, m."""
    x0, x1, y0, y1 = side_outline(outline, side)
    return (x0 + margin, x1 - margin, y0 + margin, y1 - margin)


def support_centre(outline) -> np.ndarray:
    """Centre of the shared support rectangle in the sole frame (ZMP reference), shape (2,)."""
    x0, x1, y0, y1 = support_rectangle(outline, 0.0)
    return np.array([(x0 + x1) / 2.0, (y0 + y1) / 2.0])


def foot_corners(pose: np.ndarray, side: str, outline, margin: float = 0.0) -> np.ndarray:
    """World corners of the real outline of a foot at ``pose = [x, y, (z,) yaw]``, shape (4, 2)."""
    pose = np.asarray(pose, dtype=float)
    x0, x1, y0, y1 = side_outline(outline, side)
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
    """Tell whether ``new_pose [x, y, yaw]`` lies in the feasible region of ``prev_pose``."""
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


def support_centre_world(sample, outline) -> np.ndarray:
    """
    Return the centre (2,) of a WalkingSample's support polygon in the world frame.

    Single support: the stance sole's support-rectangle centre (the WPG's ZMP reference);
    double support: the mean of both soles' centres. ``outline``: the left foot's outline.
    """
    centre = support_centre(outline)

    def of(pose) -> np.ndarray:
        return np.asarray(pose[:2], float) + rotation(float(pose[3])) @ centre

    if sample.support == Support.LEFT:
        return of(sample.left_foot)
    if sample.support == Support.RIGHT:
        return of(sample.right_foot)
    return 0.5 * (of(sample.left_foot) + of(sample.right_foot))
