"""
Optional obstacle memory: keep an obstacle that has left the sensor's field of view.

Beyond the paper: in §5.2.2 (Fig. 17) the robot entered the security circle because the tube
left the RGB-D sensor's field of view. The memory stores the last seen obstacle position in the
current base frame and moves it with the robot's motion, so the obstacle task (eqs. (32)-(37))
keeps a position x_o while the obstacle is out of view.

Motion and its error bound (decided here; measured in the README, Decisions, "Obstacle memory"):

* Anchored: when a drift-free base pose (x, y, yaw) in a fixed frame is known at a frame (in
  eye-in-hand the servo's homography: the base in the target-view base frame, from the plane
  (n*, d*) of the target view), the obstacle is stored in that frame and recalled through the
  current pose. The error then does not grow with the walk; ``anchor_bound_m`` bounds it (two pose
  errors: the sighting's and the recall's).
* Odometry: otherwise the obstacle moves with the odometry delta between frames (the walking
  generator's plan: CoM ground point and trunk yaw, not the measured torso). Its error is
  bounded by ``odometry_bound_m`` (the plan's within-step sway differs from the torso's) plus
  ``odometry_bound_per_m`` per metre of odometry path walked on odometry alone.
* ``RememberedObstacle.bound_m`` is the sum along the way (0 when seen this frame); a pose that
  arrives while the memory holds an odometry-carried obstacle anchors it with the bound reached.
  :meth:`RememberedObstacle.conservative_position` moves x_o toward the base by the bound, so its
  distance ||x_o|| - bound is at most the true one: the obstacle task needs no change.

Forgetting (decided here): after ``forget_after_s`` without a sighting, when the remembered
position is farther than ``max_distance_m``, or after ``unseen_in_view_frames`` consecutive
frames in which the remembered position lies inside the field of view (caller-supplied test)
but nothing is detected (the obstacle was removed). A depth frame with invalid input carries no
information and changes nothing but the age.

Association (decided here): the obstacle task (32)-(37) takes one obstacle, the nearest. A
sighting replaces the memory unless the remembered obstacle is outside the field of view (so it
cannot be in this frame), nearer to the robot than the sighting and farther than
``associate_distance_m`` from it: that sighting is another object (in §5.2.2, the target's wall
once the tube is beside the robot), and replacing the memory with it would forget the tube the
robot is walking around. The remembered obstacle is then returned (and keeps ageing).
"""

from dataclasses import dataclass
import enum
import math
from typing import Callable, Optional

from humanoid_vs_ros.errors import InvalidInputError, InvalidParameterError
from humanoid_vs_ros.vision.obstacle_depth import ObstacleObservation, ObstacleStatus
import numpy as np


class ObstacleSource(enum.Enum):
    """Where the returned obstacle position comes from."""

    SEEN = 'seen'
    REMEMBERED = 'remembered'
    NONE = 'none'


@dataclass(frozen=True)
class MemoryParams:
    """Obstacle memory parameters (``config/vision.yaml``, ``obstacle_detector.memory``)."""

    enabled: bool = True
    forget_after_s: float = 15.0
    max_distance_m: float = 5.0
    unseen_in_view_frames: int = 5
    associate_distance_m: float = 0.3
    anchor_bound_m: float = 0.035
    odometry_bound_m: float = 0.05
    odometry_bound_per_m: float = 0.02

    def __post_init__(self):
        """Validate ranges; raise InvalidParameterError naming the parameter."""
        for name in ('forget_after_s', 'max_distance_m', 'unseen_in_view_frames',
                     'associate_distance_m'):
            v = getattr(self, name)
            if not np.isfinite(v) or v <= 0:
                raise InvalidParameterError(f'{name} must be > 0, got {v}')
        for name in ('anchor_bound_m', 'odometry_bound_m', 'odometry_bound_per_m'):
            v = getattr(self, name)
            if not np.isfinite(v) or v < 0:
                raise InvalidParameterError(f'{name} must be >= 0, got {v}')


