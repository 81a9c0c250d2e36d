"""
MuJoCo sim bridge: joint targets in; cameras, depth, joints, CoP/FSR, ground truth, /clock.

The bridge is the graph's clock master (:mod:`humanoid_vs_ros.lockstep.clock_master`: it replaces
:mod:`humanoid_vs_ros.nodes.clock` and takes the same clock parameters, filled by
``hvs-experiment``), multi-rate (:mod:`humanoid_vs_ros.lockstep.barrier`): it publishes ``/clock``
only at the instants where a participant or one of its cameras is due, and steps the physics
through every tick in between at its own rate. For the instant ``t`` it integrates the physics
from the previous instant to ``t``, tick by tick, each tick ``t_j`` with the joint targets of
``t_j`` (the latest sample stamped at or before it) and renders the cameras due at ``t`` -- while
the participants still work on the previous instant -- then, once they have acknowledged it,
publishes the cameras (stamped ``t``), ``/clock = t`` and the state samples of the ticks since
the previous batch. In ``lockstep`` mode with ``await_joint_targets`` the physics of a tick waits
until a joint target sample stamped at that tick has arrived (a trajectory chunk covers the ticks
up to the next re-plan), so every tick uses the targets computed for it, whatever the
transport's ordering: the run is deterministic. In ``realtime`` mode instants follow the wall
clock and the latest targets are used.

Topics (standard types only; frames: ``world`` z up, optical frames x right, y down, z forward):

* in ``/joint_trajectory`` (trajectory_msgs/JointTrajectory: ``joint_names`` = actuator names,
  one point per tick at header stamp + ``time_from_start``, ``positions`` rad; the walking
  generator's chunk up to its next re-plan) and ``/joint_targets`` (sensor_msgs/JointState: one
  sample at its stamp). A coupled joint of the robot profile (``joints.coupled``) is accepted and
  ignored: it follows its leader. A message with a missing name, a length mismatch or a non-finite
  value is rejected: the robot holds its last targets over its ticks and one log line per
  distinct problem names it.
* out ``/clock``; ``/camera/front/image_raw`` (rgb8 or mono8) + ``/camera/front/camera_info``
  (exact K of the simulated camera) at ``camera_rate``; ``/camera/depth/image_raw`` (32FC1, m
  along the optical axis, NaN = no return) + ``/camera/depth/camera_info`` at ``depth_rate``;
  ``/fixed_camera/image_raw`` + ``/fixed_camera/camera_info`` at ``fixed_camera_rate`` when the
  scene has the eye-to-hand dot pattern (or ``fixed_camera_always``).
* out, every tick's sample in a batch every ``batch_period`` (``<topic>/batch``, each sample
  with its own stamp) and the latest sample on the topic itself at the same instants:
  ``/joint_states`` (position, velocity, effort of the robot's joints; batch JointTrajectory);
  ``/cop`` (PointStamped, world, z = 0; no sample while airborne; batch nav_msgs/Path);
  ``/fsr`` (Float64MultiArray, label ``fsr_N``, 8 readings in N: left then right foot; batch
  (N, 9) label ``fsr_batch``, column 0 the time in s); ``/ground_truth/odom``
  (nav_msgs/Odometry, torso in the world, twist in the torso frame; batch
  trajectory_msgs/MultiDOFJointTrajectory).
* out ``/ground_truth/target`` (PoseStamped, the torso pose of the robot standing at
  ``goal_pose``, :func:`goal_torso_pose`, so that it compares with ``/ground_truth/odom``) and
  ``/ground_truth/obstacles`` (PoseArray, obstacle centres in the world) every
  ``ground_truth_period``; ``/vs/target_image`` once (transient_local): the reference view of
  :func:`~humanoid_vs_ros.sim.target_view.render_target_view` (``target_view: head`` or
  ``fixed``) with the robot standing at ``goal_pose``; ``/vs/scene``
  (visualization_msgs/MarkerArray, frame ``world``) at ``scene_rate`` (on the instants, while
  someone subscribes): the
  robot's bodies, the CoM and ZMP trails and, every second, the fixed world, the security
  circles and the goal (:class:`~humanoid_vs_ros.sim.scene_markers.SceneModel`).

Decisions: sensor rates are realised on the tick grid
(:class:`~humanoid_vs_ros.lockstep.schedule.RateSchedule`); the cameras' frames are instants of the
clock. In lockstep, each image and CameraInfo publisher waits (``wait_for_all_acked``, logged
every ``ack_timeout``, never given up) until every subscriber has received the message before
``/clock`` goes out, so the tracker of the same tick always sees it (and the first tick waits
likewise for the target image to be delivered).
Rendering happens on the node's single executor thread (MuJoCo's GL context is not shared).
The scene is published after ``/clock`` with the state batches, encoded straight to CDR
(:func:`~humanoid_vs_ros.ros.conversions.scene_to_cdr`); the fixed world only once a second
(its 4600-vertex poster is most of the bytes). A camera whose image no one subscribes to is not
rendered (its CameraInfo still goes out). The cameras, the state samples and batches and the
ground truth are encoded straight to CDR as well (the ``*_cdr`` codecs of
:mod:`~humanoid_vs_ros.ros.conversions`) and published raw.
"""

