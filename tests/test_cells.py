"""The numba cell list (jamkit.cells) returns exactly the Verlet list: the same array as the cKDTree
reference and as an O(N^2) enumeration written here from the definition (pair i < j listed iff its
minimum-image centre distance is < r_i + r_j + skin), sorted by (i, j)."""

from __future__ import annotations

import numpy as np
import pytest

import jamkit
from jamkit import scenarios
from jamkit.cells import cell_pairs
from jamkit.neighbors import _kdtree_pairs, verlet_pairs
from jamkit.protocols import squeeze_to


def brute_pairs(pos, radii, boundary, skin):
    """All i < j with |d_ij| < r_i + r_j + skin, d_ij the minimum image (O(N^2), definition only)."""
    n = len(radii)
    out = []
    side = boundary.side if isinstance(boundary, jamkit.PeriodicBox) else None
    for i in range(n):
        for j in range(i + 1, n):
            d = pos[j] - pos[i]
            if side is not None:
                d = d - side * np.round(d / side)
            if np.hypot(d[0], d[1]) < radii[i] + radii[j] + skin:
                out.append((i, j))
    return np.array(out, dtype=np.int64).reshape(-1, 2)


@pytest.mark.parametrize("boundary", ["circle", "periodic"])
@pytest.mark.parametrize("rho, skin", [(0.5, 0.1), (0.86, 0.1), (1.4, 0.1), (0.86, 1.0)])
def test_cell_list_is_the_verlet_list(boundary, rho, skin):
    # skin 1.0 lists ~5 partners per disk, more than the first buffer (4 N pairs): the retry path.
    p = squeeze_to(scenarios.loose(300, seed=3, boundary=boundary), rho)
    got = cell_pairs(p.positions, p.radii, p.boundary, skin)
    assert got is not None and got.dtype == np.int64
    np.testing.assert_array_equal(got, brute_pairs(p.positions, p.radii, p.boundary, skin))
    np.testing.assert_array_equal(got, _kdtree_pairs(p.positions, p.radii, p.boundary, skin))


def test_periodic_pairs_across_the_edges_and_unwrapped_positions():
    # Disks straddling every edge and corner of the box, some stored outside [0, L) as a System holds
    # them between rebuilds: the minimum image must find the pairs through the boundary.
    side = 12.0
    g = np.random.default_rng(7)
    pos = np.concatenate([g.uniform(0, side, (60, 2)),
                          [[0.1, 0.1], [side - 0.2, side - 0.1], [0.2, side - 0.3], [side - 0.1, 0.3]]])
    radii = np.where(np.arange(64) % 2 == 0, 0.5, 0.7)
    shifted = pos + side * g.integers(-2, 3, pos.shape)  # the same disks, images in other boxes
    box = jamkit.PeriodicBox(side=side)
    want = brute_pairs(pos, radii, box, 0.1)
    assert {(60, 61), (60, 62), (60, 63)} <= set(map(tuple, want.tolist()))  # the corner disks meet
    np.testing.assert_array_equal(cell_pairs(shifted, radii, box, 0.1), want)


def test_strict_cutoff_and_skin_zero():
    # Centre distance exactly r_i + r_j + skin is not listed (strict <, as the kernels' d2 >= D^2 test);
    # 1e-9 closer is.
    wall = jamkit.CircularWall(radius=10.0)
    radii = np.array([0.5, 0.5, 0.7])
    pos = np.array([[0.0, 0.0], [1.25, 0.0], [0.0, 1.2 + 0.1 - 1e-9]])
    got = cell_pairs(pos, radii, wall, 0.25)
    np.testing.assert_array_equal(got, brute_pairs(pos, radii, wall, 0.25))
    assert (0, 1) not in set(map(tuple, got.tolist()))
    assert cell_pairs(pos, radii, wall, 0.0).shape == (0, 2)


