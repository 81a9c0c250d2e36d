"""
The files of a rosbag2 directory, ROS-free: ``metadata.yaml`` and a crash-safe MCAP storage file.

:class:`McapFile` writes the MCAP format (https://mcap.dev/spec, profile ``ros2``, messages in
CDR) so that the file on disk is a complete, indexed MCAP after every :meth:`McapFile.flush`:
the data section (header, schemas, channels, then one chunk with its message indexes per flush)
is followed by a data-end record carrying the CRC-32 of the whole data section, a summary
(schemas, channels, chunk indexes, statistics, summary offsets) and the footer with the CRC of
the summary.

A flush writes in this order: the new chunk over the old data end, ``fsync``; then the new data
end, summary and footer after it, ``ftruncate``, ``fsync``. Every ``pwrite`` is checked: a write
that fails or comes back short (a full disk) raises :class:`BagWriteError`, after the previous
data end, summary and footer are written back over the chunk's start and the file is cut to its
previous size, so the file is again exactly what the previous flush left (tested on a full
tmpfs: overwriting bytes the file already has needs no free space where the file system writes
in place; a copy-on-write one may refuse it, and then the file is repaired on opening, below).

Decisions:

* Complete means: the footer, a summary whose CRC matches, a data-end record right before the
  summary and, in it, the CRC of every byte before it (:func:`mcap_complete`). A write torn
  anywhere (part of the chunk on disk, the footer too) fails one of these.
* After SIGKILL between two flushes, or a write error, the file is complete up to the last
  flush; nothing else is needed. A kill or a crash during a flush leaves an incomplete file:
  :func:`recover_mcap` (called by :func:`humanoid_vs_ros.bags.reader.open_bag`) scans the data
  section, keeps every chunk whose records and CRC are complete, rebuilds a missing message
  index from the chunk itself, cuts the rest and writes a data end, summary and footer: the file
  then holds every message up to the last complete chunk. It changes only the unreadable tail,
  and reads one record at a time (memory: the largest chunk).
* Not claimed: that a power loss keeps the last flush. The write order is the one it needs (no
  footer names data that was not fsynced first), but no power loss was tested.
* Chunks carry the CRC-32 of their uncompressed records; compression ``zstd`` (default), ``lz4``
  or none, all three read by rosbags, Foxglove and the ``mcap`` library.
* ``metadata.yaml`` (rosbag2 format 9) is written by :func:`write_metadata`, atomically (a
  temporary file, fsynced, renamed over it, then the directory fsynced), for both storages.
"""

import contextlib
from dataclasses import dataclass, field
import errno
import io
import os
from pathlib import Path
import sqlite3
import struct
import sys
from typing import Iterable
import zlib

import yaml

MAGIC = b'\x89MCAP0\r\n'
PROFILE = 'ros2'
LIBRARY = 'humanoid_vs_ros'
BAG_VERSION = 9
COMPRESSIONS = ('zstd', 'lz4', 'none')
#: rosbag2 storages the recorder writes and every tool reads
STORAGES = ('mcap', 'sqlite3')

#: libyaml's emitter when available: metadata.yaml is rewritten at every flush (every 0.5 s),
#: and the pure-Python emitter cost ~45 ms of the recorder's CPU per rewrite (same text out).
_YAML_DUMPER = getattr(yaml, 'CSafeDumper', yaml.SafeDumper)

# record opcodes of the MCAP specification
OP_HEADER, OP_FOOTER, OP_SCHEMA, OP_CHANNEL, OP_MESSAGE = 0x01, 0x02, 0x03, 0x04, 0x05
OP_CHUNK, OP_MESSAGE_INDEX, OP_CHUNK_INDEX, OP_STATISTICS = 0x06, 0x07, 0x08, 0x0B
OP_SUMMARY_OFFSET, OP_DATA_END = 0x0E, 0x0F


class McapError(ValueError):
    """An MCAP file that cannot be read or recovered (the message says why)."""


class BagWriteError(OSError):
    """
    A write to a bag's files failed (a full disk, an I/O error).

    The message names the file, its file system and the cause; the files keep what the previous
    flush wrote.
    """


def describe_filesystem(path) -> str:
    """Return where ``path`` is stored: its mount point, size and free space (one phrase)."""
    path = Path(path).resolve()
    probe = path if path.exists() else path.parent
    mount = probe
    while not os.path.ismount(mount) and mount != mount.parent:
        mount = mount.parent
    try:
        st = os.statvfs(probe)
    except OSError:
        return f'the file system mounted at {mount}'
    mb = 1e-6 * st.f_frsize
    return (f'the file system mounted at {mount} ({st.f_blocks * mb:.1f} MB, '
            f'{st.f_bavail * mb:.1f} MB free)')


