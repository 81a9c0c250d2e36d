"""numpy <-> message conversions: round trips, and clear errors on malformed input."""

import math

from geometry_msgs.msg import Twist
from humanoid_vs_ros.errors import InvalidInputError
from humanoid_vs_ros.ros import conversions as msgs
from humanoid_vs_ros.ros import interfaces
import numpy as np
import pytest
from rclpy.serialization import deserialize_message, serialize_message
from rosbags.typesys import get_typestore, Stores
from scipy.spatial.transform import Rotation
from sensor_msgs.msg import Image
from std_msgs.msg import Float64MultiArray

RNG = np.random.default_rng(7)


@pytest.mark.parametrize('encoding,shape,dtype', [
    ('rgb8', (5, 7, 3), np.uint8), ('mono8', (4, 6), np.uint8),
    ('32FC1', (3, 5), np.float32), ('16UC1', (6, 2), np.uint16)])
def test_image_round_trip_through_cdr(encoding, shape, dtype):
    a = (RNG.random(shape) * 200).astype(dtype)
    msg = msgs.numpy_to_image(a, encoding, 1.25, 'cam')
    # Through the wire format, then decoded by an independent CDR implementation (rosbags).
    raw = serialize_message(msg)
    other = get_typestore(Stores.ROS2_JAZZY).deserialize_cdr(raw, 'sensor_msgs/msg/Image')
    assert (other.height, other.width, other.encoding) == (shape[0], shape[1], encoding)
    b = msgs.image_to_numpy(deserialize_message(raw, Image), encoding)
    np.testing.assert_array_equal(a, b)
    assert b.dtype == np.dtype(dtype)


def test_image_with_row_padding_and_big_endian():
    a = np.arange(12, dtype=np.uint16).reshape(3, 4)
    rows = [a[r].astype('>u2').tobytes() + b'\xff\xff' for r in range(3)]  # 2 B padding
    msg = Image(height=3, width=4, encoding='16UC1', is_bigendian=1, step=10,
                data=b''.join(rows))
    np.testing.assert_array_equal(msgs.image_to_numpy(msg), a)


def test_bad_images_are_rejected_with_reason():
    good = msgs.numpy_to_image(np.zeros((4, 4, 3), np.uint8), 'rgb8', 0.0, 'c')
    bad_enc = msgs.numpy_to_image(np.zeros((4, 4), np.uint8), 'mono8', 0.0, 'c')
    with pytest.raises(InvalidInputError, match="encoding is 'mono8', expected 'rgb8'"):
        msgs.image_to_numpy(bad_enc, 'rgb8')
    short = Image(height=4, width=4, encoding='rgb8', step=12, data=bytes(good.data)[:-1])
    with pytest.raises(InvalidInputError, match='expected height\\*step'):
        msgs.image_to_numpy(short)
    narrow = Image(height=4, width=4, encoding='rgb8', step=8, data=bytes(32))
    with pytest.raises(InvalidInputError, match='step 8 B is smaller'):
        msgs.image_to_numpy(narrow)
    weird = Image(height=1, width=1, encoding='yuv422', step=2, data=bytes(2))
    with pytest.raises(InvalidInputError, match='unsupported image encoding'):
        msgs.image_to_numpy(weird)
    with pytest.raises(InvalidInputError, match='does not fit'):
        msgs.numpy_to_image(np.zeros((4, 4), np.float64), '32FC1', 0.0, 'c')


def test_camera_info_k_round_trip_and_checks():
    K = np.array([[500.0, 0.0, 320.0], [0.0, 510.0, 240.0], [0.0, 0.0, 1.0]])
    info = msgs.camera_info_from_k(K, 640, 480, 2.0, 'cam')
    np.testing.assert_array_equal(msgs.camera_info_k(info), K)
    assert (info.width, info.height) == (640, 480)
    info.k[0] = -1.0
    with pytest.raises(InvalidInputError, match='fx, fy > 0'):
        msgs.camera_info_k(info)
    info.k[0] = math.nan
    with pytest.raises(InvalidInputError, match='NaN'):
        msgs.camera_info_k(info)


