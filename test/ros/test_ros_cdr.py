"""
The raw CDR encoders of ``ros.conversions`` against rclpy's and rosbags' own decoders.

Each ``*_cdr`` function must give the bytes that rclpy's C type support deserializes to the
message its twin builds field by field (rclpy message equality compares every field), and that
rosbags (a second, pure-Python CDR implementation) decodes using every byte and encodes back to
the very same bytes (so the padding is zero); random inputs, including empty sequences and odd
string lengths that shift the alignment.
"""

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticStatus, KeyValue
from geometry_msgs.msg import Pose, PoseArray
from humanoid_vs_ros.core.prediction import IbvsGeometry
from humanoid_vs_ros.errors import InvalidInputError
from humanoid_vs_ros.ros import conversions as msgs
import numpy as np
import pytest
from rclpy.serialization import deserialize_message
from rosbags.typesys import get_typestore, Stores
from rosgraph_msgs.msg import Clock
from scipy.spatial.transform import Rotation
from sensor_msgs.msg import JointState
from std_msgs.msg import Header

TS = get_typestore(Stores.ROS2_JAZZY)


def _same(raw: bytes, want, typename: str) -> None:
    """Check that rclpy decodes raw to ``want`` and rosbags decodes and re-encodes it exactly."""
    assert isinstance(raw, bytes) and raw[:4] == b'\x00\x01\x00\x00'
    got = deserialize_message(raw, type(want))
    assert got == want
    # rosbags, an independent CDR implementation: it uses every byte, and its own encoder
    # (zero padding) gives the same bytes back
    assert bytes(TS.serialize_cdr(TS.deserialize_cdr(raw, typename), typename)) == raw


def _frame(rng) -> str:
    return 'f' * int(rng.integers(0, 9))


def _times(rng, n) -> list[int]:
    return list(np.cumsum(rng.integers(1, 10 ** 9, n)) + int(rng.integers(0, 10 ** 12)))