def _write_error(path, what: str, exc: OSError, note: str = '') -> BagWriteError:
    """Return the BagWriteError of a failed ``what`` on ``path`` (cause ``exc``, then ``note``)."""
    cause = exc.strerror or str(exc)
    return BagWriteError(exc.errno or errno.EIO,
                         f'{what} of {path} failed on {describe_filesystem(path)}: {cause}'
                         + (f'; {note}' if note else ''))


#: os.pwrite, the one system call that writes MCAP bytes (a test makes it fail short)
_pwrite = os.pwrite


def _write_all(fd: int, data: bytes, offset: int) -> None:
    """
    Write ``data`` at ``offset`` or raise OSError: a short write is retried for the rest once.

    The retry gives the cause (ENOSPC after a short write on a full disk); a second short or
    empty write raises EIO.
    """
    view = memoryview(data)
    done = _pwrite(fd, view, offset)
    if done < len(data):
        more = _pwrite(fd, view[done:], offset + done)
        if done + more < len(data):
            raise OSError(errno.EIO, f'short write ({done + more} of {len(data)} bytes)')


def fsync_directory(path) -> None:
    """Make the entries of directory ``path`` durable (a rename, a new file)."""
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _compressor(name: str):
    """Return (mcap compression string, compress function) of ``name`` (COMPRESSIONS)."""
    if name == 'none':
        return '', bytes
    if name == 'lz4':
        import lz4.frame
        return 'lz4', lz4.frame.compress
    if name == 'zstd':
        zstd = _zstd()
        return 'zstd', lambda data: zstd.compress(data, level=1)
    raise McapError(f'compression {name!r} is not one of {list(COMPRESSIONS)}')


def _zstd():
    if sys.version_info >= (3, 14):
        from compression import zstd
    else:
        from backports import zstd
    return zstd


def _decompress(compression: str, data: bytes, size: int) -> bytes:
    """Return the records of a chunk; McapError if they cannot be decompressed."""
    if compression == '':
        return data
    try:
        if compression == 'zstd':
            return _zstd().decompress(data)
        if compression == 'lz4':
            import lz4.frame
            return lz4.frame.decompress(data)
    except Exception as exc:  # noqa: B902 - each codec has its own error type
        raise McapError(f'{compression} chunk cannot be decompressed: {exc}') from None
    raise McapError(f'unsupported chunk compression {compression!r}')


# --- primitives -----------------------------------------------------------------------------

def _str(s: str) -> bytes:
    b = s.encode()
    return struct.pack('<I', len(b)) + b


def _bytes(b: bytes) -> bytes:
    return struct.pack('<I', len(b)) + b


#: bytes of a Message record's fields before its data (channel id, sequence, two times)
_MESSAGE_HEADER = struct.calcsize('<HIQQ')


def _record(op: int, body: bytes) -> bytes:
    return struct.pack('<BQ', op, len(body)) + body


def _map_str(d: dict) -> bytes:
    body = b''.join(_str(k) + _str(v) for k, v in d.items())
    return _bytes(body)


class _Cursor:
    """A read position in a bytes object; short reads raise McapError."""

    def __init__(self, data: bytes, pos: int = 0) -> None:
        self.data, self.pos = data, pos

    def take(self, n: int) -> bytes:
        if n < 0 or self.pos + n > len(self.data):
            raise McapError(f'truncated record at offset {self.pos}')
        out = self.data[self.pos:self.pos + n]
        self.pos += n
        return out

    def u(self, fmt: str) -> int:
        return struct.unpack('<' + fmt, self.take(struct.calcsize('<' + fmt)))[0]

    def string(self) -> str:
        return self.take(self.u('I')).decode()


# --- the file ---------------------------------------------------------------------------------

@dataclass
class _Chunk:
    """What the summary says of one written chunk (a Chunk Index record's fields)."""

    start_ns: int
    end_ns: int
    offset: int
    length: int
    index_offsets: dict
    index_length: int
    compression: str
    compressed_size: int
    uncompressed_size: int


@dataclass
class _Pending:
    """The chunk being filled: its records, time range and message index entries."""

    buf: io.BytesIO = field(default_factory=io.BytesIO)
    start_ns: int = 2 ** 63 - 1
    end_ns: int = 0
    index: dict = field(default_factory=dict)   # channel id -> [(log_time, offset)]


