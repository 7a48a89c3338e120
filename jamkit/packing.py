"""The state of a disk packing: a small dataclass, validated once, never mutated.

Units: lengths in d_S (small-disk diameter), masses m = pi r^2 (areal density 1), moments of inertia
I = m r^2 / 2. Time is in the units these fix together with K_n (force per length), so velocities are
d_S per unit time and spins radians per unit time; the natural time scale t0 = sqrt(m_S / K_n) is
:attr:`Packing.time_unit`, and step sizes of the integrators are quoted in units of it.
"""

from __future__ import annotations

import os
from contextvars import ContextVar
from dataclasses import dataclass, field, replace

import numpy as np

from .boundary import Boundary
from .errors import InputError
from .law import LinearContact

__all__ = ["Packing", "require_memory", "available_memory_bytes", "COINCIDENT_FRACTION"]


#: Centres closer than this fraction of the smallest disk diameter count as coincident and are refused.
#: Overlapping starts are legal, but the contact normal of a pair is d / |d|, and its round-off error is
#: about eps * L / |d| for positions of magnitude L: at |d| = 1e-8 d_S and L = 100 d_S that is 2e-6,
#: at exactly coincident centres it is undefined (0 / 0 in the kernels). Pairs this close carry no
#: direction a solver can trust, so they are input errors, not starts.
COINCIDENT_FRACTION = 1e-8

#: Bytes a run needs per disk, for refusing absurd N before allocating. benchmarks/memory_per_disk.py
#: measures the growth of peak resident memory over N for a loose start, a squeeze, a FIRE relaxation
#: and a measurement: 1.95 kB per disk at N = 20000 and 1.39 kB at N = 80000. A compression run holds a
#: few packings more (the jamming bracket and its bisection), so twice the larger value, rounded up to
#: 4 KiB, bounds it. The limit only refuses sizes that cannot work; it does not promise they fit.
BYTES_PER_DISK = 4096


