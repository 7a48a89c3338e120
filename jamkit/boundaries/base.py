"""The Boundary interface and the small named results its methods return (lengths in d_S).

Code outside the ``boundaries`` package (and the kernels, which take plain arrays) never asks which
boundary it has; it asks the boundary (:class:`Boundary`): minimum image, wrapping, area and rescaling,
the disk-wall contacts (:meth:`Boundary.wall_contacts`, the one Python copy of each wall rule), the wall's
own contact law, the kernels' descriptor, the exact union area clipped to its shape
(:meth:`Boundary.union_area`), validation and random placement of disks, drawing, and the file records.
Each boundary is one file of this package (``circle``, ``periodic``, ``segments``) and one entry in
:data:`jamkit.boundaries.BOUNDARIES`; the kernels carry one branch per kernel code.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from typing import ClassVar, NamedTuple

import numpy as np

from ..errors import InputError

__all__ = ["Boundary", "WallContacts", "WallLaw", "KernelBoundary", "Cell", "DiskImages", "LammpsBox",
           "WALL_ROUNDOFF", "KERNEL_CIRCLE", "KERNEL_PERIODIC", "KERNEL_SEGMENTS"]

#: Disks may reach this far (relative to the boundary's size) beyond a wall: a few units of round-off, so
#: that a disk placed exactly against the limit is not refused for its last bit.
WALL_ROUNDOFF = 8 * np.finfo(float).eps

#: Boundary codes of the kernels' parameter vector (:class:`KernelBoundary`); each kernel branches on them.
KERNEL_CIRCLE, KERNEL_PERIODIC, KERNEL_SEGMENTS = 0.0, 1.0, 2.0


def positive(name: str, value: float) -> float:
    """``value`` as a float when it is positive and finite; else InputError naming ``name``.

    >>> positive("side", 2)
    2.0
    """
    value = float(value)
    if not math.isfinite(value) or value <= 0.0:
        raise InputError(f"{name} must be a positive finite number, got {value!r}.")
    return value


def wall_mu(owner: str, mu: float | None) -> float | None:
    """A wall's own friction coefficient: None (the disks' value) or a finite mu >= 0; else InputError.

    >>> wall_mu("CircularWall", 0.3)
    0.3
    """
    if mu is None:
        return None
    value = float(mu)
    if not math.isfinite(value) or value < 0:
        raise InputError(f"{owner} mu must be >= 0, got {mu!r}.")
    return value


class WallContacts(NamedTuple):
    """Disk-wall contacts: disk ``index`` (K,) int64 (sorted), overlap ``overlap`` u_w (K,) (Eq. 1 with the
    wall as the second body; units d_S), outward unit ``normal`` (K, 2) (from the disk centre towards the
    wall), lever arm ``lever`` a = r - u_w / 2 (K,) (Eq. 2), and ``centre_distance`` (K,): the distance
    of the disk centre from the wall's centre of curvature (|x| for the circle; inf for a flat wall),
    over which the normal turns as the disk moves (the geometric term u_w / |x| of the Hessian); and
    ``wall`` (K,) int64, the wall slot of each contact (0 for the circle's one wall; the segment number
    of a :class:`~jamkit.boundaries.segments.SegmentBox`), the column pair 2 s, 2 s + 1 of the packing's
    ``wall_springs`` that holds the contact's tangential spring. A disk in a corner touches two walls and
    is listed twice, contacts sorted by (index, wall)."""

    index: np.ndarray
    overlap: np.ndarray
    normal: np.ndarray
    lever: np.ndarray
    centre_distance: np.ndarray
    wall: np.ndarray


class WallLaw(NamedTuple):
    """The wall's contact constants, resolved against the disks' law: K_n, K_s = ks_ratio K_n, mu."""

    kn: float
    ks: float
    mu: float


class KernelBoundary(NamedTuple):
    """What the kernels read about a boundary: ``code`` (:data:`KERNEL_CIRCLE` / :data:`KERNEL_PERIODIC` /
    :data:`KERNEL_SEGMENTS`, a float because it travels in the kernels' float parameter vector), ``size``
    (R, L or the box's inradius, d_S) and ``walls``: the flat walls as (n_x, n_y, c) triples, outward unit
    normal n and offset c of the half-plane n.x <= c the disks live in (empty for the circle and the
    periodic box)."""

    code: float
    size: float
    walls: tuple[float, ...] = ()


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


def no_wall_contacts() -> WallContacts:
    """The empty contact list (a boundary without wall)."""
    return WallContacts(np.zeros(0, np.int64), np.zeros(0), np.zeros((0, 2)), np.zeros(0), np.zeros(0),
                        np.zeros(0, np.int64))


class Boundary(ABC):
    """The interface every boundary implements (lengths in d_S, areas in d_S^2).

    ``kind`` names it in files, in :data:`~jamkit.boundaries.BOUNDARIES` and on the command line; ``size``
    is its defining length (R, L, a box's inradius); ``period`` the period of positions (None without
    periodic images)."""

    kind: ClassVar[str]
    #: A few words naming the boundary in the command line's help (``--boundary``); the kind when empty.
    description: ClassVar[str] = ""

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
        """Disks whose wall overlap exceeds -``skin`` (see :func:`~jamkit.boundaries.circle.circle_wall_contacts`);
        empty by default."""
        return no_wall_contacts()

    @property
    def wall_slots(self) -> int:
        """S, the tangential springs a disk can carry with the walls at once: the packing's
        ``wall_springs`` is (N, 2 S), columns 2 s, 2 s + 1 the spring with wall slot s (``WallContacts.wall``).
        1 by default: the circle's one wall (and the periodic box keeps one slot of zeros, as ever)."""
        return 1

    def wall_law(self, law) -> WallLaw:
        """The wall's K_n, K_s and mu for disks obeying ``law`` (the disks' own values by default)."""
        return WallLaw(law.kn, law.ks_ratio * law.kn, law.mu)

    @property
    @abstractmethod
    def kernel_args(self) -> KernelBoundary:
        """The (code, size) the force kernels read."""

    # --- measures ---------------------------------------------------------------------------------
    def union_area(self, positions: np.ndarray, radii: np.ndarray, neighbours: list[list[int]]) -> float:
        """Exact area (units d_S^2) of the union of the disks clipped to the region the disks live in, the
        numerator of phi (:func:`jamkit.measure.packing_fraction`); ``neighbours[i]`` lists the disks that
        disk i overlaps (:func:`~jamkit.boundaries.union.neighbour_lists`). Each boundary clips by its own
        shape; a boundary without the method is refused with InputError."""
        raise InputError(f"the exact union area is not implemented for a {self.kind!r} boundary; it is for "
                         f"the boundaries of jamkit.boundaries.BOUNDARIES.")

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