class McapFile:
    """
    A crash-safe MCAP writer (module docstring): ``write`` buffers, ``flush`` makes it durable.

    ``compression`` one of :data:`COMPRESSIONS`; a chunk is also flushed once its records exceed
    ``chunk_size`` bytes. After a :class:`BagWriteError` the file keeps the previous flush and
    the writer keeps the unwritten messages (a later flush tries again).
    """

    def __init__(self, path, compression: str = 'zstd', chunk_size: int = 8 * 2 ** 20,
                 _recovering: bool = False) -> None:
        """Create the file at ``path`` (it must not exist) with its header and an empty tail."""
        self.path = Path(path)
        self.compression, self._compress = _compressor(compression)
        self.chunk_size = int(chunk_size)
        self.schemas: dict[int, tuple[str, str, bytes]] = {}
        self.channels: dict[int, tuple[int, str, str, dict]] = {}
        self.counts: dict[int, int] = {}
        self.start_ns, self.end_ns = 2 ** 63 - 1, 0
        self.chunks: list[_Chunk] = []
        self._pending = _Pending()
        self._top = bytearray()   # top-level records (schemas, channels) not yet on disk
        self._closed = False
        self._data_end = 0        # end of the data section on disk (where the data end goes)
        self._data_crc = 0        # CRC-32 of the bytes [0, _data_end)
        self._tail_bytes = b''    # data end, summary and footer on disk after _data_end
        self._flushed = {}        # counts of the messages on disk, per channel
        if _recovering:
            return
        try:
            self._fd = os.open(self.path, os.O_RDWR | os.O_CREAT | os.O_EXCL, 0o644)
        except OSError as exc:
            raise _write_error(self.path, 'creating', exc) from None
        self._top += MAGIC + _record(OP_HEADER, _str(PROFILE) + _str(LIBRARY))
        self.flush(force=True)
        try:
            fsync_directory(self.path.parent)
        except OSError as exc:
            raise _write_error(self.path, 'fsync of the directory', exc) from None

    # --- writing ----------------------------------------------------------------------------

    def add_schema(self, name: str, encoding: str, data: str) -> int:
        """Register a schema (``ros2msg`` text of the type); return its id."""
        sid = len(self.schemas) + 1
        self.schemas[sid] = (name, encoding, data.encode())
        self._top += self._schema_record(sid)
        return sid

    def add_channel(self, topic: str, schema_id: int, message_encoding: str = 'cdr',
                    metadata: dict | None = None) -> int:
        """Register a channel (one topic) of schema ``schema_id``; return its id."""
        if schema_id not in self.schemas:
            raise McapError(f'schema id {schema_id} unknown')
        cid = len(self.channels) + 1
        self.channels[cid] = (schema_id, topic, message_encoding, dict(metadata or {}))
        self.counts[cid] = 0
        self._top += self._channel_record(cid)
        return cid

    def write(self, channel_id: int, log_time_ns: int, data: bytes) -> None:
        """Append one message (``log_time_ns`` also its publish time) to the pending chunk."""
        p = self._pending
        seq = self.counts[channel_id]
        p.index.setdefault(channel_id, []).append((log_time_ns, p.buf.tell()))
        # the record of _record(OP_MESSAGE, header + data), written without joining the data
        p.buf.write(struct.pack('<BQHIQQ', OP_MESSAGE, _MESSAGE_HEADER + len(data), channel_id,
                                seq & 0xFFFFFFFF, log_time_ns, log_time_ns))
        p.buf.write(data)
        p.start_ns = min(p.start_ns, log_time_ns)
        p.end_ns = max(p.end_ns, log_time_ns)
        self.counts[channel_id] = seq + 1
        self.start_ns = min(self.start_ns, log_time_ns)
        self.end_ns = max(self.end_ns, log_time_ns)
        if p.buf.tell() >= self.chunk_size:
            self.flush()

    @property
    def message_count(self) -> int:
        """Return the number of messages written (flushed or not)."""
        return sum(self.counts.values())

    @property
    def flushed_count(self) -> int:
        """Return the number of messages on disk (the last successful flush)."""
        return sum(self._flushed.values())

    def flush(self, force: bool = False) -> None:
        """
        Write the pending chunk, fsync, then the new data end, summary and footer, fsync.

        Raises BagWriteError (the file is left as the previous flush left it, module docstring).
        """
        if self._closed or (not force and not self._top and not self._pending.index):
            return
        body = bytes(self._top)
        n_chunks = len(self.chunks)
        if self._pending.index:
            body += self._chunk_bytes(self._data_end + len(body))
        new_end = self._data_end + len(body)
        new_crc = zlib.crc32(body, self._data_crc)
        tail = self._tail(new_end, new_crc)
        step = 'writing a chunk'
        try:
            _write_all(self._fd, body, self._data_end)
            os.fsync(self._fd)
            step = 'writing the summary and footer'
            _write_all(self._fd, tail, new_end)
            os.ftruncate(self._fd, new_end + len(tail))
            os.fsync(self._fd)
        except OSError as exc:
            del self.chunks[n_chunks:]
            note = (f'the file keeps its previous flush ({self.flushed_count} messages)'
                    if self._restore() else
                    'the file is repaired to its last complete chunk when opened')
            raise _write_error(self.path, step, exc, note) from None
        self._data_end, self._data_crc, self._tail_bytes = new_end, new_crc, tail
        self._top = bytearray()
        self._pending = _Pending()
        self._flushed = dict(self.counts)

    def _restore(self) -> bool:
        """Write the previous tail back at the previous data end and cut; True if it held."""
        try:
            _write_all(self._fd, self._tail_bytes, self._data_end)
            os.ftruncate(self._fd, self._data_end + len(self._tail_bytes))
            os.fsync(self._fd)
        except OSError:
            return False
        return True

    def close(self) -> None:
        """
        Flush and close the file (idempotent).

        The file is closed whatever the flush does; its BagWriteError is raised after.
        """
        if self._closed:
            return
        try:
            self.flush()
        finally:
            os.close(self._fd)
            self._closed = True

    def abandon(self) -> None:
        """Close the file without writing (after a BagWriteError: it keeps the last flush)."""
        if not self._closed:
            os.close(self._fd)
            self._closed = True

    # --- records ----------------------------------------------------------------------------

    def _schema_record(self, sid: int) -> bytes:
        name, encoding, data = self.schemas[sid]
        return _record(OP_SCHEMA, struct.pack('<H', sid) + _str(name) + _str(encoding)
                       + _bytes(data))

    def _channel_record(self, cid: int) -> bytes:
        sid, topic, enc, meta = self.channels[cid]
        return _record(OP_CHANNEL, struct.pack('<HH', cid, sid) + _str(topic) + _str(enc)
                       + _map_str(meta))

    def _chunk_bytes(self, offset: int) -> bytes:
        """Return the pending chunk and its message indexes, to be written at ``offset``."""
        p = self._pending
        raw = p.buf.getvalue()
        packed = self._compress(raw)
        chunk = _record(OP_CHUNK, struct.pack('<QQQI', p.start_ns, p.end_ns, len(raw),
                                              zlib.crc32(raw)) + _str(self.compression)
                        + struct.pack('<Q', len(packed)) + packed)
        out = [chunk]
        index_offsets = {}
        pos = offset + len(chunk)
        for cid in sorted(p.index):
            rec = _message_index(cid, p.index[cid])
            index_offsets[cid] = pos
            pos += len(rec)
            out.append(rec)
        self.chunks.append(_Chunk(p.start_ns, p.end_ns, offset, len(chunk), index_offsets,
                                  pos - offset - len(chunk), self.compression, len(packed),
                                  len(raw)))
        return b''.join(out)

    def _tail(self, data_end: int, data_crc: int) -> bytes:
        """Return data end, summary and footer for a data section ending at ``data_end``."""
        out = bytearray(_record(OP_DATA_END, struct.pack('<I', data_crc)))
        summary_start = data_end + len(out)
        groups = []

        def group(op: int, records: list[bytes]) -> None:
            if records:
                groups.append((op, data_end + len(out), sum(len(r) for r in records)))
                out.extend(b''.join(records))

        group(OP_SCHEMA, [self._schema_record(s) for s in sorted(self.schemas)])
        group(OP_CHANNEL, [self._channel_record(c) for c in sorted(self.channels)])
        group(OP_CHUNK_INDEX, [_chunk_index(c) for c in self.chunks])
        counts = b''.join(struct.pack('<HQ', c, n) for c, n in sorted(self.counts.items()))
        n = self.message_count
        group(OP_STATISTICS, [_record(OP_STATISTICS, struct.pack(
            '<QHIIIIQQ', n, len(self.schemas), len(self.channels), 0, 0, len(self.chunks),
            self.start_ns if n else 0, self.end_ns if n else 0) + _bytes(counts))])
        offsets_start = data_end + len(out)
        for op, start, length in groups:
            out.extend(_record(OP_SUMMARY_OFFSET, struct.pack('<BQQ', op, start, length)))
        footer = struct.pack('<BQQQ', OP_FOOTER, 20, summary_start, offsets_start)
        crc = zlib.crc32(bytes(out[summary_start - data_end:]) + footer)
        out.extend(footer + struct.pack('<I', crc) + MAGIC)
        return bytes(out)