@pytest.mark.parametrize('seed', range(12))
def test_random_messages_decode_to_their_twins(seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(0, 5))
    t = float(rng.uniform(0, 1e4))
    frame = _frame(rng)
    _same(msgs.header_cdr(t, frame), msgs.header(t, frame), 'std_msgs/msg/Header')
    t_ns = int(rng.integers(0, 10 ** 13))
    _same(msgs.header_ns_cdr(t_ns, frame), Header(stamp=Time(
        sec=t_ns // 10 ** 9, nanosec=t_ns % 10 ** 9), frame_id=frame), 'std_msgs/msg/Header')
    _same(msgs.clock_ns_cdr(t_ns), Clock(clock=Time(sec=t_ns // 10 ** 9, nanosec=t_ns % 10 ** 9)),
          'rosgraph_msgs/msg/Clock')
    p = rng.normal(size=int(rng.choice([2, 3])))
    _same(msgs.point_stamped_cdr(p, t, frame), msgs.numpy_to_point_stamped(p, t, frame),
          'geometry_msgs/msg/PointStamped')
    label = 'x' * int(rng.integers(1, 7))
    for a in (rng.normal(size=n), rng.normal(size=(n, 3)), None):
        shape = None if a is not None else (int(rng.integers(1, 9)),)
        _same(msgs.float64_array_cdr(a, label, shape),
              msgs.numpy_to_float64_array(a, label, shape), 'std_msgs/msg/Float64MultiArray')
    times = _times(rng, n)
    values = rng.normal(size=(max(n, 1), 8))          # a batch has a sample at least
    t8 = _times(rng, len(values))
    _same(msgs.samples_array_cdr(t8, values, label), msgs.samples_array(t8, values, label),
          'std_msgs/msg/Float64MultiArray')
    G = np.eye(3) + 0.1 * rng.normal(size=(3, 3))
    _same(msgs.homography_cdr(G), msgs.homography_to_msg(G), 'std_msgs/msg/Float64MultiArray')
    e, L, M = rng.normal(size=6), rng.normal(size=(6, 6)), rng.normal(size=(6, 6))
    _same(msgs.task_cdr(e, L, M), msgs.task_to_msg(e, L, M), 'std_msgs/msg/Float64MultiArray')
    _same(msgs.task_cdr(None), msgs.task_to_msg(None), 'std_msgs/msg/Float64MultiArray')
    U, _, Vt = np.linalg.svd(rng.normal(size=(3, 3)))
    H = U @ np.diag([1.3, 1.0, 0.8]) @ Vt * np.sign(np.linalg.det(U @ Vt))
    geom = IbvsGeometry(H, np.array([0.1, 0.0, 0.7]), np.array([0.0, 0.0, 1.0]),
                        rng.uniform(0.0, 1.0, size=6))
    _same(msgs.task_cdr(e, L, M, geom), msgs.task_to_msg(e, L, M, geom),
          'std_msgs/msg/Float64MultiArray')
    pt, pc = rng.normal(size=(n, 2)), rng.normal(size=(n, 2))
    _same(msgs.correspondences_cdr(pt, pc), msgs.correspondences_to_msg(pt, pc),
          'std_msgs/msg/Float64MultiArray')
    names = [_frame(rng) + str(j) for j in range(int(rng.integers(0, 4)))]
    q, dq, tau = (rng.normal(size=(n, len(names))) for _ in range(3))
    for extra in ((None, None), (dq, tau)):
        _same(msgs.joint_trajectory_cdr(names, times, q, *extra, frame_id=frame),
              msgs.joint_trajectory(names, times, q, *extra, frame_id=frame),
              'trajectory_msgs/msg/JointTrajectory')
    qj, dqj, tj = (rng.normal(size=len(names)) for _ in range(3))
    want = JointState(header=msgs.header(t, frame), name=names, position=qj.tolist(),
                      velocity=dqj.tolist(), effort=tj.tolist())
    _same(msgs.joint_state_cdr(t, frame, names, qj, dqj, tj), want, 'sensor_msgs/msg/JointState')
    pts = rng.normal(size=(n, 3))
    _same(msgs.points_to_path_cdr(times, pts, frame), msgs.points_to_path(times, pts, frame),
          'nav_msgs/msg/Path')
    xy_yaw = rng.normal(size=(n, 3))
    _same(msgs.planar_path_cdr(xy_yaw, t, frame), msgs.numpy_to_path(xy_yaw, t, frame),
          'nav_msgs/msg/Path')
    R = Rotation.random(n, random_state=seed).as_matrix().reshape(n, 3, 3)
    pos, nu = rng.normal(size=(n, 3)), rng.normal(size=(n, 6))
    _same(msgs.odometry_batch_cdr(times, R, pos, nu, frame, 'c' + frame),
          msgs.odometry_batch(times, R, pos, nu, frame, 'c' + frame),
          'trajectory_msgs/msg/MultiDOFJointTrajectory')
    R1 = Rotation.random(random_state=seed).as_matrix()
    _same(msgs.odometry_cdr(R1, pos[0] if n else [1, 2, 3], nu[0] if n else np.ones(6), t,
                            frame, 'c' + frame),
          msgs.numpy_to_odometry(R1, pos[0] if n else [1, 2, 3], nu[0] if n else np.ones(6),
                                 t, frame, 'c' + frame), 'nav_msgs/msg/Odometry')
    _same(msgs.pose_stamped_cdr(R1, [1, 2, 3], t, frame),
          msgs.numpy_to_pose_stamped(R1, [1, 2, 3], t, frame), 'geometry_msgs/msg/PoseStamped')
    want = PoseArray(header=msgs.header(t, frame))
    for x, y, z in pts.tolist():
        pose = Pose()
        pose.position.x, pose.position.y, pose.position.z = x, y, z
        want.poses.append(pose)
    _same(msgs.positions_cdr(pts, t, frame), want, 'geometry_msgs/msg/PoseArray')
    kv = [(_frame(rng) + 'k', 'v' * int(rng.integers(0, 6))) for _ in range(n)]
    level = bytes([int(rng.integers(0, 3))])
    want = DiagnosticStatus(level=level, name=frame, message=label, hardware_id='h' * n,
                            values=[KeyValue(key=k, value=v) for k, v in kv])
    _same(msgs.diagnostic_status_cdr(level, frame, label, kv, 'h' * n), want,
          'diagnostic_msgs/msg/DiagnosticStatus')
    K = np.array([[500.0 + seed, 0.0, 320.5], [0.0, 501.0, 240.25], [0.0, 0.0, 1.0]])
    _same(msgs.camera_info_cdr(K, 64, 48, t, frame),
          msgs.camera_info_from_k(K, 64, 48, t, frame), 'sensor_msgs/msg/CameraInfo')
    for enc, img in (('rgb8', rng.integers(0, 256, (5, 7, 3), dtype=np.uint8)),
                     ('mono8', rng.integers(0, 256, (6, 3), dtype=np.uint8)),
                     ('32FC1', rng.normal(size=(4, 5)).astype(np.float32))):
        _same(msgs.image_cdr(img, enc, t, frame), msgs.numpy_to_image(img, enc, t, frame),
              'sensor_msgs/msg/Image')


def test_padding_is_zero_and_bad_input_is_refused_like_the_twins():
    # the level byte and a 1-char name leave padding before every later field
    raw = msgs.diagnostic_status_cdr(b'\x01', 'a', 'bc', [('d', 'e')])
    assert raw.hex() == ('00010000' '01' '000000' '02000000' '6100' '0000' '03000000' '626300'
                         '00' '01000000' '00000000' '01000000' '02000000' '6400' '0000'
                         '02000000' '6500')
    raw = msgs.float64_array_cdr(np.array([1.0]), 'e')
    assert raw[-12:-8] == bytes(4)                   # alignment of the doubles to 8
    for bad in (lambda: msgs.point_stamped_cdr([np.nan, 0.0], 1.0, 'w'),
                lambda: msgs.float64_array_cdr(np.array([np.inf]), 'e'),
                lambda: msgs.header_cdr(-1.0, 'w'),
                lambda: msgs.joint_trajectory_cdr(['a'], [2, 1], np.zeros((2, 1))),
                lambda: msgs.odometry_cdr(2 * np.eye(3), [0, 0, 0], np.zeros(6), 1.0),
                lambda: msgs.image_cdr(np.zeros((2, 2), np.uint8), 'rgb8', 0.0, 'c')):
        with pytest.raises(InvalidInputError):
            bad()


def test_header_and_clock_are_read_back_from_rclpys_bytes():
    from rclpy.serialization import serialize_message
    rng = np.random.default_rng(7)
    for _ in range(50):
        t_ns = int(rng.integers(0, 10 ** 13))
        stamp = Time(sec=t_ns // 10 ** 9, nanosec=t_ns % 10 ** 9)
        frame = ''.join(rng.choice(list('abé_/9'), int(rng.integers(0, 12))))
        raw = serialize_message(Header(stamp=stamp, frame_id=frame))
        assert msgs.header_from_cdr(raw) == (t_ns, frame)
        assert msgs.clock_ns_from_cdr(serialize_message(Clock(clock=stamp))) == t_ns
    good = msgs.header_ns_cdr(5, 'tracker')
    for bad in (b'', good[:10], good[:14], good[:-1], b'\x01' + good[1:],
                good[:12] + b'\xff\x00\x00\x00' + good[16:]):
        with pytest.raises(InvalidInputError):
            msgs.header_from_cdr(bad)
    with pytest.raises(InvalidInputError):
        msgs.clock_ns_from_cdr(b'\x00\x01\x00\x00\x01')
