"""
Lockstep barrier on a real rclpy graph: advances only after every due ack, never gives up.

Every wait is for a condition (wait_until), never for wall-clock luck: a stall is awaited as a
logged stall event, a tick as its /clock.
"""

import math
import os
import subprocess
import sys

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticStatus
from humanoid_vs_ros.lockstep.barrier import ACK_TOPIC, AWAIT_PARAM, CLOCK_TOPIC, EVENTS_TOPIC
from humanoid_vs_ros.lockstep.barrier import LOCKSTEP_QOS, LockstepClock, LockstepParticipant
from humanoid_vs_ros.lockstep.barrier import SCHEDULE_PARAM, schedule_table
from humanoid_vs_ros.lockstep.barrier import unmatched_publishers, wait_until
import pytest
import rclpy
from rclpy.parameter import Parameter
import rclpy.utilities
from rosgraph_msgs.msg import Clock as ClockMsg
from std_msgs.msg import Header


def _discovered(ex, pub, n=1, timeout=10.0):
    assert wait_until(ex, lambda: pub.get_subscription_count() >= n, timeout)


def test_barrier_waits_for_every_ack_and_ignores_wrong_stamps(graph):
    make, ex = graph
    master = make('master')
    ticks = []
    clock = LockstepClock(master, 0.01, lambda t: ticks.append(t) is None,
                          participants=['p1', 'manual'], ack_timeout=30.0)
    p1_ticks = []
    LockstepParticipant(make('p1'), p1_ticks.append)
    manual = make('manual')
    ack = manual.create_publisher(Header, ACK_TOPIC, LOCKSTEP_QOS)
    _discovered(ex, clock._pub, 1)  # p1
    _discovered(ex, ack, 1)         # master
    clock.start()
    assert wait_until(ex, lambda: p1_ticks == [0.0], 5.0)
    # p1 acked, 'manual' did not: the barrier must hold at tick 0.
    wait_until(ex, lambda: False, 0.3)
    assert clock.ticks == 1 and ticks == [0.0] and p1_ticks == [0.0]
    # An ack for another time does not count.
    ack.publish(Header(stamp=Time(sec=5), frame_id='manual'))
    wait_until(ex, lambda: False, 0.2)
    assert clock.ticks == 1 and clock.late_acks == 1
    ack.publish(Header(stamp=Time(sec=0, nanosec=0), frame_id='manual'))
    assert wait_until(ex, lambda: clock.ticks == 2, 5.0)
    assert wait_until(ex, lambda: p1_ticks == [0.0, 0.01], 5.0)
    wait_until(ex, lambda: False, 0.2)
    assert clock.ticks == 2
    clock.stop()


def test_missing_participant_stalls_logs_resends_the_clock_and_never_proceeds(graph):
    make, ex = graph
    master = make('master2')
    clock = LockstepClock(master, 0.01, lambda t: True, participants=['p', 'ghost'],
                          ack_timeout=0.2, t_end=0.05)
    seen = []
    LockstepParticipant(make('p'), seen.append)
    listener = make('listener2')
    events, clocks = [], []
    listener.create_subscription(DiagnosticStatus, EVENTS_TOPIC, events.append, LOCKSTEP_QOS)
    listener.create_subscription(ClockMsg, CLOCK_TOPIC, lambda m: clocks.append(
        m.clock.sec + 1e-9 * m.clock.nanosec), LOCKSTEP_QOS)
    ghost = make('ghost').create_publisher(Header, ACK_TOPIC, LOCKSTEP_QOS)
    _discovered(ex, clock._pub, 2)
    _discovered(ex, ghost, 1)
    clock.start()
    # the ghost never acknowledges t = 0: two logged stalls, and still at t = 0
    assert wait_until(ex, lambda: len(events) >= 2 and len(clocks) >= 2, 30.0)
    assert clock.ticks == 1 and seen == [0.0] and set(clocks) == {0.0}
    assert clock.stalls >= 2 and clock.events.gave_up == 0
    waiting = {kv.key: kv.value for kv in events[0].values}
    assert "['ghost']" in waiting['waiting_for'] and float(waiting['t']) == 0.0
    assert waiting['gave_up'] == 'false'
    # the repeated /clock did not make p run t = 0 twice; once the ghost answers, it goes on
    for k in range(6):
        stamp = Time(sec=0, nanosec=10_000_000 * k)
        assert wait_until(ex, lambda: clock.time == pytest.approx(0.01 * k), 30.0)
        ghost.publish(Header(stamp=stamp, frame_id='ghost'))
    assert wait_until(ex, lambda: clock.finished, 30.0)
    assert seen == pytest.approx([0.01 * k for k in range(6)])


