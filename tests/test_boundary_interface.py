"""The boundary is an interface: nothing outside jamkit/boundaries/ and the kernels asks a boundary's
type, and the one Python disk-wall rule (``Boundary.wall_contacts``) is the rule both kernels apply.

Defects this module is for (each planted once and seen to fail, see the wave report): an
``isinstance(..., CircularWall)`` branch put back into a module; the numba kernel's inlined wall overlap
or normal changed; the Python rule changed without the numba copy.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest

import jamkit
from jamkit.boundaries import BOUNDARIES, Boundary, SegmentBox, boundary_from_record
from jamkit.system import System

PACKAGE = Path(jamkit.__file__).parent

#: Branches on the boundary's type: isinstance with a boundary class, comparisons of its kind, and
#: reading a particular boundary's own length (radius, side) instead of asking the interface.
TYPE_BRANCH = re.compile(
    r"isinstance\([^)]*\b(CircularWall|PeriodicBox|SegmentBox)\b"
    r"|(?<!dtype)\.kind\s*[!=]="
    r"|boundary\.(radius|side)\b"
)

#: Modules exempt from the rule, each checked below to still need it (empty: every module asks).
PENDING: set[str] = set()


def _outside_boundary_code():
    for path in sorted(PACKAGE.rglob("*.py")):
        rel = path.relative_to(PACKAGE).as_posix()
        if rel == "boundary.py" or rel.startswith(("boundaries/", "kernels/")):
            continue
        yield rel, path.read_text()


def _branches(text: str) -> list[str]:
    return [line.strip() for line in text.splitlines()
            if TYPE_BRANCH.search(line) and not line.lstrip().startswith(">>>")]


def test_no_module_outside_boundary_code_branches_on_the_boundary_type():
    found = {rel: hits for rel, text in _outside_boundary_code() if rel not in PENDING
             for hits in [_branches(text)] if hits}
    assert not found, f"ask the boundary, not its type: {found}"


def test_pending_exemptions_are_still_needed():
    texts = dict(_outside_boundary_code())
    for rel in PENDING:
        assert rel in texts and _branches(texts[rel]), f"{rel} no longer branches: drop it from PENDING"


@pytest.mark.parametrize("boundary", [jamkit.CircularWall(radius=4.0, kn=2.0, mu=0.3),
                                      jamkit.CircularWall(radius=4.0), jamkit.PeriodicBox(side=5.0),
                                      SegmentBox.square(5.0, kn=2.0, mu=0.3)])
def test_record_round_trip_through_the_registry(boundary):
    rec = boundary.record()
    assert BOUNDARIES[rec["kind"]] is type(boundary)
    assert boundary_from_record(rec) == boundary


def test_every_registered_boundary_implements_the_interface():
    # Instantiating an ABC subclass with a missing abstract method raises TypeError.
    for kind, cls in BOUNDARIES.items():
        b = cls.from_area(30.0)
        assert isinstance(b, Boundary) and b.kind == kind
        assert b.area == pytest.approx(30.0, rel=4 * np.finfo(float).eps)


def _wall_scene(frictional: bool) -> jamkit.Packing:
    """Disks spread around a circular wall of radius 10 (no two touching), most pressed into the wall,
    some just clear of it, plus interior disks far from it; the wall has its own K_n."""
    rng = np.random.default_rng(11)
    R, m = 10.0, 16
    ang = 2 * np.pi * np.arange(m) / m + rng.uniform(-0.05, 0.05, m)
    r = np.where(np.arange(m) % 2 == 0, 0.5, 0.7)
    u = rng.uniform(1e-4, 0.08, m)
    u[::5] = -rng.uniform(1e-4, 0.05, u[::5].size)  # just clear of the wall: no contact
    rho = R - r + u
    pos = np.column_stack((rho * np.cos(ang), rho * np.sin(ang)))
    pos = np.vstack((pos, [[0.0, 0.0], [3.0, 1.0], [-2.0, 4.0]]))
    radii = np.concatenate((r, [0.5, 0.7, 0.5]))
    law = jamkit.LinearContact(mu=0.4 if frictional else 0.0)
    return jamkit.Packing(pos, radii, boundary=jamkit.CircularWall(radius=R, kn=2.5, mu=0.3), law=law)


@pytest.mark.parametrize("frictional", [False, True])
@pytest.mark.parametrize("kernel", ["numpy", "numba"])
def test_python_wall_rule_equals_each_kernels_wall_force(kernel, frictional):
    """The numba kernel inlines the disk-wall rule (numba cannot call the Python one); this holds both
    kernels to Boundary.wall_contacts: F_k = -K_nw u_k n_k on each listed disk, nothing on the others."""
    p = _wall_scene(frictional)
    w = p.boundary.wall_contacts(p.positions, p.radii)
    knw = p.boundary.wall_law(p.law).kn
    assert 0 < w.index.size < p.n - 3  # some disks touch the wall, some near it do not
    expected = np.zeros((p.n, 2))
    expected[w.index] = -(knw * w.overlap)[:, None] * w.normal
    force, stats = System(p, kernel).forces()
    # Each side is a few roundings of the same formula: the overlap u = |x| + r - R carries absolute
    # round-off up to ~3 eps R, the force ~7 eps |F| more; 8 eps K_nw (R + max u) bounds both.
    tol = 8 * np.finfo(float).eps * knw * (p.boundary.radius + float(w.overlap.max()))
    assert np.abs(force[:, :2] - expected).max() <= tol
    if frictional:  # no springs, no slip yet: no tangential force, no torque
        assert np.abs(force[:, 2]).max() <= tol
    energy, fsum, ncont, _ = stats
    assert ncont == w.index.size
    assert fsum == pytest.approx(knw * w.overlap.sum(), rel=8 * np.finfo(float).eps * w.index.size)
    assert energy == pytest.approx(0.5 * knw * float(w.overlap @ w.overlap),
                                   rel=8 * np.finfo(float).eps * w.index.size)


def test_wall_contacts_skin_lists_potential_contacts():
    """skin > 0 lists disks within skin of the wall (the time-step bound's potential contacts), skin < 0
    only overlaps above -skin (the measured, force-bearing ones)."""
    b = jamkit.CircularWall(radius=5.0)
    pos = np.array([[4.45, 0.0], [0.0, 4.55], [-4.6, 0.0]])  # u = -0.05, +0.05, +0.1
    r = np.full(3, 0.5)
    assert b.wall_contacts(pos, r).index.tolist() == [1, 2]
    assert b.wall_contacts(pos, r, skin=0.1).index.tolist() == [0, 1, 2]
    assert b.wall_contacts(pos, r, skin=-0.07).index.tolist() == [2]
    assert jamkit.PeriodicBox(side=10.0).wall_contacts(pos + 5.0, r, skin=math.inf).index.size == 0


def test_every_registered_boundary_has_its_union_area_clipping():
    """The exact union area clips by boundary shape (each boundary's own Boundary.union_area): a boundary
    added to BOUNDARIES without its clipping fails here, not in a user's packing_fraction; and a boundary
    without one is refused with a sentence, not measured with another shape's clipping."""
    from jamkit.measure import union_area

    missing = [kind for kind, cls in BOUNDARIES.items() if cls.union_area is Boundary.union_area]
    assert not missing, f"no union-area clipping for {missing}"

    class Shapeless(jamkit.PeriodicBox):
        kind = "shapeless"
        union_area = Boundary.union_area

    p = jamkit.Packing([[1.0, 1.0]], [0.5], boundary=Shapeless(side=4.0))
    with pytest.raises(jamkit.errors.InputError, match="not implemented for a 'shapeless' boundary"):
        union_area(p)
