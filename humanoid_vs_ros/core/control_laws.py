"""
Visual servo control laws: exponential (7)/(14), TBG (24), transforms (3)/(19), WPG input (4).

Sign convention of the paper (§3): the upper sign of "-/+" holds eye-in-hand, the lower
eye-to-hand. :class:`Configuration` carries it as ``sign`` (-1 eye-in-hand, +1 eye-to-hand), so
every law is nu = sign * gain * L_hat^-1 e and, with e_dot = -sign * L nu ((6) or (13)), the closed
loop is e_dot = -gain L L_hat^-1 e (25) in both configurations.
"""

from dataclasses import dataclass
from enum import Enum
import math
from typing import Callable, Optional

from humanoid_vs_ros.core import tbg
from humanoid_vs_ros.core.spatial import as_matrix, skew
from humanoid_vs_ros.errors import (DegenerateGeometryError, InvalidInputError,
                                    InvalidParameterError)
import numpy as np


class Configuration(str, Enum):
    """Camera configuration of Fig. 1."""

    EYE_IN_HAND = 'eye_in_hand'
    EYE_TO_HAND = 'eye_to_hand'

    @property
    def sign(self) -> float:
        """Return -1 for eye-in-hand (upper sign of -/+), +1 for eye-to-hand (lower sign)."""
        return -1.0 if self is Configuration.EYE_IN_HAND else 1.0


#: The one conditioning rule of every law ((7)/(14), (24), (38), (39)-(40), the slide law): the
#: matrix the law inverts (L_hat, or J_v = L_hat M written for nu_m) must have
#: sigma_min / sigma_max >= this. Decision: 1e-6; the package's tasks give 0.05-0.16 (IBVS L at
#: the goal with the head camera's M, d = 0.5-3.5 m), so only a zero, rank-deficient or
#: numerically singular matrix is refused, one whose inverse would be set by rounding noise.
MIN_RECIPROCAL_CONDITION = 1e-6


def check_conditioning(J, name: str) -> np.ndarray:
    """
    Return ``J`` (6, 6) as a float array if a law may invert it, else raise (the rule above).

    Raises InvalidInputError for NaN/inf and DegenerateGeometryError, naming ``name`` and the
    ratio sigma_min / sigma_max, for a zero or ill-conditioned matrix: the law refuses, and its
    callers stop the robot.
    """
    J = as_matrix(J, (6, 6), name)
    sigma = np.linalg.svd(J, compute_uv=False)
    ratio = float(sigma[-1] / sigma[0]) if sigma[0] > 0.0 else 0.0
    if not ratio >= MIN_RECIPROCAL_CONDITION:
        raise DegenerateGeometryError(
            f'{name} is {"zero" if sigma[0] == 0.0 else "singular or nearly"}: sigma_min / '
            f'sigma_max = {ratio:.3g} < {MIN_RECIPROCAL_CONDITION:g}, the law refuses')
    return J


def _solve(L_hat, e) -> np.ndarray:
    L_hat = check_conditioning(L_hat, 'L_hat')
    e = as_matrix(e, (6,), 'e')
    return np.linalg.solve(L_hat, e)


def exponential_law(e, L_hat, lam: float, config: Configuration) -> np.ndarray:
    """Return nu = -/+ lam L_hat^-1 e (6,): eq. (7) eye-in-hand, (14) eye-to-hand (baseline)."""
    if not lam > 0:
        raise InvalidParameterError(f'lam must be > 0 (1/s), got {lam}')
    return Configuration(config).sign * lam * _solve(L_hat, e)


def tbg_law(e, L_hat, t: float, params: tbg.TBGParams, config: Configuration) -> np.ndarray:
    """Return nu = -/+ lambda(t) L_hat^-1 e (6,) of eq. (24), lambda(t) the TBG gain (22)."""
    if not np.isfinite(t):
        raise InvalidInputError(f't must be finite, got {t}')
    return Configuration(config).sign * float(tbg.gain(t, params)) * _solve(L_hat, e)


def spatial_motion_transform(R, t) -> np.ndarray:
    """
    Return the 6x6 transform [[R^T, -R^T [t]x], [0, R^T]] of eqs. (3) and (19).

    (R, t) is the pose of the destination frame F expressed in the source frame C (X_C = R X_F +
    t). The matrix maps a twist given in C (linear velocity of the point at C's origin) to the same
    rigid-body twist expressed in F (linear velocity of F's origin): it is Ad of (R, t)^-1.
    Eq. (19): C the fixed camera, F the robot. Eq. (3): C the head camera, F the robot frame m,
    with (R, t) = pose of m in the camera frame (constant while the head is fixed on the body).
    """
    R = as_matrix(R, (3, 3), 'R')
    t = as_matrix(t, (3,), 't')
    T = np.zeros((6, 6))
    T[:3, :3] = R.T
    T[:3, 3:] = -R.T @ skew(t)
    T[3:, 3:] = R.T
    return T


