"""How many of numba's threads FIRE's chunked segment may use (``I_CHUNKS`` = 2; jamkit.constants.THREADS_MIN_N).

The chunks decide the bits, the threads only the speed: a relaxation gives the same result on 1 thread as
on 2 (tests/test_threads.py). So the count can follow the machine: all of numba's threads when the
relaxation runs alone, one while another computation of this process runs beside it (a background job,
:class:`jamkit.runs.background.Background`; the job itself gets all of them once its caller only waits
for it) and in an ensemble's worker (several worker processes already share the cores). Two parallel
regions that compete for the same cores wait for each other at every step: an oversubscribed two-chunk
kernel measured 1.5-144x slower than the serial one (benchmarks/README.md, issue 27).
"""

from __future__ import annotations

import contextlib
import ctypes
import functools
import os
import threading
from collections.abc import Iterator

import numba
import numpy as np

__all__ = ["beside", "layer_guard", "one_thread", "release_idle_threads", "segment_threads", "usable_cores",
           "use_segment_threads", "waiting"]

_lock = threading.Lock()
_workqueue_lock = threading.Lock()
_beside = 0  # computations running on other threads of this process (inside beside())
_waiting = 0  # callers blocked until such a computation is done (inside waiting())
_local = threading.local()  # .one: one numba thread here; .job: this thread runs a beside() block


@contextlib.contextmanager
def one_thread() -> Iterator[None]:
    """Relaxations in this thread use one numba thread inside the block (an ensemble's worker)."""
    before = getattr(_local, "one", False)
    _local.one = True
    try:
        yield
    finally:
        _local.one = before


@contextlib.contextmanager
def beside() -> Iterator[None]:
    """The block runs beside the caller's work (on its own thread): while it runs, every other thread's
    relaxations use one numba thread, and so do its own until a caller waits for it (:func:`waiting`)."""
    global _beside
    with _lock:
        _beside += 1
    before = getattr(_local, "job", False)
    _local.job = True
    try:
        yield
    finally:
        _local.job = before
        with _lock:
            _beside -= 1


@contextlib.contextmanager
def waiting() -> Iterator[None]:
    """The caller blocks until a :func:`beside` block ends (``Background.result``): meanwhile that
    block's relaxations may use every thread, since nothing else computes; the caller's own idle OpenMP
    threads are handed back first (:func:`release_idle_threads`)."""
    global _waiting
    release_idle_threads()
    with _lock:
        _waiting += 1
    try:
        yield
    finally:
        with _lock:
            _waiting -= 1


@functools.cache
def usable_cores() -> int:
    """The cores this process may run on (its affinity mask; the machine's count off Linux)."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


def segment_threads() -> int:
    """The numba threads a chunked segment started now in this thread may use: 1 inside
    :func:`one_thread`; in a :func:`beside` block 1 until a caller waits for it; elsewhere 1 while such a
    block runs; else all of them (``NUMBA_NUM_THREADS``, at most the cores this process may run on:
    numba counts the machine's)."""
    if getattr(_local, "one", False):
        return 1
    if getattr(_local, "job", False):
        if _waiting == 0:
            return 1
    elif _beside > 0:
        return 1
    return max(1, min(numba.config.NUMBA_NUM_THREADS, usable_cores()))


def use_segment_threads() -> int:
    """Set this thread's numba thread count to :func:`segment_threads` (numba's count is per thread) and
    return it."""
    n = segment_threads()
    if numba.get_num_threads() != n:
        numba.set_num_threads(n)
    return n


@numba.njit(cache=True, parallel=True)
def _touch(x):
    # The smallest parallel region: numba loads its threading layer at the first one.
    for i in numba.prange(x.shape[0]):
        x[i] = i


@functools.cache
def _layer() -> str:
    _touch(np.zeros(2))
    return numba.threading_layer()


@functools.cache
def _gomp_pause():
    # GNU libgomp's omp_pause_resource_all (OpenMP 5.0), where numba's layer runs on it and it is loaded
    # already (RTLD_NOLOAD: never a second OpenMP runtime in the process); else None.
    if _layer() != "omp":
        return None
    try:
        gomp = ctypes.CDLL("libgomp.so.1", mode=os.RTLD_NOLOAD | os.RTLD_LAZY)
    except (OSError, AttributeError):  # not loaded (another OpenMP runtime), or not Linux
        return None
    pause = getattr(gomp, "omp_pause_resource_all", None)
    if pause is not None:
        pause.argtypes, pause.restype = [ctypes.c_int], ctypes.c_int
    return pause


def release_idle_threads() -> None:
    """Free this thread's pool of OpenMP threads (``omp_pause_resource_all(omp_pause_soft)``; its next
    parallel region starts a new pool). Why: libgomp cuts every waiting thread's busy-wait from 300 000
    spins to 100 once it manages more threads than the process has cores, and each thread that has run a
    parallel region keeps a pool. So a background job's chunked segment, started after the main thread's,
    put its threads to sleep between every two parallel regions: 1.8x the main thread's time for one
    relaxation of 20000 disks (benchmarks/threads.py). Nothing where the layer is not GNU OpenMP."""
    pause = _gomp_pause()
    if pause is not None:
        pause(1)  # omp_pause_soft; fails (nonzero, ignored) inside a parallel region, where nothing is idle


def layer_guard():
    """A lock to hold around a chunked segment where numba's threading layer is ``workqueue``, which
    aborts the process when two threads launch parallel regions at once (tbb and omp are thread-safe:
    there, a context that does nothing)."""
    return _workqueue_lock if _layer() == "workqueue" else contextlib.nullcontext()
