"""Both cores in FIRE's compiled segment: two chunks of disks on numba's threads (jamkit.kernels.numba_fast:
``chunk_split``, ``_frictionless_chunked``, ``_kick_chunked``, ``_mix_drift_chunked``; jamkit.kernels.threads).

Tolerances. The chunked force kernel is held to the NumPy reference (bincount sums, an implementation of
its own) at tests/test_kernels.py's 1e-12 of the largest net force, for the reason given there: the
chunks change only the order in which a disk's terms are added (its cross terms last), which moves the
result by round-off of the same size. The kick's sums are two partial sums added, within N dof eps of the
sum of |terms| of the serial one; the drift is element by element the serial arithmetic and a max of two
maxima, so it is the same bits.

Defects caught: a cross term dropped or added twice (a disk's force off by a contact force), a chunk that
writes the other chunk's disks or misses its own walls, a split taken where the list is not sorted, and
results that depend on the number of threads.
"""

from __future__ import annotations

import threading

import numba
import numpy as np
import pytest
from conftest import DETERMINISTIC, call_kernel, near_static_start, random_scene
from hypothesis import given, settings
from hypothesis import strategies as st

import jamkit
from jamkit import constants as C
from jamkit import scenarios
from jamkit.kernels import kernel_params, numba_fast, numpy_ref, threads
from jamkit.neighbors import near_wall, verlet_pairs

REL = 1e-12


def _sorted(pairs: np.ndarray) -> np.ndarray:
    pairs = np.sort(pairs, axis=1)
    return np.ascontiguousarray(pairs[np.lexsort((pairs[:, 1], pairs[:, 0]))], dtype=np.int64)


def _chunked(s: dict, pairs: np.ndarray, use_vel: bool):
    n = s["pos"].shape[0]
    start = numba_fast.chunk_split(pairs, n)
    assert start >= 0
    cross_j, cross_f = np.empty(start, np.int64), np.empty((start, 2))
    return numba_fast._frictionless_chunked(s["pos"], s["vel"] if use_vel else s["pos"], use_vel, s["radii"],
                                            s["masses"], pairs, s["near"], s["params"], start, cross_j, cross_f)


@settings(max_examples=60, **DETERMINISTIC)
@given(seed=st.integers(0, 2**31 - 1), n=st.integers(2, 80), periodic=st.booleans(), damped=st.booleans())
def test_chunked_forces_equal_the_reference(seed, n, periodic, damped):
    """Random order of the disks: about half the pairs cross from chunk 0 to chunk 1."""
    s = random_scene(seed, n, periodic, False, damped)
    s["pairs"] = _sorted(s["pairs"])
    ref = call_kernel(numpy_ref, s)
    force, stats = _chunked(s, s["pairs"], s["packing"].law.damped)
    scale = max(float(np.abs(ref["force"]).max()), 1e-300)
    assert float(np.abs(force - ref["force"]).max()) <= REL * scale
    assert stats[2] == ref["stats"][2], "number of contacts"
    for k in (0, 1, 3):
        assert stats[k] == pytest.approx(ref["stats"][k], rel=REL, abs=1e-300)


@settings(max_examples=60, **DETERMINISTIC)
@given(seed=st.integers(0, 2**31 - 1), n=st.integers(2, 80), periodic=st.booleans(), damped=st.booleans())
def test_chunked_frictional_forces_equal_the_reference(seed, n, periodic, damped):
    """Forces, torques / r, the pairs' and the walls' new springs and the stats, disks in random order."""
    s = random_scene(seed, n, periodic, True, damped)
    s["pairs"] = _sorted(s["pairs"])
    ref = call_kernel(numpy_ref, s)
    start = numba_fast.chunk_split(s["pairs"], n)
    assert start >= 0
    force, springs, wall_springs, stats = numba_fast._frictional_chunked(
        s["pos"], s["vel"], s["dq"], s["radii"], s["masses"], s["pairs"], s["near"], s["springs"], s["wall_springs"],
        s["params"], start, np.empty(start, np.int64), np.empty((start, 3)))
    scale = max(float(np.abs(ref["force"]).max()), 1e-300)
    assert float(np.abs(force - ref["force"]).max()) <= REL * scale
    zscale = max(np.abs(ref["springs"]).max(initial=0), np.abs(ref["wall_springs"]).max(initial=0), 1e-300)
    assert float(np.abs(springs - ref["springs"]).max(initial=0)) <= REL * zscale
    assert float(np.abs(wall_springs - ref["wall_springs"]).max(initial=0)) <= REL * zscale
    assert stats[2] == ref["stats"][2], "number of contacts"
    for k in (0, 1, 3):
        assert stats[k] == pytest.approx(ref["stats"][k], rel=REL, abs=1e-300)