def _message_index(cid: int, entries: list) -> bytes:
    body = b''.join(struct.pack('<QQ', t, o) for t, o in entries)
    return _record(OP_MESSAGE_INDEX, struct.pack('<H', cid) + _bytes(body))


def _chunk_index(c: _Chunk) -> bytes:
    offsets = b''.join(struct.pack('<HQ', k, v) for k, v in sorted(c.index_offsets.items()))
    return _record(OP_CHUNK_INDEX, struct.pack('<QQQQ', c.start_ns, c.end_ns, c.offset, c.length)
                   + _bytes(offsets) + struct.pack('<Q', c.index_length) + _str(c.compression)
                   + struct.pack('<QQ', c.compressed_size, c.uncompressed_size))


# --- reading the tail, recovery -------------------------------------------------------------

_FOOTER = 37                    # footer record (29 bytes) and the closing magic
_DATA_END = 13                  # data-end record: opcode, length 4, data section CRC
#: the largest record read into memory while scanning (a chunk: ``chunk_size`` plus a message)
MAX_RECORD = 512 * 2 ** 20
_BLOCK = 2 ** 20


def _footer(fh, size: int):
    """Return (summary start, summary CRC) of a file that ends with a footer, else None."""
    if size < 2 * len(MAGIC) + _FOOTER:
        return None
    fh.seek(size - _FOOTER)
    tail = fh.read(_FOOTER)
    if tail[-8:] != MAGIC or tail[0] != OP_FOOTER or struct.unpack_from('<Q', tail, 1)[0] != 20:
        return None
    summary_start, _, crc = struct.unpack_from('<QQI', tail, 9)
    return summary_start, crc