@dataclass(frozen=True)
class RememberedObstacle:
    """
    Obstacle estimate in the current base frame (x forward, y left, metres).

    ``position_base`` (2,) or None: the estimate; ``radius_m`` (NaN if unknown); ``age_s``: time
    since the last sighting (0 when seen this frame); ``bound_m``: the estimate is within this
    distance of the obstacle (module docstring; 0 when seen); ``anchored``: recalled through a
    drift-free pose this frame.
    """

    source: ObstacleSource
    position_base: Optional[np.ndarray] = None
    radius_m: float = float('nan')
    age_s: float = float('nan')
    bound_m: float = 0.0
    anchored: bool = False

    @property
    def available(self) -> bool:
        """Return True when a position is known, seen or remembered."""
        return self.position_base is not None

    def conservative_position(self) -> Optional[np.ndarray]:
        """
        Return x_o (2,) moved toward the base by ``bound_m``: ||x_o|| - bound, same bearing.

        Decision: at most as far as the true obstacle whenever the estimate is within its bound
        (triangle inequality); clamped at 1 mm so the bearing, the gradient of (32), stays defined.
        """
        if self.position_base is None:
            return None
        p = np.asarray(self.position_base, np.float64)
        r = float(np.linalg.norm(p))
        if self.bound_m <= 0.0 or r == 0.0:
            return _ro(p)
        return _ro(p * (max(r - self.bound_m, 1e-3) / r))


def _pose_matrix(xy_yaw) -> np.ndarray:
    """Return the SE(2) matrix (3, 3) of a pose (x, y, yaw)."""
    x, y, a = (float(v) for v in xy_yaw)
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, x], [s, c, y], [0.0, 0.0, 1.0]])


def relative_pose(prev_xy_yaw, cur_xy_yaw) -> np.ndarray:
    """
    Return the base motion between two odometry poses (x, y, yaw) in the odom frame.

    Returns (dx, dy, dyaw): the current base pose expressed in the previous base frame.
    """
    x0, y0, a0 = (float(v) for v in prev_xy_yaw)
    x1, y1, a1 = (float(v) for v in cur_xy_yaw)
    c, s = np.cos(a0), np.sin(a0)
    dx, dy = x1 - x0, y1 - y0
    dyaw = (a1 - a0 + np.pi) % (2 * np.pi) - np.pi
    return np.array([c * dx + s * dy, -s * dx + c * dy, dyaw])


