"""Disks renumbered along a Morton curve (jamkit.system, REORDER_MIN_N) change no physics.

A relaxation of N >= REORDER_MIN_N disks steps them in Morton order and hands them back in the
packing's order. That must be a pure relabelling:

* the Morton key is the Z-curve (checked on a grid, against the curve written out by hand);
* ``Packing.permuted`` moves every per-disk array and renumbers the springs, flipping the sign of a
  spring whose pair swaps order (zeta is j's surface relative to i's); a round trip is exact;
* the forces of a permuted packing are the permuted forces, to summation-order round-off;
* the time-step bound of a reordered System is the same bound;
* a relaxation with the reorder is, bit for bit, the relaxation of the permuted packing, permuted back
  (so the System's own packing, not the caller's, pairs radii with positions everywhere).
"""

from __future__ import annotations

import numpy as np
import pytest

import jamkit
from jamkit import constants as C
from jamkit import scenarios, system
from jamkit.cells import morton_order
from jamkit.errors import InputError
from jamkit.protocols import scale_container
from jamkit.relax.steplimit import StepLimit
from jamkit.system import System

_FIELDS = ("positions", "radii", "velocities", "spins", "spring_pairs", "spring_vectors", "wall_springs")


def _same(p, q) -> bool:
    if p.law != q.law or p.boundary != q.boundary:
        return False
    for name in _FIELDS:
        a, b = getattr(p, name), getattr(q, name)
        if (a is None) != (b is None) or (a is not None and not np.array_equal(a, b)):
            return False
    return True


@pytest.fixture(scope="module")
def frictional():
    """Static frictional packings with live disk-disk and wall springs, shrunk 0.1 % (so the springs
    carry load and the net forces are far from zero), in a circle and in a periodic box."""
    out = {}
    for boundary in ("circle", "periodic"):
        q, _ = jamkit.relax(scenarios.overlapping(150, 2, rho_v=0.9, mu=0.5, boundary=boundary))
        assert q.spring_pairs.shape[0] > 50
        if boundary == "circle":
            assert np.any(q.wall_springs != 0.0)
        out[boundary] = scale_container(q, 0.999)  # a periodic box rescales the positions too
    return out


def _shuffle(n: int, seed: int = 0) -> np.ndarray:
    return np.random.default_rng(seed).permutation(n)


def test_the_morton_key_is_the_z_curve():
    # Cell (cx, cy) of a 4 x 4 grid: the Z-curve visits 2 x 2 blocks, each as (0,0), (1,0), (0,1), (1,1).
    z = [(0, 0), (1, 0), (0, 1), (1, 1), (2, 0), (3, 0), (2, 1), (3, 1),
         (0, 2), (1, 2), (0, 3), (1, 3), (2, 2), (3, 2), (2, 3), (3, 3)]
    cells = np.array(z, float)[_shuffle(16)]
    order = morton_order(cells + 0.5, 1.0)
    assert [tuple(map(int, c)) for c in cells[order]] == z


def test_morton_order_keeps_index_order_within_a_cell():
    pos = np.array([[0.1, 0.1], [1.2, 0.1], [0.3, 0.2], [0.2, 0.4]])
    assert morton_order(pos, 1.0).tolist() == [0, 2, 3, 1]


def test_a_round_trip_through_a_permutation_is_exact(frictional):
    p = frictional["circle"].replace(velocities=np.random.default_rng(1).normal(size=(150, 2)),
                                     spins=np.random.default_rng(2).normal(size=150))
    o = _shuffle(p.n)
    q = p.permuted(o)
    assert np.array_equal(q.radii, p.radii[o]) and np.array_equal(q.velocities, p.velocities[o])
    assert _same(q.permuted(np.argsort(o)), p)


@pytest.mark.parametrize("order", [np.arange(149), np.zeros(150, int), np.arange(150.0), np.arange(1, 151)])
def test_permuted_refuses_what_is_not_a_permutation(frictional, order):
    with pytest.raises(InputError, match="permutation"):
        frictional["circle"].permuted(order)


@pytest.mark.parametrize("boundary", ["circle", "periodic"])
@pytest.mark.parametrize("kernel", ["numpy", "numba"])
def test_a_permuted_packing_has_the_permuted_forces(frictional, boundary, kernel):
    p = frictional[boundary]
    o = _shuffle(p.n, 3)
    rank = np.argsort(o)
    assert np.any(rank[p.spring_pairs[:, 0]] > rank[p.spring_pairs[:, 1]])  # some springs do swap
    f, st = System(p, kernel).forces()
    g, sg = System(p.permuted(o), kernel).forces()
    # Round-off of a disk's sum of ~6 contact forces in another order: a few eps of the largest force.
    scale = 1e-13 * float(np.abs(f).max())
    assert np.abs(f).max() > 1e-2 * st.normal_force_sum / st.n_contacts  # loaded: a wrong spring would show
    np.testing.assert_allclose(g, f[o], rtol=0, atol=scale)
    assert sg.n_contacts == st.n_contacts
    np.testing.assert_allclose([sg.energy, sg.normal_force_sum, sg.max_overlap],
                               [st.energy, st.normal_force_sum, st.max_overlap], rtol=1e-13)


def test_the_system_returns_the_packing_in_its_own_order(frictional):
    p = frictional["circle"].replace(velocities=np.ones((150, 2)))
    s = System(p, reorder=True)
    assert s.order is not None and not np.array_equal(s.order, np.arange(p.n))
    assert np.array_equal(s.radii, p.radii[s.order])
    assert _same(s.to_packing(at_rest=False), p)


def test_the_time_step_bound_is_the_same_in_either_order():
    p = scenarios.overlapping(200, 1, rho_v=0.92, mu=0.5, boundary="periodic")  # a network the bound limits
    plain = StepLimit(System(p), None, C.FIRE_DT_MAX_FRICTIONAL, True)
    moved = StepLimit(System(p, reorder=True), None, C.FIRE_DT_MAX_FRICTIONAL, True)
    assert plain.pending and moved.pending
    assert moved.value == pytest.approx(plain.value, rel=1e-12)
    assert moved.resolve() == pytest.approx(plain.resolve(), rel=1e-5)  # eigsh tol 1e-6


@pytest.mark.parametrize(("mu", "boundary", "method"), [
    (0.0, "circle", "fire"), (0.5, "circle", "fire"), (0.5, "periodic", "fire"),
    (0.0, "periodic", "lbfgs"), (0.3, "circle", "damped")])
def test_a_reordered_relaxation_is_the_relaxation_of_the_permuted_packing(monkeypatch, mu, boundary, method):
    p = scenarios.overlapping(300, 4, rho_v=0.9, mu=mu, boundary=boundary)
    kw = dict(method=method, max_steps=3000, on_limit="flag")
    monkeypatch.setattr(system, "REORDER_MIN_N", p.n + 1)
    o = morton_order(p.positions, 2.0 * float(p.radii.max()) + C.SKIN)
    q_perm, rep_perm = jamkit.relax(p.permuted(o), **kw)
    monkeypatch.setattr(system, "REORDER_MIN_N", p.n)
    q, rep = jamkit.relax(p, **kw)
    assert rep.steps == rep_perm.steps and rep.n_rebuilds > 0
    assert _same(q, q_perm.permuted(np.argsort(o)))
