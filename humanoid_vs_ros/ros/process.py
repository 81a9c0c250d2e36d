"""
Process-wide settings of this package's node processes: the C allocator, OpenCV's threads, the GC.

:func:`tune_process` runs once per process before ``rclpy.init``
(:func:`humanoid_vs_ros.ros.runner.run_node`, the orchestrator, the replay) and
:func:`freeze_startup_objects` once the nodes are built. Each setting changes where memory comes
from or which thread computes, never what is computed (the bags of a run are byte-identical with
and without them). Decisions (measurements: README, Multi-rate lockstep):

* **Allocator.** glibc's ``malloc`` serves a request above its mmap threshold (128 kB at start)
  with fresh pages from ``mmap`` and unmaps them on ``free``; the threshold grows only when such
  a chunk is freed in the main arena, and free heap above ``M_TRIM_THRESHOLD`` goes back to the
  kernel. A 640 x 480 rgb8 image (0.9 MB) passes through several such buffers (the DDS sample,
  the serialized message, the Python bytes, numpy temporaries), so every image paid a page fault
  and a zeroed page per 4 kB, in each process it reached. The thresholds are fixed at
  :data:`MMAP_THRESHOLD` and :data:`TRIM_THRESHOLD` (``mallopt``), so freed buffers are reused;
  not glibc (no ``mallopt``): unchanged.
* **OpenCV on the calling thread** (``cv2.setNumThreads(1)``): the node processes share two
  cores with the renderer, and OpenCV's pool worker spent its time spinning for work.
* **Start-up objects frozen** (``gc.freeze``): the modules, the MuJoCo model and the node built
  at start-up are never garbage, yet every full collection traversed them again.
* **BLAS on the calling thread** (:func:`limit_blas_threads`; ``OPENBLAS_NUM_THREADS=1`` in the
  environment of the processes the orchestrator starts): the nodes' linear algebra is on 3 x 3
  to 6 x 6 matrices and the depth camera's point cloud, and OpenBLAS's worker threads spun
  beside it (the §5.2.2 runs: two fifths of their CPU). A value the user set is kept. The
  thread count changed no result (the obstacle detection's bytes with one and two threads are
  tested; the §5.2.2 bags are byte-identical).
"""

import ctypes
import gc
import os

#: glibc's mallopt parameters (malloc.h).
M_TRIM_THRESHOLD = -1
M_MMAP_THRESHOLD = -3
#: Requests up to this size come from the heap (glibc's largest allowed value is 32 MB).
MMAP_THRESHOLD = 16 * 1024 * 1024
#: Free heap memory kept for reuse before it is given back to the kernel.
TRIM_THRESHOLD = 512 * 1024 * 1024

_state: dict[str, bool] = {}


def tune_allocator() -> bool:
    """Fix glibc's mmap and trim thresholds (module docstring); True if glibc took them."""
    if 'allocator' not in _state:
        try:
            mallopt = ctypes.CDLL(None).mallopt
        except (OSError, AttributeError):
            _state['allocator'] = False
        else:
            mallopt.argtypes = (ctypes.c_int, ctypes.c_int)
            mallopt.restype = ctypes.c_int
            _state['allocator'] = bool(mallopt(M_MMAP_THRESHOLD, MMAP_THRESHOLD)) and bool(
                mallopt(M_TRIM_THRESHOLD, TRIM_THRESHOLD))
    return _state['allocator']


#: the environment variable OpenBLAS reads when it is loaded
BLAS_THREADS_ENV = 'OPENBLAS_NUM_THREADS'
#: OpenBLAS's thread-count setters, by build (numpy's and scipy's wheels: the scipy_ prefix)
_BLAS_SETTERS = ('scipy_openblas_set_num_threads64_', 'scipy_openblas_set_num_threads',
                 'openblas_set_num_threads64_', 'openblas_set_num_threads')


def _loaded_libraries(word: str) -> list[str]:
    """Return the files of this process's loaded shared libraries whose name holds ``word``."""
    try:
        with open('/proc/self/maps', encoding='utf-8') as f:
            paths = {line.split(None, 5)[-1].strip() for line in f if word in line.lower()}
    except OSError:
        return []
    return sorted(p for p in paths if p.startswith('/') and '.so' in os.path.basename(p))


def limit_blas_threads(env: dict | None = None) -> int:
    """
    Run every OpenBLAS loaded in this process on one thread; set ``env``'s variable for children.

    Returns how many libraries were set (0: none loaded, not Linux, or the user chose a count:
    ``OPENBLAS_NUM_THREADS`` set in this process's environment is left alone).
    """
    if os.environ.get(BLAS_THREADS_ENV):
        return 0
    if env is not None:
        env.setdefault(BLAS_THREADS_ENV, '1')
    done = 0
    for path in _loaded_libraries('openblas'):
        try:
            lib = ctypes.CDLL(path)
        except OSError:
            continue
        for name in _BLAS_SETTERS:
            setter = getattr(lib, name, None)
            if setter is not None:
                setter.argtypes = (ctypes.c_int,)
                setter(1)
                done += 1
                break
    return done


def tune_process(child_env: dict | None = None) -> None:
    """
    Apply the allocator and thread settings of the module docstring (idempotent).

    ``child_env``: the environment of the processes this one starts (BLAS thread count set).
    """
    tune_allocator()
    import cv2
    cv2.setNumThreads(1)
    limit_blas_threads(child_env)


def freeze_startup_objects() -> None:
    """Move every object alive now out of the garbage collector's generations (``gc.freeze``)."""
    gc.collect()
    gc.freeze()


def thaw_startup_objects() -> None:
    """
    Return the frozen objects to the collector and collect (the nodes of a process are gone).

    A frozen cycle is never collected, not even at exit: the in-process graph's nodes would
    outlive the interpreter's bindings (nanobind then reports ProxSuite's QP as leaked).
    """
    gc.unfreeze()
    gc.collect()