#: Columns of nu_m realised by walking, eq. (4): v_x, v_y, w_z.
WALKING_COLUMNS = (0, 1, 5)


def wpg_input(nu_m, check: bool = True) -> np.ndarray:
    """
    Return the walking-generator input (v_x, v_y, w_z) (3,) selected from nu_m by eq. (4).

    ``nu_m`` is the robot-frame twist (x forward, y left, z up), e.g. ``spatial_motion_transform @
    nu_c``. The other three components cannot be realised by walking on flat ground and are
    dropped. The one place of the package that makes this selection; ``check`` False skips the
    finiteness check (a caller that reports a NaN itself).
    """
    nu_m = as_matrix(nu_m, (6,), 'nu_m') if check else np.asarray(nu_m, dtype=float)
    return nu_m[list(WALKING_COLUMNS)].copy()


@dataclass(frozen=True)
class CommandLimits:
    """
    The walking commands (v_x, v_y, w_z) of eq. (4) the walking layer realises unchanged.

    ``max_linear`` bounds |(v_x, v_y)| (m/s), ``max_angular`` |w_z| (rad/s); ``walker``, when
    given, returns the largest k >= 0 such that k (v_x, v_y, w_z) is walked unchanged (the walking
    generator's own anisotropic limits,
    :meth:`humanoid_vs_ros.walking.limits.WalkingLimits.max_scale`). One model for the arbiter's
    saturation, its hold prediction (which integrates the saturated command) and its
    feasibility tests. Decision: a command is scaled as a whole (its direction, hence the
    decoupling of the visual task, is kept).
    """

    max_linear: float
    max_angular: float
    walker: Optional[Callable[[np.ndarray], float]] = None

    def __post_init__(self):
        """Validate the bounds (finite, > 0)."""
        for name in ('max_linear', 'max_angular'):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0.0):
                raise InvalidParameterError(f'{name} must be finite and > 0, got {v!r}')

    def max_scale(self, cmd) -> float:
        """Return the largest k >= 0 with k cmd (3,) within every limit (inf for cmd = 0)."""
        vx, vy, wz = (float(c) for c in cmd)
        lin, ang = math.hypot(vx, vy), abs(wz)
        k = min(self.max_linear / lin if lin > 0 else math.inf,
                self.max_angular / ang if ang > 0 else math.inf)
        if self.walker is not None:
            k = min(k, float(self.walker(np.array([vx, vy, wz]))))
        return k

    def scale(self, nu_m) -> float:
        """Return the factor k in (0, 1] that :meth:`saturate` applies to nu_m (6,)."""
        return min(1.0, self.max_scale(wpg_input(nu_m, check=False)))

    def saturate(self, nu_m) -> np.ndarray:
        """Return nu_m (6,) scaled by one factor k <= 1 so that every limit holds."""
        nu_m = np.asarray(nu_m, dtype=float)
        return nu_m * self.scale(nu_m)


def walking_projection(e, J_v, weights) -> np.ndarray:
    """
    Return e projected on the range of J_v's walking columns, row-weighted (6,) (beyond (24)).

    ``e`` (6,) is a task error, ``J_v`` (6, 6) its Jacobian w.r.t. nu_m (L_hat M) and ``weights``
    (6,) >= 0 one weight per row of e. With J_s = J_v[:, (0, 1, 5)] (the twist components of
    eq. (4)) and W = diag(weights) the result is e_p = J_s x with x = (J_s^T W J_s)^-1 J_s^T W e,
    the weighted least-squares fit of e by a walking motion. The law (24) then solves
    J_v nu_m = -/+ lambda e_p exactly with nu_m = -/+ lambda x in the walking components and 0 in
    the three others: the paper's square solve of (24) followed by the selection (4) becomes a
    least-squares solve over what walking can do, and rows of e with weight 0 (e.g. measurement
    noise that only a roll or pitch could cancel) no longer reach /cmd_vel. An e already in the
    range of J_s is returned unchanged. Raises DegenerateGeometryError when the weighted rows do
    not determine the three walking components (J_s^T W J_s singular).
    """
    e = as_matrix(e, (6,), 'e')
    J_v = as_matrix(J_v, (6, 6), 'J_v')
    w = as_matrix(weights, (6,), 'weights')
    if np.any(w < 0):
        raise InvalidInputError(f'weights must be >= 0, got {w.tolist()}')
    J_s = J_v[:, WALKING_COLUMNS]
    normal = J_s.T @ (w[:, None] * J_s)
    if np.linalg.cond(normal) > 1e12:
        raise DegenerateGeometryError('weighted task rows do not determine v_x, v_y, w_z')
    return J_s @ np.linalg.solve(normal, J_s.T @ (w * e))
