"""
Process-wide settings of the node processes (``ros.process``), checked by what the kernel counts.

The allocator: the tracker's contrast normalization of a 640 x 480 frame (several 1.2 MB float
temporaries alive at once) costs a page fault per 4 kB page of them on every frame when glibc
maps them afresh, and none once freed buffers are reused; the count is the process's minor page
faults (``getrusage``), an independent measure. Each case runs in a fresh interpreter, so one
setting cannot leak into the other.
"""

import json
import subprocess
import sys

import pytest

_PROBE = """
import gc, json, resource, sys
import numpy as np
from humanoid_vs_ros.ros import process
from humanoid_vs_ros.vision.checks import local_normalize
tuned = process.tune_allocator() if sys.argv[1] == 'tuned' else None
def faults():
    return resource.getrusage(resource.RUSAGE_SELF).ru_minflt
gray = np.random.default_rng(0).integers(0, 256, (480, 640), dtype=np.uint8)
local_normalize(gray)                        # first use: its pages fault in either way
before = faults()
for _ in range(FRAMES):
    local_normalize(gray)
out = {'tuned': tuned, 'faults': faults() - before}
if sys.argv[1] == 'tuned':
    import cv2
    process.tune_process()
    process.freeze_startup_objects()
    out.update(cv2_threads=cv2.getNumThreads(), frozen=gc.get_freeze_count())
print(json.dumps(out))
"""


FRAMES = 10


def _probe(mode: str) -> dict:
    out = subprocess.run([sys.executable, '-c', _PROBE.replace('FRAMES', str(FRAMES)), mode],
                         capture_output=True, text=True, check=True, timeout=120)
    return json.loads(out.stdout.strip().splitlines()[-1])


@pytest.mark.skipif(not sys.platform.startswith('linux'), reason='glibc mallopt')
def test_large_buffers_are_reused_instead_of_faulted_in_again():
    frame = 480 * 640 * 4 // 4096            # pages of one float32 temporary of the frame
    plain, tuned = _probe('plain'), _probe('tuned')
    assert plain['faults'] >= FRAMES * frame, plain       # glibc's default: mapped afresh
    assert tuned['tuned'] is True
    assert tuned['faults'] < 0.05 * FRAMES * frame, tuned  # reused from the heap
    assert tuned['cv2_threads'] == 1                      # OpenCV on the calling thread
    assert tuned['frozen'] > 1000                         # start-up objects out of the GC
