"""Crash-safe recorder, MCAP and sqlite3: the bag is readable after SIGINT and SIGKILL."""

import os
from pathlib import Path
import signal
import subprocess
import sys

from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import Twist
from humanoid_vs_ros.bags.reader import recover
from humanoid_vs_ros.bags.writer import CrashSafeBagWriter
from humanoid_vs_ros.config import dump_params_file
from humanoid_vs_ros.lockstep.barrier import wait_until
from humanoid_vs_ros.nodes.recorder import STATUS_TOPIC
from humanoid_vs_ros.ros.executors import make_executor
import pytest
import rclpy
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.serialization import serialize_message
import rclpy.utilities
from rosbags.highlevel import AnyReader
from rosbags.rosbag2 import Reader
from rosbags.typesys import get_typestore, Stores
from std_msgs.msg import Header

ROOT = Path(__file__).resolve().parents[2]
TOPICS = ['/a:std_msgs/msg/Header', '/b:geometry_msgs/msg/Twist']
QOS = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
STORAGES = pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])


@pytest.fixture
def tester(domain):
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=domain)
    node = rclpy.create_node('bag_tester', context=ctx)
    ex = make_executor(ctx)
    ex.add_node(node)
    status = {}

    def on_status(msg):
        status.update({kv.key: int(kv.value) for kv in msg.values})

    node.create_subscription(DiagnosticStatus, STATUS_TOPIC, on_status, 10)
    yield node, ex, status
    ex.shutdown()
    node.destroy_node()
    rclpy.utilities.try_shutdown(context=ctx)


def _start_recorder(tmp_path, flush_period, storage, status_period=0.05):
    out = tmp_path / 'bag'
    pfile = tmp_path / 'recorder.yaml'
    dump_params_file(pfile, 'recorder', {'topics': TOPICS, 'out': str(out), 'storage': storage,
                                         'flush_period': flush_period,
                                         'status_period': status_period,
                                         'use_sim_time': False})
    proc = subprocess.Popen([sys.executable, '-m', 'humanoid_vs_ros.nodes.recorder', '--ros-args',
                             '--params-file', str(pfile)], cwd=ROOT, env=dict(os.environ),
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    return proc, out


def _read(out, storage=None):
    if storage is not None:
        meta = (out / 'metadata.yaml').read_text()
        assert f'storage_identifier: {storage}' in meta
    recover(out)        # what every reader of the package does first (MCAP killed mid-flush)
    typestore = get_typestore(Stores.ROS2_JAZZY)
    with AnyReader([out], default_typestore=typestore) as reader:
        rows = [(c.topic, reader.deserialize(raw, c.msgtype))
                for c, _, raw in reader.messages()]
    with Reader(out) as reader:  # the plain rosbag2 reader agrees on the counts
        counts = {c.topic: c.msgcount for c in reader.connections}
    return rows, counts


def _publish(node, ex, start, n):
    pa = node.create_publisher(Header, '/a', QOS) if not hasattr(node, '_pa') else node._pa
    pb = node.create_publisher(Twist, '/b', QOS) if not hasattr(node, '_pb') else node._pb
    node._pa, node._pb = pa, pb
    assert wait_until(ex, lambda: pa.get_subscription_count() and pb.get_subscription_count(),
                      20.0)
    for i in range(start, start + n):
        pa.publish(Header(frame_id=str(i)))
        if i % 4 == 0:
            msg = Twist()
            msg.linear.x = float(i)
            pb.publish(msg)


def _check_prefix(rows, counts, n_min, n_max):
    a = [int(m.frame_id) for t, m in rows if t == '/a']
    b = [m.linear.x for t, m in rows if t == '/b']
    assert n_min <= len(a) <= n_max
    assert a == list(range(len(a)))                  # complete prefix, in order
    assert b == [float(i) for i in range(0, len(a), 4)][:len(b)]
    assert counts['/a'] == len(a) and counts['/b'] == len(b)
    return len(a)


@STORAGES
def test_bag_readable_after_sigint_with_unflushed_messages(tester, tmp_path, storage):
    node, ex, status = tester
    proc, out = _start_recorder(tmp_path, flush_period=60.0, storage=storage)
    try:
        _publish(node, ex, 0, 40)
        assert wait_until(ex, lambda: status.get('received') == 50, 20.0)
        assert status['flushed'] < 50            # only the open-time flush happened
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=20) == 0
    finally:
        proc.kill()
    rows, counts = _read(out, storage)
    assert _check_prefix(rows, counts, 40, 40) == 40


