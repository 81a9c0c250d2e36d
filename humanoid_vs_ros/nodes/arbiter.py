"""
TBG-hierarchy arbiter node: visual task (+ obstacle) in, nu_c and ``/cmd_vel`` out.

Wraps :class:`humanoid_vs_ros.core.supervisor.ServoArbiter` (one ``step`` per control tick:
``/clock`` ticks in simulation, a wall timer on a real robot).

Topics (standard types only):

* in ``task_topic`` (``/vs/task``, Float64MultiArray 13x6 [e; L_hat; M], IBVS 17x6 with the
  frame's geometry, of the servo controller; empty = no task), ``obstacle_topic``
  (``/obstacle``, geometry_msgs/PointStamped in ``base_frame``, only while known),
  ``external_twist_topic`` (geometry_msgs/TwistStamped robot twist in ``base_frame``, used with
  ``law: external``: teleoperation or another controller).
* out ``/cmd_vel`` (geometry_msgs/Twist: ``linear.x = v_x``, ``linear.y = v_y``,
  ``angular.z = w_z`` of eq. (4), base frame x forward, y left: the topic and type a humanoid's
  own ROS 2 walk driver takes), ``/vs/camera_twist`` (TwistStamped nu_c = M nu_m in
  ``task_frame``, one per tick), ``/vs/arbiter_status`` (DiagnosticStatus: stamp (s, the
  tick; it has no header), law, lambda_v, h_t, task_age (s), held (true while a late task is
  predicted), tbg_t0 / tbg_tf (s) of the running TBG) and ``/vs/tbg``
  (Float64MultiArray [h, dh/dt, lambda_v, h_t] of eqs. (22), (23), (40), for Figs. 5, 9, 14).

Safety: ``/cmd_vel`` is zero -- at once in the input callback, and on every tick -- while the
target is declared lost (an empty /vs/task), the task is older than the hold time, malformed
(wrong layout, NaN/inf) or the core fails. Missing frames (no /vs/task at all) are held and
predicted by the core up to ``hold_time``.
"""

from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import PointStamped, Twist, TwistStamped
from humanoid_vs_ros.config import ParamSpec
from humanoid_vs_ros.core.arbiter import ARBITER_SPECS
from humanoid_vs_ros.core.control_laws import CommandLimits
from humanoid_vs_ros.core.supervisor import ArbiterCommand, ServoArbiter
from humanoid_vs_ros.errors import InvalidInputError, InvalidParameterError
from humanoid_vs_ros.lockstep.ticker import check_tick_params, make_ticker, tick_specs
from humanoid_vs_ros.robot.profiles import load_profile, ROBOT_SPEC
from humanoid_vs_ros.ros import conversions as msgs
from humanoid_vs_ros.ros import interfaces
from humanoid_vs_ros.ros.params import setup_node_params
from humanoid_vs_ros.ros.runner import run_node
from humanoid_vs_ros.walking.params import load_wpg_params, WPG_CONFIG_SPEC
import numpy as np
from rclpy.node import Node
from std_msgs.msg import Float64MultiArray

SPECS = ARBITER_SPECS + (
    ParamSpec('walking_limits', 'str', 'limits of the commands besides max_linear / '
              'max_angular: walking_generator (the step limits of the robot profile and '
              'wpg_config, as the walking generator saturates its reference) | isotropic (none: '
              'another walk engine)',
              choices=('walking_generator', 'isotropic'), default='walking_generator'),
    ROBOT_SPEC,
    WPG_CONFIG_SPEC,
    ParamSpec('task_topic', 'str', 'input task topic', default=interfaces.TASK),
    ParamSpec('obstacle_topic', 'str', 'input obstacle topic', default=interfaces.OBSTACLE),
    ParamSpec('external_twist_topic', 'str', 'robot twist input for law = external',
              default='/arbiter/twist_in'),
    ParamSpec('base_frame', 'str', 'robot frame of /obstacle and of the external twist',
              default='base_link'),
    ParamSpec('task_frame', 'str', 'frame_id of /vs/camera_twist', default='camera_optical'),
) + tick_specs(control_period=0.01, ready_timeout=0.5)


def default_tick_on(p: dict) -> list[str]:
    """
    Return when the node runs (``tick_on: [auto]``): with its upstream nodes.

    A new task or obstacle comes at the upstream nodes' instants; ``hvs-experiment`` adds the
    re-plan instants of the node whose ``command_source`` it is. Without upstream: every tick.
    """
    return [f'node:{u}' for u in p['upstream'] if u] or ['*']


def command_limits(p: dict) -> CommandLimits:
    """Return the arbiter's command limits: max_linear / max_angular (+ the walker's, if asked)."""
    walker = None
    if p['walking_limits'] == 'walking_generator':
        walker = load_wpg_params(p['wpg_config'] or None,
                                 profile=load_profile(p['robot'])).limits.max_scale
    return CommandLimits(p['max_linear'], p['max_angular'], walker)


