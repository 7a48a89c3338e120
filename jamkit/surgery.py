"""Disks in and out of a packing: pure functions of its arrays (appending, removing, moving one disk).

A :class:`~jamkit.packing.Packing` is immutable; a scene that gains or loses disks (the teaching
:class:`jamkit.Space`: ``space.add``, ``space.remove``, ``body.position = ...``) builds the next one
from these functions. Removing disks renumbers the survivors in order (old index k becomes
``renumbering(keep)[k]``) and keeps the tangential springs whose two disks both survive, with their
indices renumbered; appended disks come after the existing ones and carry no springs. Units: those of
the packing (lengths in d_S).
"""

from __future__ import annotations

import numpy as np

from .boundary import Boundary
from .errors import InputError
from .law import LinearContact
from .packing import COINCIDENT_FRACTION, Packing

__all__ = ["renumbering", "kept_springs", "with_disks", "without_disks", "checked_centre"]


def renumbering(keep: np.ndarray) -> np.ndarray:
    """New index of each old disk when the disks with ``keep`` False are removed, -1 for those.

    ``keep`` (N,) bool; the survivors keep their order: :math:`k' = \\sum_{l \\le k} \\mathrm{keep}_l - 1`.

    >>> renumbering(np.array([True, False, True, True])).tolist()
    [0, -1, 1, 2]
    """
    keep = np.asarray(keep, dtype=bool)
    return np.where(keep, np.cumsum(keep) - 1, -1)


