"""
The walking pattern generator: gait state machine + Herdt MPC + swing trajectories.

``WalkingPatternGenerator.step(v_ref_base)`` advances one control period and returns a
:class:`~humanoid_vs_ros.robot.walking_types.WalkingSample`; every ``sampling_period`` it re-plans
(orientation first, then the position QP of eq. (2)). Between re-plans the CoM follows the
model (1) exactly with the first planned jerk (the model is exact at any sub-period).

Inputs and failures never raise inside ``step``; they set :attr:`status`:
  * ``REJECTED_INPUT``: the reference was not three finite numbers; the last valid reference
    (and so the last safe plan) is kept.
  * ``SATURATED``: the reference exceeded the step limits and was scaled down
    (:meth:`~humanoid_vs_ros.walking.limits.WalkingLimits.saturate`); ``applied_reference`` shows
    what is tracked.
  * ``SOLVER_FAILED_STOPPING``: ProxSuite did not return a verified solution at a re-plan. The
    robot stops: the reference is forced to zero (stop steps, then standing), that QP is
    re-solved (warm, then cold by a fresh solver), and if that fails too the previous plan's
    jerks are used. Every later re-plan solves again; once the robot stands and a re-plan's
    solve succeeds, the fault clears and the next re-plan walks on with the reference given.
  * ``SOLVER_FAILED_LATCHED``: ``solver_failure_limit`` re-plans in a row failed (decision: 5,
    0.5 s at the 0.1 s sampling period of config/wpg.yaml: a failure that persists is not a
    numerical accident). The robot stops as above and stays stopped until :meth:`reset`.

A re-plan fails when the warm-started ProxSuite instance (with its cold retry) does not return a
verified solution, or when the re-plan raises; the cold fallback solver only serves the stop.
:attr:`consecutive_failures`, :attr:`solver_failures` and :attr:`recoveries` count them.
"""

from dataclasses import dataclass, field
from enum import Enum
from functools import cached_property
import math
from typing import Callable, Optional

from humanoid_vs_ros.errors import InvalidInputError
from humanoid_vs_ros.robot.walking_types import Footstep, Support, WalkingSample
from humanoid_vs_ros.walking import footsteps as fs
from humanoid_vs_ros.walking.gait import (advance, first_swing_side, FootRef, is_side_by_side,
                                          Phase, PhaseState, ScheduleBuilder)
from humanoid_vs_ros.walking.lipm import transition, zmp_row
from humanoid_vs_ros.walking.mpc import HerdtQP
from humanoid_vs_ros.walking.params import WPGParams
from humanoid_vs_ros.walking.swing import lift_height, quintic_to_rest
import numpy as np


_REST = (0.0, 0.0, 0.0)


class WPGStatus(str, Enum):
    """Outcome of the latest ``step`` (most severe first)."""

    OK = 'ok'
    SATURATED = 'saturated'
    REJECTED_INPUT = 'rejected_input'
    SOLVER_FAILED_STOPPING = 'solver_failed_stopping'
    SOLVER_FAILED_LATCHED = 'solver_failed_latched'


@dataclass(frozen=True)
class WalkingPlan:
    """
    The latest re-plan: previews at ``times`` (N,) s, world frame.

    ``com_pos, com_vel, com_acc, zmp``: shape (N, 2), eq. (1)'s prediction from the CoM state
    ``state (3, 2)`` with the planned ``jerk (N, 2)``. ``footsteps``: future landings with
    their planned times (current swing target first). ``phases``: gait phase at each preview
    sample. ``reference``: the (saturated) base-frame reference used, (3,). Decision: the
    previews are computed when first read (the control loop reads only the footsteps).
    """

    t: float
    times: np.ndarray
    footsteps: tuple
    phases: tuple
    reference: np.ndarray
    state: np.ndarray
    jerk: np.ndarray
    predict: Callable = field(repr=False, compare=False)

    @cached_property
    def _preview(self) -> dict:
        """Return the four previews, by name (computed once)."""
        return self.predict(self.state, self.jerk)

    @property
    def com_pos(self) -> np.ndarray:
        """Previewed CoM position, (N, 2) m."""
        return self._preview['com_pos']

    @property
    def com_vel(self) -> np.ndarray:
        """Previewed CoM velocity, (N, 2) m/s."""
        return self._preview['com_vel']

    @property
    def com_acc(self) -> np.ndarray:
        """Previewed CoM acceleration, (N, 2) m/s^2."""
        return self._preview['com_acc']

    @property
    def zmp(self) -> np.ndarray:
        """Previewed ZMP, (N, 2) m."""
        return self._preview['zmp']


