"""
The TBG plan of the visual task: its closed form, what it asks of the walker, its re-timing (§3).

A :class:`Plan` is one run of the TBG gain (22) from an anchor (t0, ||e(t0)||): the profile (23)
(``h0`` > 0 after a re-anchoring, :mod:`humanoid_vs_ros.core.tbg`) plus an optional ``boost``, a
gain that starts at t0 and decays, so that a plan re-timed while the robot walks starts at the
gain of the command it replaces (no command jump). Whatever the profile, e_dot = -lambda(t) e (25)
has the closed form ||e(t)|| = ||e(t0)|| g(t) (:meth:`Plan.factor`), (31) for the paper's plan.

Decisions (measurements behind them: README, decisions):

* What a plan asks of the walker: along the twist at unit gain nu_1 = L_hat^-1 e of the current
  error (the displacement of the linear model), the closed form asks nu(t) = lambda(t) g(t) /
  g(now) nu_1; :meth:`Plan.peak_gain` is the largest such factor over the rest of the plan
  (sampled, then raised by :data:`SAMPLING_MARGIN`), to compare with the largest gain the walking
  limits allow along nu_1 (:meth:`~humanoid_vs_ros.core.control_laws.CommandLimits.max_scale`).
* Re-timing is decided on feasibility, not on a tolerance around (31): with L_hat at the goal
  (IBVS), the fault-free loop lags (31) by up to 2.8 times (0.26 ||e0||) before catching up in
  the TBG's last seconds, as much as a detour round an obstacle does.
* The shortest plan the loop follows (:func:`reanchor_floor`): behind filters of delay tau_d the
  loop stops following the gain (22) once it exceeds 1 / tau_d, in the last ~2 tau_d of a plan
  of duration T, which it enters with the fraction ~ (pi tau_d / T)^2 of its error; T is the
  shortest that leaves at most max((pi / 20)^2, target / ||e||) of it, ``target``
  :data:`RESIDUAL_FRACTION` of the convergence threshold: 20 tau_d for a large error (the rule
  of the first re-anchoring), shorter for a small one (a residual after tf).
* Hysteresis: a plan is re-timed when it asks more than :data:`RETIME_TRIGGER` times the
  walkable gain, and the new plan is sized to the walkable gain itself; sized exactly and
  triggered at the same bound, the plan was found late again a second later as the twist turned
  (measurements: docs/decisions.md).
"""

from dataclasses import dataclass, replace
import math

from humanoid_vs_ros.core import tbg as tbg_mod
from humanoid_vs_ros.errors import InvalidParameterError
import numpy as np

#: Samples of each of the two passes of :meth:`Plan.peak_gain`.
PEAK_SAMPLES = 64
#: Relative margin added to the sampled peak (the sampling error of the smooth closed form is
#: below 1e-5 of it after the two passes of :data:`PEAK_SAMPLES`).
SAMPLING_MARGIN = 1e-3
#: A re-anchored TBG lasts at least this many loop delays for a large error (see
#: :func:`reanchor_floor`).
DELAY_FACTOR = 20.0
#: Decay time constant of a plan's boost (s); decision: of the order of the walking generator's
#: response (its velocity window is one gait cycle, 1.4 s).
BOOST_TIME_CONSTANT = 1.0
#: A running plan is late when it asks more than this times the walkable gain (module doc).
RETIME_TRIGGER = 1.1
#: A re-anchored or re-timed plan is sized to leave at most this fraction of the convergence
#: threshold unfollowed (:func:`reanchor_floor`'s ``target``). Decision: sized to the threshold
#: itself, a plan after tf ended above it (the lag of the filters carries the robot past the
#: goal) and was re-timed again (measurements: docs/decisions.md).
RESIDUAL_FRACTION = 0.2


