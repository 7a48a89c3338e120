"""The numba kernel equals the NumPy reference: forces, torques, springs and statistics on random scenes,
the FIRE sub-steps, and the relaxed packing they produce.

Tolerance of the force comparison. Both kernels evaluate the same formulas per contact (a few ulps apart
at most) and accumulate per disk in a different order (numba: pair order, interleaving i and j; numpy:
``bincount`` of the j terms minus that of the i terms). The recursive-summation bound puts the
difference at <= (z + 2) * eps * sum_c |f_c| per disk, z <~ 15 contacts in these scenes: <~ 4e-15 of
the largest contact force. The issue's 1e-12 of the scene's largest net force therefore has a margin of
~250 for the ratio (largest contact force) / (largest net force), which is O(1) in random scenes.
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import DETERMINISTIC, call_kernel, distance_to_minimum, near_static_start, p_star_gradient, random_scene
from hypothesis import given, settings
from hypothesis import strategies as st

import jamkit
from jamkit.kernels import get_kernel, numba_fast, numpy_ref

REL = 1e-12


def _close(a, b, scale, what):
    scale = max(float(scale), 1e-300)
    err = float(np.max(np.abs(a - b), initial=0.0))
    assert err <= REL * scale, f"{what}: max difference {err:.3g} > {REL} x {scale:.3g}"


@settings(max_examples=60, **DETERMINISTIC)
@given(seed=st.integers(0, 2**31 - 1), n=st.integers(2, 60), periodic=st.booleans(),
       frictional=st.booleans(), damped=st.booleans())
def test_forces_agree_on_random_scenes(seed, n, periodic, frictional, damped):
    s = random_scene(seed, n, periodic, frictional, damped)
    a, b = call_kernel(numpy_ref, s), call_kernel(numba_fast, s)
    scale = np.abs(a["force"]).max()
    _close(a["force"][:, :2], b["force"][:, :2], scale, "forces")
    if frictional:
        _close(a["force"][:, 2], b["force"][:, 2], scale, "torques / r")
        zscale = max(np.abs(a["springs"]).max(initial=0), np.abs(a["wall_springs"]).max(initial=0))
        _close(a["springs"], b["springs"], zscale, "tangential springs")
        _close(a["wall_springs"], b["wall_springs"], zscale, "wall springs")
    sa, sb = a["stats"], b["stats"]
    assert sa[2] == sb[2], "number of contacts"
    for k, what in ((0, "elastic energy"), (1, "sum of normal forces"), (3, "max u/D")):
        _close(sa[k], sb[k], abs(sa[k]), what)


@settings(max_examples=20, **DETERMINISTIC)
@given(seed=st.integers(0, 2**31 - 1), n=st.integers(1, 50), dof=st.sampled_from([2, 3]))
def test_fire_substeps_agree(seed, n, dof):
    """kick and mix_drift: same arithmetic, sums over N dof terms (round-off <= N dof eps of the sum of
    |terms|); in-place updates element-wise identical up to one rounding."""
    g = np.random.default_rng(seed)
    vel, force = g.normal(size=(n, dof)), g.normal(size=(n, dof))
    inv_mass = g.uniform(0.5, 2.0, size=(n, dof))
    pos, dq, disp = g.normal(size=(n, 2)), np.zeros((n, dof)), g.normal(size=(n, 2)) * 0.01
    va, vb = vel.copy(), vel.copy()
    ra, rb = numpy_ref.kick(va, force, inv_mass, 0.1), numba_fast.kick(vb, force, inv_mass, 0.1)
    sums = [np.sum(np.abs(force * vel)), np.sum(va**2), np.sum(force**2), 1.0, 1.0]
    for x, y, s in zip(ra, rb, sums):
        assert abs(x - y) <= 4 * n * dof * np.finfo(float).eps * s
    _close(va, vb, np.abs(va).max(), "kicked velocities")
    arrays = [(pos.copy(), va.copy(), dq.copy(), disp.copy()) for _ in range(2)]
    out = [k.mix_drift(p, v, force, 0.9, 0.05, 0.1, d, s) for k, (p, v, d, s) in zip((numpy_ref, numba_fast), arrays)]
    assert out[0] == pytest.approx(out[1], rel=1e-14)
    for x, y in zip(arrays[0], arrays[1]):
        _close(x, y, np.abs(x).max(), "mix_drift arrays")
    # the drift: x moved by dt v of the mixed velocities; dq holds dt v where springs read it (spins), and
    # is left alone without them (frictionless scenes carry no increments)
    for p, v, d, s in arrays:
        assert np.allclose(p - pos, 0.1 * v[:, :2], rtol=1e-12, atol=1e-15)
        assert np.allclose(s - disp, 0.1 * v[:, :2], rtol=1e-12, atol=1e-15)
        assert np.array_equal(d, 0.1 * v) if dof == 3 else not d.any()


@pytest.mark.parametrize("boundary", ["circle", "periodic"])
def test_same_relaxed_packing_from_both_kernels(boundary):
    """Both kernels relax the same near-static start (a jammed packing with its container shrunk 0.1 %).

    Each result lies within delta_k = |F_k|_2 / lambda_min of the exact minimum (conftest), so the two
    differ by at most delta_a + delta_b in every coordinate (and overlaps by twice that); P* (= P_a or the
    periodic P_stress) by at most |grad P*| (delta_a + delta_b) (conftest.p_star_gradient), plus the
    round-off of a sum of ~300 terms (1e-13 relative)."""
    start = near_static_start(100, 5, boundary)
    out = {k: jamkit.relax(start, tol=1e-9, kernel=k)[0] for k in ("numpy", "numba")}
    delta = sum(distance_to_minimum(q) for q in out.values())
    ca, cb = (jamkit.contacts(out[k]) for k in ("numpy", "numba"))
    assert np.array_equal(ca.pairs, cb.pairs) and np.array_equal(ca.wall_index, cb.wall_index)
    assert np.abs(ca.u - cb.u).max() <= 2 * delta
    if ca.wall_index.size:
        assert np.abs(ca.wall_u - cb.wall_u).max() <= delta
    ma, mb = (jamkit.measure(out[k]) for k in ("numpy", "numba"))
    q = out["numpy"]
    if boundary == "circle":
        # The positions may differ by a rigid rotation (the free mode): compare distances from the centre.
        assert np.abs(np.hypot(*out["numpy"].positions.T) - np.hypot(*out["numba"].positions.T)).max() <= delta
    assert abs(ma["p_star"] - mb["p_star"]) <= p_star_gradient(q) * delta + 1e-13 * ma["p_star"]
    for key in ("z", "n_contacts", "n_rattlers", "n_wall_contacts"):
        assert ma[key] == mb[key], key


@pytest.mark.parametrize("kernel", ["numpy", "numba"])
@pytest.mark.parametrize("mu", [0.0, 0.5])
def test_bit_identical_reruns(kernel, mu):
    """Determinism: the same inputs give bit-identical relaxed states with either kernel."""
    start = near_static_start(60, 2, "circle", mu)
    a, ra = jamkit.relax(start, tol=1e-8, kernel=kernel)
    b, rb = jamkit.relax(start, tol=1e-8, kernel=kernel)
    assert ra.steps == rb.steps
    assert np.array_equal(a.positions, b.positions)
    if mu > 0:
        assert np.array_equal(a.spring_vectors, b.spring_vectors)
        assert np.array_equal(a.wall_springs, b.wall_springs)


def test_frictional_relaxation_same_network_with_both_kernels():
    """With friction there is no energy to bound the distance to equilibrium by, so compare what a static
    frictional state is defined by: the same contact network, and both satisfying force and torque
    balance to tol with every contact inside the Coulomb cone (|f_t| <= mu f_n, Eq. 4)."""
    start = near_static_start(100, 5, "circle", 0.5)
    qa = jamkit.relax(start, tol=1e-9, kernel="numpy")[0]  # raises unless converged
    qb = jamkit.relax(start, tol=1e-9, kernel="numba")[0]
    ca, cb = jamkit.contacts(qa), jamkit.contacts(qb)
    assert np.array_equal(ca.pairs, cb.pairs) and np.array_equal(ca.wall_index, cb.wall_index)
    for c in (ca, cb):
        # 8 eps for the products, 4 eps D for the round-off of u = D - |x_ij| recomputed by measure
        assert np.all(np.hypot(*c.ft.T) <= 0.5 * c.fn * (1 + 8 * np.finfo(float).eps) + 2 * np.finfo(float).eps * c.D)


def test_unknown_kernel_is_an_input_error():
    with pytest.raises(jamkit.InputError, match="unknown kernel"):
        get_kernel("fortran")
    with pytest.raises(jamkit.InputError):
        jamkit.relax(near_static_start(60, 2, "circle"), kernel="cuda")


@pytest.mark.parametrize("mu, steps", [(0.0, 80_000), (0.5, 120_000)])
def test_the_compiled_fire_segment_lets_another_thread_run(mu, steps):
    """numba_fast's entry points are compiled with nogil=True, so a second Python thread runs while one
    of them works: here a ticking thread (one tick per ~1 ms sleep) keeps ticking during one long call of
    the compiled FIRE segment (N = 50, 80 000-120 000 steps, tol, floor and rebuilds unreachable: one call of
    some 0.2-0.5 s). Holding the GIL, the call would let no tick through between its first and last 20 ms.
    Defect caught: the segment (or the kernels it is) compiled without nogil."""
    import threading
    import time

    from jamkit import scenarios
    from jamkit.kernels import layout as L
    from jamkit.relax import fire as fire_module
    from jamkit.system import System

    s = System(scenarios.dense(50, 0.86, seed=1, mu=mu), "numba")
    force, stats = s.forces()

    def segment(steps):
        ctl = fire_module.FireControl(dt=0.05, dt_max=0.7, tol=1e-300, floor=0.0, energy_limit=1e300,
                                      overlap_limit=1.0, rebuild_d2=1e300, max_steps=steps, next_newton=10**9,
                                      pending=False)
        springs = s.springs if s.frictional else np.zeros((0, 2))
        walls = s.wall_springs if s.frictional else np.zeros((0, 2))
        t0 = time.perf_counter()
        code, *_ = numba_fast.fire_segment(s.pos, s.vel, s.dq, s.disp, s.inv_mass, s.radii, s.masses, s.pairs,
                                           s.near_wall, s.params, springs, walls, s.frictional, False, force,
                                           tuple(stats), ctl.ctl, ctl.ictl, ctl.carry)
        assert code == L.LIMIT
        return t0, time.perf_counter()

    segment(1)  # compiled (or loaded from the cache) before the timed call
    ticks, done = [], threading.Event()

    def tick():
        while not done.is_set():
            ticks.append(time.perf_counter())
            time.sleep(0.001)

    ticker = threading.Thread(target=tick)
    ticker.start()
    time.sleep(0.02)
    t0, t1 = segment(steps)
    done.set()
    ticker.join()
    assert t1 - t0 > 0.06, "the call was too short to tell"
    inside = [t for t in ticks if t0 + 0.02 < t < t1 - 0.02]
    assert len(inside) >= 5, f"{len(inside)} ticks in a {t1 - t0:.2f} s compiled call: the GIL was held"
