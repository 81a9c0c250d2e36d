"""
MuJoCo NAO sim bridge: joint targets in; cameras, depth, joints, CoP/FSR, ground truth, /clock.

The bridge is the graph's clock master (it replaces :mod:`humanoid_vs_ros.nodes.clock` and takes
the same clock parameters, filled by ``hvs-experiment``). At tick ``t_k`` it integrates the
physics from ``t_(k-1)`` to ``t_k`` with the latest joint targets (position servos), publishes
the cameras due at ``t_k`` (stamped ``t_k``), then ``/clock = t_k``, then the other sensors
stamped ``t_k`` (joint states, CoP, FSR, ground truth: read by no participant, so they are
published while the participants compute, off the tick's critical path). In ``lockstep``
mode the next tick waits for every participant's ack and -- with ``await_joint_targets`` --
for ``/joint_targets`` stamped ``t_k`` (so the physics of every tick uses the targets computed
for it, whatever the transport's ordering: the run is deterministic). In ``realtime`` mode
ticks follow the wall clock and the latest targets are used.

Topics (standard types only; frames: ``world`` z up, optical frames x right, y down, z forward):

* in ``/joint_targets`` (sensor_msgs/JointState): ``name`` = actuator names (``RHipYawPitch``
  is accepted and ignored: it is coupled to ``LHipYawPitch`` as on NAO), ``position`` rad.
  A message with a missing name, a length mismatch or a non-finite value is rejected: the robot
  holds its last targets and one log line per distinct problem names it.
* out ``/clock``; ``/camera/front/image_raw`` (rgb8 or mono8) + ``/camera/front/camera_info``
  (exact K of the simulated camera) at ``camera_rate``; ``/camera/depth/image_raw`` (32FC1, m
  along the optical axis, NaN = no return) + ``/camera/depth/camera_info`` at ``depth_rate``;
  ``/fixed_camera/image_raw`` + ``/fixed_camera/camera_info`` at ``fixed_camera_rate`` when the
  scene has the eye-to-hand dot pattern (or ``fixed_camera_always``); ``/joint_states``
  (position, velocity, effort of the 14 joints); ``/cop`` (PointStamped, world, z = 0; not
  published while airborne); ``/fsr`` (Float64MultiArray, label ``fsr_N``, 8 readings in N:
  left then right foot); ``/ground_truth/odom`` (nav_msgs/Odometry, torso in the world, twist in
  the torso frame); ``/ground_truth/target`` (PoseStamped, the torso pose of the robot standing
  at ``goal_pose``, :func:`goal_torso_pose`, so that it compares with ``/ground_truth/odom``);
  ``/ground_truth/obstacles`` (PoseArray, obstacle centres in the world); and
  ``/vs/target_image`` once (transient_local): eye-in-hand (``target_view: head``) the head
  camera's image with the robot standing at ``goal_pose``, eye-to-hand (``target_view: fixed``)
  the fixed camera's image with the robot at ``goal_pose``.

Decisions: sensor rates are realised on the tick grid (image n at the first tick at or after
n / rate), so 12 Hz on 10 ms ticks alternates 8- and 9-tick gaps and averages exactly 12 Hz.
In lockstep, each image and CameraInfo publisher waits (``wait_for_all_acked``) until every
subscriber has received the message before ``/clock`` goes out, so the tracker of the same tick
always sees it (and the first tick waits likewise for the target image to be delivered).
Rendering happens on the node's single executor thread (MuJoCo's GL context is not shared).
"""

import math
import time

from geometry_msgs.msg import Pose, PoseArray, PoseStamped
from humanoid_vs_ros.errors import InvalidInputError, InvalidParameterError
from humanoid_vs_ros.nodes import clock as clock_node
from humanoid_vs_ros.robot.walking_types import Support, WalkingSample
from humanoid_vs_ros.ros import conversions as cv
from humanoid_vs_ros.ros import fastdds
from humanoid_vs_ros.ros.params import ParamSpec
from humanoid_vs_ros.ros.runner import run_node
from humanoid_vs_ros.sim import model as robot_model
from humanoid_vs_ros.sim import sensors
from humanoid_vs_ros.sim.executor import WalkingExecutor
from humanoid_vs_ros.sim.scene import FIXED_CAMERA
from humanoid_vs_ros.sim.simulator import NaoSim, STAND_COM_HEIGHT, STAND_HALF_SPACING
from humanoid_vs_ros.walking import footsteps as fs
import numpy as np
from rclpy.duration import Duration
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import CameraInfo, Image, JointState
from std_msgs.msg import Float64MultiArray

