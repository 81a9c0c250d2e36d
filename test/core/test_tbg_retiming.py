"""
The TBG plan that knows where the robot stands: re-timing when the walker cannot follow it.

Control-core closed loops (no ROS): the kinematic walking robot of
:mod:`humanoid_vs_ros.testing.planar_servo` on the PBVS task (8) with its exact interaction
matrix, so that a loop that follows its plan is exactly e_dot = -lambda(t) e (25) and the closed
form of the running plan (31) is the independent reference. Slow-downs are injected in the plant:
a velocity cap the arbiter knows (the walking limits), and a robot held still that the arbiter
does not know about.
"""

import math

from humanoid_vs_ros.core import supervisor, tbg
from humanoid_vs_ros.core.control_laws import CommandLimits
from humanoid_vs_ros.core.supervisor import ServoArbiter
from humanoid_vs_ros.core.tbg_plan import Plan, reanchor_floor, RESIDUAL_FRACTION, shortest_plan
from humanoid_vs_ros.testing.planar_servo import PosterScene, step_pose
import numpy as np
import pytest

DT = 0.01
SCENE = PosterScene()


def _frames(t_end: float, rate: float = 12.0) -> set:
    """Ticks (int) of the 10 ms grid that carry a camera frame at ``rate`` Hz."""
    return {k for k in range(int(round(t_end / DT)))
            if k == 0 or int(k * DT * rate + 1e-9) > int((k - 1) * DT * rate + 1e-9)}


def _lateral_cap(v_max: float):
    """Return the largest uniform scale of a walker that walks sideways at most ``v_max`` m/s."""
    def max_scale(cmd) -> float:
        return v_max / abs(cmd[1]) if abs(cmd[1]) > 0 else math.inf
    return max_scale


def _arbiter(limits=None, **p):
    base = {'law': 'tbg', 'obstacle_mode': 'none', 'tbg_duration': 30.0, 'stale_timeout': 0.25,
            'hold_time': 0.5, 'max_linear': 0.1, 'max_angular': 0.5}
    base.update(p)
    return ServoArbiter(base, limits)


def _loop(arb, q0, t_end, deliver=None, push=None):
    """
    Run the PBVS loop; ``deliver(t, cmd)`` is what the plant realises of the command.

    ``push`` = (t_push, (dx, dy)): the robot is moved by (dx, dy) m at t_push, unknown to the
    arbiter.
    """
    M = SCENE.M()
    q = np.array(q0, float)
    frames = _frames(t_end)
    rows = []
    for k in range(int(round(t_end / DT))):
        t = k * DT
        if push is not None and abs(t - push[0]) < DT / 2:
            q[:2] += push[1]
        e, L = SCENE.pbvs(q)
        if k in frames:
            arb.set_task(e, L, M)
        c = arb.step(t)
        rows.append((t, e, c, q.copy()))
        cmd = c.cmd if deliver is None else deliver(t, c.cmd)
        q = step_pose(q, cmd, DT)
    return rows


def _position_ratio(rows, i, q0):
    return float(np.hypot(*rows[i][3][:2]) / np.hypot(q0[0], q0[1]))


def test_plan_closed_form_solves_the_gain_by_finite_differences():
    """The closed form g of Plan.factor obeys g_dot = -lambda g (h0 > 0, a boost)."""
    plan = Plan(tbg.TBGParams(2.0, 12.0, 0.001, 0.01, 0.4), 0.8, boost=0.3)
    t = np.linspace(2.01, 11.9, 400)   # one-sided at t0, where the plan starts
    eps = 1e-6
    fd = (plan.factor(t + eps) - plan.factor(t - eps)) / (2 * eps)
    np.testing.assert_allclose(fd, -plan.gain(t) * plan.factor(t), rtol=1e-6, atol=1e-9)
    assert plan.factor(2.0) == pytest.approx(1.0)
    assert float(plan.gain(2.0)) == pytest.approx(0.01 + 0.3)      # h_dot(t0) = 0
    # without a boost it is (31) as the TBG module computes it
    bare = Plan(tbg.TBGParams(0.0, 39.0), 1.0)
    np.testing.assert_allclose(bare.factor(t), tbg.closed_form_error(t, 1.0, bare.tbg))