def kept_springs(pairs: np.ndarray, vectors: np.ndarray, keep: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The springs (pairs (M, 2) int, vectors (M, 2) in d_S) whose two disks survive, renumbered.

    A spring between a kept and a removed disk is gone (its contact is gone). The order of the kept
    springs is unchanged, so pairs i < j stay i < j and sorted springs stay sorted.

    >>> keep = np.array([True, False, True, True])
    >>> p, v = kept_springs(np.array([[0, 1], [1, 2], [2, 3]]), np.array([[1., 0], [2, 0], [3, 0]]), keep)
    >>> p.tolist(), v.tolist()
    ([[1, 2]], [[3.0, 0.0]])
    """
    pairs = np.asarray(pairs, dtype=np.int64).reshape(-1, 2)
    keep = np.asarray(keep, dtype=bool)
    alive = keep[pairs[:, 0]] & keep[pairs[:, 1]] if pairs.size else np.zeros(0, bool)
    return renumbering(keep)[pairs[alive]].reshape(-1, 2), np.asarray(vectors, dtype=float).reshape(-1, 2)[alive]


def with_disks(p: Packing | None, positions: np.ndarray, radii: np.ndarray, velocities: np.ndarray | None = None,
               spins: np.ndarray | None = None, *, boundary: Boundary, law: LinearContact,
               friction: bool) -> Packing:
    """``p`` with k disks appended (positions (k, 2) and radii (k,) in d_S, velocities (k, 2) or None).

    ``p`` None: a new packing in ``boundary`` under ``law``; otherwise ``p``'s own boundary and law.
    Velocities: kept as None when neither ``p`` nor the new disks have any, else zeros fill in.
    ``friction`` True carries the frictional state: the old disks' spins, springs and wall springs,
    the new disks' ``spins`` (zeros when None) and zero wall springs; False leaves it to the Packing's
    defaults (a frictionless law carries none).

    >>> import jamkit
    >>> p = jamkit.Packing([[0.0, 0.0]], [0.5], boundary=jamkit.PeriodicBox(side=5.0))
    >>> q = with_disks(p, np.array([[2.0, 0.0]]), np.array([0.7]), boundary=p.boundary, law=p.law, friction=False)
    >>> q.n, q.radii.tolist(), q.velocities
    (2, [0.5, 0.7], None)
    """
    k = positions.shape[0]
    if p is None:
        extra = dict(spins=spins) if friction else {}
        return Packing(positions, radii, boundary=boundary, law=law, velocities=velocities, **extra)
    old_vel = p.velocities
    if velocities is not None or old_vel is not None:
        old_vel = np.zeros((p.n, 2)) if old_vel is None else old_vel
        velocities = np.vstack((old_vel, np.zeros((k, 2)) if velocities is None else velocities))
    extra = {}
    if friction:
        new_spins = np.zeros(k) if spins is None else spins
        zero_walls = np.zeros((k, p.wall_springs.shape[1]))
        extra = dict(spins=np.concatenate((p.spins, new_spins)), spring_pairs=p.spring_pairs,
                     spring_vectors=p.spring_vectors, wall_springs=np.vstack((p.wall_springs, zero_walls)))
    return Packing(np.vstack((p.positions, positions)), np.concatenate((p.radii, radii)), boundary=p.boundary,
                   law=p.law, velocities=velocities, **extra)


def without_disks(p: Packing, keep: np.ndarray) -> Packing | None:
    """``p`` without the disks whose ``keep`` (N,) is False; None when no disk is left.

    The survivors keep their order (:func:`renumbering`); with a frictional law their spins and wall
    springs go with them and the springs follow :func:`kept_springs`.

    >>> import jamkit
    >>> p = jamkit.Packing([[0, 0], [2, 0], [4, 0]], [0.5, 0.6, 0.7], boundary=jamkit.PeriodicBox(side=9.0))
    >>> without_disks(p, np.array([True, False, True])).radii.tolist()
    [0.5, 0.7]
    """
    keep = np.asarray(keep, dtype=bool)
    if keep.shape != (p.n,):
        raise InputError(f"keep must be one flag per disk ({p.n}), got shape {keep.shape}.")
    if not keep.any():
        return None
    extra = {}
    if p.law.frictional:
        pairs, vectors = kept_springs(p.spring_pairs, p.spring_vectors, keep)
        extra = dict(spins=p.spins[keep], spring_pairs=pairs, spring_vectors=vectors,
                     wall_springs=p.wall_springs[keep])
    vel = None if p.velocities is None else p.velocities[keep]
    return Packing(p.positions[keep], p.radii[keep], boundary=p.boundary, law=p.law, velocities=vel, **extra)


def checked_centre(positions: np.ndarray, radii: np.ndarray, boundary: Boundary, k: int, value) -> np.ndarray:
    """The centre (2,) to store for disk k moved to ``value`` among ``positions`` (N, 2, d_S; not changed),
    checked as a Packing checks its disks: the boundary's rule (:meth:`Boundary.check_disks`; periodic:
    wrapped into the cell) and no other centre within ``COINCIDENT_FRACTION`` of the smallest diameter
    of it. The other disks are not checked again (they passed when they came in), so a move costs O(N)
    with a small constant, not a new Packing.

    >>> import jamkit
    >>> box = jamkit.PeriodicBox(side=4.0)
    >>> checked_centre(np.array([[0.0, 0.0], [1.0, 0.0]]), np.array([0.5, 0.5]), box, 1, (5.0, 1.0)).tolist()
    [1.0, 1.0]
    """
    row = np.asarray(value, dtype=float).reshape(1, 2)
    try:
        row = boundary.check_disks(row, radii[k:k + 1])
    except InputError:
        moved = positions.copy()
        moved[k] = value
        boundary.check_disks(moved, radii)  # the same refusal, naming the disk by its index
        raise
    _refuse_coincident(positions, radii, boundary, k, row[0])
    return row[0]


def _refuse_coincident(positions: np.ndarray, radii: np.ndarray, boundary: Boundary, k: int, x: np.ndarray) -> None:
    """InputError when a centre other than disk k's lies within COINCIDENT_FRACTION of the smallest
    diameter of ``x``, disk k's new centre."""
    cut = COINCIDENT_FRACTION * 2.0 * float(radii.min())
    d = boundary.displacement(positions - x)
    near = np.flatnonzero((np.abs(d[:, 0]) <= cut) & (np.abs(d[:, 1]) <= cut))  # a box first: cheap
    close = [int(j) for j in near if j != k and np.hypot(*d[j]) <= cut]
    if close:
        i, j = sorted((k, close[0]))
        raise InputError(f"{len(close)} pair(s) of disks have coincident centres (disks {i} and {j} "
                         f"are closer than {cut:.3g} d_S), so their contact direction is undefined; "
                         "move one of each pair.")
