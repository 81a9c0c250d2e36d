"""
Lockstep clock's ``after_tick`` hook and the Fast DDS profile, on a real rclpy graph.

``after_tick(t_k)`` must run after ``/clock = t_k`` is out and before tick ``k+1`` (so the state
it publishes is still that of ``t_k``), and what it publishes must reach a subscriber with the
stamps of its tick. The Fast DDS profile (large shared-memory segment) must deliver a camera
image of 0.9 MB intact between two participants.
"""

import os
import xml.etree.ElementTree as ET

from builtin_interfaces.msg import Time
from humanoid_vs_ros.lockstep.barrier import CLOCK_TOPIC, LOCKSTEP_QOS
from humanoid_vs_ros.lockstep.barrier import LockstepClock, LockstepParticipant, wait_until
from humanoid_vs_ros.ros import fastdds
from humanoid_vs_ros.ros.executors import make_executor
import numpy as np
import rclpy
import rclpy.utilities
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import Image
from std_msgs.msg import Header


def test_after_tick_runs_after_the_clock_and_before_the_next_tick(graph):
    make, ex = graph
    master = make('lf_master')
    events = []
    side = master.create_publisher(Header, '/lf_side', 10)

    def after(t):
        events.append(('after', t, clock_pub_count()))
        ns = int(round(t * 1e9))
        side.publish(Header(stamp=Time(sec=ns // 10**9, nanosec=ns % 10**9), frame_id='side'))

    clock = LockstepClock(master, 0.01, lambda t: events.append(('tick', t)) is None,
                          participants=['lf_p'], ack_timeout=30.0, t_end=0.05,
                          after_tick=after)
    seen_clock = []
    listener = make('lf_listener')
    listener.create_subscription(ClockMsg, CLOCK_TOPIC, lambda m: seen_clock.append(
        m.clock.sec + 1e-9 * m.clock.nanosec), LOCKSTEP_QOS)
    side_stamps = []
    listener.create_subscription(Header, '/lf_side', lambda m: side_stamps.append(
        m.stamp.sec + 1e-9 * m.stamp.nanosec), 10)
    p_ticks = []
    LockstepParticipant(make('lf_p'), p_ticks.append)

    def clock_pub_count():
        return clock.ticks

    assert wait_until(ex, lambda: clock._pub.get_subscription_count() >= 2, 10.0)
    assert wait_until(ex, lambda: side.get_subscription_count() >= 1, 10.0)
    clock.start()
    assert wait_until(ex, lambda: clock.finished, 10.0)
    assert wait_until(ex, lambda: len(side_stamps) == 6 and len(seen_clock) == 6, 5.0)
    expected = [round(0.01 * k, 9) for k in range(6)]
    # strictly alternating: tick(t_k), after(t_k), tick(t_k+1), ...
    assert [e[0] for e in events] == ['tick', 'after'] * 6
    assert [round(e[1], 9) for e in events] == [x for x in expected for _ in range(2)]
    # when after_tick(t_k) runs, /clock t_k has been published (ticks counts publications)
    assert [e[2] for e in events if e[0] == 'after'] == list(range(1, 7))
    assert [round(t, 9) for t in side_stamps] == expected
    assert [round(t, 9) for t in seen_clock] == expected
    assert [round(t, 9) for t in p_ticks] == expected


def test_after_tick_exception_is_logged_and_the_clock_goes_on(graph):
    make, ex = graph
    master = make('lf_master2')

    def bad(t):
        raise ValueError('boom')

    clock = LockstepClock(master, 0.01, lambda t: True, participants=['lf_p2'],
                          ack_timeout=30.0, t_end=0.03, after_tick=bad)
    p_ticks = []
    LockstepParticipant(make('lf_p2'), p_ticks.append)
    assert wait_until(ex, lambda: clock._pub.get_subscription_count() >= 1, 10.0)
    clock.start()
    assert wait_until(ex, lambda: clock.finished, 10.0)
    assert len(p_ticks) == 4


def test_profile_xml_is_valid_and_names_the_settings():
    for writer in (False, True):
        root = ET.fromstring(fastdds.profile_xml(writer))
        ns = {'d': 'http://www.eprosima.com'}
        seg = root.find('.//d:transport_descriptor/d:segment_size', ns)
        size = root.find('.//d:transport_descriptor/d:maxMessageSize', ns)
        assert int(seg.text) >= int(size.text) >= 640 * 480 * 3 + 1024
        delay = root.find('.//d:data_reader/d:times/d:heartbeatResponseDelay/d:nanosec', ns)
        assert int(delay.text) == 0
        hb = root.find('.//d:data_writer/d:times/d:heartbeatPeriod/d:nanosec', ns)
        assert (hb is not None) == writer


def test_use_profile_keeps_a_user_file_and_upgrades_to_the_writer_profile(monkeypatch, tmp_path):
    for v in ('FASTRTPS_DEFAULT_PROFILES_FILE', 'FASTDDS_DEFAULT_PROFILES_FILE'):
        monkeypatch.delenv(v, raising=False)
    monkeypatch.setattr(fastdds.tempfile, 'gettempdir', lambda: str(tmp_path))
    plain = fastdds.use_profile()
    assert open(plain).read() == fastdds.profile_xml(False)
    assert os.environ['FASTDDS_DEFAULT_PROFILES_FILE'] == plain
    w = fastdds.use_profile(writer_heartbeat=True)
    assert w != plain and open(w).read() == fastdds.profile_xml(True)
    # once the writer profile is chosen (the bridge module), a later plain call keeps it
    assert fastdds.use_profile() == w
    user = tmp_path / 'mine.xml'
    user.write_text('<dds/>')
    monkeypatch.setenv('FASTRTPS_DEFAULT_PROFILES_FILE', str(user))
    monkeypatch.setenv('FASTDDS_DEFAULT_PROFILES_FILE', str(user))
    assert fastdds.use_profile(writer_heartbeat=True) is None
    assert os.environ['FASTDDS_DEFAULT_PROFILES_FILE'] == str(user)


def test_a_camera_image_crosses_two_participants_intact(domain):
    # The profile is in the environment (this module imports the runner); two contexts are
    # two DDS participants, so the image goes through the shared-memory transport.
    ctxs = [rclpy.Context(), rclpy.Context()]
    for c in ctxs:
        rclpy.init(context=c, domain_id=domain)
    ex = [make_executor(c) for c in ctxs]
    a = rclpy.create_node('lf_img_pub', context=ctxs[0])
    b = rclpy.create_node('lf_img_sub', context=ctxs[1])
    ex[0].add_node(a)
    ex[1].add_node(b)
    try:
        got = []
        b.create_subscription(Image, '/lf_img', got.append, 5)
        pub = a.create_publisher(Image, '/lf_img', 5)
        assert wait_until(ex[0], lambda: pub.get_subscription_count() >= 1, 10.0)
        pixels = np.random.default_rng(3).integers(0, 256, (480, 640, 3), dtype=np.uint8)
        pub.publish(Image(height=480, width=640, encoding='rgb8', step=1920,
                          data=pixels.tobytes()))
        assert wait_until(ex[1], lambda: len(got) == 1, 10.0)
        back = np.frombuffer(bytes(got[0].data), np.uint8).reshape(480, 640, 3)
        assert np.array_equal(back, pixels)
    finally:
        for e, n, c in zip(ex, (a, b), ctxs):
            e.shutdown()
            n.destroy_node()
            rclpy.utilities.try_shutdown(context=c)


def test_bench_observer_reads_the_stamp_of_a_serialized_image():
    from humanoid_vs_ros.tools.bench.loop import cdr_header_stamp_ns
    from rclpy.serialization import serialize_message
    for sec, nanosec in ((0, 0), (3, 990_000_000), (123456, 1)):
        msg = Image(height=2, width=2, encoding='mono8', step=2, data=bytes(4))
        msg.header.stamp = Time(sec=sec, nanosec=nanosec)
        msg.header.frame_id = 'camera_front_optical'
        assert cdr_header_stamp_ns(serialize_message(msg)) == sec * 10**9 + nanosec


def test_bench_loop_set_is_validated_before_any_run(capsys):
    from humanoid_vs_ros.tools.bench.loop import main
    from humanoid_vs_ros.tools.experiment.orchestrator import EXIT_INVALID
    # an out-of-range value of a declared setting: the file's own error, and no run starts
    assert main(['--set', 'experiment.perception_latency=-1']) == EXIT_INVALID
    err = capsys.readouterr().err
    assert 'perception_latency' in err and 'unknown' not in err and 'hvs-bench loop' in err
    # a key that names nothing
    assert main(['--set', 'perception_latency=1']) == EXIT_INVALID
    assert 'unknown key' in capsys.readouterr().err
    assert main(['--set', 'tracker.no_such_parameter=1']) == EXIT_INVALID
    assert 'no_such_parameter' in capsys.readouterr().err


def test_bench_loop_account_of_one_process_is_refused_before_any_run(capsys):
    from humanoid_vs_ros.tools.bench.loop import main
    from humanoid_vs_ros.tools.experiment.orchestrator import EXIT_INVALID
    # the sweep configuration runs every node in one process, which writes no node accounts
    for argv in (['--sweep', '--account'], ['--in-process', '--account'],
                 ['--account', '--set', 'experiment.processes=single']):
        assert main(argv) == EXIT_INVALID
        assert 'experiment.processes=per_node' in capsys.readouterr().err
