"""Verlet pair lists (a numba cell list, scipy's cKDTree as the reference), and carrying tangential
springs across rebuilds.

A pair (i < j) is listed when its centre distance is below r_i + r_j + skin; the list stays valid until
some disk has moved more than skin / 2, because two disks must then close a gap of more than the skin.
:func:`verlet_pairs` builds it with the cell list of :mod:`jamkit.cells` (2-3x faster than cKDTree at
N = 2000-20000, benchmarks/pairlist.py) and falls back to the cKDTree path where a cell list does not
fit; both return the identical array (tests/test_cells.py).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from .boundary import Boundary, WallContacts
from .cells import cell_pairs

if TYPE_CHECKING:
    from scipy.spatial import cKDTree

__all__ = ["verlet_pairs", "near_wall", "carry_springs", "contact_pairs"]


def _tree(pos: np.ndarray, boundary: Boundary) -> cKDTree:
    # scipy.spatial takes 0.2-0.4 s to import; only the fallback path needs it, so it is imported here.
    from scipy.spatial import cKDTree

    if boundary.period is not None:
        side = boundary.period
        wrapped = np.mod(pos, side)
        wrapped[wrapped >= side] -= side  # np.mod can round up to exactly `side`
        return cKDTree(wrapped, boxsize=side)
    return cKDTree(pos)


def verlet_pairs(pos: np.ndarray, radii: np.ndarray, boundary: Boundary, skin: float) -> np.ndarray:
    """Pairs (M, 2) int64, i < j, sorted, with centre distance < r_i + r_j + skin (minimum image)."""
    pairs = cell_pairs(pos, radii, boundary, skin)
    return _kdtree_pairs(pos, radii, boundary, skin) if pairs is None else pairs


def near_wall(pos: np.ndarray, radii: np.ndarray, boundary: Boundary, skin: float,
              contacts: WallContacts | None = None) -> np.ndarray:
    """The wall's Verlet list: ascending indices (int64) of the disks within ``skin`` of a wall, u_w > -skin
    (the boundary's own contact rule; none for a periodic cell). Valid as long as the pair list is: a disk
    that moved less than skin / 2 closed less than half the skin on the wall, so no unlisted disk can touch
    it before the next rebuild. The compiled kernels test only these disks against the walls (the wall loop
    over all N disks was 13-21 % of a force call at N = 20000-2000, benchmarks/README.md). ``contacts``:
    ``boundary.wall_contacts(pos, radii, skin)`` when the caller has it already (a rebuild shares it with
    the step bound).

    >>> from jamkit import CircularWall
    >>> near_wall(np.array([[0.0, 1.45], [0.2, 0.0]]), np.array([0.5, 0.5]), CircularWall(radius=2.0), 0.1)
    array([0])
    """
    index = (boundary.wall_contacts(pos, radii, skin) if contacts is None else contacts).index
    if boundary.wall_slots > 1:
        index = np.unique(index)  # a box corner's disk is listed once per wall
    return index.astype(np.int64, copy=False)  # one slot: ascending, each disk once


def _kdtree_pairs(pos: np.ndarray, radii: np.ndarray, boundary: Boundary, skin: float) -> np.ndarray:
    """The reference builder of :func:`verlet_pairs`: cKDTree query, exact filter, sort by (i, j)."""
    n = pos.shape[0]
    if n < 2:
        return np.zeros((0, 2), np.int64)
    rmax = float(radii.max())
    pairs = _tree(pos, boundary).query_pairs(2.0 * rmax + skin, output_type="ndarray").astype(np.int64)
    if pairs.shape[0] == 0:
        return pairs.reshape(0, 2)
    # query_pairs returns each pair once with i < j, so no per-row sort is needed.
    d = boundary.displacement(pos[pairs[:, 1]] - pos[pairs[:, 0]])
    cut = radii[pairs[:, 0]] + radii[pairs[:, 1]] + skin
    pairs = pairs[np.einsum("ij,ij->i", d, d) < cut * cut]
    order = np.argsort(pairs[:, 0] * n + pairs[:, 1], kind="stable")
    return np.ascontiguousarray(pairs[order])


def contact_pairs(pos: np.ndarray, radii: np.ndarray, boundary: Boundary, min_overlap: float = 0.0) -> np.ndarray:
    """Disk-disk pairs (i < j, sorted) whose overlap r_i + r_j - |x_ij| exceeds ``min_overlap``."""
    pairs = verlet_pairs(pos, radii, boundary, 0.0)
    if min_overlap > 0 and pairs.shape[0]:
        d = boundary.displacement(pos[pairs[:, 1]] - pos[pairs[:, 0]])
        pairs = pairs[radii[pairs[:, 0]] + radii[pairs[:, 1]] - np.hypot(d[:, 0], d[:, 1]) > min_overlap]
    return pairs


def carry_springs(old_pairs: np.ndarray, old_springs: np.ndarray, new_pairs: np.ndarray, n: int) -> np.ndarray:
    """Springs (M_new, 2) for ``new_pairs``: matched by pair from the old list, zero for new pairs."""
    out = np.zeros((new_pairs.shape[0], 2))
    if old_pairs.shape[0] == 0 or new_pairs.shape[0] == 0:
        return out
    old_keys = old_pairs[:, 0] * n + old_pairs[:, 1]
    new_keys = new_pairs[:, 0] * n + new_pairs[:, 1]
    order = np.argsort(old_keys, kind="stable")
    sorted_keys = old_keys[order]
    pos = np.searchsorted(sorted_keys, new_keys)
    pos_c = np.minimum(pos, sorted_keys.shape[0] - 1)
    hit = sorted_keys[pos_c] == new_keys
    out[hit] = old_springs[order[pos_c[hit]]]
    return out
