"""phi (Eq. 6): exact area of the union of disks, by two independent exact methods."""

import math

import numpy as np
import pytest

import jamkit
from jamkit.boundaries.union import neighbour_lists, power_cell_union_area
from jamkit.measure import contact_number_density, force_distribution, union_area
from jamkit.neighbors import contact_pairs
from jamkit.scenarios import dense


def lens(r1, r2, d):
    """Analytic area of the intersection of two disks at centre distance d."""
    a1 = r1 * r1 * math.acos((d * d + r1 * r1 - r2 * r2) / (2 * d * r1))
    a2 = r2 * r2 * math.acos((d * d + r2 * r2 - r1 * r1) / (2 * d * r2))
    return a1 + a2 - 0.5 * math.sqrt((-d + r1 + r2) * (d + r1 - r2) * (d - r1 + r2) * (d + r1 + r2))


@pytest.mark.parametrize("boundary", [jamkit.CircularWall(radius=5.0), jamkit.PeriodicBox(side=10.0)])
def test_two_disk_lens(boundary):
    p = jamkit.Packing([[1.0, 1.0], [1.9, 1.0]], [0.5, 0.7], boundary=boundary)
    exact = math.pi * (0.25 + 0.49) - lens(0.5, 0.7, 0.9)
    assert union_area(p) == pytest.approx(exact, rel=1e-13)


def test_disk_cut_by_the_wall():
    # A disk of radius r centred at distance d from the centre of a container of radius R: the part
    # inside is the disk minus the lens it shares with the exterior = lens(R, r, d).
    R, r, d = 3.0, 0.5, 2.8
    p = jamkit.Packing([[d, 0.0]], [r], boundary=jamkit.CircularWall(radius=R))
    assert union_area(p) == pytest.approx(lens(R, r, d), rel=1e-13)


def test_green_and_power_cell_methods_agree_on_a_dense_packing():
    """Two exact methods (Green's theorem on boundary arcs; disk ∩ power cell) on a packing with many
    triple overlaps, moved away from the wall so that both apply: round-off only (~N eps)."""
    p = dense(200, 1.1, seed=3)
    q = p.replace(boundary=jamkit.CircularWall(radius=p.boundary.radius + 2.0))
    neighbours = neighbour_lists(contact_pairs(q.positions, q.radii, q.boundary), q.n)
    a, b = union_area(q), power_cell_union_area(q.positions, q.radii, neighbours, q.boundary.displacement)
    assert a == pytest.approx(b, rel=1e-12)
    assert a < q.disk_area  # overlaps are removed once


def test_periodic_union_against_a_grid():
    p = dense(80, 1.0, seed=2, boundary="periodic")
    L, h = p.boundary.side, 0.01
    xs = np.arange(0, L, h) + h / 2
    cov = np.zeros((xs.size, xs.size), bool)
    for (x, y), r in zip(p.positions, p.radii):
        # Only the grid rows and columns within r of the centre (wrapped), the rest cannot be covered.
        ix = np.arange(math.floor((x - r) / h) - 1, math.ceil((x + r) / h) + 2) % xs.size
        iy = np.arange(math.floor((y - r) / h) - 1, math.ceil((y + r) / h) + 2) % xs.size
        ix, iy = np.unique(ix), np.unique(iy)
        dx = (xs[ix] - x + L / 2) % L - L / 2
        dy = (xs[iy] - y + L / 2) % L - L / 2
        cov[np.ix_(iy, ix)] |= dy[:, None] ** 2 + dx[None, :] ** 2 < r * r
    # Midpoint-grid error: cells cut by a boundary arc, ~ perimeter * h / 2 in the worst case, with
    # cancellation in practice; bound it by perimeter * h / 4.
    perimeter = 2 * math.pi * p.radii.sum()
    assert abs(union_area(p) - cov.sum() * h * h) < perimeter * h / 4


def test_phi_below_rho_and_eq8():
    p = dense(100, 0.95, seed=1)
    m = jamkit.measure(p, phi=True)
    assert m["phi"] < m["rho_v"]
    # Eq. 8: rho_NC = Z rho_V / (2 <A_G>), <A_G> = A / N.
    assert contact_number_density(p) == pytest.approx(m["z"] * m["rho_v"] / (2 * p.disk_area / p.n), rel=1e-14)
    x, dens = force_distribution(p, bins=20)
    assert np.sum(dens * (x[1] - x[0])) == pytest.approx(1.0)
