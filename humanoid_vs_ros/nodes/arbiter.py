"""
TBG-hierarchy arbiter node: visual task (+ obstacle) in, nu_c and ``/cmd_vel`` out.

Runs the core :class:`humanoid_vs_ros.core.arbiter.Arbiter` once per control tick (``/clock`` ticks
in simulation, a wall timer on a real robot): the TBG law (22)-(24) or the exponential law (7)/(14)
for the visual task, combined with the obstacle task by switching (24)/(38) or by the smooth
transition (39)-(40). The result is the robot twist nu_m; ``/cmd_vel`` carries its walking-
generator part (4): ``linear.x = v_x``, ``linear.y = v_y``, ``angular.z = w_z`` (base frame, x
forward, y left) -- the topic and type NAO's own ROS 2 driver (naoqi_driver) takes, so this node
drives a real NAO's walk engine unchanged with ``tick_source:=timer use_sim_time:=false``.
``/vs/camera_twist`` is nu_c = M nu_m, the twist in the task's frame (head camera eye-in-hand).

Safety (issue 8): ``/cmd_vel`` is zero -- published at once and on every tick -- whenever the
task is missing (target lost: empty /vs/task), older than ``stale_timeout`` (sim time of arrival),
malformed (wrong layout, NaN/inf: also rejected in the callback itself, so the zero goes out
within the same control period), or when the core raises. The twist is scaled down uniformly
to respect ``max_linear``/``max_angular`` (the direction is kept). Decision: the TBG restarts
(t0 = now, tf = t0 + tbg_duration) each time the task becomes valid after having been invalid,
so a run that lost the target converges in finite time again after reacquisition.
``task_filter_window`` > 0 replaces e by its moving average over that many seconds (one gait
cycle, 1.4 s, removes the head camera's gait sway; :mod:`humanoid_vs_ros.core.filters`) before the
law; the average restarts with the TBG. 0 (default) is the paper's law on the measured e.
``law: external`` replaces the visual task by a robot twist from ``external_twist_topic``
(teleoperation or another controller) with the same checks.
"""

import math

from diagnostic_msgs.msg import DiagnosticStatus, KeyValue
from geometry_msgs.msg import PointStamped, Twist, TwistStamped
from humanoid_vs_ros.core import arbiter as core
from humanoid_vs_ros.core import tbg
from humanoid_vs_ros.core.filters import MovingAverage
from humanoid_vs_ros.core.hierarchy import visual_jacobian
from humanoid_vs_ros.errors import InvalidInputError, InvalidParameterError
from humanoid_vs_ros.nodes.servo_controller import unpack_task
from humanoid_vs_ros.ros import conversions as cv
from humanoid_vs_ros.ros.params import ParamSpec
from humanoid_vs_ros.ros.runner import make_ticker, run_node, setup_node_params
import numpy as np
from rclpy.node import Node
from std_msgs.msg import Float64MultiArray


def saturate(nu_m: np.ndarray, max_linear: float, max_angular: float) -> np.ndarray:
    """
    Return nu_m (6,) scaled by one factor k <= 1 so that the limits hold.

    |(v_x, v_y)| <= max_linear (m/s) and |w_z| <= max_angular (rad/s); the direction is kept.
    """
    lin = float(np.hypot(nu_m[0], nu_m[1]))
    ang = abs(float(nu_m[5]))
    k = min(1.0, max_linear / lin if lin > 0 else 1.0, max_angular / ang if ang > 0 else 1.0)
    return nu_m * k


def cmd_vel_of(nu_m: np.ndarray) -> Twist:
    """Return the /cmd_vel Twist of eq. (4): (v_x, v_y, w_z) of the robot twist nu_m (6,)."""
    vx, vy, wz = (float(x) for x in nu_m[[0, 1, 5]])
    return cv.numpy_to_twist([vx, vy, 0.0, 0.0, 0.0, wz])