@pytest.mark.parametrize("boundary", ["circle", "periodic", "box"])
def test_chunked_forces_in_every_boundary(boundary):
    """A dense static scene of each boundary (the box's flat walls and corners included), disks in the
    packing's order."""
    p = scenarios.dense(300, 0.9, seed=3, boundary=boundary)
    pairs = _sorted(verlet_pairs(p.positions, p.radii, p.boundary, 0.1))
    s = dict(pos=np.array(p.positions), vel=np.zeros((p.n, 2)), radii=p.radii, masses=p.masses, params=kernel_params(p),
             near=near_wall(p.positions, p.radii, p.boundary, 0.1))
    ref, ref_stats = numpy_ref.frictionless_forces(s["pos"], None, p.radii, p.masses, pairs, s["params"])
    force, stats = _chunked(s, pairs, False)
    # Static: the net forces are ~1e-8 of a contact force, so the round-off scale is the largest contact
    # force K_n u (test_kernels.py's bound is relative to the terms summed).
    d = p.boundary.displacement(p.positions[pairs[:, 1]] - p.positions[pairs[:, 0]])
    u = p.radii[pairs[:, 0]] + p.radii[pairs[:, 1]] - np.hypot(d[:, 0], d[:, 1])
    assert float(np.abs(force - ref).max()) <= REL * p.law.kn * float(u.max())
    assert stats[2] == ref_stats[2]
    assert stats[0] == pytest.approx(ref_stats[0], rel=REL) and stats[1] == pytest.approx(ref_stats[1], rel=REL)
    walls = ref_stats[2] - int(np.sum(u > 0))
    assert (walls > 0) == (boundary != "periodic"), "the scene must press on its walls to test them"


def test_chunk_split_refuses_unsorted_lists():
    pairs = np.array([[0, 3], [1, 2], [2, 5], [3, 4]], dtype=np.int64)
    assert numba_fast.chunk_split(pairs, 6) == 3  # the first pair whose i is in the second half, 3 .. 5
    assert numba_fast.chunk_split(pairs[[1, 0, 2, 3]], 6) == -1  # not sorted by i
    assert numba_fast.chunk_split(np.array([[0, 3], [4, 1]], dtype=np.int64), 6) == -1  # i > j: j is not i's chunk's
    assert numba_fast.chunk_split(np.zeros((0, 2), dtype=np.int64), 6) == 0


@settings(max_examples=20, **DETERMINISTIC)
@given(seed=st.integers(0, 2**31 - 1), n=st.integers(1, 60), dof=st.sampled_from([2, 3]))
def test_chunked_kick_and_drift(seed, n, dof):
    g = np.random.default_rng(seed)
    vel, force = g.normal(size=(n, dof)), g.normal(size=(n, dof))
    inv_mass = g.uniform(0.5, 2.0, size=(n, dof))
    va, vb = vel.copy(), vel.copy()
    ra, rb = numba_fast._kick(va, force, inv_mass, 0.1), numba_fast._kick_chunked(vb, force, inv_mass, 0.1)
    assert np.array_equal(va, vb), "the kick itself is element-wise"
    sums = [np.sum(np.abs(force * vel)), np.sum(va**2), np.sum(force**2), 0.0, 0.0]
    for x, y, s in zip(ra, rb, sums):
        assert abs(x - y) <= 4 * n * dof * np.finfo(float).eps * s
    pos, disp = g.normal(size=(n, 2)), g.normal(size=(n, 2)) * 0.01
    arrays = [(pos.copy(), va.copy(), np.zeros((n, dof)), disp.copy()) for _ in range(2)]
    out = [drift(x, v, force, 0.9, 0.05, 0.1, dq, d)
           for drift, (x, v, dq, d) in zip((numba_fast._mix_drift, numba_fast._mix_drift_chunked), arrays)]
    assert out[0] == out[1]
    for x, y in zip(*arrays):
        assert np.array_equal(x, y)


