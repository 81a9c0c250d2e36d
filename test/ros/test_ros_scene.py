"""The scene codec: CDR bytes of scene items, decoded by rclpy and by rosbags, field by field."""

from humanoid_vs_ros.errors import InvalidInputError
from humanoid_vs_ros.ros.conversions import MARKER_TYPES, scene_to_cdr
from humanoid_vs_ros.sim.scene_markers import SceneItem, SHAPES, yaw_pose
import numpy as np
import pytest
from rclpy.serialization import deserialize_message
from rosbags.typesys import get_typestore, Stores
from visualization_msgs.msg import MarkerArray


def _random_items(rng, n=40):
    items = []
    for i in range(n):
        shape = SHAPES[rng.integers(len(SHAPES))]
        lines = ('line_strip', 'line_list', 'points', 'triangles')
        npts = int(rng.integers(0, 7)) if shape in lines else 0
        ns = 'ns' * int(rng.integers(0, 4)) + 'x' * int(rng.integers(0, 4))
        items.append(SceneItem(
            ns, int(rng.integers(-5, 99)), shape,
            yaw_pose(*rng.normal(size=3), rng.uniform(-3, 3)),
            tuple(rng.uniform(0.01, 2, 3)), tuple(rng.uniform(0, 1, 4)),
            rng.normal(size=(npts, 3)) if npts else None,
            rng.uniform(0, 1, (npts, 4)) if npts and rng.integers(2) else None,
            'é' * int(rng.integers(0, 3)) + 'goal' * int(rng.integers(0, 2))))
    return items


def _check(markers, items, t):
    assert len(markers) == len(items)
    for m, it in zip(markers, items):
        assert (m.ns, m.id, m.header.frame_id) == (it.ns, it.marker_id, 'world')
        assert m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec == pytest.approx(t, abs=1e-9)
        assert m.action == (2 if it.shape == 'delete' else 0)
        if it.shape == 'delete':
            continue
        assert m.type == MARKER_TYPES[it.shape] and m.text == it.text
        p, q = m.pose.position, m.pose.orientation
        np.testing.assert_allclose([p.x, p.y, p.z], it.pose[:3, 3], atol=1e-12)
        yaw = np.arctan2(2 * (q.w * q.z + q.x * q.y), 1 - 2 * (q.y ** 2 + q.z ** 2))
        assert yaw == pytest.approx(np.arctan2(it.pose[1, 0], it.pose[0, 0]), abs=1e-9)
        np.testing.assert_allclose([m.scale.x, m.scale.y, m.scale.z], it.scale, atol=1e-12)
        np.testing.assert_allclose([m.color.r, m.color.g, m.color.b, m.color.a], it.rgba,
                                   atol=1e-6)
        pts = np.array([[v.x, v.y, v.z] for v in m.points]).reshape(-1, 3)
        want = np.zeros((0, 3)) if it.points is None else it.points
        np.testing.assert_allclose(pts, want, atol=1e-12)
        cols = np.array([[c.r, c.g, c.b, c.a] for c in m.colors]).reshape(-1, 4)
        np.testing.assert_allclose(cols, np.zeros((0, 4)) if it.colors is None else it.colors,
                                   atol=1e-6)


def test_random_scenes_decode_to_the_items_with_rclpy_and_rosbags():
    rng = np.random.default_rng(5)
    ts = get_typestore(Stores.ROS2_JAZZY)
    for trial in range(5):
        items = _random_items(rng)
        t = float(rng.uniform(0, 100))
        data = scene_to_cdr(items, t)
        _check(deserialize_message(data, MarkerArray).markers, items, t)
        _check(ts.deserialize_cdr(data, 'visualization_msgs/msg/MarkerArray').markers, items, t)


def test_a_nan_anywhere_is_refused_at_the_boundary():
    good = SceneItem('robot', 1, 'box', yaw_pose(0, 0, 0, 0), (0.1, 0.1, 0.1))
    bad_pose = SceneItem('robot', 2, 'box', yaw_pose(np.nan, 0, 0, 0))
    bad_points = SceneItem('trail', 0, 'line_strip', points=np.array([[0, 0, 0], [np.inf, 0, 0]]))
    for bad in (bad_pose, bad_points):
        with pytest.raises(InvalidInputError, match='NaN or inf'):
            scene_to_cdr([good, bad], 1.0)
    with pytest.raises(InvalidInputError, match='shape'):
        SceneItem('x', 0, 'teapot')
