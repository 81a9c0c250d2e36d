"""
MuJoCo NAO sim bridge: joint targets in; cameras, depth, joints, CoP/FSR, ground truth, /clock.

The bridge is the graph's clock master (:mod:`humanoid_vs_ros.ros.clock_master`: it replaces
:mod:`humanoid_vs_ros.nodes.clock` and takes the same clock parameters, filled by
``hvs-experiment``). At tick ``t_k`` it integrates the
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
  ``/vs/target_image`` once (transient_local): the reference view of
  :func:`~humanoid_vs_ros.sim.target_view.render_target_view` (``target_view: head`` or
  ``fixed``) with the robot standing at ``goal_pose``; ``/vs/scene``
  (visualization_msgs/MarkerArray, frame ``world``) at ``scene_rate``: the robot's bodies, the
  CoM and ZMP trails and, every second, the fixed world, the security circles and the goal
  (:class:`~humanoid_vs_ros.sim.scene_markers.SceneModel`).

Decisions: sensor rates are realised on the tick grid
(:class:`~humanoid_vs_ros.ros.ticker.RateSchedule`). In lockstep, each image and CameraInfo
publisher waits (``wait_for_all_acked``) until every subscriber has received the message before
``/clock`` goes out, so the tracker of the same tick always sees it (and the first tick waits
likewise for the target image to be delivered).
Rendering happens on the node's single executor thread (MuJoCo's GL context is not shared).
The scene is published after ``/clock`` with the other recorder-only sensors, encoded straight to
CDR (:func:`~humanoid_vs_ros.ros.conversions.scene_to_cdr`); the fixed world only once a second
(its 4600-vertex poster is most of the bytes).
"""

import math
import time

from geometry_msgs.msg import PointStamped, Pose, PoseArray, PoseStamped
from humanoid_vs_ros.config import ParamSpec
from humanoid_vs_ros.errors import InvalidInputError, InvalidParameterError
from humanoid_vs_ros.ros import conversions as msgs
from humanoid_vs_ros.ros import interfaces
from humanoid_vs_ros.ros.clock_master import CLOCK_SPECS, ClockMaster
from humanoid_vs_ros.ros.params import setup_node_params
from humanoid_vs_ros.ros.runner import run_node
from humanoid_vs_ros.ros.ticker import RateSchedule
from humanoid_vs_ros.sim import model as robot_model
from humanoid_vs_ros.sim import sensors
from humanoid_vs_ros.sim.executor import WalkingExecutor
from humanoid_vs_ros.sim.scene import FIXED_CAMERA
from humanoid_vs_ros.sim.scene_markers import SceneModel, Trails
from humanoid_vs_ros.sim.simulator import NaoSim
from humanoid_vs_ros.sim.standing import goal_torso_pose, stand_sample
from humanoid_vs_ros.sim.target_view import camera_image, ENCODINGS, render_target_view
from nav_msgs.msg import Odometry
import numpy as np
from rclpy.duration import Duration
from rclpy.node import Node
from sensor_msgs.msg import CameraInfo, Image, JointState
from std_msgs.msg import Float64MultiArray
from visualization_msgs.msg import MarkerArray

#: Name of the synthetic lockstep participant "joint targets of this tick have arrived".
JOINT_TARGETS_ACK = '__joint_targets__'
#: Simulator camera of each camera stream of :data:`humanoid_vs_ros.ros.interfaces.CAMERAS`.
SIM_CAMERAS = {'front': robot_model.CAMERA_TOP, 'depth': robot_model.CAMERA_DEPTH,
               'fixed': FIXED_CAMERA}
#: Period of the fixed part of /vs/scene (world geoms, poster texture, circles, goal), in s.
STATIC_SCENE_PERIOD = 1.0

SPECS = CLOCK_SPECS + (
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
              '/ground_truth/obstacles (odom: every tick)', 's', low=0.0, high=10.0,
              low_open=True, default=0.1),
    ParamSpec('await_joint_targets', 'bool', 'lockstep: the next tick also waits for '
              '/joint_targets stamped with this tick', default=True),
    ParamSpec('joint_targets_topic', 'str', 'joint target input topic',
              default=interfaces.JOINT_TARGETS),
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


