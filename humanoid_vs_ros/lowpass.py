"""
First-order low-pass filter of a measured vector, discretised exactly for irregular sampling.

x_f_dot = (x - x_f) / tau. Between two updates the input is taken constant (zero-order hold of
the latest measurement), for which the exact discrete update is
x_f += (1 - exp(-dt / tau)) (x - x_f), dt the time since the previous update: the result is the
continuous filter's whatever the update instants. Decisions: the filter starts at the first
input (no transient from zero); tau = 0 passes the input through; time going backwards (a
restarted clock) restarts the filter at the input. Used by :mod:`humanoid_vs_ros.arbiter` for
the task error fed to the laws (24), (38), (39)-(40) and for the obstacle position of (33).
"""

from typing import Optional

from humanoid_vs_ros.errors import InvalidParameterError
import numpy as np


class LowPass:
    """Stateful first-order low-pass of time constant ``tau`` (s); see module docstring."""

    def __init__(self, tau: float, name: str = 'tau'):
        """Create an empty filter; ``tau`` in [0, 60] s (``name`` is used in the error)."""
        if not (np.isfinite(tau) and 0.0 <= tau <= 60.0):
            raise InvalidParameterError(f'{name} must be in [0, 60] s, got {tau}')
        self.tau = float(tau)
        self._x: Optional[np.ndarray] = None
        self._t: Optional[float] = None

    def reset(self) -> None:
        """Forget the state: the next update returns its input."""
        self._x, self._t = None, None

    def update(self, t: float, x) -> np.ndarray:
        """Feed the measurement ``x`` (any shape, finite) at time ``t`` (s); return x_f."""
        x = np.asarray(x, dtype=float)
        if self.tau <= 0.0 or self._x is None or self._t is None or t < self._t \
                or self._x.shape != x.shape:
            self._x, self._t = x.copy(), float(t)
            return x.copy()
        alpha = 1.0 - np.exp(-(t - self._t) / self.tau)
        self._x = self._x + alpha * (x - self._x)
        self._t = float(t)
        return self._x.copy()
