"""
The supervision of the task stream: from the measured e to the robot twist nu_m at every tick (§3).

:class:`ServoArbiter` runs the law choice of :class:`~humanoid_vs_ros.core.arbiter.Arbiter`
on the task stream: the task's arrival and staleness, the hold and its prediction, the TBG's start,
restart, re-anchoring and re-timing (:mod:`humanoid_vs_ros.core.tbg_plan`), both filters and the
walking limits; configured once with the arbiter node's parameters
(:data:`~humanoid_vs_ros.core.arbiter.ARBITER_SPECS`), one :meth:`ServoArbiter.step` per control
tick; its node only converts messages.

Decisions (measurements behind them: docs/control.md, docs/decisions.md):

* A missing frame is not a lost target: a task older than
  ``stale_timeout`` (frames missed) is held up to ``hold_time``: the TBG clock runs on and the law
  gets e + de, de the change since the task's tick under nu_w, the walking part (4) of the
  saturated command, held over each tick (:class:`~humanoid_vs_ros.core.prediction.
  HoldPrediction`): IBVS through the frame's homography displaced by the robot's motion (exact),
  PBVS or a task without geometry by e_dot = -/+ J_v nu_w of (6)/(13), J_v = L_hat M; the next
  task resumes with its own e, no restart. Until ``stale_timeout`` the task is used as is, so
  on-time frames give the paper's law unchanged.
* After a stop (declared loss, a gap beyond ``hold_time``, a failure) the
  next task starts the TBG again; ``reacquisition: keep_tf`` re-anchors it on the current error:
  t0 = now, h0 = the h at which the first start's closed form (31) has ||e||
  (:func:`~humanoid_vs_ros.core.tbg_plan.reanchor_progress`), so that with tf kept (31) still
  ends at the planned residual; tf is kept when the plan to it is walkable (its peak gain,
  :meth:`~humanoid_vs_ros.core.tbg_plan.Plan.peak_gain`, within the walking limits along the
  twist) and lasts at least the shortest TBG the loop's delays allow
  (:func:`~humanoid_vs_ros.core.tbg_plan.reanchor_floor`), else tf = now + the shortest plan
  that is (:func:`~humanoid_vs_ros.core.tbg_plan.shortest_plan`; :class:`Activation` says which
  and why).
* Beyond the paper, ``retime``: the running plan is compared with what the walker can deliver
  at every tick and re-timed when the robot is late (:meth:`ServoArbiter._watch`).
  ``restart`` is the paper's t0 = now, tf = now + ``tbg_duration``.
* A task, obstacle or external twist counts from the control tick that
  first uses it (its time stamp is that tick's time), not from its arrival: the same inputs give
  the same commands whatever the transport's timing.
* ``task_filter_window`` > 0 replaces e, on arrival, by its moving average
  over that window (:class:`~humanoid_vs_ros.core.filters.MovingAverage`, one gait cycle removes
  the head camera's sway); it restarts with the TBG, not after a hold (its trapezoid bridges the
  gap). ``task_filter_walk`` (beyond the paper) adds the change the commanded walk predicts over
  the window (:class:`~humanoid_vs_ros.core.filters.WalkAverage`, the rates of the hold's
  prediction), and the law gets e + de at every tick, on-time frames too: the prediction since
  the frame.
* The robot stops (zero nu_m) when the task is declared lost
  (:meth:`ServoArbiter.lose_task`), older than max(``stale_timeout``, ``hold_time``), malformed,
  when a law fails or refuses an ill-conditioned L_hat M
  (:func:`~humanoid_vs_ros.core.control_laws.check_conditioning`), or when an external twist
  is not six finite numbers; the twist is scaled uniformly into the walking limits
  (:class:`~humanoid_vs_ros.core.control_laws.CommandLimits`).
"""

from collections import deque
from dataclasses import dataclass, replace
import math
from typing import Mapping, Optional

from humanoid_vs_ros.config import defaults
from humanoid_vs_ros.core import hierarchy
from humanoid_vs_ros.core import tbg as tbg_mod
from humanoid_vs_ros.core.arbiter import (Arbiter, arbiter_params, ARBITER_SPECS, ArbiterOutput,
                                          VisualLaw)
from humanoid_vs_ros.core.control_laws import (CommandLimits, Configuration, WALKING_COLUMNS,
                                               wpg_input)
