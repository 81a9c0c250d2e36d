"""Arbiter node on a real rclpy graph: law values, zero /cmd_vel on NaN input, beyond the hold."""

import math

from geometry_msgs.msg import PointStamped, Twist, TwistStamped
from humanoid_vs_ros.lockstep.barrier import LockstepClock, wait_until
from humanoid_vs_ros.nodes.arbiter import ArbiterNode
from humanoid_vs_ros.ros import conversions as msgs
from humanoid_vs_ros.ros.executors import make_executor
import numpy as np
import pytest
import rclpy
import rclpy.utilities
from std_msgs.msg import Float64MultiArray

PERIOD = 0.01


class Rig:
    """Clock master + foreign publisher node + arbiter under test, one executor."""

    def __init__(self, domain, overrides, script, t_end, extra_pub=None):
        self.ctx = rclpy.Context()
        rclpy.init(context=self.ctx, domain_id=domain)
        self.ex = make_executor(self.ctx)
        args = ['--ros-args'] + sum((['-p', o] for o in overrides), [])
        self.arbiter = ArbiterNode(context=self.ctx, cli_args=args)
        self.foreign = rclpy.create_node('foreign', context=self.ctx)
        self.master = rclpy.create_node('master', context=self.ctx)
        for n in (self.arbiter, self.foreign, self.master):
            self.ex.add_node(n)
        self.pub_task = self.foreign.create_publisher(Float64MultiArray, '/vs/task', 10)
        self.pub_twist = self.foreign.create_publisher(TwistStamped, '/arbiter/twist_in', 10)
        self.pubs = [self.pub_task, self.pub_twist]
        if extra_pub is not None:
            name, mtype, topic = extra_pub
            setattr(self, f'pub_{name}', self.foreign.create_publisher(mtype, topic, 10))
            self.pubs.append(getattr(self, f'pub_{name}'))
        self.cmd = []
        self.cam = {}
        self.cam_all = []
        self.tbg = []
        self.foreign.create_subscription(Twist, '/cmd_vel', self.cmd.append, 100)
        self.foreign.create_subscription(Float64MultiArray, '/vs/tbg',
                                         lambda m: self.tbg.append(np.array(m.data)), 100)
        self.foreign.create_subscription(
            TwistStamped, '/vs/camera_twist',
            self._on_cam, 100)
        self.clock = LockstepClock(self.master, PERIOD, lambda t: script(self, t) is None,
                                   participants=['arbiter'], ack_timeout=5.0, t_end=t_end)

    def _on_cam(self, m):
        t, nu = round(msgs.time_to_sec(m.header.stamp), 6), msgs.twist_to_numpy(m.twist)
        self.cam_all.append((t, nu))
        self.cam[t] = nu           # the last output for a stamp is the tick's command

    def run(self):
        for pub in self.pubs:
            assert wait_until(self.ex, lambda: pub.get_subscription_count() > 0, 20.0)
        assert wait_until(self.ex, lambda: self.clock._pub.get_subscription_count() > 0, 20.0)
        self.clock.start()
        assert wait_until(self.ex, lambda: self.clock.finished, 60.0)
        wait_until(self.ex, lambda: False, 0.1)

    def close(self):
        self.ex.shutdown()
        for n in (self.arbiter, self.foreign, self.master):
            n.destroy_node()
        rclpy.utilities.try_shutdown(context=self.ctx)


def _blocks(values):
    """Return run-length blocks [(is_zero, count)] of a sequence of 6-vectors."""
    out = []
    for v in values:
        z = bool(np.all(v == 0.0))
        if out and out[-1][0] == z:
            out[-1][1] += 1
        else:
            out.append([z, 1])
    return [tuple(b) for b in out]


