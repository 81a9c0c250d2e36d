"""
Process-wide settings of the node processes (``ros.process``), checked by what the kernel counts.

The allocator: the tracker's contrast normalization of a 640 x 480 frame (several 1.2 MB float
temporaries alive at once) costs a page fault per 4 kB page of them on every frame when glibc
maps them afresh, and none once freed buffers are reused; the count is the process's minor page
faults (``getrusage``), an independent measure. Each case runs in a fresh interpreter, so one
setting cannot leak into the other.
"""

import json
import os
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


_BLAS_PROBE = """
import ctypes, json, os, sys
import numpy as np
from humanoid_vs_ros.ros import process
from humanoid_vs_ros.testing import synthetic as sy
from humanoid_vs_ros.vision.obstacle_depth import DepthObstacleParams, detect_obstacle
env = {}
count = process.limit_blas_threads(env) if sys.argv[1] == 'limit' else None
threads = []
for path in process._loaded_libraries('openblas'):
    lib = ctypes.CDLL(path)
    for name in ('scipy_openblas_get_num_threads64_', 'openblas_get_num_threads'):
        if hasattr(lib, name):
            threads.append(getattr(lib, name)())
            break
K = sy.camera_matrix(640, 480, sy.DEPTH_CAMERA.hfov)
T = sy.depth_camera_pose(height=0.52, pitch_down=np.deg2rad(20.0))
D = sy.render_depth(K, (640, 480), T, [sy.Cylinder(0.9, 0.0, 0.05, 0.44)],
                    [sy.Wall((-1.0, 0.0), -3.0)])
D = D + np.random.default_rng(1).normal(0.0, 0.005, D.shape).astype(np.float32)
obs = detect_obstacle(D, K, T, DepthObstacleParams(floor_method='ransac'))
print(json.dumps({'count': count, 'env': env, 'threads': threads,
                  'obs': [obs.status.name, obs.distance_m.hex(), obs.position_base.tobytes().hex(),
                          obs.height_m.hex(), obs.width_m.hex()]}))
"""


def _blas_probe(mode: str, threads: str | None) -> dict:
    env = {k: v for k, v in os.environ.items() if k != 'OPENBLAS_NUM_THREADS'}
    if threads is not None:
        env['OPENBLAS_NUM_THREADS'] = threads
    out = subprocess.run([sys.executable, '-c', _BLAS_PROBE, mode], env=env, check=True,
                         capture_output=True, text=True, timeout=300)
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_blas_runs_on_one_thread_and_the_obstacle_detection_is_the_same_bytes():
    two = _blas_probe('default', '2')
    assert two['threads'] and set(two['threads']) == {2}        # OpenBLAS as loaded
    limited = _blas_probe('limit', None)
    assert limited['count'] >= 1 and set(limited['threads']) == {1}
    assert limited['env'] == {'OPENBLAS_NUM_THREADS': '1'}        # for the child processes
    chosen = _blas_probe('limit', '2')                           # the user's value is kept
    assert chosen['count'] == 0 and chosen['env'] == {} and set(chosen['threads']) == {2}
    assert limited['obs'][0] == 'VISIBLE'
    assert limited['obs'] == two['obs'] == chosen['obs']
