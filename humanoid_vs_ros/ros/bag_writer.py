"""
Crash-safe rosbag2 writing with the ``rosbags`` library (sqlite3 storage, format v9).

:class:`CrashSafeBagWriter` wraps ``rosbags.rosbag2.Writer``: every topic is registered at open
(message definitions from the ``Stores.ROS2_JAZZY`` typestore), the sqlite database is switched
to write-ahead logging, and :meth:`CrashSafeBagWriter.flush` (called every ``flush_period``
seconds) commits, checkpoints the log into the database file and rewrites ``metadata.yaml``
atomically (write to a temporary file, then rename). So at any moment the directory on disk is
a complete, readable bag holding every message up to the last flush, whatever happens to the
process afterwards (SIGKILL, segfault, power to the process cut): the database file is only
changed by checkpoints and readers open it immutable. A clean stop (Ctrl-C, SIGTERM) flushes and
closes normally with everything received.

The recorder node (:mod:`humanoid_vs_ros.nodes.recorder`) writes with it.
"""

import importlib
import os
from pathlib import Path
import sqlite3
from typing import Iterable

from humanoid_vs_ros.errors import InvalidParameterError
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import get_typestore, Stores
import yaml

BAG_VERSION = 9

#: libyaml's emitter when available: metadata.yaml is rewritten at every flush (every 0.5 s),
#: and the pure-Python emitter cost ~45 ms of the recorder's CPU per rewrite (same text out).
_YAML_DUMPER = getattr(yaml, 'CSafeDumper', yaml.SafeDumper)


def parse_topic(entry: str) -> tuple[str, str]:
    """Split ``'/name:pkg/msg/Type'`` into (name, type); raise InvalidParameterError otherwise."""
    name, sep, msgtype = entry.partition(':')
    parts = msgtype.split('/')
    if not sep or not name.startswith('/') or len(parts) != 3 or parts[1] != 'msg':
        raise InvalidParameterError(
            f'topic entry {entry!r} must look like "/topic_name:package/msg/Type"')
    return name, msgtype


def message_class(msgtype: str):
    """Return the rclpy message class of ``'pkg/msg/Type'`` (raise if not importable)."""
    pkg, _, name = msgtype.split('/')
    try:
        return getattr(importlib.import_module(f'{pkg}.msg'), name)
    except (ImportError, AttributeError):
        raise InvalidParameterError(f'message type {msgtype!r} is not installed') from None


class CrashSafeBagWriter:
    """A rosbag2 (sqlite3, v9) writer whose directory stays readable after any process fault."""

    def __init__(self, path: str | os.PathLike, topics: Iterable[tuple[str, str]]) -> None:
        """Create the bag at ``path`` (must not exist) with the (topic, type) connections."""
        self.path = Path(path)
        self._typestore = get_typestore(Stores.ROS2_JAZZY)
        self._writer = Writer(self.path, version=BAG_VERSION,
                              storage_plugin=StoragePlugin.SQLITE3)
        self._writer.open()
        storage = self._writer.storage
        self._conn: sqlite3.Connection = storage.conn
        self._conn.commit()
        self._conn.execute('PRAGMA journal_mode=WAL')
        self._conn.execute('PRAGMA synchronous=NORMAL')
        self._db_name = storage.path.name
        self._connections = {}
        for topic, msgtype in topics:
            if topic in self._connections:
                raise InvalidParameterError(f'topic {topic!r} listed twice')
            if msgtype not in self._typestore.types:
                raise InvalidParameterError(f'message type {msgtype!r} unknown to rosbags '
                                            f'typestore ROS2_JAZZY')
            self._connections[topic] = self._writer.add_connection(
                topic, msgtype, typestore=self._typestore)
        self.received = 0
        self.flushed = 0
        self._closed = False
        self.flush()

    @property
    def topics(self) -> list[str]:
        """Return the registered topic names."""
        return list(self._connections)

    def write(self, topic: str, timestamp_ns: int, data: bytes) -> None:
        """Append one serialized message (CDR bytes) received at ``timestamp_ns``."""
        self._writer.write(self._connections[topic], int(timestamp_ns), data)
        self.received += 1

    def flush(self) -> None:
        """Commit, checkpoint the WAL into the database file and rewrite metadata.yaml."""
        if self._closed:
            return
        self._conn.commit()
        self._conn.execute('PRAGMA wal_checkpoint(TRUNCATE)')
        self._write_metadata()
        self.flushed = self.received

    def _write_metadata(self) -> None:
        w = self._writer
        count = sum(w.counts.values())
        start = w.min_timestamp if count else 0
        duration = max(0, w.max_timestamp - w.min_timestamp) if count else 0
        info = {
            'version': BAG_VERSION,
            'storage_identifier': 'sqlite3',
            'relative_file_paths': [self._db_name],
            'duration': {'nanoseconds': duration},
            'starting_time': {'nanoseconds_since_epoch': start},
            'message_count': count,
            'topics_with_message_count': [
                {'topic_metadata': {'name': c.topic, 'type': c.msgtype,
                                    'serialization_format': 'cdr',
                                    'offered_qos_profiles': [],
                                    'type_description_hash': c.digest},
                 'message_count': w.counts[c.id]}
                for c in w.connections],
            'compression_format': '',
            'compression_mode': '',
            'files': [{'path': self._db_name,
                       'starting_time': {'nanoseconds_since_epoch': start},
                       'duration': {'nanoseconds': duration},
                       'message_count': count}],
            'custom_data': None,
            'ros_distro': 'rosbags',
        }
        tmp = self.path / 'metadata.yaml.tmp'
        with open(tmp, 'w', encoding='utf-8') as fh:
            yaml.dump({'rosbag2_bagfile_information': info}, fh, Dumper=_YAML_DUMPER,
                      sort_keys=False)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, self.path / 'metadata.yaml')

    def close(self) -> None:
        """Flush everything and close the bag normally (idempotent)."""
        if self._closed:
            return
        self._conn.commit()
        self._conn.execute('PRAGMA wal_checkpoint(TRUNCATE)')
        self._conn.execute('PRAGMA journal_mode=DELETE')
        self._writer.close()
        self.flushed = self.received
        self._closed = True