class SimBridgeNode(Node):
    """The MuJoCo simulation as the clock master of the graph (see module docstring)."""

    def __init__(self, *, context=None, name: str = 'sim_bridge', cli_args=None) -> None:
        """Declare parameters, build the simulation, publish the target image."""
        super().__init__(name, context=context, cli_args=cli_args,
                         use_global_arguments=cli_args is None)
        self.p = p = setup_node_params(self, SPECS, use_sim_time=False)
        self.master = ClockMaster(self, p, on_tick=self._on_tick, after_tick=self._after_tick,
                                  settle_time=p['settle_time'])
        self.clock = self.master.clock
        if p['start_pose'] and len(p['start_pose']) != 3:
            raise InvalidParameterError(f'parameter {name}.start_pose: expected empty or 3 '
                                        f'values x, y, yaw, got {p["start_pose"]}')
        try:
            self.sim = NaoSim(p['scene'], cameras=tuple(SIM_CAMERAS.values()))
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
        self._rates = {'front': RateSchedule(p['camera_rate']),
                       'depth': RateSchedule(p['depth_rate']),
                       'fixed': RateSchedule(p['fixed_camera_rate'] if self._fixed_on else 0.0)}
        self._cams = SIM_CAMERAS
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
                      'after_clock_s': 0.0, 'scene_s': 0.0}
        self._tick_ok = False
        self.sim.warmup()
        self._goal_torso = goal_torso_pose(self.sim, self.goal)
        self._publish_target_image()
        self.sim.reset(stand_sample(*self.start))
        self.executor_ = WalkingExecutor(self.sim)
        self.executor_.set_head(0.0, p['head_pitch'])
        self.scene_model = SceneModel(self.sim, p['security_distance'], self.goal)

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

    def _image_msg(self, key: str, t: float) -> Image:
        if key == 'depth':
            return msgs.numpy_to_image(
                self.sim.render_depth(self._cams[key]).astype(np.float32), '32FC1', t,
                interfaces.FRAMES[key])
        return msgs.numpy_to_image(camera_image(self.sim, self._cams[key], self._encoding),
                                   self._encoding, t, interfaces.FRAMES[key])

    # --- inputs ---------------------------------------------------------------------------

    def _on_targets(self, msg: JointState) -> None:
        stamp_ns = msgs.time_to_ns(msg.header.stamp)
        q, reason = robot_model.joint_vector(msg.name, msg.position, self.executor_.targets)
        if q is None:
            self.rejected += 1
            if reason not in self._reject_reasons:
                self._reject_reasons.add(reason)
                self.get_logger().error(f'joint targets rejected ({reason}); holding the '
                                        'last posture')
        else:
            self.executor_.apply_joint_targets(q)
        if self._await and self.clock.current_ns is not None and \
                stamp_ns == self.clock.current_ns:
            # Counts as this tick's "joint targets arrived" ack, also when rejected (the robot
            # then holds its posture) so that a bad publisher never stalls the simulation.
            self.clock.acknowledge(JOINT_TARGETS_ACK, stamp_ns)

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
        t_ns = int(round(t * 1e9))
        try:
            self._publish_state(t, t_ns)
            if self._scene_rate.due(t_ns):
                c0 = time.perf_counter()
                self._publish_scene(t, t_ns)
                self.stats['scene_s'] += time.perf_counter() - c0
        except (InvalidInputError, ValueError, ArithmeticError) as exc:
            self.get_logger().error(f'sim sensors at t={t:.3f} s failed: {exc!r}')
        self.stats['after_clock_s'] += time.perf_counter() - s0

    def _publish_scene(self, t: float, t_ns: int) -> None:
        """Publish /vs/scene: robot and trails, and the fixed world once a second."""
        sm = self.scene_model
        self._trails.add(self.sim.com(), self._cop)
        items = sm.robot_items() + self._trails.items()
        if t_ns >= self._next_static_ns:
            self._next_static_ns = t_ns + int(STATIC_SCENE_PERIOD * 1e9)
            items += sm.static_items()
        self._pub_scene.publish(msgs.scene_to_cdr(items, t, interfaces.SCENE_FRAME))

    def _publish_cameras(self, t: float, t_ns: int) -> None:
        sent = []
        s0 = time.perf_counter()
        for key, rate in self._rates.items():
            if rate.due(t_ns):
                r0 = time.perf_counter()
                msg = self._image_msg(key, t)
                self.stats['render_s'] += time.perf_counter() - r0
                w, h = self._size[key]
                self._info_pub[key].publish(msgs.camera_info_from_k(self._K[key], w, h, t,
                                                                    interfaces.FRAMES[key]))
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
        js = JointState(header=msgs.header(t, 'base_link'), name=self._joint_names,
                        position=sim.joint_positions().tolist(),
                        velocity=sim.joint_velocities().tolist(),
                        effort=sim.joint_efforts().tolist())
        self._pub_js.publish(js)
        feet = sim.foot_forces()  # read once: the CoP and the FSR come from the same contacts
        cop = self._cop = sensors.total_cop(feet)
        if np.all(np.isfinite(cop)):
            self._pub_cop.publish(msgs.numpy_to_point_stamped([cop[0], cop[1], 0.0], t, 'world'))
        fsr = np.concatenate([feet['left'].fsr, feet['right'].fsr])
        self._pub_fsr.publish(msgs.numpy_to_float64_array(fsr, interfaces.FSR_LABEL))
        T = sim.torso_pose()
        tw = sim.torso_twist()
        R = T[:3, :3]
        self._pub_odom.publish(msgs.numpy_to_odometry(
            R, T[:3, 3], np.concatenate([R.T @ tw[:3], R.T @ tw[3:]]), t, 'world', 'base_link'))
        if t_ns >= self._next_gt_ns:
            self._next_gt_ns = t_ns + self._gt_period_ns
            gx, gy, gz, gyaw = self._goal_torso
            c, s = math.cos(gyaw), math.sin(gyaw)
            Rg = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
            self._pub_target.publish(msgs.numpy_to_pose_stamped(Rg, [gx, gy, gz], t, 'world'))
            arr = PoseArray(header=msgs.header(t, 'world'))
            for To in sim.obstacle_poses().values():
                pose = Pose()
                pose.position.x, pose.position.y, pose.position.z = (float(v) for v in To[:3, 3])
                arr.poses.append(pose)
            self._pub_obst.publish(arr)

    def on_shutdown(self) -> None:
        """Stop ticking, log where the bridge's wall time went, release the renderer."""
        self.master.stop()
        per = {k: f'{1e3 * v / max(1, self.ticks):.2f}' for k, v in self.stats.items()}
        self.get_logger().info(f'{self.ticks} ticks; wall ms per tick: {per}; '
                               f'{self.rejected} joint target messages rejected; '
                               f'{self.image_ack_timeouts} image ack timeouts')
        self.sim.close()


NODE = SimBridgeNode


def main(argv=None) -> int:
    """Console script ``hvs-sim-bridge``."""
    return run_node(SimBridgeNode, argv, writer_heartbeat=True)


if __name__ == '__main__':
    raise SystemExit(main())