from humanoid_vs_ros.core.filters import MovingAverage, WalkAverage
from humanoid_vs_ros.core.prediction import HoldPrediction, IbvsGeometry
from humanoid_vs_ros.core.spatial import as_matrix
from humanoid_vs_ros.core.tbg_plan import (Plan, reanchor_floor, reanchor_progress,
                                           RESIDUAL_FRACTION, RETIME_TRIGGER, SAMPLING_MARGIN,
                                           shortest_plan)
from humanoid_vs_ros.errors import InvalidInputError, InvalidParameterError
import numpy as np


@dataclass(frozen=True)
class Activation:
    """
    How the TBG (re)started at one tick of :class:`ServoArbiter` (module doc, re-anchoring).

    ``kind``: ``start`` (first task), ``restart`` (t0 = t, tf = t + ``tbg_duration``: the paper,
    or a law without TBG), ``reanchor`` (after a loss, ``reacquisition: keep_tf``), ``retime``
    (while walking: the walking limits cannot deliver what the plan asks, or the error is above
    ``convergence_fraction`` after tf). ``tbg`` the new profile (t0 = now, tf, h0), ``tf_kept``
    whether tf is the one planned at the first start, ``required_duration`` the shortest tf - t0
    the walking limits and the loop's delays allow (s, inf: none), ``peak_speed`` |(v_x, v_y)|
    of the new plan's peak (m/s), ``plan`` the new plan (its boost included), ``note`` one line
    for the log.
    """

    kind: str
    t: float
    tbg: tbg_mod.TBGParams
    tf_kept: bool = True
    required_duration: float = 0.0
    peak_speed: float = 0.0
    note: str = ''
    plan: Optional[Plan] = None


@dataclass(frozen=True)
class ArbiterCommand:
    """
    One control tick of :class:`ServoArbiter`.

    ``nu_m`` (6,) the saturated robot twist (zeros when stopped), ``cmd`` (3,) its (v_x, v_y, w_z)
    of eq. (4), ``nu_task`` (6,) = M nu_m the twist in the task's frame (zeros when stopped),
    ``law`` (``visual``, ``hierarchical``, ``smooth``, ``external`` or ``stopped``), ``lambda_v``,
    ``h_t``, ``h`` and ``h_dot`` of eqs. (22), (23), (40), ``reason`` why the robot is stopped
    (empty while moving), ``activated``: True at the tick the TBG (re)started (``activation``
    says how), ``task_age`` the age of the task used (s, NaN without one), ``held``: True when
    that task is late and its e was predicted (module doc), ``e`` (6,) the e the law used (None
    when stopped), ``tbg_t0`` / ``tbg_tf`` of the running TBG (NaN without one), ``notice`` a
    one-off line for the log (empty most ticks).
    """

    nu_m: np.ndarray
    cmd: np.ndarray
    nu_task: np.ndarray
    law: str
    lambda_v: float = 0.0
    h_t: float = 0.0
    h: float = 0.0
    h_dot: float = 0.0
    reason: str = ''
    activated: bool = False
    activation: Optional[Activation] = None
    task_age: float = math.nan
    held: bool = False
    e: Optional[np.ndarray] = None
    tbg_t0: float = math.nan
    tbg_tf: float = math.nan
    notice: str = ''

    @property
    def stopped(self) -> bool:
        """Return True when the robot must stand still."""
        return self.law == 'stopped'


def walking_part(nu_m) -> np.ndarray:
    """Return nu_m (6,) with the components walking cannot realise set to 0 (eq. (4))."""
    out = np.zeros(6)
    cols = list(WALKING_COLUMNS)
    out[cols] = np.asarray(nu_m, dtype=float)[cols]
    return out


