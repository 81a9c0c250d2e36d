"""
A small scripted walking reference (footsteps -> WalkingSample) for the simulation tests.

Not the project's walking pattern generator: a fixed footstep sequence from piecewise-constant
velocity segments, a ZMP reference that stays on the stance sole during single support and moves
linearly between soles during double support, and a CoM trajectory from Kajita's ZMP preview
controller on the cart-table model ``p = c - (z_c / g) c_ddot`` (jerk input, optimal preview gains
from the discrete Riccati equation), so the CoM reference is dynamically consistent with the ZMP
(up to the preview controller's small tracking error). Swing feet follow a minimum-jerk path in
(x, y, yaw) with a ``64 s^3 (1 - s)^3`` height bump (zero velocity at lift-off and touch-down).
"""

from dataclasses import dataclass
import math

from humanoid_vs_ros.errors import InvalidParameterError
from humanoid_vs_ros.robot.profiles import load_profile
from humanoid_vs_ros.robot.walking_types import Footstep, Support, WalkingSample
from humanoid_vs_ros.walking.params import GRAVITY
import numpy as np
import scipy.linalg

#: The robot the scripted gait is sized for (CoM height, step limits).
_WALK = load_profile().walking


@dataclass(frozen=True)
class GaitParams:
    """
    Timing and geometry of the scripted gait.

    Fields:
        dt: sample period (s). t_single / t_double: single / double support durations (s).
        com_height: constant CoM height (m). half_spacing: nominal lateral sole offset from the
        base (m). step_height: swing-foot apex height (m). zmp_offset_x: ZMP position ahead of the
        sole origin in the sole frame (m). preview_time: preview horizon (s). t_start / t_end:
        standing time before the first step / after the last (s).
    """

    dt: float = 0.01
    t_single: float = 0.35
    t_double: float = 0.15
    com_height: float = _WALK['com_height']
    half_spacing: float = 0.05
    step_height: float = 0.02
    zmp_offset_x: float = 0.0
    preview_time: float = 1.6
    t_start: float = 1.0
    t_end: float = 1.5

    def __post_init__(self):
        """Validate ranges."""
        checks = {'dt': (self.dt, 1e-3, 0.05), 't_single': (self.t_single, 0.1, 2.0),
                  't_double': (self.t_double, 0.02, 2.0),
                  'com_height': (self.com_height, 0.1, 0.4),
                  'half_spacing': (self.half_spacing, 0.044, 0.08),
                  'step_height': (self.step_height, 0.0, 0.08),
                  'zmp_offset_x': (self.zmp_offset_x, -0.04, 0.1),
                  'preview_time': (self.preview_time, 0.2, 5.0),
                  't_start': (self.t_start, 0.2, 60.0), 't_end': (self.t_end, 0.2, 60.0)}
        for name, (v, lo, hi) in checks.items():
            if not (math.isfinite(v) and lo <= v <= hi):
                raise InvalidParameterError(f'GaitParams.{name}={v} outside [{lo}, {hi}]')


def _wrap(a: float) -> float:
    """Wrap an angle to (-pi, pi]."""
    return math.atan2(math.sin(a), math.cos(a))


def _compose(pose: np.ndarray, dx: float, dy: float, dyaw: float) -> np.ndarray:
    """Return pose (x, y, yaw) moved by (dx, dy) in its own frame and rotated by dyaw."""
    c, s = math.cos(pose[2]), math.sin(pose[2])
    return np.array([pose[0] + c * dx - s * dy, pose[1] + s * dx + c * dy, pose[2] + dyaw])


