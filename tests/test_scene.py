"""Scenes and their validation: bidisperse radii, the random loose start, and the clear InputErrors a user
gets for bad input (negative radius, mu < 0, K_n <= 0, wrong shapes, NaN, impossible densities)."""

from __future__ import annotations

import math

import numpy as np
import pytest

import jamkit
from jamkit import scenarios
from jamkit.neighbors import contact_pairs
from jamkit.scenarios import RSA_LIMIT, random_overlapping_packing

WALL = jamkit.CircularWall(radius=5.0)


# --- bidisperse radii ------------------------------------------------------------------------------

@pytest.mark.parametrize("n", [1, 2, 7, 100])
def test_bidisperse_radii(n):
    r = jamkit.bidisperse_radii(n, seed=3)
    assert r.shape == (n,)
    assert np.sum(r == 0.7) == round(0.5 * n) and np.sum(r == 0.5) == n - round(0.5 * n)
    assert np.array_equal(r, jamkit.bidisperse_radii(n, seed=3))  # seeded
    r2 = jamkit.bidisperse_radii(n, size_ratio=2.0, big_fraction=0.25, seed=1)
    assert set(np.unique(r2)) <= {0.5, 1.0} and np.sum(r2 == 1.0) == round(0.25 * n)


def test_bidisperse_radii_are_mixed():
    r = jamkit.bidisperse_radii(1000, seed=0)
    assert not np.array_equal(r, np.sort(r))  # a permutation, not big-first


@pytest.mark.parametrize("kwargs, match", [
    (dict(n=0), "positive integer"), (dict(n=-3), "positive integer"), (dict(n=2.5), "positive integer"),
    (dict(n=True), "positive integer"), (dict(n=10, size_ratio=0.9), "size ratio"),
    (dict(n=10, size_ratio=float("nan")), "size ratio"), (dict(n=10, big_fraction=1.5), "fraction"),
])
def test_bidisperse_radii_bad_input(kwargs, match):
    with pytest.raises(jamkit.InputError, match=match):
        jamkit.bidisperse_radii(**kwargs)


# --- random loose start ----------------------------------------------------------------------------

@pytest.mark.parametrize("boundary", ["circle", "periodic"])
@pytest.mark.parametrize("rho", [0.1, 0.4, RSA_LIMIT])
def test_random_loose_start(boundary, rho):
    """Eq. 5 holds exactly, no two disks overlap, every disk is inside the container, and the start is a
    pure function of the seed."""
    p = jamkit.random_loose_packing(150, rho, boundary=boundary, seed=4)
    assert p.rho_v == pytest.approx(rho, rel=1e-13)
    assert contact_pairs(p.positions, p.radii, p.boundary).shape[0] == 0
    if boundary == "circle":
        assert np.all(np.hypot(*p.positions.T) + p.radii <= p.boundary.radius)
    else:
        assert np.all((p.positions >= 0) & (p.positions < p.boundary.side))
    q = jamkit.random_loose_packing(150, rho, boundary=boundary, seed=4)
    assert np.array_equal(p.positions, q.positions) and np.array_equal(p.radii, q.radii)
    assert not np.array_equal(p.positions, jamkit.random_loose_packing(150, rho, boundary=boundary, seed=5).positions)
    # at rest, frictionless by default
    assert p.velocities is None and not p.law.frictional
    assert jamkit.measure(p)["n_contacts"] == 0


@pytest.mark.parametrize("rho", [0.55, 0.9, 0.0, -0.1])
def test_random_loose_start_refuses_impossible_densities(rho):
    """Random sequential addition jams near 0.547 for hard disks; starts above RSA_LIMIT = 0.5 (and
    non-positive densities) are refused with a suggestion, before any placement is attempted."""
    with pytest.raises(jamkit.InputError, match="random loose start needs 0 < rho_V"):
        jamkit.random_loose_packing(100, rho)


def test_random_placement_failure_is_an_input_error():
    """Even below the limit, a placement that cannot succeed says so (here a disk of radius 3 in a
    container of radius ~4.3 leaves no room for the other disk once placed off-centre)."""
    with pytest.raises(jamkit.InputError, match="could not fit"):
        jamkit.random_loose_packing(3, 0.5, size_ratio=6.0, seed=0)


def test_random_loose_start_bad_boundary():
    with pytest.raises(jamkit.InputError, match="boundary must be"):
        jamkit.random_loose_packing(10, 0.3, boundary="square")


