"""
Filters of the measured task and obstacle signals fed to the laws (the paper has none).

Both are off by default (the paper's laws on the measurements as they come):

* :class:`MovingAverage` (arbiter ``task_filter_window``): a causal boxcar over the last
  ``window`` seconds of the piecewise-linear interpolation of the samples (trapezoidal integral).
  Decision: with ``window`` = one gait cycle (2 x (0.5 + 0.2) s of ``config/wpg.yaml``) its zeros
  at every multiple of 1/W remove the head camera's gait sway from e of eq. (11) before the TBG
  law (24), whose gain (22) near t_f would amplify it; a linear signal comes out delayed by W/2.
  Decisions: the average covers only the history since the last :meth:`MovingAverage.reset` (the
  first sample is returned unchanged); ``window`` 0 passes e through; only e is filtered.
* :class:`LowPass` (arbiter ``task_filter_time_constant`` on e and J_v,
  ``obstacle_filter_time_constant`` on x_o of (33)): first order, x_f_dot = (x - x_f) / tau,
  discretised exactly for a zero-order hold of the latest input, x_f += (1 - exp(-dt / tau))
  (x - x_f), whatever the update instants. Decisions: it starts at the first input (no transient
  from zero); tau 0 passes the input through; time going backwards restarts it at the input.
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
