"""Lockstep barrier on a real rclpy graph: advances only after every ack, never hangs."""

import os
import subprocess
import sys
import time

from builtin_interfaces.msg import Time
from humanoid_vs_ros.ros.lockstep import ACK_TOPIC, AWAIT_PARAM, CLOCK_TOPIC, LOCKSTEP_QOS
from humanoid_vs_ros.ros.lockstep import LockstepClock, LockstepParticipant
from humanoid_vs_ros.ros.lockstep import unmatched_publishers, wait_until
import pytest
import rclpy
from rclpy.parameter import Parameter
import rclpy.utilities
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
    assert clock.ticks == 2 and clock.timeouts == 0
    clock.stop()


def test_missing_participant_times_out_logs_and_proceeds(graph):
    make, ex = graph
    master = make('master2')
    clock = LockstepClock(master, 0.01, lambda t: True, participants=['p', 'ghost'],
                          ack_timeout=0.3, t_end=0.05)
    seen = []
    LockstepParticipant(make('p'), seen.append)
    _discovered(ex, clock._pub, 1)
    clock.start()
    assert wait_until(ex, lambda: clock.finished, 10.0)
    assert clock.ticks == 6                       # t = 0, 0.01, ..., 0.05
    assert clock.timeouts == 6
    assert all(missing == ('ghost',) for _, missing in clock.missing_log)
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
    assert clock.timeouts == 0 and clock.ticks == n_ticks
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
    assert down.ready_timeouts == 0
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
    assert clock.ticks == 6 and clock.timeouts == 0


REC_SCRIPT = r"""
import sys, time
import rclpy
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Header
from humanoid_vs_ros.ros.lockstep import LOCKSTEP_QOS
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
        Header(stamp=Time(sec=int(t), nanosec=int(round((t % 1) * 1e9))))), await_timeout=30.0)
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
        assert part.ticks == 4 and clock.timeouts == 0
    finally:
        rec.kill()
        talker.destroy_node()


def test_first_tick_goes_on_without_an_awaited_node_that_never_comes(graph):
    make, ex = graph
    master = make('master7')
    ctx = master.context
    lonely = rclpy.create_node('lonely', context=ctx,
                               parameter_overrides=[Parameter(AWAIT_PARAM, value=['ghost'])])
    ex.add_node(lonely)
    lonely.create_publisher(Header, '/out', 10)
    seen = []
    part = LockstepParticipant(lonely, seen.append, await_timeout=0.3)
    clock = LockstepClock(master, 0.01, lambda t: True, participants=['lonely'],
                          ack_timeout=10.0, t_end=0.02)
    _discovered(ex, clock._pub, 1)
    assert unmatched_publishers(lonely, ['ghost']) == [f'node ghost not on {CLOCK_TOPIC}']
    t0 = time.monotonic()
    clock.start()
    try:
        assert wait_until(ex, lambda: clock.finished, 10.0)
        assert time.monotonic() - t0 >= 0.3           # it did wait for the ghost ...
        assert seen == pytest.approx([0.0, 0.01, 0.02])  # ... and then ran every tick
        assert part.ticks == 3 and clock.timeouts == 0
    finally:
        lonely.destroy_node()