def _relax_chunked(p, nthreads: int, monkeypatch):
    monkeypatch.setattr(C, "THREADS_MIN_N", 0)
    before = numba.get_num_threads()
    numba.set_num_threads(min(nthreads, numba.config.NUMBA_NUM_THREADS))
    try:
        with threads.one_thread() if nthreads == 1 else _nothing():
            return jamkit.relax(p)
    finally:
        numba.set_num_threads(before)


class _nothing:
    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False


@pytest.mark.parametrize("mu", [0.0, 0.5])
def test_a_chunked_relaxation_is_the_same_on_one_and_two_threads(mu, monkeypatch):
    """The bits depend on the chunks, not on the threads: the same steps, positions and springs (on a
    1-core machine both runs use one thread and the test still checks the chunked path against itself)."""
    p = near_static_start(300, seed=4, mu=mu)
    a, ra = _relax_chunked(p, 1, monkeypatch)
    b, rb = _relax_chunked(p, 2, monkeypatch)
    assert ra.converged and ra.steps == rb.steps
    assert np.array_equal(a.positions, b.positions)
    if mu:
        assert np.array_equal(a.spins, b.spins) and np.array_equal(a.spring_vectors, b.spring_vectors)


def test_a_chunked_relaxation_meets_the_stopping_rule_by_the_reference_forces(monkeypatch):
    """Independent of the chunks: the reference kernel's forces on the result satisfy max |F| <= tol fbar
    (jamkit.relax's default tol 1e-6; round-off of the forces is ~1e-16 of a contact force, far below)."""
    p = near_static_start(300, seed=6)
    q, rep = _relax_chunked(p, 2, monkeypatch)
    assert rep.converged
    pairs = verlet_pairs(q.positions, q.radii, q.boundary, 0.0)
    f, st = numpy_ref.frictionless_forces(np.array(q.positions), None, q.radii, q.masses, pairs, kernel_params(q))
    fbar = st[1] / st[2]
    assert float(np.sqrt((f**2).sum(axis=1)).max()) <= 1.001e-6 * fbar


@pytest.mark.parametrize("mu", [0.0, 0.5])
def test_the_chunks_are_asked_for_from_threads_min_n_and_only_frictionless(mu, monkeypatch):
    """The driver's choice (jamkit.relax.fire._start): two chunks from THREADS_MIN_N disks, the serial
    segment below it."""
    from jamkit.relax import fire as fire_mod
    from jamkit.system import System

    p = near_static_start(100, seed=5, mu=mu)
    for limit, want in ((101, 1), (100, 2)):
        monkeypatch.setattr(C, "THREADS_MIN_N", limit)
        run = fire_mod._start(p, System.for_relaxation(p, "numba"), 1e-6, 100, None, True, True)
        assert run.control.chunks == want


