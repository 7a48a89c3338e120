"""The wall's Verlet list (jamkit.neighbors.near_wall): the compiled kernels test only its disks against the
walls, so it must hold every disk that can touch a wall until the next rebuild.

The claim (neighbors.near_wall): a disk not listed had u_w <= -skin at the rebuild; until the next rebuild
it moves less than skin / 2 (the rebuild rule), so its u_w stays below -skin / 2 and it cannot touch. The
tests move every disk by just under skin / 2, outwards (the worst case for the circle) or in a random
direction (a box's walls and corners), keep the list and the pair list of the old positions, and hold the
compiled kernel to the NumPy reference, which tests every disk against the walls. Tolerance: REL of
test_kernels.py (the same formulas, another order of additions). The moves create wall contacts that did
not exist at the rebuild, so a list built with a smaller skin (planted: skin 0 in near_wall) fails them.
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import DETERMINISTIC, call_kernel, random_scene
from hypothesis import given, settings
from hypothesis import strategies as st

import jamkit
from jamkit import scenarios
from jamkit.kernels import kernel_params, numba_fast, numpy_ref
from jamkit.neighbors import near_wall, verlet_pairs
from jamkit.system import System

REL = 1e-12
SKIN = 0.1  # random_scene's skin
STEP = 0.499 * SKIN  # just under the rebuild's half skin


def _agree(s: dict, what: str) -> None:
    ref, fast = call_kernel(numpy_ref, s), call_kernel(numba_fast, s)
    scale = max(float(np.abs(ref["force"]).max()), 1e-300)
    assert float(np.abs(fast["force"] - ref["force"]).max()) <= REL * scale, what
    assert fast["stats"][2] == ref["stats"][2], f"{what}: the number of contacts"
    if "wall_springs" in ref:
        zscale = max(float(np.abs(ref["wall_springs"]).max(initial=0)), 1e-300)
        assert float(np.abs(fast["wall_springs"] - ref["wall_springs"]).max(initial=0)) <= REL * zscale, what


def _new_wall_contacts(boundary, old: np.ndarray, new: np.ndarray, radii: np.ndarray) -> int:
    before = set(boundary.wall_contacts(old, radii).index.tolist())
    return len(set(boundary.wall_contacts(new, radii).index.tolist()) - before)


@settings(max_examples=40, **DETERMINISTIC)
@given(seed=st.integers(0, 2**31 - 1), n=st.integers(2, 60), frictional=st.booleans(), damped=st.booleans())
def test_the_list_holds_every_disk_that_reaches_the_circle_before_a_rebuild(seed, n, frictional, damped):
    s = random_scene(seed, n, False, frictional, damped)
    old = s["pos"].copy()
    rr = np.hypot(old[:, 0], old[:, 1])
    outward = np.where(rr[:, None] > 0, old / np.where(rr > 0, rr, 1.0)[:, None], 0.0)
    s["pos"] = old + STEP * outward  # the list and the pairs stay the old ones
    _agree(s, "disks moved outwards by just under half the skin")


def test_the_moves_reach_the_wall():
    """The scenes above are a test of the list: the moves do create wall contacts (the same scenes)."""
    created = 0
    for seed in range(20):
        s = random_scene(seed, 40, False, False, False)
        rr = np.hypot(s["pos"][:, 0], s["pos"][:, 1])
        new = s["pos"] * (1.0 + STEP / rr)[:, None]
        created += _new_wall_contacts(s["packing"].boundary, s["pos"], new, s["radii"])
    assert created > 0


@pytest.mark.parametrize("mu", [0.0, 0.5])
def test_the_list_holds_in_a_box_moved_any_way(mu):
    """A box's flat walls and corners (a disk in a corner near two walls, listed once)."""
    p = scenarios.dense(300, 0.9, seed=3, boundary="box")
    p = p.replace(law=jamkit.LinearContact(mu=mu))
    g = np.random.default_rng(7)
    pairs = verlet_pairs(p.positions, p.radii, p.boundary, SKIN)
    near = near_wall(p.positions, p.radii, p.boundary, SKIN)
    assert np.all(np.diff(near) > 0), "ascending, each disk once"
    angle = g.uniform(0.0, 2.0 * np.pi, p.n)
    new = p.positions + STEP * np.column_stack((np.cos(angle), np.sin(angle)))
    assert _new_wall_contacts(p.boundary, p.positions, new, p.radii) > 0
    dof = 3 if mu > 0 else 2
    s = dict(packing=p, pos=new, radii=p.radii, masses=p.masses, pairs=pairs, near=near,
             vel=np.zeros((p.n, dof)), dq=g.normal(0.0, 1e-4, (p.n, dof)),
             springs=g.normal(0.0, 1e-3, (pairs.shape[0], 2)),
             wall_springs=g.normal(0.0, 1e-3, (p.n, 2 * p.boundary.wall_slots)), params=kernel_params(p))
    _agree(s, "disks moved by just under half the skin")