@dataclass(frozen=True)
class LandedStep:
    """A committed footstep and the stance foot pose ``[x, y, yaw]`` it was placed from."""

    footstep: Footstep
    prev_pose: np.ndarray
    prev_side: str


def _pose3(pose, name: str) -> np.ndarray:
    """Validate a foot pose ``[x, y, yaw]`` or ``[x, y, z, yaw]`` -> ``[x, y, yaw]``."""
    arr = np.asarray(pose, dtype=float).ravel()
    if arr.size not in (3, 4) or not np.all(np.isfinite(arr)):
        raise InvalidInputError(f'{name} must be 3 or 4 finite numbers [x, y, (z,) yaw], got '
                                f'{pose!r}')
    return np.array([arr[0], arr[1], arr[-1]])


class WalkingPatternGenerator:
    """Herdt-style walking pattern generator (paper §2.1, eqs. (1), (2), input eq. (4))."""

    def __init__(self, params: Optional[WPGParams] = None):
        """Create the generator standing at the default pose (feet at ``y = +-spacing/2``)."""
        self.params = WPGParams() if params is None else params
        self.mpc = HerdtQP(self.params)
        self.schedules = ScheduleBuilder(self.params)
        self._c = zmp_row(self.params.com_height, self.params.gravity)
        self._tick_model = transition(self.params.control_period)
        self._preview_offsets = self.params.sampling_period * np.arange(1, self.params.horizon + 1)
        self._saturation = (None, None, False)
        half = self.params.foot_spacing / 2.0
        self.reset([0.0, half, 0.0], [0.0, -half, 0.0])

    # ------------------------------------------------------------------ state
    def reset(self, left_foot=None, right_foot=None, com=None) -> None:
        """
        Stand still with the given sole poses ``[x, y, (z,) yaw]`` and CoM ``[x, y, (z)]``.

        The default CoM is above the centre of the standing ZMP region (between the feet).
        Clears a solver failure (also a latched one), its counters, and starts a fresh ProxSuite
        instance.
        Raises InvalidInputError on non-finite or malformed poses.
        """
        half = self.params.foot_spacing / 2.0
        left = _pose3([0.0, half, 0.0] if left_foot is None else left_foot, 'left_foot')
        right = _pose3([0.0, -half, 0.0] if right_foot is None else right_foot, 'right_foot')
        self.feet = {'left': left, 'right': right}
        self.mpc.qp = None
        self.mpc.reset_warm_start()
        if com is None:
            centre = fs.support_centre(self.params.foot_outline)
            com_xy = 0.5 * (left[:2] + fs.rotation(left[2]) @ centre
                            + right[:2] + fs.rotation(right[2]) @ centre)
        else:
            arr = np.asarray(com, dtype=float).ravel()
            if arr.size not in (2, 3) or not np.all(np.isfinite(arr)):
                raise InvalidInputError(f'com must be 2 or 3 finite numbers, got {com!r}')
            com_xy = arr[:2]
        self.state = np.zeros((3, 2))
        self.state[0] = com_xy
        self.jerk = np.zeros(2)
        window = self.params.n_velocity_window - 1
        self.hist_com = np.repeat(self.state[:1], window, axis=0)
        self.hist_ref = np.zeros((window, 2))
        self.tick = 0
        self.phase = PhaseState(Phase.STANDING)
        self.trunk_yaw = 0.5 * (left[2] + right[2])
        self.target = None          # FootRef of the current swing target
        self.target_final = False
        self.swing_traj = None
        self._swing_goal = None
        self.swing_start_tick = 0
        self.v_valid = np.zeros(3)
        self.applied_reference = np.zeros(3)
        self.status = WPGStatus.OK
        self.status_message = ''
        self.fault = False          # stopping after a failed re-plan (module docstring)
        self.latched = False        # solver_failure_limit failed re-plans in a row
        self.consecutive_failures = 0
        self.solver_failures = 0    # failed re-plans since reset()
        self.recoveries = 0         # faults cleared by a later successful re-plan
        self.replan_attempts = 0    # re-plan instants since reset() (failed ones too)
        self.plan = None
        self.landed = []
        self._period_jerks = None
        self._k = 0
        self.last_problem = None
        self.replan_count = 0
        self._walking = False
        self._saturated = False
        self._fault_message = ''

    @property
    def t(self) -> float:
        """Return the current time (s)."""
        return self.tick * self.params.control_period

    # ------------------------------------------------------------------ input
    def _validate(self, v_ref_base) -> tuple:
        """Return ``(v (3,) or None, message)``; never raises."""
        try:
            v = np.asarray(v_ref_base, dtype=float).ravel()
        except (TypeError, ValueError):
            return None, f'reference {v_ref_base!r} is not numeric'
        if v.shape != (3,):
            return None, f'reference must be (vx, vy, wz), got shape {v.shape}'
        if not np.all(np.isfinite(v)):
            return None, f'reference {v.tolist()} is not finite'
        return v, ''

    # ------------------------------------------------------------------ main loop
    def step(self, v_ref_base) -> WalkingSample:
        """
        Advance one control period with the base-frame reference ``(vx, vy, wz)``.

        Never raises: bad input or solver trouble are reported in :attr:`status`.
        """
        v, message = self._validate(v_ref_base)
        status = WPGStatus.OK
        if v is None:
            status, self.status_message = WPGStatus.REJECTED_INPUT, message
            v = self.v_valid
        else:
            self.v_valid = v
            self.status_message = ''
        prm = self.params
        if self.tick % prm.ticks_per_sample == 0:
            self.replan_attempts += 1
            try:
                self._saturated = self._replan(v)
            except Exception as exc:  # noqa: B902 - the control loop must never raise
                self._replan_crashed(exc)
        if status == WPGStatus.OK and self._saturated and not self.fault:
            status = WPGStatus.SATURATED
            self.status_message = (f'reference {v.tolist()} saturated to '
                                   f'{self.applied_reference.tolist()}')
        if self.fault:
            status = (WPGStatus.SOLVER_FAILED_LATCHED if self.latched
                      else WPGStatus.SOLVER_FAILED_STOPPING)
            self.status_message = self._fault_message
        self.status = status
        self._integrate()
        self.tick += 1
        if self.tick % prm.ticks_per_sample == 0:
            self._end_period()
        return self.sample()

    def _integrate(self) -> None:
        """Advance the CoM (model (1) with the held jerk) and the trunk yaw by one tick."""
        dt = self.params.control_period
        A, B = self._tick_model
        self.state = A @ self.state + np.outer(B, self.jerk)
        wz = self.applied_reference[2] if self._walking else 0.0
        self.trunk_yaw += wz * dt

    def _end_period(self) -> None:
        """Phase bookkeeping at the end of a sampling period (landing commits the footstep)."""
        ps = self.phase
        nxt = advance(ps, self.params, final_landing=self.target_final)
        if ps.phase == Phase.SINGLE and nxt.phase == Phase.DOUBLE:
            swing = fs.other_side(ps.stance)
            pose = np.array([self.target.xy[0], self.target.xy[1], self.target.yaw])
            self.landed.append(LandedStep(
                Footstep(swing, float(pose[0]), float(pose[1]), float(pose[2]), self.t),
                self.feet[ps.stance].copy(), ps.stance))
            self.feet[swing] = pose
            self.target = None
            self.swing_traj = None
        self.phase = nxt

    # ------------------------------------------------------------------ re-plan
    def _decide(self, walking: bool, v: np.ndarray) -> None:
        """Phase decisions at a re-plan instant (start, abort start, stop steps, final DS)."""
        prm = self.params
        ps = self.phase
        if ps.phase == Phase.STANDING and walking:
            swing = first_swing_side(v, prm.zero_velocity_threshold)
            self.phase = PhaseState(Phase.START, 0, fs.other_side(swing))
        elif ps.phase == Phase.START and not walking:
            self.phase = PhaseState(Phase.STANDING)
        elif ps.phase == Phase.DOUBLE and not ps.final:
            landed = fs.other_side(ps.stance)
            final = (not walking) and is_side_by_side(self.feet[ps.stance], self.feet[landed],
                                                      ps.stance, prm.foot_spacing)
            self.phase = PhaseState(Phase.DOUBLE, ps.tick, ps.stance, final=final)
        ps = self.phase
        if ps.phase == Phase.SINGLE:
            stance = ps.stance
            frozen = (prm.n_single - ps.tick) <= prm.n_freeze and self.target is not None
            if not frozen:
                if walking:
                    t_land = prm.n_single - ps.tick
                    yaw_ref = self.trunk_yaw + v[2] * t_land * prm.sampling_period
                    yaw = fs.plan_yaw(self.feet[stance][2], yaw_ref, prm.step_turn_max)
                    guess = (self.target.xy if self.target is not None
                             else self.feet[fs.other_side(stance)][:2])
                    self.target = FootRef(fs.other_side(stance), np.array(guess, dtype=float),
                                          yaw, var=0)
                    self.target_final = False
                else:
                    pose = fs.side_by_side(self.feet[stance], stance, prm.foot_spacing)
                    self.target = FootRef(fs.other_side(stance), pose[:2], float(pose[2]))
                    self.target_final = True
            else:
                if self.target.var >= 0:
                    self.target = FootRef(self.target.side, self.target.xy, self.target.yaw)
                self.target_final = (not walking) and is_side_by_side(
                    self.feet[stance], [self.target.xy[0], self.target.xy[1], self.target.yaw],
                    stance, prm.foot_spacing)

    def _replan(self, v_in: np.ndarray, counted: bool = False) -> bool:
        """
        Orientation + position re-plan; return True if the reference was saturated.

        ``counted``: this instant's failure is counted already (its stopping re-solve).
        """
        prm = self.params
        key = (float(v_in[0]), float(v_in[1]), float(v_in[2]))
        if key == self._saturation[0]:      # a held reference saturates as before
            v, saturated = self._saturation[1].copy(), self._saturation[2]
        else:
            v, saturated = prm.limits.saturate(v_in)
            self._saturation = (key, v.copy(), saturated)
        if self.fault:
            v = np.zeros(3)
            saturated = False
        walking = bool(max(abs(v[0]), abs(v[1]), abs(v[2])) > prm.zero_velocity_threshold)
        self._decide(walking, v)
        if self.phase.phase == Phase.DOUBLE and self.phase.final:
            walking = False     # a landed stop step is committed: stand, then START again
        self._walking = walking
        self.applied_reference = v if walking else np.zeros(3)
        ps = self.phase
        sched = self.schedules.build(ps, self.feet,
                                     self.target if ps.phase == Phase.SINGLE else None,
                                     self.target_final, walking, v, self.trunk_yaw)
        problem = self.mpc.build(self.state, sched, self.hist_com, self.hist_ref)
        self.last_problem = problem
        was_stopping = self.fault
        x, ok, primary_ok = self._safe_solve(problem, sched)
        if not primary_ok and not counted:
            self._count_failure(f'ProxSuite failed ({self.mpc.last_status})')
            if not was_stopping:    # this instant again, stopping (zero reference, fallback)
                return self._replan(v_in, counted=True)
        elif primary_ok and not counted:
            self.consecutive_failures = 0
            if self.fault and not self.latched and self.phase.phase == Phase.STANDING:
                self.fault = False      # stopped and solving again: the next re-plan walks on
                self.recoveries += 1
        if ok:
            per_axis = x.reshape(2, -1).T       # (N + m, 2): jerks, then footsteps
            jerk, feet_xy = per_axis[:prm.horizon], per_axis[prm.horizon:]
        elif self._period_jerks is not None and len(self._period_jerks) > 1:
            jerk = np.vstack([self._period_jerks[1:], np.zeros((1, 2))])
            feet_xy = sched.nominal
        else:
            jerk = np.zeros((prm.horizon, 2))
            feet_xy = sched.nominal
        self._period_jerks = jerk
        self.jerk = jerk[0].copy()
        if len(self.hist_com):                  # shift the histories in place, oldest out
            self.hist_com[:-1] = self.hist_com[1:]
            self.hist_com[-1] = self.state[0]
            self.hist_ref[:-1] = self.hist_ref[1:]
            self.hist_ref[-1] = sched.vel_ref[0]
        self.replan_count += 1
        self._update_swing(sched, feet_xy)
        self._store_plan(sched, jerk, feet_xy, v)
        return saturated

    def _count_failure(self, what: str) -> None:
        """Count one failed re-plan: stop (fault), latch at ``solver_failure_limit`` in a row."""
        limit = self.params.solver_failure_limit
        self.fault = True
        self.solver_failures += 1
        self.consecutive_failures += 1
        if self.consecutive_failures >= limit:
            self.latched = True
        if self.latched:
            self._fault_message = (f'{what} at t={self.t:.2f} s: {self.consecutive_failures} '
                                   f're-plans failed in a row (limit {limit}); stopped until '
                                   'reset()')
        else:
            self._fault_message = (f'{what} at t={self.t:.2f} s ({self.consecutive_failures} of '
                                   f'{limit} in a row); stopping safely, walking on once '
                                   'standing and solving again')

    def _replan_crashed(self, exc: Exception) -> None:
        """Stop safely after an unexpected error (a failed re-plan); keep the previous jerks."""
        self._count_failure(f're-plan failed ({exc!r})')
        self._saturated = False
        jerks = self._period_jerks
        if jerks is not None and len(jerks) > 1:
            self._period_jerks = np.vstack([jerks[1:], np.zeros((1, 2))])
            self.jerk = self._period_jerks[0].copy()
        else:
            self.jerk = np.zeros(2)

    def _safe_solve(self, problem, sched) -> tuple:
        """
        Return ``(x, ok, primary_ok)``: the warm-started solve, then (stopping) the fallback.

        ``primary_ok`` says whether the warm-started instance (with its cold retry) solved it;
        in fault mode a failed primary solve is tried again by the cold fallback solver.
        """
        try:
            x, ok = self.mpc.solve(problem, sched, self.tick // self.params.ticks_per_sample)
        except Exception as exc:  # noqa: B902 - the control loop must never raise
            self.mpc.last_status = f'exception {exc!r}'
            self.mpc.qp = None
            x, ok = None, False
        primary_ok = ok
        if not ok and self.fault:
            status = self.mpc.last_status
            try:
                x, ok = self.mpc.solve_fallback(problem)
            except Exception:  # noqa: B902 - the control loop must never raise
                x, ok = None, False
            self.mpc.last_status = status   # the primary solver's outcome is the one reported
        return x, ok, primary_ok

    def _update_swing(self, sched, feet_xy: np.ndarray) -> None:
        """Set the swing target from the QP and re-plan the swing-foot quintic if it moved."""
        prm = self.params
        ps = self.phase
        if ps.phase != Phase.SINGLE:
            return
        if self.target.var >= 0:
            self.target = FootRef(self.target.side, feet_xy[self.target.var].copy(),
                                  self.target.yaw, var=0)
        goal = (float(self.target.xy[0]), float(self.target.xy[1]), float(self.target.yaw))
        now = self.t
        remaining = (prm.n_single - ps.tick) * prm.sampling_period
        if ps.tick == 0 or self.swing_traj is None:
            self.swing_start_tick = self.tick
            start = self.feet[fs.other_side(ps.stance)]
            goal = (goal[0], goal[1], start[2] + math.remainder(goal[2] - start[2], 2 * math.pi))
            self.swing_traj = quintic_to_rest(now, remaining, start, _REST, _REST, goal)
            self._swing_goal = goal
            return
        if max(abs(a - b) for a, b in zip(self._swing_goal, goal)) > 1e-12:
            q, dq, ddq = self.swing_traj.evaluate(now)
            self.swing_traj = quintic_to_rest(now, remaining, q, dq, ddq, goal)
            self._swing_goal = goal

    def _store_plan(self, sched, jerk, feet_xy, v) -> None:
        """Record the plan (previews computed when read) and the future footsteps' landings."""
        prm = self.params
        times = self.t + self._preview_offsets
        steps = []
        for land in sched.landings:
            xy = feet_xy[land.foot.var] if land.foot.var >= 0 else land.foot.xy
            steps.append(Footstep(land.foot.side, float(xy[0]), float(xy[1]),
                                  float(land.foot.yaw),
                                  self.t + land.tick * prm.sampling_period))
        phases = sched.phase_names
        if phases is None:
            phases = tuple(p.phase for p in sched.phases)
        self.plan = WalkingPlan(self.t, times, tuple(steps), phases, np.array(v, dtype=float),
                                self.state.copy(), jerk, self.mpc.preview)

    # ------------------------------------------------------------------ output
    def sample(self) -> WalkingSample:
        """Return the reference at the current time (no state change)."""
        prm = self.params
        h = prm.com_height
        ps = self.phase
        left = np.array([self.feet['left'][0], self.feet['left'][1], 0.0, self.feet['left'][2]])
        right = np.array([self.feet['right'][0], self.feet['right'][1], 0.0,
                          self.feet['right'][2]])
        support = Support.DOUBLE
        if ps.phase == Phase.SINGLE:
            support = Support.LEFT if ps.stance == 'left' else Support.RIGHT
            swing = fs.other_side(ps.stance)
            if self.swing_traj is not None:
                q = self.swing_traj.evaluate(self.t)[0]
                z = lift_height(self._swing_phase(), prm.swing_height)
                pose = np.array([q[0], q[1], z, q[2]])
                if swing == 'left':
                    left = pose
                else:
                    right = pose
        com = self.state
        footsteps = self.plan.footsteps if self.plan is not None else ()
        return WalkingSample(
            t=self.t,
            com_pos=np.array([com[0, 0], com[0, 1], h]),
            com_vel=np.array([com[1, 0], com[1, 1], 0.0]),
            com_acc=np.array([com[2, 0], com[2, 1], 0.0]),
            zmp=self._c @ com,
            left_foot=left, right_foot=right, trunk_yaw=float(self.trunk_yaw),
            support=support, footsteps=tuple(footsteps))

    def _lift_time(self) -> float:
        """Time (s) at which the current swing started."""
        return self.swing_start_tick * self.params.control_period

    def _swing_phase(self) -> float:
        """Swing phase in [0, 1] of the current single support."""
        prm = self.params
        return (self.t - self._lift_time()) / prm.single_support

    @property
    def landed_footsteps(self) -> tuple:
        """Return the committed footsteps so far, each with its stance pose."""
        return tuple(self.landed)
