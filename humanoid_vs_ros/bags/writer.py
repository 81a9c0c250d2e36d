"""
Crash-safe rosbag2 writing: MCAP (default) or sqlite3 storage, format v9.

:class:`CrashSafeBagWriter` registers every topic at open (message definitions from the
``Stores.ROS2_JAZZY`` typestore of ``rosbags``) and :meth:`CrashSafeBagWriter.flush` (called
every ``flush_period`` seconds) makes everything received so far durable and rewrites
``metadata.yaml`` atomically (a temporary file, renamed over it, then the directory fsynced).
Tested (``test/ros/test_ros_bag.py``, ``test/analysis/test_bag_files.py``): after SIGKILL of the
recorder, and after a write that fails on a full disk, the directory is a readable bag holding
every message up to the last flush; a clean stop (Ctrl-C, SIGTERM) flushes and closes with
everything received. Not tested: a power loss (the writes are ordered for it, see
:mod:`humanoid_vs_ros.bags.files`).

* ``mcap`` (what Jazzy's ``ros2 bag`` writes by default and Foxglove opens):
  :class:`~humanoid_vs_ros.bags.files.McapFile`, one compressed chunk and a new summary
  and footer per flush; a kill during a flush is repaired when the bag is opened
  (:func:`~humanoid_vs_ros.bags.files.recover_mcap`).
* ``sqlite3``: ``rosbags.rosbag2.Writer`` with the database in write-ahead logging; a flush
  commits and checkpoints the log into the database file, which readers open immutable.

A write that fails (a full disk) raises
:class:`~humanoid_vs_ros.bags.files.BagWriteError` naming the file and its file system;
the writer is then :attr:`~CrashSafeBagWriter.failed`: it writes nothing more and
:meth:`~CrashSafeBagWriter.close` only closes the files, which keep the last flush. The recorder
node (:mod:`humanoid_vs_ros.nodes.recorder`) writes with it.
"""

import contextlib
import errno
import os
from pathlib import Path
import sqlite3
from typing import Iterable

from humanoid_vs_ros.bags.files import BagWriteError, COMPRESSIONS, describe_filesystem
from humanoid_vs_ros.bags.files import McapFile, STORAGES, write_metadata
from humanoid_vs_ros.errors import InvalidParameterError
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import get_typestore, Stores


def parse_topic(entry: str) -> tuple[str, str]:
    """Split ``'/name:pkg/msg/Type'`` into (name, type); raise InvalidParameterError otherwise."""
    name, sep, msgtype = entry.partition(':')
    parts = msgtype.split('/')
    if not sep or not name.startswith('/') or len(parts) != 3 or parts[1] != 'msg':
        raise InvalidParameterError(
            f'topic entry {entry!r} must look like "/topic_name:package/msg/Type"')
    return name, msgtype