@STORAGES
def test_bag_readable_after_sigkill_with_all_flushed_messages(tester, tmp_path, storage):
    node, ex, status = tester
    proc, out = _start_recorder(tmp_path, flush_period=0.1, storage=storage)
    try:
        _publish(node, ex, 0, 40)
        assert wait_until(ex, lambda: status.get('flushed') == 50, 20.0)
        _publish(node, ex, 40, 40)               # more, killed during/after their arrival
        assert wait_until(ex, lambda: status.get('received', 0) >= 60, 20.0)
        proc.send_signal(signal.SIGKILL)
        assert proc.wait(timeout=20) == -signal.SIGKILL
    finally:
        proc.kill()
    rows, counts = _read(out, storage)
    _check_prefix(rows, counts, 40, 80)


@STORAGES
def test_writer_in_process_flush_makes_a_readable_snapshot(tmp_path, storage):
    out = tmp_path / 'w'
    w = CrashSafeBagWriter(out, [('/a', 'std_msgs/msg/Header')], storage)
    for i in range(5):
        w.write('/a', 1000 + i, serialize_message(Header(frame_id=str(i))))
    w.flush()
    w.write('/a', 2000, serialize_message(Header(frame_id='unflushed')))
    rows, counts = _read(out, storage)            # reader opens while the writer is open
    assert [m.frame_id for _, m in rows] == [str(i) for i in range(5)]
    w.close()
    rows, counts = _read(out, storage)
    assert [m.frame_id for _, m in rows][-1] == 'unflushed' and counts['/a'] == 6


@STORAGES
def test_round_trip_of_every_recorded_type_through_rosbags(tmp_path, storage):
    """rclpy-serialized messages of several types come back equal through rosbags."""
    from geometry_msgs.msg import PointStamped
    from sensor_msgs.msg import Image
    from std_msgs.msg import Float64MultiArray
    from visualization_msgs.msg import Marker, MarkerArray
    marker = Marker(ns='robot', id=3, type=Marker.CUBE, action=Marker.ADD)
    marker.pose.position.x, marker.scale.x, marker.color.a = 1.5, 0.2, 1.0
    sent = [('/img', Image(height=2, width=3, encoding='mono8', step=3, data=bytes(range(6)))),
            ('/arr', Float64MultiArray(data=[1.0, -2.5, 3e-9])),
            ('/pt', PointStamped(header=Header(frame_id='world'))),
            ('/scene', MarkerArray(markers=[marker]))]
    types = {'/img': 'sensor_msgs/msg/Image', '/arr': 'std_msgs/msg/Float64MultiArray',
             '/pt': 'geometry_msgs/msg/PointStamped',
             '/scene': 'visualization_msgs/msg/MarkerArray'}
    w = CrashSafeBagWriter(tmp_path / 'rt', list(types.items()), storage)
    for i, (topic, msg) in enumerate(sent):
        w.write(topic, 10 + i, serialize_message(msg))
    w.close()
    rows, counts = _read(tmp_path / 'rt', storage)
    got = dict(rows)
    assert bytes(got['/img'].data) == bytes(range(6)) and got['/img'].encoding == 'mono8'
    assert list(got['/arr'].data) == [1.0, -2.5, 3e-9]
    assert got['/pt'].header.frame_id == 'world'
    m = got['/scene'].markers[0]
    assert (m.ns, m.id, m.type, m.pose.position.x, m.scale.x) == ('robot', 3, 1, 1.5, 0.2)
    assert counts == dict.fromkeys(types, 1)
    from humanoid_vs_ros.bags.reader import load_bag, messages
    assert load_bag(tmp_path / 'rt').get('/pt').data.shape == (1, 3)   # the package's reader
    assert [m.topic for m in messages(tmp_path / 'rt', ['/pt', '/absent'])] == ['/pt']
    assert list(messages(tmp_path / 'rt', ['/absent'])) == []     # not every topic instead
