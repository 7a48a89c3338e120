"""Verlet pair lists from a numba cell list: the same list as :func:`jamkit.neighbors.verlet_pairs`'s
cKDTree path, built 2-3x faster (benchmarks/pairlist.py).

Disks are binned by a counting sort into square cells of side >= c = 2 r_max + skin, so every pair
closer than r_i + r_j + skin lies in the same or an adjacent cell (3 x 3 stencil). Disks i are
visited in index order and each one's partners j > i are inserted in order into its row, so the
output is sorted by (i, j) in one pass (rows are short: a handful of partners). The result is the
sorted (M, 2) int64 array i < j the kernels expect, identical to the cKDTree path (tests/test_cells.py),
so the choice of builder changes no result.

Memory (bytes per disk): the list itself is 16 bytes per pair, 27 B per disk at rho_V = 0.86 (1.67
pairs per disk with the default skin) and 52 B at rho_V = 1.6 (3.24 pairs). A build holds, briefly, the
bins (cell index and sorted order, 8 B each per disk; start and fill offsets, 8 B each per cell, cells
<= 4 N + 64) and a buffer of 4 N + 16 pairs (64 B per disk) that is trimmed to the list: <= ~150 B per
disk above the list, freed when the build returns.
"""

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


@njit(cache=True, nogil=True)
def _pairs(x, y, radii, skin, cell, order, start, nx, ny, periodic, side, capacity):
    """Rows i = 0, 1, ... of partners j > i, each row sorted; (pairs, count) with count > capacity when
    the buffer was too small (the caller retries with a larger one)."""
    n = x.shape[0]
    out = np.empty((capacity, 2), np.int64)
    m = 0
    for i in range(n):
        lo = m
        ci = cell[i] // ny
        cj = cell[i] - ci * ny
        xi = x[i]
        yi = y[i]
        ri = radii[i] + skin
        for a in range(-1, 2):
            gx = ci + a
            if periodic:
                gx = (gx + nx) % nx
            elif gx < 0 or gx >= nx:
                continue
            for b in range(-1, 2):
                gy = cj + b
                if periodic:
                    gy = (gy + ny) % ny
                elif gy < 0 or gy >= ny:
                    continue
                c = gx * ny + gy
                for s in range(start[c], start[c + 1]):
                    j = order[s]
                    if j <= i:
                        continue
                    dx = x[j] - xi
                    dy = y[j] - yi
                    if periodic:
                        dx -= side * np.round(dx / side)
                        dy -= side * np.round(dy / side)
                    cut = ri + radii[j]
                    if dx * dx + dy * dy < cut * cut:
                        if m < capacity:
                            # insertion into the sorted row lo..m (rows hold a handful of partners)
                            q = m - 1
                            while q >= lo and out[q, 1] > j:
                                out[q + 1, 1] = out[q, 1]
                                q -= 1
                            out[q + 1, 1] = j
                            out[m, 0] = i
                        m += 1
    return out, m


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
    cell, order, start = _bin(bx, by, x0, y0, inv, nx, ny)
    r = np.ascontiguousarray(radii, dtype=float)
    # 1.67 pairs per disk at rho_V = 0.86, 3.24 at 1.6 (skin 0.1): one pass nearly always suffices.
    capacity = 4 * n + 16
    while True:
        out, m = _pairs(x, y, r, float(skin), cell, order, start, nx, ny, periodic, side, capacity)
        if m <= capacity:
            return out[:m].copy()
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