def footsteps_from_velocity(segments, gait: GaitParams = GaitParams(),
                            start=(0.0, 0.0, 0.0)) -> list:
    """
    Return the footstep list [(side, x, y, yaw)] for velocity segments.

    ``segments``: iterable of (duration s, vx m/s, vy m/s, wz rad/s) in the base frame.
    The swing side alternates (the first step is taken by the foot on the side of the first
    lateral or turning motion, left otherwise); each landing pose is the base pose at the end of
    the step plus the nominal lateral offset, clamped relative to the stance foot to NAO's step
    limits (lateral spacing between ``2 half_spacing`` and 0.16 m, forward -0.04 ... 0.08 m, turn
    +-0.5 rad; the plan then lags the command). Two final steps bring the feet side by side.
    """
    T = gait.t_single + gait.t_double
    base = np.array(start, dtype=float)
    feet = {'left': _compose(base, 0.0, gait.half_spacing, 0.0),
            'right': _compose(base, 0.0, -gait.half_spacing, 0.0)}
    segs = [tuple(float(v) for v in s) for s in segments]
    first = next(((vy, wz) for _, _, vy, wz in segs if abs(vy) + abs(wz) > 0), (0.0, 0.0))
    side = 'right' if (first[0] < 0 or (first[0] == 0 and first[1] < 0)) else 'left'
    steps = []

    def place(side_, target):
        other = 'right' if side_ == 'left' else 'left'
        stance = feet[other]
        sgn = 1.0 if side_ == 'left' else -1.0
        c, s = math.cos(stance[2]), math.sin(stance[2])
        dx, dy = target[0] - stance[0], target[1] - stance[1]
        lx, ly = c * dx + s * dy, -s * dx + c * dy
        ly = sgn * min(max(sgn * ly, 2 * gait.half_spacing), _WALK['step_lateral_max'])
        lx = min(max(lx, _WALK['step_forward_min']), _WALK['step_forward_max'])
        dyaw = _wrap(target[2] - stance[2])
        dyaw = min(max(dyaw, -_WALK['step_turn_max']), _WALK['step_turn_max'])
        p = np.array([stance[0] + c * lx - s * ly, stance[1] + s * lx + c * ly,
                      stance[2] + dyaw])
        feet[side_] = p
        steps.append((side_, float(p[0]), float(p[1]), float(p[2])))

    for duration, vx, vy, wz in segs:
        for _ in range(int(round(duration / T))):
            base = _compose(base, vx * T, vy * T, wz * T)
            sgn = 1.0 if side == 'left' else -1.0
            place(side, _compose(base, 0.0, sgn * gait.half_spacing, 0.0))
            side = 'right' if side == 'left' else 'left'
    if steps:
        for _ in range(2):
            sgn = 1.0 if side == 'left' else -1.0
            other = feet['right' if side == 'left' else 'left']
            place(side, _compose(other, 0.0, sgn * 2 * gait.half_spacing, 0.0))
            side = 'right' if side == 'left' else 'left'
    return steps


def preview_gains(gait: GaitParams) -> tuple:
    """
    Return (A, B, C, K, F) of the cart-table ZMP preview controller (Kajita 2003).

    State [c, c_dot, c_ddot], jerk input, output ZMP ``C x``; cost sum 1 (p - p_ref)^2 + 1e-7 u^2.
    Control: ``u_k = -K x_k + sum_j F[j] p_ref[k + 1 + j]``.
    """
    dt, zc = gait.dt, gait.com_height
    A = np.array([[1.0, dt, dt * dt / 2], [0.0, 1.0, dt], [0.0, 0.0, 1.0]])
    B = np.array([[dt ** 3 / 6], [dt * dt / 2], [dt]])
    C = np.array([[1.0, 0.0, -zc / GRAVITY]])
    Qe, R = 1.0, 1e-7
    P = scipy.linalg.solve_discrete_are(A, B, Qe * C.T @ C, np.array([[R]]))
    S = (R + B.T @ P @ B).item()
    K = (B.T @ P @ A) / S
    Ac = A - B @ K
    n = int(round(gait.preview_time / dt))
    F = np.empty(n)
    v = C.T * Qe
    for j in range(n):
        F[j] = (B.T @ v).item() / S
        v = Ac.T @ v
    return A, B, C, K.ravel(), F


def _min_jerk(s: np.ndarray) -> np.ndarray:
    """Minimum-jerk profile 10 s^3 - 15 s^4 + 6 s^5 on [0, 1]."""
    return s ** 3 * (10 - 15 * s + 6 * s * s)