def _crc_of(fh, start: int, end: int, crc: int = 0) -> int:
    """Return the CRC-32 of bytes [start, end) of ``fh``, read in 1 MiB blocks."""
    fh.seek(start)
    left = end - start
    while left > 0:
        block = fh.read(min(_BLOCK, left))
        if not block:
            break
        crc = zlib.crc32(block, crc)
        left -= len(block)
    return crc


def mcap_complete(path, check_data: bool = True) -> bool:
    """
    Return True if the MCAP file is complete (module docstring, decisions).

    Checks the footer, the summary CRC and the data-end record before the summary; with
    ``check_data`` also the data-section CRC in it (every byte before it is read, in 1 MiB
    blocks; a data-end CRC of 0, as older files of this package have, is not checked).
    """
    with open(path, 'rb') as fh:
        size = fh.seek(0, os.SEEK_END)
        found = _footer(fh, size)
        if found is None:
            return False
        summary_start, crc = found
        if not len(MAGIC) + _DATA_END <= summary_start <= size - _FOOTER:
            return False
        fh.seek(0)
        if fh.read(len(MAGIC)) != MAGIC:
            return False
        if crc and _crc_of(fh, summary_start, size - 12) != crc:
            return False
        fh.seek(summary_start - _DATA_END)
        data_end = fh.read(_DATA_END)
        if data_end[0] != OP_DATA_END or struct.unpack_from('<Q', data_end, 1)[0] != 4:
            return False
        data_crc = struct.unpack_from('<I', data_end, 9)[0]
        if check_data and data_crc:
            return _crc_of(fh, 0, summary_start - _DATA_END) == data_crc
    return True


@dataclass(frozen=True)
class Recovery:
    """What :func:`recover_mcap` did: chunks and messages kept, bytes cut from the tail."""

    path: str
    chunks: int
    messages: int
    cut_bytes: int
    rebuilt_index: bool


def _parse_chunk(body: _Cursor, channels: dict, schemas: dict):
    """Return (start, end, raw size, compression, compressed size, {cid: [(t, offset)]})."""
    start, end, size, crc = body.u('Q'), body.u('Q'), body.u('Q'), body.u('I')
    compression = body.string()
    packed = body.take(body.u('Q'))
    raw = _decompress(compression, packed, size)
    if len(raw) != size or (crc and zlib.crc32(raw) != crc):
        raise McapError('chunk size or CRC mismatch')
    index: dict[int, list] = {}
    cur = _Cursor(raw)
    while cur.pos < len(raw):
        op, length = cur.u('B'), cur.u('Q')
        at = cur.pos - 9
        rec = _Cursor(cur.take(length))
        if op == OP_MESSAGE:
            cid, _, log_time = rec.u('H'), rec.u('I'), rec.u('Q')
            index.setdefault(cid, []).append((log_time, at))
        elif op == OP_SCHEMA:
            sid = rec.u('H')
            schemas[sid] = (rec.string(), rec.string(), rec.take(rec.u('I')))
        elif op == OP_CHANNEL:
            _read_channel(rec, channels)
    return start, end, size, compression, len(packed), index


def _read_channel(rec: _Cursor, channels: dict) -> None:
    cid, sid = rec.u('H'), rec.u('H')
    topic, enc = rec.string(), rec.string()
    meta_c = _Cursor(rec.take(rec.u('I')))
    meta = {}
    while meta_c.pos < len(meta_c.data):
        k = meta_c.string()
        meta[k] = meta_c.string()
    channels[cid] = (sid, topic, enc, meta)