# --- random overlapping start (the fixed-density quench) -------------------------------------------

@pytest.mark.parametrize("boundary", ["circle", "periodic"])
@pytest.mark.parametrize("rho", [0.3, 0.9, 1.5])
def test_random_overlapping_start(boundary, rho):
    """Eq. 5 holds exactly, the radii are the bidisperse mixture, every disk lies inside the circular
    container (periodic: centres in the box), and the start is a pure function of the seed."""
    p = random_overlapping_packing(300, rho, boundary=boundary, seed=4)
    assert p.rho_v == pytest.approx(rho, rel=1e-13)
    assert np.array_equal(np.sort(p.radii), np.sort(jamkit.bidisperse_radii(300, seed=4)))
    if boundary == "circle":
        assert np.all(np.hypot(*p.positions.T) + p.radii <= p.boundary.radius)
    else:
        assert np.all((p.positions >= 0) & (p.positions < p.boundary.side))
    q = random_overlapping_packing(300, rho, boundary=boundary, seed=4)
    assert np.array_equal(p.positions, q.positions)
    assert not np.array_equal(p.positions, random_overlapping_packing(300, rho, boundary=boundary, seed=5).positions)
    assert p.velocities is None and not p.law.frictional


@pytest.mark.parametrize("boundary", ["circle", "periodic"])
def test_random_overlapping_centres_are_uniform(boundary):
    """Centres are uniform over the region each disk may occupy. Kolmogorov-Smirnov on the coordinate
    that is U(0, 1) under that hypothesis: (|x| / (R - r_i))^2 in the circle (area-uniform radius),
    x / L and y / L in the box. With N = 4000 the KS critical value at significance 1e-4 is
    1.95 / sqrt(N) = 0.031; a radius drawn uniformly instead of area-uniformly gives D ~ 0.25."""
    p = random_overlapping_packing(4000, 0.9, boundary=boundary, seed=11)
    if boundary == "circle":
        samples = [(np.hypot(*p.positions.T) / (p.boundary.radius - p.radii)) ** 2,
                   (np.arctan2(p.positions[:, 1], p.positions[:, 0]) + np.pi) / (2 * np.pi)]
    else:
        samples = [p.positions[:, 0] / p.boundary.side, p.positions[:, 1] / p.boundary.side]
    crit = 1.95 / math.sqrt(p.n)
    for u in samples:
        u = np.sort(u)
        k = np.arange(1, u.size + 1) / u.size
        assert max(np.max(k - u), np.max(u - (k - 1.0 / u.size))) < crit


@pytest.mark.parametrize("kwargs, match", [
    (dict(rho_v=0.0), "0 < rho_V"), (dict(rho_v=-1.0), "0 < rho_V"), (dict(rho_v=1.7), "0 < rho_V"),
    (dict(rho_v=float("nan")), "0 < rho_V"), (dict(rho_v="0.9"), "0 < rho_V"),
    (dict(boundary="square"), "boundary must be"), (dict(n=0), "positive integer"),
    (dict(n=1, rho_v=1.5), "smaller than a disk"),
])
def test_random_overlapping_start_bad_input(kwargs, match):
    kwargs = {"n": 50, "rho_v": 0.9, **kwargs}
    with pytest.raises(jamkit.InputError, match=match):
        random_overlapping_packing(kwargs.pop("n"), kwargs.pop("rho_v"), **kwargs)


