"""The MCAP storage file: read by rosbags and the reference mcap reader, recovered after faults."""

import contextlib
import errno
import io
import os
from pathlib import Path
import shutil

from humanoid_vs_ros.bags import files as bag_files
from humanoid_vs_ros.bags.files import BagWriteError, mcap_complete, McapError, McapFile
from humanoid_vs_ros.bags.files import recover_mcap
from humanoid_vs_ros.bags.files import write_metadata
from humanoid_vs_ros.bags.reader import messages
import numpy as np
import pytest
from rosbags.typesys import get_typestore, Stores

TS = get_typestore(Stores.ROS2_JAZZY)
HEADER = 'std_msgs/msg/Header'


def _header(i: int) -> bytes:
    Header, Time = TS.types[HEADER], TS.types['builtin_interfaces/msg/Time']
    return TS.serialize_cdr(Header(stamp=Time(sec=i, nanosec=0), frame_id=str(i)), HEADER)


def _bag(path: Path, flushes: int, per_flush: int, compression: str = 'zstd'):
    """Write a one-topic bag with ``flushes`` flushes; return (file, snapshots after each)."""
    path.mkdir()
    f = McapFile(path / 'bag_0.mcap', compression=compression)
    text, _ = TS.generate_msgdef(HEADER, ros_version=2)
    cid = f.add_channel('/a', f.add_schema(HEADER, 'ros2msg', text), 'cdr',
                        {'offered_qos_profiles': ''})
    snaps = []
    n = 0
    for _ in range(flushes):
        data_end = f._data_end
        for _ in range(per_flush):
            f.write(cid, 1_000_000 * n, _header(n))
            n += 1
        f.flush()
        snaps.append((data_end, (path / 'bag_0.mcap').read_bytes(), n))
    write_metadata(path, 'mcap', ['bag_0.mcap'], [('/a', HEADER, TS.hash_rihs01(HEADER), n)],
                   0, 1_000_000 * (n - 1))
    f.close()
    return path / 'bag_0.mcap', snaps


def _frames(path) -> list[int]:
    with contextlib.redirect_stderr(io.StringIO()):
        return [int(m.msg.frame_id) for m in messages(path)]


@pytest.mark.parametrize('compression', ['zstd', 'lz4', 'none'])
def test_every_message_comes_back_through_rosbags_and_the_reference_reader(
        tmp_path, compression):
    mcap_reader = pytest.importorskip('mcap.reader')
    fpath, _ = _bag(tmp_path / 'bag', flushes=3, per_flush=40, compression=compression)
    assert mcap_complete(fpath)
    assert _frames(tmp_path / 'bag') == list(range(120))       # the rosbag2 directory
    assert _frames(fpath) == list(range(120))                   # the bare .mcap file
    with open(fpath, 'rb') as fh:
        reader = mcap_reader.make_reader(fh, validate_crcs=True)
        summary = reader.get_summary()
        assert summary.statistics.message_count == 120
        assert len(summary.chunk_indexes) == 3
        got = [(ch.topic, m.log_time, TS.deserialize_cdr(m.data, HEADER).frame_id)
               for _, ch, m in reader.iter_messages()]
    assert got == [('/a', 1_000_000 * i, str(i)) for i in range(120)]


def test_a_flush_killed_part_way_leaves_a_recoverable_prefix(tmp_path):
    """A partial last write, over the old tail or truncated, recovers to a prefix."""
    fpath, snaps = _bag(tmp_path / 'bag', flushes=3, per_flush=30)
    (_, before, n_before), (data_end, after, n_after) = snaps[1], snaps[2]
    assert after[:data_end] == before[:data_end]     # a flush writes nothing before its data end
    size = len(after) - data_end
    # inside the chunk's record header and fields, then spread over its body and the summary
    offsets = sorted({1, 8, 9, 17, 45} | {int(k) for k in np.linspace(60, size - 1, 8)})
    for k in offsets:
        for over_old_tail in (True, False):
            d = tmp_path / f'k{k}_{over_old_tail}'
            shutil.copytree(tmp_path / 'bag', d)
            if over_old_tail:      # the new bytes over the old summary, the rest of it left
                data = bytearray(before)
                data[data_end:data_end + k] = after[data_end:data_end + k]
            else:                  # the file cut where the write stopped
                data = after[:data_end + k]
            (d / 'bag_0.mcap').write_bytes(bytes(data))
            frames = _frames(d)
            assert frames == list(range(len(frames))), k
            assert len(frames) in (n_before, n_after), (k, len(frames))


