"""
numpy <-> standard ROS 2 messages, with checks at the boundary.

Every ``*_to_numpy`` function validates the message (encoding, sizes, finiteness) and raises
:class:`humanoid_vs_ros.errors.InvalidInputError` with a message naming what is wrong; every
``numpy_to_*`` function refuses non-finite input, so no NaN ever leaves a node.

Matrices on ``std_msgs/Float64MultiArray`` are row-major with two layout dimensions
``[(label, rows, rows*cols), ('cols', cols, cols)]``; the first label names the quantity
(:mod:`humanoid_vs_ros.ros.interfaces`: ``G_cur_from_ref_px`` for the tracker homography,
``L_hat`` for the interaction matrix, ...) and is checked on reception. Vectors use one dimension
``[(label, n, n)]``. An array with no data and the right label means "not available" (e.g.
target lost) and is returned as ``None``. Every message codec of the package lives here.

The scene (``visualization_msgs/MarkerArray`` of
:class:`~humanoid_vs_ros.sim.scene_markers.SceneItem`) is encoded straight to CDR bytes
(:func:`scene_to_cdr`, published raw): building rclpy ``Point`` objects for a 4600-vertex poster
or a long trail costs milliseconds per message; rclpy deserializes the bytes to the items' fields
(``test/ros/test_ros_scene.py``).
"""

import math
import struct
from typing import Sequence

from builtin_interfaces.msg import Duration, Time
from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import Point, PointStamped, Pose, PoseStamped, Quaternion, Transform
from geometry_msgs.msg import Twist, TwistStamped, Vector3
from humanoid_vs_ros.core.control_laws import wpg_input
from humanoid_vs_ros.core.prediction import IbvsGeometry
from humanoid_vs_ros.core.spatial import as_matrix
from humanoid_vs_ros.errors import InvalidInputError
from humanoid_vs_ros.ros.interfaces import (CORRESPONDENCES_LABEL, HOMOGRAPHY_LABEL, TASK_LABEL,
                                            TASK_ROWS, TASK_ROWS_GEOMETRY)
from nav_msgs.msg import Odometry, Path
import numpy as np
from sensor_msgs.msg import CameraInfo, Image
from std_msgs.msg import Float64MultiArray, Header, MultiArrayDimension, MultiArrayLayout
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint
from trajectory_msgs.msg import MultiDOFJointTrajectory, MultiDOFJointTrajectoryPoint

#: Image encodings handled here: name -> (numpy dtype, channels).
ENCODINGS = {
    'rgb8': (np.uint8, 3),
    'bgr8': (np.uint8, 3),
    'mono8': (np.uint8, 1),
    '32FC1': (np.float32, 1),
    '16UC1': (np.uint16, 1),
}


def time_from_sec(t: float) -> Time:
    """Return builtin_interfaces/Time for ``t`` seconds (t >= 0, finite)."""
    if not math.isfinite(t) or t < 0.0:
        raise InvalidInputError(f'time must be finite and >= 0 s, got {t!r}')
    ns = int(round(t * 1e9))
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def time_to_sec(stamp: Time) -> float:
    """Return seconds of a builtin_interfaces/Time."""
    return stamp.sec + stamp.nanosec * 1e-9


def time_to_ns(stamp: Time) -> int:
    """Return integer nanoseconds of a builtin_interfaces/Time."""
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def header(t: float, frame_id: str) -> Header:
    """Return a Header stamped ``t`` seconds in ``frame_id``."""
    return Header(stamp=time_from_sec(t), frame_id=frame_id)


def _finite(a: np.ndarray, what: str) -> np.ndarray:
    if not np.isfinite(a).all():
        raise InvalidInputError(f'{what} contains NaN or inf: {np.asarray(a).tolist()}')
    return a


# --- images -------------------------------------------------------------------------------

def image_to_numpy(msg: Image, expected_encoding: str | None = None) -> np.ndarray:
    """
    Return the pixels of a sensor_msgs/Image as an array (H, W) or (H, W, 3).

    Checks the encoding (and ``expected_encoding`` if given), the row stride and the data size,
    and honours ``is_bigendian``. The returned array is a copy in native byte order. NaN pixels
    in 32FC1 depth images are kept (they mean "no return"); callers mask them.
    """
    enc = msg.encoding
    if expected_encoding is not None and enc != expected_encoding:
        raise InvalidInputError(f'image encoding is {enc!r}, expected {expected_encoding!r}')
    if enc not in ENCODINGS:
        raise InvalidInputError(f'unsupported image encoding {enc!r}; supported: '
                                f'{sorted(ENCODINGS)}')
    dtype, channels = ENCODINGS[enc]
    dtype = np.dtype(dtype).newbyteorder('>' if msg.is_bigendian else '<')
    h, w, step = int(msg.height), int(msg.width), int(msg.step)
    row_bytes = w * channels * dtype.itemsize
    if h <= 0 or w <= 0:
        raise InvalidInputError(f'image size must be positive, got {w}x{h}')
    if step < row_bytes:
        raise InvalidInputError(f'image step {step} B is smaller than width*pixel size '
                                f'{row_bytes} B ({w} px x {channels} ch x {dtype.itemsize} B)')
    if len(msg.data) != h * step:
        raise InvalidInputError(f'image data has {len(msg.data)} B, expected height*step = '
                                f'{h}*{step} = {h * step} B')
    buf = np.frombuffer(bytes(msg.data), dtype=np.uint8).reshape(h, step)[:, :row_bytes]
    arr = np.ascontiguousarray(buf).view(dtype).reshape((h, w, channels) if channels > 1
                                                        else (h, w))
    return arr.astype(dtype.newbyteorder('='))


def _image_array(array: np.ndarray, encoding: str) -> tuple[np.ndarray, np.dtype]:
    """Return (array, its little-endian dtype) after checking it fits ``encoding`` (or raise)."""
    if encoding not in ENCODINGS:
        raise InvalidInputError(f'unsupported image encoding {encoding!r}; supported: '
                                f'{sorted(ENCODINGS)}')
    dtype, channels = ENCODINGS[encoding]
    a = np.asarray(array)
    expected_ndim = 3 if channels > 1 else 2
    if a.ndim != expected_ndim or (channels > 1 and a.shape[2] != channels):
        raise InvalidInputError(f'array of shape {a.shape} does not fit encoding {encoding!r}')
    if a.dtype != np.dtype(dtype):
        raise InvalidInputError(f'array dtype {a.dtype} does not fit encoding {encoding!r} '
                                f'({np.dtype(dtype)})')
    return a, np.dtype(dtype).newbyteorder('<')


def numpy_to_image(array: np.ndarray, encoding: str, t: float, frame_id: str) -> Image:
    """Return a sensor_msgs/Image of ``array`` ((H, W) or (H, W, 3)) with the given encoding."""
    a, le = _image_array(array, encoding)
    a = np.ascontiguousarray(a, dtype=le)
    h, w = a.shape[:2]
    return Image(header=header(t, frame_id), height=h, width=w, encoding=encoding,
                 is_bigendian=0, step=a.strides[0], data=a.tobytes())


# --- camera info --------------------------------------------------------------------------