@dataclass(frozen=True)
class Plan:
    """
    One TBG run from its anchor (t0, ||e(t0)||), with its gain and closed form.

    ``tbg`` the profile (t0 = anchor time, tf, h0, delta, lambda0), ``e0`` = ||e(t0)||, ``boost``
    (1/s) a gain added at t0 decaying with ``boost_tau`` (s).

    lambda(t) = lambda_22(t) + boost exp(-(t - t0) / boost_tau); h_dot(t0) = 0, so lambda(t0) =
    lambda0 + boost.
    """

    tbg: tbg_mod.TBGParams
    e0: float
    boost: float = 0.0
    boost_tau: float = BOOST_TIME_CONSTANT

    def __post_init__(self):
        """Validate e0 >= 0, boost >= 0, boost_tau > 0 (all finite)."""
        for name, ok in (('e0', self.e0 >= 0.0), ('boost', self.boost >= 0.0),
                         ('boost_tau', self.boost_tau > 0.0)):
            v = getattr(self, name)
            if not (math.isfinite(v) and ok):
                raise InvalidParameterError(f'plan {name} out of range: {v!r}')

    def _decay(self, t):
        s = np.maximum(np.asarray(t, dtype=float) - self.tbg.t0, 0.0)
        return np.exp(-s / self.boost_tau)

    def gain(self, t):
        """Return the gain lambda(t) (1/s): (22) of the profile plus the decaying boost."""
        return tbg_mod.gain(t, self.tbg) + self.boost * self._decay(t)

    def factor(self, t):
        """Return g(t) = ||e(t)|| / ||e(t0)|| of the closed form (31) with the boost, t >= t0."""
        boost = np.exp(-self.boost * self.boost_tau * (1.0 - self._decay(t)))
        return tbg_mod.closed_form_error(t, 1.0, self.tbg) * boost

    def error(self, t):
        """Return the planned ||e(t)|| (t >= t0)."""
        return self.e0 * self.factor(t)

    def peak_gain(self, t: float) -> float:
        """
        Return max over [t, tf] of lambda(s) g(s) / g(t) (1/s), sampled, times 1 + margin.

        The largest gain the plan asks from t on, relative to the twist at unit gain of e(t)
        (module doc). After tf it is lambda(t) (the gain only decays there). Two passes of
        :data:`PEAK_SAMPLES` samples: the whole rest, then the two intervals round the largest.
        """
        end = max(self.tbg.tf, t)
        if end <= t:
            return float(self.gain(t)) * (1.0 + SAMPLING_MARGIN)
        g_t = float(self.factor(t))
        s = np.linspace(t, end, PEAK_SAMPLES)
        demand = self.gain(s) * self.factor(s)
        i = int(np.argmax(demand))
        fine = np.linspace(s[max(i - 1, 0)], s[min(i + 1, len(s) - 1)], PEAK_SAMPLES)
        peak = max(float(demand[i]), float(np.max(self.gain(fine) * self.factor(fine))))
        return peak / g_t * (1.0 + SAMPLING_MARGIN)


def reanchor_progress(e_norm: float, e0_norm: float, t: float, plan: tbg_mod.TBGParams) -> float:
    """
    Return h_hat: the h at which the planned closed form (31) has the error ``e_norm``.

    (31) from ``plan`` (t0, delta, lambda0) and ||e(t0)|| = ``e0_norm``: ||e(t)|| = e0_norm
    exp(-lambda0 (t - t0)) (1 - h / (1 + delta)), solved for h at time ``t``; clipped to
    [0, 1 - delta] (an error larger than the first one re-anchors at 0, one below the planned
    residual near 1). A TBG re-anchored at (t, h_hat) with tf kept ends at the planned residual
    e0_norm exp(-lambda0 (tf - t0)) delta / (1 + delta) (:func:`tbg.closed_form_error`).
    """
    if not e0_norm > 0.0:
        return 0.0
    r = e_norm / e0_norm * math.exp(plan.lambda0 * (t - plan.t0))
    return float(min(max((1.0 + plan.delta) * (1.0 - r), 0.0), 1.0 - plan.delta))


def reanchor_floor(p, e_norm: float = math.inf, target: float = 0.0) -> float:
    """
    Return the shortest duration (s) of a re-anchored TBG for validated arbiter values ``p``.

    tau_d = ``task_filter_window`` / 2 + ``task_filter_time_constant``, the delay of the filters
    on e; the duration leaves at most the fraction q = max((pi / DELAY_FACTOR)^2, target /
    ``e_norm``) of the error ``e_norm`` unfollowed (module doc): pi tau_d / sqrt(q), i.e.
    DELAY_FACTOR tau_d for a large error; within [``tbg_min_duration``, ``tbg_duration``].
    """
    tau_d = 0.5 * p['task_filter_window'] + p['task_filter_time_constant']
    q = (math.pi / DELAY_FACTOR) ** 2
    if e_norm > 0.0 and math.isfinite(e_norm):
        q = max(q, target / e_norm)
    return min(max(p['tbg_min_duration'], math.pi * tau_d / math.sqrt(min(q, 1.0))),
               p['tbg_duration'])


def shortest_plan(start: Plan, k_max: float, floor: float, longest: float) -> Plan | None:
    """
    Return ``start`` with the shortest tf - t0 in [``floor``, ``longest``] it can walk, or None.

    ``start`` gives t0, h0, delta, lambda0, e0 and the boost (its tf is ignored); the plan can be
    walked when :meth:`Plan.peak_gain` at t0 stays within ``k_max`` (1/s, the largest gain the
    walking limits allow along the current twist at unit gain). The peak falls as the plan
    lengthens; bisection to 1 ms. None when even ``longest`` asks too much.
    """
    def make(duration: float) -> Plan:
        return replace(start, tbg=replace(start.tbg, tf=start.tbg.t0 + duration))

    def ok(duration: float) -> bool:
        return make(duration).peak_gain(start.tbg.t0) <= k_max

    if ok(floor):
        return make(floor)
    if not ok(longest):
        return None
    lo, hi = floor, longest
    while hi - lo > 1e-3:
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if ok(mid) else (mid, hi)
    return make(hi)