def test_recovery_rebuilds_a_lost_message_index_and_fixes_the_metadata(tmp_path):
    fpath, snaps = _bag(tmp_path / 'bag', flushes=2, per_flush=25)
    data_end, after, n = snaps[1]
    chunk_len = int.from_bytes(after[data_end + 1:data_end + 9], 'little') + 9
    fpath.write_bytes(after[:data_end + chunk_len + 3])   # chunk complete, its index cut
    r = recover_mcap(fpath)
    assert r.rebuilt_index and r.messages == 50 and r.chunks == 2
    assert mcap_complete(fpath) and recover_mcap(fpath) is None
    assert _frames(tmp_path / 'bag') == list(range(50))


def test_metadata_counts_lagging_the_file_are_rewritten(tmp_path):
    _bag(tmp_path / 'bag', flushes=2, per_flush=10)
    write_metadata(tmp_path / 'bag', 'mcap', ['bag_0.mcap'],
                   [('/a', HEADER, TS.hash_rihs01(HEADER), 10)], 0, 0)   # as before a flush
    from rosbags.rosbag2 import Reader
    _frames(tmp_path / 'bag')
    with Reader(tmp_path / 'bag') as reader:
        assert {c.topic: c.msgcount for c in reader.connections} == {'/a': 20}


def test_sqlite3_metadata_counts_lagging_the_database_are_rewritten(tmp_path):
    """A kill between a flush's commit and its metadata.yaml: counts from the database."""
    from rosbags.rosbag2 import Reader, StoragePlugin, Writer
    bag = tmp_path / 'bag'
    with Writer(bag, version=9, storage_plugin=StoragePlugin.SQLITE3) as writer:
        conn = writer.add_connection('/a', HEADER, typestore=TS)
        for i in range(20):
            writer.write(conn, 1_000_000 * i, _header(i))
    db = next(bag.glob('*.db3')).name
    write_metadata(bag, 'sqlite3', [db], [('/a', HEADER, TS.hash_rihs01(HEADER), 10)], 0, 0)
    with Reader(bag) as reader:
        assert {c.topic: c.msgcount for c in reader.connections} == {'/a': 10}
    assert _frames(bag) == list(range(20))
    with Reader(bag) as reader:
        assert {c.topic: c.msgcount for c in reader.connections} == {'/a': 20}
        assert reader.duration == 19_000_000 + 1


def test_a_file_that_is_not_mcap_is_refused_by_name(tmp_path):
    p = tmp_path / 'x.mcap'
    p.write_bytes(b'not an mcap file at all, just text' * 3)
    with pytest.raises(McapError, match='not an MCAP file'):
        recover_mcap(p)


# --- the write protocol: checked writes, torn writes, a full disk, a large file -------------

def _reference(path) -> list:
    """Read an MCAP file with the ``mcap`` library, every CRC checked; return the frame ids."""
    from mcap.reader import make_reader
    from mcap.stream_reader import StreamReader
    with open(path, 'rb') as fh:            # data-section and chunk CRCs, record by record
        for _ in StreamReader(fh, validate_crcs=True).records:
            pass
    with open(path, 'rb') as fh:            # through the summary's chunk indexes
        reader = make_reader(fh, validate_crcs=True)
        return [int(TS.deserialize_cdr(m.data, HEADER).frame_id)
                for _, _, m in reader.iter_messages()]


def _boundaries(data: bytes) -> int:
    """Return where the data section of a complete file ends (its data-end record)."""
    return int.from_bytes(data[-37 + 9:-37 + 17], 'little') - 13


def _paged(new: bytes, old: bytes, start: int, stop: int, keep) -> bytes:
    """Return ``old`` with the 4 KiB pages of ``new`` in [start, stop) written where keep(i)."""
    out = bytearray(old) + bytes(max(0, len(new) - len(old)))
    for i, p in enumerate(range(start, stop, 4096)):
        if keep(i):
            q = min(p + 4096, stop)
            out[p:q] = new[p:q]
    return bytes(out[:max(len(old), stop)])