def _read_record(fh, at: int, size: int):
    """Return (opcode, the whole record's bytes) at ``at``; McapError if it is cut or too big."""
    fh.seek(at)
    head = fh.read(9)
    if len(head) < 9:
        raise McapError(f'truncated record at offset {at}')
    op, length = struct.unpack('<BQ', head)
    if length > min(MAX_RECORD, size - at - 9):
        raise McapError(f'record at offset {at} runs past the end of the file')
    return op, head + fh.read(length)


def recover_mcap(path) -> Recovery | None:
    """
    Make an MCAP file whose writer died during a flush readable again (module docstring).

    Returns None when the file is already complete, else what was kept. Raises McapError if
    the file is not an MCAP of this package's layout (no valid header), BagWriteError if the
    repaired tail cannot be written.
    """
    path = Path(path)
    if mcap_complete(path):
        return None
    with open(path, 'rb') as fh:
        size = fh.seek(0, os.SEEK_END)
        fh.seek(0)
        if fh.read(len(MAGIC)) != MAGIC:
            raise McapError(f'{path}: not an MCAP file (bad magic)')
        f, end, crc, rebuild = _scan(fh, path, size)
    extra = b''
    if rebuild is not None:
        c, index = rebuild
        c.index_offsets = {}
        for cid in sorted(index):
            c.index_offsets[cid] = end + len(extra)
            extra += _message_index(cid, index[cid])
        c.index_length = len(extra)
    for cid in f.channels:
        f.counts.setdefault(cid, 0)
    tail = f._tail(end + len(extra), zlib.crc32(extra, crc))
    try:
        fd = os.open(path, os.O_RDWR)
        try:
            _write_all(fd, extra + tail, end)
            os.ftruncate(fd, end + len(extra) + len(tail))
            os.fsync(fd)
        finally:
            os.close(fd)
    except OSError as exc:
        raise _write_error(path, 'repairing', exc) from None
    return Recovery(str(path), len(f.chunks), f.message_count, size - end,
                    rebuild is not None)


def _scan(fh, path: Path, size: int):
    """
    Scan the data section record by record; return (file, good end, its CRC, rebuild).

    ``rebuild`` is (chunk, its message index entries) when the chunk is whole but its indexes
    are not, else None.
    """
    f = McapFile(path, compression='none', _recovering=True)
    at = len(MAGIC)
    crc = zlib.crc32(MAGIC)
    good_end, good_crc = at, crc
    rebuild = None
    while at < size:
        try:
            op, rec = _read_record(fh, at, size)
            body = _Cursor(rec, 9)
            if op == OP_HEADER and at == len(MAGIC):
                if body.string() != PROFILE:
                    raise McapError(f'{path}: profile is not {PROFILE!r}')
            elif op == OP_SCHEMA:
                sid = body.u('H')
                f.schemas[sid] = (body.string(), body.string(), body.take(body.u('I')))
            elif op == OP_CHANNEL:
                _read_channel(body, f.channels)
            elif op == OP_CHUNK:
                start, end, raw_size, comp, packed_n, index = _parse_chunk(
                    body, f.channels, f.schemas)
                chunk_end = at + len(rec)
                crc = zlib.crc32(rec, crc)
                offsets, pos, intact = {}, chunk_end, True
                for cid in sorted(index):       # the message indexes the writer put after it
                    expected = _message_index(cid, index[cid])
                    fh.seek(pos)
                    if fh.read(len(expected)) != expected:
                        intact = False
                        break
                    offsets[cid] = pos
                    pos += len(expected)
                    crc = zlib.crc32(expected, crc)
                f.chunks.append(_Chunk(start, end, at, len(rec), offsets, pos - chunk_end, comp,
                                       packed_n, raw_size))
                _count(f, index)
                if not intact:                  # cut here and write them anew
                    return f, chunk_end, zlib.crc32(rec, good_crc), (f.chunks[-1], index)
                at = pos
                good_end, good_crc = at, crc
                continue
            elif op == OP_DATA_END:
                break
            else:       # a message index without its chunk, zeros of a hole, another record
                raise McapError(f'unexpected record (opcode {op:#04x}) at offset {at}')
        except (McapError, struct.error, UnicodeDecodeError, RuntimeError, OSError,
                ValueError) as exc:
            if at <= len(MAGIC):
                raise McapError(f'{path}: no valid MCAP header ({exc})') from None
            break
        at += len(rec)
        crc = zlib.crc32(rec, crc)
        good_end, good_crc = at, crc
    return f, good_end, good_crc, rebuild


def _count(f: McapFile, index: dict) -> None:
    """Add a recovered chunk's messages to the file's statistics."""
    for cid, entries in index.items():
        f.counts[cid] = f.counts.get(cid, 0) + len(entries)
        f.start_ns = min(f.start_ns, min(t for t, _ in entries))
        f.end_ns = max(f.end_ns, max(t for t, _ in entries))