def test_lockstep_run_delivers_every_tick_once_in_order_with_decimation(graph):
    make, ex = graph
    master = make('master3')
    n_ticks = 31
    clock = LockstepClock(master, 0.01, lambda t: True, participants=['fast', 'slow'],
                          ack_timeout=5.0, t_end=0.3)
    fast, slow = [], []
    pf = LockstepParticipant(make('fast'), fast.append)
    ps = LockstepParticipant(make('slow'), slow.append, period=0.03)
    _discovered(ex, clock._pub, 2)
    clock.start()
    assert wait_until(ex, lambda: clock.finished, 30.0)
    assert clock.ticks == n_ticks
    assert fast == pytest.approx([0.01 * k for k in range(n_ticks)])
    assert slow == pytest.approx([0.03 * k for k in range(11)])
    assert pf.ticks == n_ticks and ps.ticks == n_ticks  # every tick acknowledged


def test_same_tick_pipeline_waits_for_upstream_ack(graph):
    make, ex = graph
    master = make('master4')
    clock = LockstepClock(master, 0.01, lambda t: True, participants=['up', 'down'],
                          ack_timeout=5.0, t_end=0.1)
    order = []
    LockstepParticipant(make('up'), lambda t: order.append(('up', t)))
    holder = []
    down = LockstepParticipant(make('down'), lambda t: order.append(('down', t)),
                               ready=lambda t: holder[0].peer_acked('up', t), ready_timeout=5.0)
    holder.append(down)
    _discovered(ex, clock._pub, 2)
    clock.start()
    assert wait_until(ex, lambda: clock.finished, 30.0)
    for k in range(11):
        assert order.index(('up', pytest.approx(0.01 * k))) < order.index(
            ('down', pytest.approx(0.01 * k)))


def test_realtime_mode_does_not_wait_for_acks(graph):
    make, ex = graph
    master = make('master5')
    clock = LockstepClock(master, 0.01, lambda t: True, participants=['ghost'],
                          mode='realtime', ack_timeout=100.0, t_end=0.05)
    clock.start()
    assert wait_until(ex, lambda: clock.finished, 10.0)
    assert clock.ticks == 6


REC_SCRIPT = r"""
from humanoid_vs_ros.lockstep.barrier import LOCKSTEP_QOS
import rclpy
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Header
import sys, time
rclpy.init()
node = rclpy.create_node('rec')
heard = []
node.create_subscription(Header, '/said', heard.append, LOCKSTEP_QOS)
node.create_subscription(Clock, '/clock', lambda m: None, LOCKSTEP_QOS)
end = time.monotonic() + float(sys.argv[1])
while time.monotonic() < end and len(heard) < 4:
    rclpy.spin_once(node, timeout_sec=0.01)
print(' '.join(str(h.stamp.nanosec) for h in heard), flush=True)
"""


def test_first_tick_waits_until_the_awaited_subscriber_is_matched(graph, domain):
    """A recorder process started after the clock gets the awaited node's tick-0 message."""
    make, ex = graph
    master = make('master6')
    talker = rclpy.create_node('talker', context=master.context,
                               parameter_overrides=[Parameter(AWAIT_PARAM, value=['rec'])])
    ex.add_node(talker)
    pub = talker.create_publisher(Header, '/said', LOCKSTEP_QOS)
    part = LockstepParticipant(talker, lambda t: pub.publish(
        Header(stamp=Time(sec=int(t), nanosec=int(round((t % 1) * 1e9))))))
    clock = LockstepClock(master, 0.01, lambda t: True, participants=['talker'],
                          ack_timeout=60.0, t_end=0.03)
    _discovered(ex, clock._pub, 1)  # same participant: no discovery to wait for
    assert unmatched_publishers(talker, ['rec']) == [f'node rec not on {CLOCK_TOPIC}']
    clock.start()  # tick 0 is out before the recorder process even exists
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain))
    rec = subprocess.Popen([sys.executable, '-c', REC_SCRIPT, '30'], env=env,
                           stdout=subprocess.PIPE, text=True)
    try:
        assert wait_until(ex, lambda: clock.finished, 40.0)
        out, _ = rec.communicate(timeout=40.0)
        # every tick, the first included, reached the late subscriber
        assert out.split() == ['0', '10000000', '20000000', '30000000']
        assert part.ticks == 4
    finally:
        rec.kill()
        talker.destroy_node()