# Fast DDS: 2 ms writer heartbeats, so that ``wait_for_all_acked`` of the image publishers
# returns within milliseconds (see humanoid_vs_ros.ros.fastdds); before rclpy.init.
fastdds.use_profile(writer_heartbeat=True)

TARGET_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                        reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.TRANSIENT_LOCAL)
#: Name of the synthetic lockstep participant "joint targets of this tick have arrived".
JOINT_TARGETS_ACK = '__joint_targets__'
FSR_LABEL = 'fsr_N'
FRAMES = {'front': 'camera_front_optical', 'depth': 'camera_depth_optical',
          'fixed': 'fixed_camera_optical'}

SPECS = clock_node.SPECS + (
    ParamSpec('scene', 'str', 'scene name (config/scenes) or YAML path'),
    ParamSpec('start_pose', 'float_list', 'initial base pose x, y, yaw in the world (empty: '
              'the robot pose of the scene)', 'm, m, rad', low=-100.0, high=100.0),
    ParamSpec('goal_pose', 'float_list', 'desired base pose x, y, yaw in the world', 'm, m, rad',
              low=-100.0, high=100.0, length=3),
    ParamSpec('target_view', 'str', 'reference image published on /vs/target_image',
              choices=('head', 'fixed', 'none')),
    ParamSpec('camera_rate', 'float', 'head camera frame rate (0 = off)', 'Hz', low=0.0,
              high=100.0),
    ParamSpec('depth_rate', 'float', 'depth camera frame rate (0 = off)', 'Hz', low=0.0,
              high=100.0),
    ParamSpec('fixed_camera_rate', 'float', 'fixed camera frame rate (0 = off)', 'Hz', low=0.0,
              high=100.0),
    ParamSpec('fixed_camera_always', 'bool', 'publish the fixed camera without a dot pattern'),
    ParamSpec('image_encoding', 'str', 'encoding of the head / fixed camera images',
              choices=('rgb8', 'mono8')),
    ParamSpec('ground_truth_period', 'float', 'period of target / obstacle ground truth', 's',
              low=0.0, high=10.0, low_open=True),
    ParamSpec('await_joint_targets', 'bool', 'lockstep: also wait for /joint_targets stamped '
              'with the tick'),
    ParamSpec('joint_targets_topic', 'str', 'joint target input topic'),
    ParamSpec('settle_time', 'float', 'wall time between all participants on /clock and the '
              'first tick (discovery of the other endpoints, e.g. the recorder)', 's', low=0.0,
              high=60.0),
    ParamSpec('head_pitch', 'float', 'head pitch held by the servo (down positive)', 'rad',
              low=-0.6, high=0.5),
)


def stand_sample(x: float, y: float, yaw: float) -> WalkingSample:
    """
    Return the standing WalkingSample (feet side by side) of a base pose in the world.

    The CoM is above the centre of the double-support region (the soles' support-rectangle
    centres), where the walking generator starts from: so the bridge's initial state and the
    first sample of the generator agree and nothing jumps at t = 0.
    """
    c, s = math.cos(yaw), math.sin(yaw)
    h = STAND_HALF_SPACING
    z = np.zeros(3)
    centre = fs.rotation(yaw) @ fs.support_centre()
    com = np.array([x + centre[0], y + centre[1], STAND_COM_HEIGHT])
    return WalkingSample(t=0.0, com_pos=com, com_vel=z, com_acc=z, zmp=com[:2].copy(),
                         left_foot=np.array([x - s * h, y + c * h, 0.0, yaw]),
                         right_foot=np.array([x + s * h, y - c * h, 0.0, yaw]),
                         trunk_yaw=float(yaw), support=Support.DOUBLE)