def available_memory_bytes() -> int:
    """Memory the system can give a new allocation now: MemAvailable of /proc/meminfo (Linux), else the
    physical memory size, else 2**40 bytes when neither is known."""
    try:
        with open("/proc/meminfo", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return int(os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE"))
    except (AttributeError, ValueError, OSError):
        return 1 << 40


def require_memory(n: int, what: str = "a run") -> None:
    """Refuse, before anything is allocated, a number of disks whose run would not fit in memory.

    The estimate is ``n * BYTES_PER_DISK`` bytes; it is compared with :func:`available_memory_bytes`.
    Raises :class:`InputError` naming both sizes.
    """
    need = int(n) * BYTES_PER_DISK
    have = available_memory_bytes()
    if need > have:
        raise InputError(f"{what} with N = {n} disks would need about {need / 2**30:.1f} GiB of memory "
                         f"({BYTES_PER_DISK} bytes per disk) but {have / 2**30:.1f} GiB are available; "
                         f"use at most N = {have // BYTES_PER_DISK}.")


def _as_array(name: str, value, shape_tail: tuple[int, ...], dtype=float) -> np.ndarray:
    """``value`` as a read-only contiguous array of ``dtype`` and shape (N, *shape_tail), or InputError.

    Real numbers only: integer and float inputs are converted; complex, boolean, string and object
    inputs are refused (a silent cast would drop an imaginary part or parse text)."""
    try:
        raw = np.asarray(value)
    except (TypeError, ValueError) as exc:  # ragged nested lists
        raise InputError(f"{name} must be an array of real numbers of one shape ({exc}).") from None
    allowed = "iu" if dtype is not float else "iuf"
    if raw.dtype.kind not in allowed:
        want = "integers" if dtype is not float else "real numbers"
        raise InputError(f"{name} must hold {want}, got an array of dtype {raw.dtype} "
                         f"({_KIND_NAMES.get(raw.dtype.kind, raw.dtype.kind)}).")
    if raw.ndim != 1 + len(shape_tail) or raw.shape[1:] != shape_tail:
        want = "(N" + "".join(f", {s}" for s in shape_tail) + ")"
        raise InputError(f"{name} must have shape {want}, got {raw.shape}.")
    if dtype is float and raw.dtype.kind == "f" and raw.dtype.itemsize < 8:
        _refuse_narrow_float(name, raw)
    arr = np.array(raw, dtype=dtype, order="C")  # a private copy: the caller's array stays theirs
    if dtype is float and not np.all(np.isfinite(arr)):
        raise InputError(f"{name} contains NaN or infinite values.")
    arr.setflags(write=False)
    return arr


def _refuse_narrow_float(name: str, raw: np.ndarray) -> None:
    """Refuse floats narrower than float64, stating what they already lost: half their spacing at the
    largest magnitude present (units of the field, d_S for positions). jamkit computes in float64 and
    does not widen them silently: the overlaps near jamming (1e-6 d_S and less) are below float16's
    and float32's resolution at the coordinates of any container."""
    finite = raw[np.isfinite(raw)]
    top = np.abs(finite).max() if finite.size else raw.dtype.type(1)
    loss = float(np.spacing(raw.dtype.type(top))) / 2
    bits = np.finfo(raw.dtype).nmant + 1
    raise InputError(f"{name} are {raw.dtype} numbers, which carry only {bits} significant bits: at magnitudes "
                     f"up to {float(top):.3g} each is already rounded by up to {loss:.2g} (in its own units); jamkit "
                     "computes in float64, where the overlaps near jamming are as small as 1e-6 d_S, and does not "
                     f"widen them silently: pass np.asarray({name}, dtype=float) if that loss is acceptable.")


_KIND_NAMES = {"c": "complex", "b": "boolean", "U": "text", "S": "bytes", "O": "Python objects",
               "V": "structured", "M": "dates", "m": "time spans", "f": "floating point"}



#: Set while a packing is copied with its disks unchanged (:func:`_same_disks`): their centres were checked
#: for coincidence when the original was made, and the check (a k-d tree, 0.5 ms at N = 2000) is skipped.
_DISKS_CHECKED: ContextVar[bool] = ContextVar("jamkit_disks_checked", default=False)
_DISK_FIELDS = frozenset({"positions", "radii", "boundary"})


def _same_disks(packing: "Packing", **changes) -> "Packing":
    """``dataclasses.replace(packing, **changes)`` for changes that leave the disks (positions, radii,
    boundary) as they are: every field is validated again but for the centres' coincidence check."""
    if _DISK_FIELDS & changes.keys():
        return replace(packing, **changes)
    token = _DISKS_CHECKED.set(True)
    try:
        return replace(packing, **changes)
    finally:
        _DISKS_CHECKED.reset(token)


def _check_coincident(pos: np.ndarray, radii: np.ndarray, boundary: Boundary) -> None:
    """No two centres closer than COINCIDENT_FRACTION of the smallest diameter (see there)."""
    if pos.shape[0] < 2:
        return
    from scipy.spatial import cKDTree

    cut = COINCIDENT_FRACTION * 2.0 * float(radii.min())
    tree = cKDTree(pos) if boundary.period is None else cKDTree(pos, boxsize=boundary.period)
    pairs = tree.query_pairs(cut, output_type="ndarray")
    if pairs.shape[0]:
        i, j = (int(v) for v in pairs[0])
        raise InputError(f"{pairs.shape[0]} pair(s) of disks have coincident centres (disks {i} and {j} "
                         f"are closer than {cut:.3g} d_S), so their contact direction is undefined; "
                         "move one of each pair.")


@dataclass(frozen=True, eq=False)
class Packing:
    """Disks in a boundary, with the contact law that acts between them.

    Parameters
    ----------
    positions : (N, 2) disk centres, real numbers in units of d_S (integers are converted; complex,
        boolean, text or NaN are refused; float16 and float32 are refused with the rounding they already
        carry). Circular wall: every disk at least partly inside, |x| < R + r (to round-off; a soft wall
        lets a pressed centre pass R).
        Periodic: any values, stored wrapped into [0, L)^2. No two centres may coincide (closer than
        ``COINCIDENT_FRACTION`` of the smallest diameter); overlapping disks are fine.
    radii : (N,) positive radii, units of d_S.
    boundary : a :class:`~jamkit.boundary.Boundary` (:class:`CircularWall` or :class:`PeriodicBox`).
    law : :class:`LinearContact`.
    velocities : (N, 2) or None (at rest).
    spins : (N,) angular velocities or None (at rest); only for frictional laws.
    spring_pairs, spring_vectors : (M, 2) int and (M, 2) float, the tangential springs zeta of the
        disk-disk contacts that carry one (pair i < j; zeta is the displacement of j's surface relative to
        i's, the force on i is +K_s zeta).
    wall_springs : (N, 2 S) tangential springs of the disk-wall contacts (zeros where none), columns
        2 s, 2 s + 1 for wall slot s (``boundary.wall_slots`` S: 1 for the circle, one per wall of a box).

    Every violation raises :class:`~jamkit.errors.InputError` (a ``ValueError``) saying what to change.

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
        if not isinstance(self.boundary, Boundary):
            raise InputError("boundary must be a jamkit boundary: one of jamkit.CircularWall, jamkit.PeriodicBox, "
                             "jamkit.boundaries.SegmentBox.")
        if not isinstance(self.law, LinearContact):
            raise InputError("law must be a jamkit.LinearContact.")
        radii = _as_array("radii", self.radii, ())
        n = radii.shape[0]
        if n == 0:
            raise InputError("a packing needs at least one disk.")
        if np.any(radii <= 0):
            raise InputError(f"radii must be positive; found {int(np.sum(radii <= 0))} radius <= 0.")
        pos = _as_array("positions", self.positions, (2,))
        if pos.shape[0] != n:
            raise InputError(f"positions has {pos.shape[0]} rows but radii has {n} entries.")
        checked = self.boundary.check_disks(pos, radii)  # refused disks raise; periodic: wrapped
        pos = checked if checked is pos else _as_array("positions", checked, (2,))
        if not _DISKS_CHECKED.get():
            _check_coincident(pos, radii, self.boundary)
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
        cols = 2 * self.boundary.wall_slots  # one (x, y) spring per wall a disk can touch at once
        wall = np.zeros((n, cols)) if self.wall_springs is None else _as_array("wall_springs", self.wall_springs,
                                                                               (cols,))
        if wall.shape[0] != n:
            raise InputError(f"wall_springs must have {n} rows.")
        for name, value in (("spins", spins), ("spring_pairs", pairs), ("spring_vectors", vecs),
                            ("wall_springs", wall)):
            object.__setattr__(self, name, value)

    # --- derived quantities -------------------------------------------------------------------
    @property
    def n(self) -> int:
        """The number of disks N."""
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
        """A copy with some fields changed (validated again; the centres' coincidence only when the
        positions, radii or boundary change)."""
        return _same_disks(self, **changes)

    def permuted(self, order) -> "Packing":
        """The same packing with its disks renumbered: disk k of the result is disk ``order[k]`` of this
        one. Springs follow their disks; a spring pair whose two indices swap order (i < j is kept) is
        the same contact seen from the other disk, so its zeta, j's surface relative to i's, changes
        sign. Springs come out sorted by (i, j). ``p.permuted(o).permuted(np.argsort(o))`` is ``p``
        itself, bit for bit, when p's springs are sorted (as every relaxation leaves them)."""
        order = np.asarray(order)
        n = self.n
        if order.shape != (n,) or order.dtype.kind not in "iu" or not np.array_equal(np.sort(order), np.arange(n)):
            raise InputError(f"order must be a permutation of the {n} disk indices 0 .. {n - 1}.")
        order = order.astype(np.int64)
        changes = dict(positions=self.positions[order], radii=self.radii[order])
        if self.velocities is not None:
            changes["velocities"] = self.velocities[order]
        if self.law.frictional:
            rank = np.empty(n, np.int64)
            rank[order] = np.arange(n)  # new index of each old disk
            a, b = rank[self.spring_pairs[:, 0]], rank[self.spring_pairs[:, 1]]
            swap = a > b
            pairs = np.column_stack([np.where(swap, b, a), np.where(swap, a, b)])
            vecs = np.where(swap[:, None], -self.spring_vectors, self.spring_vectors)
            by = np.argsort(pairs[:, 0] * n + pairs[:, 1], kind="stable")
            changes.update(spins=self.spins[order], wall_springs=self.wall_springs[order],
                           spring_pairs=pairs[by], spring_vectors=vecs[by])
        return replace(self, **changes)

    def at_rest(self) -> "Packing":
        """The same configuration with zero velocities and spins (springs kept)."""
        spins = None if self.spins is None else np.zeros(self.n)
        return _same_disks(self, velocities=None, spins=spins)