from bisect import bisect_right, insort
import math
import time

from geometry_msgs.msg import PointStamped, PoseArray, PoseStamped
from humanoid_vs_ros.config import ParamSpec
from humanoid_vs_ros.errors import InvalidInputError, InvalidParameterError
from humanoid_vs_ros.lockstep.clock_master import CLOCK_SPECS, ClockMaster
from humanoid_vs_ros.lockstep.schedule import RateSchedule, TickSchedule
from humanoid_vs_ros.robot.profiles import load_profile, ROBOT_SPEC
from humanoid_vs_ros.ros import conversions as msgs
from humanoid_vs_ros.ros import interfaces
from humanoid_vs_ros.ros.cpu_account import ACCOUNT
from humanoid_vs_ros.ros.params import setup_node_params
from humanoid_vs_ros.ros.runner import run_node
from humanoid_vs_ros.sim import sensors
from humanoid_vs_ros.sim.executor import WalkingExecutor
from humanoid_vs_ros.sim.scene import FIXED_CAMERA
from humanoid_vs_ros.sim.scene_markers import SceneModel, Trails
from humanoid_vs_ros.sim.simulator import RobotSim
from humanoid_vs_ros.sim.standing import goal_torso_pose, stand_sample
from humanoid_vs_ros.sim.target_view import camera_image, ENCODINGS, render_target_view
from nav_msgs.msg import Odometry, Path
import numpy as np
from rclpy.duration import Duration
from rclpy.node import Node
from sensor_msgs.msg import CameraInfo, Image, JointState
from std_msgs.msg import Float64MultiArray
from trajectory_msgs.msg import JointTrajectory, MultiDOFJointTrajectory
from visualization_msgs.msg import MarkerArray

#: Camera rate parameter of each camera stream (the orchestrator reads them for the schedules).
RATE_PARAMS = {'front': 'camera_rate', 'depth': 'depth_rate', 'fixed': 'fixed_camera_rate'}
#: Label of the FSR batch: (N, 9), column 0 the sample time (s), then the 8 readings (N).
FSR_BATCH_LABEL = 'fsr_batch'
#: Joint targets older than this behind the physics are forgotten (ns).
_KEEP_NS = 2_000_000_000
#: Period of the fixed part of /vs/scene (world geoms, poster texture, circles, goal), in s.
STATIC_SCENE_PERIOD = 1.0


def sim_cameras(profile) -> dict:
    """Return the simulator camera of each camera stream of ``interfaces.CAMERAS``."""
    return {'front': profile.camera('head').name, 'depth': profile.camera('depth').name,
            'fixed': FIXED_CAMERA}


