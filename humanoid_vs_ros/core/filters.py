"""
Filters of the measured task and obstacle signals fed to the laws (the paper has none).

Two filters, both off by default (the paper's laws on the measurements as they come):
:class:`MovingAverage` (arbiter ``task_filter_window``, the gait-cycle average of e) and
:class:`LowPass` (arbiter ``task_filter_time_constant`` on e and J_v, and
``obstacle_filter_time_constant`` on x_o).

**MovingAverage.** The head camera of a walking humanoid sways with the gait: the NAO's body moves
+-6 to 8 cm sideways once per gait cycle (two steps, 2 x (0.5 s single + 0.2 s double support) =
1.4 s with ``config/wpg.yaml``), and the image error e of eq. (11) follows it. Fed to the TBG law
(24), whose gain lambda(t) of eq. (22) grows to ~1.3 1/s just before t_f, that oscillation becomes
a lateral command in phase with the sway which (measured in §5.1) enlarges the sway and leaves the
robot wherever the last steps put it when lambda falls back to lambda_0 at t_f.

:class:`MovingAverage` is a causal boxcar over the last ``window`` seconds of the piecewise-linear
interpolation of the samples (trapezoidal integral). A boxcar of length W has zeros at every
multiple of 1/W, so with W = one gait cycle it removes the sway and its harmonics; a linear signal
comes out delayed by exactly W/2. Decisions: the average covers only the history received since the
last :meth:`MovingAverage.reset` (the first sample is returned unchanged), so it is defined from
the first image on; ``window = 0`` disables the filter (the paper's law, e used as measured). Only
e is filtered; L_hat and M are taken from the latest task.

**LowPass**: first-order, discretised exactly for irregular sampling. x_f_dot = (x - x_f) / tau.
Between two updates the input is taken constant (zero-order hold of the latest measurement), for
which the exact discrete update is x_f += (1 - exp(-dt / tau)) (x - x_f), dt the time since the
previous update: the result is the continuous filter's whatever the update instants. Decisions: the
filter starts at the first input (no transient from zero); tau = 0 passes the input through; time
going backwards (a restarted clock) restarts the filter at the input. Used by
:mod:`humanoid_vs_ros.core.arbiter` for the task error fed to the laws (24), (38), (39)-(40) and
for the obstacle position of (33).
"""

from collections import deque
import math
from typing import Optional

from humanoid_vs_ros.errors import InvalidInputError, InvalidParameterError
import numpy as np


class MovingAverage:
    """
    Causal time-weighted moving average of a vector signal over ``window`` seconds.

    ``update(t, x)`` adds the sample x (k,) at time t (s, non-decreasing) and returns the mean of
    the piecewise-linear signal over [max(t - window, t_first), t] (k,).
    """

    def __init__(self, window: float) -> None:
        """Create an empty filter; ``window`` in seconds, 0 = pass-through, [0, 60]."""
        if not (math.isfinite(window) and 0.0 <= window <= 60.0):
            raise InvalidParameterError(
                f'window must be in [0, 60] s, got {window!r}')
        self.window = float(window)
        self._samples: deque = deque()

    def reset(self) -> None:
        """Forget the history (e.g. when the task becomes invalid and the TBG restarts)."""
        self._samples.clear()

    def __len__(self) -> int:
        """Return the number of samples kept."""
        return len(self._samples)

    def update(self, t: float, x) -> np.ndarray:
        """
        Add sample ``x`` (k,) taken at time ``t`` (s) and return the moving average (k,).

        Raises InvalidInputError for a non-finite t or x, a t earlier than the previous sample's,
        or a change of the vector length (the caller stops the robot).
        """
        x = np.array(x, dtype=float).reshape(-1)
        if not (math.isfinite(t) and np.all(np.isfinite(x))):
            raise InvalidInputError('moving average: sample time and value must be finite')
        if self._samples:
            t_last, x_last = self._samples[-1]
            if t < t_last:
                raise InvalidInputError(
                    f'moving average: time {t} s is before the previous sample {t_last} s')
            if x.shape != x_last.shape:
                raise InvalidInputError(
                    f'moving average: sample length {x.size} != {x_last.size}')
            if t == t_last:
                self._samples.pop()
        self._samples.append((float(t), x))
        if self.window == 0.0:
            return x.copy()
        start = t - self.window
        # Keep one sample at or before the window start for the interpolation there.
        while len(self._samples) >= 2 and self._samples[1][0] <= start:
            self._samples.popleft()
        return self._mean(start)

    def _mean(self, start: float) -> np.ndarray:
        ts = np.array([s[0] for s in self._samples])
        xs = np.array([s[1] for s in self._samples])
        if len(ts) == 1 or ts[-1] <= ts[0]:
            return xs[-1].copy()
        if ts[0] < start:
            # Replace the first sample by the interpolated value at the window start.
            a = (start - ts[0]) / (ts[1] - ts[0])
            xs = xs.copy()
            xs[0] = (1.0 - a) * xs[0] + a * xs[1]
            ts = ts.copy()
            ts[0] = start
        dt = np.diff(ts)
        integral = (0.5 * (xs[1:] + xs[:-1]) * dt[:, None]).sum(axis=0)
        return integral / (ts[-1] - ts[0])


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