def goal_torso_pose(sim, goal) -> np.ndarray:
    """
    Return the torso pose (x, y, z, yaw) (4,) of the robot standing at ``goal`` (x, y, yaw).

    ``goal_pose`` (like ``start_pose``) places the feet (:func:`stand_sample`): the CoM, and with
    it the torso that ``/ground_truth/odom`` reports, stand above the soles' support centre, about
    3 cm ahead of the ankles. Decision: ``/ground_truth/target`` is this torso pose -- where the
    torso is when the head camera sees the reference image -- so that the final position error
    compares torso with torso (comparing the torso with ``goal_pose`` itself read a robot standing
    exactly at the goal as ~2.8 cm off). Leaves ``sim`` reset to the goal posture.
    """
    sim.reset(stand_sample(*goal))
    x, y, yaw = sim.base_pose2d()
    return np.array([x, y, float(sim.torso_pose()[2, 3]), yaw])


def joint_vector(names, positions, previous: np.ndarray) -> tuple[np.ndarray | None, str]:
    """
    Return the (14,) ALL_JOINTS target vector of a JointState's names/positions, or a reason.

    Every actuated joint must be named; RHipYawPitch follows LHipYawPitch; unnamed head joints
    keep their ``previous`` value. Returns (None, reason) for bad input (never raises).
    """
    names, positions = list(names), list(positions)
    if len(names) != len(positions):
        return None, f'{len(names)} names but {len(positions)} positions'
    try:
        pos = np.asarray(positions, dtype=float)
    except (TypeError, ValueError):
        return None, 'positions are not numeric'
    if not np.all(np.isfinite(pos)):
        return None, 'non-finite joint target'
    given = dict(zip(names, pos))
    unknown = sorted(set(given) - set(robot_model.ALL_JOINTS))
    if unknown:
        return None, f'unknown joint names {unknown}'
    legs = [n for n in robot_model.ACTUATED_JOINTS if n not in robot_model.HEAD_JOINTS]
    missing = [n for n in legs if n not in given]
    if missing:
        return None, f'missing joints {missing}'
    q = np.array(previous, dtype=float)
    for i, n in enumerate(robot_model.ALL_JOINTS):
        if n in given and n != 'RHipYawPitch':
            q[i] = given[n]
    q[robot_model.ALL_JOINTS.index('RHipYawPitch')] = given['LHipYawPitch']
    return q, ''


class _Rate:
    """Sensor schedule on the tick grid: frame n is due at the first tick >= n / rate."""

    def __init__(self, rate: float) -> None:
        self.rate = rate
        self.next_n = 0

    def due(self, t_ns: int) -> bool:
        if self.rate <= 0:
            return False
        if t_ns * self.rate + 1e3 >= self.next_n * 1e9:
            self.next_n = int(math.floor(t_ns * self.rate / 1e9 + 1e-6)) + 1
            return True
        return False