def camera_info_k(msg: CameraInfo) -> np.ndarray:
    """Return the intrinsic matrix K (3, 3) of a CameraInfo, checking it is a valid pinhole."""
    K = np.asarray(msg.k, dtype=float).reshape(3, 3)
    _finite(K, 'CameraInfo.k')
    if K[0, 0] <= 0 or K[1, 1] <= 0 or K[2, 2] != 1.0 or np.any(K[2, :2] != 0) or K[1, 0] != 0:
        raise InvalidInputError(f'CameraInfo.k is not an upper-triangular pinhole matrix with '
                                f'fx, fy > 0 and K[2,2] = 1: {K.tolist()}')
    return K


def camera_info_from_k(K: np.ndarray, width: int, height: int, t: float,
                       frame_id: str) -> CameraInfo:
    """Return a distortion-free CameraInfo for intrinsics K (3, 3) and image size in px."""
    K = _finite(np.asarray(K, dtype=float).reshape(3, 3), 'K')
    P = np.zeros((3, 4))
    P[:, :3] = K
    return CameraInfo(header=header(t, frame_id), width=int(width), height=int(height),
                      distortion_model='plumb_bob', d=[0.0] * 5, k=K.ravel().tolist(),
                      r=np.eye(3).ravel().tolist(), p=P.ravel().tolist())


# --- twists -------------------------------------------------------------------------------

def twist_to_numpy(msg: Twist) -> np.ndarray:
    """Return [vx, vy, vz, wx, wy, wz] (6,) of a Twist; raise on NaN/inf."""
    v = np.array([msg.linear.x, msg.linear.y, msg.linear.z,
                  msg.angular.x, msg.angular.y, msg.angular.z])
    return _finite(v, 'twist')


def numpy_to_twist(nu: Sequence[float]) -> Twist:
    """Return a Twist of a 6-vector [v; w] (m/s, rad/s); raise on NaN/inf or wrong size."""
    v = np.asarray(nu, dtype=float)
    if v.shape != (6,):
        raise InvalidInputError(f'twist must have shape (6,), got {v.shape}')
    _finite(v, 'twist')
    return Twist(linear=Vector3(x=v[0], y=v[1], z=v[2]),
                 angular=Vector3(x=v[3], y=v[4], z=v[5]))


def numpy_to_twist_stamped(nu: Sequence[float], t: float, frame_id: str) -> TwistStamped:
    """Return a TwistStamped of a 6-vector at time ``t`` s in ``frame_id``."""
    return TwistStamped(header=header(t, frame_id), twist=numpy_to_twist(nu))


def twist_stamped_to_numpy(msg: TwistStamped) -> tuple[np.ndarray, float, str]:
    """Return (nu (6,), stamp s, frame_id) of a TwistStamped; raise on NaN."""
    return twist_to_numpy(msg.twist), time_to_sec(msg.header.stamp), msg.header.frame_id


def zero_twist() -> Twist:
    """Return the all-zero Twist (stop)."""
    return Twist()


# --- arrays -------------------------------------------------------------------------------

def numpy_to_float64_array(a: np.ndarray | None, label: str,
                           shape: tuple[int, ...] | None = None) -> Float64MultiArray:
    """
    Return a Float64MultiArray of a vector (n,) or matrix (r, c) with a labelled layout.

    ``a=None`` gives the empty "not available" array; ``shape`` is then required for layout.
    """
    if a is None:
        if shape is None:
            raise InvalidInputError('shape is required for an empty array')
        dims = _dims(label, shape)
        return Float64MultiArray(layout=MultiArrayLayout(dim=dims, data_offset=0), data=[])
    arr = _finite(np.asarray(a, dtype=float), label)
    if arr.ndim not in (1, 2):
        raise InvalidInputError(f'{label}: only vectors and matrices, got shape {arr.shape}')
    return Float64MultiArray(layout=MultiArrayLayout(dim=_dims(label, arr.shape), data_offset=0),
                             data=arr.ravel().tolist())


def _dims(label: str, shape: tuple[int, ...]) -> list[MultiArrayDimension]:
    if len(shape) == 1:
        return [MultiArrayDimension(label=label, size=shape[0], stride=shape[0])]
    r, c = shape
    return [MultiArrayDimension(label=label, size=r, stride=r * c),
            MultiArrayDimension(label='cols', size=c, stride=c)]


def float64_array_to_numpy(msg: Float64MultiArray, label: str,
                           shape: tuple[int, ...]) -> np.ndarray | None:
    """
    Return the array of ``shape`` carried by ``msg``, or None for an empty array.

    Checks the layout label and sizes and rejects NaN/inf.
    """
    dims = msg.layout.dim
    if not dims or dims[0].label != label:
        got = dims[0].label if dims else None
        raise InvalidInputError(f'array layout label is {got!r}, expected {label!r}')
    if msg.layout.data_offset != 0:
        raise InvalidInputError(f'{label}: data_offset must be 0, got {msg.layout.data_offset}')
    got_shape = tuple(int(d.size) for d in dims)
    if got_shape != tuple(shape):
        raise InvalidInputError(f'{label}: layout shape {got_shape}, expected {tuple(shape)}')
    if len(msg.data) == 0:
        return None
    n = int(np.prod(shape))
    if len(msg.data) != n:
        raise InvalidInputError(f'{label}: {len(msg.data)} values, expected {n} for {shape}')
    return _finite(np.asarray(msg.data, dtype=float).reshape(shape), label)


def homography_to_msg(G: np.ndarray | None) -> Float64MultiArray:
    """Return the tracker homography message (3x3 row-major, label G_cur_from_ref_px)."""
    return numpy_to_float64_array(G, HOMOGRAPHY_LABEL, (3, 3))


def msg_to_homography(msg: Float64MultiArray) -> np.ndarray | None:
    """Return G (3, 3) from a homography message, or None when the target is lost."""
    G = float64_array_to_numpy(msg, HOMOGRAPHY_LABEL, (3, 3))
    if G is not None and abs(np.linalg.det(G)) < 1e-12:
        raise InvalidInputError(f'homography is singular: {G.tolist()}')
    return G


# --- points, poses, odometry, paths -------------------------------------------------------

def numpy_to_point_stamped(p: Sequence[float], t: float, frame_id: str) -> PointStamped:
    """Return a PointStamped of a point (2,) or (3,) in metres (z = 0 for 2-D points)."""
    a = _finite(np.asarray(p, dtype=float).ravel(), 'point')
    if a.shape not in ((2,), (3,)):
        raise InvalidInputError(f'point must have 2 or 3 values, got {a.shape}')
    z = a[2] if a.size == 3 else 0.0
    return PointStamped(header=header(t, frame_id), point=Point(x=a[0], y=a[1], z=z))


def point_stamped_to_numpy(msg: PointStamped) -> tuple[np.ndarray, float, str]:
    """Return (p (3,), stamp s, frame_id) of a PointStamped; raise on NaN."""
    p = np.array([msg.point.x, msg.point.y, msg.point.z])
    return _finite(p, 'point'), time_to_sec(msg.header.stamp), msg.header.frame_id


