"""The paper's container: a rigid circular wall of radius R centred at the origin, and its wall rule.

The wall carries the stiffness and friction of its contacts (``None`` means "the same as the disks'"),
because the paper's disk-wall contacts obey the same linear law as disk-disk contacts. Lengths are in
units of the small-disk diameter d_S.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from ..errors import InputError
from .base import (
    KERNEL_CIRCLE,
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

__all__ = ["CircularWall", "circle_wall_contacts", "circle_union_area"]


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
    return WallContacts(k, uk, normal, radii[k] - 0.5 * uk, rk, np.zeros(k.shape[0], np.int64))


# --- exact area of the union of disks inside the circle (Green's theorem on boundary arcs) ---------

def _merge(intervals: list[tuple[float, float]]) -> list[tuple[float, float]]:
    """Union of angular intervals, each given as (start, end) with end - start in (0, 2 pi]."""
    pieces = []
    for a, b in intervals:
        if b - a >= 2 * math.pi:
            return [(0.0, 2 * math.pi)]
        width = b - a
        a %= 2 * math.pi
        b = a + width
        if b > 2 * math.pi:
            pieces += [(a, 2 * math.pi), (0.0, b - 2 * math.pi)]
        else:
            pieces.append((a, b))
    pieces.sort()
    out: list[list[float]] = []
    for a, b in pieces:
        if out and a <= out[-1][1]:
            out[-1][1] = max(out[-1][1], b)
        else:
            out.append([a, b])
    return [(a, b) for a, b in out]


def _complement(merged: list[tuple[float, float]]) -> list[tuple[float, float]]:
    """The gaps in [0, 2 pi) between merged angular intervals (the uncovered arcs)."""
    if not merged:
        return [(0.0, 2 * math.pi)]
    gaps, start = [], 0.0
    for a, b in merged:
        if a > start:
            gaps.append((start, a))
        start = b
    if start < 2 * math.pi:
        gaps.append((start, 2 * math.pi))
    return gaps


def _arc_term(cx: float, cy: float, r: float, t1: float, t2: float) -> float:
    """(1/2) integral of (x dy - y dx) along the ccw arc of circle (c, r) from t1 to t2 (Green)."""
    return 0.5 * (r * r * (t2 - t1) + r * (cx * (math.sin(t2) - math.sin(t1)) - cy * (math.cos(t2) - math.cos(t1))))


def circle_union_area(positions: np.ndarray, radii: np.ndarray, neighbours: list[list[int]], radius: float) -> float:
    """Exact area (d_S^2) of (union of disks) ∩ (circle of ``radius`` R centred at the origin), by Green's
    theorem, :math:`A = \\frac12 \\oint (x\\,dy - y\\,dx)` over the boundary of the clipped union: the arcs
    of each disk circle inside the container and inside no other disk (``neighbours[i]``: the disks that
    disk i overlaps), plus the arcs of the container inside some disk. Triple overlaps are exact.

    >>> round(float(circle_union_area(np.array([[0.0, 0.0]]), np.array([0.5]), [[]], 3.0)) / math.pi, 12)
    0.25
    """
    pos, rad, R = positions, radii, radius
    neigh = neighbours
    total = 0.0
    wall_arcs = []
    for i in range(pos.shape[0]):
        cx, cy, r = pos[i, 0], pos[i, 1], rad[i]
        covered = []
        inside_other = False
        for j in neigh[i]:
            dx, dy = pos[j, 0] - cx, pos[j, 1] - cy
            d = math.hypot(dx, dy)
            if d + r <= rad[j]:
                inside_other = True
                break
            if d + rad[j] <= r:
                continue
            beta = math.acos(max(-1.0, min(1.0, (r * r + d * d - rad[j] ** 2) / (2 * r * d))))
            phi0 = math.atan2(dy, dx)
            covered.append((phi0 - beta, phi0 + beta))
        if inside_other:
            continue
        d = math.hypot(cx, cy)
        if d + r > R:  # part of circle i lies outside: "covered" by the exterior of the container
            if d == 0.0 or r - d >= R:
                cw = -1.0
            else:
                cw = (R * R - d * d - r * r) / (2 * d * r)
            if cw <= -1.0:
                continue
            beta = math.acos(min(1.0, cw))
            phi0 = math.atan2(cy, cx)
            covered.append((phi0 - beta, phi0 + beta))
            # The container arc inside disk i. Here |R - d| < r (d + r > R, and cw > -1 means R > |d - r|),
            # so cc = (R^2 + d^2 - r^2) / (2 R d) < 1: the arc is never empty.
            cc = (R * R + d * d - r * r) / (2 * R * d)
            b2 = math.acos(max(-1.0, cc))
            wall_arcs.append((phi0 - b2, phi0 + b2))
        for a, b in _complement(_merge(covered)):
            total += _arc_term(cx, cy, r, a, b)
    for a, b in _merge(wall_arcs):
        total += 0.5 * R * R * (b - a)
    return total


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
    description = "circular wall (the paper's container)"

    def __post_init__(self) -> None:
        object.__setattr__(self, "radius", positive("CircularWall radius", self.radius))
        if self.kn is not None:
            object.__setattr__(self, "kn", positive("CircularWall kn", self.kn))
        object.__setattr__(self, "mu", wall_mu("CircularWall", self.mu))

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
        return replace(self, radius=self.radius * positive("scale factor", factor))

    def with_area(self, area: float) -> "CircularWall":
        return replace(self, radius=math.sqrt(positive("area", area) / math.pi))

    @classmethod
    def from_area(cls, area: float) -> "CircularWall":
        return cls(radius=math.sqrt(positive("area", area) / math.pi))

    def wall_contacts(self, positions: np.ndarray, radii: np.ndarray, skin: float = 0.0) -> WallContacts:
        return circle_wall_contacts(positions, radii, self.radius, skin)

    def union_area(self, positions: np.ndarray, radii: np.ndarray, neighbours: list[list[int]]) -> float:
        """The union of the disks clipped to the circle: :func:`circle_union_area` (arcs, Green's theorem)."""
        return circle_union_area(positions, radii, neighbours, self.radius)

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