def test_first_tick_waits_for_an_awaited_node_as_long_as_it_takes(graph):
    make, ex = graph
    master = make('master7')
    ctx = master.context
    lonely = rclpy.create_node('lonely', context=ctx,
                               parameter_overrides=[Parameter(AWAIT_PARAM, value=['late'])])
    ex.add_node(lonely)
    lonely.create_publisher(Header, '/out', 10)
    seen = []
    part = LockstepParticipant(lonely, seen.append, ready_timeout=0.2)
    clock = LockstepClock(master, 0.01, lambda t: True, participants=['lonely'],
                          ack_timeout=10.0, t_end=0.02)
    _discovered(ex, clock._pub, 1)
    assert unmatched_publishers(lonely, ['late']) == [f'node late not on {CLOCK_TOPIC}']
    clock.start()
    try:
        # it waits (and says so), it does not run the first tick without the awaited node
        assert wait_until(ex, lambda: part.events.stalls >= 2, 30.0)
        assert seen == [] and part.events.gave_up == 0
        late = make('late')
        late.create_subscription(Header, '/out', lambda m: None, 10)
        late.create_subscription(ClockMsg, CLOCK_TOPIC, lambda m: None, LOCKSTEP_QOS)
        assert wait_until(ex, lambda: clock.finished, 30.0)
        assert seen == pytest.approx([0.0, 0.01, 0.02]) and part.ticks == 3
    finally:
        lonely.destroy_node()


def _runs(values: list) -> list:
    """Return ``values`` without consecutive repeats."""
    return [v for i, v in enumerate(values) if i == 0 or v != values[i - 1]]


def _scheduled(ctx, name, table, ticks, ready=None):
    node = rclpy.create_node(name, context=ctx,
                             parameter_overrides=[Parameter(SCHEDULE_PARAM, value=table)])
    return node, LockstepParticipant(node, ticks.append, ready=ready, ready_timeout=0.2)


def test_multirate_clock_ticks_only_where_someone_is_due_and_waits_only_for_them(graph):
    """A 10 Hz and a 12 Hz participant: /clock at the union, each runs at its own instants."""
    make, ex = graph
    master = make('master8')
    table = ['@tick=0.01', 'replan=10', 'camera=12']
    schedules = schedule_table(table)
    gate = {'open': False}
    r_ticks, c_ticks = [], []
    r_node, _ = _scheduled(master.context, 'replan', table, r_ticks)
    # the 12 Hz participant cannot run its instant t = 0.17 until the gate opens
    c_node, c_part = _scheduled(master.context, 'camera', table, c_ticks,
                                ready=lambda t: gate['open'] or t < 0.165)
    for n in (r_node, c_node):
        ex.add_node(n)
    clocks = []
    make('listener8').create_subscription(ClockMsg, CLOCK_TOPIC, lambda m: clocks.append(
        round(m.clock.sec + 1e-9 * m.clock.nanosec, 9)), LOCKSTEP_QOS)
    clock = LockstepClock(master, 0.01, lambda t: True, participants=['replan', 'camera'],
                          ack_timeout=0.2, t_end=0.5, schedules=schedules)
    _discovered(ex, clock._pub, 3)
    try:
        clock.start()
        # stuck at 0.17 (the camera's instant), but 0.1 (the re-plan alone) went by
        assert wait_until(ex, lambda: c_part.events.stalls >= 1, 30.0)
        assert clock.time == pytest.approx(0.17) and r_ticks == pytest.approx([0.0, 0.1])
        gate['open'] = True
        c_part.poke()
        # the master re-sends the pending /clock while it waits: drop consecutive repeats
        assert wait_until(ex, lambda: clock.finished and len(_runs(clocks)) == clock.ticks,
                          30.0)
    finally:
        for n in (r_node, c_node):
            n.destroy_node()
    tenth = [round(0.1 * k, 9) for k in range(6)]
    twelfth = [round(math.ceil(100 * n / 12 - 1e-9) * 0.01, 9) for n in range(7)]
    assert _runs(clocks) == sorted(set(tenth) | set(twelfth))   # 0 and 0.5: one instant each
    assert [round(t, 9) for t in r_ticks] == tenth
    assert [round(t, 9) for t in c_ticks] == twelfth
