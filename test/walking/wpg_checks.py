"""
Independent geometry and bookkeeping for the walking generator tests (not a test module).

Foot outlines come straight from the NAO profile (``NAO.foot_outline_left``, mirrored), hulls
from scipy, yaw integrals from numpy: none of it reuses the generator's own geometry code.
"""

from humanoid_vs_ros.robot.profiles import load_profile
import numpy as np
from scipy.spatial import ConvexHull

NAO = load_profile('nao')


def outline(side, margin=0.0):
    """Return x0, x1, y0, y1 of a foot in its sole frame (NAO table), shrunk by margin."""
    x0, x1, y0, y1 = NAO.foot_outline_left
    if side == 'right':
        y0, y1 = -y1, -y0
    return x0 + margin, x1 - margin, y0 + margin, y1 - margin


def corners(pose, side, margin=0.0):
    """Return the four world corners, shape (4, 2), of a foot at pose [x, y, (z,) yaw]."""
    x0, x1, y0, y1 = outline(side, margin)
    c, s = np.cos(pose[-1]), np.sin(pose[-1])
    local = np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]])
    return np.asarray(pose[:2]) + local @ np.array([[c, s], [-s, c]])


def depth_in_polygon(point, pts):
    """Signed distance of point inside the convex hull of pts (positive inside)."""
    hull = ConvexHull(pts)
    # equations: n . x + d <= 0 inside, n unit
    return float(np.min(-(hull.equations[:, :2] @ point + hull.equations[:, 2])))


def run(gen, schedule, duration, dt=None):
    """Run gen over a schedule ``f(t) -> (vx, vy, wz)``; return samples, statuses, plans, refs."""
    dt = gen.params.control_period if dt is None else dt
    samples, statuses, plans, refs = [], [], [], []
    n = int(round(duration / dt))
    for k in range(n):
        v = schedule(k * dt)
        refs.append(v)
        s = gen.step(v)
        samples.append(s)
        statuses.append(gen.status)
        if k % gen.params.ticks_per_sample == 0:
            plans.append(gen.plan)
    return samples, statuses, plans, np.array(refs, dtype=float)


def zmp_violations(gen, samples):
    """
    Worst ZMP depth at control samples and at MPC sample instants, and the tolerance.

    Returns (min depth at all samples, min depth at re-plan instants, intersample tolerance).
    At a sampling instant the QP enforces the margin exactly; between instants the ZMP is a cubic
    whose deviation from the chord is at most max|c_ddot| T^2 / 8 (p'' = c_ddot for constant jerk).
    """
    prm = gen.params
    margin = prm.zmp_margin
    acc = np.array([np.linalg.norm(s.com_acc[:2]) for s in samples])
    tol = acc.max() * prm.sampling_period ** 2 / 8.0
    depths, depths_k = [], []
    for s in samples:
        if s.support.value == 'double':
            pts = np.vstack([corners(s.left_foot, 'left', margin),
                             corners(s.right_foot, 'right', margin)])
        else:
            side = s.support.value
            pose = s.left_foot if side == 'left' else s.right_foot
            pts = corners(pose, side, margin)
        d = depth_in_polygon(s.zmp, pts)
        depths.append(d)
        if abs(s.t / prm.sampling_period - round(s.t / prm.sampling_period)) < 1e-9:
            depths_k.append(d)
    return min(depths), min(depths_k), tol


def step_feasible(landed, tol=1e-6):
    """List of (footstep, ok) using the NAO step limits in the previous foot's frame."""
    out = []
    for step in landed:
        f, prev = step.footstep, step.prev_pose
        c, s = np.cos(prev[-1]), np.sin(prev[-1])
        d = np.array([f.x - prev[0], f.y - prev[1]])
        fwd, lat = c * d[0] + s * d[1], -s * d[0] + c * d[1]
        lat = lat if f.side == 'left' else -lat
        dyaw = np.angle(np.exp(1j * (f.yaw - prev[-1])))
        w = NAO.walking
        ok = (w['step_forward_min'] - tol <= fwd <= w['step_forward_max'] + tol
              and w['step_lateral_min'] - tol <= lat <= w['step_lateral_max'] + tol
              and abs(dyaw) <= w['step_turn_max'] + tol)
        out.append((f, ok))
    return out