def test_peak_gain_is_the_largest_demand_of_the_rest_of_the_plan():
    """peak_gain against a dense sampling of lambda(s) g(s) / g(t), within its margin."""
    for plan in (Plan(tbg.TBGParams(0.0, 20.0), 1.0),
                 Plan(tbg.TBGParams(5.0, 14.0, 0.001, 0.01, 0.7), 0.2, boost=0.25)):
        for t in (plan.tbg.t0, plan.tbg.t0 + 3.0, plan.tbg.tf - 0.5):
            s = np.linspace(t, plan.tbg.tf, 200001)
            dense = float(np.max(plan.gain(s) * plan.factor(s) / plan.factor(t)))
            assert dense <= plan.peak_gain(t) <= dense * 1.0011


def test_a_fault_free_loop_is_never_retimed_and_commands_are_unchanged():
    """Within the limits the re-timing never acts: the commands equal the paper's, bit for bit."""
    q0 = (-0.3, -0.1, 0.05)
    a = _loop(_arbiter(retime=True), q0, 36.0)
    b = _loop(_arbiter(retime=False), q0, 36.0)
    assert all(np.array_equal(x[2].cmd, y[2].cmd) for x, y in zip(a, b))
    assert not any(r[2].activated and r[2].activation.kind == 'retime' for r in a)


def test_a_walker_slower_than_the_plan_converges_by_the_retimed_tf():
    """
    A sideways cap of 5 mm/s (known to the arbiter) with 0.25 m to walk sideways in 30 s.

    The paper's TBG saturates and ends far off at tf; re-timed, the robot is within 2 % of its
    start distance by the published tf + 1 s, and the last plan's closed form (31) predicts the
    error it converges along.
    """
    q0 = (-0.2, -0.25, 0.0)
    limits = CommandLimits(0.1, 0.5, _lateral_cap(0.005))

    def capped(t, cmd):
        assert limits.max_scale(cmd) >= 1.0 - 1e-9     # the arbiter never asks more
        return cmd

    paper = _loop(_arbiter(limits, retime=False), q0, 32.0, capped)
    i_tf = int(round(30.0 / DT))
    assert _position_ratio(paper, i_tf, q0) > 0.1                  # the paper's TBG: late
    rows = _loop(_arbiter(limits), q0, 100.0, capped)
    acts = [r[2].activation for r in rows if r[2].activated and r[2].activation.kind == 'retime']
    assert acts and all(not a.tf_kept for a in acts)
    tf = rows[-1][2].tbg_tf
    assert tf > 30.0 and tf == acts[-1].tbg.tf
    i = int(round((tf + 1.0) / DT))
    assert _position_ratio(rows, i, q0) < 0.02
    # along the last plan the error is its closed form (the loop follows it: no saturation)
    last = acts[-1].plan
    for t_chk in (last.tbg.t0 + 0.3 * (tf - last.tbg.t0), last.tbg.t0 + 0.7 * (tf - last.tbg.t0)):
        k = int(round(t_chk / DT))
        measured = np.linalg.norm(rows[k][1])
        assert measured == pytest.approx(float(last.error(t_chk)), rel=0.15)


def test_a_retiming_keeps_the_command_continuous():
    """At each re-timing /cmd_vel moves no more than between two ordinary ticks of the walk."""
    q0 = (-0.2, -0.25, 0.0)
    rows = _loop(_arbiter(CommandLimits(0.1, 0.5, _lateral_cap(0.005))), q0, 40.0)
    cmds = np.array([r[2].cmd for r in rows])
    jumps = np.linalg.norm(np.diff(cmds, axis=0), axis=1)
    at = [k for k, r in enumerate(rows) if r[2].activated and r[2].activation.kind == 'retime']
    assert at
    ordinary = np.delete(jumps, [k - 1 for k in at] + list(at))
    for k in at:
        assert max(jumps[k - 1], jumps[k]) <= 1.01 * ordinary.max() + 1e-6


