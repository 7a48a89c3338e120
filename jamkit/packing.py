"""The state of a disk packing: a small dataclass, validated once, never mutated.

Units: lengths in d_S (small-disk diameter), masses m = pi r^2 (areal density 1), moments of inertia
I = m r^2 / 2. Time is in the units these fix together with K_n (force per length), so velocities are
d_S per unit time and spins radians per unit time; the natural time scale t0 = sqrt(m_S / K_n) is
:attr:`Packing.time_unit`, and step sizes of the integrators are quoted in units of it.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from .boundary import Boundary, CircularWall, PeriodicBox
from .errors import InputError
from .law import LinearContact

__all__ = ["Packing"]


def _as_array(name: str, value, shape_tail: tuple[int, ...], dtype=float) -> np.ndarray:
    arr = np.ascontiguousarray(np.asarray(value, dtype=dtype))
    if arr.ndim != 1 + len(shape_tail) or arr.shape[1:] != shape_tail:
        want = "(N" + "".join(f", {s}" for s in shape_tail) + ")"
        raise InputError(f"{name} must have shape {want}, got {arr.shape}.")
    if dtype is float and not np.all(np.isfinite(arr)):
        raise InputError(f"{name} contains NaN or infinite values.")
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True, eq=False)
class Packing:
    """Disks in a boundary, with the contact law that acts between them.

    Parameters
    ----------
    positions : (N, 2) disk centres, units of d_S (periodic: any values, stored wrapped into the box).
    radii : (N,) positive radii, units of d_S.
    boundary : :class:`CircularWall` or :class:`PeriodicBox`.
    law : :class:`LinearContact`.
    velocities : (N, 2) or None (at rest).
    spins : (N,) angular velocities or None (at rest); only for frictional laws.
    spring_pairs, spring_vectors : (M, 2) int and (M, 2) float, the tangential springs zeta of the
        disk-disk contacts that carry one (pair i < j; zeta is the displacement of j's surface relative to
        i's, the force on i is +K_s zeta).
    wall_springs : (N, 2) tangential springs of the disk-wall contacts (zeros where none).

    >>> import jamkit
    >>> p = jamkit.Packing([[0.0, 0.0], [0.9, 0.0]], [0.5, 0.5], boundary=jamkit.CircularWall(radius=3.0))
    >>> p.n, p.masses.round(4).tolist()
    (2, [0.7854, 0.7854])
    """

    positions: np.ndarray
    radii: np.ndarray
    boundary: Boundary
    law: LinearContact = field(default_factory=LinearContact)
    velocities: np.ndarray | None = None
    spins: np.ndarray | None = None
    spring_pairs: np.ndarray | None = None
    spring_vectors: np.ndarray | None = None
    wall_springs: np.ndarray | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.boundary, (CircularWall, PeriodicBox)):
            raise InputError("boundary must be a jamkit.CircularWall or a jamkit.PeriodicBox.")
        if not isinstance(self.law, LinearContact):
            raise InputError("law must be a jamkit.LinearContact.")
        radii = _as_array("radii", self.radii, ())
        n = radii.shape[0]
        if n == 0:
            raise InputError("a packing needs at least one disk.")
        if np.any(radii <= 0):
            raise InputError(f"radii must be positive; found {int(np.sum(radii <= 0))} radius <= 0.")
        pos = np.asarray(self.positions, dtype=float)
        pos = _as_array("positions", pos, (2,))
        if pos.shape[0] != n:
            raise InputError(f"positions has {pos.shape[0]} rows but radii has {n} entries.")
        if isinstance(self.boundary, PeriodicBox):
            if np.any(radii >= self.boundary.side / 2):
                raise InputError("a disk diameter must be smaller than the periodic box side.")
            if np.any((pos < 0) | (pos >= self.boundary.side)):
                pos = _as_array("positions", self.boundary.wrap(pos), (2,))
        object.__setattr__(self, "radii", radii)
        object.__setattr__(self, "positions", pos)
        for name, tail in (("velocities", (2,)),):
            v = getattr(self, name)
            if v is not None:
                v = _as_array(name, v, tail)
                if v.shape[0] != n:
                    raise InputError(f"{name} must have {n} rows.")
                object.__setattr__(self, name, v)
        if not self.law.frictional:
            # Model no more than the scene needs: frictionless packings carry no spins or springs.
            for name in ("spins", "spring_pairs", "spring_vectors", "wall_springs"):
                object.__setattr__(self, name, None)
            return
        spins = np.zeros(n) if self.spins is None else _as_array("spins", self.spins, ())
        if spins.shape[0] != n:
            raise InputError(f"spins must have {n} entries.")
        pairs = np.zeros((0, 2), np.int64) if self.spring_pairs is None else _as_array(
            "spring_pairs", self.spring_pairs, (2,), dtype=np.int64)
        vecs = np.zeros((0, 2)) if self.spring_vectors is None else _as_array(
            "spring_vectors", self.spring_vectors, (2,))
        if pairs.shape[0] != vecs.shape[0]:
            raise InputError("spring_pairs and spring_vectors must have the same number of rows.")
        if pairs.size and (pairs.min() < 0 or pairs.max() >= n or np.any(pairs[:, 0] >= pairs[:, 1])):
            raise InputError("spring_pairs must hold index pairs i < j of existing disks.")
        wall = np.zeros((n, 2)) if self.wall_springs is None else _as_array("wall_springs", self.wall_springs, (2,))
        if wall.shape[0] != n:
            raise InputError(f"wall_springs must have {n} rows.")
        for name, value in (("spins", spins), ("spring_pairs", pairs), ("spring_vectors", vecs), ("wall_springs", wall)):
            object.__setattr__(self, name, value)

    # --- derived quantities -------------------------------------------------------------------
    @property
    def n(self) -> int:
        return int(self.radii.shape[0])

    @property
    def masses(self) -> np.ndarray:
        """Disk masses :math:`m = \\pi r^2` (areal density 1)."""
        return np.pi * self.radii**2

    @property
    def inertia(self) -> np.ndarray:
        """Moments of inertia :math:`I = m r^2 / 2` of uniform disks."""
        return 0.5 * self.masses * self.radii**2

    @property
    def disk_area(self) -> float:
        """Total disk area :math:`A = \\sum_\\alpha \\pi r_\\alpha^2` (overlaps counted twice)."""
        return float(np.pi * np.sum(self.radii**2))

    @property
    def rho_v(self) -> float:
        """Volume density :math:`\\rho_V = A / A^*` (Eq. 5)."""
        return self.disk_area / self.boundary.area

    @property
    def time_unit(self) -> float:
        """:math:`t_0 = \\sqrt{m_S / K_n}` with :math:`m_S` the smallest disk mass."""
        return float(np.sqrt(self.masses.min() / self.law.kn))

    def replace(self, **changes) -> "Packing":
        """A copy with some fields changed (validated again)."""
        return replace(self, **changes)

    def at_rest(self) -> "Packing":
        """The same configuration with zero velocities and spins (springs kept)."""
        spins = None if self.spins is None else np.zeros(self.n)
        return replace(self, velocities=None, spins=spins)