class CrashSafeBagWriter:
    """A rosbag2 (MCAP or sqlite3, v9) writer whose directory stays readable (module docstring)."""

    def __init__(self, path: str | os.PathLike, topics: Iterable[tuple[str, str]],
                 storage: str = 'mcap', compression: str = 'zstd') -> None:
        """
        Create the bag at ``path`` (must not exist) with the (topic, type) connections.

        ``storage`` one of :data:`STORAGES`; ``compression`` (MCAP chunks) one of
        :data:`~humanoid_vs_ros.bags.files.COMPRESSIONS`.
        """
        if storage not in STORAGES:
            raise InvalidParameterError(f'storage {storage!r} is not one of {list(STORAGES)}')
        if compression not in COMPRESSIONS:
            raise InvalidParameterError(f'compression {compression!r} is not one of '
                                        f'{list(COMPRESSIONS)}')
        self.path = Path(path)
        self.storage = storage
        self._typestore = get_typestore(Stores.ROS2_JAZZY)
        topics = list(topics)
        seen = set()
        for topic, msgtype in topics:
            if topic in seen:
                raise InvalidParameterError(f'topic {topic!r} listed twice')
            seen.add(topic)
            if msgtype not in self._typestore.types:
                raise InvalidParameterError(f'message type {msgtype!r} unknown to rosbags '
                                            f'typestore ROS2_JAZZY')
        if self.path.exists():
            raise InvalidParameterError(f'bag directory {self.path} exists already')
        self._connections = {}
        self.received = 0
        self.flushed = 0
        self._closed = False
        #: the BagWriteError that stopped the writer (None while it writes)
        self.failed: BagWriteError | None = None
        if storage == 'mcap':
            self._open_mcap(topics, compression)
        else:
            self._open_sqlite(topics)
        self.flush()

    def _open_mcap(self, topics, compression: str) -> None:
        self.path.mkdir(parents=True)
        self._file_name = f'{self.path.name}_0.mcap'
        self._mcap = McapFile(self.path / self._file_name, compression=compression)
        schemas = {}
        self._rows = []
        for topic, msgtype in topics:
            if msgtype not in schemas:
                text, _ = self._typestore.generate_msgdef(msgtype, ros_version=2)
                encoding = 'ros2idl' if text.startswith('=' * 80 + '\nIDL: ') else 'ros2msg'
                schemas[msgtype] = self._mcap.add_schema(msgtype, encoding, text)
            cid = self._mcap.add_channel(topic, schemas[msgtype], 'cdr',
                                         {'offered_qos_profiles': ''})
            self._connections[topic] = cid
            self._rows.append((topic, msgtype, self._typestore.hash_rihs01(msgtype), cid))

    def _open_sqlite(self, topics) -> None:
        self._writer = Writer(self.path, version=9, storage_plugin=StoragePlugin.SQLITE3)
        self._writer.open()
        storage = self._writer.storage
        self._conn: sqlite3.Connection = storage.conn
        self._conn.commit()
        self._conn.execute('PRAGMA journal_mode=WAL')
        self._conn.execute('PRAGMA synchronous=NORMAL')
        self._file_name = storage.path.name
        for topic, msgtype in topics:
            self._connections[topic] = self._writer.add_connection(
                topic, msgtype, typestore=self._typestore)

    @property
    def topics(self) -> list[str]:
        """Return the registered topic names."""
        return list(self._connections)

    def write(self, topic: str, timestamp_ns: int, data: bytes) -> None:
        """
        Append one serialized message (CDR bytes) received at ``timestamp_ns``.

        Raises BagWriteError when a full chunk cannot be written (and after a failure).
        """
        self._check_writable()
        self.received += 1
        with self._storage_errors('writing a message'):
            if self.storage == 'mcap':
                self._mcap.write(self._connections[topic], int(timestamp_ns), data)
            else:
                self._writer.write(self._connections[topic], int(timestamp_ns), data)

    def flush(self) -> None:
        """
        Make every message received so far durable and rewrite metadata.yaml.

        Raises BagWriteError (the files keep the previous flush; the writer stops writing).
        """
        if self._closed:
            return
        self._check_writable()
        with self._storage_errors('flushing'):
            if self.storage == 'mcap':
                self._mcap.flush()
            else:
                self._conn.commit()
                self._conn.execute('PRAGMA wal_checkpoint(TRUNCATE)')
            self._write_metadata()
        self.flushed = self.received

    def _check_writable(self) -> None:
        if self.failed is not None:
            raise BagWriteError(self.failed.errno,
                                f'bag writer stopped: {self.failed.strerror}')

    @contextlib.contextmanager
    def _storage_errors(self, what: str):
        """Turn a storage error into BagWriteError and stop the writer (:attr:`failed`)."""
        try:
            yield
        except BagWriteError as exc:
            self.failed = exc
            raise
        except (OSError, sqlite3.Error) as exc:
            cause = getattr(exc, 'strerror', None) or str(exc)
            self.failed = BagWriteError(getattr(exc, 'errno', None) or errno.EIO,
                                        f'{what} {self.path} failed on '
                                        f'{describe_filesystem(self.path)}: {cause}')
            raise self.failed from None

    def _write_metadata(self) -> None:
        if self.storage == 'mcap':
            m = self._mcap
            rows = [(t, ty, digest, m.counts[cid]) for t, ty, digest, cid in self._rows]
            start, end = m.start_ns, m.end_ns
        else:
            w = self._writer
            rows = [(c.topic, c.msgtype, c.digest, w.counts[c.id]) for c in w.connections]
            start, end = w.min_timestamp, w.max_timestamp
        write_metadata(self.path, self.storage, [self._file_name], rows, start, end - start)

    def close(self) -> None:
        """
        Flush everything and close the bag normally (idempotent).

        After a failure (:attr:`failed`) only the files are closed: they keep the last flush.
        """
        if self._closed:
            return
        if self.failed is not None:
            self._closed = True
            if self.storage == 'mcap':
                self._mcap.abandon()
            else:
                with contextlib.suppress(sqlite3.Error, OSError):
                    self._conn.rollback()
                    self._conn.close()
            return
        try:
            with self._storage_errors('closing'):
                if self.storage == 'mcap':
                    self._mcap.close()
                    self._write_metadata()
                else:
                    self._conn.commit()
                    self._conn.execute('PRAGMA wal_checkpoint(TRUNCATE)')
                    self._conn.execute('PRAGMA journal_mode=DELETE')
                    self._writer.close()
            self.flushed = self.received
        finally:
            self._closed = True