SPECS = (
    ParamSpec('configuration', 'str', 'camera configuration, sign of (24)',
              choices=('eye_in_hand', 'eye_to_hand')),
    ParamSpec('law', 'str', 'visual law or external twist', choices=('tbg', 'exponential',
                                                                     'external')),
    ParamSpec('obstacle_mode', 'str', 'obstacle handling',
              choices=('none', 'switching', 'smooth')),
    ParamSpec('tbg_duration', 'float', 't_f - t_0 of the TBG', 's', low=0.0, high=3600.0,
              low_open=True),
    ParamSpec('tbg_delta', 'float', 'delta of eq. (22)', '-', low=0.0, high=0.0999,
              low_open=True),
    ParamSpec('tbg_lambda0', 'float', 'lambda_0 of eq. (22)', '1/s', low=0.0, high=10.0,
              low_open=True),
    ParamSpec('lambda_exponential', 'float', 'gain of the exponential law (7)', '1/s',
              low=0.0, high=10.0, low_open=True),
    ParamSpec('security_distance', 'float', 'd_s of eq. (32)', 'm', low=0.0, high=10.0,
              low_open=True),
    ParamSpec('lambda_o', 'float', 'obstacle gain of (38)-(40)', '1/s', low=0.0, high=10.0,
              low_open=True),
    ParamSpec('transition_duration', 'float', 'smooth transition duration', 's', low=0.0,
              high=600.0, low_open=True),
    ParamSpec('task_filter_time_constant', 'float', 'tau of the task-error low-pass fed to the '
              'laws, 0 = off (humanoid_vs_ros.core.arbiter)', 's', low=0.0, high=60.0),
    ParamSpec('obstacle_filter_time_constant', 'float', 'tau of the obstacle-position low-pass, '
              '0 = off (humanoid_vs_ros.core.arbiter)', 's', low=0.0, high=60.0),
    ParamSpec('activation_margin', 'float', 'smooth ramp starts at x_o <= d_s + margin', 'm',
              low=0.0, high=10.0),
    ParamSpec('slide_gain', 'float', 'slide speed along the circle / approach speed', '-',
              low=0.0, high=10.0),
    ParamSpec('clearance_margin', 'float', 'obstacle task regulates x_o to d_s + margin', 'm',
              low=0.0, high=10.0),
    ParamSpec('approach_limit', 'bool', 'smooth law: outside the circle limit the approach to '
              'e_o_dot >= -lambda_o e_o instead of min(e_o, 0)'),
    ParamSpec('control_period', 'float', 'control tick', 's', low=0.0, high=1.0,
              low_open=True),
    ParamSpec('stale_timeout', 'float', 'task age that stops the robot', 's', low=0.0,
              high=10.0, low_open=True),
    ParamSpec('obstacle_timeout', 'float', 'obstacle age after which it is forgotten', 's',
              low=0.0, high=10.0, low_open=True),
    ParamSpec('max_linear', 'float', 'saturation of |(v_x, v_y)|', 'm/s', low=0.0, high=1.0,
              low_open=True),
    ParamSpec('max_angular', 'float', 'saturation of |w_z|', 'rad/s', low=0.0, high=5.0,
              low_open=True),
    ParamSpec('task_filter_window', 'float', 'moving average of e before the law (0: off)',
              's', low=0.0, high=10.0),
    ParamSpec('task_topic', 'str', 'input task topic'),
    ParamSpec('obstacle_topic', 'str', 'input obstacle topic'),
    ParamSpec('external_twist_topic', 'str', 'robot twist input for law external'),
    ParamSpec('base_frame', 'str', 'robot frame of /obstacle and the external twist'),
    ParamSpec('task_frame', 'str', 'frame_id of /vs/camera_twist'),
    ParamSpec('tick_source', 'str', 'what drives the node', choices=('clock', 'timer')),
    ParamSpec('upstream', 'str_list', 'nodes whose lockstep ack is awaited each tick'),
    ParamSpec('ready_timeout', 'float', 'longest wait for upstream acks per tick', 's',
              low=0.0, high=10.0, low_open=True),
)


