"""Verlet pair lists from a numba cell list: the same list as :func:`jamkit.neighbors.verlet_pairs`'s
cKDTree path, built 2-3x faster (benchmarks/pairlist.py).

Disks are binned by a counting sort into square cells of side >= c = 2 r_max + skin, so every pair
closer than r_i + r_j + skin lies in the same or an adjacent cell. The disks' coordinates are copied
into cell order and the cells are scanned once each over a half stencil (the cell itself and 4 of its 8
neighbours), so every pair is tested once, reading consecutive memory (the row-by-row scan over the
3 x 3 stencil it replaced tested each pair twice and read disk j at random: 0.34-0.63x its time at
N = 2000 with warm caches, 0.57-0.73x with cold ones; benchmarks/README.md, "The paper run's fixed
costs").
The pairs found are then put in (i, j) order by a counting sort on i and an insertion sort of each
row (rows are short: a handful of partners). The result is the sorted (M, 2) int64 array i < j the
kernels expect, identical to the cKDTree path (tests/test_cells.py), so the choice of builder changes
no result.

Memory (bytes per disk): the list itself is 16 bytes per pair, 27 B per disk at rho_V = 0.86 (1.67
pairs per disk with the default skin) and 52 B at rho_V = 1.6 (3.24 pairs). A build holds, briefly, the
bins (cell index and sorted order, 8 B each per disk; start offsets, 8 B per cell, cells <= 4 N + 64),
the coordinates and radii in cell order (24 B per disk), a buffer of 4 N + 16 pairs (64 B per disk)
that the sorted list is copied from and the row offsets (16 B per disk): <= ~180 B per disk above the
list, freed when the build returns."""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .boundary import Boundary

__all__ = ["cell_pairs", "morton_order"]


@njit(cache=True, nogil=True)
def _bin(x, y, x0, y0, inv, nx, ny):
    """Counting sort of disks into cells: (cell of each disk, disks ordered by cell, cell starts)."""
    n = x.shape[0]
    cell = np.empty(n, np.int64)
    start = np.zeros(nx * ny + 1, np.int64)
    for k in range(n):
        cx = min(max(int((x[k] - x0) * inv), 0), nx - 1)
        cy = min(max(int((y[k] - y0) * inv), 0), ny - 1)
        cell[k] = cx * ny + cy
        start[cell[k] + 1] += 1
    for c in range(nx * ny):
        start[c + 1] += start[c]
    fill = start[:-1].copy()
    order = np.empty(n, np.int64)
    for k in range(n):  # k ascending: each cell lists its disks in index order (deterministic)
        order[fill[cell[k]]] = k
        fill[cell[k]] += 1
    return cell, order, start


@njit(inline="always")  # inlined into _pairs: no cache of its own to load in each process
def _forward_ranges(gx, gy, nx, ny, start, periodic, ranges):
    """The half stencil of cell (gx, gy): rows 1.. of ``ranges`` (5, 2) get the [lo, hi) ranges of the
    cell-sorted order that hold the cells after it, (gx, gy + 1) and (gx + 1, gy - 1 .. gy + 1); row 0
    gets the end of the cell itself (its start is the caller's, per disk). Returns the rows used. With
    walls (gx, gy + 1) directly follows the cell and the three cells of column gx + 1 are consecutive,
    so two ranges cover the five cells; in a periodic box the neighbours wrap, one range each."""
    c = gx * ny + gy
    if not periodic:
        ranges[0, 1] = start[c + 2] if gy + 1 < ny else start[c + 1]
        if gx + 1 >= nx:
            return 1
        ranges[1, 0] = start[(gx + 1) * ny + max(gy - 1, 0)]
        ranges[1, 1] = start[(gx + 1) * ny + min(gy + 1, ny - 1) + 1]
        return 2
    ranges[0, 1] = start[c + 1]
    hx = (gx + 1) % nx
    ranges[1, 0], ranges[1, 1] = start[gx * ny + (gy + 1) % ny], start[gx * ny + (gy + 1) % ny + 1]
    for b in range(3):  # column gx + 1, rows gy - 1, gy, gy + 1 (wrapped)
        h = hx * ny + (gy + ny - 1 + b) % ny
        ranges[2 + b, 0], ranges[2 + b, 1] = start[h], start[h + 1]
    return 5


@njit(cache=True, nogil=True)
def _pairs(x, y, radii, skin, order, start, nx, ny, periodic, side, capacity):
    """The sorted pair list and its length (pairs (M, 2), M), or (a buffer, count > capacity) when the
    buffer of ``capacity`` pairs was too small (the caller retries with a larger one). Every listed pair
    is found once, in cell order, then sorted by :func:`_sorted_rows`. The disks' coordinates are
    copied into cell order first, so each scan reads consecutive memory; each pair is met once, from
    the first of its two cells in the half stencil (:func:`_forward_ranges`). The cutoff is summed as
    (r_i + skin) + r_j with i < j whichever disk the scan starts from, and the separation's sign does
    not change its square: a pair is listed exactly when the row-by-row scan this replaced listed it."""
    n = x.shape[0]
    xs = np.empty(n)
    ys = np.empty(n)
    rs = np.empty(n)
    for s in range(n):
        xs[s] = x[order[s]]
        ys[s] = y[order[s]]
        rs[s] = radii[order[s]]
    found = np.empty((capacity + 1, 2), np.int64)
    ranges = np.empty((5, 2), np.int64)
    m = 0
    for gx in range(nx):
        for gy in range(ny):
            c = gx * ny + gy
            used = _forward_ranges(gx, gy, nx, ny, start, periodic, ranges)
            for s in range(start[c], start[c + 1]):
                i = order[s]
                xi = xs[s]
                yi = ys[s]
                ri = rs[s]
                ranges[0, 0] = s + 1  # the disks after s in its own cell
                for r in range(used):
                    for t in range(ranges[r, 0], ranges[r, 1]):
                        dx = xs[t] - xi
                        dy = ys[t] - yi
                        if periodic:
                            dx -= side * np.round(dx / side)
                            dy -= side * np.round(dy / side)
                        j = order[t]
                        cut = (ri + skin + rs[t]) if i < j else (rs[t] + skin + ri)
                        # Written whether listed or not, and counted by the test: no branch to mispredict
                        # (a third of the tests list a pair, at random); row `capacity` takes the overflow.
                        q = m if m < capacity else capacity
                        found[q, 0] = min(i, j)
                        found[q, 1] = max(i, j)
                        m += dx * dx + dy * dy < cut * cut
    if m > capacity:
        return found, m
    return _sorted_rows(found, m, n), m