def mcap_summary(path) -> tuple[dict[str, int], int, int]:
    """
    Return ({topic: message count}, first, last log time ns) of a complete MCAP file.

    Reads the summary from the end of the file (footer, summary CRC; not the data section).
    """
    with open(path, 'rb') as fh:
        size = fh.seek(0, os.SEEK_END)
        found = _footer(fh, size)
        if found is None or not len(MAGIC) <= found[0] <= size - _FOOTER:
            raise McapError(f'{path}: incomplete MCAP (no footer)')
        summary_start, crc = found
        fh.seek(summary_start)
        data = fh.read(size - _FOOTER - summary_start)
        footer_fields = fh.read(_FOOTER - 12)
    if crc and zlib.crc32(data + footer_fields) != crc:
        raise McapError(f'{path}: incomplete MCAP (summary CRC mismatch)')
    cur = _Cursor(data)
    channels: dict = {}
    counts: dict[int, int] = {}
    first = last = 0
    while cur.pos < len(data):
        op, length = cur.u('B'), cur.u('Q')
        body = _Cursor(cur.take(length))
        if op == OP_CHANNEL:
            _read_channel(body, channels)
        elif op == OP_STATISTICS:
            first, last = struct.unpack_from('<QQ', body.take(struct.calcsize('<QHIIIIQQ')), 26)
            cm = _Cursor(body.take(body.u('I')))
            while cm.pos < len(cm.data):
                cid = cm.u('H')
                counts[cid] = cm.u('Q')
        elif op == OP_SUMMARY_OFFSET:
            break
    return {ch[1]: counts.get(cid, 0) for cid, ch in channels.items()}, first, last


# --- metadata.yaml ----------------------------------------------------------------------------

def _metadata_info(storage: str, files: list, rows: list, start: int, duration: int,
                   count: int) -> dict:
    """Return the rosbag2 v9 ``rosbag2_bagfile_information`` mapping (write_metadata's rows)."""
    return {'rosbag2_bagfile_information': {
        'version': BAG_VERSION,
        'storage_identifier': storage,
        'relative_file_paths': files,
        'duration': {'nanoseconds': duration},
        'starting_time': {'nanoseconds_since_epoch': start},
        'message_count': count,
        'topics_with_message_count': [
            {'topic_metadata': {'name': name, 'type': msgtype, 'serialization_format': 'cdr',
                                'offered_qos_profiles': [], 'type_description_hash': digest},
             'message_count': n}
            for name, msgtype, digest, n in rows],
        'compression_format': '',
        'compression_mode': '',
        'files': [{'path': name, 'starting_time': {'nanoseconds_since_epoch': start},
                   'duration': {'nanoseconds': duration}, 'message_count': count}
                  for name in files[:1]],
        'custom_data': None,
        'ros_distro': 'rosbags',
    }}


def _dump(info: dict) -> str:
    return yaml.dump(info, Dumper=_YAML_DUMPER, sort_keys=False)


#: first of the placeholder integers of a metadata template (one per number that changes)
_SLOT0 = 7_351_946_023_150_000_000
_templates: dict = {}


def metadata_text(storage: str, files: list, rows: list, start: int, duration: int) -> str:
    """
    Return metadata.yaml's text: YAML's own dump of :func:`_metadata_info`, byte for byte.

    Decision: a recorder rewrites metadata.yaml at every flush with new numbers only, so the
    dump is made once per set of topics and files with placeholder integers in the numbers'
    places, which are then replaced (YAML writes an int as ``str(int)``); a template whose
    placeholders do not each occur once is not used (the text is dumped).
    """
    key = (storage, tuple(files), tuple(tuple(r[:3]) for r in rows))
    if key not in _templates:
        if len(_templates) >= 64:
            _templates.clear()
        slots = [_SLOT0 + k for k in range(3 + len(rows))]   # start, duration, count, rows
        rows_s = [(*r[:3], slots[3 + k]) for k, r in enumerate(rows)]
        info = _metadata_info(storage, files, rows_s, *slots[:3])
        _templates[key] = _split_template(_dump(info), slots, len(files[:1]))
    pieces = _templates[key]
    count = sum(r[3] for r in rows)
    if pieces is None:
        return _dump(_metadata_info(storage, files, rows, start, duration, count))
    values = [str(int(v)) for v in (start, duration, count, *(r[3] for r in rows))]
    out = [pieces[0]]
    for slot, literal in pieces[1:]:
        out.append(values[slot])
        out.append(literal)
    return ''.join(out)


