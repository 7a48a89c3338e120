"""A closed convex container of straight rigid walls (a box to begin with), and its wall rule.

The container is the convex polygon of its ``vertices`` (counter-clockwise, units d_S); wall s is the
segment from vertex s to vertex s + 1, and the disks live in the intersection of the half-planes
:math:`n_s \\cdot x \\le c_s` (n_s the outward unit normal of wall s, c_s its offset). A disk's overlap with
wall s is :math:`u_s = n_s \\cdot x + r - c_s` (Eq. 1 with the wall as the second body), its normal n_s:
the same linear law (K_n, K_s, mu: the wall's own ``kn`` and ``mu``, None meaning the disks' values) as
the circular wall, normal and tangential. A disk in a corner touches two walls and carries one
tangential spring per wall: the packing's ``wall_springs`` is (N, 2 W) for W walls, columns 2 s, 2 s + 1
the spring with wall s (the circle is W = 1).

The contact is with the wall's line. For a centre inside the polygon the foot of the perpendicular lies on
the segment itself whenever both corners of the wall are at least right angles (every box); in a corner
sharper than 90 degrees a disk can touch a line just beyond its segment's end, where it also touches the
neighbouring wall.

Isotropic compression (:meth:`SegmentBox.scaled`) scales the polygon about its centroid. A box centred at
the origin stays exactly centred (its centroid is computed as exactly 0), so a square keeps its one-length
file record (:meth:`SegmentBox.record`: ``size`` is the half side).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from .base import (
    KERNEL_SEGMENTS,
    WALL_ROUNDOFF,
    Boundary,
    Cell,
    KernelBoundary,
    LammpsBox,
    WallContacts,
    WallLaw,
    positive,
    wall_mu,
)
from .union import power_cell_union_area

__all__ = ["SegmentBox", "segment_wall_contacts"]

#: Rejection-sampling rounds :meth:`SegmentBox.random_centres` tries before it gives up on a disk.
PLACEMENT_ROUNDS = 1000


def segment_wall_contacts(positions: np.ndarray, radii: np.ndarray, walls: np.ndarray,
                          skin: float = 0.0) -> WallContacts:
    """THE disk-wall contact rule of flat walls: ``walls`` (W, 3) rows (n_x, n_y, c), n the outward unit
    normal and the disks inside n.x <= c (units d_S).

    :math:`u_s = n_s \\cdot x + r - c_s` for every disk and wall; a pair is listed when :math:`u_s >
    -\\mathrm{skin}`, sorted by (disk, wall), with normal n_s, lever r - u_s / 2, centre distance inf (the
    normal does not turn) and wall slot s. The NumPy kernel calls this function; the numba kernel carries
    its own inlined copy, held to this one by tests/test_segment_box.py.

    >>> walls = SegmentBox.square(4.0).walls          # bottom, right, top, left
    >>> w = segment_wall_contacts(np.array([[1.7, -1.8], [0.0, 0.0]]), np.array([0.5, 0.5]), walls)
    >>> w.index.tolist(), w.wall.tolist(), w.overlap.round(3).tolist()
    ([0, 0], [0, 1], [0.3, 0.2])
    """
    nx, ny, c = walls[:, 0], walls[:, 1], walls[:, 2]
    u = positions[:, 0, None] * nx + positions[:, 1, None] * ny - c + radii[:, None]
    k, s = np.nonzero(u > -skin)  # row-major: sorted by disk, then by wall
    uk = u[k, s]
    normal = np.column_stack((nx[s], ny[s]))
    return WallContacts(k.astype(np.int64), uk, normal, radii[k] - 0.5 * uk, np.full(k.shape[0], np.inf),
                        s.astype(np.int64))


def _as_vertices(vertices) -> tuple[tuple[float, float], ...]:
    try:
        v = np.array(vertices, dtype=float)
    except (TypeError, ValueError):
        raise InputError("SegmentBox vertices must be a list of (x, y) pairs of numbers.") from None
    if v.ndim != 2 or v.shape[1] != 2 or v.shape[0] < 3:
        raise InputError(f"SegmentBox needs at least 3 vertices as (x, y) pairs, got shape {v.shape}.")
    if not np.all(np.isfinite(v)):
        raise InputError("SegmentBox vertices must be finite numbers.")
    e = np.roll(v, -1, axis=0) - v
    turn = e[:, 0] * np.roll(e, -1, axis=0)[:, 1] - e[:, 1] * np.roll(e, -1, axis=0)[:, 0]
    scale = float(np.max(np.hypot(e[:, 0], e[:, 1])))
    if scale <= 0 or np.any(turn <= 1e-12 * scale * scale):
        raise InputError("SegmentBox vertices must make a convex polygon in counter-clockwise order, with "
                         "no repeated vertex and no straight angle; reverse a clockwise list.")
    return tuple((float(x), float(y)) for x, y in v)


@dataclass(frozen=True)
class SegmentBox(Boundary):
    """A rigid convex container of straight walls: the polygon of ``vertices`` (counter-clockwise,
    units d_S). Wall contacts use the linear law with stiffness ``kn`` and friction ``mu`` (None: the
    disks' values). Area by the shoelace formula, :math:`A^* = \\frac12 \\sum_s (x_s y_{s+1} - x_{s+1} y_s)`.

    >>> box = SegmentBox.rectangle(4.0, 2.0)
    >>> box.area, box.perimeter, box.size, box.wall_slots
    (8.0, 12.0, 1.0, 4)
    """

    vertices: tuple[tuple[float, float], ...]
    kn: float | None = None
    mu: float | None = None

    kind = "box"
    description = "box of flat walls"

    def __post_init__(self) -> None:
        object.__setattr__(self, "vertices", _as_vertices(self.vertices))
        if self.kn is not None:
            object.__setattr__(self, "kn", positive("SegmentBox kn", self.kn))
        object.__setattr__(self, "mu", wall_mu("SegmentBox", self.mu))

    # --- constructors -----------------------------------------------------------------------------
    @classmethod
    def rectangle(cls, width: float, height: float, kn: float | None = None,
                  mu: float | None = None) -> "SegmentBox":
        """The axis-aligned box of ``width`` x ``height`` (d_S) centred at the origin; walls 0-3 are the
        bottom, right, top and left sides."""
        a, b = positive("SegmentBox width", width) / 2, positive("SegmentBox height", height) / 2
        return cls(((-a, -b), (a, -b), (a, b), (-a, b)), kn, mu)

    @classmethod
    def square(cls, side: float, kn: float | None = None, mu: float | None = None) -> "SegmentBox":
        """The square box of ``side`` (d_S) centred at the origin."""
        return cls.rectangle(side, side, kn, mu)

    # --- geometry ---------------------------------------------------------------------------------
    @property
    def _v(self) -> np.ndarray:
        return np.array(self.vertices)

    @property
    def walls(self) -> np.ndarray:
        """(W, 3) rows (n_x, n_y, c) of the walls' half-planes n.x <= c: outward unit normal and offset."""
        v = self._v
        e = np.roll(v, -1, axis=0) - v
        length = np.hypot(e[:, 0], e[:, 1])
        nx, ny = e[:, 1] / length, -e[:, 0] / length  # the edge turned clockwise: outward for CCW vertices
        return np.column_stack((nx, ny, nx * v[:, 0] + ny * v[:, 1]))

    @property
    def centre(self) -> np.ndarray:
        """The polygon's area centroid (d_S), about which :meth:`scaled` scales it."""
        v = self._v
        w = np.roll(v, -1, axis=0)
        cross = v[:, 0] * w[:, 1] - w[:, 0] * v[:, 1]
        return np.array([np.sum((v[:, 0] + w[:, 0]) * cross), np.sum((v[:, 1] + w[:, 1]) * cross)]) / (
            3.0 * np.sum(cross))

    @property
    def size(self) -> float:
        """The inradius about the centre: the distance from the centroid to the nearest wall (d_S); the
        half side of a square."""
        w, c = self.walls, self.centre
        return float(np.min(w[:, 2] - w[:, 0] * c[0] - w[:, 1] * c[1]))

    @property
    def area(self) -> float:
        v = self._v
        w = np.roll(v, -1, axis=0)
        return float(0.5 * np.sum(v[:, 0] * w[:, 1] - w[:, 0] * v[:, 1]))

    @property
    def perimeter(self) -> float:
        e = np.roll(self._v, -1, axis=0) - self._v
        return float(np.sum(np.hypot(e[:, 0], e[:, 1])))

    @property
    def wall_slots(self) -> int:
        """One tangential spring per wall: W."""
        return len(self.vertices)

    def scaled(self, factor: float) -> "SegmentBox":
        """The same walls with every length multiplied by ``factor``, about the centroid."""
        f, c = positive("scale factor", factor), self.centre
        return SegmentBox(tuple((c[0] + f * (x - c[0]), c[1] + f * (y - c[1])) for x, y in self.vertices),
                          self.kn, self.mu)

    def with_area(self, area: float) -> "SegmentBox":
        return self.scaled(math.sqrt(positive("area", area) / self.area))

    @classmethod
    def from_area(cls, area: float) -> "SegmentBox":
        """The square of area ``area`` centred at the origin."""
        return cls.square(math.sqrt(positive("area", area)))

    # --- contacts with the wall -------------------------------------------------------------------
    def wall_contacts(self, positions: np.ndarray, radii: np.ndarray, skin: float = 0.0) -> WallContacts:
        return segment_wall_contacts(positions, radii, self.walls, skin)

    def wall_law(self, law) -> WallLaw:
        kn = law.kn if self.kn is None else self.kn
        return WallLaw(kn, law.ks_ratio * kn, law.mu if self.mu is None else self.mu)

    @property
    def kernel_args(self) -> KernelBoundary:
        return KernelBoundary(KERNEL_SEGMENTS, self.size, tuple(float(x) for x in self.walls.ravel()))

    def union_area(self, positions: np.ndarray, radii: np.ndarray, neighbours: list[list[int]]) -> float:
        """The power-cell pieces of the disks (:func:`~jamkit.boundaries.union.power_cell_union_area`),
        each clipped by the box's edges, the half-planes n_s.x <= c_s of :attr:`walls`."""
        return power_cell_union_area(positions, radii, neighbours, self.displacement, self.walls)

    # --- disks --------------------------------------------------------------------------------------
    def check_disks(self, positions: np.ndarray, radii: np.ndarray) -> np.ndarray:
        """Every disk overlaps the inside of each wall, n_s.x - r < c_s (to round-off): a soft wall lets a
        centre pass a wall in dense states (as for the circle), but a disk wholly beyond a wall is no
        contact of the model and is refused."""
        w = self.walls
        reach = positions @ w[:, :2].T - w[:, 2] - radii[:, None]  # (N, W): > 0 wholly beyond wall s
        limit = WALL_ROUNDOFF * max(self.size, float(np.max(np.abs(self._v))))
        out = np.flatnonzero(np.max(reach, axis=1) >= limit)
        if out.size:
            k = int(out[np.argmax(np.max(reach[out], axis=1))])
            raise InputError(f"{out.size} disk(s) lie wholly outside the box (disk {k}, radius {radii[k]:.3g}, "
                             f"centred at ({positions[k, 0]:.6g}, {positions[k, 1]:.6g})); enlarge the box or "
                             "move the disks inside.")
        return positions

    def random_centres(self, rng: np.random.Generator, radii: np.ndarray) -> np.ndarray:
        """Uniform over the places where each disk lies inside every wall (n_s.x <= c_s - r), by
        rejection from the bounding rectangle."""
        if np.any(radii >= self.size):
            raise InputError(f"the box (inradius {self.size:.3g} d_S) is too small for a disk of radius "
                             f"{float(np.max(radii)):.3g} d_S; use more disks or a lower density.")
        w, v = self.walls, self._v
        lo, hi = v.min(axis=0), v.max(axis=0)
        out = np.empty((radii.shape[0], 2))
        todo = np.arange(radii.shape[0])
        for _ in range(PLACEMENT_ROUNDS):
            x = lo + (hi - lo) * rng.random((todo.shape[0], 2))
            ok = np.all(x @ w[:, :2].T <= w[:, 2] - radii[todo, None], axis=1)
            out[todo[ok]] = x[ok]
            todo = todo[~ok]
            if not todo.size:
                return out
        raise InputError(f"could not place {todo.size} disk(s) inside the box in {PLACEMENT_ROUNDS} tries; use "
                         "a larger box or smaller disks.")

    # --- drawing and files ------------------------------------------------------------------------
    def cell(self) -> Cell:
        """The square around the polygon's bounding box, from its lowest to its highest coordinate."""
        v = self._v
        return Cell(float(v.min()), float(v.max()), False)

    def clip_path(self, transform):
        from matplotlib.patches import Polygon
        return Polygon(self._v, closed=True, transform=transform)

    def draw(self, ax, **style):
        from matplotlib.patches import Polygon
        patch = Polygon(self._v, closed=True, **{"fill": False, "lw": 1.2, "ec": "k", "zorder": 3, **style})
        ax.add_patch(patch)
        return patch

    def _square_half_side(self) -> float | None:
        """h when this is the square [-h, h]^2 exactly (the one shape a file record holds), else None."""
        h = self.vertices[1][0]
        return h if self.vertices == ((-h, -h), (h, -h), (h, h), (-h, h)) else None

    def record(self) -> dict:
        """``size`` is the half side h of the square [-h, h]^2. Other shapes are refused: the file record
        holds one length."""
        h = self._square_half_side()
        if h is None:
            raise InputError("only a square box centred at the origin (SegmentBox.square) can be written to a "
                             "file or run directory today: the record holds one length.")
        return {"kind": self.kind, "size": h, "kn": self.kn, "mu": self.mu}

    @classmethod
    def from_record(cls, size: float, kn: float | None = None, mu: float | None = None) -> "SegmentBox":
        h = positive("box half side", size)
        return cls(((-h, -h), (h, -h), (h, h), (-h, h)), kn, mu)

    @classmethod
    def from_cell(cls, lo: np.ndarray, length: np.ndarray) -> tuple["SegmentBox", np.ndarray]:
        """The square box itself, its centre moved to (0, 0)."""
        return cls.square(float(length[0])), lo + length / 2

    def lammps(self, law, pair: str) -> LammpsBox:
        """A block region with granular walls (an axis-aligned rectangle); other shapes are refused."""
        v = self._v
        lo, hi = [float(x) for x in v.min(axis=0)], [float(x) for x in v.max(axis=0)]
        corners = {(lo[0], lo[1]), (hi[0], lo[1]), (hi[0], hi[1]), (lo[0], hi[1])}
        if len(self.vertices) != 4 or set(self.vertices) != corners:
            raise InputError("only an axis-aligned rectangular box can be written for LAMMPS (a block region); "
                             "write the packing as .npz or extended XYZ instead.")
        w = self.wall_law(law)
        return LammpsBox(
            (f"A box of walls [{lo[0]!r}, {hi[0]!r}] x [{lo[1]!r}, {hi[1]!r}]; jamkit's linear law there has",
             f"K_n = {w.kn!r}, K_s = {w.ks!r}, mu = {w.mu!r}. In the input script:"),
            "f f p",
            (f"region jamkit_wall block {lo[0]!r} {hi[0]!r} {lo[1]!r} {hi[1]!r} INF INF side in",
             f"fix wall all wall/gran/region {pair} {w.kn!r} {w.ks!r} 0.0 0.0 {w.mu!r} 0 region jamkit_wall"))