def test_after_tf_a_10_cm_residual_is_walked_off_with_a_short_tbg():
    """
    The robot converges by tf = 8 s, then is pushed 10 cm back at 9 s (unknown to the arbiter).

    The paper's law leaves it there (after tf lambda = lambda0); re-timed after tf, it converges
    within convergence_fraction of the first error, along the closed form of the short TBG, and
    is not re-timed again once converged.
    """
    q0 = (-0.3, 0.0, 0.0)
    p = {'tbg_duration': 8.0, 'tbg_min_duration': 4.0, 'retime_dwell': 0.5}
    paper = _loop(_arbiter(retime=False, **p), q0, 25.0, push=(9.0, (-0.1, 0.0)))
    # the paper's law after tf: e_dot = -lambda0 e, 10 cm decaying at 0.01 1/s
    assert np.hypot(*paper[-1][3][:2]) == pytest.approx(0.1 * math.exp(-0.01 * 16.0), rel=0.05)
    rows = _loop(_arbiter(**p), q0, 25.0, push=(9.0, (-0.1, 0.0)))
    acts = [(k, r[2].activation) for k, r in enumerate(rows)
            if r[2].activated and r[2].activation.kind == 'retime']
    assert len(acts) == 1
    k, act = acts[0]
    assert rows[k][0] == pytest.approx(9.5, abs=0.1)          # the push + retime_dwell
    e_k = np.linalg.norm(rows[k][1])
    assert act.tbg.tf - act.t == pytest.approx(reanchor_floor(
        {'task_filter_window': 0.0, 'task_filter_time_constant': 0.0, 'tbg_min_duration': 4.0,
         'tbg_duration': 8.0}, e_k, RESIDUAL_FRACTION * 0.025 * np.linalg.norm(rows[0][1])))
    e0 = np.linalg.norm(rows[0][1])
    assert np.linalg.norm(rows[-1][1]) < 0.025 * e0
    assert np.hypot(*rows[-1][3][:2]) < 0.01
    mid = int(round((act.t + 0.5 * (act.tbg.tf - act.t)) / DT))
    assert np.linalg.norm(rows[mid][1]) == pytest.approx(float(act.plan.error(rows[mid][0])),
                                                         rel=0.1)


def test_after_tf_an_error_settling_on_its_own_is_not_retimed():
    """
    After tf the measured e gets a lateral bias that decays on its own (the last steps' head sway).

    Six times the threshold, decaying in 1 s: the averaged error falls faster than it has left
    to fall, the robot is not re-timed and stays where it converged (its pose is the reference).
    Twenty times the threshold, decaying in 10 s: far above it, re-timed as soon as the dwell
    (retime_dwell + task_filter_window) has passed, and the robot walks on the bias.
    """
    p = {'tbg_duration': 20.0, 'tbg_min_duration': 4.0, 'retime_dwell': 0.5,
         'task_filter_window': 1.4}
    q0 = (-0.3, 0.0, 0.0)
    M = SCENE.M()

    def run(scale, tau):
        arb = _arbiter(**p)
        q = np.array(q0, float)
        frames = _frames(35.0)
        rows = []
        e0 = None
        for k in range(3500):
            t = k * DT
            e, L = SCENE.pbvs(q)
            e0 = np.linalg.norm(e) if e0 is None else e0
            if k in frames:
                bias = np.zeros(6)
                if t >= 22.0:
                    bias[0] = scale * 0.025 * e0 * math.exp(-(t - 22.0) / tau)
                arb.set_task(e + bias, L, M)
            c = arb.step(t)
            rows.append((t, c, q.copy()))
            q = step_pose(q, c.cmd, DT)
        return rows

    def retimes(rows):
        return [r[0] for r in rows if r[1].activated and r[1].activation.kind == 'retime']

    settling = run(6.0, 1.0)
    at_tf = settling[int(round(20.0 / DT))][2]
    assert np.hypot(*at_tf[:2]) < 0.025 * np.hypot(*q0[:2])       # converged by tf
    assert not retimes(settling)
    assert np.linalg.norm(settling[-1][2] - at_tf) < 1e-3     # and stood there
    far = run(20.0, 10.0)
    assert len(retimes(far)) >= 1
    assert 22.0 + 1.9 <= retimes(far)[0] < 22.0 + 1.9 + 0.3
    assert np.linalg.norm(far[-1][2] - at_tf) > 0.01