SPECS = CLOCK_SPECS + (
    ROBOT_SPEC,
    ParamSpec('scene', 'str', 'scene name in config/scenes (or a YAML path)',
              default='eye_in_hand'),
    ParamSpec('start_pose', 'float_list', 'initial base pose x, y, yaw in the world (empty: the '
              "scene's robot pose)", 'm, m, rad', low=-100.0, high=100.0, default=[]),
    ParamSpec('goal_pose', 'float_list', 'desired base pose x, y, yaw in the world (ground '
              'truth, reference view)', 'm, m, rad', low=-100.0, high=100.0, length=3,
              default=[1.0, 0.0, 0.0]),
    ParamSpec('target_view', 'str', 'reference image on /vs/target_image: head (eye-in-hand) | '
              'fixed (eye-to-hand) | none', choices=('head', 'fixed', 'none'), default='head'),
    ParamSpec('camera_rate', 'float', "head camera frame rate, the paper's 12 Hz (0 = off)",
              'Hz', low=0.0, high=100.0, default=12.0),
    ParamSpec('depth_rate', 'float', 'depth camera frame rate (0 = off)', 'Hz', low=0.0,
              high=100.0, default=12.0),
    ParamSpec('fixed_camera_rate', 'float', 'fixed top camera frame rate, scenes with the dot '
              'pattern (0 = off)', 'Hz', low=0.0, high=100.0, default=12.0),
    ParamSpec('fixed_camera_always', 'bool', 'publish the fixed camera also in scenes without '
              'the dot pattern', default=False),
    ParamSpec('image_encoding', 'str', 'encoding of the head / fixed camera images',
              choices=ENCODINGS, default='rgb8'),
    ParamSpec('ground_truth_period', 'float', 'period of /ground_truth/target and '
              '/ground_truth/obstacles', 's', low=0.0, high=10.0, low_open=True, default=0.1),
    ParamSpec('batch_period', 'float', "period of the batches of every tick's state samples "
              '(<topic>/batch) and of the latest sample on the state topics', 's', low=0.0,
              high=10.0, low_open=True, default=0.1),
    ParamSpec('await_joint_targets', 'bool', 'lockstep with participants: the physics of a tick '
              'waits for a joint target sample stamped at that tick (hvs-experiment: true when '
              'a walking generator is in the graph)', default=True),
    ParamSpec('joint_targets_topic', 'str', 'joint target input topic (JointState)',
              default=interfaces.JOINT_TARGETS),
    ParamSpec('joint_trajectory_topic', 'str', 'joint target chunk input topic '
              '(JointTrajectory)', default=interfaces.JOINT_TRAJECTORY),
    ParamSpec('settle_time', 'float', 'wall time from all participants on /clock to the first '
              'tick (lets the recorder match every publisher)', 's', low=0.0, high=60.0,
              default=2.0),
    ParamSpec('scene_rate', 'float', 'rate of /vs/scene (robot bodies, CoM and ZMP trails; 0 = '
              'off)', 'Hz', low=0.0, high=100.0, default=12.0),
    ParamSpec('security_distance', 'float', 'd_s of the circles drawn around the obstacles on '
              "/vs/scene (hvs-experiment sets the arbiter's; 0 = none)", 'm', low=0.0,
              high=10.0, default=0.0),
    ParamSpec('head_pitch', 'float', 'head pitch target held by the servo, positive looking '
              'down', 'rad', low=-0.6, high=0.5, default=0.0),
)


class _CameraInstants:
    """The clock master's own instants: the frames of its cameras (TickSchedule union)."""

    def __init__(self, period_ns: int, rates) -> None:
        rates = [(r, 0.0) for r in rates if r > 0]
        self._sched = TickSchedule(period_ns, rates) if rates else None

    def due(self, t_ns: int) -> bool:
        return self._sched is not None and self._sched.due(t_ns)

    def next_due(self, t_ns: int) -> int:
        return self._sched.next_due(t_ns) if self._sched is not None else 2 ** 62


