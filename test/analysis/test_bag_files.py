"""The MCAP storage file: read by rosbags and the reference mcap reader, recovered after faults."""

import contextlib
import io
from pathlib import Path
import shutil

from humanoid_vs_ros.analysis.bag import messages
from humanoid_vs_ros.analysis.bag_files import mcap_complete, McapError, McapFile, recover_mcap
from humanoid_vs_ros.analysis.bag_files import write_metadata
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