def test_small_box_falls_back_and_verlet_pairs_stays_exact():
    # Fewer than 3 cells per side: the 3 x 3 stencil would visit a cell twice, so the cell list declines.
    box = jamkit.PeriodicBox(side=3.0)  # 2 cells of side >= 2 r_max + skin = 1.1
    g = np.random.default_rng(1)
    pos, radii = g.uniform(0, 3.0, (8, 2)), np.full(8, 0.5)
    assert cell_pairs(pos, radii, box, 0.1) is None
    np.testing.assert_array_equal(verlet_pairs(pos, radii, box, 0.1), brute_pairs(pos, radii, box, 0.1))
    one = verlet_pairs(np.zeros((1, 2)), np.array([0.5]), jamkit.CircularWall(radius=2.0), 0.1)
    assert one.shape == (0, 2)


def test_cell_list_declines_what_it_cannot_bin():
    # Non-finite positions (a blown-up state) and disks spread over far more cells than disks.
    wall = jamkit.CircularWall(radius=1e6)
    radii = np.full(3, 0.5)
    assert cell_pairs(np.array([[0.0, 0.0], [np.nan, 0.0], [1.0, 0.0]]), radii, wall, 0.1) is None
    assert cell_pairs(np.array([[0.0, 0.0], [1e5, 0.0], [0.9, 0.0]]), radii, wall, 0.1) is None
    np.testing.assert_array_equal(verlet_pairs(np.array([[0.0, 0.0], [1e5, 0.0], [0.9, 0.0]]), radii, wall, 0.1),
                                  [[0, 2]])


@pytest.mark.parametrize("side", [4.6, 6.1])  # cells of side >= 2 r_max + skin = 1.5: 3 and 4 per side
def test_three_and_four_cells_per_side_wrap_once(side):
    # 3 cells per side: the half stencil's wrapped neighbours (gy - 1 and gy + 1, gx + 1) are all the
    # other cells, so a scan that reached a cell pair twice or from the wrong side would list a pair twice
    # or miss it. Dense enough that every cell pair holds listed pairs.
    g = np.random.default_rng(11)
    n = int(side * side * 1.5)
    pos = g.uniform(0, side, (n, 2))
    radii = np.where(np.arange(n) % 2 == 0, 0.5, 0.7)
    box = jamkit.PeriodicBox(side=side)
    got = cell_pairs(pos, radii, box, 0.1)
    assert got is not None
    np.testing.assert_array_equal(got, brute_pairs(pos, radii, box, 0.1))


def test_every_neighbour_cell_of_a_walled_grid():
    # One disk at the centre of a 3 x 3 block of cells and one just across each of its 8 cell edges and
    # corners, each partner 1.3 away (listed: < 0.5 + 0.5 + 0.4): the half stencil reaches all 8 neighbour
    # cells, from one side or the other, and the grid's first and last rows and columns (no wrap).
    wall = jamkit.CircularWall(radius=50.0)
    c = 1.4 * 1.5  # the centre of cell (1, 1): cells of side 2 r_max + skin = 1.4
    ring = [(c + 1.3 * np.cos(a), c + 1.3 * np.sin(a)) for a in np.linspace(0, 2 * np.pi, 8, endpoint=False)]
    pos = np.array([(0.0, 0.0), (3 * 1.4, 3 * 1.4), (c, c)] + ring)  # the first two fix the grid's corners
    radii = np.full(len(pos), 0.5)
    got = cell_pairs(pos, radii, wall, 0.4)
    want = brute_pairs(pos, radii, wall, 0.4)
    assert {(2, k) for k in range(3, 11)} <= set(map(tuple, want.tolist()))
    np.testing.assert_array_equal(got, want)


def test_pair_lists_built_in_threads_at_once_are_the_serial_ones():
    # The compiled builders release the GIL (nogil), so two threads run them at the same time: they must
    # share no state. Defect caught: a module-level work buffer reused across calls (two builds then
    # write into each other's rows).
    from concurrent.futures import ThreadPoolExecutor

    scenes = [squeeze_to(scenarios.loose(1500, seed=s, boundary=b), 1.2)
              for s, b in ((1, "circle"), (2, "periodic"), (3, "circle"), (4, "periodic"))]
    serial = [cell_pairs(p.positions, p.radii, p.boundary, 0.1) for p in scenes]
    with ThreadPoolExecutor(2) as pool:
        for _ in range(3):
            threaded = list(pool.map(lambda p: cell_pairs(p.positions, p.radii, p.boundary, 0.1), scenes * 4))
            for k, got in enumerate(threaded):
                np.testing.assert_array_equal(got, serial[k % 4])
