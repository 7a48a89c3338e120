"""The exact area of a union of disks by power cells: the geometry the periodic box and the box of flat
walls share for :meth:`~jamkit.boundaries.base.Boundary.union_area` (lengths in d_S, areas in d_S^2).

The power (Laguerre) cells of the disks partition the plane, and a point of the union lies in the disk of
its own cell, so the pieces disk_i ∩ cell_i are disjoint and cover the union. Only overlapping neighbours
bound a disk's piece, so the computation is local (periodic-safe through the boundary's minimum image)
and flat walls clip each piece as one more half-plane. Triple and higher overlaps are exact.
"""

from __future__ import annotations

import math
from typing import Callable

import numpy as np

__all__ = ["neighbour_lists", "power_cell_union_area", "clip_polygon", "triangle_in_circle"]


def neighbour_lists(pairs: np.ndarray, n: int) -> list[list[int]]:
    """For each of ``n`` disks, the disks it overlaps, from ``pairs`` (M, 2) (i < j), in pair order.

    >>> [[int(j) for j in js] for js in neighbour_lists(np.array([[0, 1], [0, 2]]), 3)]
    [[1, 2], [0], [0]]
    """
    neigh: list[list[int]] = [[] for _ in range(n)]
    for i, j in pairs:
        neigh[i].append(j)
        neigh[j].append(i)
    return neigh


def triangle_in_circle(ax: float, ay: float, bx: float, by: float, r: float) -> float:
    """Signed area of (disk of radius r at the origin) ∩ (triangle 0, a, b): the triangle pieces of the
    chord a -> b inside the disk plus the circular sectors of the pieces outside it.

    >>> round(triangle_in_circle(1.0, 0.0, 0.0, 1.0, 2.0), 12)  # the whole triangle lies inside
    0.5
    """
    dx, dy = bx - ax, by - ay
    qa = dx * dx + dy * dy
    if qa == 0.0:
        return 0.0
    qb = 2.0 * (ax * dx + ay * dy)
    qc = ax * ax + ay * ay - r * r
    cuts = [0.0]
    disc = qb * qb - 4.0 * qa * qc
    if disc <= 0.0:
        # The segment's line misses the open disk or is tangent to it (the bounding square's edges are):
        # the whole piece is a sector. The midpoint test below would count a tangent edge as inside.
        return 0.5 * r * r * math.atan2(ax * by - ay * bx, ax * bx + ay * by)
    if disc > 0.0:
        sq = math.sqrt(disc)
        cuts += [t for t in ((-qb - sq) / (2 * qa), (-qb + sq) / (2 * qa)) if 0.0 < t < 1.0]
    cuts.append(1.0)
    total = 0.0
    for t0, t1 in zip(cuts, cuts[1:]):
        px, py, qx, qy = ax + t0 * dx, ay + t0 * dy, ax + t1 * dx, ay + t1 * dy
        tm = 0.5 * (t0 + t1)
        mx, my = ax + tm * dx, ay + tm * dy
        cross, dot = px * qy - py * qx, px * qx + py * qy
        if mx * mx + my * my <= r * r:
            total += 0.5 * cross          # the chord piece lies inside the disk: a triangle
        else:
            total += 0.5 * r * r * math.atan2(cross, dot)  # outside: a circular sector
    return total


def clip_polygon(poly, ex: float, ey: float, h: float):
    """Sutherland-Hodgman: the part of the convex polygon ``poly`` ((x, y), ...) with x.e <= h.

    >>> clip_polygon([(0, 0), (2, 0), (2, 2), (0, 2)], 1.0, 0.0, 1.0)
    [(0, 0), (1.0, 0.0), (1.0, 2.0), (0, 2)]
    """
    out = []
    for k in range(len(poly)):
        (ax, ay), (bx, by) = poly[k], poly[(k + 1) % len(poly)]
        sa, sb = ax * ex + ay * ey - h, bx * ex + by * ey - h
        if sa <= 0:
            out.append((ax, ay))
        if (sa < 0 < sb) or (sb < 0 < sa):
            t = sa / (sa - sb)
            out.append((ax + t * (bx - ax), ay + t * (by - ay)))
    return out


def power_cell_union_area(positions: np.ndarray, radii: np.ndarray, neighbours: list[list[int]],
                          displacement: Callable[[np.ndarray], np.ndarray],
                          walls: np.ndarray | None = None) -> float:
    """Union area as :math:`\\sum_i |\\mathrm{disk}_i \\cap \\mathrm{cell}_i|` over the power cells (exact).

    The radical line of disk i with an overlapping neighbour j (separation from ``displacement``, the
    boundary's minimum image) lies at distance :math:`(d^2 + r_i^2 - r_j^2) / 2d` from c_i along the
    unit separation; ``walls`` (W, 3) rows (n_x, n_y, c): flat walls n.x <= c that clip every piece as
    well (so that the union is clipped to the container; the pieces stay convex polygons). Units d_S^2.
    """
    pos, rad = positions, radii
    total = 0.0
    for i in range(pos.shape[0]):
        r = rad[i]
        b = 2.0 * r  # a square around the disk, not tangent to it (tangency would confuse the inside test)
        poly = [(-b, -b), (b, -b), (b, b), (-b, b)]
        for j in neighbours[i]:
            ex, ey = displacement(pos[j] - pos[i])
            d = math.hypot(ex, ey)
            h = (d * d + r * r - rad[j] ** 2) / (2 * d)
            ex, ey = ex / d, ey / d
            poly = clip_polygon(poly, ex, ey, h)
            if not poly:
                break
        for nx, ny, c in (() if walls is None else walls):
            if not poly:
                break
            poly = clip_polygon(poly, nx, ny, c - nx * pos[i, 0] - ny * pos[i, 1])  # the wall seen from c_i
        for k in range(len(poly)):
            (ax, ay), (bx, by) = poly[k], poly[(k + 1) % len(poly)]
            total += triangle_in_circle(ax, ay, bx, by, r)
    return total