def test_threads_follow_what_runs_beside():
    """one_thread() in this thread only; beside() makes every thread's chunked segments use one thread, its
    own until the caller waits for it."""
    full = threads.segment_threads()
    assert 1 <= full <= numba.config.NUMBA_NUM_THREADS
    assert threads.segment_threads() == full
    with threads.one_thread():
        assert threads.segment_threads() == 1
        seen = []
        t = threading.Thread(target=lambda: seen.append(threads.segment_threads()))
        t.start()
        t.join()
        assert seen == [full]
    assert threads.segment_threads() == full
    inside, looked, release = threading.Event(), threading.Event(), threading.Event()
    job_saw = []

    def job():
        with threads.beside():
            job_saw.append(threads.segment_threads())  # the caller still computes: one thread
            inside.set()
            looked.wait(10)
            job_saw.append(threads.segment_threads())  # the caller waits for it: all of them
            release.set()

    t = threading.Thread(target=job)
    t.start()
    inside.wait(10)
    assert threads.segment_threads() == 1  # the caller's own while the job runs
    with threads.waiting():
        looked.set()
        release.wait(10)
    t.join()
    assert job_saw == [1, full]
    assert threads.segment_threads() == full


def test_the_workqueue_layer_serialises_chunked_segments(monkeypatch):
    """numba's workqueue layer aborts the process when two threads launch parallel regions at once: there the
    chunked segments take a lock; tbb and omp need none."""
    monkeypatch.setattr(threads, "_layer", lambda: "workqueue")
    guard = threads.layer_guard()
    assert guard is threads.layer_guard() and hasattr(guard, "acquire")
    monkeypatch.setattr(threads, "_layer", lambda: "omp")
    assert not hasattr(threads.layer_guard(), "acquire")


def test_waiting_hands_back_the_idle_openmp_threads_and_regions_still_run():
    """Where numba runs on GNU OpenMP the waiting caller frees its idle pool (libgomp throttles every
    thread's busy-wait once it manages more threads than cores: a background job's chunked relaxation took
    1.8x the main thread's time, benchmarks/threads.py), so the release must be found, not silently
    skipped; and a parallel region after it (a new pool), in this thread or another, gives the same bits.
    Planted: a wrong library name (the release never found) fails the first assertion."""
    threads._touch(np.zeros(2))
    if numba.threading_layer() == "omp" and "libgomp" in open("/proc/self/maps").read():
        assert threads._gomp_pause() is not None, "libgomp is numba's layer but its pause was not found"
    g = np.random.default_rng(3)
    vel, force, inv_mass = g.normal(size=(500, 2)), g.normal(size=(500, 2)), np.ones((500, 2))
    before = vel.copy()
    numba_fast._kick_chunked(before, force, inv_mass, 0.1)
    for _ in range(3):
        threads.release_idle_threads()
        with threads.waiting():
            after = vel.copy()
            numba_fast._kick_chunked(after, force, inv_mass, 0.1)
        assert np.array_equal(before, after)
    elsewhere = vel.copy()

    def job():
        threads.release_idle_threads()  # a thread with no pool of its own: nothing to free
        numba_fast._kick_chunked(elsewhere, force, inv_mass, 0.1)

    t = threading.Thread(target=job)
    t.start()
    t.join()
    assert np.array_equal(before, elsewhere)


def test_no_more_threads_than_usable_cores(monkeypatch):
    """numba counts the machine's cores; a process confined to one (taskset, a container's cpuset) must
    not start two threads on it."""
    monkeypatch.setattr(threads, "usable_cores", lambda: 1)
    assert threads.segment_threads() == 1


def test_a_run_directory_is_byte_identical_on_one_and_two_threads(tmp_path, monkeypatch):
    """Issue 27's check, on the files: a compression run whose every relaxation is chunked (THREADS_MIN_N
    lowered to 0) writes the same states.csv and packing digests with numba on 1 thread as on 2."""
    from jamkit.runs import RunParams, run_compression

    monkeypatch.setattr(C, "THREADS_MIN_N", 0)
    par = RunParams(n=40, seed=1, rho_start=0.74, rho_end=0.84, d_rho=0.02, refine_jamming=False)
    with threads.one_thread():
        run_compression(tmp_path / "one", par)
    run_compression(tmp_path / "two", par)
    for name in ("states.csv", "packings/SHA256SUMS"):
        assert (tmp_path / "one" / name).read_bytes() == (tmp_path / "two" / name).read_bytes(), name
