"""
Gait-cycle moving average of the visual task error (a decision the paper leaves open).

The head camera of a walking humanoid sways with the gait: the NAO's body moves +-6 to 8 cm
sideways once per gait cycle (two steps, 2 x (0.5 s single + 0.2 s double support) = 1.4 s
with ``config/wpg.yaml``), and the image error e of eq. (11) follows it. Fed to the TBG law (24),
whose gain lambda(t) of eq. (22) grows to ~1.3 1/s just before t_f, that oscillation becomes a
lateral command in phase with the sway which (measured in §5.1) enlarges the sway and leaves the
robot wherever the last steps put it when lambda falls back to lambda_0 at t_f.

:class:`MovingAverage` is a causal boxcar over the last ``window`` seconds of the piecewise-linear
interpolation of the samples (trapezoidal integral). A boxcar of length W has zeros at every
multiple of 1/W, so with W = one gait cycle it removes the sway and its harmonics; a linear
signal comes out delayed by exactly W/2. Decisions: the average covers only the history received
since the last :meth:`MovingAverage.reset` (the first sample is returned unchanged), so it is
defined from the first image on; ``window = 0`` disables the filter (the paper's law, e used as
measured). Only e is filtered; L_hat and M are taken from the latest task.
"""

from collections import deque
import math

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