def _split_template(text: str, slots: list, nfiles: int):
    """Return [literal, (slot, literal), ...] of a dumped template (None if ambiguous)."""
    where = []
    for k, v in enumerate(slots):
        token = str(v)
        # start, duration and count are also in each file's entry
        if text.count(token) != (1 + nfiles if k < 3 else 1):
            return None
        i = text.find(token)
        while i >= 0:
            where.append((i, k, len(token)))
            i = text.find(token, i + 1)
    where.sort()
    pieces = [text[:where[0][0]] if where else text]
    for n, (i, k, length) in enumerate(where):
        end = where[n + 1][0] if n + 1 < len(where) else len(text)
        pieces.append((k, text[i + length:end]))
    return pieces


def write_metadata(bag_dir, storage: str, files: Iterable[str],
                   topics: Iterable[tuple[str, str, str, int]], start_ns: int,
                   duration_ns: int) -> None:
    """
    Write ``bag_dir/metadata.yaml`` (rosbag2 v9) atomically; BagWriteError if it cannot.

    A temporary file is written (every write checked), fsynced and renamed over it, then the
    directory is fsynced so the rename is durable too.

    ``storage`` ``mcap`` or ``sqlite3``; ``files`` the storage file names; ``topics`` rows of
    (name, type, RIHS01 type hash, message count).
    """
    files = list(files)
    rows = list(topics)
    count = sum(r[3] for r in rows)
    start = start_ns if count else 0
    duration = max(0, duration_ns) if count else 0
    text = metadata_text(storage, files, rows, start, duration).encode('utf-8')
    bag_dir = Path(bag_dir)
    tmp = bag_dir / 'metadata.yaml.tmp'
    step = 'writing'
    try:
        fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
        try:
            _write_all(fd, text, 0)
            os.fsync(fd)
        finally:
            os.close(fd)
        step = 'renaming'
        os.replace(tmp, bag_dir / 'metadata.yaml')
        step = 'fsync of the directory after renaming'
        fsync_directory(bag_dir)
    except OSError as exc:
        if step == 'writing':
            with contextlib.suppress(OSError):
                tmp.unlink()
        raise _write_error(bag_dir / 'metadata.yaml', step, exc,
                           'metadata.yaml keeps its previous version') from None


def recover_bag(bag_dir) -> list[Recovery]:
    """
    Recover every incomplete MCAP file of a rosbag2 directory and make metadata.yaml agree.

    A kill between a flush's storage write (MCAP chunk, sqlite3 commit) and its metadata.yaml
    leaves counts that lag the file; they are rewritten from the files' statistics. Returns the
    MCAP recoveries (empty when every file was complete).
    """
    bag_dir = Path(bag_dir)
    meta_path = bag_dir / 'metadata.yaml'
    if not meta_path.exists():
        return []
    meta = (yaml.safe_load(meta_path.read_text(encoding='utf-8')) or {}).get(
        'rosbag2_bagfile_information', {})
    storage = meta.get('storage_identifier')
    if storage not in STORAGES:
        return []
    files = [name for name in meta.get('relative_file_paths', []) if (bag_dir / name).exists()]
    done = []
    if storage == 'mcap':
        done = [r for r in (recover_mcap(bag_dir / name) for name in files) if r is not None]
    summary = mcap_summary if storage == 'mcap' else sqlite_summary
    counts: dict[str, int] = {}
    first, last = 2 ** 63 - 1, 0
    for name in files:
        per_topic, t0, t1 = summary(bag_dir / name)
        if sum(per_topic.values()):
            first, last = min(first, t0), max(last, t1)
        for topic, n in per_topic.items():
            counts[topic] = counts.get(topic, 0) + n
    topics = meta.get('topics_with_message_count', [])
    if done or any(counts.get(t['topic_metadata']['name'], 0) != t.get('message_count')
                   for t in topics):
        rows = [(t['topic_metadata']['name'], t['topic_metadata']['type'],
                 t['topic_metadata'].get('type_description_hash', ''),
                 counts.get(t['topic_metadata']['name'], 0)) for t in topics]
        write_metadata(bag_dir, storage, files, rows, first, last - first)
    return done


def sqlite_summary(path) -> tuple[dict[str, int], int, int]:
    """
    Return (messages per topic, first, last timestamp in ns) of a rosbag2 sqlite3 file.

    Read as rosbags reads it (``immutable=1``: the database file without its write-ahead log).
    """
    conn = sqlite3.connect(f'file:{Path(path)}?immutable=1', uri=True)
    try:
        rows = conn.execute('SELECT topics.name, COUNT(messages.id), MIN(messages.timestamp), '
                            'MAX(messages.timestamp) FROM topics LEFT JOIN messages '
                            'ON messages.topic_id = topics.id GROUP BY topics.id').fetchall()
    finally:
        conn.close()
    counts = {name: n for name, n, _, _ in rows}
    stamps = [(t0, t1) for _, n, t0, t1 in rows if n]
    if not stamps:
        return counts, 0, 0
    return counts, min(t0 for t0, _ in stamps), max(t1 for _, t1 in stamps)
