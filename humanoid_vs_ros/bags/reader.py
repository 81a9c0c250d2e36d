"""
The one reader of a run's rosbag2, MCAP or sqlite3 (no rclpy: rosbags does the CDR decoding).

:func:`messages` iterates a bag's messages (every tool that reads bags uses it);
:func:`load_bag` turns a run's bag into numpy time series, a :class:`RunRecord`. Every series
is indexed by simulation time. Messages with a header use its stamp, a DiagnosticStatus its
``stamp`` value (decision: under load the recorder can receive a status after the next
``/clock``, so a status that metrics count per tick carries its tick); the others (``/cmd_vel``
is a bare Twist) are placed at the simulation time of the latest ``/clock`` message recorded
before them (the instant they were computed at). A bag without ``/clock``
falls back to bag time. The experiment's configuration travels in the bag as YAML on
``/experiment/config`` (std_msgs/String), so figures and metrics can be made from any bag
alone. A high-rate signal recorded in batches (``<topic>/batch``: nav_msgs/Path of points,
MultiDOFJointTrajectory of odometry, Float64MultiArray of stamped rows; every sample with its
own stamp) is loaded as the series of ``<topic>`` at full resolution, in place of the topic's
own (decimated) messages.

Decision: an MCAP file left without its footer by a writer killed during a flush is repaired in
place when the bag is opened (:func:`~humanoid_vs_ros.bags.files.recover_bag`; one line
on stderr says what was kept): every reader then sees the messages up to the last complete flush.
"""

from contextlib import contextmanager
from dataclasses import dataclass, field
import math
from pathlib import Path
import sys
from typing import Callable, Iterable, Iterator, NamedTuple

from humanoid_vs_ros.bags.files import recover_bag, recover_mcap
import numpy as np
from rosbags.highlevel import AnyReader
from rosbags.typesys import get_typestore, Stores
import yaml


def recover(path) -> list:
    """Repair an MCAP bag (directory or ``.mcap`` file) killed mid-flush; return what was done."""
    path = Path(path)
    done = recover_bag(path) if path.is_dir() else (
        [r for r in [recover_mcap(path)] if r is not None] if path.suffix == '.mcap' else [])
    for r in done:
        print(f'recovered {r.path}: kept {r.messages} messages in {r.chunks} chunks, cut '
              f'{r.cut_bytes} bytes of an incomplete write', file=sys.stderr)
    return done


