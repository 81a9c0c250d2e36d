"""
Walking generator node: ``/cmd_vel`` in; WPG + whole-body IK -> joint targets.

The node steps the ProxSuite walking pattern generator
(:class:`humanoid_vs_ros.walking.WalkingPatternGenerator`, eqs. (1)-(2)) with the base-frame
reference of eq. (4), ``(v_x, v_y, w_z)`` = ``/cmd_vel`` (``linear.x``, ``linear.y``,
``angular.z``), turns each WalkingSample into joint angles with the whole-body IK the robot
profile names (``robot`` parameter, :func:`~humanoid_vs_ros.robot.ik.whole_body_ik`, on the robot
alone: the robot of every scene), plus the static feed-forward of a ``static_feedforward``
profile (:mod:`humanoid_vs_ros.robot.feedforward`), and publishes them stamped with their tick.
The WPG uses the reference only when it re-plans (every ``sampling_period``), so with
``trajectory_chunk`` (lockstep, the default) the node runs only at its re-plan instants and
publishes the targets of every control tick up to the next re-plan as one ``/joint_trajectory``
(trajectory_msgs/JointTrajectory, the ros2_control convention; the same targets as tick by tick),
and the plan signals as batches; without it (and with a wall timer) it runs every control tick and
publishes ``/joint_targets``.

Topics (standard types only):

* in ``/cmd_vel`` (geometry_msgs/Twist). A non-finite twist is replaced by zero (the robot
  stops walking; logged once per episode); a stale command or one inside the dead band means
  zero too (:class:`humanoid_vs_ros.walking.reference.VelocityReference`). The reference is then
  saturated by the WPG itself to the robot's step limits (its profile's ``walking``, and
  ``capability_factor`` of config/wpg.yaml).
* out ``/joint_trajectory`` (trajectory_msgs/JointTrajectory, chunks) or ``/joint_targets``
  (sensor_msgs/JointState, per tick): the profile's actuated leg joints (a coupled joint once,
  as its leader; the head is left to the bridge), rad, also when the IK fails (then the
  previous targets: the robot holds its posture).
* out ``/wpg/com``, ``/wpg/zmp`` (geometry_msgs/PointStamped, world): planned CoM (z = LIPM
  height) and ZMP (z = 0); ``/wpg/support_foot`` (PointStamped, world): centre of the current
  support polygon (the stance sole's support-rectangle centre in single support, the mean of
  both in double support; the CoP metrics compare `/cop` with it and with `/wpg/zmp`);
  ``/wpg/footsteps`` (nav_msgs/Path, world): the previewed footsteps [x, y, yaw], published at
  every re-plan, and as sole outlines on ``/vs/scene`` (visualization_msgs/MarkerArray,
  namespace ``footsteps``, while someone subscribes); ``/odom`` (nav_msgs/Odometry, frame
  ``world``): the robot odometry of the plan (CoM ground point and trunk yaw, twist in the base
  frame), for the obstacle memory; ``/wpg/status`` (diagnostic_msgs/DiagnosticStatus) at
  every re-plan, a failed one too (:func:`wpg_status`: a failed re-plan stops the robot, it
  walks on once a later one solves, and ``solver_failure_limit`` failures in a row stop it for
  the run). With chunks,
  every tick's sample of ``/wpg/com``, ``/wpg/zmp``, ``/wpg/support_foot`` (nav_msgs/Path) and
  ``/odom`` (trajectory_msgs/MultiDOFJointTrajectory) goes in ``<topic>/batch`` at each re-plan,
  each with its own stamp, and the topic itself carries the re-plan instant's sample.

Decisions (lockstep, ``command_source`` the node that publishes /cmd_vel, the arbiter):

* with chunks, the re-plan at t_r uses the source's command of t_r: the last /cmd_vel received
  before the source acknowledged its latest instant at or before t_r (``hvs-experiment`` makes
  the source due at the re-plan instants), waiting for that ack;
* tick by tick, with the source in ``upstream``, tick t_k runs once the source has acknowledged
  t_k and a /cmd_vel has arrived since the previous tick: it uses the command of the same tick;
* otherwise it uses the source's command of the previous tick: the last /cmd_vel received before
  the source acknowledged t_(k-1), waiting for that ack if it is late. Either way the command of
  a tick does not depend on the transport's timing (two runs give the same walk); a command's time
  is the tick it was computed for;
* without a source in the graph (a foreign or a test publisher) the latest /cmd_vel is used.

Decision: the ground frame of the plan is the simulation's world frame (the WPG starts from the
same ``start_pose`` as the bridge), so /odom compares with the ground truth; on a real robot it is
the odometry frame at start-up.
"""