def test_nan_twist_from_foreign_publisher_zeroes_cmd_vel(domain):
    v_ok = np.array([0.05, -0.02, 0.0, 0.0, 0.0, 0.1])

    def script(rig, t):
        k = round(t / PERIOD)
        if k < 10 or k >= 15:
            rig.pub_twist.publish(msgs.numpy_to_twist_stamped(v_ok, t, 'base_link'))
        elif k == 10:
            bad = msgs.numpy_to_twist_stamped(v_ok, t, 'base_link')
            bad.twist.linear.x = math.nan
            rig.pub_twist.publish(bad)

    rig = Rig(domain, ['law:=external', 'stale_timeout:=0.5'], script, t_end=0.2)
    try:
        rig.run()
        cmds = [msgs.twist_to_numpy(m) for m in rig.cmd]
        assert all(np.all(np.isfinite(c)) for c in cmds)
        blocks = _blocks(cmds)
        if blocks[0][0]:                           # tick 0 may run before the first twist arrives
            assert blocks[0][1] == 1
            blocks = blocks[1:]
        # moving, then zero from the NaN on (immediate + per tick), then moving again.
        assert [z for z, _ in blocks] == [False, True, False]
        assert blocks[0][1] in (9, 10, 11)         # one command per valid tick before the NaN
        assert all(not np.all(rig.cam[round(0.01 * k, 6)] == 0.0) for k in range(1, 10))
        for c in cmds:
            if not np.all(c == 0):
                np.testing.assert_allclose(c, [0.05, -0.02, 0, 0, 0, 0.1])
        # zero within one control period of the NaN (published at tick 0.1)
        assert np.all(rig.cam[0.11] == 0.0)
        assert all(np.all(rig.cam[round(0.01 * k, 6)] == 0.0) for k in range(11, 15))
    finally:
        rig.close()


def test_tbg_law_values_then_zero_on_nan_task_and_beyond_the_hold_time(domain):
    e = np.array([0.4, -0.1, 0.3, 0.02, -0.05, 0.1])
    task = msgs.task_to_msg(e, np.eye(6), np.eye(6))
    nan_task = msgs.task_to_msg(e, np.eye(6), np.eye(6))
    nan_task.data[3] = math.nan

    def script(rig, t):
        k = round(t / PERIOD)
        if k < 20 or 25 <= k < 30:
            rig.pub_task.publish(task)
        elif k == 20:
            rig.pub_task.publish(nan_task)

    stale, hold = 0.05, 0.12
    rig = Rig(domain, ['law:=tbg', f'stale_timeout:={stale}', f'hold_time:={hold}',
                       'tbg_duration:=2.0',
                       'max_linear:=1.0', 'max_angular:=5.0', 'obstacle_mode:=none',
                       'walking_limits:=isotropic'],
              script, t_end=0.5)
    try:
        rig.run()
        t0 = None
        for k in range(20):
            t = round(0.01 * k, 6)
            nu = rig.cam[t]
            if np.all(nu == 0):
                continue
            t0 = t if t0 is None else t0
            # Independent TBG gain (22)-(23) with t0 = activation, tf = t0 + 2 s.
            s = (t - t0) / 2.0
            h = 0.5 * (1 - math.cos(math.pi * s))
            h_dot = 0.5 * math.pi / 2.0 * math.sin(math.pi * s)
            lam = 0.01 + h_dot / (1 - h + 0.001)
            # eye-in-hand (24): nu_m = -lambda L^-1 e, /cmd_vel keeps (v_x, v_y, w_z) (eq. 4).
            np.testing.assert_allclose(nu, -lam * e, rtol=1e-9, atol=1e-12)
            # /vs/tbg = [h, h_dot, lambda_v, h_t] of the same tick (published with the twist,
            # one each per tick and in order on each topic): the same closed forms
            i = next(j for j, (tj, _) in enumerate(rig.cam_all) if tj == t)
            np.testing.assert_allclose(rig.tbg[i], [h, h_dot, lam, 0.0], rtol=1e-9,
                                       atol=1e-12)
        assert t0 is not None and t0 <= 0.02
        assert len(rig.tbg) == len(rig.cam_all)
        # one command per tick, also at the re-anchoring (tick 0.25: a new tf, logged)
        assert sorted(rig.cam) == [round(0.01 * k, 6) for k in range(51)]
        # NaN task published at tick 0.2: zero at that tick or the next (within one period;
        # across publishers DDS does not order the task before /clock), and no fallback to the
        # older valid task until a new one arrives (tick 0.25).
        assert all(np.all(rig.cam[round(0.01 * k, 6)] == 0.0) for k in range(21, 25))
        # task resumes at k = 25..29, then stops: held (moving) while younger than hold_time,
        # zero once older.
        assert not np.all(rig.cam[0.26] == 0.0)
        last = 0.29
        for k in range(30, 51):
            t = round(0.01 * k, 6)
            if t > last + hold + PERIOD + 1e-9:
                assert np.all(rig.cam[t] == 0.0), t
            if t < last + hold - PERIOD - 1e-9:
                assert not np.all(rig.cam[t] == 0.0), t
        cmds = [msgs.twist_to_numpy(m) for m in rig.cmd]
        assert np.all(cmds[-1] == 0.0) and all(np.all(np.isfinite(c)) for c in cmds)
        for c in cmds:                             # only v_x, v_y, w_z are ever commanded
            assert c[2] == 0.0 and c[3] == 0.0 and c[4] == 0.0
    finally:
        rig.close()