class ArbiterNode(Node):
    """rclpy wrapper of the core arbiter (see module docstring)."""

    def __init__(self, *, context=None, name: str = 'arbiter', cli_args=None) -> None:
        """Declare parameters, wire topics, start the control tick."""
        super().__init__(name, context=context, cli_args=cli_args,
                         use_global_arguments=cli_args is None)
        self.p = p = setup_node_params(self, SPECS, 'arbiter')
        # Build once to fail at start-up on inconsistent values.
        self._make_core(0.0)
        self._core = None
        self._task = None          # (e, L_hat, M) or None
        self._task_time = None     # sim time of arrival (s)
        self._filter = MovingAverage(p['task_filter_window'])
        self._ext = None
        self._ext_time = None
        self._obstacle = None
        self._obstacle_time = None
        self._reason = 'no task yet'
        self._last_reason = None
        self.stopped_ticks = 0
        self.create_subscription(Float64MultiArray, p['task_topic'], self._on_task, 10)
        self.create_subscription(PointStamped, p['obstacle_topic'], self._on_obstacle, 10)
        self.create_subscription(TwistStamped, p['external_twist_topic'], self._on_ext, 10)
        self._pub_cmd = self.create_publisher(Twist, '/cmd_vel', 10)
        self._pub_cam = self.create_publisher(TwistStamped, '/vs/camera_twist', 10)
        self._pub_status = self.create_publisher(DiagnosticStatus, '/vs/arbiter_status', 10)
        self._pub_tbg = self.create_publisher(Float64MultiArray, '/vs/tbg', 10)
        self.ticker = make_ticker(self, self.on_tick, p['control_period'], p['tick_source'],
                                  p['upstream'], p['ready_timeout'])

    def _make_core(self, t0: float) -> core.Arbiter:
        p = self.p
        try:
            params = core.ArbiterParams(
                configuration=p['configuration'],
                visual_law=('exponential' if p['law'] == 'exponential' else 'tbg'),
                tbg=tbg.TBGParams(t0=t0, tf=t0 + p['tbg_duration'], delta=p['tbg_delta'],
                                  lambda0=p['tbg_lambda0']),
                lambda_exponential=p['lambda_exponential'], obstacle_mode=p['obstacle_mode'],
                security_distance=p['security_distance'], lambda_o=p['lambda_o'],
                transition_duration=p['transition_duration'],
                task_filter_time_constant=p['task_filter_time_constant'],
                obstacle_filter_time_constant=p['obstacle_filter_time_constant'],
                activation_margin=p['activation_margin'], slide_gain=p['slide_gain'],
                clearance_margin=p['clearance_margin'], approach_limit=p['approach_limit'])
        except (InvalidParameterError, ValueError) as exc:
            raise InvalidParameterError(f'parameters of node {self.get_name()!r}: {exc}') from None
        return core.Arbiter(params)

    def _now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    # --- inputs -------------------------------------------------------------------------

    def _on_task(self, msg: Float64MultiArray) -> None:
        try:
            task = unpack_task(msg)
        except InvalidInputError as exc:
            self._task = None      # never fall back to an older task after a bad message
            self._invalidate(f'malformed task message rejected: {exc}')
            return
        now = self._now()
        if task is not None:
            if self._core is None:
                self._filter.reset()  # the average restarts with the TBG
            try:
                task = (self._filter.update(now, task[0]), task[1], task[2])
            except InvalidInputError as exc:
                self._filter.reset()
                self._task = None
                self._invalidate(f'task filter rejected the task: {exc}')
                return
        self._task, self._task_time = task, now
        if task is None:
            self._invalidate('target lost (empty task)')

    def _on_ext(self, msg: TwistStamped) -> None:
        try:
            nu, _, frame = cv.twist_stamped_to_numpy(msg)
            if frame and frame != self.p['base_frame']:
                raise InvalidInputError(f'frame_id {frame!r} is not {self.p["base_frame"]!r}')
        except InvalidInputError as exc:
            self._ext = None
            self._invalidate(f'malformed external twist rejected: {exc}')
            return
        self._ext, self._ext_time = nu, self._now()

    def _on_obstacle(self, msg: PointStamped) -> None:
        try:
            p, _, frame = cv.point_stamped_to_numpy(msg)
            if frame and frame != self.p['base_frame']:
                raise InvalidInputError(f'frame_id {frame!r} is not {self.p["base_frame"]!r}')
        except InvalidInputError as exc:
            self.get_logger().error(f'obstacle message rejected: {exc}')
            self._obstacle = None
            return
        self._obstacle, self._obstacle_time = p[:2], self._now()

    # --- output -------------------------------------------------------------------------

    def _invalidate(self, reason: str) -> None:
        """
        Stop now: zero /cmd_vel at once (and on every tick until the input is valid).

        Only /cmd_vel goes out here; /vs/camera_twist stays one message per control tick.
        """
        self._core = None
        self._reason = reason
        self._pub_cmd.publish(Twist())
        self._log_stop()

    def _publish_zero(self, t: float) -> None:
        self._pub_cmd.publish(Twist())
        self._pub_cam.publish(cv.numpy_to_twist_stamped(np.zeros(6), max(t, 0.0),
                                                        self.p['task_frame']))
        self._log_stop()

    def _log_stop(self) -> None:
        if self._reason != self._last_reason:
            self.get_logger().warning(f'robot stopped: {self._reason}')
            self._last_reason = self._reason

    def _status(self, t: float, law: str, lam: float, h_t: float) -> None:
        # /vs/tbg = [h, dh/dt, lambda_v, h_t] (eqs. (22), (23), (40)) for Figs. 5, 9 and 14.
        h = h_dot = 0.0
        if self._core is not None and self._core.params.visual_law is core.VisualLaw.TBG:
            h = float(tbg.h(t, self._core.params.tbg))
            h_dot = float(tbg.h_dot(t, self._core.params.tbg))
        self._pub_tbg.publish(cv.numpy_to_float64_array(np.array([h, h_dot, lam, h_t]), 'tbg'))
        self._pub_status.publish(DiagnosticStatus(
            level=DiagnosticStatus.OK if law != 'stopped' else DiagnosticStatus.WARN,
            name=self.get_name(), message=law if law != 'stopped' else self._reason,
            values=[KeyValue(key='law', value=law), KeyValue(key='lambda_v', value=f'{lam:.6g}'),
                    KeyValue(key='h_t', value=f'{h_t:.6g}')]))

    def _fresh(self, stamp: float | None, now: float, timeout: float) -> bool:
        return stamp is not None and now - stamp <= timeout + 1e-9

    def on_tick(self, t: float) -> None:
        """Compute and publish one command (never raises)."""
        p = self.p
        try:
            nu_m, M, lam, h_t, law = self._compute(t)
        except (InvalidInputError, np.linalg.LinAlgError) as exc:
            self._core = None
            self._reason = f'control law failed: {exc}'
            nu_m = None
        if nu_m is None:
            self.stopped_ticks += 1
            self._publish_zero(t)
            self._status(t, 'stopped', 0.0, 0.0)
            return
        nu_m = saturate(nu_m, p['max_linear'], p['max_angular'])
        self._pub_cmd.publish(cmd_vel_of(nu_m))
        self._pub_cam.publish(cv.numpy_to_twist_stamped(M @ nu_m, t, p['task_frame']))
        self._status(t, law, lam, h_t)
        if self._last_reason is not None:
            self.get_logger().info(f'robot moving again ({law})')
            self._last_reason = None

    def _compute(self, t: float):
        p = self.p
        if p['law'] == 'external':
            if self._ext is None or not self._fresh(self._ext_time, t, p['stale_timeout']):
                if self._ext is not None:
                    self._reason = 'external twist is stale'
                return None, None, 0.0, 0.0, 'stopped'
            return self._ext.copy(), np.eye(6), 0.0, 0.0, 'external'
        if self._task is None or not self._fresh(self._task_time, t, p['stale_timeout']):
            if self._task is not None:
                self._reason = (f'task is stale (older than {p["stale_timeout"]:g} s)')
            self._core = None
            return None, None, 0.0, 0.0, 'stopped'
        e, L_hat, M = self._task
        if self._core is None:
            self._core = self._make_core(t)
            self.get_logger().info(f'visual task activated at t={t:.3f} s (TBG t0={t:.3f} s, '
                                   f'tf={t + p["tbg_duration"]:.3f} s)')
        obstacle = None
        if self._obstacle is not None and self._fresh(self._obstacle_time, t,
                                                      p['obstacle_timeout']):
            obstacle = self._obstacle
        out = self._core.step(t, e, visual_jacobian(L_hat, M), obstacle)
        if not np.all(np.isfinite(out.nu_m)) or not math.isfinite(out.lambda_v):
            raise InvalidInputError('control law produced a non-finite twist')
        return out.nu_m, M, out.lambda_v, out.h_t, out.law

    def on_shutdown(self) -> None:
        """Publish a last zero /cmd_vel (Ctrl-C, SIGTERM, orchestrator stop)."""
        self._reason = 'node shutting down'
        self._pub_cmd.publish(Twist())


NODE = ArbiterNode


def main(argv=None) -> int:
    """Console script ``hvs-arbiter``."""
    return run_node(ArbiterNode, argv)


if __name__ == '__main__':
    raise SystemExit(main())
