"""
Walking execution: WalkingSample -> whole-body IK -> joint targets, dynamic or kinematic.

One :meth:`WalkingExecutor.step` per control period (default 100 Hz): the sample's CoM, sole poses
and trunk yaw go through :class:`~humanoid_vs_ros.robot.ik.WholeBodyIK`; the joint targets are
clipped to the joint limits (the clipped joints are reported in the status) and then

  * ``dynamic`` mode (default): sent to the position servos, and MuJoCo integrates the robot for
    one control period (it can slip, tip over and fall if the plan is bad);
  * ``kinematic`` mode: the base pose and joints are set directly from the IK (no dynamics, for
    fast tests and replay); time advances by the control period.

Bad input never raises inside the loop: a sample with a non-finite or mis-shaped field is rejected,
the robot holds its last targets (the physics keeps running) and the status says why.
"""

from dataclasses import dataclass
from enum import Enum
import math

from humanoid_vs_ros.errors import InvalidParameterError
from humanoid_vs_ros.robot.walking_types import WalkingSample
import numpy as np


class Mode(str, Enum):
    """Execution mode."""

    DYNAMIC = 'dynamic'
    KINEMATIC = 'kinematic'


@dataclass(frozen=True)
class ExecStatus:
    """
    Outcome of one control step.

    Fields:
        ok: targets from this sample were applied (possibly clipped).
        rejected: the sample was rejected (non-finite or mis-shaped); last targets held.
        clipped: joints whose target was clipped to its limits. reach_clipped: legs out of reach.
        com_error: |CoM_ref - CoM_model| of the IK (m), NaN if rejected. yaw: achieved trunk yaw.
        message: human-readable reason when not ok or clipped.
    """

    ok: bool
    rejected: bool = False
    clipped: tuple = ()
    reach_clipped: tuple = ()
    com_error: float = float('nan')
    yaw: float = float('nan')
    message: str = ''


def _check(sample) -> str:
    """Return '' if the sample is usable, else the reason."""
    if not isinstance(sample, WalkingSample):
        return f'expected WalkingSample, got {type(sample).__name__}'
    for name, shape in (('com_pos', (3,)), ('left_foot', (4,)), ('right_foot', (4,))):
        try:
            v = np.asarray(getattr(sample, name), dtype=float)
        except (TypeError, ValueError):
            return f'{name} is not numeric: {getattr(sample, name)!r}'
        if v.shape != shape:
            return f'{name} has shape {v.shape}, expected {shape}'
        if not np.all(np.isfinite(v)):
            return f'{name} is not finite: {v}'
    try:
        yaw = float(sample.trunk_yaw)
    except (TypeError, ValueError):
        return f'trunk_yaw is not numeric: {sample.trunk_yaw!r}'
    if not math.isfinite(yaw):
        return f'trunk_yaw is not finite: {sample.trunk_yaw}'
    return ''