def test_twist_round_trip_and_nan_rejected():
    nu = RNG.normal(size=6)
    np.testing.assert_array_equal(msgs.twist_to_numpy(msgs.numpy_to_twist(nu)), nu)
    st = msgs.numpy_to_twist_stamped(nu, 3.5, 'base_link')
    got, t, frame = msgs.twist_stamped_to_numpy(st)
    np.testing.assert_array_equal(got, nu)
    assert (t, frame) == (3.5, 'base_link')
    bad = Twist()
    bad.angular.z = math.nan
    with pytest.raises(InvalidInputError, match='NaN'):
        msgs.twist_to_numpy(bad)
    with pytest.raises(InvalidInputError, match='NaN'):
        msgs.numpy_to_twist([0, 0, math.inf, 0, 0, 0])
    with pytest.raises(InvalidInputError, match='shape'):
        msgs.numpy_to_twist([0, 0, 0])


def test_float64_arrays_layout_label_and_emptiness():
    M = RNG.normal(size=(3, 3))
    msg = msgs.homography_to_msg(M)
    assert msg.layout.dim[0].label == interfaces.HOMOGRAPHY_LABEL
    assert msg.layout.dim[0].stride == 9 and msg.layout.dim[1].stride == 3
    # Row-major: element (r, c) at r*stride1 + c (ROS MultiArrayLayout definition).
    r, c = 2, 1
    assert msg.data[r * msg.layout.dim[1].stride + c] == M[r, c]
    np.testing.assert_array_equal(msgs.msg_to_homography(msg), M)
    assert msgs.msg_to_homography(msgs.homography_to_msg(None)) is None
    wrong_label = msgs.numpy_to_float64_array(M, 'other')
    with pytest.raises(InvalidInputError, match="label is 'other'"):
        msgs.msg_to_homography(wrong_label)
    size = msgs.homography_to_msg(M)
    size.data = list(size.data)[:8]
    with pytest.raises(InvalidInputError, match='8 values, expected 9'):
        msgs.msg_to_homography(size)
    nan = msgs.homography_to_msg(M)
    nan.data[4] = math.nan
    with pytest.raises(InvalidInputError, match='NaN'):
        msgs.msg_to_homography(nan)
    with pytest.raises(InvalidInputError, match='singular'):
        msgs.msg_to_homography(msgs.homography_to_msg(np.zeros((3, 3))))
    with pytest.raises(InvalidInputError, match='expected'):
        msgs.float64_array_to_numpy(Float64MultiArray(), 'e', (6,))


def test_pose_odometry_path_point_round_trips():
    R = Rotation.from_rotvec(RNG.normal(size=3)).as_matrix()
    p = RNG.normal(size=3)
    R2, p2, t, frame = msgs.pose_stamped_to_numpy(msgs.numpy_to_pose_stamped(R, p, 1.0, 'world'))
    np.testing.assert_allclose(R2, R, atol=1e-12)
    np.testing.assert_allclose(p2, p)
    nu = RNG.normal(size=6)
    R3, p3, nu3, _ = msgs.odometry_to_numpy(msgs.numpy_to_odometry(R, p, nu, 2.0))
    np.testing.assert_allclose(R3, R, atol=1e-12)
    np.testing.assert_allclose(nu3, nu)
    poses = np.array([[0.1, 0.2, 0.3], [1.0, -1.0, -2.5], [0.0, 0.0, 3.0]])
    np.testing.assert_allclose(msgs.path_to_numpy(msgs.numpy_to_path(poses, 0.0, 'world')), poses,
                               atol=1e-12)
    q, _, _ = msgs.point_stamped_to_numpy(msgs.numpy_to_point_stamped([1.0, 2.0], 0.0, 'base'))
    np.testing.assert_array_equal(q, [1.0, 2.0, 0.0])
    with pytest.raises(InvalidInputError, match='not a rotation'):
        msgs.numpy_to_pose_stamped(2 * R, p, 0.0, 'w')
    with pytest.raises(InvalidInputError, match='NaN'):
        msgs.numpy_to_point_stamped([math.nan, 0.0], 0.0, 'base')


def test_time_conversion_is_exact_in_nanoseconds():
    stamp = msgs.time_from_sec(12.345678901)
    assert (stamp.sec, stamp.nanosec) == (12, 345678901)
    assert msgs.time_to_ns(stamp) == 12_345_678_901
    with pytest.raises(InvalidInputError):
        msgs.time_from_sec(-1.0)