class ServoArbiter:
    """
    From measured tasks and obstacles to the robot twist, one :meth:`step` per control tick.

    Configure once with validated :data:`ARBITER_SPECS` values (missing ones take the spec
    defaults) and the walking limits (:class:`~humanoid_vs_ros.core.control_laws.CommandLimits`;
    default: ``max_linear`` / ``max_angular`` alone); feed inputs as they arrive
    (:meth:`set_task`, :meth:`lose_task`, :meth:`set_obstacle`, :meth:`set_external`, ...) and
    call :meth:`step` at every tick. The decisions are in the module docstring.
    """

    def __init__(self, params: Mapping | None = None,
                 limits: CommandLimits | None = None) -> None:
        """Validate the parameters (InvalidParameterError names the wrong one)."""
        p = defaults(ARBITER_SPECS)
        p.update(params or {})
        for spec in ARBITER_SPECS:
            p[spec.name] = spec.validate(p[spec.name])
        arbiter_params(p, 0.0)  # fails now on inconsistent values, not at the first task
        if p['task_filter_walk'] and not p['task_filter_window'] > 0.0:
            raise InvalidParameterError('parameter task_filter_walk needs task_filter_window > '
                                        f'0 s, got {p["task_filter_window"]}')
        self.p = p
        self.config = Configuration(p['configuration'])
        self.limits = limits or CommandLimits(p['max_linear'], p['max_angular'])
        self.core: Optional[Arbiter] = None
        self.plan: Optional[Plan] = None  # the running TBG plan (None: stopped or no TBG)
        self._filter = (WalkAverage(p['task_filter_window']) if p['task_filter_walk']
                        else MovingAverage(p['task_filter_window']))
        self._task = None           # (e, L_hat, M) used by the laws, or None
        self._task_time = None      # time of the tick that first used it (s)
        self._pending_task = None
        self._obstacle = None
        self._obstacle_time = None
        self._pending_obstacle = None
        self._ext = None
        self._ext_time = None
        self._pending_ext = None
        self._hold: Optional[HoldPrediction] = None  # the task's e since its tick (hold)
        self._nu_walk = np.zeros(6)  # walking part of the last command (zeros when stopped)
        self._last_t = None         # time of the last step (s)
        self._plan = None           # (TBGParams of the first start, ||e(t0)||)
        self._late_since = None     # first tick of the current late spell (s), or None
        self._late_e = deque()      # (t, ||e||) of the late spell after tf, its last dwell
        self._after_tf_e = None     # ||e|| at the last re-timing after tf
        self._settled = False       # after tf the error stopped falling: no more re-timing
        self.activations: list[Activation] = []
        self.holds = 0              # hold episodes: late tasks commanded from (predicted)
        self._holding = False
        self.longest_hold = 0.0     # largest task age commanded from (s)
        self.reason = 'no task yet'

    # --- inputs ---------------------------------------------------------------------------

    def set_task(self, e, L_hat, M, geometry: Optional[IbvsGeometry] = None) -> None:
        """
        Take a new task e (6,), L_hat (6, 6), M (6, 6), used from the next :meth:`step`.

        ``geometry`` (IBVS): the frame's homography model, which predicts e while the task is
        late (module doc); None: the linear prediction.
        """
        self._pending_task = (np.asarray(e, float), np.asarray(L_hat, float),
                              np.asarray(M, float), geometry)

    def lose_task(self, reason: str) -> None:
        """Target declared lost (empty task, malformed message): stop now, until a new task."""
        self._pending_task = None
        self._task = None
        self._invalidate(reason)

    def set_obstacle(self, p_base) -> None:
        """Take a new obstacle position x_o (2,) in the robot frame, used from the next step."""
        self._pending_obstacle = np.asarray(p_base, float)[:2].copy()

    def lose_obstacle(self) -> None:
        """Forget the obstacle (malformed message)."""
        self._pending_obstacle = None
        self._obstacle = None

    def set_external(self, nu_m) -> None:
        """Take a new external robot twist nu_m (6,) (law ``external``) for the next step."""
        self._pending_ext = np.asarray(nu_m, float)

    def lose_external(self, reason: str) -> None:
        """No external twist (malformed message): stop now."""
        self._pending_ext = None
        self._ext = None
        self._invalidate(reason)

    def _invalidate(self, reason: str) -> None:
        self.core = None
        self.plan = None
        self._late_since = None
        self._nu_walk = np.zeros(6)
        self.reason = reason

    # --- tick -----------------------------------------------------------------------------

    def _predict(self, t: float) -> None:
        """Advance the task's prediction by the last command held over [last step, t]."""
        if (self._task is not None and self._hold is not None and self._last_t is not None
                and t > self._last_t):
            try:
                dt = t - self._last_t
                if self.p['task_filter_walk']:
                    before = self._hold.change()
                    self._hold.advance(self._nu_walk, dt)
                    self._filter.integrate(self._last_t, t, (self._hold.change() - before) / dt)
                else:
                    self._hold.advance(self._nu_walk, dt)
            except InvalidInputError:
                self._hold = None  # a bad L_hat or M: the law fails on it too and stops the robot
        self._last_t = t

    def _consume(self, t: float) -> None:
        if self._pending_task is not None:
            e, L_hat, M, geometry = self._pending_task
            self._pending_task = None
            if self.core is None:
                self._filter.reset()  # the average restarts with the TBG
            try:
                self._task = (self._filter.update(t, e), L_hat, M)
                self._task_time = t
                self._hold = HoldPrediction(L_hat, M, self.config, geometry)
            except InvalidInputError as exc:
                self._filter.reset()
                self._task = None
                self._invalidate(f'task filter rejected the task: {exc}')
        if self._pending_obstacle is not None:
            self._obstacle, self._obstacle_time = self._pending_obstacle, t
            self._pending_obstacle = None
        if self._pending_ext is not None:
            self._ext, self._ext_time = self._pending_ext, t
            self._pending_ext = None

    @staticmethod
    def _fresh(stamp: float | None, now: float, timeout: float) -> bool:
        return stamp is not None and now - stamp <= timeout + 1e-9

    def _stopped(self) -> ArbiterCommand:
        z = np.zeros(6)
        self._nu_walk = z.copy()
        self._holding = False
        return ArbiterCommand(nu_m=z, cmd=np.zeros(3), nu_task=z.copy(), law='stopped',
                              reason=self.reason)

    def _unit_twist(self, e: np.ndarray, J_v: np.ndarray) -> tuple[np.ndarray, float]:
        """Return (nu_1 (6,) the visual law at unit gain, the largest gain the limits allow)."""
        unit = hierarchy.visual_law(e, J_v, 1.0, self.config)
        return unit, self.limits.max_scale(wpg_input(unit, check=False))

    def _anchored(self, t: float, e: np.ndarray, J_v: np.ndarray, kind: str, boost: float,
                  why: str) -> Activation:
        """
        Return the plan anchored at t on e (6,), J_v (6, 6): re-anchoring or re-timing.

        A re-anchoring after tf on a converged error (within ``convergence_fraction``) keeps the
        first plan (lambda = lambda0: the robot stays where it stopped). Else h0 = the h at
        which the first start's closed form (31) has ||e||
        (:func:`~humanoid_vs_ros.core.tbg_plan.reanchor_progress`); the first tf is kept when
        the plan to it lasts at least the loop's floor (:func:`~humanoid_vs_ros.core.tbg_plan.
        reanchor_floor`) and asks no more than the walking limits allow; else the shortest such
        plan (:func:`~humanoid_vs_ros.core.tbg_plan.shortest_plan`); else t + ``tbg_duration``.
        """
        p = self.p
        first, e0_norm = self._plan
        e_norm = float(np.linalg.norm(e))
        if kind == 'reanchor' and t >= first.tf and e_norm <= p['convergence_fraction'] * e0_norm:
            return Activation(kind, t, first, tf_kept=True, plan=Plan(first, e0_norm),
                              note=f'TBG resumed at t={t:.3f} s on |e|={e_norm:.4g} (|e0|='
                                   f'{e0_norm:.4g}): within convergence_fraction after tf, '
                                   f'lambda = lambda0 as planned')
        h0 = reanchor_progress(e_norm, e0_norm, t, first)
        unit, k_max = self._unit_twist(e, J_v)
        floor = reanchor_floor(p, e_norm, RESIDUAL_FRACTION * p['convergence_fraction'] * e0_norm)
        start = Plan(replace(first, t0=t, tf=max(first.tf, t + floor), h0=h0), e_norm,
                     boost=boost)
        remaining = first.tf - t
        if remaining >= floor - 1e-9 and start.peak_gain(t) <= k_max:
            plan, kept = start, True
            choice = f'tf kept: {remaining:.2f} s left >= {floor:.2f} s, within the limits'
        else:
            plan, kept = shortest_plan(start, k_max, floor, p['tbg_duration']), False
            if plan is None:
                plan = replace(start, tbg=replace(start.tbg, tf=t + p['tbg_duration']))
                choice = (f'no plan within the walking limits (k_max={k_max:.3g} 1/s): tf = '
                          f't + tbg_duration')
            else:
                choice = (f'{max(remaining, 0.0):.2f} s left < {plan.tbg.tf - t:.2f} s needed '
                          f'(walking limits k_max={k_max:.3g} 1/s; shortest TBG {floor:.2f} s): '
                          f'chose tf={plan.tbg.tf:.3f} s')
        lin = float(np.hypot(*wpg_input(unit, check=False)[:2]))
        speed = lin * plan.peak_gain(t)
        verb = 're-anchored' if kind == 'reanchor' else 're-timed'
        note = (f'TBG {verb} at t={t:.3f} s on |e|={e_norm:.4g} (|e0|={e0_norm:.4g})'
                f'{": " + why if why else ""}: h0={h0:.4f}, tf={plan.tbg.tf:.3f} s, boost '
                f'{boost:.3g} 1/s, peak speed {speed:.3g} m/s; {choice}')
        return Activation(kind, t, plan.tbg, tf_kept=kept, required_duration=plan.tbg.tf - t,
                          peak_speed=speed, note=note, plan=plan)

    def _activate(self, t: float, e: np.ndarray, J_v: np.ndarray) -> Activation:
        """Start the TBG on the task e (6,), J_v (6, 6) at t: first start, restart or re-anchor."""
        p = self.p
        base = arbiter_params(p, t)
        plan = self._plan
        if plan is None or p['reacquisition'] == 'restart' or p['law'] != 'tbg':
            kind = 'start' if plan is None else 'restart'
            act = Activation(kind, t, base.tbg, tf_kept=plan is None,
                             note=f'TBG {kind} at t={t:.3f} s: t0={t:.3f} s, '
                                  f'tf={base.tbg.tf:.3f} s',
                             plan=Plan(base.tbg, float(np.linalg.norm(e))))
            if plan is None:
                self._plan = (base.tbg, float(np.linalg.norm(e)))
        else:
            act = self._anchored(t, e, J_v, 'reanchor', 0.0, '')
        self.core = Arbiter(replace(base, tbg=act.tbg))
        self.plan = act.plan
        self._late_since = None
        self.activations.append(act)
        return act

    def _watch(self, t: float, out: ArbiterOutput, gain: float) -> tuple[Activation | None, str]:
        """
        Compare the running plan with what the walker can do; re-time it when late for long.

        Late: before tf, the plan asks more than ``RETIME_TRIGGER`` times what the walking limits
        allow along the current twist at unit gain
        (:meth:`~humanoid_vs_ros.core.tbg_plan.Plan.peak_gain`); after tf, ||e|| above
        ``convergence_fraction`` ||e(t0)||. Decision: before tf, not late while the obstacle task
        acts (h_t > 0, the smooth ramp down included: re-timed there, nominal smooth runs ended
        farther off, docs/decisions.md): a detour is re-timed once, when it ends, not every dwell
        of it (the visual twist's direction is not the robot's then);
        after tf it is (a robot parked on the circle needs the gain of a new plan to slide off it).
        After ``retime_dwell`` of it (plus, after tf, ``task_filter_window``: the average of e
        forgets the last steps, whose head sway lifts it above the threshold for ~2 s in a
        fault-free run) the plan is re-timed from this tick (:meth:`_anchored`), with the boost
        that keeps the visual gain (as saturated, less the sampling margin of the peak) continuous.
        After tf, decision: not while ||e|| settles on its own, i.e. has fallen over the last
        dwell by more than it still must fall to the threshold (the walker's last steps settle
        for up to ~3 s: re-timed then, a robot 2 mm off stepped again and ended 28 mm off; an
        error several times the threshold is re-timed at once); the re-timing waits for the
        first tick at which that no longer holds. After tf, a re-timing that finds the error not
        below 0.9 of the previous one's stops re-timing (the residual is not one walking
        reduces). Returns (the activation or None, a notice for the log or '').
        """
        p = self.p
        plan = self.plan
        e0_norm = self._plan[1]
        e_norm = float(np.linalg.norm(out.e))
        after_tf = t >= plan.tbg.tf - 1e-9
        if out.h_t > 0.0 and not after_tf:
            self._late_since = None
            return None, ''
        _, k_max = self._unit_twist(out.e, out.J_v)
        if after_tf:
            threshold = p['convergence_fraction'] * e0_norm
            late = not self._settled and e_norm > threshold
            why = (f'after tf={plan.tbg.tf:.3f} s |e|/|e0|={e_norm / e0_norm:.4g} > '
                   f'{p["convergence_fraction"]:g}')
        else:
            need = plan.peak_gain(t)
            late = need > RETIME_TRIGGER * k_max
            why = (f'the plan asks a gain up to {need:.3g} 1/s, the walking limits allow '
                   f'{k_max:.3g} 1/s')
        if not late:
            self._late_since = None
            return None, ''
        if self._late_since is None:
            self._late_since = t
            self._late_e.clear()
        dwell = p['retime_dwell'] + (p['task_filter_window'] if after_tf else 0.0)
        if after_tf:
            self._late_e.append((t, e_norm))
            while self._late_e[0][0] < t - dwell - 1e-9:
                self._late_e.popleft()
        if t - self._late_since < dwell - 1e-9:
            return None, ''
        if after_tf and e_norm - threshold < max(v for _, v in self._late_e) - e_norm:
            return None, ''     # settling: decide again at the next tick
        self._late_since = None
        if after_tf:
            if self._after_tf_e is not None and e_norm > 0.9 * self._after_tf_e:
                self._settled = True
                return None, (f'TBG not re-timed at t={t:.3f} s: |e|={e_norm:.4g} after tf did '
                              f'not fall below 0.9 x {self._after_tf_e:.4g} since the last '
                              f're-timing (not a residual walking reduces); lambda stays '
                              f'lambda0')
            self._after_tf_e = e_norm
        lam0 = plan.tbg.lambda0
        boost = max(min(gain, k_max / (1.0 + 2.0 * SAMPLING_MARGIN)) - lam0, 0.0)
        act = self._anchored(t, out.e, out.J_v, 'retime', boost, why)
        self.plan = act.plan
        self.activations.append(act)
        return act, ''

    def step(self, t: float) -> ArbiterCommand:
        """Return the command of the control tick at time ``t`` (s); never raises on data."""
        self._predict(t)
        self._consume(t)
        p = self.p
        activation = None
        notice = ''
        age, held = math.nan, False
        try:
            if p['law'] == 'external':
                if self._ext is None or not self._fresh(self._ext_time, t, p['stale_timeout']):
                    if self._ext is not None:
                        self.reason = 'external twist is stale'
                    return self._stopped()
                nu_m = as_matrix(self._ext, (6,), 'external twist nu_m').copy()
                M, lam, h_t, law = np.eye(6), 0.0, 0.0, 'external'
                e_used = None
            else:
                limit = max(p['stale_timeout'], p['hold_time'])
                if self._task is None or not self._fresh(self._task_time, t, limit):
                    if self._task is not None:
                        self.reason = (f'no new task for {t - self._task_time:.3f} s '
                                       f'(stale_timeout {p["stale_timeout"]:g} s, hold_time '
                                       f'{p["hold_time"]:g} s)')
                    self.core = None
                    self.plan = None
                    return self._stopped()
                e, L_hat, M = self._task
                J_v = hierarchy.visual_jacobian(L_hat, M)
                age = t - self._task_time
                held = not self._fresh(self._task_time, t, p['stale_timeout'])
                if (held or p['task_filter_walk']) and self._hold is not None:
                    e = e + self._hold.change()  # predicted with the commanded twist
                if self.core is None:
                    activation = self._activate(t, e, J_v)
                obstacle = None
                if self._obstacle is not None and self._fresh(self._obstacle_time, t,
                                                              p['obstacle_timeout']):
                    obstacle = self._obstacle
                tbg_law = self.core.params.visual_law is VisualLaw.TBG
                gain = float(self.plan.gain(t)) if tbg_law else None
                out = self.core.step(t, e, J_v, obstacle, lam=gain)
                if not np.all(np.isfinite(out.nu_m)) or not math.isfinite(out.lambda_v):
                    raise InvalidInputError('control law produced a non-finite twist')
                nu_m, lam, h_t, law = out.nu_m, out.lambda_v, out.h_t, out.law
                e_used = e
                if tbg_law and p['retime'] and activation is None:
                    activation, notice = self._watch(t, out, gain)
        except (InvalidInputError, np.linalg.LinAlgError) as exc:
            self._invalidate(f'control law failed: {exc}')
            return self._stopped()
        nu_m = self.limits.saturate(nu_m)
        self._nu_walk = walking_part(nu_m)
        if held and not self._holding:
            self.holds += 1
        self._holding = held
        if math.isfinite(age):
            self.longest_hold = max(self.longest_hold, age)
        h = h_dot = 0.0
        t0 = tf = math.nan
        if self.plan is not None and self.core.params.visual_law is VisualLaw.TBG:
            prof = self.plan.tbg
            h, h_dot = float(tbg_mod.h(t, prof)), float(tbg_mod.h_dot(t, prof))
            t0, tf = prof.t0, prof.tf
        self.reason = ''
        return ArbiterCommand(nu_m=nu_m, cmd=wpg_input(nu_m, check=False), nu_task=M @ nu_m,
                              law=law, lambda_v=lam, h_t=h_t, h=h, h_dot=h_dot,
                              activated=activation is not None, activation=activation,
                              task_age=age, held=held, e=e_used, tbg_t0=t0, tbg_tf=tf,
                              notice=notice)
