"""Boundaries behind one interface: the paper's circular container and the periodic box.

Code outside this module (and the kernels, which take plain arrays) never asks which boundary it has; it
asks the boundary (:class:`Boundary`): minimum image, wrapping, area and rescaling, the disk-wall contacts
(:meth:`Boundary.wall_contacts`, the one Python copy of that rule), the wall's own contact law, the
kernels' descriptor, validation and random placement of disks, drawing, and the file records. A third
boundary (say a square box with flat walls) is one more class here, one more entry in
:data:`BOUNDARIES` and one more branch in each kernel.

The circular wall carries the stiffness and friction of its contacts (``None`` means "the same as the
disks'"), because the paper's disk-wall contacts obey the same linear law as disk-disk contacts. Lengths
are in units of the small-disk diameter d_S.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass, replace
from typing import ClassVar, NamedTuple

import numpy as np

from .errors import InputError

__all__ = ["Boundary", "CircularWall", "PeriodicBox", "BOUNDARIES", "boundary_from_record", "WallContacts",
           "WallLaw", "KernelBoundary", "Cell", "DiskImages", "LammpsBox", "circle_wall_contacts"]

#: Disks may reach this far (relative to R) beyond a circular wall: a few units of round-off, so that a
#: disk placed exactly against the limit is not refused for its last bit.
WALL_ROUNDOFF = 8 * np.finfo(float).eps

#: Boundary codes of the kernels' parameter vector (:class:`KernelBoundary`); each kernel branches on them.
KERNEL_CIRCLE, KERNEL_PERIODIC = 0.0, 1.0


def _positive(name: str, value: float) -> float:
    value = float(value)
    if not math.isfinite(value) or value <= 0.0:
        raise InputError(f"{name} must be a positive finite number, got {value!r}.")
    return value


class WallContacts(NamedTuple):
    """Disk-wall contacts: disk ``index`` (K,) int64 (sorted), overlap ``overlap`` u_w (K,) (Eq. 1 with the
    wall as the second body; units d_S), outward unit ``normal`` (K, 2) (from the disk centre towards the
    wall), lever arm ``lever`` a = r - u_w / 2 (K,) (Eq. 2), and ``centre_distance`` (K,): the distance
    of the disk centre from the wall's centre of curvature (|x| for the circle; inf for a flat wall),
    over which the normal turns as the disk moves (the geometric term u_w / |x| of the Hessian)."""

    index: np.ndarray
    overlap: np.ndarray
    normal: np.ndarray
    lever: np.ndarray
    centre_distance: np.ndarray


class WallLaw(NamedTuple):
    """The wall's contact constants, resolved against the disks' law: K_n, K_s = ks_ratio K_n, mu."""

    kn: float
    ks: float
    mu: float


class KernelBoundary(NamedTuple):
    """What the kernels read about a boundary: ``code`` (:data:`KERNEL_CIRCLE` / :data:`KERNEL_PERIODIC`,
    a float because it travels in the kernels' float parameter vector) and ``size`` (R or L, d_S)."""

    code: float
    size: float


class Cell(NamedTuple):
    """The axis-aligned square [lo, hi]^2 (units d_S) that holds the boundary, as drawings and file
    formats (XYZ Lattice, LAMMPS box) state it; ``periodic`` when its faces are periodic."""

    lo: float
    hi: float
    periodic: bool


class DiskImages(NamedTuple):
    """The disk copies a drawing shows: ``index`` into the disks, their ``centres`` (K, 2), and ``clip``:
    whether the copies must be clipped to the cell (periodic images cross its edges)."""

    index: np.ndarray
    centres: np.ndarray
    clip: bool


class LammpsBox(NamedTuple):
    """How a LAMMPS input script rebuilds the boundary: comment lines describing it, the ``boundary``
    command's flags, and the commands to run after ``read_data``."""

    description: tuple[str, ...]
    flags: str
    commands: tuple[str, ...]


def circle_wall_contacts(positions: np.ndarray, radii: np.ndarray, radius: float, skin: float = 0.0) -> WallContacts:
    """THE disk-wall contact rule of a circular wall of ``radius`` R centred at the origin (units d_S).

    :math:`u_w = |x| + r - R` (Eq. 1 with the wall as the second body), outward normal
    :math:`x / |x|`; a disk is listed when :math:`u_w > -\\mathrm{skin}` (skin > 0: potential contacts
    within the skin; skin < 0: overlaps above -skin only). The NumPy kernel calls this function; the
    numba kernel carries its own inlined copy (numba cannot call it), held to this one by
    tests/test_boundary_interface.py::test_python_wall_rule_equals_each_kernels_wall_force.

    >>> circle_wall_contacts(np.array([[0.0, 1.6], [0.2, 0.0]]), np.array([0.5, 0.5]), 2.0).index.tolist()
    [0]
    """
    rr = np.sqrt(positions[:, 0] ** 2 + positions[:, 1] ** 2)
    u = rr + radii - radius
    k = np.flatnonzero(u > -skin)
    uk, rk = u[k], rr[k]
    safe = np.where(rk > 0, rk, 1.0)  # a centre on the centre of the wall: no direction, normal 0
    normal = np.column_stack((positions[k, 0] / safe, positions[k, 1] / safe))
    return WallContacts(k, uk, normal, radii[k] - 0.5 * uk, rk)


def _no_wall_contacts() -> WallContacts:
    return WallContacts(np.zeros(0, np.int64), np.zeros(0), np.zeros((0, 2)), np.zeros(0), np.zeros(0))


class Boundary(ABC):
    """The interface every boundary implements (lengths in d_S, areas in d_S^2).

    ``kind`` names it in files, in :data:`BOUNDARIES` and on the command line; ``size`` is its one length
    (R, L); ``period`` the period of positions (None without periodic images)."""

    kind: ClassVar[str]

    # --- geometry ---------------------------------------------------------------------------------
    @property
    @abstractmethod
    def size(self) -> float:
        """The boundary's defining length (units d_S)."""

    @property
    @abstractmethod
    def area(self) -> float:
        """A*, the area the disks live in (units d_S^2); rho_V = sum pi r^2 / A* (Eq. 5)."""

    @property
    @abstractmethod
    def perimeter(self) -> float:
        """Length of the wall the wall pressure acts on (Eq. 9; units d_S); 0 for a boundary without wall."""

    @property
    def has_wall(self) -> bool:
        """Whether disks can touch a wall (and a wall pressure exists)."""
        return self.perimeter > 0.0

    @property
    def period(self) -> float | None:
        """Period of positions in x and y (units d_S), or None without periodic images."""
        return None

    #: Whether positions scale with the boundary when it is rescaled (they live in its cell).
    scales_positions: ClassVar[bool] = False

    @abstractmethod
    def scaled(self, factor: float) -> "Boundary":
        """The same boundary with its lengths multiplied by ``factor``."""

    @abstractmethod
    def with_area(self, area: float) -> "Boundary":
        """The same boundary (same wall law) with area ``area``."""

    @classmethod
    @abstractmethod
    def from_area(cls, area: float) -> "Boundary":
        """A boundary of this kind with area ``area`` (d_S^2) and the disks' wall law."""

    def wrap(self, positions: np.ndarray) -> np.ndarray:
        """Positions in the boundary's own frame (unchanged without periodic images)."""
        return positions

    def displacement(self, d: np.ndarray) -> np.ndarray:
        """The shortest separation vectors equivalent to ``d`` (minimum image); ``d`` itself by default."""
        return d

    # --- contacts with the wall -------------------------------------------------------------------
    def wall_contacts(self, positions: np.ndarray, radii: np.ndarray, skin: float = 0.0) -> WallContacts:
        """Disks whose wall overlap exceeds -``skin`` (see :func:`circle_wall_contacts`); empty by default."""
        return _no_wall_contacts()

    def wall_law(self, law) -> WallLaw:
        """The wall's K_n, K_s and mu for disks obeying ``law`` (the disks' own values by default)."""
        return WallLaw(law.kn, law.ks_ratio * law.kn, law.mu)

    @property
    @abstractmethod
    def kernel_args(self) -> KernelBoundary:
        """The (code, size) the force kernels read."""

    # --- disks --------------------------------------------------------------------------------------
    @abstractmethod
    def check_disks(self, positions: np.ndarray, radii: np.ndarray) -> np.ndarray:
        """Validate disks for a Packing (InputError saying what to change) and return the positions to
        store (wrapped into the cell where periodic)."""

    @abstractmethod
    def random_centres(self, rng: np.random.Generator, radii: np.ndarray) -> np.ndarray:
        """Centres (K, 2) uniform over the places where a disk of each radius lies inside the boundary."""

    # --- drawing and files ------------------------------------------------------------------------
    @abstractmethod
    def cell(self) -> Cell:
        """The square [lo, hi]^2 that holds the boundary, as drawings and files state it."""

    def images(self, positions: np.ndarray, radii: np.ndarray) -> DiskImages:
        """The disk copies to draw: the disks themselves by default."""
        return DiskImages(np.arange(positions.shape[0]), positions, False)

    @abstractmethod
    def clip_path(self, transform):
        """A matplotlib patch of the boundary's region (in data coordinates via ``transform``) to clip to."""

    @abstractmethod
    def draw(self, ax, **style):
        """Draw the boundary's outline on ``ax`` (matplotlib patch keywords in ``style``); return the patch."""

    @abstractmethod
    def record(self) -> dict:
        """The file record: ``{"kind", "size", "kn", "mu"}`` (None where the disks' value applies)."""

    @classmethod
    @abstractmethod
    def from_record(cls, size: float, kn: float | None = None, mu: float | None = None) -> "Boundary":
        """Rebuild from the fields of :meth:`record`."""

    @classmethod
    @abstractmethod
    def from_cell(cls, lo: np.ndarray, length: np.ndarray) -> tuple["Boundary", np.ndarray]:
        """The boundary of this kind that a foreign file's square box [lo, lo + length] describes, and the
        origin shift that takes the file's positions into jamkit's frame."""

    @abstractmethod
    def lammps(self, law, pair: str) -> LammpsBox:
        """How a LAMMPS script rebuilds this boundary, for disks obeying ``law`` with pair style ``pair``."""


@dataclass(frozen=True)
class CircularWall(Boundary):
    """A rigid circular container of radius ``radius`` centred at the origin (units of d_S).

    Disk-wall contacts use the linear law with stiffness ``kn`` and friction ``mu``; ``None`` means the
    disks' values. Area :math:`A^* = \\pi R^2`.

    >>> CircularWall(radius=10.0).area
    314.159...
    """

    radius: float
    kn: float | None = None
    mu: float | None = None

    kind = "circle"

    def __post_init__(self) -> None:
        object.__setattr__(self, "radius", _positive("CircularWall radius", self.radius))
        if self.kn is not None:
            object.__setattr__(self, "kn", _positive("CircularWall kn", self.kn))
        if self.mu is not None:
            mu = float(self.mu)
            if not math.isfinite(mu) or mu < 0:
                raise InputError(f"CircularWall mu must be >= 0, got {self.mu!r}.")
            object.__setattr__(self, "mu", mu)

    @property
    def size(self) -> float:
        return self.radius

    @property
    def area(self) -> float:
        return math.pi * self.radius**2

    @property
    def perimeter(self) -> float:
        return 2.0 * math.pi * self.radius

    def scaled(self, factor: float) -> "CircularWall":
        """The same wall with its radius multiplied by ``factor``."""
        return replace(self, radius=self.radius * _positive("scale factor", factor))

    def with_area(self, area: float) -> "CircularWall":
        return replace(self, radius=math.sqrt(_positive("area", area) / math.pi))

    @classmethod
    def from_area(cls, area: float) -> "CircularWall":
        return cls(radius=math.sqrt(_positive("area", area) / math.pi))

    def wall_contacts(self, positions: np.ndarray, radii: np.ndarray, skin: float = 0.0) -> WallContacts:
        return circle_wall_contacts(positions, radii, self.radius, skin)

    def wall_law(self, law) -> WallLaw:
        kn = law.kn if self.kn is None else self.kn
        return WallLaw(kn, law.ks_ratio * kn, law.mu if self.mu is None else self.mu)

    @property
    def kernel_args(self) -> KernelBoundary:
        return KernelBoundary(KERNEL_CIRCLE, self.radius)

    def check_disks(self, positions: np.ndarray, radii: np.ndarray) -> np.ndarray:
        """Every disk overlaps the inside of the wall, |x_alpha| < R + r_alpha (to round-off).

        A soft wall lets a centre pass the wall in dense static states: at rho_V ~ 1.5 a small disk pressed
        against the wall by big ones carries a wall overlap u_w = |x| + r - R above r (its centre beyond R),
        and the linear wall force K_n u_w still pushes it back along x/|x|. A disk wholly outside
        (u_w >= 2 r, no part of it in the container) is no contact of the model; it would only be measured
        as pressure. Such disks are refused."""
        dist = np.hypot(positions[:, 0], positions[:, 1])
        reach = dist - radii
        out = np.flatnonzero(reach >= self.radius * (1 + WALL_ROUNDOFF))
        if out.size:
            k = int(out[np.argmax(reach[out])])
            raise InputError(f"{out.size} disk(s) lie wholly outside the circular wall of radius "
                             f"{self.radius:.6g} (disk {k}, radius {radii[k]:.3g}, centred at distance "
                             f"{dist[k]:.6g} from the centre); enlarge the container or move the disks inside.")
        return positions

    def random_centres(self, rng: np.random.Generator, radii: np.ndarray) -> np.ndarray:
        room = self.radius - radii
        if np.any(room <= 0):
            raise InputError(f"the container (R = {self.radius:.3g} d_S) is smaller than a disk (radius "
                             f"{float(np.max(radii)):.3g} d_S); use more disks or a lower density.")
        rad = room * np.sqrt(rng.random(radii.shape[0]))  # area-uniform in the disk of radius R - r_i
        ang = 2.0 * np.pi * rng.random(radii.shape[0])
        return np.column_stack((rad * np.cos(ang), rad * np.sin(ang)))

    def cell(self) -> Cell:
        return Cell(-self.radius, self.radius, False)

    def clip_path(self, transform):
        from matplotlib.patches import Circle
        return Circle((0.0, 0.0), self.radius, transform=transform)

    def draw(self, ax, **style):
        from matplotlib.patches import Circle
        patch = Circle((0.0, 0.0), self.radius, **{"fill": False, "lw": 1.2, "ec": "k", "zorder": 3, **style})
        ax.add_patch(patch)
        return patch

    def record(self) -> dict:
        return {"kind": self.kind, "size": self.radius, "kn": self.kn, "mu": self.mu}

    @classmethod
    def from_record(cls, size: float, kn: float | None = None, mu: float | None = None) -> "CircularWall":
        return cls(radius=size, kn=kn, mu=mu)

    @classmethod
    def from_cell(cls, lo: np.ndarray, length: np.ndarray) -> tuple["CircularWall", np.ndarray]:
        """The circle inscribed in the square box, centred in it."""
        return cls(radius=float(length[0]) / 2), lo + length / 2

    def lammps(self, law, pair: str) -> LammpsBox:
        w = self.wall_law(law)
        return LammpsBox(
            (f"A circular wall of radius {self.radius!r} centred at (0, 0); jamkit's linear law there has",
             f"K_n = {w.kn!r}, K_s = {w.ks!r}, mu = {w.mu!r}. In the input script:"),
            "f f p",
            (f"region jamkit_wall cylinder z 0.0 0.0 {self.radius!r} INF INF side in",
             f"fix wall all wall/gran/region {pair} {w.kn!r} {w.ks!r} 0.0 0.0 {w.mu!r} 0 region jamkit_wall"))


@dataclass(frozen=True)
class PeriodicBox(Boundary):
    """A square periodic box of side ``side`` (units of d_S), positions in [0, side)^2.

    Area :math:`A^* = L^2`; separations follow the minimum-image convention. No wall: no wall contacts,
    no wall pressure.

    >>> PeriodicBox(side=4.0).displacement(np.array([3.5, -2.5]))
    array([-0.5,  1.5])
    """

    side: float

    kind = "periodic"
    scales_positions = True

    def __post_init__(self) -> None:
        object.__setattr__(self, "side", _positive("PeriodicBox side", self.side))

    @property
    def size(self) -> float:
        return self.side

    @property
    def area(self) -> float:
        return self.side**2

    @property
    def perimeter(self) -> float:
        return 0.0

    @property
    def period(self) -> float:
        return self.side

    def scaled(self, factor: float) -> "PeriodicBox":
        return replace(self, side=self.side * _positive("scale factor", factor))

    def with_area(self, area: float) -> "PeriodicBox":
        return replace(self, side=math.sqrt(_positive("area", area)))

    @classmethod
    def from_area(cls, area: float) -> "PeriodicBox":
        return cls(side=math.sqrt(_positive("area", area)))

    def wrap(self, positions: np.ndarray) -> np.ndarray:
        return np.mod(positions, self.side)

    def displacement(self, d: np.ndarray) -> np.ndarray:
        return d - self.side * np.round(d / self.side)

    @property
    def kernel_args(self) -> KernelBoundary:
        return KernelBoundary(KERNEL_PERIODIC, self.side)

    def check_disks(self, positions: np.ndarray, radii: np.ndarray) -> np.ndarray:
        """Disk diameters below the side (a disk must not touch its own image); positions wrapped into
        [0, L)^2."""
        if np.any(radii >= self.side / 2):
            raise InputError("a disk diameter must be smaller than the periodic box side.")
        if np.any((positions < 0) | (positions >= self.side)):
            positions = self.wrap(positions)
            # mod(-tiny, L) rounds to L itself: fold that one value back to 0 so that [0, L) holds.
            positions[positions >= self.side] = 0.0
        return positions

    def random_centres(self, rng: np.random.Generator, radii: np.ndarray) -> np.ndarray:
        return rng.random((radii.shape[0], 2)) * self.side

    def cell(self) -> Cell:
        return Cell(0.0, self.side, True)

    def images(self, positions: np.ndarray, radii: np.ndarray) -> DiskImages:
        """The disks and the periodic images of those that cross the box edges (drawn clipped to the box)."""
        side = self.side
        idx, cen = [np.arange(positions.shape[0])], [positions]
        need = {0: (np.ones(positions.shape[0], bool),) * 2,
                1: (positions[:, 0] - radii < 0, positions[:, 1] - radii < 0),
                -1: (positions[:, 0] + radii > side, positions[:, 1] + radii > side)}
        for sx in (-1, 0, 1):
            for sy in (-1, 0, 1):
                if sx == 0 and sy == 0:
                    continue
                k = np.flatnonzero(need[sx][0] & need[sy][1])
                if k.size:
                    idx.append(k)
                    cen.append(positions[k] + side * np.array([sx, sy], float))
        return DiskImages(np.concatenate(idx), np.vstack(cen), True)

    def clip_path(self, transform):
        from matplotlib.patches import Rectangle
        return Rectangle((0.0, 0.0), self.side, self.side, transform=transform)

    def draw(self, ax, **style):
        """The box outline, dashed: it is no wall."""
        from matplotlib.patches import Rectangle
        patch = Rectangle((0.0, 0.0), self.side, self.side,
                          **{"fill": False, "lw": 1.2, "ec": "k", "ls": "--", "zorder": 3, **style})
        ax.add_patch(patch)
        return patch

    def record(self) -> dict:
        return {"kind": self.kind, "size": self.side, "kn": None, "mu": None}

    @classmethod
    def from_record(cls, size: float, kn: float | None = None, mu: float | None = None) -> "PeriodicBox":
        if kn is not None or mu is not None:
            raise InputError("a periodic box has no wall, but the record gives it a wall K_n or mu; remove "
                             "wall_kn and wall_mu from the file or make it a circular boundary.")
        return cls(side=size)

    @classmethod
    def from_cell(cls, lo: np.ndarray, length: np.ndarray) -> tuple["PeriodicBox", np.ndarray]:
        """The box itself, its origin moved to (0, 0)."""
        return cls(side=float(length[0])), lo

    def lammps(self, law, pair: str) -> LammpsBox:
        return LammpsBox((f"A periodic square box of side {self.side!r}. In the input script:",), "p p p", ())


#: The boundaries by name (``kind``), for scene builders, file readers and the CLI's ``choices=``.
BOUNDARIES: dict[str, type[Boundary]] = {"circle": CircularWall, "periodic": PeriodicBox}


def boundary_class(kind: str) -> type[Boundary]:
    """The boundary class called ``kind`` (a key of :data:`BOUNDARIES`); InputError naming the choices."""
    try:
        return BOUNDARIES[kind]
    except (KeyError, TypeError):
        raise InputError(f"boundary must be one of {', '.join(map(repr, BOUNDARIES))}, got {kind!r}.") from None


def boundary_from_record(record: dict) -> Boundary:
    """Rebuild a boundary from its file record (:meth:`Boundary.record`: kind, size, kn, mu).

    >>> boundary_from_record(CircularWall(radius=3.0, kn=2.0).record())
    CircularWall(radius=3.0, kn=2.0, mu=None)
    """
    return boundary_class(record["kind"]).from_record(record["size"], record.get("kn"), record.get("mu"))