def _delayed(delay: float):
    """Return a plant ``deliver`` realising each command ``delay`` s late (a lagging walker)."""
    queue = []

    def deliver(t, cmd):
        queue.append(np.array(cmd, float))
        return queue.pop(0) if len(queue) > int(round(delay / DT)) else np.zeros(len(cmd))
    return deliver


def test_after_tf_behind_the_gait_average_a_residual_takes_one_retiming(monkeypatch):
    """
    A 10 cm sideways push after tf, with the 1.4 s average of e and a walker 0.5 s late.

    The re-timed plan leaves RESIDUAL_FRACTION of the threshold unfollowed: one re-timing, the
    robot carried past the goal by under 1 cm, within convergence_fraction by the new tf + 2 s
    and to the end. Sized to the threshold itself (RESIDUAL_FRACTION = 1), the same loop
    overshoots by 1.7 cm and is re-timed four times (checked here too).
    """
    p = {'tbg_duration': 20.0, 'tbg_min_duration': 4.0, 'retime_dwell': 0.5,
         'task_filter_window': 1.4}
    q0 = (-0.3, 0.0, 0.0)

    def run():
        return _loop(_arbiter(**p), q0, 50.0, deliver=_delayed(0.5), push=(22.0, (0.0, -0.1)))

    rows = run()
    e0 = np.linalg.norm(rows[0][1])
    acts = [r[2].activation for r in rows if r[2].activated and r[2].activation.kind == 'retime']
    assert len(acts) == 1 and acts[0].t > 22.0
    overshoot = max(r[3][1] for r in rows if r[0] > 22.0)     # pushed to y = -0.1, goal y = 0
    assert overshoot < 0.01
    after = [np.linalg.norm(r[1]) for r in rows if r[0] >= acts[0].tbg.tf + 2.0]
    assert max(after) < 0.025 * e0
    monkeypatch.setattr(supervisor, 'RESIDUAL_FRACTION', 1.0)
    sized_to_threshold = run()
    retimes = [r for r in sized_to_threshold
               if r[2].activated and r[2].activation.kind == 'retime']
    assert len(retimes) > 1
    assert max(r[3][1] for r in sized_to_threshold if r[0] > 22.0) > 1.5 * overshoot


def test_a_residual_walking_cannot_reduce_stops_the_retiming():
    """
    A roll error no walk can remove (a constant bias of e_w,x) ends the re-timing after tf.

    The re-timing finds no progress and stops with a notice; lambda returns to lambda0.
    """
    p = {'tbg_duration': 8.0, 'tbg_min_duration': 4.0, 'retime_dwell': 0.5}
    arb = _arbiter(**p)
    M = SCENE.M()
    q = np.array([-0.3, 0.0, 0.0])
    bias = np.array([0.0, 0.0, 0.0, 0.05, 0.0, 0.0])
    frames = _frames(40.0)
    rows = []
    for k in range(4000):
        e, L = SCENE.pbvs(q)
        if k in frames:
            arb.set_task(e + bias, L, M)
        c = arb.step(k * DT)
        rows.append(c)
        q = step_pose(q, c.cmd, DT)
    retimes = [c for c in rows if c.activated and c.activation.kind == 'retime']
    notices = [c for c in rows if c.notice]
    assert 1 <= len(retimes) <= 2 and len(notices) == 1
    assert 'not a residual walking reduces' in notices[0].notice
    assert rows[-1].lambda_v == pytest.approx(0.01, rel=1e-3)