class ScriptedWalk:
    """Offline WalkingSample sequence for a footstep list (see module docstring)."""

    def __init__(self, steps: list, gait: GaitParams = GaitParams(), start=(0.0, 0.0, 0.0)):
        """Plan ZMP, CoM and feet for ``steps`` [(side, x, y, yaw)] from standing at ``start``."""
        self.gait = g = gait
        base = np.array(start, dtype=float)
        feet = {'left': _compose(base, 0.0, g.half_spacing, 0.0),
                'right': _compose(base, 0.0, -g.half_spacing, 0.0)}
        self.initial_feet = {k: v.copy() for k, v in feet.items()}
        T = g.t_single + g.t_double
        n_total = int(round((g.t_start + len(steps) * T + g.t_end) / g.dt)) + 1
        t = np.arange(n_total) * g.dt
        self.t = t

        def zmp_of(p):
            return _compose(p, g.zmp_offset_x, 0.0, 0.0)[:2]

        zmp = np.empty((n_total, 2))
        left = np.empty((n_total, 4))
        right = np.empty((n_total, 4))
        support = []
        mid0 = (zmp_of(feet['left']) + zmp_of(feet['right'])) / 2
        # Phases: [0, t_start - t_double) stand at mid; then per step: double support moving the
        # ZMP to the stance sole, then single support (swing).
        events = []
        tk = g.t_start - g.t_double
        prev_zmp = mid0
        for side, x, y, yaw in steps:
            stance = 'right' if side == 'left' else 'left'
            zs = zmp_of(feet[stance])
            events.append((tk, tk + g.t_double, prev_zmp, zs, None))
            start_pose = feet[side].copy()
            target = np.array([x, y, start_pose[2] + _wrap(yaw - start_pose[2])])
            events.append((tk + g.t_double, tk + T, zs, zs, (side, start_pose, target)))
            feet[side] = target
            prev_zmp = zs
            tk += T
        mid_end = (zmp_of(feet['left']) + zmp_of(feet['right'])) / 2
        events.append((tk, tk + g.t_double, prev_zmp, mid_end, None))
        self.final_feet = {k: v.copy() for k, v in feet.items()}
        self.footsteps = tuple(Footstep(side=s, x=x, y=y, yaw=yaw,
                                        t_land=g.t_start + (i + 1) * T - g.t_double)
                               for i, (s, x, y, yaw) in enumerate(steps))
        cur = {k: np.append(v[:2], [0.0, v[2]]) for k, v in self.initial_feet.items()}
        ev = 0
        for i, ti in enumerate(t):
            while ev < len(events) and ti >= events[ev][1] - 1e-9:
                if events[ev][4] is not None:
                    side, _, target = events[ev][4]
                    cur[side] = np.array([target[0], target[1], 0.0, target[2]])
                ev += 1
            if ev < len(events) and ti >= events[ev][0] - 1e-9:
                t0, t1, z0, z1, swing = events[ev]
                s = (ti - t0) / (t1 - t0)
                zmp[i] = z0 + (z1 - z0) * s
                if swing is None:
                    support.append(Support.DOUBLE)
                else:
                    side, p0, p1 = swing
                    m = _min_jerk(np.array(s))
                    p = p0 + (p1 - p0) * m
                    z = g.step_height * 64 * s ** 3 * (1 - s) ** 3
                    cur[side] = np.array([p[0], p[1], z, p[2]])
                    support.append(Support.RIGHT if side == 'left' else Support.LEFT)
            else:
                zmp[i] = prev_zmp if ev >= len(events) else mid0
                if ev >= len(events):
                    zmp[i] = mid_end
                support.append(Support.DOUBLE)
            left[i], right[i] = cur['left'], cur['right']
        self.zmp_ref, self.left, self.right, self.support = zmp, left, right, support
        self.com = self._preview(zmp, mid0)

    def _preview(self, zmp: np.ndarray, mid0: np.ndarray) -> np.ndarray:
        """Run the preview controller on both axes; return states, shape (N, 3, 2)."""
        A, B, C, K, F = preview_gains(self.gait)
        n, N = len(zmp), len(F)
        pad = np.vstack([zmp, np.repeat(zmp[-1:], N + 1, axis=0)])
        x = np.zeros((3, 2))
        x[0] = mid0
        out = np.empty((n, 3, 2))
        for k in range(n):
            out[k] = x
            u = -K @ x + F @ pad[k + 1:k + 1 + N]
            x = A @ x + B @ u[None, :]
        return out

    def __len__(self) -> int:
        """Return the number of samples."""
        return len(self.t)

    def sample(self, k: int) -> WalkingSample:
        """Return the k-th WalkingSample."""
        g = self.gait
        c = self.com[k]
        yaw = (self.left[k, 3] + self.right[k, 3]) / 2
        upcoming = tuple(f for f in self.footsteps if f.t_land > self.t[k])[:3]
        return WalkingSample(
            t=float(self.t[k]), com_pos=np.array([c[0, 0], c[0, 1], g.com_height]),
            com_vel=np.array([c[1, 0], c[1, 1], 0.0]), com_acc=np.array([c[2, 0], c[2, 1], 0.0]),
            zmp=c[0] - g.com_height / GRAVITY * c[2], left_foot=self.left[k].copy(),
            right_foot=self.right[k].copy(), trunk_yaw=float(yaw), support=self.support[k],
            footsteps=upcoming)

    def samples(self):
        """Iterate over all samples."""
        for k in range(len(self)):
            yield self.sample(k)

    def planned_base_displacement(self) -> np.ndarray:
        """Return the planned (dx, dy, dyaw) of the feet midpoint from start to end."""
        a = (self.initial_feet['left'] + self.initial_feet['right']) / 2
        b = (self.final_feet['left'] + self.final_feet['right']) / 2
        return b - a
