"""
Read a run's rosbag2 into numpy time series (no rclpy: rosbags does the CDR decoding).

Every series is indexed by simulation time. Messages with a header use its stamp; the others
(``/cmd_vel`` is a bare Twist) are placed on the simulation clock by interpolating their bag
timestamp against the recorded ``/clock`` messages. A bag without ``/clock`` falls back to bag
time. The experiment's configuration travels in the bag as YAML on ``/experiment/config``
(std_msgs/String), so figures and metrics can be made from any bag alone.
"""

from dataclasses import dataclass, field
import math
from pathlib import Path

import numpy as np
from rosbags.highlevel import AnyReader
from rosbags.typesys import get_typestore, Stores
import yaml


@dataclass
class Series:
    """A time series: ``t`` (N,) simulation time (s), ``data`` (N, k) values, ``ragged`` extras."""

    t: np.ndarray
    data: np.ndarray
    ragged: list = field(default_factory=list)


def _yaw(q) -> float:
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


def _stamp(msg):
    h = getattr(msg, 'header', None)
    return None if h is None else h.stamp.sec + 1e-9 * h.stamp.nanosec


def _flatten(msg, msgtype: str):
    """Return (values list, ragged item or None) for the message types the package records."""
    name = msgtype.split('/')[-1]
    if name == 'Twist':
        return [msg.linear.x, msg.linear.y, msg.linear.z, msg.angular.x, msg.angular.y,
                msg.angular.z], None
    if name == 'TwistStamped':
        return _flatten(msg.twist, 'Twist')
    if name == 'PointStamped':
        return [msg.point.x, msg.point.y, msg.point.z], None
    if name == 'PoseStamped':
        p = msg.pose.position
        return [p.x, p.y, p.z, _yaw(msg.pose.orientation)], None
    if name == 'Odometry':
        p = msg.pose.pose.position
        v = msg.twist.twist
        q = msg.pose.pose.orientation
        # tilt: angle between the body z axis and the world z axis
        tilt = math.acos(max(-1.0, min(1.0, 1 - 2 * (q.x * q.x + q.y * q.y))))
        return [p.x, p.y, p.z, _yaw(q), v.linear.x, v.linear.y, v.angular.z, tilt], None
    if name == 'Float64MultiArray':
        vals = np.asarray(msg.data, dtype=float)
        dims = [d.size for d in msg.layout.dim]
        item = vals.reshape(dims) if len(dims) > 1 and np.prod(dims) == vals.size else vals
        return list(vals) if len(dims) <= 1 else [], item
    if name == 'Path':
        return [], np.array([[ps.pose.position.x, ps.pose.position.y, _yaw(ps.pose.orientation)]
                             for ps in msg.poses]).reshape(-1, 3)
    if name == 'PoseArray':
        return [], np.array([[p.position.x, p.position.y, p.position.z] for p in msg.poses]
                            ).reshape(-1, 3)
    if name == 'Clock':
        return [msg.clock.sec + 1e-9 * msg.clock.nanosec], None
    return None, None


@dataclass
class RunRecord:
    """The series of one run, keyed by topic name, and the experiment configuration (dict)."""

    series: dict
    config: dict

    def get(self, topic: str) -> Series:
        """Return the series of ``topic``; KeyError lists the recorded topics if it is missing."""
        if topic not in self.series:
            raise KeyError(f'topic {topic!r} not in the bag; recorded: {sorted(self.series)}')
        return self.series[topic]

    def has(self, topic: str) -> bool:
        """Return True if ``topic`` was recorded with at least one message."""
        return topic in self.series and len(self.series[topic].t) > 0


def load_bag(path, topics=None) -> RunRecord:
    """Load a rosbag2 directory into a RunRecord (images skipped unless listed in ``topics``)."""
    path = Path(path)
    raw = {}
    config = {}
    clock_bag, clock_sim = [], []
    with AnyReader([path], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        conns = [c for c in reader.connections if topics is None or c.topic in topics
                 or c.topic in ('/clock', '/experiment/config')]
        for conn, t_bag, rawdata in reader.messages(connections=conns):
            if conn.msgtype.endswith('/Image') and (topics is None or conn.topic not in topics):
                continue
            msg = reader.deserialize(rawdata, conn.msgtype)
            if conn.topic == '/experiment/config':
                config = yaml.safe_load(msg.data) or {}
                continue
            vals, item = _flatten(msg, conn.msgtype)
            if vals is None and item is None:
                continue
            if conn.topic == '/clock':
                clock_bag.append(t_bag * 1e-9)
                clock_sim.append(vals[0])
            raw.setdefault(conn.topic, []).append((t_bag * 1e-9, _stamp(msg), vals, item))
    clock_bag = np.asarray(clock_bag)
    clock_sim = np.asarray(clock_sim)

    def to_sim(t_bag):
        if len(clock_bag) >= 2:
            return float(np.interp(t_bag, clock_bag, clock_sim))
        return t_bag

    series = {}
    for topic, rows in raw.items():
        t = np.array([s if s is not None and (s > 0 or topic == '/clock') else to_sim(b)
                      for b, s, _, _ in rows])
        if topic == '/clock':
            t = np.array([v[0] for _, _, v, _ in rows])
        width = max(len(v) for _, _, v, _ in rows)
        data = np.array([v if len(v) == width else [np.nan] * width for _, _, v, _ in rows],
                        dtype=float).reshape(len(rows), width)
        series[topic] = Series(t=t, data=data, ragged=[it for _, _, _, it in rows])
    return RunRecord(series=series, config=config)
