"""SegmentBox, the container of flat walls: its wall rule in both kernels, hand-computed forces, a disk in
a corner, energy conservation, and a compression that jams with the isostatic contact count and a wall
pressure equal to the virial pressure.

Defects planted (each seen to fail, then reverted; see the branch report): the numba box loop skipping
every wall after the first one a disk touches (a corner loses a contact); the numba frictional box
reading every wall's spring from slot 0; the NumPy kernel scattering wall forces with fancy-index
``-=`` (a corner disk keeps only one wall's force); the box's perimeter halved; the wall's own K_n
ignored (the disks' used) in kernel_params.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import jamkit
from jamkit.boundaries import BOUNDARIES, SegmentBox, boundary_from_record
from jamkit.dynamics import integrate
from jamkit.errors import InputError
from jamkit.kernels import kernel_params, numba_fast, numpy_ref
from jamkit.measure import contacts, rattlers, union_area
from jamkit.neighbors import verlet_pairs
from jamkit.protocols import jam_at_pressure
from jamkit.scenarios import loose
from jamkit.system import System

EPS = np.finfo(float).eps
KERNELS = (numpy_ref, numba_fast)


def _call(kernel, p, dq=None, springs=None, vel=None):
    """One force call of ``kernel`` on packing ``p`` (dq, wall springs and generalised velocities given)."""
    params = kernel_params(p)
    pairs = verlet_pairs(p.positions, p.radii, p.boundary, 0.1)
    pos = np.array(p.positions)
    if not p.law.frictional:
        return kernel.frictionless_forces(pos, vel, p.radii, p.masses, pairs, params)
    n = p.n
    dq = np.zeros((n, 3)) if dq is None else dq
    vel = np.zeros((n, 3)) if vel is None else vel
    walls = np.zeros((n, 2 * p.boundary.wall_slots)) if springs is None else springs
    return kernel.frictional_forces(pos, vel, dq, p.radii, p.masses, pairs, np.zeros((pairs.shape[0], 2)),
                                    walls, params)


# --- the boundary itself --------------------------------------------------------------------------

def test_box_geometry_by_hand():
    """A 4 x 2 rectangle: area 8, perimeter 12, inradius 1; walls bottom, right, top, left."""
    b = SegmentBox.rectangle(4.0, 2.0, kn=3.0, mu=0.2)
    assert (b.area, b.perimeter, b.size, b.wall_slots) == (8.0, 12.0, 1.0, 4)
    assert np.array_equal(b.walls, [[0, -1, 1], [1, 0, 2], [0, 1, 1], [-1, 0, 2]])
    half = b.scaled(0.5)
    assert half.vertices == ((-1.0, -0.5), (1.0, -0.5), (1.0, 0.5), (-1.0, 0.5)) and half.kn == 3.0
    assert b.with_area(2.0).area == pytest.approx(2.0, rel=4 * EPS)
    # An off-centre triangle scales about its centroid (1, 1): that point stays where it is.
    t = SegmentBox(((0.0, 0.0), (3.0, 0.0), (0.0, 3.0)))
    assert np.allclose(t.centre, [1.0, 1.0]) and np.allclose(t.scaled(2.0).centre, [1.0, 1.0])
    assert t.scaled(2.0).area == pytest.approx(4 * t.area)


@pytest.mark.parametrize("vertices, says", [
    (((0, 0), (0, 1), (1, 1), (1, 0)), "counter-clockwise"),     # clockwise
    (((0, 0), (2, 0), (1, 1), (2, 2), (0, 2)), "convex"),         # a dent
    (((0, 0), (1, 0)), "at least 3"),
    (((0, 0), (1, 0), (math.nan, 1)), "finite"),
])
def test_bad_polygons_are_refused(vertices, says):
    with pytest.raises(InputError, match=says):
        SegmentBox(vertices)


def test_square_record_round_trip_and_other_shapes_refused():
    b = SegmentBox.square(6.0, kn=2.0, mu=0.1).scaled(0.9)  # compression keeps it a centred square
    assert BOUNDARIES["box"] is SegmentBox and boundary_from_record(b.record()) == b
    with pytest.raises(InputError, match="square box"):
        SegmentBox.rectangle(4.0, 2.0).record()
    with pytest.raises(InputError, match="axis-aligned"):
        SegmentBox(((0.0, 0.0), (3.0, 0.0), (0.0, 3.0))).lammps(jamkit.LinearContact(), "gran/hooke")


def test_random_centres_lie_inside_every_wall():
    b = SegmentBox(((0.0, 0.0), (6.0, 0.0), (5.0, 4.0), (1.0, 4.0)))  # a trapezoid: a hopper's shape
    r = np.full(500, 0.5)
    x = b.random_centres(np.random.default_rng(0), r)
    w = b.walls
    assert np.all(x @ w[:, :2].T <= w[:, 2] - 0.5)
    with pytest.raises(InputError, match="too small"):
        SegmentBox.square(1.0).random_centres(np.random.default_rng(0), np.array([0.5]))


def test_disks_wholly_outside_are_refused():
    b = SegmentBox.square(4.0)
    jamkit.Packing([[0.0, -2.4]], [0.5], boundary=b)  # centre beyond the wall, the disk still reaches in
    with pytest.raises(InputError, match="wholly outside the box"):
        jamkit.Packing([[0.0, -2.6]], [0.5], boundary=b)


def test_union_area_of_disks_cut_by_the_walls_by_hand():
    """A disk centred on a corner: a quarter of it is inside (pi r^2 / 4). A disk whose centre is h
    inside one wall: the disk minus the circular segment beyond the wall, r^2 acos(h / r) - h sqrt(r^2 - h^2)."""
    b = SegmentBox.square(10.0)
    corner = jamkit.Packing([[5.0, 5.0]], [0.5], boundary=b)
    assert union_area(corner) == pytest.approx(math.pi * 0.25 / 4, rel=1e-12)
    r, h = 0.7, 0.3
    edge = jamkit.Packing([[0.0, -5.0 + h]], [r], boundary=b)
    beyond = r * r * math.acos(h / r) - h * math.sqrt(r * r - h * h)
    assert union_area(edge) == pytest.approx(math.pi * r * r - beyond, rel=1e-12)


# --- the wall law in both kernels, by hand ----------------------------------------------------------

@pytest.mark.parametrize("kernel", KERNELS, ids=lambda k: k.NAME)
@pytest.mark.parametrize("own", [True, False], ids=["wall's own kn, mu", "disks' kn, mu"])
def test_disk_on_the_floor_by_hand(kernel, own):
    """A disk (r = 0.5) pressed u = 0.02 into the floor of a 10 x 10 box. The wall's own law K_n = 2.5,
    mu = 0.3 (or, with None, the disks' K_n = 1, mu = 0.5); K_s = ks_ratio K_n = 0.5 K_n.

    Normal: F_y = K_n u = 0.05 (own) / 0.02 (disks'). Tangential, after the disk moves dq_x = 0.001 with
    no spin: spring -0.001 (the wall's surface relative to the disk's), force K_s (-0.001) = -0.00125 /
    -0.0005, under the cap mu K_n u = 0.015 / 0.01; torque a f_x with lever a = r - u/2 = 0.49 (the
    friction acts at the bottom), stored as tau / r. Sliding (dq_x = 0.1): |f_t| = mu K_n u."""
    kn, mu = (2.5, 0.3) if own else (1.0, 0.5)
    box = SegmentBox.square(10.0, kn=2.5, mu=0.3) if own else SegmentBox.square(10.0)
    law = jamkit.LinearContact(kn=1.0, mu=0.5)
    x = [[1.0, -5.0 + 0.5 - 0.02]]
    # u is a difference of numbers ~ 5 (the wall's offset, the centre): round-off up to ~8 eps 5.5 in u.
    du = 8 * EPS * 5.5
    fr = _call(kernel, jamkit.Packing(x, [0.5], boundary=box))
    assert fr[0][0] == pytest.approx([0.0, kn * 0.02], abs=kn * du)
    assert fr[1][2] == 1.0
    p = jamkit.Packing(x, [0.5], boundary=box, law=law)
    dq = np.array([[0.001, 0.0, 0.0]])
    force, _, walls, stats = _call(kernel, p, dq=dq)
    ks = 0.5 * kn
    assert force[0, 1] == pytest.approx(kn * 0.02, abs=kn * du)
    assert force[0, ::2] == pytest.approx([-ks * 0.001, 0.49 * (-ks * 0.001) / 0.5], rel=du / 0.49)
    assert walls[0] == pytest.approx([-0.001, 0, 0, 0, 0, 0, 0, 0], abs=1e-16)  # slot 0: the floor
    assert stats[0] == pytest.approx(0.5 * kn * 0.02**2 + 0.5 * ks * 0.001**2, rel=1e-12)
    force, _, walls, _ = _call(kernel, p, dq=np.array([[0.1, 0.0, 0.0]]))
    assert force[0, 0] == pytest.approx(-mu * kn * 0.02, rel=1e-12)
    assert walls[0, 0] == pytest.approx(-mu * kn * 0.02 / ks, rel=1e-12)  # the spring held at the cap


@pytest.mark.parametrize("kernel", KERNELS, ids=lambda k: k.NAME)
def test_a_disk_in_a_corner_touches_two_walls(kernel):
    """Bottom-left corner of a 10 x 10 box: u = 0.03 into the floor (wall 0), 0.01 into the left wall
    (wall 3). F = K_n (0.01, 0.03); two contacts; E = K_n (0.03^2 + 0.01^2) / 2. With friction and a move
    dq = (0.002, -0.001): the floor's spring (-0.002, 0) in slot 0, the left wall's (0, 0.001) in slot 3.
    From springs (0.001, 0) and (0, 0.002) instead (K_s = 0.5, no sliding at mu = 10): springs (-0.001, 0)
    and (0, 0.003); force (0.01 - 0.0005, 0.03 + 0.0015); torque a_0 (-0.0005) + a_3 (-0.0015) with
    levers a_0 = 0.485, a_3 = 0.495 (both frictions turn the disk clockwise), stored as tau / r."""
    box = SegmentBox.square(10.0)
    x = [[-5.0 + 0.5 - 0.01, -5.0 + 0.5 - 0.03]]
    force, stats = _call(kernel, jamkit.Packing(x, [0.5], boundary=box))
    assert force[0] == pytest.approx([0.01, 0.03], rel=1e-12)
    assert stats[2] == 2.0 and stats[0] == pytest.approx(0.5 * (0.03**2 + 0.01**2), rel=1e-12)
    p = jamkit.Packing(x, [0.5], boundary=box, law=jamkit.LinearContact(mu=10.0))  # no sliding
    _, _, walls, stats = _call(kernel, p, dq=np.array([[0.002, -0.001, 0.0]]))
    assert walls[0] == pytest.approx([-0.002, 0, 0, 0, 0, 0, 0, 0.001], abs=1e-15)
    assert stats[2] == 2.0
    w = box.wall_contacts(p.positions, p.radii)
    assert w.index.tolist() == [0, 0] and w.wall.tolist() == [0, 3]
    old = np.array([[0.001, 0, 0, 0, 0, 0, 0, 0.002]])
    force, _, walls, _ = _call(kernel, p, dq=np.array([[0.002, -0.001, 0.0]]), springs=old)
    assert walls[0] == pytest.approx([-0.001, 0, 0, 0, 0, 0, 0, 0.003], abs=1e-15)
    torque = 0.485 * -0.0005 + 0.495 * -0.0015
    assert force[0] == pytest.approx([0.0095, 0.0315, torque / 0.5], rel=1e-12)


def _random_box_scene(seed: int, n: int, frictional: bool, damped: bool):
    """Disks scattered in a random box (some pressed into walls and corners), random springs, velocities
    and increments, the wall's own law half of the time."""
    g = np.random.default_rng(seed)
    width, height = g.uniform(3.0, 8.0, 2)
    kw = dict(kn=float(g.choice([1.0, 2.0])), mu=float(g.uniform(0.1, 1.0))) if g.random() < 0.5 else {}
    box = SegmentBox.rectangle(width, height, **kw)
    radii = g.choice([0.5, 0.7], n)
    pos = g.uniform(-1.0, 1.0, (n, 2)) * [width / 2 + 0.2, height / 2 + 0.2]
    xi = (float(g.uniform(0, 0.9)), float(g.uniform(0, 0.9))) if damped else (0.0, 0.0)
    law = jamkit.LinearContact(kn=float(g.choice([1.0, 1e3])), mu=float(g.uniform(0.05, 1.0)) if frictional else 0.0,
                               normal_damping=xi[0], tangential_damping=xi[1])
    p = jamkit.Packing(pos, radii, boundary=box, law=law)
    dof = 3 if frictional else 2
    vel = g.normal(0, 0.1, (n, dof)) * math.sqrt(law.kn)
    return p, vel, g.normal(0, 0.01, (n, dof)), g.normal(0, 0.03, (n, 8))


@settings(max_examples=40, deadline=None, derandomize=True, database=None)
@given(seed=st.integers(0, 2**31 - 1), n=st.integers(1, 40), frictional=st.booleans(), damped=st.booleans())
def test_kernels_agree_in_a_box(seed, n, frictional, damped):
    """numba equals the NumPy reference in a box: forces, torques, wall springs and stats to 1e-12 (the
    tolerance and its reason: tests/test_kernels.py)."""
    p, vel, dq, walls = _random_box_scene(seed, n, frictional, damped)
    if frictional:
        a, b = (_call(k, p, dq=dq, springs=walls, vel=vel) for k in KERNELS)
        fa, fb, wa, wb, sa, sb = a[0], b[0], a[2], b[2], a[3], b[3]
        assert np.abs(wa - wb).max() <= 1e-12 * max(np.abs(wa).max(), 1e-300)
    else:
        a, b = (_call(k, p, vel=vel[:, :2] if p.law.damped else None) for k in KERNELS)
        (fa, sa), (fb, sb) = a, b
    assert np.abs(fa - fb).max(initial=0) <= 1e-12 * max(np.abs(fa).max(initial=0), 1e-300)
    assert sa[2] == sb[2]
    for k in (0, 1, 3):
        assert sb[k] == pytest.approx(sa[k], rel=1e-12, abs=1e-300)


@pytest.mark.parametrize("kernel", KERNELS, ids=lambda k: k.NAME)
def test_kernel_wall_force_is_the_python_rule(kernel):
    """Disks at rest, none touching another: each kernel's force is -K_nw sum_s u_s n_s over the
    contacts segment_wall_contacts lists, and the stats count them. Units K_n d_S; the overlap is a
    difference of numbers of size ~ the box, so round-off ~ 8 eps K_nw (half width + max u)."""
    box = SegmentBox.rectangle(6.0, 4.0, kn=2.5)
    x = np.array([[-2.55, -1.6], [2.6, 0.0], [0.0, 1.52], [-2.62, 1.58], [0.0, 0.0], [2.45, -1.49]])
    r = np.array([0.5, 0.5, 0.5, 0.7, 0.7, 0.5])
    p = jamkit.Packing(x, r, boundary=box)
    w = box.wall_contacts(x, r)
    assert np.bincount(w.index).max() == 2 and 0 < w.index.size  # corners and single walls
    expected = np.zeros((p.n, 2))
    np.add.at(expected, w.index, -(2.5 * w.overlap)[:, None] * w.normal)
    force, stats = _call(kernel, p)
    assert np.abs(force - expected).max() <= 8 * EPS * 2.5 * (3.0 + w.overlap.max())
    assert stats[2] == w.index.size


# --- dynamics and statics in a box ------------------------------------------------------------------

def _gas(seed: int = 5) -> jamkit.Packing:
    g = np.random.default_rng(seed)
    p = loose(16, seed, rho_v=0.3, boundary="box")
    return p.replace(velocities=g.normal(0.0, 0.3, (p.n, 2)))


def test_energy_is_conserved_to_second_order_in_a_box():
    """Frictionless, undamped disks bouncing off each other and the walls (corners included) under
    velocity Verlet: the force is the gradient of the energy the kernel reports, so the energy error is
    second order. Inside a contact of frequency omega, Verlet keeps H (1 - (omega dt)^2 / 4)-like shadow
    energy: an error up to (omega dt)^2 / 4 of the contact's energy. At a contact's onset (a kink in the
    force) the trapezoidal velocity update errs by up to omega^2 v dt^2 / 8, again <= (omega dt)^2 / 4 of
    the pair's kinetic energy, times a factor in [0, 1] set by where in the step the onset falls. So the
    largest error is <= (omega_max dt)^2 / 2 of the energy, and halving dt divides it by 4 up to that
    phase factor: by at least 2. An inconsistent force (a wrong wall normal, a lost corner contact, a
    force not the gradient of the reported energy) leaves an O(1) error that does not fall with dt.
    omega_max^2 = 2 K_n / m_S, the stiffest pair (two small disks; a wall contact has K_n / m)."""
    p = _gas()
    t0 = p.time_unit
    omega2 = 2.0 * p.law.kn / p.masses.min()
    errs = []
    for dt in (0.04 * t0, 0.02 * t0):
        _, e = integrate(p, dt, int(round(30 * t0 / dt)), kernel="numba", record_energy=True)
        errs.append(float(np.max(np.abs(e - e[0]))) / e[0])
    assert jamkit.contacts(p).wall_index.size == 0  # the walls are met during the run, not at its start
    assert errs[0] <= omega2 * (0.04 * t0) ** 2 / 2 and errs[0] / errs[1] >= 2.0, errs


@pytest.fixture(scope="module")
def jammed_in_a_box() -> jamkit.Packing:
    """A pressure-targeted jamming packing of 60 frictionless disks in a square box, P* ~ 1e-5."""
    return jam_at_pressure(loose(60, seed=3, boundary="box"), 1e-5, d_rho=0.02, kernel="numba").packing


def test_jammed_box_is_isostatic(jammed_in_a_box):
    """At the jamming point a frictionless packing in a fixed box is isostatic plus the one contact that
    lets positive forces balance (2 N' equations of force balance need 2 N' + 1 unknowns for a nonzero
    solution): N_C' + N_W' = 2 N' + 1 over the N' non-rattlers. So Z' = 2 N_C' / N' (z_no_rattlers) is
    4 + 2 (1 - N_W') / N' there: near 4, less the walls' share. Above jamming, contacts are added as
    Delta Z ~ 3.5 sqrt(Delta phi) (O'Hern et al. 2003), with Delta phi ~ P* / K* ~ 2e-5 here: 0.016, or
    0.4 contacts among N' ~ 50 disks; so the excess N_C' + N_W' - (2 N' + 1) is 0 or 1."""
    p = jammed_in_a_box
    c = contacts(p)
    rat = rattlers(p, c)
    live = ~rat
    n_live = int(live.sum())
    nc = int(np.sum(live[c.pairs[:, 0]] & live[c.pairs[:, 1]]))
    nw = int(np.sum(live[c.wall_index]))
    assert nw > 0 and np.bincount(c.wall_index).max() <= 2
    excess = nc + nw - (2 * n_live + 1)
    assert excess in (0, 1), (nc, nw, n_live)
    z_iso = 4.0 + 2.0 * (1 - nw) / n_live
    assert jamkit.measure(p)["z_no_rattlers"] == pytest.approx(z_iso + 2.0 * excess / n_live, rel=4 * EPS)


def test_wall_pressure_equals_the_virial_pressure_in_a_box(jammed_in_a_box):
    """Static equilibrium in a square box of half side h (A* = 4 h^2, perimeter 8 h): summing the
    exact stress tensor's moments over disks, the disk-disk terms cancel (both disks share the contact
    point) and what is left are the wall forces at their contact points, n_s.x_C = h + u_s / 2, and
    the net forces F_a at the centres. So P_stress = P_wall + sum_s K_n u_s^2 / (4 A*) + R, with
    |R| <= sum_a |x_a| |F_a| / (2 A*) from the residual forces of the relaxed state."""
    p = jammed_in_a_box
    m = jamkit.measure(p)
    c = contacts(p)
    force, _ = System(p, "numpy").forces()
    area = p.boundary.area
    residual = float(np.sum(np.hypot(*p.positions.T) * np.hypot(*force.T))) / (2 * area)
    predicted = m["p_wall"] + float(np.sum(c.wall_fn * c.wall_u)) / (4 * area)
    roundoff = 64 * EPS * m["p_wall"]
    assert abs(m["p_stress"] - predicted) <= residual + roundoff, (m["p_stress"], predicted, residual)
    assert m["p_wall"] == pytest.approx(float(np.sum(c.wall_fn)) / (8 * p.boundary.size), rel=4 * EPS)


def test_newton_hessian_in_a_box_is_the_kernels(jammed_in_a_box):
    """Newton's analytic Hessian (flat walls: K_nw n n^T per wall contact, no geometric term, two blocks
    for a corner disk) equals the central differences of the reference kernel's forces (conftest.hessian,
    step h = 1e-7) on the non-rattlers; its rattler rows are K_n I and it carries the tiny shift
    NEWTON_SHIFT K_n on the diagonal. The differences' error is round-off: each overlap is computed from
    coordinates up to |x|_max ~ 6 d_S, so it carries ~ eps |x|_max, and a force difference over 2 h
    errs by a few eps |x|_max K_n / h (~5e-8 K_n; truncation, h^2 K_n / u, is far smaller). A lost corner
    block (K_n) or a spurious curvature term K_n u / R for a flat wall (~1e-6 K_n here) exceeds it."""
    from conftest import hessian

    from jamkit import constants
    from jamkit.newton import elastic_hessian

    p = jammed_in_a_box
    s = System(p, "numpy")
    H, ratt = elastic_hessian(s)
    live = np.repeat(~ratt, 2)
    assert np.bincount(p.boundary.wall_contacts(p.positions, p.radii).index).max() == 2  # a corner disk
    expected = hessian(p)[np.ix_(live, live)] + constants.NEWTON_SHIFT * p.law.kn * np.eye(int(live.sum()))
    tol = 4 * EPS * float(np.abs(p.positions).max()) * p.law.kn / 1e-7
    assert np.abs(H.toarray()[np.ix_(live, live)] - expected).max() <= tol


@pytest.mark.parametrize("mu", [0.0, 0.5])
def test_compiled_fire_loop_repeats_the_python_loop_in_a_box(monkeypatch, mu):
    """numba_fast.fire_segment steps the box's walls through the same kernels as the Python FIRE loop:
    the same steps and bit-identical positions and (N, 8) wall springs (tests/test_fire_loop.py's rule)."""
    import importlib

    from jamkit.protocols import scale_container, squeeze_to

    fire_module = importlib.import_module("jamkit.relax.fire")
    start = scale_container(jamkit.relax(squeeze_to(loose(120, 4, mu=mu, boundary="box"), 0.84))[0], 0.995)
    out = []
    for compiled in (False, True):
        monkeypatch.setattr(fire_module, "COMPILED_LOOP", compiled)
        out.append(jamkit.relax(start, kernel="numba"))
    (qa, ra), (qb, rb) = out
    assert ra.steps == rb.steps and ra.reason == rb.reason
    assert np.array_equal(qa.positions, qb.positions)
    if mu:
        assert qa.wall_springs.shape == (120, 8) and np.any(qa.wall_springs != 0)
        assert np.array_equal(qa.wall_springs, qb.wall_springs)