class SimBridgeNode(clock_node.ClockNode):
    """The MuJoCo simulation as the clock master of the graph (see module docstring)."""

    def __init__(self, *, context=None, name: str = 'sim_bridge', cli_args=None) -> None:
        """Declare parameters, build the simulation, publish the target image."""
        super().__init__(context=context, name=name, cli_args=cli_args, on_tick=self._on_tick,
                         config_name='sim_bridge', specs=SPECS, after_tick=self._after_tick)
        p = self.p
        if p['start_pose'] and len(p['start_pose']) != 3:
            raise InvalidParameterError(f'parameter {name}.start_pose: expected empty or 3 '
                                        f'values x, y, yaw, got {p["start_pose"]}')
        try:
            self.sim = NaoSim(p['scene'], cameras=(robot_model.CAMERA_TOP,
                                                   robot_model.CAMERA_DEPTH, FIXED_CAMERA))
        except InvalidParameterError as exc:
            raise InvalidParameterError(f'parameter {name}.scene: {exc}') from None
        sc = self.sim.scene
        self.start = (tuple(p['start_pose']) if p['start_pose']
                      else (sc.robot_x, sc.robot_y, sc.robot_yaw))
        self.goal = tuple(p['goal_pose'])
        self.executor_ = WalkingExecutor(self.sim)
        self.executor_.set_head(0.0, p['head_pitch'])
        self._encoding = p['image_encoding']
        self._fixed_on = p['fixed_camera_rate'] > 0 and (sc.pattern is not None
                                                         or p['fixed_camera_always'])
        self._rates = {'front': _Rate(p['camera_rate']), 'depth': _Rate(p['depth_rate']),
                       'fixed': _Rate(p['fixed_camera_rate'] if self._fixed_on else 0.0)}
        self._cams = {'front': robot_model.CAMERA_TOP, 'depth': robot_model.CAMERA_DEPTH,
                      'fixed': FIXED_CAMERA}
        self._K = {k: self.sim.intrinsics(c) for k, c in self._cams.items()}
        self._size = {k: (int(self.sim.model.cam_resolution[self.sim.model.camera(c).id][0]),
                          int(self.sim.model.cam_resolution[self.sim.model.camera(c).id][1]))
                      for k, c in self._cams.items()}
        self._img_pub = {
            'front': self.create_publisher(Image, '/camera/front/image_raw', 5),
            'depth': self.create_publisher(Image, '/camera/depth/image_raw', 5),
            'fixed': self.create_publisher(Image, '/fixed_camera/image_raw', 5)}
        self._info_pub = {
            'front': self.create_publisher(CameraInfo, '/camera/front/camera_info', 5),
            'depth': self.create_publisher(CameraInfo, '/camera/depth/camera_info', 5),
            'fixed': self.create_publisher(CameraInfo, '/fixed_camera/camera_info', 5)}
        from geometry_msgs.msg import PointStamped
        from nav_msgs.msg import Odometry
        self._pub_js = self.create_publisher(JointState, '/joint_states', 10)
        self._pub_cop = self.create_publisher(PointStamped, '/cop', 10)
        self._pub_fsr = self.create_publisher(Float64MultiArray, '/fsr', 10)
        self._pub_odom = self.create_publisher(Odometry, '/ground_truth/odom', 10)
        self._pub_target = self.create_publisher(PoseStamped, '/ground_truth/target', 10)
        self._pub_obst = self.create_publisher(PoseArray, '/ground_truth/obstacles', 10)
        self._pub_ref = self.create_publisher(Image, '/vs/target_image', TARGET_QOS)
        self.create_subscription(JointState, p['joint_targets_topic'], self._on_targets, 10)
        # The synthetic participant joins at the first tick (it never subscribes to /clock, so
        # it must not be awaited by the start-up check).
        self._await = (p['await_joint_targets'] and p['lockstep_mode'] == 'lockstep'
                       and bool(self.clock.participants))
        self._joint_names = list(robot_model.ALL_JOINTS)
        self._gt_period_ns = int(round(p['ground_truth_period'] * 1e9))
        self._next_gt_ns = 0
        self._prev_ns = None
        self.rejected = 0
        self.image_ack_timeouts = 0
        self._reject_reasons: set[str] = set()
        self.ticks = 0
        #: wall seconds spent per activity (logged at shutdown; for hvs-bench loop): sensors_s
        #: (cameras, before /clock, render_s and ack_wait_s included) and after_clock_s (the
        #: other sensors, published after /clock while the participants compute)
        self.stats = {'physics_s': 0.0, 'render_s': 0.0, 'ack_wait_s': 0.0, 'sensors_s': 0.0,
                      'after_clock_s': 0.0}
        self._tick_ok = False
        self.sim.warmup()
        self._goal_torso = goal_torso_pose(self.sim, self.goal)  # leaves the robot at the goal
        self._publish_target_image()
        self.sim.reset(stand_sample(*self.start))
        self.executor_ = WalkingExecutor(self.sim)
        self.executor_.set_head(0.0, p['head_pitch'])

    def _try_start(self) -> None:
        """Start like the clock node, after ``settle_time`` (not 0.5 s) of quiet discovery."""
        if self._settled_at is not None and (self._steady.now().nanoseconds - self._settled_at) \
                * 1e-9 < self.p['settle_time']:
            return
        super()._try_start()

    # --- reference image ------------------------------------------------------------------

    def _publish_target_image(self) -> None:
        """Render the reference view of the robot standing at the goal; publish it once."""
        view = self.p['target_view']
        if view == 'none':
            return
        self.sim.set_joint_targets(self.sim.joint_positions())
        key = 'front' if view == 'head' else 'fixed'
        self._pub_ref.publish(self._image_msg(key, 0.0))
        self.get_logger().info(f'target image ({view} camera, robot at goal {self.goal}) '
                               'published on /vs/target_image')

    def _image_msg(self, key: str, t: float) -> Image:
        if key == 'depth':
            return cv.numpy_to_image(self.sim.render_depth(self._cams[key]).astype(np.float32),
                                     '32FC1', t, FRAMES[key])
        rgb = self.sim.render_rgb(self._cams[key])
        if self._encoding == 'mono8':
            import cv2
            return cv.numpy_to_image(cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY), 'mono8', t,
                                     FRAMES[key])
        return cv.numpy_to_image(rgb, 'rgb8', t, FRAMES[key])

    # --- inputs ---------------------------------------------------------------------------

    def _on_targets(self, msg: JointState) -> None:
        stamp_ns = cv.time_to_ns(msg.header.stamp)
        q, reason = joint_vector(msg.name, msg.position, self.executor_.targets)
        if q is None:
            self.rejected += 1
            if reason not in self._reject_reasons:
                self._reject_reasons.add(reason)
                self.get_logger().error(f'joint targets rejected ({reason}); holding the '
                                        'last posture')
        else:
            self.executor_.apply_joint_targets(q)
        if self._await and self.clock._current_ns is not None and \
                stamp_ns == self.clock._current_ns:
            # Counts as this tick's "joint targets arrived" ack, also when rejected (the robot
            # then holds its posture) so that a bad publisher never stalls the simulation.
            from std_msgs.msg import Header
            self.clock._on_ack(Header(stamp=msg.header.stamp, frame_id=JOINT_TARGETS_ACK))

    # --- tick -----------------------------------------------------------------------------

    def _on_tick(self, t: float) -> bool:
        """Integrate up to ``t`` and publish the cameras due at ``t`` (never raises)."""
        t_ns = int(round(t * 1e9))
        if self._await and JOINT_TARGETS_ACK not in self.clock.participants:
            self.clock.participants = self.clock.participants | {JOINT_TARGETS_ACK}
        self._tick_ok = False
        try:
            if self._prev_ns is not None:
                n = int(round((t_ns - self._prev_ns) * 1e-9 / self.sim.timestep))
                if n > 0:
                    p0 = time.perf_counter()
                    self.sim.step(n)
                    self.stats['physics_s'] += time.perf_counter() - p0
            self._prev_ns = t_ns
            self._publish_cameras(t, t_ns)
            self._tick_ok = True
        except (InvalidInputError, ValueError, ArithmeticError) as exc:
            self.get_logger().error(f'sim tick at t={t:.3f} s failed: {exc!r}')
        self.ticks += 1
        return True

    def _after_tick(self, t: float) -> None:
        """
        Publish the sensors due at ``t`` that no participant reads, after ``/clock`` (t_k).

        Joint states, CoP, FSR and ground truth go to the recorder (and to tools); publishing
        them while the participants work takes them off the tick's critical path. The state is
        still that of ``t``: the physics only advances in the next ``on_tick``.
        """
        if not self._tick_ok:
            return
        s0 = time.perf_counter()
        try:
            self._publish_state(t, int(round(t * 1e9)))
        except (InvalidInputError, ValueError, ArithmeticError) as exc:
            self.get_logger().error(f'sim sensors at t={t:.3f} s failed: {exc!r}')
        self.stats['after_clock_s'] += time.perf_counter() - s0

    def _publish_cameras(self, t: float, t_ns: int) -> None:
        sent = []
        s0 = time.perf_counter()
        for key, rate in self._rates.items():
            if rate.due(t_ns):
                r0 = time.perf_counter()
                msg = self._image_msg(key, t)
                self.stats['render_s'] += time.perf_counter() - r0
                w, h = self._size[key]
                self._info_pub[key].publish(cv.camera_info_from_k(self._K[key], w, h, t,
                                                                  FRAMES[key]))
                self._img_pub[key].publish(msg)
                sent.append(key)
        if self.p['lockstep_mode'] == 'lockstep':
            w0 = time.perf_counter()
            deadline = w0 + self.p['ack_timeout']   # one bound for the whole tick
            if self.ticks == 0:
                self._wait_acked(self._pub_ref, t, deadline)
            for key in sent:
                self._wait_acked(self._info_pub[key], t, deadline)
                self._wait_acked(self._img_pub[key], t, deadline)
            if sent:
                self.stats['ack_wait_s'] += time.perf_counter() - w0
        self.stats['sensors_s'] += time.perf_counter() - s0

    def _wait_acked(self, pub, t: float, deadline: float) -> None:
        """
        Wait until every reader has the message just published on ``pub`` (until ``deadline``).

        A participant that ran tick t before its image arrived would use the previous one: the
        run would no longer be deterministic. So the tick's waits share the lockstep ack timeout
        (a starved reader on a loaded machine can take more than 0.5 s, the bound used before),
        and giving up is logged and counted (``image_ack_timeouts``), never silent.
        """
        left = max(deadline - time.perf_counter(), 0.0)
        if pub.wait_for_all_acked(Duration(nanoseconds=int(left * 1e9))):
            return
        self.image_ack_timeouts += 1
        self.get_logger().warning(
            f'lockstep: {pub.topic_name} at t={t:.3f} s not acknowledged by every reader within '
            f'{self.p["ack_timeout"]:g} s; going on (a participant may use an older message; '
            f'{self.image_ack_timeouts} so far)')

    def _publish_state(self, t: float, t_ns: int) -> None:
        sim = self.sim
        js = JointState(header=cv.header(t, 'base_link'), name=self._joint_names,
                        position=sim.joint_positions().tolist(),
                        velocity=sim.joint_velocities().tolist(),
                        effort=sim.joint_efforts().tolist())
        self._pub_js.publish(js)
        feet = sim.foot_forces()  # read once: the CoP and the FSR come from the same contacts
        cop = sensors.total_cop(feet)
        if np.all(np.isfinite(cop)):
            self._pub_cop.publish(cv.numpy_to_point_stamped([cop[0], cop[1], 0.0], t, 'world'))
        fsr = np.concatenate([feet['left'].fsr, feet['right'].fsr])
        self._pub_fsr.publish(cv.numpy_to_float64_array(fsr, FSR_LABEL))
        T = sim.torso_pose()
        tw = sim.torso_twist()
        R = T[:3, :3]
        self._pub_odom.publish(cv.numpy_to_odometry(
            R, T[:3, 3], np.concatenate([R.T @ tw[:3], R.T @ tw[3:]]), t, 'world', 'base_link'))
        if t_ns >= self._next_gt_ns:
            self._next_gt_ns = t_ns + self._gt_period_ns
            gx, gy, gz, gyaw = self._goal_torso
            c, s = math.cos(gyaw), math.sin(gyaw)
            Rg = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
            self._pub_target.publish(cv.numpy_to_pose_stamped(Rg, [gx, gy, gz], t, 'world'))
            arr = PoseArray(header=cv.header(t, 'world'))
            for To in sim.obstacle_poses().values():
                pose = Pose()
                pose.position.x, pose.position.y, pose.position.z = (float(v) for v in To[:3, 3])
                arr.poses.append(pose)
            self._pub_obst.publish(arr)

    def on_shutdown(self) -> None:
        """Stop ticking, log where the bridge's wall time went, release the renderer."""
        super().on_shutdown()
        per = {k: f'{1e3 * v / max(1, self.ticks):.2f}' for k, v in self.stats.items()}
        self.get_logger().info(f'{self.ticks} ticks; wall ms per tick: {per}; '
                               f'{self.rejected} joint target messages rejected; '
                               f'{self.image_ack_timeouts} image ack timeouts')
        self.sim.close()


NODE = SimBridgeNode


def main(argv=None) -> int:
    """Console script ``hvs-sim-bridge``."""
    return run_node(SimBridgeNode, argv)


if __name__ == '__main__':
    raise SystemExit(main())