from collections import deque
import math

from diagnostic_msgs.msg import DiagnosticStatus, KeyValue
from geometry_msgs.msg import PointStamped, Twist
from humanoid_vs_ros.config import ParamSpec
from humanoid_vs_ros.errors import InvalidInputError, InvalidParameterError
from humanoid_vs_ros.lockstep.ticker import make_ticker, poke, tick_specs
from humanoid_vs_ros.robot import ik as wbik
from humanoid_vs_ros.robot.feedforward import StaticFeedforward
from humanoid_vs_ros.robot.profiles import load_profile, ROBOT_SPEC
from humanoid_vs_ros.robot.walking_types import WalkingSample
from humanoid_vs_ros.ros import conversions as msgs
from humanoid_vs_ros.ros import interfaces
from humanoid_vs_ros.ros.params import setup_node_params
from humanoid_vs_ros.ros.runner import run_node
from humanoid_vs_ros.sim import scene as scene_mod
from humanoid_vs_ros.sim.scene_markers import footstep_items
from humanoid_vs_ros.sim.standing import stand_sample
from humanoid_vs_ros.walking import load_wpg_params, WalkingPatternGenerator, WPGStatus
from humanoid_vs_ros.walking.footsteps import support_centre_world
from humanoid_vs_ros.walking.params import WPG_CONFIG_SPEC
from humanoid_vs_ros.walking.reference import REFERENCE_SPECS, VelocityReference
from nav_msgs.msg import Odometry, Path
import numpy as np
from rclpy.node import Node
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory, MultiDOFJointTrajectory
from visualization_msgs.msg import MarkerArray

SPECS = (
    ParamSpec('scene', 'str', 'scene whose robot pose is the start pose (config/scenes or a '
              'YAML path)', default='eye_in_hand'),
    ParamSpec('start_pose', 'float_list', 'initial base pose x, y, yaw in the world (empty: the '
              "scene's robot pose)", 'm, m, rad', low=-100.0, high=100.0, default=[]),
    ROBOT_SPEC,
    WPG_CONFIG_SPEC,
    ParamSpec('cmd_vel_topic', 'str', 'velocity reference input', default=interfaces.CMD_VEL),
    ParamSpec('joint_targets_topic', 'str', 'joint target output',
              default=interfaces.JOINT_TARGETS),
    ParamSpec('joint_trajectory_topic', 'str', 'joint target chunk output',
              default=interfaces.JOINT_TRAJECTORY),
    ParamSpec('trajectory_chunk', 'bool', 'lockstep: run at the re-plan instants and publish the '
              'targets up to the next re-plan as one JointTrajectory (false: every tick)',
              default=True),
    ParamSpec('command_source', 'str', 'lockstep: the node that publishes /cmd_vel, whose '
              'acks date its commands (empty: the latest /cmd_vel)', default='arbiter'),
) + REFERENCE_SPECS + tick_specs(control_period=None, ready_timeout=0.05)


def default_tick_on(p: dict) -> list[str]:
    """Return when the node runs (``tick_on: [auto]``): its re-plan rate, or every tick."""
    if not p['trajectory_chunk']:
        return ['*']
    wpg = load_wpg_params(p['wpg_config'] or None, profile=load_profile(p['robot']))
    return [f'{1.0 / wpg.sampling_period:.12g}']