class SimBridgeNode(Node):
    """The MuJoCo simulation as the clock master of the graph (see module docstring)."""

    def __init__(self, *, context=None, name: str = 'sim_bridge', cli_args=None) -> None:
        """Declare parameters, build the simulation, publish the target image."""
        super().__init__(name, context=context, cli_args=cli_args,
                         use_global_arguments=cli_args is None)
        self.p = p = setup_node_params(self, SPECS, use_sim_time=False)
        if p['start_pose'] and len(p['start_pose']) != 3:
            raise InvalidParameterError(f'parameter {name}.start_pose: expected empty or 3 '
                                        f'values x, y, yaw, got {p["start_pose"]}')
        try:
            profile = load_profile(p['robot'])
        except InvalidParameterError as exc:
            raise InvalidParameterError(f'parameter {name}.robot: {exc}') from None
        self._cams = sim_cameras(profile)
        try:
            self.sim = RobotSim(p['scene'], cameras=tuple(self._cams.values()), profile=profile)
        except InvalidParameterError as exc:
            raise InvalidParameterError(f'parameter {name}.scene: {exc}') from None
        sc = self.sim.scene
        self.start = (tuple(p['start_pose']) if p['start_pose']
                      else (sc.robot_x, sc.robot_y, sc.robot_yaw))
        self.goal = tuple(p['goal_pose'])
        self._encoding = p['image_encoding']
        self._fixed_on = p['fixed_camera_rate'] > 0 and (sc.pattern is not None
                                                         or p['fixed_camera_always'])
        rates = {'front': p['camera_rate'], 'depth': p['depth_rate'],
                 'fixed': p['fixed_camera_rate'] if self._fixed_on else 0.0}
        self._rates = {k: RateSchedule(r) for k, r in rates.items()}
        self._K = {k: self.sim.intrinsics(c) for k, c in self._cams.items()}
        self._size = {k: (int(self.sim.model.cam_resolution[self.sim.model.camera(c).id][0]),
                          int(self.sim.model.cam_resolution[self.sim.model.camera(c).id][1]))
                      for k, c in self._cams.items()}
        self._img_pub = {k: self.create_publisher(Image, interfaces.CAMERAS[k][0], 5)
                         for k in self._cams}
        self._info_pub = {k: self.create_publisher(CameraInfo, interfaces.CAMERAS[k][1], 5)
                          for k in self._cams}
        self._pub_js = self.create_publisher(JointState, '/joint_states', 10)
        self._pub_cop = self.create_publisher(PointStamped, '/cop', 10)
        self._pub_fsr = self.create_publisher(Float64MultiArray, '/fsr', 10)
        self._pub_odom = self.create_publisher(Odometry, '/ground_truth/odom', 10)
        self._pub_js_b = self.create_publisher(JointTrajectory,
                                               interfaces.batch_topic('/joint_states'), 10)
        self._pub_cop_b = self.create_publisher(Path, interfaces.batch_topic('/cop'), 10)
        self._pub_fsr_b = self.create_publisher(Float64MultiArray,
                                                interfaces.batch_topic('/fsr'), 10)
        self._pub_odom_b = self.create_publisher(MultiDOFJointTrajectory,
                                                 interfaces.batch_topic('/ground_truth/odom'),
                                                 10)
        self._pub_target = self.create_publisher(PoseStamped, '/ground_truth/target', 10)
        self._pub_obst = self.create_publisher(PoseArray, '/ground_truth/obstacles', 10)
        self._pub_ref = self.create_publisher(Image, interfaces.TARGET_IMAGE,
                                              interfaces.TARGET_QOS)
        self._pub_scene = self.create_publisher(MarkerArray, interfaces.SCENE, 5)
        self._scene_rate = RateSchedule(p['scene_rate'])
        self._next_static_ns = 0
        self._trails = Trails()
        self._cop = None
        self.create_subscription(JointState, p['joint_targets_topic'], self._on_targets, 10)
        self.create_subscription(JointTrajectory, p['joint_trajectory_topic'],
                                 self._on_trajectory, 10)
        self._joint_names = list(profile.all_joints)
        self._tick_ns = int(round(p['tick_period'] * 1e9))
        self._gt_period_ns = int(round(p['ground_truth_period'] * 1e9))
        self._batch_ns = int(round(p['batch_period'] * 1e9))
        self._next_gt_ns = 0
        self._next_batch_ns = 0
        self._prev_ns = None
        #: joint target samples: sorted times (ns) and {time: q (n,), the profile's joint order}
        self._target_t: list[int] = []
        self._target_q: dict[int, np.ndarray] = {}
        self._await = None          # decided at the first instant (module docstring)
        self.rejected = 0
        self._reject_reasons: set[str] = set()
        self._frames: list[tuple[str, Image]] = []
        self._state: list[tuple] = []     # samples since the last batch
        self.ticks = 0
        #: wall seconds spent per activity (logged at shutdown; for hvs-bench loop)
        self.stats = {'physics_s': 0.0, 'render_s': 0.0, 'ack_wait_s': 0.0, 'state_s': 0.0,
                      'publish_s': 0.0, 'scene_s': 0.0}
        self.sim.warmup()
        self._goal_torso = goal_torso_pose(self.sim, self.goal)
        self._publish_target_image()
        self.sim.reset(stand_sample(*self.start, profile))
        self.executor_ = WalkingExecutor(self.sim)
        self.executor_.set_head(0.0, p['head_pitch'])
        self.scene_model = SceneModel(self.sim, p['security_distance'], self.goal)
        self._substeps = max(1, int(round(p['tick_period'] / self.sim.timestep)))
        # last: the clock's endpoints come after the data endpoints (discovery order, lockstep)
        self.master = ClockMaster(self, p, on_tick=self._on_tick, after_tick=self._after_tick,
                                  settle_time=p['settle_time'],
                                  own=_CameraInstants(self._tick_ns, rates.values()),
                                  pre_ready=self._targets_ready, prepare=self._prepare)
        self.clock = self.master.clock

    # --- reference image ------------------------------------------------------------------

    def _publish_target_image(self) -> None:
        """Render the reference view of the robot standing at the goal; publish it once."""
        view = self.p['target_view']
        if view == 'none':
            return
        image = render_target_view(self.sim, self.goal, view, self._encoding)
        key = 'front' if view == 'head' else 'fixed'
        self._pub_ref.publish(msgs.numpy_to_image(image, self._encoding, 0.0,
                                                  interfaces.FRAMES[key]))
        self.get_logger().info(f'target image ({view} camera, robot at goal {self.goal}) '
                               'published on /vs/target_image')

    def _image_msg(self, key: str, t: float) -> bytes:
        """Render camera ``key``; return its Image message as CDR (published raw)."""
        if key == 'depth':
            return msgs.image_cdr(self.sim.render_depth(self._cams[key]).astype(np.float32),
                                  '32FC1', t, interfaces.FRAMES[key])
        return msgs.image_cdr(camera_image(self.sim, self._cams[key], self._encoding),
                              self._encoding, t, interfaces.FRAMES[key])

    # --- joint targets --------------------------------------------------------------------

    def _reject(self, reason: str) -> None:
        self.rejected += 1
        if reason not in self._reject_reasons:
            self._reject_reasons.add(reason)
            self.get_logger().error(f'joint targets rejected ({reason}); holding the last '
                                    'posture')

    def _add_targets(self, times_ns, rows, names) -> None:
        """Store target samples (one per time; a rejected message holds the posture)."""
        previous = self.executor_.targets
        for t_ns, row in zip(times_ns, rows):
            q = None
            if row is not None:
                q, reason = self.sim.profile.joint_vector(names, row, previous)
                if q is None:
                    self._reject(reason)
            if q is None:
                # counts as the tick's targets: a bad publisher never stalls the simulation
                q = self._target_q.get(self._latest_target(t_ns), previous)
            if t_ns not in self._target_q:
                insort(self._target_t, t_ns)
            self._target_q[t_ns] = q
            previous = q
        self.clock.poke()

    def _on_targets(self, msg: JointState) -> None:
        stamp_ns = msgs.time_to_ns(msg.header.stamp)
        self._add_targets([stamp_ns], [list(msg.position)], list(msg.name))

    def _on_trajectory(self, msg: JointTrajectory) -> None:
        try:
            names, times, q = msgs.joint_trajectory_to_numpy(msg)
        except InvalidInputError as exc:
            self._reject(f'bad trajectory: {exc}')
            t0 = msgs.time_to_ns(msg.header.stamp)
            times = [t0 + i * self._tick_ns for i in range(max(1, len(msg.points)))]
            self._add_targets(times, [None] * len(times), [])
            return
        self._add_targets(times, list(q), names)

    def _latest_target(self, t_ns: int) -> int | None:
        i = bisect_right(self._target_t, t_ns)
        return self._target_t[i - 1] if i else None

    def _targets_ready(self, t: float) -> bool:
        """Lockstep: a target sample stamped at every tick from the previous instant to t."""
        if self._await is None:
            self._await = (self.p['await_joint_targets'] and self.p['lockstep_mode'] == 'lockstep'
                           and bool(self.clock.participants))
        if not self._await or self._prev_ns is None:
            return True
        t_ns = int(round(t * 1e9))
        return all(tj in self._target_q for tj in range(self._prev_ns, t_ns, self._tick_ns))

    # --- instants -------------------------------------------------------------------------

    def _prepare(self, t: float) -> None:
        """Integrate tick by tick up to ``t``; render the cameras due at ``t`` (never raises)."""
        t_ns = int(round(t * 1e9))
        self._frames = []
        try:
            p0 = time.perf_counter()
            if self._prev_ns is None:
                self._sample_state(t_ns)
            else:
                for tj in range(self._prev_ns, t_ns, self._tick_ns):
                    latest = self._latest_target(tj)
                    with ACCOUNT.step('physics'):
                        if latest is not None:
                            self.executor_.apply_joint_targets(self._target_q[latest])
                        self.sim.step(self._substeps)
                    self._sample_state(tj + self._tick_ns)
                old = [x for x in self._target_t[:-1] if x < t_ns - _KEEP_NS]
                for x in old:
                    del self._target_q[x]
                del self._target_t[:len(old)]
            self.stats['physics_s'] += time.perf_counter() - p0
            self._prev_ns = t_ns
            r0 = time.perf_counter()
            for key, rate in self._rates.items():
                if not rate.due(t_ns):
                    continue
                if self._img_pub[key].get_subscription_count() == 0:
                    self._frames.append((key, None))    # no reader: CameraInfo only
                    continue
                with ACCOUNT.step(f'render {key}'):
                    self._frames.append((key, self._image_msg(key, t)))
            self.stats['render_s'] += time.perf_counter() - r0
        except (InvalidInputError, ValueError, ArithmeticError) as exc:
            self.get_logger().error(f'sim tick at t={t:.3f} s failed: {exc!r}')
            self._frames = []
        self.ticks += 1

    @ACCOUNT.timed('state sample')
    def _sample_state(self, t_ns: int) -> None:
        """Record the state of the tick ``t_ns`` for the next batch."""
        s0 = time.perf_counter()
        sim = self.sim
        feet = sim.foot_forces()  # read once: the CoP and the FSR come from the same contacts
        T = sim.torso_pose()
        tw = sim.torso_twist()
        self._cop = sensors.total_cop(feet)
        self._state.append((t_ns, sim.joint_positions(), sim.joint_velocities(),
                            sim.joint_efforts(), self._cop,
                            np.concatenate([feet['left'].fsr, feet['right'].fsr]), T, tw))
        self.stats['state_s'] += time.perf_counter() - s0

    def _on_tick(self, t: float) -> bool:
        """Publish the frames rendered for ``t`` and wait until every reader has them."""
        sent = []
        for key, msg in self._frames:
            w, h = self._size[key]
            self._info_pub[key].publish(msgs.camera_info_cdr(self._K[key], w, h, t,
                                                             interfaces.FRAMES[key]))
            sent.append((self._info_pub[key],))
            if msg is not None:
                self._img_pub[key].publish(msg)
                sent[-1] += (self._img_pub[key],)
        self._frames = []
        if self.p['lockstep_mode'] != 'lockstep':
            return True
        w0 = time.perf_counter()
        if self.clock.ticks == 0:
            self._wait_acked(self._pub_ref, t)
        for pubs in sent:
            for pub in pubs:
                self._wait_acked(pub, t)
        self.stats['ack_wait_s'] += time.perf_counter() - w0
        return True

    def _wait_acked(self, pub, t: float) -> None:
        """
        Wait until every reader has the message just published on ``pub``.

        A participant that ran tick t before its image arrived would use the previous one: the
        run would no longer be deterministic. So the wait is never given up; every
        ``ack_timeout`` it is logged and reported on /lockstep/events (a reader that died is
        unmatched after its lease and ends the wait).
        """
        w0 = time.perf_counter()
        step = Duration(nanoseconds=int(self.p['ack_timeout'] * 1e9))
        while not pub.wait_for_all_acked(step):
            self.clock.events.report(t, f'{pub.topic_name} delivery',
                                     time.perf_counter() - w0, gave_up=False)

    def _after_tick(self, t: float) -> None:
        """Publish the state batches (and the latest samples) due at ``t``; ground truth."""
        t_ns = int(round(t * 1e9))
        s0 = time.perf_counter()
        try:
            if t_ns >= self._next_batch_ns and self._state:
                self._next_batch_ns = t_ns + self._batch_ns
                with ACCOUNT.step('state batches'):
                    self._publish_state(self._state)
                self._state = []
            if t_ns >= self._next_gt_ns:
                self._next_gt_ns = t_ns + self._gt_period_ns
                with ACCOUNT.step('ground truth'):
                    self._publish_ground_truth(t)
            if self._scene_rate.due(t_ns) and self._pub_scene.get_subscription_count() > 0:
                c0 = time.perf_counter()
                with ACCOUNT.step('scene'):
                    self._publish_scene(t, t_ns)
                self.stats['scene_s'] += time.perf_counter() - c0
        except (InvalidInputError, ValueError, ArithmeticError) as exc:
            self.get_logger().error(f'sim sensors at t={t:.3f} s failed: {exc!r}')
            self._state = []
        self.stats['publish_s'] += time.perf_counter() - s0

    def _publish_scene(self, t: float, t_ns: int) -> None:
        """Publish /vs/scene: robot and trails, and the fixed world once a second."""
        sm = self.scene_model
        self._trails.add(self.sim.com(), self._cop)
        items = sm.robot_items() + self._trails.items()
        if t_ns >= self._next_static_ns:
            self._next_static_ns = t_ns + int(STATIC_SCENE_PERIOD * 1e9)
            items += sm.static_items()
        self._pub_scene.publish(msgs.scene_to_cdr(items, t, interfaces.SCENE_FRAME))

    def _publish_state(self, samples: list) -> None:
        """Publish the batches of ``samples`` and their latest sample (CDR, published raw)."""
        times = [s[0] for s in samples]
        tl, q, dq, tau, cop, fsr, T, tw = samples[-1]
        t = tl * 1e-9
        self._pub_js_b.publish(msgs.joint_trajectory_cdr(
            self._joint_names, times, [s[1] for s in samples], [s[2] for s in samples],
            [s[3] for s in samples]))
        self._pub_js.publish(msgs.joint_state_cdr(t, 'base_link', self._joint_names, q, dq, tau))
        grounded = [s for s in samples if np.all(np.isfinite(s[4]))]
        if grounded:
            self._pub_cop_b.publish(msgs.points_to_path_cdr(
                [s[0] for s in grounded], [[s[4][0], s[4][1], 0.0] for s in grounded],
                'world'))
        if np.all(np.isfinite(cop)):
            self._pub_cop.publish(msgs.point_stamped_cdr([cop[0], cop[1], 0.0], t, 'world'))
        self._pub_fsr_b.publish(msgs.samples_array_cdr(times, [s[5] for s in samples],
                                                       FSR_BATCH_LABEL))
        self._pub_fsr.publish(msgs.float64_array_cdr(fsr, interfaces.FSR_LABEL))
        Rs = np.array([s[6][:3, :3] for s in samples])
        nus = np.array([np.concatenate([s[6][:3, :3].T @ s[7][:3], s[6][:3, :3].T @ s[7][3:]])
                        for s in samples])
        self._pub_odom_b.publish(msgs.odometry_batch_cdr(
            times, Rs, [s[6][:3, 3] for s in samples], nus, 'world', 'base_link'))
        self._pub_odom.publish(msgs.odometry_cdr(Rs[-1], T[:3, 3], nus[-1], t, 'world',
                                                 'base_link'))

    def _publish_ground_truth(self, t: float) -> None:
        gx, gy, gz, gyaw = self._goal_torso
        c, s = math.cos(gyaw), math.sin(gyaw)
        Rg = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        self._pub_target.publish(msgs.pose_stamped_cdr(Rg, [gx, gy, gz], t, 'world'))
        centres = [To[:3, 3] for To in self.sim.obstacle_poses().values()]
        self._pub_obst.publish(msgs.positions_cdr(np.reshape(centres, (-1, 3)), t, 'world'))

    def on_shutdown(self) -> None:
        """Stop ticking, log where the bridge's wall time went, release the renderer."""
        self.master.stop()
        per = {k: f'{1e3 * v / max(1, self.ticks):.2f}' for k, v in self.stats.items()}
        self.get_logger().info(f'{self.ticks} instants; wall ms per instant: {per}; '
                               f'{self.rejected} joint target messages rejected; '
                               f'{self.clock.stalls} stalls')
        self.sim.close()


NODE = SimBridgeNode


def main(argv=None) -> int:
    """Console script ``hvs-sim-bridge``."""
    return run_node(SimBridgeNode, argv, writer_heartbeat=True)


if __name__ == '__main__':
    raise SystemExit(main())
