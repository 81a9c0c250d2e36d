"""
Filters of the measured task and obstacle signals fed to the laws (the paper has none).

All are off by default (the paper's laws on the measurements as they come):

* :class:`MovingAverage` (arbiter ``task_filter_window``): a causal boxcar over the last
  ``window`` seconds of the piecewise-linear interpolation of the samples (trapezoidal integral).
  Decision: with ``window`` = one gait cycle (2 x (0.5 + 0.2) s, the robot profile's
  ``walking``) its zeros at every multiple of 1/W remove the head camera's gait sway from e of
  eq. (11) before the TBG law (24), whose gain (22) near t_f would amplify it; a linear signal
  comes out delayed by W/2.
  Decisions: the average covers only the history since the last :meth:`MovingAverage.reset` (the
  first sample is returned unchanged); ``window`` 0 passes e through; only e is filtered.
* :class:`WalkAverage` (arbiter ``task_filter_walk``, beyond the paper): the same average
  plus the change of e that the commanded walk predicts over the window, so that it is no
  longer delayed: e(t) = MA(t) + (1/W) int_{t-W}^{t} (r - t + W) e_dot(r) dr for any e whose
  rate e_dot is known, the triangle-weighted integral of the rates it is given (the law's
  prediction -/+ J_v nu_w of (6)/(13),
  :func:`humanoid_vs_ros.core.prediction.predicted_error_rate`).
  Decision: the walking robot's trunk carrying the eye-to-hand pattern sways +-6 cm sideways at
  the gait frequency while its gait-cycle mean follows the command with no measurable lag (README,
  decisions): the average removes what the command cannot predict (the sway) and the command
  replaces the W/2 lag the average adds. Exact on a constant-twist walk with a sway of period W.
* :class:`LowPass` (arbiter ``task_filter_time_constant`` on e and J_v,
  ``obstacle_filter_time_constant`` on x_o of (33)): first order, x_f_dot = (x - x_f) / tau, of
  the input held from the instant it is given to the next one (zero-order hold), integrated
  exactly: an update at t first runs the previous input over the elapsed time, x_f += (1 -
  exp(-dt / tau)) (x_prev - x_f), then holds x. Decision: the output is then the continuous
  filter's sampled at t whatever the update instants (every 10 ms tick or only at frames and
  re-plans); the earlier form, x_f += (1 - exp(-dt / tau)) (x - x_f), applied a new input over
  the whole time since the previous update, which multi-rate made up to 0.1 s instead of one
  0.01 s tick. Decisions: it starts at the first input (no transient from zero); tau 0 passes
  the input through; time going backwards restarts it at the input.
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

    def span_start(self, t: float) -> float:
        """Return the start (s) of the interval averaged at t: max(t - window, first sample)."""
        if not self._samples:
            return t
        return max(t - self.window, self._samples[0][0])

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


class WalkAverage:
    """
    :class:`MovingAverage` over ``window`` s with its lag compensated by known rates (module doc).

    ``integrate(t0, t1, rate)`` gives the predicted rate e_dot (k,) held over [t0, t1] (s);
    ``update(t, x)`` adds the sample x (k,) at t and returns MA(t) + (1/W') int_{s}^{t} (r - s)
    e_dot(r) dr, s = :meth:`MovingAverage.span_start` and W' = t - s (W' = ``window`` once the
    window has filled). Rates before s are forgotten; a rate interval not given counts as 0.
    """

    def __init__(self, window: float) -> None:
        """Create an empty filter; ``window`` in (0, 60] s."""
        if not (math.isfinite(window) and 0.0 < window <= 60.0):
            raise InvalidParameterError(f'window must be in (0, 60] s, got {window!r}')
        self.average = MovingAverage(window)
        self._rates: deque = deque()   # (t0, t1, rate (k,)), in time order

    @property
    def window(self) -> float:
        """Return the averaging span W (s)."""
        return self.average.window

    def reset(self) -> None:
        """Forget the samples and the rates."""
        self.average.reset()
        self._rates.clear()

    def integrate(self, t0: float, t1: float, rate) -> None:
        """
        Add the rate e_dot (k,) held over [t0, t1] (s, t1 >= t0); empty intervals are ignored.

        Raises InvalidInputError for a non-finite input or an interval before the previous one.
        """
        rate = np.array(rate, dtype=float).reshape(-1)
        if not (math.isfinite(t0) and math.isfinite(t1) and np.all(np.isfinite(rate))):
            raise InvalidInputError('walk average: rate and its interval must be finite')
        if t1 <= t0:
            return
        if self._rates and t0 < self._rates[-1][1] - 1e-12:
            raise InvalidInputError(f'walk average: rate interval [{t0}, {t1}] s starts before '
                                    f'the previous one ends ({self._rates[-1][1]} s)')
        self._rates.append((float(t0), float(t1), rate))

    def update(self, t: float, x) -> np.ndarray:
        """Add the sample x (k,) at t (s) and return the compensated average (k,)."""
        x = np.array(x, dtype=float).reshape(-1)
        for _, _, rate in self._rates:
            if rate.shape != x.shape:
                raise InvalidInputError(
                    f'walk average: rate length {rate.size} != sample length {x.size}')
        mean = self.average.update(t, x)
        start = self.average.span_start(t)
        while self._rates and self._rates[0][1] <= start:
            self._rates.popleft()
        span = t - start
        corr = np.zeros_like(mean)
        for t0, t1, rate in self._rates:
            a, b = max(t0, start) - start, min(t1, t) - start
            if b > a:
                corr += rate * (0.5 * (b * b - a * a) / span)
        return mean + corr


class LowPass:
    """Stateful first-order low-pass of time constant ``tau`` (s); see module docstring."""

    def __init__(self, tau: float, name: str = 'tau'):
        """Create an empty filter; ``tau`` in [0, 60] s (``name`` is used in the error)."""
        if not (np.isfinite(tau) and 0.0 <= tau <= 60.0):
            raise InvalidParameterError(f'{name} must be in [0, 60] s, got {tau}')
        self.tau = float(tau)
        self._x: Optional[np.ndarray] = None
        self._t: Optional[float] = None
        self._held: Optional[np.ndarray] = None   # the input held since the last update

    def reset(self) -> None:
        """Forget the state: the next update returns its input."""
        self._x, self._t, self._held = None, None, None

    def update(self, t: float, x) -> np.ndarray:
        """Feed the measurement ``x`` (any shape, finite) at time ``t`` (s); return x_f(t)."""
        x = np.asarray(x, dtype=float)
        if self.tau <= 0.0 or self._x is None or self._t is None or t < self._t \
                or self._x.shape != x.shape:
            self._x, self._t, self._held = x.copy(), float(t), x.copy()
            return x.copy()
        alpha = 1.0 - np.exp(-(t - self._t) / self.tau)
        self._x = self._x + alpha * (self._held - self._x)
        self._t, self._held = float(t), x.copy()
        return self._x.copy()