class ArbiterNode(Node):
    """rclpy wrapper of :class:`ServoArbiter` (see module docstring)."""

    def __init__(self, *, context=None, name: str = 'arbiter', cli_args=None) -> None:
        """Declare parameters, wire topics, start the control tick."""
        super().__init__(name, context=context, cli_args=cli_args,
                         use_global_arguments=cli_args is None)
        self.p = p = setup_node_params(self, SPECS)
        check_tick_params(p, name)
        try:
            self.arbiter = ServoArbiter({s.name: p[s.name] for s in ARBITER_SPECS},
                                        command_limits(p))
        except (InvalidParameterError, ValueError) as exc:
            raise InvalidParameterError(f'parameters of node {name!r}: {exc}') from None
        self._last_reason = None
        self.stopped_ticks = 0
        self.create_subscription(Float64MultiArray, p['task_topic'], self._on_task, 10)
        self.create_subscription(PointStamped, p['obstacle_topic'], self._on_obstacle, 10)
        self.create_subscription(TwistStamped, p['external_twist_topic'], self._on_ext, 10)
        self._pub_cmd = self.create_publisher(Twist, interfaces.CMD_VEL, 10)
        self._pub_cam = self.create_publisher(TwistStamped, interfaces.CAMERA_TWIST, 10)
        self._pub_status = self.create_publisher(DiagnosticStatus, interfaces.ARBITER_STATUS, 10)
        self._pub_tbg = self.create_publisher(Float64MultiArray, interfaces.TBG, 10)
        self.ticker = make_ticker(self, self.on_tick, p['tick_source'], p['control_period'],
                                  p['upstream'], p['ready_timeout'], deliver=[self._pub_cmd])

    # --- inputs -------------------------------------------------------------------------

    def _on_task(self, msg: Float64MultiArray) -> None:
        try:
            task = msgs.msg_to_task(msg)
        except InvalidInputError as exc:
            self._stop_now(f'malformed task message rejected: {exc}')
            return
        if task is None:
            self._stop_now('target lost (empty task)')
        else:
            self.arbiter.set_task(*task)

    def _frame_ok(self, frame: str) -> None:
        if frame and frame != self.p['base_frame']:
            raise InvalidInputError(f'frame_id {frame!r} is not {self.p["base_frame"]!r}')

    def _on_ext(self, msg: TwistStamped) -> None:
        try:
            nu, _, frame = msgs.twist_stamped_to_numpy(msg)
            self._frame_ok(frame)
        except InvalidInputError as exc:
            self.arbiter.lose_external(f'malformed external twist rejected: {exc}')
            self._pub_cmd.publish(Twist())
            self._log_stop(self.arbiter.reason)
            return
        self.arbiter.set_external(nu)

    def _on_obstacle(self, msg: PointStamped) -> None:
        try:
            p, _, frame = msgs.point_stamped_to_numpy(msg)
            self._frame_ok(frame)
        except InvalidInputError as exc:
            self.get_logger().error(f'obstacle message rejected: {exc}')
            self.arbiter.lose_obstacle()
            return
        self.arbiter.set_obstacle(p[:2])

    # --- output -------------------------------------------------------------------------

    def _stop_now(self, reason: str) -> None:
        """Zero /cmd_vel at once; /vs/camera_twist stays one message per control tick."""
        self.arbiter.lose_task(reason)
        self._pub_cmd.publish(Twist())
        self._log_stop(reason)

    def _log_stop(self, reason: str) -> None:
        if reason != self._last_reason:
            self.get_logger().warning(f'robot stopped: {reason}')
            self._last_reason = reason

    def _publish_status(self, cmd: ArbiterCommand, t: float) -> None:
        # CDR straight from the values, published raw (ros.conversions)
        self._pub_tbg.publish(msgs.float64_array_cdr(
            np.array([cmd.h, cmd.h_dot, cmd.lambda_v, cmd.h_t]), interfaces.TBG_LABEL))
        self._pub_status.publish(msgs.diagnostic_status_cdr(
            DiagnosticStatus.WARN if cmd.stopped else DiagnosticStatus.OK, self.get_name(),
            cmd.reason if cmd.stopped else cmd.law,
            [('stamp', f'{max(t, 0.0):.9f}'), ('law', cmd.law),
             ('lambda_v', f'{cmd.lambda_v:.6g}'), ('h_t', f'{cmd.h_t:.6g}'),
             ('task_age', f'{cmd.task_age:.6g}'), ('held', str(cmd.held).lower()),
             ('tbg_t0', f'{cmd.tbg_t0:.9g}'), ('tbg_tf', f'{cmd.tbg_tf:.9g}')]))

    def on_tick(self, t: float) -> None:
        """Compute and publish one command (never raises)."""
        cmd = self.arbiter.step(t)
        what = 'TBG plan changed' if cmd.activated and cmd.activation.kind == 'retime' else \
            'visual task activated'
        if cmd.activated and cmd.activation.tf_kept:
            self.get_logger().info(f'{what}: {cmd.activation.note}')
        elif cmd.activated:  # a new tf (rclpy wants one severity per call site)
            self.get_logger().warning(f'{what}: {cmd.activation.note}')
        if cmd.notice:
            self.get_logger().warning(cmd.notice)
        self._pub_cmd.publish(msgs.cmd_vel(cmd.nu_m))
        self._pub_cam.publish(msgs.numpy_to_twist_stamped(cmd.nu_task, max(t, 0.0),
                                                          self.p['task_frame']))
        if cmd.stopped:
            self.stopped_ticks += 1
            self._log_stop(cmd.reason)
        elif self._last_reason is not None:
            self.get_logger().info(f'robot moving again ({cmd.law})')
            self._last_reason = None
        self._publish_status(cmd, t)

    def on_shutdown(self) -> None:
        """Publish a last zero /cmd_vel (Ctrl-C, SIGTERM, orchestrator stop)."""
        self._pub_cmd.publish(Twist())


NODE = ArbiterNode


def main(argv=None) -> int:
    """Console script ``hvs-arbiter``."""
    return run_node(ArbiterNode, argv)


if __name__ == '__main__':
    raise SystemExit(main())