def test_cli_init_overlapping(tmp_path, capsys):
    """``jamkit init --overlapping --rho 0.9`` writes the same start as the library call; a density out of
    range is one line on stderr and exit 2."""
    from jamkit.cli import main
    from jamkit.io import load_packing

    out = tmp_path / "start.npz"
    assert main(["init", "--n", "120", "--overlapping", "--rho", "0.9", "--boundary", "periodic",
                 "--seed", "3", "--mu", "0.5", "--out", str(out)]) == 0
    p = load_packing(out)
    ref = scenarios.overlapping(120, 3, rho_v=0.9, mu=0.5, boundary="periodic")
    assert np.array_equal(p.positions, ref.positions) and p.law.mu == 0.5
    assert "random overlapping start" in capsys.readouterr().out
    assert main(["init", "--n", "120", "--overlapping", "--rho", "2.5", "--out", str(tmp_path / "x.npz")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "rho_V" in err and not (tmp_path / "x.npz").exists()


# --- Packing validation -------------------------------------------------------------------------

GOOD = dict(positions=[[0.0, 0.0], [1.2, 0.0]], radii=[0.5, 0.7], boundary=WALL)


@pytest.mark.parametrize("change, match", [
    (dict(radii=[0.5, -0.7]), "radii must be positive"),
    (dict(radii=[0.5, 0.0]), "radii must be positive"),
    (dict(radii=[0.5, float("nan")]), "NaN"),
    (dict(radii=[[0.5, 0.7]]), r"radii must have shape \(N\)"),
    (dict(radii=[]), "at least one disk"),
    (dict(positions=[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]]), r"positions must have shape \(N, 2\)"),
    (dict(positions=[0.0, 0.0]), r"positions must have shape \(N, 2\)"),
    (dict(positions=[[0.0, 0.0]]), "positions has 1 rows but radii has 2"),
    (dict(positions=[[0.0, float("nan")], [1.2, 0.0]]), "NaN or infinite"),
    (dict(positions=[[0.0, float("inf")], [1.2, 0.0]]), "NaN or infinite"),
    (dict(velocities=[[0.0, 0.0]]), "velocities must have 2 rows"),
    (dict(velocities=[[0.0, float("nan")], [0.0, 0.0]]), "NaN"),
    (dict(boundary="circle"), "boundary must be"),
    (dict(law=dict(kn=1.0)), "law must be"),
    (dict(boundary=jamkit.PeriodicBox(side=1.2)), "smaller than the periodic box side"),
])
def test_packing_rejects_bad_input(change, match):
    kwargs = {**GOOD, **change}
    with pytest.raises(jamkit.InputError, match=match):
        jamkit.Packing(**kwargs)


FRICTION = jamkit.LinearContact(mu=0.5)


@pytest.mark.parametrize("change, match", [
    (dict(spins=[0.0]), "spins must have 2 entries"),
    (dict(spring_pairs=[[0, 1]], spring_vectors=np.zeros((2, 2))), "same number of rows"),
    (dict(spring_pairs=[[1, 0]], spring_vectors=[[0.0, 0.1]]), "pairs i < j"),
    (dict(spring_pairs=[[0, 5]], spring_vectors=[[0.0, 0.1]]), "pairs i < j of existing disks"),
    (dict(spring_pairs=[[0, 1, 2]], spring_vectors=[[0.0, 0.1]]), r"spring_pairs must have shape"),
    (dict(wall_springs=np.zeros((3, 2))), "wall_springs must have 2 rows"),
    (dict(spring_pairs=[[0, 1]], spring_vectors=[[0.0, float("nan")]]), "NaN"),
])
def test_frictional_state_validation(change, match):
    with pytest.raises(jamkit.InputError, match=match):
        jamkit.Packing(**{**GOOD, "law": FRICTION, **change})


def test_packing_is_immutable_and_derived_quantities():
    p = jamkit.Packing(**GOOD)
    with pytest.raises((AttributeError, TypeError)):
        p.radii = np.ones(2)  # frozen dataclass
    with pytest.raises(ValueError):
        p.positions[0, 0] = 1.0  # read-only arrays
    assert p.masses.tolist() == pytest.approx([math.pi * 0.25, math.pi * 0.49])
    assert p.inertia.tolist() == pytest.approx([0.5 * math.pi * 0.25**2, 0.5 * math.pi * 0.49**2])
    assert p.rho_v == pytest.approx((0.25 + 0.49) / 25.0)  # Eq. 5: sum r^2 / R^2
    assert p.disk_area == pytest.approx(math.pi * 0.74)
    # frictionless packings carry no spins or springs, whatever is passed
    q = jamkit.Packing(**GOOD, spins=[1.0, 2.0])
    assert q.spins is None and q.spring_pairs is None
    # frictional ones default to rest and zero springs
    f = jamkit.Packing(**{**GOOD, "law": FRICTION})
    assert f.spins.tolist() == [0.0, 0.0] and f.spring_pairs.shape == (0, 2) and f.wall_springs.shape == (2, 2)


def test_periodic_positions_are_wrapped():
    p = jamkit.Packing([[-0.5, 4.5], [9.0, -3.0]], [0.5, 0.5], boundary=jamkit.PeriodicBox(side=4.0))
    assert np.allclose(p.positions, [[3.5, 0.5], [1.0, 1.0]])
    assert np.all((p.positions >= 0) & (p.positions < 4.0))


# --- law and boundary validation -----------------------------------------------------------------

@pytest.mark.parametrize("kwargs, match", [
    (dict(kn=0.0), "K_n must be > 0"), (dict(kn=-1.0), "K_n must be > 0"),
    (dict(kn=float("nan")), "finite"), (dict(kn=float("inf")), "finite"),
    (dict(mu=-0.1), "mu must be >= 0"), (dict(mu=float("nan")), "finite"),
    (dict(ks_ratio=-0.5), "ks_ratio"), (dict(normal_damping=-0.1), "damping"),
    (dict(tangential_damping=-1.0), "damping"),
])
def test_law_rejects_bad_parameters(kwargs, match):
    with pytest.raises(jamkit.InputError, match=match):
        jamkit.LinearContact(**kwargs)


def test_law_properties_and_restitution_maps():
    law = jamkit.LinearContact(kn=2.0, mu=0.3)
    assert law.ks == 1.0 and law.frictional and not law.damped
    assert not jamkit.LinearContact().frictional
    e = 0.6
    law = jamkit.LinearContact.with_restitution(e, kn=5.0)
    assert law.normal_damping == law.tangential_damping == pytest.approx(jamkit.law.damping_ratio_from_restitution(e))
    assert jamkit.law.restitution_from_damping_ratio(law.normal_damping) == pytest.approx(e, rel=1e-12)
    assert jamkit.law.damping_ratio_from_restitution(1.0) == 0.0
    for bad in (0.0, -0.2, 1.5):
        with pytest.raises(jamkit.InputError, match="restitution"):
            jamkit.law.damping_ratio_from_restitution(bad)
    for bad in (1.0, -0.1, 2.0):
        with pytest.raises(jamkit.InputError, match="damping ratio"):
            jamkit.law.restitution_from_damping_ratio(bad)


@pytest.mark.parametrize("make, match", [
    (lambda: jamkit.CircularWall(radius=0.0), "radius must be a positive"),
    (lambda: jamkit.CircularWall(radius=-2.0), "radius must be a positive"),
    (lambda: jamkit.CircularWall(radius=float("nan")), "radius must be a positive"),
    (lambda: jamkit.CircularWall(radius=3.0, kn=0.0), "kn must be a positive"),
    (lambda: jamkit.CircularWall(radius=3.0, mu=-1.0), "mu must be >= 0"),
    (lambda: jamkit.PeriodicBox(side=0.0), "side must be a positive"),
    (lambda: jamkit.PeriodicBox(side=float("inf")), "side must be a positive"),
    (lambda: jamkit.CircularWall(radius=3.0).scaled(0.0), "scale factor"),
    (lambda: jamkit.PeriodicBox(side=3.0).with_area(-1.0), "area"),
])
def test_boundaries_reject_bad_parameters(make, match):
    with pytest.raises(jamkit.InputError, match=match):
        make()


def test_boundary_geometry():
    w = jamkit.CircularWall(radius=2.0)
    assert w.area == pytest.approx(4 * math.pi) and w.perimeter == pytest.approx(4 * math.pi)
    assert w.scaled(0.5).radius == 1.0 and w.with_area(math.pi).radius == pytest.approx(1.0)
    b = jamkit.PeriodicBox(side=4.0)
    assert b.area == 16.0 and b.with_area(4.0).side == 2.0
    d = b.displacement(np.array([[3.9, -2.1], [2.0, 0.0]]))
    assert np.allclose(d[0], [-0.1, 1.9]) and abs(abs(d[1, 0]) - 2.0) < 1e-15


@pytest.mark.parametrize("seed", [-1, 1.5, "3", True])
def test_a_bad_seed_is_an_input_error_not_numpy_s(seed):
    # Defect: numpy's own ValueError/TypeError for a negative or non-integer seed leaked out of the API.
    with pytest.raises(jamkit.InputError, match="seed"):
        jamkit.random_loose_packing(10, 0.3, seed=seed)
    with pytest.raises(jamkit.InputError, match="seed"):
        jamkit.scenarios.random_overlapping_packing(10, 0.9, seed=seed)


@pytest.mark.parametrize("rho", [0, -0.5, float("nan"), float("inf")])
def test_squeeze_to_an_impossible_density_is_an_input_error(rho):
    from jamkit.protocols import squeeze_to
    from jamkit.scenarios import loose

    with pytest.raises(jamkit.InputError, match="density"):
        squeeze_to(loose(10, 1), rho)