def _torn_states(before: bytes, after: bytes, old_end: int) -> list:
    """
    Return the files a flush can leave when its writes are torn, and one it must not.

    Phase 1 writes the chunk over the old tail (fsync), phase 2 the tail after it; a torn write
    lands a prefix, or only some of its pages (the others keep the old bytes, or read as zeros
    beyond the old size). ``forbidden``: the whole new tail on disk over a chunk with a page
    missing, which the fsync between the phases rules out: the data CRC must reject it.
    """
    new_end = _boundaries(after)
    states = []
    span = new_end - old_end
    for k in sorted({1, 9, 13, 40} | {int(x) for x in np.linspace(60, span - 1, 7)}):
        states.append((f'chunk prefix {k}', _paged(after, before, old_end, old_end + k,
                                                   lambda i: True)))
    for name, keep in (('chunk even pages', lambda i: i % 2 == 0),
                       ('chunk odd pages', lambda i: i % 2 == 1),
                       ('chunk last page only', lambda i, n=-(-span // 4096): i == n - 1)):
        states.append((name, _paged(after, before, old_end, new_end, keep)))
    phase1 = _paged(after, before, old_end, new_end, lambda i: True)
    tail = len(after) - new_end
    for k in sorted({1, 13, 37} | {int(x) for x in np.linspace(20, tail - 1, 6)}):
        states.append((f'tail prefix {k}', _paged(after, phase1, new_end, new_end + k,
                                                  lambda i: True)))
    states.append(('tail without its first page', _paged(after, phase1, new_end, len(after),
                                                         lambda i: i > 0)))
    missing = bytearray(after)
    page = old_end + ((span // 2) // 4096) * 4096
    missing[page:page + 4096] = bytes(4096)[:len(missing[page:page + 4096])]
    states.append(('forbidden: chunk page zero under a new footer', bytes(missing)))
    return states


def test_torn_writes_at_sampled_offsets_never_pass_as_complete_and_recover_to_a_flush(
        tmp_path):
    fpath, snaps = _bag(tmp_path / 'bag', flushes=3, per_flush=400, compression='none')
    (_, before, n_before), (old_end, after, n_after) = snaps[1], snaps[2]
    assert old_end == _boundaries(before) and len(after) - old_end > 3 * 4096
    outcome = []
    for i, (name, data) in enumerate(_torn_states(before, after, old_end)):
        d = tmp_path / f's{i}'
        shutil.copytree(tmp_path / 'bag', d)
        (d / 'bag_0.mcap').write_bytes(data)
        if mcap_complete(d / 'bag_0.mcap'):
            assert data in (before, after), name
        if name.startswith('forbidden'):    # the summary is intact: only the data CRC sees it
            assert mcap_complete(d / 'bag_0.mcap', check_data=False), name
            assert not mcap_complete(d / 'bag_0.mcap'), name
        frames = _frames(d)                           # rosbags, after the repair on opening
        outcome.append(len(frames))
        assert frames == list(range(len(frames))), name
        assert len(frames) in (n_before, n_after), (name, len(frames))
        if name.startswith('forbidden'):
            assert len(frames) == n_before, name      # the damaged chunk is cut
        assert mcap_complete(d / 'bag_0.mcap'), name
        assert _reference(d / 'bag_0.mcap') == frames, name
    assert outcome.count(n_after) >= 2 and outcome.count(n_before) >= 10, outcome


class _FullDisk:
    """
    Stand in for os.pwrite on a disk with ``budget`` free bytes.

    Overwriting bytes the file has is free, growing it takes space; when none is left, a short
    write, then ENOSPC (as Linux does).
    """

    def __init__(self, budget: int) -> None:
        self.budget = budget

    def __call__(self, fd, data, offset):
        size = os.fstat(fd).st_size
        room = max(0, size - offset) + self.budget
        if room <= 0:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        n = min(len(data), room)
        written = os.pwrite(fd, bytes(data[:n]), offset)
        self.budget -= max(0, offset + written - max(size, offset))
        return written


@pytest.mark.parametrize('where', ['chunk', 'boundary', 'tail'])
def test_a_short_write_on_a_full_disk_keeps_the_previous_file(tmp_path, monkeypatch, where):
    f = McapFile(tmp_path / 'again.mcap', compression='none')
    cid = f.add_channel('/a', f.add_schema(HEADER, 'ros2msg',
                                           TS.generate_msgdef(HEADER, ros_version=2)[0]),
                        'cdr', {'offered_qos_profiles': ''})
    for n in range(400):
        f.write(cid, 1_000_000 * n, _header(n))
        if n in (199, 399):
            f.flush()
    kept = (tmp_path / 'again.mcap').read_bytes()
    assert _reference(tmp_path / 'again.mcap') == list(range(400))
    for n in range(400, 600):
        f.write(cid, 1_000_000 * n, _header(n))
    chunk = len(f._chunk_bytes(0))                # the next chunk's size (then forgotten)
    f.chunks.pop()
    budget = {'chunk': chunk // 2, 'boundary': chunk, 'tail': chunk + 50}[where]
    monkeypatch.setattr(bag_files, '_pwrite', _FullDisk(budget))
    with pytest.raises(BagWriteError) as exc:
        f.flush()
    assert exc.value.errno == errno.ENOSPC and 'No space left on device' in str(exc.value)
    assert 'on the file system mounted at' in str(exc.value)
    assert 'keeps its previous flush (400 messages)' in str(exc.value)
    assert (tmp_path / 'again.mcap').read_bytes() == kept     # byte for byte
    assert mcap_complete(tmp_path / 'again.mcap')
    assert _reference(tmp_path / 'again.mcap') == list(range(400))
    monkeypatch.setattr(bag_files, '_pwrite', os.pwrite)     # space again: nothing was lost
    f.close()
    assert mcap_complete(tmp_path / 'again.mcap')
    assert _reference(tmp_path / 'again.mcap') == list(range(600))


def test_a_real_full_file_system_stops_the_writer_with_the_last_flush_readable(
        tmp_path, small_filesystem):
    """A 1 MB tmpfs: the bag fills it; the error names it; rosbags and mcap read the flushes."""
    from humanoid_vs_ros.bags.writer import CrashSafeBagWriter
    from rosbags.rosbag2 import Reader
    fs = small_filesystem('1m')
    bag = CrashSafeBagWriter(fs / 'bag', [('/a', HEADER)], compression='zstd')
    rng = np.random.default_rng(3)
    Header, Time = TS.types[HEADER], TS.types['builtin_interfaces/msg/Time']
    n = 0
    with pytest.raises(BagWriteError) as exc:
        for _ in range(1000):
            for _ in range(20):     # incompressible: ~2 kB each
                frame = f'{n}:' + rng.bytes(1000).hex()
                bag.write('/a', 1_000_000 * n, TS.serialize_cdr(
                    Header(stamp=Time(sec=n, nanosec=0), frame_id=frame), HEADER))
                n += 1
            bag.flush()
    assert exc.value.errno == errno.ENOSPC
    assert f'mounted at {fs}' in str(exc.value) and 'No space left on device' in str(exc.value)
    assert bag.failed is exc.value
    with pytest.raises(BagWriteError, match='stopped'):
        bag.write('/a', 0, b'')
    bag.close()                                     # closes the files, writes nothing
    on_disk = bag._mcap.flushed_count
    assert bag.flushed <= on_disk < n
    mcap_path = fs / 'bag' / 'bag_0.mcap'
    assert mcap_complete(mcap_path)                 # as written: no repair needed
    assert not (fs / 'bag' / 'metadata.yaml.tmp').exists()
    from mcap.reader import make_reader
    from mcap.stream_reader import StreamReader
    with open(mcap_path, 'rb') as fh:
        for _ in StreamReader(fh, validate_crcs=True).records:
            pass
    with open(mcap_path, 'rb') as fh:
        ids = [TS.deserialize_cdr(m.data, HEADER).frame_id.split(':')[0]
               for _, _, m in make_reader(fh, validate_crcs=True).iter_messages()]
    assert ids == [str(i) for i in range(on_disk)]
    with Reader(fs / 'bag') as reader:              # rosbags, straight from the directory
        got = [TS.deserialize_cdr(raw, HEADER).frame_id.split(':')[0]
               for _, _, raw in reader.messages()]
    assert got == ids


_MEASURE = r"""
from humanoid_vs_ros.bags.files import mcap_complete, mcap_summary
from humanoid_vs_ros.bags.reader import recover, topic_counts
import json, sys, tracemalloc


def status(key):
    # kB; VmHWM is this process's peak resident set (ru_maxrss would include the parent's)
    with open('/proc/self/status') as fh:
        return next(int(line.split()[1]) for line in fh if line.startswith(key + ':'))


path = sys.argv[1]
base = status('VmRSS')          # resident now, after the imports
tracemalloc.start()
out = {'complete_before': mcap_complete(path + '/bag_0.mcap')}
out['recovered'] = [r.messages for r in recover(path)]
out['counts'] = topic_counts(path)                          # rosbags opens it
out['summary'] = mcap_summary(path + '/bag_0.mcap')[0]
out['python_peak_mb'] = tracemalloc.get_traced_memory()[1] / 1e6
out['rss_growth_mb'] = (status('VmHWM') - base) / 1e3
print(json.dumps(out))
"""


def _measure(bag_dir: Path) -> dict:
    import json
    import subprocess
    import sys
    run = subprocess.run([sys.executable, '-c', _MEASURE, str(bag_dir)], capture_output=True,
                         text=True, timeout=900)
    assert run.returncode == 0, run.stderr[-3000:]
    return json.loads(run.stdout.strip().splitlines()[-1])


def test_a_300_mb_bag_is_opened_and_repaired_with_bounded_memory(tmp_path):
    """Open (check, summary, rosbags) and repair a 300 MB bag: memory is a chunk, not a file."""
    from mcap.reader import make_reader
    d = tmp_path / 'big'
    d.mkdir()
    f = McapFile(d / 'bag_0.mcap', compression='none')
    cid = f.add_channel('/a', f.add_schema(HEADER, 'ros2msg',
                                           TS.generate_msgdef(HEADER, ros_version=2)[0]),
                        'cdr', {'offered_qos_profiles': ''})
    Header, Time = TS.types[HEADER], TS.types['builtin_interfaces/msg/Time']
    pad = np.random.default_rng(0).bytes(32_000).hex()      # 64 kB, incompressible
    n = 4700
    for i in range(n):          # a chunk every 8 MiB (McapFile.chunk_size)
        f.write(cid, 1_000_000 * i, TS.serialize_cdr(
            Header(stamp=Time(sec=i, nanosec=0), frame_id=f'{i}:{pad}'), HEADER))
    f.close()
    write_metadata(d, 'mcap', ['bag_0.mcap'], [('/a', HEADER, TS.hash_rihs01(HEADER), n)],
                   0, 1_000_000 * (n - 1))
    size = (d / 'bag_0.mcap').stat().st_size
    assert size > 300e6
    whole = _measure(d)
    assert whole['complete_before'] and whole['recovered'] == []
    assert whole['counts'] == {'/a': n} and whole['summary'] == {'/a': n}
    # a few chunks of 8 MiB at most in memory, against a 300 MB file
    assert whole['python_peak_mb'] < 40, whole
    assert whole['rss_growth_mb'] < 100, whole       # peak resident set over the start
    with open(d / 'bag_0.mcap', 'rb') as fh:    # the first message of the last chunk
        last = make_reader(fh).get_summary().chunk_indexes[-1]
    kept = last.message_start_time // 1_000_000
    assert 0 < kept < n and last.chunk_length > 200_000
    # the same file cut inside its last chunk (a flush killed): repaired record by record
    with open(d / 'bag_0.mcap', 'r+b') as fh:
        fh.truncate(size - 200_000)
    cut = _measure(d)
    assert not cut['complete_before'] and cut['recovered'] == [kept]
    assert cut['counts'] == {'/a': kept} and cut['summary'] == {'/a': kept}
    assert cut['python_peak_mb'] < 40, cut
    assert cut['rss_growth_mb'] < 100, cut
    with open(d / 'bag_0.mcap', 'rb') as fh:
        reader = make_reader(fh, validate_crcs=True)
        ids = [int(TS.deserialize_cdr(m.data, HEADER).frame_id.split(':')[0])
               for _, _, m in reader.iter_messages()]
    assert ids == list(range(kept))


def test_metadata_text_is_yamls_own_dump():
    """The metadata.yaml of each flush (a template with the numbers replaced) equals yaml.dump."""
    import random

    import yaml
    rng = random.Random(7)
    digest = TS.hash_rihs01(HEADER)
    names = [f'/topic_{k}' for k in range(12)]
    slot_digits = str(bag_files._SLOT0 + 5)           # a name holding a placeholder: dumped
    for trial, extra in enumerate(([], [(f'/x{slot_digits}', HEADER, digest)])):
        for _ in range(40):
            rows = [(t, HEADER, digest, rng.choice((0, 1, rng.randrange(10 ** 12))))
                    for t in names] + [(*e, 3) for e in extra]
            start, duration = rng.randrange(2 ** 63), rng.randrange(10 ** 13)
            files = ['bag_0.mcap']
            text = bag_files.metadata_text('mcap', files, rows, start, duration)
            expected = bag_files._metadata_info('mcap', files, rows, start, duration,
                                                sum(r[3] for r in rows))
            ref = yaml.dump(expected, Dumper=yaml.SafeDumper, sort_keys=False)
            assert text == ref
            info = yaml.safe_load(text)['rosbag2_bagfile_information']
            assert info['message_count'] == sum(r[3] for r in rows)
            assert [t['message_count'] for t in info['topics_with_message_count']] == \
                [r[3] for r in rows]
            assert info['starting_time']['nanoseconds_since_epoch'] == start