_I3 = np.eye(3)
#: np.allclose(R^T R, I, atol=1e-6)'s bound per element: atol + rtol |I| (rtol 1e-5)
_ORTHO_TOL = 1e-6 + 1e-5 * _I3


def is_rotation(R: np.ndarray) -> bool:
    """Return whether R (3, 3) is a rotation: R^T R = I within 1e-6 (allclose's test), det > 0."""
    return bool((np.abs(R.T @ R - _I3) <= _ORTHO_TOL).all()) and np.linalg.det(R) > 0


def _quat_from_R(R: np.ndarray) -> np.ndarray:
    """Return the unit quaternion [x, y, z, w] of a rotation matrix (3, 3)."""
    (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = np.asarray(R, dtype=float).tolist()
    w = math.sqrt(max(0.0, 1.0 + r00 + r11 + r22)) / 2.0
    x = math.copysign(math.sqrt(max(0.0, 1.0 + r00 - r11 - r22)) / 2.0, r21 - r12)
    y = math.copysign(math.sqrt(max(0.0, 1.0 - r00 + r11 - r22)) / 2.0, r02 - r20)
    z = math.copysign(math.sqrt(max(0.0, 1.0 - r00 - r11 + r22)) / 2.0, r10 - r01)
    q = np.array([x, y, z, w])
    return q / np.linalg.norm(q)


def _R_from_quat(q: Sequence[float]) -> np.ndarray:
    """Return the rotation matrix (3, 3) of a quaternion [x, y, z, w] (normalised here)."""
    x, y, z, w = np.asarray(q, dtype=float) / np.linalg.norm(q)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def _pose(R: np.ndarray, p: Sequence[float]) -> Pose:
    R = _finite(np.asarray(R, dtype=float), 'rotation')
    p = _finite(np.asarray(p, dtype=float).ravel(), 'position')
    if R.shape != (3, 3) or p.shape != (3,):
        raise InvalidInputError(f'pose needs R (3, 3) and p (3,), got {R.shape}, {p.shape}')
    if not is_rotation(R):
        raise InvalidInputError(f'R is not a rotation matrix: {R.tolist()}')
    q = _quat_from_R(R)
    return Pose(position=Point(x=p[0], y=p[1], z=p[2]),
                orientation=Quaternion(x=q[0], y=q[1], z=q[2], w=q[3]))


def _pose_to_numpy(pose: Pose) -> tuple[np.ndarray, np.ndarray]:
    p = np.array([pose.position.x, pose.position.y, pose.position.z])
    q = np.array([pose.orientation.x, pose.orientation.y, pose.orientation.z,
                  pose.orientation.w])
    _finite(p, 'position')
    _finite(q, 'orientation')
    if abs(np.linalg.norm(q) - 1.0) > 1e-3:
        raise InvalidInputError(f'orientation quaternion is not unit: {q.tolist()}')
    return _R_from_quat(q), p


def numpy_to_pose_stamped(R: np.ndarray, p: Sequence[float], t: float,
                          frame_id: str) -> PoseStamped:
    """Return a PoseStamped of rotation R (3, 3) and position p (3,) m in ``frame_id``."""
    return PoseStamped(header=header(t, frame_id), pose=_pose(R, p))


def pose_stamped_to_numpy(msg: PoseStamped) -> tuple[np.ndarray, np.ndarray, float, str]:
    """Return (R (3, 3), p (3,), stamp s, frame_id) of a PoseStamped."""
    R, p = _pose_to_numpy(msg.pose)
    return R, p, time_to_sec(msg.header.stamp), msg.header.frame_id


def numpy_to_odometry(R_world_base: np.ndarray, p_base_world: Sequence[float],
                      nu_base: Sequence[float], t: float, frame_id: str = 'world',
                      child_frame_id: str = 'base_link') -> Odometry:
    """Return an Odometry of the base pose in ``frame_id`` and its twist (6,) in the base frame."""
    odom = Odometry(header=header(t, frame_id), child_frame_id=child_frame_id)
    odom.pose.pose = _pose(R_world_base, p_base_world)
    odom.twist.twist = numpy_to_twist(nu_base)
    return odom


def odometry_to_numpy(msg: Odometry) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """Return (R (3, 3), p (3,), twist (6,), stamp s) of an Odometry."""
    R, p = _pose_to_numpy(msg.pose.pose)
    return R, p, twist_to_numpy(msg.twist.twist), time_to_sec(msg.header.stamp)


def numpy_to_path(xy_yaw: np.ndarray, t: float, frame_id: str) -> Path:
    """Return a nav_msgs/Path of planar poses (N, 3) rows [x m, y m, yaw rad] (z = 0)."""
    a = _finite(np.asarray(xy_yaw, dtype=float).reshape(-1, 3), 'path')
    path = Path(header=header(t, frame_id))
    for x, y, yaw in a:
        c, s = math.cos(yaw), math.sin(yaw)
        R = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        path.poses.append(PoseStamped(header=header(t, frame_id), pose=_pose(R, [x, y, 0.0])))
    return path


def path_to_numpy(msg: Path) -> np.ndarray:
    """Return planar poses (N, 3) [x, y, yaw] of a nav_msgs/Path."""
    rows = []
    for ps in msg.poses:
        R, p = _pose_to_numpy(ps.pose)
        rows.append([p[0], p[1], math.atan2(R[1, 0], R[0, 0])])
    return np.array(rows, dtype=float).reshape(-1, 3)


# --- trajectories and batches of stamped samples ------------------------------------------
#
# A batch carries the samples of one high-rate signal between two publications, each with its
# own stamp: nav_msgs/Path (points: one PoseStamped per sample), trajectory_msgs/JointTrajectory
# (joint targets and joint states: header stamp + time_from_start per point) and
# trajectory_msgs/MultiDOFJointTrajectory (odometry: pose and twist per point).

def _duration(ns: int) -> Duration:
    return Duration(sec=int(ns // 1_000_000_000), nanosec=int(ns % 1_000_000_000))


def _duration_ns(d) -> int:
    return int(d.sec) * 1_000_000_000 + int(d.nanosec)


def _sample_times(t_ns: Sequence[int]) -> list[int]:
    t = [int(x) for x in t_ns]
    if any(b <= a for a, b in zip(t, t[1:])) or (t and t[0] < 0):
        raise InvalidInputError('batch sample times must be >= 0 and increasing')
    return t


def joint_trajectory(names: Sequence[str], t_ns: Sequence[int], positions: np.ndarray,
                     velocities: np.ndarray | None = None, efforts: np.ndarray | None = None,
                     frame_id: str = 'base_link') -> JointTrajectory:
    """
    Return a JointTrajectory with one point per sample time ``t_ns`` (N,) int ns.

    ``positions`` (N, J) rad (``velocities`` rad/s, ``efforts`` N m, optional, same shape);
    the header is stamped with the first sample time, each point's ``time_from_start`` is its
    offset from it (the ros2_control convention).
    """
    t = _sample_times(t_ns)
    q = _finite(np.asarray(positions, dtype=float).reshape(len(t), len(names)), 'positions')
    extra = [None if a is None else _finite(np.asarray(a, dtype=float).reshape(q.shape), what)
             for a, what in ((velocities, 'velocities'), (efforts, 'efforts'))]
    msg = JointTrajectory(joint_names=list(names))
    msg.header.frame_id = frame_id
    if not t:
        return msg
    msg.header.stamp = Time(sec=t[0] // 1_000_000_000, nanosec=t[0] % 1_000_000_000)
    for i, ti in enumerate(t):
        pt = JointTrajectoryPoint(positions=q[i].tolist(), time_from_start=_duration(ti - t[0]))
        if extra[0] is not None:
            pt.velocities = extra[0][i].tolist()
        if extra[1] is not None:
            pt.effort = extra[1][i].tolist()
        msg.points.append(pt)
    return msg


def joint_trajectory_to_numpy(msg: JointTrajectory) -> tuple[list[str], list[int], np.ndarray]:
    """Return (joint names, sample times (N,) ns, positions (N, J)) of a JointTrajectory."""
    names = list(msg.joint_names)
    t0 = time_to_ns(msg.header.stamp)
    times, rows = [], []
    for pt in msg.points:
        if len(pt.positions) != len(names):
            raise InvalidInputError(f'trajectory point has {len(pt.positions)} positions for '
                                    f'{len(names)} joints')
        times.append(t0 + _duration_ns(pt.time_from_start))
        rows.append(list(pt.positions))
    q = np.array(rows, dtype=float).reshape(len(times), len(names))
    _finite(q, 'trajectory positions')
    _sample_times(times)
    return names, times, q


def points_to_path(t_ns: Sequence[int], points: np.ndarray, frame_id: str) -> Path:
    """Return a nav_msgs/Path of stamped points (N, 3) m (identity orientations)."""
    t = _sample_times(t_ns)
    a = _finite(np.asarray(points, dtype=float).reshape(len(t), 3), 'points')
    path = Path()
    path.header.frame_id = frame_id
    if t:
        path.header.stamp = Time(sec=t[0] // 1_000_000_000, nanosec=t[0] % 1_000_000_000)
    for ti, p in zip(t, a):
        ps = PoseStamped()
        ps.header.frame_id = frame_id
        ps.header.stamp = Time(sec=ti // 1_000_000_000, nanosec=ti % 1_000_000_000)
        ps.pose.position = Point(x=float(p[0]), y=float(p[1]), z=float(p[2]))
        ps.pose.orientation.w = 1.0
        path.poses.append(ps)
    return path


def odometry_batch(t_ns: Sequence[int], R: np.ndarray, p: np.ndarray, nu: np.ndarray,
                   frame_id: str = 'world',
                   child_frame_id: str = 'base_link') -> MultiDOFJointTrajectory:
    """
    Return a MultiDOFJointTrajectory of odometry samples: one point per time ``t_ns`` (N,).

    ``R`` (N, 3, 3) and ``p`` (N, 3) the pose of ``child_frame_id`` in ``frame_id``, ``nu`` (N, 6)
    its twist in the child frame (as in :func:`numpy_to_odometry`).
    """
    t = _sample_times(t_ns)
    R = _finite(np.asarray(R, dtype=float).reshape(len(t), 3, 3), 'R')
    p = _finite(np.asarray(p, dtype=float).reshape(len(t), 3), 'p')
    nu = _finite(np.asarray(nu, dtype=float).reshape(len(t), 6), 'twist')
    msg = MultiDOFJointTrajectory(joint_names=[child_frame_id])
    msg.header.frame_id = frame_id
    if t:
        msg.header.stamp = Time(sec=t[0] // 1_000_000_000, nanosec=t[0] % 1_000_000_000)
    for i, ti in enumerate(t):
        q = _quat_from_R(R[i])
        tf = Transform(translation=Vector3(x=float(p[i, 0]), y=float(p[i, 1]), z=float(p[i, 2])),
                       rotation=Quaternion(x=float(q[0]), y=float(q[1]), z=float(q[2]),
                                           w=float(q[3])))
        msg.points.append(MultiDOFJointTrajectoryPoint(
            transforms=[tf], velocities=[numpy_to_twist(nu[i])],
            time_from_start=_duration(ti - t[0])))
    return msg


def odometry_batch_to_numpy(msg: MultiDOFJointTrajectory) -> tuple[list[int], np.ndarray]:
    """Return (sample times (N,) ns, planar poses (N, 3) [x, y, yaw]) of an odometry batch."""
    t0 = time_to_ns(msg.header.stamp)
    times, rows = [], []
    for pt in msg.points:
        if len(pt.transforms) != 1:
            raise InvalidInputError(f'odometry batch point has {len(pt.transforms)} transforms, '
                                    'expected 1')
        tr, rot = pt.transforms[0].translation, pt.transforms[0].rotation
        R = _R_from_quat([rot.x, rot.y, rot.z, rot.w])
        times.append(t0 + _duration_ns(pt.time_from_start))
        rows.append([tr.x, tr.y, math.atan2(R[1, 0], R[0, 0])])
    out = _finite(np.array(rows, dtype=float).reshape(-1, 3), 'odometry batch')
    return _sample_times(times), out


def samples_array(t_ns: Sequence[int], values: np.ndarray, label: str) -> Float64MultiArray:
    """
    Return a Float64MultiArray (N, 1 + k) of stamped samples: column 0 the time (s), then values.

    ``values`` (N, k); the layout's first label names the quantity (e.g. ``fsr_N``).
    """
    t = _sample_times(t_ns)
    v = np.asarray(values, dtype=float).reshape(len(t), -1)
    return numpy_to_float64_array(np.column_stack([np.asarray(t, float) * 1e-9, v]), label)


# --- the graph's own layouts --------------------------------------------------------------

def _task_rows(e: np.ndarray, L_hat: np.ndarray, M: np.ndarray,
               geometry: IbvsGeometry | None) -> np.ndarray:
    """Return the /vs/task array: e; L_hat; M (13, 6), plus the IBVS ``geometry`` (17, 6)."""
    rows = [as_matrix(e, (6,), 'e')[None, :], as_matrix(L_hat, (6, 6), 'L_hat'),
            as_matrix(M, (6, 6), 'M')]
    if geometry is not None:
        block = np.zeros((TASK_ROWS_GEOMETRY - TASK_ROWS, 6))
        block[:3, :3] = geometry.H
        block[:3, 3] = geometry.n_over_d
        block[:3, 4] = geometry.m_star
        if geometry.weights is not None:
            block[3] = geometry.weights
        rows.append(block)
    return np.vstack(rows)


def task_to_msg(e: np.ndarray | None, L_hat: np.ndarray | None = None,
                M: np.ndarray | None = None,
                geometry: IbvsGeometry | None = None) -> Float64MultiArray:
    """
    Return the /vs/task message: e; L_hat; M (13, 6), plus the IBVS ``geometry`` (17, 6).

    Layout: :data:`~humanoid_vs_ros.ros.interfaces.TASK_LABEL`. Empty (13, 6) when ``e`` is None.
    """
    if e is None:
        return numpy_to_float64_array(None, TASK_LABEL, (TASK_ROWS, 6))
    return numpy_to_float64_array(_task_rows(e, L_hat, M, geometry), TASK_LABEL)


def msg_to_task(msg: Float64MultiArray) -> tuple[np.ndarray, np.ndarray, np.ndarray,
                                                 IbvsGeometry | None] | None:
    """
    Return (e (6,), L_hat (6, 6), M (6, 6), geometry or None) of a /vs/task message.

    None for the empty message (target lost). A 13-row message has no geometry (the arbiter then
    predicts linearly); a 17-row one carries the IBVS geometry, validated. Any other size, a
    non-zero reserved column or an invalid geometry raises InvalidInputError naming it.
    """
    dims = msg.layout.dim
    rows = TASK_ROWS
    if dims and dims[0].label == TASK_LABEL:
        rows = int(dims[0].size)
        if rows not in (TASK_ROWS, TASK_ROWS_GEOMETRY):
            raise InvalidInputError(f'{TASK_LABEL}: {rows} rows, expected {TASK_ROWS} (e; L_hat; '
                                    f'M) or {TASK_ROWS_GEOMETRY} (with the IBVS geometry)')
    a = float64_array_to_numpy(msg, TASK_LABEL, (rows, 6))
    if a is None:
        return None
    geometry = None
    if rows == TASK_ROWS_GEOMETRY:
        block = a[TASK_ROWS:]
        if np.any(block[:3, 5] != 0.0):
            raise InvalidInputError(f'{TASK_LABEL}: column 5 of rows 13-15 is reserved (0), got '
                                    f'{block[:3, 5].tolist()}')
        w = block[3]
        try:
            geometry = IbvsGeometry(H=block[:3, :3].copy(), n_over_d=block[:3, 3].copy(),
                                    m_star=block[:3, 4].copy(),
                                    weights=w.copy() if np.any(w) else None)
        except InvalidInputError as exc:
            raise InvalidInputError(f'{TASK_LABEL}: invalid IBVS geometry: {exc}') from None
    return a[0].copy(), a[1:7].copy(), a[7:13].copy(), geometry


def correspondences_to_msg(points_target: np.ndarray | None,
                           points_current: np.ndarray | None) -> Float64MultiArray:
    """Return the /vs/correspondences array (N, 4): [u_t, v_t, u_c, v_c] rows (N may be 0)."""
    if points_target is None or len(points_target) == 0:
        return numpy_to_float64_array(np.zeros((0, 4)), CORRESPONDENCES_LABEL)
    rows = np.hstack([np.asarray(points_target, float).reshape(-1, 2),
                      np.asarray(points_current, float).reshape(-1, 2)])
    return numpy_to_float64_array(rows, CORRESPONDENCES_LABEL)


def msg_to_correspondences(msg: Float64MultiArray) -> np.ndarray:
    """Return the (N, 4) rows of a /vs/correspondences message (N = 0 when lost)."""
    dims = msg.layout.dim
    if len(dims) != 2 or dims[0].label != CORRESPONDENCES_LABEL or dims[1].size != 4:
        raise InvalidInputError('not a correspondences array (label '
                                f'{CORRESPONDENCES_LABEL!r}, [N, 4])')
    n = int(dims[0].size)
    a = float64_array_to_numpy(msg, CORRESPONDENCES_LABEL, (n, 4))
    return np.zeros((0, 4)) if a is None else a


def _check_size(msg: Image, size: tuple[int, int] | None, what: str) -> None:
    if size is not None and (int(msg.width), int(msg.height)) != tuple(size):
        raise InvalidInputError(f'{what} size {msg.width}x{msg.height} differs from the '
                                f'CameraInfo size {size[0]}x{size[1]}')


def camera_image_to_numpy(msg: Image, size: tuple[int, int] | None,
                          encodings: Sequence[str] = ('rgb8', 'bgr8', 'mono8')) -> np.ndarray:
    """
    Return a camera image as RGB (h, w, 3) or mono (h, w) uint8 (bgr8 is reordered to RGB).

    ``size`` = (width, height) announced by CameraInfo (None: not checked). Raises
    InvalidInputError naming the problem (encoding, layout, size mismatch).
    """
    if msg.encoding not in encodings:
        raise InvalidInputError(f'image encoding {msg.encoding!r} is not one of '
                                f'{list(encodings)}')
    _check_size(msg, size, 'image')
    a = image_to_numpy(msg)
    if msg.encoding == 'bgr8':
        a = np.ascontiguousarray(a[..., ::-1])
    return a


def depth_to_numpy(msg: Image, size: tuple[int, int] | None) -> np.ndarray:
    """
    Return a depth image (h, w) float32 in metres (NaN / 0 = no return).

    32FC1 is metres, 16UC1 millimetres (0 = no return), as the NAO driver sends. ``size`` =
    (width, height) of CameraInfo (None: not checked). Raises InvalidInputError naming the problem.
    """
    if msg.encoding not in ('32FC1', '16UC1'):
        raise InvalidInputError(f'depth encoding {msg.encoding!r} is not 32FC1 (m) or '
                                '16UC1 (mm)')
    _check_size(msg, size, 'depth image')
    a = image_to_numpy(msg)
    if msg.encoding == '16UC1':
        return (a.astype(np.float32) * np.float32(1e-3))
    return a.astype(np.float32, copy=False)


def walking_reference(msg: Twist) -> tuple[np.ndarray | None, str]:
    """Return the WPG reference (v_x, v_y, w_z) (3,) of a /cmd_vel Twist, eq. (4), or a reason."""
    v = wpg_input([msg.linear.x, msg.linear.y, msg.linear.z,
                   msg.angular.x, msg.angular.y, msg.angular.z], check=False)
    if not np.all(np.isfinite(v)):
        return None, f'non-finite /cmd_vel {v.tolist()}'
    return v, ''


def cmd_vel(nu_m: Sequence[float]) -> Twist:
    """Return the /cmd_vel Twist of eq. (4): (v_x, v_y, w_z) of the robot twist nu_m (6,)."""
    vx, vy, wz = (float(x) for x in wpg_input(nu_m))
    return numpy_to_twist([vx, vy, 0.0, 0.0, 0.0, wz])


def diagnostic_level(level: int) -> bytes:
    """Return the DiagnosticStatus level (OK, WARN, ERROR) of a core status level 0, 1, 2."""
    return (DiagnosticStatus.OK, DiagnosticStatus.WARN, DiagnosticStatus.ERROR)[int(level)]


# --- the scene: visualization_msgs/MarkerArray as CDR ----------------------------------------

#: visualization_msgs/Marker type of each SceneItem shape.
MARKER_TYPES = {'arrow': 0, 'box': 1, 'sphere': 2, 'cylinder': 3, 'line_strip': 4,
                'line_list': 5, 'points': 8, 'text': 9, 'triangles': 11, 'delete': 0}
MARKER_ADD, MARKER_DELETE = 0, 2


def _text(s: str) -> bytes:
    """Return a CDR string: uint32 length (with the terminating NUL), the bytes, NUL."""
    b = s.encode() + b'\x00'
    return struct.pack('<I', len(b)) + b


def _pad(buf: bytearray, n: int) -> None:
    """Align ``buf`` to ``n`` bytes after the 4-byte encapsulation header."""
    buf += bytes(-(len(buf) - 4) % n)


#: Marker fields after ``colors`` and before ``text``, starting 4-byte aligned: texture_resource
#: '', texture (CompressedImage: header stamp 0, frame_id '', format '', data []) and
#: uv_coordinates [] (every field 4-byte aligned at most, so the bytes are fixed).
_MARKER_MIDDLE = (_text('') + b'\x00' * 3 + struct.pack('<iI', 0, 0) + _text('') + b'\x00' * 3
                  + _text('') + b'\x00' * 3 + struct.pack('<II', 0, 0))


def scene_to_cdr(items, t: float, frame_id: str = 'world') -> bytes:
    """
    Return the CDR bytes of a visualization_msgs/MarkerArray of scene items stamped ``t``.

    ``items``: :class:`~humanoid_vs_ros.sim.scene_markers.SceneItem`; ``delete`` items become
    DELETE markers. Lifetime 0 (until replaced), not frame-locked. Raises InvalidInputError on a
    non-finite number (no NaN leaves a node).
    """
    stamp = time_from_sec(t)
    header = struct.pack('<iI', stamp.sec, stamp.nanosec) + _text(frame_id)
    items = list(items)
    buf = bytearray(b'\x00\x01\x00\x00')
    buf += struct.pack('<I', len(items))
    for it in items:
        _pad(buf, 4)
        buf += header
        _pad(buf, 4)
        buf += _text(it.ns)
        delete = it.shape == 'delete'
        _pad(buf, 4)
        buf += struct.pack('<iii', it.marker_id, MARKER_TYPES[it.shape],
                           MARKER_DELETE if delete else MARKER_ADD)
        T = np.asarray(it.pose, dtype=float)
        floats = [*T[:3, 3].tolist(), *_quat_from_R(T[:3, :3]).tolist(),
                  *(float(v) for v in it.scale)]
        rgba = [float(v) for v in it.rgba]
        if not all(math.isfinite(v) for v in floats + rgba):
            raise InvalidInputError(f'scene item {it.ns}/{it.marker_id}: NaN or inf in pose, '
                                    'scale or colour')
        _pad(buf, 8)
        buf += struct.pack('<10d4fiI?', *floats, *rgba, 0, 0, False)
        for arr, dtype, width in ((it.points, '<f8', 3), (it.colors, '<f4', 4)):
            _pad(buf, 4)
            if delete or arr is None or len(arr) == 0:
                buf += b'\x00\x00\x00\x00'
                continue
            a = np.ascontiguousarray(np.asarray(arr, dtype=dtype).reshape(-1, width))
            if not np.all(np.isfinite(a)):
                raise InvalidInputError(f'scene item {it.ns}/{it.marker_id}: NaN or inf in points')
            buf += struct.pack('<I', len(a))
            _pad(buf, a.itemsize)
            buf += a.tobytes()
        _pad(buf, 4)
        buf += _MARKER_MIDDLE
        buf += _text(it.text)          # then mesh_resource '', mesh_file ('', []), a bool
        _pad(buf, 4)
        buf += _text('')
        _pad(buf, 4)
        buf += _text('')
        _pad(buf, 4)
        buf += b'\x00\x00\x00\x00\x00'
    return bytes(buf)


# --- raw CDR encoders of the high-rate messages (published as bytes) -------------------------
#
# Decision: the messages a node publishes many times per simulated second are encoded straight
# to CDR (little-endian, the ``cdr`` of rmw_fastrtps, alignment relative to the end of the
# 4-byte encapsulation header; an empty sequence has no alignment padding) and published raw
# (rclpy's ``Publisher.publish(bytes)``): building the rclpy message objects field by field
# (PoseStamped per sample, JointTrajectoryPoint per tick, KeyValue per status value) and their
# conversion to C cost 0.2-0.5 ms per batch message. Each ``*_cdr`` function takes the
# arguments of its message-returning twin above, checks them the same way and gives the bytes
# rclpy deserializes to the twin's message (``test/ros/test_ros_cdr.py``); padding bytes are
# zero.

_S_STAMP = struct.Struct('<iI')
_S_U32 = struct.Struct('<I')
_S_POSE = struct.Struct('<7d')


class CdrWriter:
    """One message's CDR bytes, written field by field (see the section comment)."""

    __slots__ = ('buf',)

    def __init__(self) -> None:
        """Start with the encapsulation header (CDR little endian, no options)."""
        self.buf = bytearray(b'\x00\x01\x00\x00')

    def align(self, n: int) -> None:
        """Pad with zeros to an ``n``-byte boundary after the encapsulation header."""
        pad = -(len(self.buf) - 4) % n
        if pad:
            self.buf += bytes(pad)

    def pack(self, align: int, st: struct.Struct, *values) -> None:
        """Append ``values`` packed by ``st`` (little endian) after aligning to ``align``."""
        self.align(align)
        self.buf += st.pack(*values)

    def u32(self, v: int) -> None:
        """Append a uint32 (also a sequence length)."""
        self.pack(4, _S_U32, v)

    def string(self, s: str) -> None:
        """Append a string: uint32 length with the NUL, the UTF-8 bytes, NUL."""
        b = s.encode()
        self.align(4)
        self.buf += _S_U32.pack(len(b) + 1)
        self.buf += b
        self.buf.append(0)

    def strings(self, items: Sequence[str]) -> None:
        """Append a sequence of strings."""
        self.u32(len(items))
        for s in items:
            self.string(s)

    def header(self, t_ns: int, frame_id: str) -> None:
        """Append a std_msgs/Header stamped ``t_ns`` (int ns)."""
        self.pack(4, _S_STAMP, t_ns // 1_000_000_000, t_ns % 1_000_000_000)
        self.string(frame_id)

    def doubles(self, a, fixed: bool = False) -> None:
        """Append float64 values: a sequence (count first) or, ``fixed``, an array field."""
        a = np.ascontiguousarray(a, dtype='<f8').ravel()
        if not fixed:
            self.u32(a.size)
            if not a.size:
                return
        self.align(8)
        self.buf += a.tobytes()

    def pose(self, p, q) -> None:
        """Append a geometry_msgs/Pose: position (3,), orientation quaternion [x, y, z, w]."""
        self.align(8)
        self.buf += _S_POSE.pack(float(p[0]), float(p[1]), float(p[2]), float(q[0]),
                                 float(q[1]), float(q[2]), float(q[3]))

    def data(self) -> bytes:
        """Return the message's bytes."""
        return bytes(self.buf)


def time_ns(t: float) -> int:
    """Return the int ns of ``t`` seconds as :func:`time_from_sec` stamps it (t >= 0, finite)."""
    if not math.isfinite(t) or t < 0.0:
        raise InvalidInputError(f'time must be finite and >= 0 s, got {t!r}')
    return int(round(t * 1e9))


def header_cdr(t: float, frame_id: str) -> bytes:
    """Return the CDR of a std_msgs/Header stamped ``t`` s."""
    return header_ns_cdr(time_ns(t), frame_id)


def header_ns_cdr(t_ns: int, frame_id: str) -> bytes:
    """Return the CDR of a std_msgs/Header stamped ``t_ns`` (int ns >= 0; the lockstep acks)."""
    w = CdrWriter()
    w.header(int(t_ns), frame_id)
    return w.data()


def clock_ns_cdr(t_ns: int) -> bytes:
    """Return the CDR of a rosgraph_msgs/Clock at ``t_ns`` (int ns >= 0)."""
    w = CdrWriter()
    w.pack(4, _S_STAMP, int(t_ns) // 1_000_000_000, int(t_ns) % 1_000_000_000)
    return w.data()


def point_stamped_cdr(p: Sequence[float], t: float, frame_id: str) -> bytes:
    """Return the CDR of :func:`numpy_to_point_stamped` (same arguments and checks)."""
    a = _finite(np.asarray(p, dtype=float).ravel(), 'point')
    if a.shape not in ((2,), (3,)):
        raise InvalidInputError(f'point must have 2 or 3 values, got {a.shape}')
    w = CdrWriter()
    w.header(time_ns(t), frame_id)
    w.doubles([a[0], a[1], a[2] if a.size == 3 else 0.0], fixed=True)
    return w.data()


def _layout(w: CdrWriter, label: str, shape: tuple[int, ...]) -> None:
    dims = ([(label, shape[0], shape[0])] if len(shape) == 1 else
            [(label, shape[0], shape[0] * shape[1]), ('cols', shape[1], shape[1])])
    w.u32(len(dims))
    for name, size, stride in dims:
        w.string(name)
        w.u32(size)
        w.u32(stride)
    w.u32(0)                                  # data_offset


def float64_array_cdr(a: np.ndarray | None, label: str,
                      shape: tuple[int, ...] | None = None) -> bytes:
    """Return the CDR of :func:`numpy_to_float64_array` (same arguments and checks)."""
    w = CdrWriter()
    if a is None:
        if shape is None:
            raise InvalidInputError('shape is required for an empty array')
        _layout(w, label, tuple(shape))
        w.u32(0)
        return w.data()
    arr = _finite(np.asarray(a, dtype=float), label)
    if arr.ndim not in (1, 2):
        raise InvalidInputError(f'{label}: only vectors and matrices, got shape {arr.shape}')
    _layout(w, label, arr.shape)
    w.doubles(arr)
    return w.data()


def samples_array_cdr(t_ns: Sequence[int], values: np.ndarray, label: str) -> bytes:
    """Return the CDR of :func:`samples_array` (same arguments and checks)."""
    t = _sample_times(t_ns)
    v = np.asarray(values, dtype=float).reshape(len(t), -1)
    return float64_array_cdr(np.column_stack([np.asarray(t, float) * 1e-9, v]), label)


def homography_cdr(G: np.ndarray | None) -> bytes:
    """Return the CDR of :func:`homography_to_msg`."""
    return float64_array_cdr(G, HOMOGRAPHY_LABEL, (3, 3))


def task_cdr(e: np.ndarray | None, L_hat: np.ndarray | None = None,
             M: np.ndarray | None = None, geometry: IbvsGeometry | None = None) -> bytes:
    """Return the CDR of :func:`task_to_msg`."""
    if e is None:
        return float64_array_cdr(None, TASK_LABEL, (TASK_ROWS, 6))
    return float64_array_cdr(_task_rows(e, L_hat, M, geometry), TASK_LABEL)


def correspondences_cdr(points_target: np.ndarray | None,
                        points_current: np.ndarray | None) -> bytes:
    """Return the CDR of :func:`correspondences_to_msg`."""
    if points_target is None or len(points_target) == 0:
        return float64_array_cdr(np.zeros((0, 4)), CORRESPONDENCES_LABEL)
    rows = np.hstack([np.asarray(points_target, float).reshape(-1, 2),
                      np.asarray(points_current, float).reshape(-1, 2)])
    return float64_array_cdr(rows, CORRESPONDENCES_LABEL)


def _duration_fields(ns: int) -> tuple[int, int]:
    return int(ns // 1_000_000_000), int(ns % 1_000_000_000)


def joint_trajectory_cdr(names: Sequence[str], t_ns: Sequence[int], positions: np.ndarray,
                         velocities: np.ndarray | None = None,
                         efforts: np.ndarray | None = None,
                         frame_id: str = 'base_link') -> bytes:
    """Return the CDR of :func:`joint_trajectory` (same arguments and checks)."""
    t = _sample_times(t_ns)
    q = _finite(np.asarray(positions, dtype=float).reshape(len(t), len(names)), 'positions')
    extra = [None if a is None else _finite(np.asarray(a, dtype=float).reshape(q.shape), what)
             for a, what in ((velocities, 'velocities'), (efforts, 'efforts'))]
    w = CdrWriter()
    w.header(t[0] if t else 0, frame_id)
    w.strings(list(names))
    w.u32(len(t))
    empty = np.zeros(0)
    for i, ti in enumerate(t):
        w.doubles(q[i])
        w.doubles(empty if extra[0] is None else extra[0][i])
        w.doubles(empty)                                     # accelerations
        w.doubles(empty if extra[1] is None else extra[1][i])
        w.pack(4, _S_STAMP, *_duration_fields(ti - t[0]))
    return w.data()


def joint_state_cdr(t: float, frame_id: str, names: Sequence[str], position, velocity,
                    effort) -> bytes:
    """Return the CDR of a sensor_msgs/JointState (values (J,) each, finite)."""
    w = CdrWriter()
    w.header(time_ns(t), frame_id)
    w.strings(list(names))
    for a, what in ((position, 'position'), (velocity, 'velocity'), (effort, 'effort')):
        w.doubles(_finite(np.asarray(a, dtype=float), what))
    return w.data()


def points_to_path_cdr(t_ns: Sequence[int], points: np.ndarray, frame_id: str) -> bytes:
    """Return the CDR of :func:`points_to_path` (same arguments and checks)."""
    t = _sample_times(t_ns)
    a = _finite(np.asarray(points, dtype=float).reshape(len(t), 3), 'points')
    w = CdrWriter()
    w.header(t[0] if t else 0, frame_id)
    w.u32(len(t))
    for ti, p in zip(t, a.tolist()):
        w.header(ti, frame_id)
        w.pose(p, (0.0, 0.0, 0.0, 1.0))
    return w.data()


def _planar_quat(yaw: float) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    return _quat_from_R(np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]))


def planar_path_cdr(xy_yaw: np.ndarray, t: float, frame_id: str) -> bytes:
    """Return the CDR of :func:`numpy_to_path` (same arguments and checks)."""
    a = _finite(np.asarray(xy_yaw, dtype=float).reshape(-1, 3), 'path')
    t_ns = time_ns(t)
    w = CdrWriter()
    w.header(t_ns, frame_id)
    w.u32(len(a))
    for x, y, yaw in a.tolist():
        w.header(t_ns, frame_id)
        w.pose((x, y, 0.0), _planar_quat(yaw))
    return w.data()


def _checked_quat(R: np.ndarray) -> np.ndarray:
    """Return the quaternion of R (3, 3) with :func:`_pose`'s checks."""
    R = _finite(np.asarray(R, dtype=float), 'rotation')
    if R.shape != (3, 3):
        raise InvalidInputError(f'pose needs R (3, 3), got {R.shape}')
    if not is_rotation(R):
        raise InvalidInputError(f'R is not a rotation matrix: {R.tolist()}')
    return _quat_from_R(R)


_ZERO36 = np.zeros(36)


def odometry_cdr(R_world_base: np.ndarray, p_base_world: Sequence[float],
                 nu_base: Sequence[float], t: float, frame_id: str = 'world',
                 child_frame_id: str = 'base_link') -> bytes:
    """Return the CDR of :func:`numpy_to_odometry` (same arguments and checks)."""
    q = _checked_quat(R_world_base)
    p = _finite(np.asarray(p_base_world, dtype=float).ravel(), 'position')
    nu = np.asarray(nu_base, dtype=float)
    if p.shape != (3,):
        raise InvalidInputError(f'pose needs p (3,), got {p.shape}')
    if nu.shape != (6,):
        raise InvalidInputError(f'twist must have shape (6,), got {nu.shape}')
    _finite(nu, 'twist')
    w = CdrWriter()
    w.header(time_ns(t), frame_id)
    w.string(child_frame_id)
    w.pose(p, q)
    w.doubles(_ZERO36, fixed=True)
    w.doubles(nu, fixed=True)
    w.doubles(_ZERO36, fixed=True)
    return w.data()


def odometry_batch_cdr(t_ns: Sequence[int], R: np.ndarray, p: np.ndarray, nu: np.ndarray,
                       frame_id: str = 'world', child_frame_id: str = 'base_link') -> bytes:
    """Return the CDR of :func:`odometry_batch` (same arguments and checks)."""
    t = _sample_times(t_ns)
    R = _finite(np.asarray(R, dtype=float).reshape(len(t), 3, 3), 'R')
    p = _finite(np.asarray(p, dtype=float).reshape(len(t), 3), 'p')
    nu = _finite(np.asarray(nu, dtype=float).reshape(len(t), 6), 'twist')
    w = CdrWriter()
    w.header(t[0] if t else 0, frame_id)
    w.strings([child_frame_id])
    w.u32(len(t))
    for i, ti in enumerate(t):
        w.u32(1)
        w.pose(p[i], _quat_from_R(R[i]))         # Transform: translation, rotation
        w.u32(1)
        w.doubles(nu[i], fixed=True)             # Twist
        w.u32(0)                                 # accelerations
        w.pack(4, _S_STAMP, *_duration_fields(ti - t[0]))
    return w.data()


def pose_stamped_cdr(R: np.ndarray, p: Sequence[float], t: float, frame_id: str) -> bytes:
    """Return the CDR of :func:`numpy_to_pose_stamped` (same arguments and checks)."""
    q = _checked_quat(R)
    p = _finite(np.asarray(p, dtype=float).ravel(), 'position')
    if p.shape != (3,):
        raise InvalidInputError(f'pose needs p (3,), got {p.shape}')
    w = CdrWriter()
    w.header(time_ns(t), frame_id)
    w.pose(p, q)
    return w.data()


def positions_cdr(points: np.ndarray, t: float, frame_id: str) -> bytes:
    """Return the CDR of a geometry_msgs/PoseArray of positions (N, 3) m, identity rotations."""
    a = _finite(np.asarray(points, dtype=float).reshape(-1, 3), 'positions')
    w = CdrWriter()
    w.header(time_ns(t), frame_id)
    w.u32(len(a))
    for p in a.tolist():
        w.pose(p, (0.0, 0.0, 0.0, 1.0))
    return w.data()


def diagnostic_status_cdr(level: bytes | int, name: str, message: str,
                          values: Sequence[tuple[str, str]] = (),
                          hardware_id: str = '') -> bytes:
    """Return the CDR of a diagnostic_msgs/DiagnosticStatus; ``values`` (key, value) pairs."""
    w = CdrWriter()
    w.buf.append(level[0] if isinstance(level, bytes) else int(level))
    w.string(name)
    w.string(message)
    w.string(hardware_id)
    w.u32(len(values))
    for k, v in values:
        w.string(k)
        w.string(v)
    return w.data()


def image_cdr(array: np.ndarray, encoding: str, t: float, frame_id: str) -> bytes:
    """Return the CDR of :func:`numpy_to_image` (same arguments and checks): one copy."""
    a, le = _image_array(array, encoding)
    a = np.ascontiguousarray(a, dtype=le)
    h, w_px = a.shape[:2]
    w = CdrWriter()
    w.header(time_ns(t), frame_id)
    w.u32(h)
    w.u32(w_px)
    w.string(encoding)
    w.buf.append(0)                                     # is_bigendian
    w.u32(a.strides[0])                                 # step (contiguous rows)
    w.u32(a.nbytes)
    w.buf += memoryview(a).cast('B')
    return w.data()


def camera_info_cdr(K: np.ndarray, width: int, height: int, t: float, frame_id: str) -> bytes:
    """Return the CDR of :func:`camera_info_from_k` (same arguments and checks)."""
    K = _finite(np.asarray(K, dtype=float).reshape(3, 3), 'K')
    P = np.zeros((3, 4))
    P[:, :3] = K
    w = CdrWriter()
    w.header(time_ns(t), frame_id)
    w.u32(int(height))
    w.u32(int(width))
    w.string('plumb_bob')
    w.doubles(np.zeros(5))
    w.doubles(K, fixed=True)
    w.doubles(np.eye(3), fixed=True)
    w.doubles(P, fixed=True)
    w.pack(4, struct.Struct('<6I?'), 0, 0, 0, 0, 0, 0, False)   # binning, roi
    return w.data()


def _stamp_fmt(data: bytes) -> str:
    if len(data) < 12 or data[0] != 0 or data[1] not in (0, 1):
        raise InvalidInputError(f'not a CDR message ({len(data)} B)')
    return '<iI' if data[1] == 1 else '>iI'


def clock_ns_from_cdr(data: bytes) -> int:
    """Return the time (int ns) of a serialized rosgraph_msgs/Clock; InvalidInputError if bad."""
    sec, nanosec = struct.unpack_from(_stamp_fmt(data), data, 4)
    return sec * 1_000_000_000 + nanosec


def header_from_cdr(data: bytes) -> tuple[int, str]:
    """Return (stamp int ns, frame_id) of a serialized std_msgs/Header (InvalidInputError: bad)."""
    fmt = _stamp_fmt(data)
    sec, nanosec = struct.unpack_from(fmt, data, 4)
    if len(data) < 16:
        raise InvalidInputError(f'Header of {len(data)} B has no frame_id')
    n = struct.unpack_from(fmt[0] + 'I', data, 12)[0]
    if n < 1 or 16 + n > len(data) or data[16 + n - 1] != 0:
        raise InvalidInputError(f'Header frame_id of {n} B does not fit {len(data)} B')
    try:
        frame = data[16:16 + n - 1].decode()
    except UnicodeDecodeError as exc:
        raise InvalidInputError(f'Header frame_id is not UTF-8: {exc}') from None
    return sec * 1_000_000_000 + nanosec, frame