class WalkingGeneratorNode(Node):
    """rclpy wrapper of the WPG and the whole-body IK (see module docstring)."""

    def __init__(self, *, context=None, name: str = 'walking_generator', cli_args=None) -> None:
        """Declare parameters, build the WPG and the IK, wire topics."""
        super().__init__(name, context=context, cli_args=cli_args,
                         use_global_arguments=cli_args is None)
        self.p = p = setup_node_params(self, SPECS)
        if p['start_pose'] and len(p['start_pose']) != 3:
            raise InvalidParameterError(f'parameter {name}.start_pose: expected empty or 3 '
                                        f'values x, y, yaw, got {p["start_pose"]}')
        try:
            scene = scene_mod.load_scene(p['scene'])
        except InvalidParameterError as exc:
            raise InvalidParameterError(f'parameter {name}.scene: {exc}') from None
        try:
            self.profile = profile = load_profile(p['robot'])
        except InvalidParameterError as exc:
            raise InvalidParameterError(f'parameter {name}.robot: {exc}') from None
        self.wpg = WalkingPatternGenerator(load_wpg_params(p['wpg_config'] or None,
                                                           profile=profile))
        self.dt = self.wpg.params.control_period
        start = (tuple(p['start_pose']) if p['start_pose']
                 else (scene.robot_x, scene.robot_y, scene.robot_yaw))
        st = stand_sample(*start, profile)
        self.wpg.reset(st.left_foot, st.right_foot)
        self.ik = wbik.whole_body_ik(profile)
        self.feedforward = (StaticFeedforward(profile, self.ik.model)
                            if profile.static_feedforward else None)
        self._leg_joints = profile.leg_target_joints
        self._idx = [profile.all_joints.index(n) for n in self._leg_joints]
        self._q = None
        self.ref = VelocityReference(p['stale_timeout'], p['min_linear'], p['min_angular'])
        self._bad_logged = False
        self._stale_logged = False
        self._last_t = None
        self._plan = None
        self._status_attempts = 0
        self.ik_failures = 0
        self.sample = None
        self.create_subscription(Twist, p['cmd_vel_topic'], self._on_cmd, 10)
        self._chunk = p['trajectory_chunk'] and p['tick_source'] == 'clock'
        self._chunk_end_ns = None
        self._tps = self.wpg.params.ticks_per_sample
        self._dt_ns = int(round(self.dt * 1e9))
        if self._chunk:
            self._pub_traj = self.create_publisher(JointTrajectory, p['joint_trajectory_topic'],
                                                   10)
            self._pub_batch = {
                '/wpg/com': self.create_publisher(Path, interfaces.batch_topic('/wpg/com'), 10),
                '/wpg/zmp': self.create_publisher(Path, interfaces.batch_topic('/wpg/zmp'), 10),
                '/wpg/support_foot': self.create_publisher(
                    Path, interfaces.batch_topic('/wpg/support_foot'), 10),
                '/odom': self.create_publisher(MultiDOFJointTrajectory,
                                               interfaces.batch_topic('/odom'), 10)}
        else:
            self._pub_q = self.create_publisher(JointState, p['joint_targets_topic'], 10)
        self._pub_com = self.create_publisher(PointStamped, '/wpg/com', 10)
        self._pub_zmp = self.create_publisher(PointStamped, '/wpg/zmp', 10)
        self._pub_sup = self.create_publisher(PointStamped, '/wpg/support_foot', 10)
        self._pub_steps = self.create_publisher(Path, '/wpg/footsteps', 10)
        self._pub_odom = self.create_publisher(Odometry, '/odom', 10)
        self._pub_status = self.create_publisher(DiagnosticStatus, '/wpg/status', 10)
        self._pub_scene = self.create_publisher(MarkerArray, interfaces.SCENE, 5)
        self._cmd_count = 0          # commands received since the previous tick
        self._cmd = None             # the latest command (3,), zero if it was not finite
        self._cmd_seq = 0            # commands received so far
        self._latches = deque(maxlen=4)   # (source ack stamp ns, command, its seq)
        self._applied_seq = 0
        clock = p['tick_source'] == 'clock'
        upstream = [u for u in p['upstream'] if u] if clock else []
        self._source = p['command_source'] if clock else ''
        self._source_present = False
        self._mode = ('chunk' if self._source and self._chunk else
                      'same_tick' if self._source and self._source in upstream else
                      'latched' if self._source else 'latest')
        ready = None
        if self._mode == 'chunk':
            upstream = [u for u in upstream if u != self._source]
            ready = self._source_acked_this_instant
        elif upstream:
            ready = (lambda t: self._cmd_count > 0)
        elif self._mode == 'latched':
            ready = self._source_acked_previous_tick
        self.ticker = make_ticker(
            self, self.on_tick, p['tick_source'], 0.0 if clock else self.dt, upstream,
            p['ready_timeout'], ready,
            on_peer_ack=self._on_peer_ack if self._mode in ('latched', 'chunk') else None,
            deliver=[self._pub_odom] + ([self._pub_batch['/odom']] if self._chunk else []))

    def _source_acked_this_instant(self, t: float) -> bool:
        """Chunks: the source has acknowledged its latest instant <= t (if it is present)."""
        if self._chunk_end_ns is not None and int(round(t * 1e9)) < self._chunk_end_ns:
            return True  # covered by the last chunk: no command needed
        tk = self.ticker
        if tk.table:
            self._source_present = self._source in tk.table
            return tk.upstream_acked(self._source, t)
        if not self._source_present:
            subs = self.get_subscriptions_info_by_topic('/clock')
            self._source_present = any(i.node_name == self._source for i in subs)
        return not self._source_present or tk.peer_acked(self._source, t)

    def _source_acked_previous_tick(self, t: float) -> bool:
        """Latched mode: the source has acknowledged this node's previous tick (if present)."""
        last = self.ticker.last_tick
        if last is None:
            return True
        if not self._source_present:
            subs = self.get_subscriptions_info_by_topic('/clock')
            self._source_present = any(i.node_name == self._source for i in subs)
        return not self._source_present or self.ticker.peer_acked(self._source, last)

    def _on_peer_ack(self, name: str, stamp_ns: int) -> None:
        if name == self._source:
            self._source_present = True
            latched = self._latches[-1][2] if self._latches else 0
            if self._cmd is not None and self._cmd_seq > latched:
                self._latches.append((stamp_ns, self._cmd, self._cmd_seq))

    def _on_cmd(self, msg: Twist) -> None:
        self._cmd_count += 1
        v, reason = msgs.walking_reference(msg)
        if v is None:
            if not self._bad_logged:
                self.get_logger().error(f'{reason}: zero reference, the robot stops')
                self._bad_logged = True
            v = np.zeros(3)
        else:
            self._bad_logged = False
        self._cmd = v
        self._cmd_seq += 1
        if self._mode == 'latest' or (self._mode in ('latched', 'chunk')
                                      and not self._source_present):
            self.ref.command(v, self.get_clock().now().nanoseconds * 1e-9)
        poke(self.ticker)

    def _take_command(self, t: float) -> None:
        """Give the reference this tick's command (module docstring, decisions)."""
        if self._mode == 'same_tick' and self._cmd_count > 0:
            self.ref.command(self._cmd, t)
        elif self._mode in ('latched', 'chunk'):
            t_ns = int(round(t * 1e9))
            # latched: the source's previous tick; chunk: its latest instant <= t
            late = 1 if self._mode == 'chunk' else 0
            latch = next((la for la in reversed(self._latches) if la[0] < t_ns + late), None)
            if latch is not None and latch[2] > self._applied_seq:
                self.ref.command(latch[1], latch[0] * 1e-9)
                self._applied_seq = latch[2]

    def reference(self, t: float) -> np.ndarray:
        """Return the reference used at time ``t``: the latest /cmd_vel, zero when stale."""
        v = self.ref.at(t)
        if self.ref.stale and not self._stale_logged:
            self.get_logger().warning(f'/cmd_vel stale (> {self.p["stale_timeout"]:g} s): '
                                      'zero reference')
        self._stale_logged = self.ref.stale
        return v

    def _solve_ik(self, t: float, sample: WalkingSample) -> None:
        """Set ``self._q`` from the IK of ``sample`` (kept on failure: hold the posture)."""
        try:
            sol = self.ik.solve(np.asarray(sample.com_pos, float),
                                np.asarray(sample.left_foot, float),
                                np.asarray(sample.right_foot, float), float(sample.trunk_yaw))
            q = sol.q
            if self.feedforward is not None:
                q = q + self.feedforward.offsets(sol, sample.zmp, sample.left_foot,
                                                 sample.right_foot, sample.support.value)
            if not np.all(np.isfinite(q)):
                raise InvalidInputError('IK solution not finite')
            self._q = q
        except (InvalidInputError, ValueError, ArithmeticError) as exc:
            self.ik_failures += 1
            self.get_logger().error(f'IK failed at t={t:.3f} s ({exc}); holding the posture')

    def on_tick(self, t: float) -> None:
        """Step the WPG (one chunk, or catching up whole control periods), IK, publish."""
        if self._chunk:
            self._on_chunk(t)
            return
        n = 1
        if self._last_t is not None:
            n = max(0, int(round((t - self._last_t) / self.dt)))
            n = min(n, 10)
        self._take_command(t)
        self._cmd_count = 0
        if n == 0:
            return
        self._last_t = t
        v = self.reference(t)
        for _ in range(n):
            sample = self.wpg.step(v)
        self.sample = sample
        self._solve_ik(t, sample)
        if self._q is not None:
            self._pub_q.publish(JointState(header=msgs.header(t, 'base_link'),
                                           name=list(self._leg_joints),
                                           position=[float(self._q[i]) for i in self._idx]))
        self._publish(t, sample)

    def _on_chunk(self, t: float) -> None:
        """
        Re-plan at ``t`` and publish the targets of every tick up to the next re-plan.

        The WPG steps to its next re-plan instant (a whole sampling period from a re-plan
        instant); sample i is stamped t + i control periods, the tick over which the bridge
        applies it (the same association as tick by tick).
        """
        t_ns = int(round(t * 1e9))
        if self._chunk_end_ns is not None and t_ns < self._chunk_end_ns:
            return  # this tick is covered by the chunk already sent
        self._take_command(t)
        self._cmd_count = 0
        v = self.reference(t)
        n = self._tps - self.wpg.tick % self._tps
        times, rows, samples = [], [], []
        for i in range(n):
            sample = self.wpg.step(v)
            self._solve_ik(t, sample)
            if self._q is None:
                continue
            times.append(t_ns + i * self._dt_ns)
            rows.append([float(self._q[k]) for k in self._idx])
            samples.append(sample)
        self._chunk_end_ns = t_ns + n * self._dt_ns
        self._last_t = t
        if not samples:
            return
        self.sample = samples[-1]
        # every message below is encoded straight to CDR and published raw (ros.conversions)
        self._pub_traj.publish(msgs.joint_trajectory_cdr(self._leg_joints, times,
                                                         rows))
        com = [s.com_pos for s in samples]
        self._pub_batch['/wpg/com'].publish(msgs.points_to_path_cdr(times, com, 'world'))
        self._pub_batch['/wpg/zmp'].publish(msgs.points_to_path_cdr(
            times, [[s.zmp[0], s.zmp[1], 0.0] for s in samples], 'world'))
        sup = [support_centre_world(s, self.wpg.params.foot_outline) for s in samples]
        self._pub_batch['/wpg/support_foot'].publish(msgs.points_to_path_cdr(
            times, [[c[0], c[1], 0.0] for c in sup], 'world'))
        poses = [self._odometry(s) for s in samples]
        self._pub_batch['/odom'].publish(msgs.odometry_batch_cdr(
            times, [o[0] for o in poses], [o[1] for o in poses], [o[2] for o in poses],
            'world', 'base_link'))
        self._publish(t, samples[0])

    @staticmethod
    def _odometry(s: WalkingSample) -> tuple:
        """Return (R (3, 3), p (3,), twist (6,) in the base frame) of the plan's odometry."""
        yaw = float(s.trunk_yaw)
        cy, sy = math.cos(yaw), math.sin(yaw)
        R = np.array([[cy, -sy, 0.0], [sy, cy, 0.0], [0.0, 0.0, 1.0]])
        v_base = R.T @ np.asarray(s.com_vel, float)
        return R, [s.com_pos[0], s.com_pos[1], 0.0], [v_base[0], v_base[1], 0.0, 0.0, 0.0, 0.0]

    def _publish(self, t: float, s: WalkingSample) -> None:
        self._pub_com.publish(msgs.point_stamped_cdr(s.com_pos, t, 'world'))
        self._pub_zmp.publish(msgs.point_stamped_cdr([s.zmp[0], s.zmp[1], 0.0], t, 'world'))
        c = support_centre_world(s, self.wpg.params.foot_outline)
        self._pub_sup.publish(msgs.point_stamped_cdr([c[0], c[1], 0.0], t, 'world'))
        R, p, nu = self._odometry(s)
        self._pub_odom.publish(msgs.odometry_cdr(R, p, nu, t, 'world', 'base_link'))
        plan = self.wpg.plan
        if plan is not None and plan is not self._plan:
            self._plan = plan
            steps = np.array([[f.x, f.y, f.yaw] for f in s.footsteps]).reshape(-1, 3)
            self._pub_steps.publish(msgs.planar_path_cdr(steps, t, 'world'))
            if self._pub_scene.get_subscription_count() > 0:   # display only: skipped unread
                items = footstep_items(s.footsteps, self.profile)
                self._pub_scene.publish(msgs.scene_to_cdr(items, t, interfaces.SCENE_FRAME))
        if self.wpg.replan_attempts != self._status_attempts:   # every re-plan, failed too
            self._status_attempts = self.wpg.replan_attempts
            self._pub_status.publish(wpg_status(self.wpg, self.get_name()))