def test_obstacle_inside_security_distance_takes_priority_eq_38(domain):
    e = np.array([0.4, -0.1, 0.3, 0.02, -0.05, 0.1])
    task = msgs.task_to_msg(e, np.eye(6), np.eye(6))
    p_obstacle = np.array([0.3, 0.1])

    def script(rig, t):
        rig.pub_task.publish(task)
        if t >= 0.1:
            rig.pub_obstacle.publish(msgs.numpy_to_point_stamped(p_obstacle, t, 'base_link'))

    d_s, lam_o = 0.5, 0.7
    rig = Rig(domain, ['law:=tbg', 'obstacle_mode:=switching', f'security_distance:={d_s}',
                       f'lambda_o:={lam_o}', 'max_linear:=1.0', 'max_angular:=5.0',
                       'walking_limits:=isotropic'],
              script, t_end=0.3, extra_pub=('obstacle', PointStamped, '/obstacle'))
    try:
        rig.run()
        dist = float(np.hypot(*p_obstacle))
        g_o = -p_obstacle / dist                 # gradient (34): (x_r - x_o)/x_o, x_r = 0
        for k in range(15, 31):
            nu = rig.cam[round(0.01 * k, 6)]
            # Hierarchy (38): the primary task is exact, J_o nu = -lambda_o e_o (e_o = x_o - d_s)
            assert float(g_o @ nu[:2]) == pytest.approx(-lam_o * (dist - d_s), rel=1e-9)
            assert float(g_o @ nu[:2]) > 0       # moving away from the obstacle
        nu_free = rig.cam[0.05]                  # before the obstacle: visual law alone
        assert not float(g_o @ nu_free[:2]) == pytest.approx(-lam_o * (dist - d_s))
    finally:
        rig.close()


def test_a_singular_interaction_matrix_gives_zero_cmd_vel_and_the_reason(domain):
    """L_hat = 0 (finite, so the message passes): zero /cmd_vel, the rule on the status."""
    from diagnostic_msgs.msg import DiagnosticStatus
    e = np.array([0.4, -0.1, 0.3, 0.02, -0.05, 0.1])
    good = msgs.task_to_msg(e, np.eye(6), np.eye(6))
    singular = msgs.task_to_msg(e, np.zeros((6, 6)), np.eye(6))

    def script(rig, t):
        k = round(t / PERIOD)
        rig.pub_task.publish(singular if 10 <= k < 20 else good)

    rig = Rig(domain, ['law:=tbg', 'stale_timeout:=0.05', 'hold_time:=0.0',
                       'tbg_duration:=2.0', 'obstacle_mode:=none'], script, t_end=0.3)
    status = {}

    def on_status(m):
        values = {kv.key: kv.value for kv in m.values}
        status[round(float(values['stamp']), 6)] = (m.level, m.message, values['law'])
    rig.foreign.create_subscription(DiagnosticStatus, '/vs/arbiter_status', on_status, 100)
    try:
        rig.run()
        assert wait_until(rig.ex, lambda: len(status) >= 31, 20.0)
        # the singular task of tick k is used at tick k or k + 1 (DDS orders neither topic)
        for k in range(11, 20):
            t = round(0.01 * k, 6)
            assert np.all(rig.cam[t] == 0.0), t
            level, message, law = status[t]
            assert level == DiagnosticStatus.WARN and law == 'stopped', (t, status[t])
            assert 'J_v = L_hat M is zero' in message and 'the law refuses' in message
        for k in list(range(2, 10)) + list(range(21, 31)):
            t = round(0.01 * k, 6)
            assert not np.all(rig.cam[t] == 0.0) and status[t][0] == DiagnosticStatus.OK, t
        cmds = [msgs.twist_to_numpy(m) for m in rig.cmd]
        assert all(np.all(np.isfinite(c)) for c in cmds)
        assert sum(np.all(c == 0.0) for c in cmds) >= 9
    finally:
        rig.close()
