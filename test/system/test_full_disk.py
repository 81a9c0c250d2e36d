"""
``hvs-experiment`` with its output on a file system that fills up mid-run (a real tmpfs).

The run must not pass for a success: a clear error naming the file system, a non-zero exit,
``metrics.json`` saying which node failed, and a bag that rosbags and the ``mcap`` library (every
CRC checked) both read, as written, up to the recorder's last flush.
"""

import json
import re
import subprocess
import sys

from humanoid_vs_ros.bags.files import mcap_complete
from humanoid_vs_ros.tools.experiment.orchestrator import EXIT_NODE_DIED

SHORT = 's51_ibvs_eye_in_hand_short'   # 4 s with images: ~15 MB of MCAP


def test_a_full_disk_ends_the_run_with_an_error_and_a_readable_bag(small_filesystem):
    from mcap.reader import make_reader
    from mcap.stream_reader import StreamReader
    from rosbags.rosbag2 import Reader
    fs = small_filesystem('8m')
    out = fs / 'run'
    run = subprocess.run([sys.executable, '-m', 'humanoid_vs_ros.tools.experiment', SHORT,
                          '--out', str(out)], capture_output=True, text=True, timeout=1800)
    said = run.stdout + run.stderr
    assert run.returncode == EXIT_NODE_DIED, said[-4000:]
    last = run.stdout.strip().splitlines()[-1]
    assert last.startswith('[hvs-experiment] node_died (recorder'), last
    assert 'No space left on device' in last and f'file system mounted at {fs}' in last, last
    assert 'finished' not in last
    metrics = json.loads((out / 'metrics.json').read_text())
    assert metrics['status'] == 'node_died'
    assert [f['node'] for f in metrics['node_failures']] == ['recorder']
    assert 'No space left on device' in metrics['node_failures'][0]['reason']
    # the recorder says how many messages the bag holds: its last flush
    log = (out / 'logs' / 'recorder.log').read_text()
    kept = int(re.search(r'\[FATAL\] recording stopped: .*\((\d+) of \d+ messages received',
                         log).group(1))
    mcap_path = out / 'bag' / 'bag_0.mcap'
    assert mcap_complete(mcap_path)                 # as written: no repair was needed
    with open(mcap_path, 'rb') as fh:
        for _ in StreamReader(fh, validate_crcs=True).records:
            pass
    with open(mcap_path, 'rb') as fh:
        ref = [(c.topic, m.log_time) for _, c, m in make_reader(
            fh, validate_crcs=True).iter_messages(log_time_order=False)]
    with Reader(out / 'bag') as reader:
        got = [(c.topic, t) for c, t, _ in reader.messages()]
    # both readers hold every message of the last flush the recorder reports; a chunk written
    # by size after it may be in the file too (a loaded machine: more messages per flush)
    assert len(got) >= kept > 500 and len(ref) >= kept
    assert set(got) <= set(ref)
    assert metrics['sim_duration_s'] > 1.0          # the run was recorded up to the failure