@njit(inline="always")
def _sorted_rows(found, m, n):
    """The first ``m`` rows (i, j), i < j, of ``found`` sorted by (i, j): a counting sort on i, then each
    row's partners j sorted by insertion (rows hold a handful)."""
    row = np.zeros(n + 1, np.int64)
    for k in range(m):
        row[found[k, 0] + 1] += 1
    for i in range(n):
        row[i + 1] += row[i]
    fill = row[:-1].copy()
    out = np.empty((m, 2), np.int64)
    for k in range(m):
        i = found[k, 0]
        j = found[k, 1]
        q = fill[i] - 1
        while q >= row[i] and out[q, 1] > j:
            out[q + 1, 1] = out[q, 1]
            q -= 1
        out[q + 1, 1] = j
        out[fill[i], 0] = i
        fill[i] += 1
    return out


def cell_pairs(pos: np.ndarray, radii: np.ndarray, boundary: Boundary, skin: float) -> np.ndarray | None:
    """Pairs (M, 2) int64, i < j, sorted, with centre distance < r_i + r_j + skin (minimum image in a
    periodic box); None where a cell list does not fit, and the caller uses the cKDTree path: a periodic
    box with fewer than 3 cells per side (the 3 x 3 stencil would visit a cell twice), disks spread
    over more than 4 N + 64 cells (mostly empty cells cost more than they save), or non-finite positions."""
    n = pos.shape[0]
    if n < 2:
        return np.zeros((0, 2), np.int64)
    if not np.isfinite(pos).all():
        return None  # a blown-up state: no grid to bin it on; the caller's path and guard report it
    cutoff = 2.0 * float(radii.max()) + skin
    if boundary.period is not None:
        side = float(boundary.period)
        ncell = int(side / cutoff)
        if ncell < 3:
            return None
        wrapped = np.mod(pos, side)  # for binning only; separations use pos, as the cKDTree path does
        bx, by = np.ascontiguousarray(wrapped[:, 0]), np.ascontiguousarray(wrapped[:, 1])
        nx = ny = ncell
        x0 = y0 = 0.0
        inv = ncell / side  # cells of side side / ncell >= cutoff
        periodic = True
    else:
        side = 0.0
        bx, by = np.ascontiguousarray(pos[:, 0]), np.ascontiguousarray(pos[:, 1])
        x0, y0 = float(bx.min()), float(by.min())
        inv = 1.0 / cutoff
        nx = int(math.floor((float(bx.max()) - x0) * inv)) + 1
        ny = int(math.floor((float(by.max()) - y0) * inv)) + 1
        periodic = False
        if nx * ny > 4 * n + 64:  # disks spread far apart (a blow-up, or a sparse gas): mostly empty cells
            return None
    x, y = np.ascontiguousarray(pos[:, 0], dtype=float), np.ascontiguousarray(pos[:, 1], dtype=float)
    _, order, start = _bin(bx, by, x0, y0, inv, nx, ny)
    r = np.ascontiguousarray(radii, dtype=float)
    # 1.67 pairs per disk at rho_V = 0.86, 3.24 at 1.6 (skin 0.1): one pass nearly always suffices.
    capacity = 4 * n + 16
    while True:
        pairs, m = _pairs(x, y, r, float(skin), order, start, nx, ny, periodic, side, capacity)
        if m <= capacity:
            return pairs
        capacity = m


def _spread_bits(v: np.ndarray) -> np.ndarray:
    """The low 32 bits of each uint64 moved to the even bit positions (bit b to bit 2b)."""
    v = v & np.uint64(0xFFFFFFFF)
    for shift, mask in ((16, 0x0000FFFF0000FFFF), (8, 0x00FF00FF00FF00FF), (4, 0x0F0F0F0F0F0F0F0F),
                        (2, 0x3333333333333333), (1, 0x5555555555555555)):
        v = (v | (v << np.uint64(shift))) & np.uint64(mask)
    return v


def morton_order(pos: np.ndarray, cell: float) -> np.ndarray:
    """The permutation that sorts disks along a Morton (Z-order) curve through square cells of side
    ``cell``: key = the bits of the cell column cx and row cy interleaved (cx on the even bits), ties in
    index order. Disks close in space get close indices, so a kernel's reads of partner j hit cache
    (benchmarks/pairlist.py: 1.4x frictionless, 1.7x frictional kernels at N = 10^5 in Morton order)."""
    if pos.shape[0] == 0:
        return np.zeros(0, np.int64)
    ij = np.floor((pos - pos.min(axis=0)) / cell).astype(np.uint64)
    key = _spread_bits(ij[:, 0]) | (_spread_bits(ij[:, 1]) << np.uint64(1))
    return np.argsort(key, kind="stable")
