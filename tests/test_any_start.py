"""Relaxation from any non-degenerate start (issue 8 item 1): random overlapping starts relax with the
defaults, the time step follows the contact network's stability bound, only an explicit dt_max above the
bound is refused, and both kernels take the same path from such a start."""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import net_force, sharp_networks

import jamkit
from jamkit import constants as C
from jamkit import scenarios
from jamkit.protocols import squeeze_to
from jamkit.stability import omega_max


def _largest_reduced_overlap(p) -> float:
    c = jamkit.contacts(p)
    return float(np.max(c.u / c.D))


@pytest.mark.parametrize("boundary, seed", [("circle", 0), ("periodic", 3)])
@pytest.mark.parametrize("mu", [0.0, 0.5])
def test_random_overlapping_start_relaxes_with_the_defaults(boundary, seed, mu):
    """A uniformly random start at rho_V = 0.92 relaxes with every default. The seeds are chosen so that
    the start is one the old code refused twice over: some pair nearly on top of each other (u/D > 0.9,
    above the old input-overlap guard of 0.75) and a network bound 2/omega_max below the old fixed
    default step (0.7 t0 frictionless, 0.5 t0 frictional). Checked independently of the report: the net
    force (and torque / r) of the returned packing, recomputed by the reference kernel, is below tol
    times the mean contact force, up to the relative round-off of a force sum (1e-9)."""
    p = scenarios.overlapping(150, seed, rho_v=0.92, mu=mu, boundary=boundary)
    assert _largest_reduced_overlap(p) > 0.9
    old_default = C.FIRE_DT_MAX_FRICTIONAL if mu > 0 else C.FIRE_DT_MAX
    assert 2.0 / omega_max(p) < old_default * p.time_unit
    q, rep = jamkit.relax(p)
    assert rep.converged and rep.reason == "converged"
    c = jamkit.contacts(q)
    fbar = (c.fn.sum() + c.wall_fn.sum()) / (c.n_contacts + c.wall_index.size)
    f = net_force(q)
    assert np.abs(f).max() <= 1e-6 * fbar * (1 + 1e-9)


def test_the_default_time_step_follows_the_network():
    """At mu = 0.5 a random start's bound 2/omega_max lies below the frictional cap 0.5 t0 / 0.9, so the
    default step is 0.9 of the bound (not the cap, which the old code then refused). Before the eigenvalue
    solve the step is the block-Gershgorin one, which must lie below the true bound (it is a certified
    lower bound of it). After relaxation the network is softer and the step returns to the cap."""
    from jamkit.relax.steplimit import StepLimit
    from jamkit.system import System

    p = scenarios.overlapping(200, 1, rho_v=0.92, mu=0.5, boundary="periodic")
    bound = 2.0 / omega_max(p)  # independent: the public function builds its own pair list
    assert C.STABILITY_SAFETY * bound < C.FIRE_DT_MAX_FRICTIONAL * p.time_unit
    lim = StepLimit(System(p), None, C.FIRE_DT_MAX_FRICTIONAL, True)
    assert lim.pending and lim.value < C.STABILITY_SAFETY * bound
    assert lim.resolve() == pytest.approx(C.STABILITY_SAFETY * bound, rel=1e-5)  # eigsh tol 1e-6
    assert not lim.pending and lim.value < bound
    q, _ = jamkit.relax(p)
    s = System(q)
    lim.s, lim.seen = s, -1  # as after a rebuild: re-evaluated on the relaxed network
    assert lim.refresh()
    lim.resolve()
    assert C.STABILITY_SAFETY * 2.0 / omega_max(q) > C.FIRE_DT_MAX_FRICTIONAL * q.time_unit
    assert lim.value == C.FIRE_DT_MAX_FRICTIONAL * q.time_unit


def test_an_explicit_dt_max_above_the_bound_is_refused_naming_it():
    p = scenarios.overlapping(200, 1, rho_v=0.92, mu=0.5, boundary="periodic")
    bound = 2.0 / omega_max(p) / p.time_unit
    with pytest.raises(jamkit.InstabilityError, match=rf"2/omega_max = {bound:.4g} t0"):
        jamkit.relax(p, dt_max=1.02 * bound)
    _, rep = jamkit.relax(p, dt_max=0.8 * bound)
    assert rep.converged


@pytest.mark.parametrize("boundary", ["circle", "periodic"])
@pytest.mark.parametrize("mu", [0.0, 0.5])
@pytest.mark.parametrize("rho_v", [0.5, 0.9, 1.5])
def test_the_cheap_bound_holds_for_any_normals_of_the_list(boundary, mu, rho_v):
    """block_gershgorin_omega bounds omega_max from above for the listed pairs whatever their normals:
    every disk is moved by up to SKIN / 2 in a random direction (the most a list allows before its
    rebuild) and the exact omega_max of the *same* pair list at the moved positions, by a dense
    eigenvalue solve, must not exceed the bound computed before the move."""
    from jamkit.neighbors import verlet_pairs
    from jamkit.stability import _stiffness_of, block_gershgorin_omega

    p = scenarios.overlapping(60, 1, rho_v=rho_v, mu=mu, boundary=boundary)
    pairs = verlet_pairs(p.positions, p.radii, p.boundary, C.SKIN)
    bound = block_gershgorin_omega(p, p.positions, pairs)
    rng = np.random.default_rng(0)
    for _ in range(5):
        ang = 2 * np.pi * rng.random(p.n)
        moved = p.positions + 0.5 * C.SKIN * np.column_stack((np.cos(ang), np.sin(ang)))
        lam = np.linalg.eigvalsh(_stiffness_of(p, moved, pairs, C.SKIN).toarray()).max()
        assert math.sqrt(lam) <= bound * (1 + 1e-12)