class WalkingExecutor:
    """Runs WalkingSamples on a :class:`~humanoid_vs_ros.sim.simulator.RobotSim`."""

    def __init__(self, sim, mode: str = 'dynamic', control_rate: float = 100.0):
        """Bind to ``sim``; ``mode`` 'dynamic' or 'kinematic'; ``control_rate`` in Hz (>= 100)."""
        try:
            self.mode = Mode(mode)
        except ValueError:
            raise InvalidParameterError(
                f"mode={mode!r}; valid: {', '.join(m.value for m in Mode)}") from None
        if not (math.isfinite(control_rate) and 100.0 <= control_rate <= 1000.0):
            raise InvalidParameterError(f'control_rate={control_rate} Hz outside [100, 1000]')
        self.sim = sim
        self.substeps = max(1, int(round(1.0 / (control_rate * sim.timestep))))
        self.dt = self.substeps * sim.timestep
        self.head = np.zeros(2)
        self.targets = sim.joint_positions()
        self.last = None
        self.n_rejected = 0
        self.n_clipped = 0

    def set_head(self, yaw: float, pitch: float) -> ExecStatus:
        """Set the head targets (rad), clipped to the limits; NaN is rejected."""
        v = np.array([yaw, pitch], dtype=float)
        if not np.all(np.isfinite(v)):
            return ExecStatus(ok=False, rejected=True, message=f'head target not finite: {v}')
        head = self.sim.profile.head_joints
        lo = [self.sim.profile.limits[n][0] for n in head]
        hi = [self.sim.profile.limits[n][1] for n in head]
        c = np.clip(v, lo, hi)
        clipped = tuple(n for n, a, b in zip(head, v, c) if a != b)
        self.head = c
        self.sim.ik.head = tuple(c)
        self.targets[-2:] = c
        return ExecStatus(ok=True, clipped=clipped,
                          message=f'clipped {clipped}' if clipped else '')

    def apply_joint_targets(self, q: np.ndarray) -> ExecStatus:
        """
        Set raw servo targets (n,) (the profile's joint order): clip and report; NaN -> hold.

        Takes effect at the next physics step (dynamic mode); time is not advanced here.
        """
        q = np.asarray(q, dtype=float)
        joints = self.sim.profile.all_joints
        if q.shape != (len(joints),) or not np.all(np.isfinite(q)):
            self.n_rejected += 1
            return ExecStatus(ok=False, rejected=True,
                              message=f'joint targets rejected (shape {q.shape} or non-finite); '
                                      'holding the last posture')
        c = np.clip(q, self.sim.ik.lower, self.sim.ik.upper)
        clipped = tuple(n for n, a, b in zip(joints, q, c) if a != b)
        self.targets = c
        self.sim.set_joint_targets(c)
        return ExecStatus(ok=True, clipped=clipped,
                          message=f'clipped {clipped}' if clipped else '')

    def step(self, sample: WalkingSample) -> ExecStatus:
        """Apply one sample and advance the simulation by one control period."""
        reason = _check(sample)
        if reason:
            self.n_rejected += 1
            status = ExecStatus(ok=False, rejected=True,
                                message=f'sample rejected: {reason}; holding the last posture')
            self._advance(None)
            return status
        try:
            sol = self.sim.ik.solve(np.asarray(sample.com_pos, dtype=float),
                                    np.asarray(sample.left_foot, dtype=float),
                                    np.asarray(sample.right_foot, dtype=float),
                                    float(sample.trunk_yaw))
        except (ValueError, ArithmeticError) as exc:  # never raise inside the control loop
            self.n_rejected += 1
            self._advance(None)
            return ExecStatus(ok=False, rejected=True,
                              message=f'IK failed ({exc}); holding the last posture')
        q = sol.q.copy()
        q[-2:] = self.head
        if not (np.all(np.isfinite(q)) and np.all(np.isfinite(sol.p_world_torso))):
            self.n_rejected += 1
            self._advance(None)
            return ExecStatus(ok=False, rejected=True,
                              message='IK solution not finite; holding the last posture')
        if sol.clipped or sol.reach_clipped:
            self.n_clipped += 1
        self.targets = q
        self.last = sol
        self._advance(sol)
        msg = ''
        if sol.clipped or sol.reach_clipped:
            msg = f'clipped joints {sol.clipped}, out of reach {sol.reach_clipped}'
        return ExecStatus(ok=True, clipped=sol.clipped, reach_clipped=sol.reach_clipped,
                          com_error=sol.com_error, yaw=sol.yaw, message=msg)

    def _advance(self, sol) -> None:
        """Advance one control period in the current mode."""
        sim = self.sim
        if self.mode is Mode.DYNAMIC:
            sim.set_joint_targets(self.targets)
            sim.step(self.substeps)
        else:
            if sol is not None:
                sim.set_kinematic(sol.p_world_torso, sol.yaw, self.targets)
            sim.data.time += self.dt