@contextmanager
def open_bag(path):
    """
    Yield an open ``rosbags`` reader of the bag at ``path`` (ROS 2 Jazzy types).

    ``path``: a rosbag2 directory (MCAP or sqlite3 storage) or a single ``.mcap`` file.
    """
    recover(path)
    with AnyReader([Path(path)], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        yield reader


def topic_types(path) -> dict[str, str]:
    """Return ``{topic: message type}`` of the bag at ``path``."""
    with open_bag(path) as reader:
        return {c.topic: c.msgtype for c in reader.connections}


class BagMessage(NamedTuple):
    """One recorded message: topic, type, bag time (ns), CDR bytes and, if asked, the message."""

    topic: str
    msgtype: str
    t_bag_ns: int
    raw: bytes
    msg: object


def messages(path, topics: Iterable[str] | None = None, deserialize: bool = True,
             images: bool | Iterable[str] = True,
             keep: Callable[[str, str], bool] | None = None) -> Iterator[BagMessage]:
    """
    Yield the messages of the bag at ``path`` in bag order (all topics, or ``topics``).

    ``deserialize`` False leaves ``msg`` None (the raw CDR bytes only). ``images``: True yields
    every image, False none, or the image topics to yield (an image is ~95 % of a bag's bytes).
    ``keep(topic, msgtype)``, if given, also has to accept a topic for it to be read.
    """
    wanted = None if topics is None else set(topics)
    image_topics = None if isinstance(images, bool) else set(images)
    with open_bag(path) as reader:
        conns = [c for c in reader.connections if (wanted is None or c.topic in wanted)
                 and (keep is None or keep(c.topic, c.msgtype))]
        if not conns:       # rosbags reads every connection when given none
            return
        for conn, t_bag, raw in reader.messages(connections=conns):
            if conn.msgtype.endswith('/Image') and (
                    images is False or (image_topics is not None
                                        and conn.topic not in image_topics)):
                continue
            msg = reader.deserialize(raw, conn.msgtype) if deserialize else None
            yield BagMessage(conn.topic, conn.msgtype, int(t_bag), raw, msg)


_TYPESTORE = get_typestore(Stores.ROS2_JAZZY)


def topic_counts(path) -> dict[str, int]:
    """Return ``{topic: message count}`` of the bag at ``path``."""
    with open_bag(path) as reader:
        counts: dict[str, int] = {}
        for c in reader.connections:
            counts[c.topic] = counts.get(c.topic, 0) + c.msgcount
        return counts


def image_rgb(msg) -> np.ndarray:
    """
    Return the pixels of a recorded sensor_msgs/Image as RGB (h, w, 3) uint8.

    rgb8, bgr8 and mono8 (what the cameras and the overlay publish); ValueError naming the
    encoding otherwise, or when the data does not fill height * step.
    """
    channels = {'rgb8': 3, 'bgr8': 3, 'mono8': 1}.get(msg.encoding)
    if channels is None:
        raise ValueError(f'image encoding {msg.encoding!r} is not rgb8, bgr8 or mono8')
    h, w, step = int(msg.height), int(msg.width), int(msg.step)
    data = np.frombuffer(bytes(msg.data), np.uint8)
    if step < w * channels or data.size != h * step:
        raise ValueError(f'image data {data.size} B does not fit {w}x{h}, step {step}')
    a = data.reshape(h, step)[:, :w * channels].reshape(h, w, channels)
    if channels == 1:
        return np.repeat(a, 3, axis=2)
    return np.ascontiguousarray(a[..., ::-1] if msg.encoding == 'bgr8' else a)


def deserialize(m: BagMessage):
    """Return the message of a :class:`BagMessage` read with ``deserialize=False``."""
    return m.msg if m.msg is not None else _TYPESTORE.deserialize_cdr(m.raw, m.msgtype)


@dataclass
class Series:
    """
    A time series of one topic.

    ``t`` (N,) simulation time (s), ``data`` (N, k) values, ``ragged`` per-message extras
    (matrices, paths, status values), ``t_bag`` (N,) the recorder's time of each message (s).
    """

    t: np.ndarray
    data: np.ndarray
    ragged: list = field(default_factory=list)
    t_bag: np.ndarray | None = None


def _yaw(q) -> float:
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


def stamp_seconds(stamp) -> float:
    """Return a ``builtin_interfaces/Time`` (or ``Duration``) as seconds."""
    return stamp.sec + 1e-9 * stamp.nanosec


def _stamp(msg):
    """Return the header stamp (s), a DiagnosticStatus' ``stamp`` value, or None."""
    h = getattr(msg, 'header', None)
    if h is not None:
        return stamp_seconds(h.stamp)
    for kv in getattr(msg, 'values', None) or ():
        if getattr(kv, 'key', None) == 'stamp':
            try:
                return float(kv.value)
            except ValueError:
                return None
    return None


def _twist(msg):
    return [msg.linear.x, msg.linear.y, msg.linear.z, msg.angular.x, msg.angular.y,
            msg.angular.z], None


def _pose_stamped(msg):
    p = msg.pose.position
    return [p.x, p.y, p.z, _yaw(msg.pose.orientation)], None


def _odometry(msg):
    p = msg.pose.pose.position
    v = msg.twist.twist
    q = msg.pose.pose.orientation
    # tilt: angle between the body z axis and the world z axis
    tilt = math.acos(max(-1.0, min(1.0, 1 - 2 * (q.x * q.x + q.y * q.y))))
    return [p.x, p.y, p.z, _yaw(q), v.linear.x, v.linear.y, v.angular.z, tilt], None


def _float64_array(msg):
    vals = np.asarray(msg.data, dtype=float)
    dims = [d.size for d in msg.layout.dim]
    item = vals.reshape(dims) if len(dims) > 1 and np.prod(dims) == vals.size else vals
    return list(vals) if len(dims) <= 1 else [], item


def _diagnostic_status(msg):
    level = msg.level if isinstance(msg.level, int) else int.from_bytes(bytes(msg.level),
                                                                        'little')
    return [float(level)], {kv.key: kv.value for kv in msg.values}


#: message type name -> (values list, ragged item or None) of a message: the types a RunRecord
#: keeps; a bag's other types (images, markers, camera infos, acks) are not deserialized
_FLATTEN = {
    'Twist': _twist,
    'TwistStamped': lambda msg: _twist(msg.twist),
    'PointStamped': lambda msg: ([msg.point.x, msg.point.y, msg.point.z], None),
    'PoseStamped': _pose_stamped,
    'Odometry': _odometry,
    'Float64MultiArray': _float64_array,
    'Path': lambda msg: ([], np.array([[ps.pose.position.x, ps.pose.position.y,
                                        _yaw(ps.pose.orientation)]
                                       for ps in msg.poses]).reshape(-1, 3)),
    'PoseArray': lambda msg: ([], np.array([[p.position.x, p.position.y, p.position.z]
                                            for p in msg.poses]).reshape(-1, 3)),
    'Clock': lambda msg: ([stamp_seconds(msg.clock)], None),
    'DiagnosticStatus': _diagnostic_status,
}


def _flatten(msg, msgtype: str):
    """Return (values list, ragged item or None) for the message types the package records."""
    f = _FLATTEN.get(msgtype.split('/')[-1])
    return (None, None) if f is None else f(msg)


BATCH_SUFFIX = '/batch'


def _batch_rows(msg, msgtype: str) -> list:
    """Return [(stamp s, values)] of a batch message (see module docstring); [] if unknown."""
    name = msgtype.split('/')[-1]
    if name == 'Path':
        return [(stamp_seconds(ps.header.stamp),
                 [ps.pose.position.x, ps.pose.position.y, ps.pose.position.z])
                for ps in msg.poses]
    if name == 'MultiDOFJointTrajectory':
        t0 = stamp_seconds(msg.header.stamp)
        rows = []
        for pt in msg.points:
            tr, q, v = pt.transforms[0].translation, pt.transforms[0].rotation, pt.velocities[0]
            tilt = math.acos(max(-1.0, min(1.0, 1 - 2 * (q.x * q.x + q.y * q.y))))
            rows.append((t0 + stamp_seconds(pt.time_from_start),
                         [tr.x, tr.y, tr.z, _yaw(q), v.linear.x, v.linear.y, v.angular.z, tilt]))
        return rows
    if name == 'Float64MultiArray':
        dims = [d.size for d in msg.layout.dim]
        a = np.asarray(msg.data, dtype=float)
        if len(dims) != 2 or a.size != dims[0] * dims[1]:
            return []
        return [(float(r[0]), list(r[1:])) for r in a.reshape(dims)]
    return []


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


def run_config(path) -> dict:
    """
    Return the run's configuration: the last ``/experiment/config`` message of the bag, parsed.

    ``{}`` when the bag has none. Reads that topic's chunks only (:func:`load_bag` reads /clock
    too, i.e. every chunk), the same mapping as ``load_bag(path).config``.
    """
    config = {}
    for m in messages(path, ['/experiment/config']):
        config = yaml.safe_load(m.msg.data) or {}
    return config


def load_bag(path, topics=None) -> RunRecord:
    """
    Load a rosbag2 directory into a RunRecord: every topic of a type it keeps, or ``topics``.

    The kept types are those of ``_FLATTEN``, the batches and the run's configuration; the
    others (images, markers, camera infos, acks) are neither kept nor deserialized.
    """
    raw = {}
    config = {}
    clock_bag, clock_sim = [], []
    wanted = None if topics is None else (set(topics) | {t + BATCH_SUFFIX for t in topics}
                                          | {'/clock', '/experiment/config'})

    def kept(topic: str, msgtype: str) -> bool:
        return (topic == '/experiment/config' or topic.endswith(BATCH_SUFFIX)
                or msgtype.split('/')[-1] in _FLATTEN)

    for m in messages(path, wanted, keep=kept):
        msg = m.msg
        if m.topic == '/experiment/config':
            config = yaml.safe_load(msg.data) or {}
            continue
        if m.topic.endswith(BATCH_SUFFIX):
            for stamp, vals in _batch_rows(msg, m.msgtype):
                raw.setdefault(m.topic, []).append((m.t_bag_ns * 1e-9, stamp, vals, None))
            continue
        vals, item = _flatten(msg, m.msgtype)
        if vals is None and item is None:
            continue
        t_bag = m.t_bag_ns
        if m.topic == '/clock':
            clock_bag.append(t_bag * 1e-9)
            clock_sim.append(vals[0])
        raw.setdefault(m.topic, []).append((t_bag * 1e-9, _stamp(msg), vals, item))
    clock_bag = np.asarray(clock_bag)
    clock_sim = np.asarray(clock_sim)

    def to_sim(t_bag):
        # the instant of the latest /clock received before it: in a multi-rate lockstep
        # /clock jumps between instants, and a message is computed at an instant, not between
        if len(clock_bag) >= 1:
            i = int(np.searchsorted(clock_bag, t_bag, side='right')) - 1
            return float(clock_sim[max(i, 0)])
        return t_bag

    series = {}
    for topic in [k for k in raw if k.endswith(BATCH_SUFFIX)]:
        raw[topic].sort(key=lambda row: row[1])
    for topic, rows in raw.items():
        t = np.array([s if s is not None and (s > 0 or topic == '/clock') else to_sim(b)
                      for b, s, _, _ in rows])
        if topic == '/clock':
            t = np.array([v[0] for _, _, v, _ in rows])
        width = max(len(v) for _, _, v, _ in rows)
        data = np.array([v if len(v) == width else [np.nan] * width for _, _, v, _ in rows],
                        dtype=float).reshape(len(rows), width)
        series[topic] = Series(t=t, data=data, ragged=[it for _, _, _, it in rows],
                               t_bag=np.array([b for b, _, _, _ in rows]))
    for topic in [k for k in series if k.endswith(BATCH_SUFFIX)]:
        series[topic[:-len(BATCH_SUFFIX)]] = series.pop(topic)
    return RunRecord(series=series, config=config)
