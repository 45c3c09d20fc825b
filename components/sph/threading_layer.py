"""The threading layer numba's parallel SPH kernels run on: TBB where it loads, else OpenMP
with passive waiting.

A step has about 20 parallel regions (numba ``prange`` loops), each ending on a barrier.
numba splits a region into one chunk per thread. Under OpenMP (libgomp) every thread
runs its own chunk, so a region ends only when the slowest thread does. Under TBB an idle
thread takes a chunk no one has started, so the calling thread runs both chunks when its
partner is asleep or descheduled. Measured with ``benchmarks/bench_threads.py`` on the
2-core box (dam break, 6.8 k and 23.6 k particles; docs/results.md, section 5):

* idle box, 2 threads: TBB 2.5 / 7.6 ms per step; OpenMP passive 4.4 / 9.7 ms (no faster
  than 1 thread at 6.8 k: each region wakes a sleeping vCPU); OpenMP spinning 2.6 / 8.1-9.2;
* beside one busy process: TBB 3.6 / 16.2 ms, passive 3.9 / 14.7, while spinning OpenMP
  (GOMP_SPINCOUNT 10 000) takes 10.9 / 35.2 ms: spinning holds the core the partner needs.

The ``tbb`` wheel (a dependency on x86-64) puts ``libtbb.so.12`` in the environment's
``lib/``, which the dynamic loader does not search; :func:`preload_tbb` loads it by path
so that numba's TBB pool links against it. numba then picks TBB first (its default
order: tbb, omp, workqueue). A process that will run one numba thread (NUMBA_NUM_THREADS=1,
as the tests and each MPI rank by default) stays on OpenMP. A user's
``NUMBA_THREADING_LAYER`` is left as it is. For OpenMP, ``OMP_WAIT_POLICY=passive`` is
set unless the user set it (it must be set before libgomp starts, i.e. before the first
parallel kernel runs).
"""

from __future__ import annotations

import ctypes
import os

_TBB_NAMES = ("libtbb.so.12", "libtbb.12.dylib", "tbb12.dll")


def tbb_library() -> str | None:
    """Path of the TBB runtime the ``tbb`` distribution installed, or None."""
    from importlib import metadata

    try:
        files = metadata.files("tbb") or []
    except metadata.PackageNotFoundError:  # not installed: the OpenMP fallback
        return None
    for f in files:
        if f.name in _TBB_NAMES:
            path = str(f.locate())
            if os.path.exists(path):
                return os.path.realpath(path)
    return None


def preload_tbb() -> bool:
    """Load the TBB runtime into this process (global symbols); True when it loaded."""
    path = tbb_library()
    if path is None:
        return False
    try:
        ctypes.CDLL(path, mode=ctypes.RTLD_GLOBAL)
    except OSError:
        return False
    return True


def planned_threads() -> int:
    """The numba threads this process will start with: NUMBA_NUM_THREADS, else the CPUs
    it may run on (numba's own default)."""
    try:
        return max(1, int(os.environ["NUMBA_NUM_THREADS"]))
    except (KeyError, ValueError):
        return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") \
            else (os.cpu_count() or 1)


def configure() -> None:
    """Before the first parallel kernel: OpenMP waits passively; with more than one thread
    TBB is made loadable (on one thread OpenMP's regions cost less: 2.8 against 4.0 ms
    per step at 6.8 k particles, bench_threads.json)."""
    os.environ.setdefault("OMP_WAIT_POLICY", "passive")
    layer = os.environ.get("NUMBA_THREADING_LAYER", "default").lower()
    if layer == "tbb" or (layer in ("default", "safe", "threadsafe")
                          and planned_threads() > 1):
        preload_tbb()