def test_shortest_plan_keeps_the_boost_within_the_limits():
    """A plan re-timed at a high gain: its peak is the boost at t0, and within k_max."""
    start = Plan(tbg.TBGParams(10.0, 11.0, 0.001, 0.01, 0.8), 0.05, boost=0.3 / 1.002 - 0.01)
    plan = shortest_plan(start, 0.3, 5.0, 60.0)
    assert plan is not None and plan.tbg.tf - plan.tbg.t0 >= 5.0
    assert plan.peak_gain(10.0) <= 0.3


def test_a_stop_after_tf_on_a_converged_error_does_not_start_walking_again():
    """Re-anchored after tf within convergence_fraction: the first plan (lambda0), no new tf."""
    arb = _arbiter(tbg_duration=10.0)
    e0 = np.array([0.3, -0.1, 0.0, 0.0, 0.0, 0.05])
    arb.set_task(e0, np.eye(6), np.eye(6))
    arb.step(0.0)
    arb.lose_task('target lost')
    arb.step(12.0)
    arb.set_task(0.02 * e0, np.eye(6), np.eye(6))
    c = arb.step(12.1)
    assert c.activated and c.activation.kind == 'reanchor' and c.activation.tf_kept
    assert c.tbg_tf == 10.0 and c.lambda_v == pytest.approx(0.01)
    # above the threshold it is a short TBG of its own
    arb.lose_task('target lost')
    arb.step(13.0)
    arb.set_task(0.2 * e0, np.eye(6), np.eye(6))
    c = arb.step(13.1)
    assert c.activation.kind == 'reanchor' and c.tbg_tf > 13.1


def _obstacle_in_base(q, p_world) -> np.ndarray:
    """Return the obstacle centre (2,) in the base frame of the planar pose q (goal = world)."""
    c, s = math.cos(q[2]), math.sin(q[2])
    d = np.asarray(p_world, float) - np.asarray(q[:2], float)
    return np.array([c * d[0] + s * d[1], -s * d[0] + c * d[1]])


def test_a_detour_is_retimed_when_it_ends_and_arrives_by_the_published_tf():
    """
    A post on the straight path, gone round with the smooth two-row law, with a plan too short.

    While the obstacle task acts (h_t > 0) the robot does not follow the visual twist, so no
    re-timing happens then; once it is past, the plan is re-timed (at most twice) and the robot
    is within 2 % of its start distance by the published tf + 1 s, never inside d_s.
    """
    q0 = (-1.2, 0.02, 0.0)
    post, d_s = np.array([-0.6, 0.0]), 0.2
    arb = _arbiter(obstacle_mode='smooth', security_distance=d_s, slide_gain=1.0,
                   transition_duration=2.0, activation_margin=0.15, tbg_duration=18.0)
    M = SCENE.M()
    q = np.array(q0, float)
    frames = _frames(80.0)
    rows, closest = [], math.inf
    for k in range(int(round(80.0 / DT))):
        t = k * DT
        e, L = SCENE.pbvs(q)
        if k in frames:
            arb.set_task(e, L, M)
            p = _obstacle_in_base(q, post)
            if p[0] > -0.1:                 # seen until it is behind the robot
                arb.set_obstacle(p)
            else:
                arb.lose_obstacle()
        c = arb.step(t)
        rows.append((t, e, c, q.copy()))
        closest = min(closest, float(np.hypot(*(q[:2] - post))))
        q = step_pose(q, c.cmd, DT)
    acts = [i for i, r in enumerate(rows) if r[2].activated and r[2].activation.kind == 'retime']
    assert any(r[2].h_t > 0.5 for r in rows)                     # the detour happened
    assert acts and len(acts) <= 2
    assert all(rows[i][2].h_t == 0.0 for i in acts)     # never while the obstacle task acts
    assert closest > d_s - 0.01
    tf = rows[-1][2].tbg_tf
    assert tf > 18.0
    i = int(round((tf + 1.0) / DT))
    assert _position_ratio(rows, i, q0) < 0.02