def wpg_status(wpg: WalkingPatternGenerator, name: str) -> DiagnosticStatus:
    """
    Return the ``/wpg/status`` of the generator's latest re-plan (module docstring).

    Level OK (ok, saturated), WARN (rejected input, stopping after a failed re-plan) or ERROR
    (latched: ``solver_failure_limit`` failed re-plans in a row); values ``status``, ``reason``,
    ``reference`` (the applied (v_x, v_y, w_z)), ``consecutive_failures``,
    ``solver_failure_limit``, ``solver_failures`` and ``recoveries``.
    """
    st = wpg.status
    level = (DiagnosticStatus.OK if st in (WPGStatus.OK, WPGStatus.SATURATED)
             else DiagnosticStatus.ERROR if st == WPGStatus.SOLVER_FAILED_LATCHED
             else DiagnosticStatus.WARN)
    return DiagnosticStatus(
        level=level, name=name, message=st.value,
        values=[KeyValue(key='status', value=st.value),
                KeyValue(key='reason', value=wpg.status_message),
                KeyValue(key='reference', value=str(
                    [round(float(x), 4) for x in wpg.applied_reference])),
                KeyValue(key='consecutive_failures', value=str(wpg.consecutive_failures)),
                KeyValue(key='solver_failure_limit', value=str(
                    wpg.params.solver_failure_limit)),
                KeyValue(key='solver_failures', value=str(wpg.solver_failures)),
                KeyValue(key='recoveries', value=str(wpg.recoveries))])


NODE = WalkingGeneratorNode


def main(argv=None) -> int:
    """Console script ``hvs-walking-generator``."""
    return run_node(WalkingGeneratorNode, argv)


if __name__ == '__main__':
    raise SystemExit(main())