@pytest.mark.parametrize("mu", [0.0, 0.5])
def test_the_cheap_bound_does_not_depend_on_the_numbering(mu):
    """The bound is a property of the network, not of how its disks are numbered: relabelled at
    random (each pair's i and j sides trade places for about half the pairs), a bidisperse packing
    gives the same bound to round-off. A row sum that treats the two sides of a pair differently (a
    term dropped on one side) fails this where the sharpness test below cannot: there the largest
    row belongs to a disk that is the i side of both its pairs."""
    from jamkit.neighbors import verlet_pairs
    from jamkit.stability import block_gershgorin_omega

    p = scenarios.overlapping(200, 3, rho_v=0.9, mu=mu)
    bound = block_gershgorin_omega(p, p.positions, verlet_pairs(p.positions, p.radii, p.boundary, C.SKIN))
    for seed in range(3):
        q = p.permuted(np.random.default_rng(seed).permutation(p.n))
        again = block_gershgorin_omega(q, q.positions, verlet_pairs(q.positions, q.radii, q.boundary, C.SKIN))
        assert again == pytest.approx(bound, rel=1e-12)


def test_the_cheap_bound_is_sharp_where_gershgorin_is_exact():
    """Each term of the bound is needed: it equals omega_max for the ring of equal disks (the pair and
    cross terms) and the disk pressed on the wall (the wall term); for the frictional pair and chain
    (conftest.sharp_networks), where tangential-rotational modes dominate, it stays above it (the factor
    3 of the tangential rows)."""
    from jamkit.neighbors import verlet_pairs
    from jamkit.stability import block_gershgorin_omega

    for name, (p, omega2) in sharp_networks().items():
        pairs = verlet_pairs(p.positions, p.radii, p.boundary, C.SKIN)
        b, e = block_gershgorin_omega(p, p.positions, pairs), omega_max(p)
        assert e == pytest.approx(math.sqrt(omega2), rel=1e-9), name
        if name in ("ring", "wall"):
            assert b == pytest.approx(e, rel=1e-9), name
        else:
            assert b >= e, name


@pytest.mark.parametrize("dt_max", [float("nan"), float("inf"), 0.0, -0.5, "0.5", True])
@pytest.mark.parametrize("method", ["fire", "damped"])
def test_bad_dt_max_is_an_input_error(dt_max, method):
    p = scenarios.overlapping(30, 0, rho_v=0.5)
    with pytest.raises(jamkit.InputError, match="dt_max"):
        jamkit.relax(p, method=method, dt_max=dt_max)
    with pytest.raises(jamkit.InputError, match="dt_max"):
        jamkit.relax(p, method=method, dt_max=dt_max, check_dt=False)


def test_overlap_guard_judges_growth_not_the_input():
    """The guard still catches disks passing through each other during a run that starts overlapped:
    FIRE with the check off and dt_max = 5 t0 (several times the bound) blows up and is named."""
    p = scenarios.overlapping(100, 2, rho_v=0.9)
    with pytest.raises(jamkit.InstabilityError, match="numerical blow-up at step"):
        jamkit.relax(p, method="damped", dt_max=5.0, check_dt=False)


@pytest.mark.parametrize("boundary", ["circle", "periodic"])
@pytest.mark.parametrize("mu", [0.0, 0.5])
def test_kernels_agree_from_a_random_start(boundary, mu):
    """numba and NumPy relax the same random start along the same path: the same FIRE decisions (steps,
    rebuilds) and the same final state. The kernels differ only in summation order (round-off ~1e-16
    relative per step); over ~500-900 steps of a dissipative relaxation that grows to ~1e-11 d_S
    (measured), so 1e-8 d_S leaves three decades and is still far below any physical difference (a
    different minimum moves disks by O(0.1 d_S))."""
    p = scenarios.overlapping(60, 3, rho_v=0.9, mu=mu, boundary=boundary)
    qa, ra = jamkit.relax(p, kernel="numba", tol=1e-9)
    qb, rb = jamkit.relax(p, kernel="numpy", tol=1e-9)
    assert ra.steps == rb.steps and ra.n_rebuilds == rb.n_rebuilds
    assert np.abs(qa.boundary.displacement(qa.positions - qb.positions)).max() < 1e-8


@pytest.mark.parametrize("mu, rho_v", [(0.0, 0.88), (0.5, 0.95)])
def test_checked_default_step_follows_the_unchecked_path_where_the_cap_is_stable(mu, rho_v):
    """Where 0.9 * 2/omega_max stays above the cap, the checked default (the network's bound, evaluated
    lazily at every rebuild) must give bit for bit the run of the unchecked cap: compression protocols
    check only every few states, and a resumed run must repeat the uninterrupted one exactly. The start
    (a static packing squeezed by 2-10 %) rebuilds its pair list, so a bound that clipped the step at a
    rebuild without sharpening it first would show."""
    p = scenarios.dense(200, 0.86, seed=3, mu=mu)
    start = squeeze_to(p, rho_v)
    cap = C.FIRE_DT_MAX_FRICTIONAL if mu > 0 else C.FIRE_DT_MAX
    assert C.STABILITY_SAFETY * 2.0 / omega_max(start) > cap * start.time_unit
    qa, ra = jamkit.relax(start, check_dt=True)
    qb, rb = jamkit.relax(start, check_dt=False)
    assert ra.n_rebuilds >= 1
    assert ra.steps == rb.steps and np.array_equal(qa.positions, qb.positions)