class ObstacleMemory:
    """Obstacle memory driven by odometry deltas, drift-free poses and per-frame observations."""

    def __init__(self, params: MemoryParams = MemoryParams()):
        """Start empty."""
        self.params = params
        self.reset()

    def reset(self) -> None:
        """Forget everything."""
        self._p_base = None
        self._radius = float('nan')
        self._last_seen = None
        self._unseen_in_view = 0
        self._bound = 0.0            # m, the error bound of _p_base
        self._on_odometry = False    # _p_base carried by odometry since the last fix
        self._p_anchor = None        # (2,) the obstacle in the anchor frame, or None
        self._bound_anchor = 0.0     # m, bound of _p_base when the anchor was set
        self._anchored = False       # recalled through a pose at the latest update

    def propagate(self, delta_base, walked_m: Optional[float] = None) -> None:
        """
        Move the remembered obstacle by the robot motion ``delta_base`` = (dx, dy, dyaw).

        ``delta_base``: the new base pose expressed in the previous base frame (metres, rad), as
        returned by ``relative_pose``. p_new = R(-dyaw) (p_old - (dx, dy)). ``walked_m``: the
        odometry path length of the motion (default hypot(dx, dy)); the bound grows by
        ``odometry_bound_per_m`` per metre of it, plus ``odometry_bound_m`` once per odometry leg.
        """
        d = np.asarray(delta_base, np.float64).ravel()
        if d.shape != (3,) or not np.all(np.isfinite(d)):
            raise InvalidInputError(f'delta_base must be 3 finite values (dx, dy, dyaw), got {d}')
        walked = math.hypot(d[0], d[1]) if walked_m is None else float(walked_m)
        if not np.isfinite(walked) or walked < 0:
            raise InvalidInputError(f'walked_m must be finite and >= 0, got {walked_m}')
        if self._p_base is None:
            return
        c, s = np.cos(d[2]), np.sin(d[2])
        q = self._p_base - d[:2]
        self._p_base = np.array([c * q[0] + s * q[1], -s * q[0] + c * q[1]])
        if not self._on_odometry:
            self._bound += self.params.odometry_bound_m
            self._on_odometry = True
        self._bound += self.params.odometry_bound_per_m * walked

    def _anchor(self, T_anchor_base: Optional[np.ndarray]) -> None:
        """Recall the obstacle through the drift-free pose, or anchor it there (module doc)."""
        self._anchored = False
        if T_anchor_base is None or self._p_base is None:
            return
        if self._p_anchor is None:
            self._p_anchor = (T_anchor_base @ [*self._p_base, 1.0])[:2]
            self._bound_anchor = self._bound
            return
        self._p_base = np.linalg.solve(T_anchor_base, [*self._p_anchor, 1.0])[:2]
        self._bound = self._bound_anchor + self.params.anchor_bound_m
        self._on_odometry = False
        self._anchored = True

    def _keeps_remembered(self, observation: ObstacleObservation, in_view) -> bool:
        """Return True when the sighting must not replace the remembered obstacle (module doc)."""
        p = self.params
        if not p.enabled or self._p_base is None or in_view is None or in_view(self._p_base):
            return False
        seen = np.asarray(observation.position_base, np.float64)
        return bool(np.linalg.norm(seen - self._p_base) > p.associate_distance_m
                    and np.linalg.norm(self._p_base) < np.linalg.norm(seen))

    def update(self, observation: ObstacleObservation, stamp_s: float,
               in_view: Optional[Callable[[np.ndarray], bool]] = None,
               base_pose=None) -> RememberedObstacle:
        """
        Fuse this frame's observation; return the obstacle to use.

        ``in_view(p_base (2,)) -> bool`` (optional) says whether a ground point would be inside
        the sensor's field of view and range; used to forget removed obstacles and to keep a
        nearer out-of-view obstacle over a farther sighting (module doc, association).
        ``base_pose`` (3,) (optional): the drift-free base pose (x, y, yaw) of this frame in a
        frame fixed for the memory's lifetime (module doc, anchored).
        """
        p = self.params
        T = None
        if base_pose is not None:
            b = np.asarray(base_pose, np.float64).ravel()
            if b.shape != (3,) or not np.all(np.isfinite(b)):
                raise InvalidInputError(f'base_pose must be 3 finite values (x, y, yaw), got {b}')
            T = _pose_matrix(b)
        if p.enabled:
            self._anchor(T)
        if observation.visible and not self._keeps_remembered(observation, in_view):
            self._p_base = np.array(observation.position_base, np.float64)
            self._radius = observation.radius_m
            self._last_seen = float(stamp_s)
            self._unseen_in_view = 0
            self._bound, self._on_odometry, self._bound_anchor = 0.0, False, 0.0
            self._p_anchor = None if T is None else (T @ [*self._p_base, 1.0])[:2]
            return RememberedObstacle(ObstacleSource.SEEN, _ro(self._p_base), self._radius, 0.0)
        if not p.enabled or self._p_base is None:
            return RememberedObstacle(ObstacleSource.NONE)
        age = float(stamp_s) - self._last_seen
        if observation.status is ObstacleStatus.NOT_VISIBLE and in_view is not None:
            if in_view(self._p_base):
                self._unseen_in_view += 1
            else:
                self._unseen_in_view = 0
        if (age > p.forget_after_s or np.linalg.norm(self._p_base) > p.max_distance_m
                or self._unseen_in_view >= p.unseen_in_view_frames):
            self.reset()
            return RememberedObstacle(ObstacleSource.NONE)
        return RememberedObstacle(ObstacleSource.REMEMBERED, _ro(self._p_base), self._radius, age,
                                  self._bound, self._anchored)


def _ro(a):
    """Read-only copy."""
    a = np.array(a, np.float64)
    a.flags.writeable = False
    return a
