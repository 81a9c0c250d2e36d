"""
Per-frame outcomes of the perception pipelines, with a ROS-free status level.

:class:`Level` has the numeric values of ``diagnostic_msgs/DiagnosticStatus`` (OK 0, WARN 1,
ERROR 2), so a node turns it into a status message without a table.
"""

from dataclasses import dataclass
import enum

import numpy as np


class Level(enum.IntEnum):
    """Severity of a frame's outcome."""

    OK = 0
    WARN = 1
    ERROR = 2


@dataclass(frozen=True)
class FrameResult:
    """
    Outcome of one tracked frame.

    ``level``, ``state`` (ok, reinitialising, lost, bad_input, no_target), ``G`` (3, 3) target ->
    current pixels or None (never set unless state is ok), ``points_target`` /
    ``points_current`` (N, 2) pixels, ``rms_px``, ``reinitialised``, ``reason``.
    """

    level: Level
    state: str
    G: np.ndarray | None = None
    points_target: np.ndarray | None = None
    points_current: np.ndarray | None = None
    rms_px: float = float('nan')
    reinitialised: bool = False
    reason: str = ''

    @property
    def inliers(self) -> int:
        """Return the number of correspondences."""
        return 0 if self.points_target is None else len(self.points_target)


def bad_input(reason: str) -> FrameResult:
    """Return the ERROR result of an unusable input (no homography)."""
    return FrameResult(Level.ERROR, 'bad_input', reason=reason)


@dataclass(frozen=True)
class ObstacleResult:
    """
    Outcome of one obstacle frame.

    ``level``, ``state`` (visible, remembered, not visible, bad input), ``position_base`` (2,)
    metres in the robot frame (x_o of eq. (33)) or None, ``distance_m``, ``radius_m``, ``age_s``
    (time since the last sighting), ``reason``, ``bound_m`` (a remembered obstacle: the error
    bound by which ``position_base`` was moved toward the robot; 0 when seen).
    """

    level: Level
    state: str
    position_base: np.ndarray | None = None
    distance_m: float = float('nan')
    radius_m: float = float('nan')
    age_s: float = float('nan')
    reason: str = ''
    bound_m: float = 0.0
