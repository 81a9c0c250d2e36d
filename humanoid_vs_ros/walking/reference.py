"""
The walking generator's velocity reference: the latest command of eq. (4), with a dead band.

Decisions: a command older than ``stale_timeout`` means zero (the robot stops); so does one
inside the dead band (|(v_x, v_y)| < ``min_linear`` and |w_z| < ``min_angular``: a real
humanoid's own walk engine does not walk at a few mm/s either, and the TBG's residual command
after t_f would otherwise keep the robot stepping in place). A command's time is given with it
(the node decides: the tick it was computed for, in lockstep).
"""

import math

from humanoid_vs_ros.config import ParamSpec
import numpy as np

REFERENCE_SPECS = (
    ParamSpec('stale_timeout', 'float', '/cmd_vel older than this (sim time) means a zero '
              'reference', 's', low=0.0, high=10.0, low_open=True, default=0.5),
    ParamSpec('min_linear', 'float', 'dead band: |(v_x, v_y)| below this and |w_z| below '
              'min_angular means stop', 'm/s', low=0.0, high=0.1, default=0.002),
    ParamSpec('min_angular', 'float', 'dead band on |w_z| (together with min_linear)', 'rad/s',
              low=0.0, high=0.5, default=0.005),
)


class VelocityReference:
    """The reference (v_x, v_y, w_z) (3,) given to the walking generator at each tick."""

    def __init__(self, stale_timeout: float, min_linear: float, min_angular: float) -> None:
        """Configure the staleness and the dead band (validated values of REFERENCE_SPECS)."""
        self.stale_timeout = stale_timeout
        self.min_linear = min_linear
        self.min_angular = min_angular
        self._v = np.zeros(3)
        self._time = None
        self.stale = False

    @property
    def time(self) -> float | None:
        """Time (s) of the latest command (None: no command yet)."""
        return self._time

    def command(self, v, t: float) -> None:
        """Take the latest /cmd_vel reference (3,) (finite), of time ``t`` (s)."""
        self._v, self._time = np.asarray(v, float), float(t)

    def at(self, t: float) -> np.ndarray:
        """Return the reference at tick ``t``: the latest command, zero when stale or tiny."""
        self.stale = False
        if self._time is None:
            return np.zeros(3)
        if t - self._time > self.stale_timeout + 1e-9:
            self.stale = True
            return np.zeros(3)
        v = self._v
        if math.hypot(v[0], v[1]) < self.min_linear and abs(v[2]) < self.min_angular:
            return np.zeros(3)
        return v