def test_a_system_keeps_its_list_with_its_pairs():
    """System's list is the one of its pair list's positions, rebuilt with it and empty in a periodic cell."""
    p = scenarios.dense(200, 0.86, seed=1)
    s = System(p)
    assert np.array_equal(s.near_wall, near_wall(s.pos, s.radii, s.boundary, s.skin))
    assert 0 < s.near_wall.size < p.n
    s.pos *= 1.0 - 0.4 * s.skin / float(np.hypot(*s.pos.T).max())  # inwards: fewer disks near the wall
    s.rebuild()
    assert np.array_equal(s.near_wall, near_wall(s.pos, s.radii, s.boundary, s.skin))
    periodic = System(scenarios.dense(50, 0.86, seed=1, boundary="periodic"))
    assert periodic.near_wall.size == 0


@pytest.mark.parametrize("mu", [0.0, 0.5])
def test_a_polygon_of_more_walls_than_a_wall_block(mu):
    """The compiled walls run in blocks of WALL_BLOCK contact rows; a polygon of more walls than that (a disk
    near its boundary within the half-planes of several walls) is gathered across blocks, each wall once."""
    from jamkit.boundaries.segments import SegmentBox
    from jamkit.kernels.numba_fast import WALL_BLOCK

    sides = WALL_BLOCK + 37
    angle = 2.0 * np.pi * np.arange(sides) / sides
    box = SegmentBox(vertices=tuple(zip(6.0 * np.cos(angle), 6.0 * np.sin(angle))))
    g = np.random.default_rng(11)
    radii = g.uniform(0.35, 0.75, 60)
    phi = g.uniform(0.0, 2.0 * np.pi, 60)
    rad = 6.0 * np.cos(np.pi / sides) - radii + g.uniform(0.0, 0.05, 60)  # over the apothem: several walls each
    p = jamkit.Packing(np.column_stack((rad * np.cos(phi), rad * np.sin(phi))), radii, boundary=box,
                       law=jamkit.LinearContact(mu=mu))
    pairs = verlet_pairs(p.positions, p.radii, p.boundary, SKIN)
    near = near_wall(p.positions, p.radii, p.boundary, SKIN)
    assert p.boundary.wall_contacts(p.positions, p.radii).index.size > WALL_BLOCK  # more rows than a block
    dof = 3 if mu > 0 else 2
    s = dict(packing=p, pos=np.array(p.positions), radii=p.radii, masses=p.masses, pairs=pairs, near=near,
             vel=np.zeros((p.n, dof)), dq=g.normal(0.0, 1e-4, (p.n, dof)),
             springs=g.normal(0.0, 1e-3, (pairs.shape[0], 2)),
             wall_springs=g.normal(0.0, 1e-3, (p.n, 2 * sides)), params=kernel_params(p))
    _agree(s, f"a polygon of {sides} walls")


@pytest.mark.parametrize("boundary", ["circle", "box"])
@pytest.mark.parametrize("mu", [0.0, 0.5])
def test_the_step_bound_reads_the_rebuilds_wall_contacts_only_where_they_were_found(monkeypatch, boundary, mu):
    """A rebuild finds the wall contacts within the skin once (System.wall_listed); the step limit's two
    bounds read them while no disk has moved, and find their own once disks have moved. Counted: one wall
    rule call per rebuild for both bounds at the rebuild's positions. Held: every bound equals the one
    found from scratch at the positions of the moment: the Gershgorin value after refresh() and the sharp
    one after resolve(). Reading a stale list after a move (planted: listed_wall() never None) fails the
    call count and the sharp bound: the move turns the wall normals and brings disks into the skin."""
    from jamkit import stability
    from jamkit.relax.steplimit import StepLimit

    p = scenarios.dense(300, 0.86, seed=3, boundary=boundary, mu=mu)
    s = System(p)
    calls = []
    rule = type(s.boundary).wall_contacts
    monkeypatch.setattr(type(s.boundary), "wall_contacts",
                        lambda self, *a, **k: calls.append(1) or rule(self, *a, **k))
    limit = StepLimit(s, None, 100.0, True)  # a cap the network's bound cannot clear: the sharp bound solves
    for moved in (False, True):
        if moved:  # every disk by just under half the skin, outwards and round the centre
            rr = np.hypot(*s.pos.T)[:, None]
            s.pos += 0.35 * STEP * s.pos / rr + 0.35 * STEP * np.column_stack((-s.pos[:, 1], s.pos[:, 0])) / rr
        else:
            s.rebuild()
        calls.clear()
        limit.seen = -1
        assert limit.refresh()
        assert limit.pending
        gershgorin = limit.value
        limit.resolve()
        assert len(calls) == (2 if moved else 0), "the bounds' own wall rule calls"
        cheap = stability.block_gershgorin_omega(s.packing, s.pos, s.pairs, s.skin, s.inertia)
        assert gershgorin == jamkit.constants.STABILITY_SAFETY * (2.0 / cheap), f"Gershgorin, moved={moved}"
        fresh = stability.stable_bound(s.packing, s.pos, s.pairs, limit.cap / jamkit.constants.STABILITY_SAFETY,
                                       s.skin, s.inertia)
        assert limit.bound == fresh, f"sharp, moved={moved}"
    assert s.listed_wall() is None  # the disks moved since the rebuild
