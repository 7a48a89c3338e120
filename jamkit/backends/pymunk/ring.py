"""The segment ring that stands for a circular container in pymunk: its geometry, pure functions.

pymunk has no circular container. A :class:`jamkit.CircularWall` of radius R becomes a ring of ``n``
``Segment`` shapes of radius (half-thickness) ``s`` (:data:`WALL_THICKNESS`): segment k lies on the line
:math:`x\\cdot\\hat n_k = h + s` with :math:`\\hat n_k = (\\cos 2\\pi k/n, \\sin 2\\pi k/n)`, so its inner
surface is the line :math:`x\\cdot\\hat n_k = h`. The container is the regular n-gon of apothem (inner
radius) ``h``; built from the wall it has h = R: the polygon touches the circle at the chord midpoints
and lies outside it elsewhere, by at most

.. math:: \\delta_\\mathrm{ring} = R\\,(1/\\cos(\\pi/n) - 1) \\approx R\\,\\pi^2/(2n^2)

at the corners. A disk at distance :math:`\\rho` from the centre, at angle :math:`\\delta \\le \\pi/n`
from the nearest chord normal, overlaps the circle by :math:`u = \\rho + r - R` and the segment by
:math:`u_\\mathrm{seg} = \\rho\\cos\\delta + r - R`, so :math:`0 \\le u - u_\\mathrm{seg} \\le
R(1 - \\cos(\\pi/n))` (:func:`ring_error`) and the normals differ by at most :math:`\\pi/n`. The default
``n`` keeps this below :data:`RING_TOLERANCE`. Polygon area :math:`A^* = n h^2 \\tan(\\pi/n)`
(:func:`ring_area`). Lengths in d_S.
"""

from __future__ import annotations

import math

from ...errors import InputError
from ...packing import Packing

__all__ = ["RING_TOLERANCE", "WALL_THICKNESS", "ring_error", "segments_for", "ring_area"]

#: Largest polygon error R (1 - cos(pi/n)) of a scene's default ring, in d_S: 1e-4 d_S, the gap
#: tolerance of the jamming analysis and below the residual overlaps of a pymunk packing (~1e-4 d_S);
#: n ~ pi sqrt(R / 2e-4) segments (R = 21: 1020), each a kinematic body costing ~0.5 us per step.
RING_TOLERANCE = 1e-4

#: Half-thickness of the wall segments, in d_S. A disk tunnels through a segment only if it moves more
#: than r + s >= 0.55 d_S in one step; nothing in jamkit's scenes comes close.
WALL_THICKNESS = 0.05


def ring_error(radius: float, n_segments: int) -> float:
    """Largest gap between a circle of radius R and a ring of n chords touching it at their midpoints,
    measured along a disk's radius: :math:`R(1 - \\cos(\\pi / n))` (units of R).

    >>> f"{ring_error(15.0, 2720):.2e}"
    '1.00e-05'
    """
    if n_segments < 3:
        raise InputError(f"a ring needs at least 3 segments, got {n_segments!r}.")
    return float(radius) * (1.0 - math.cos(math.pi / n_segments))


def segments_for(radius: float, tol: float = RING_TOLERANCE) -> int:
    """Fewest segments n >= 64 with :func:`ring_error` (R, n) <= ``tol``: n = ceil(pi / acos(1 - tol/R)).

    >>> segments_for(15.0, 1e-5)
    2721
    """
    radius, tol = float(radius), float(tol)
    if not (radius > 0 and tol > 0):
        raise InputError("segments_for needs a positive radius and tolerance.")
    if tol >= radius:
        return 64
    n = max(64, math.ceil(math.pi / math.acos(1.0 - tol / radius)))
    while ring_error(radius, n) > tol:  # guard the rounding of acos near 1
        n += 1
    return n


def ring_area(apothem: float, n_segments: int) -> float:
    """Area of the regular n-gon of apothem h: :math:`n h^2 \\tan(\\pi/n)` (the pymunk container)."""
    return n_segments * apothem**2 * math.tan(math.pi / n_segments)


#: The boundaries this backend can rebuild in pymunk: a circular wall becomes the segment ring. pymunk
#: has no periodic space, and another wall would need its own polygon (asked by name, not by type: see
#: jamkit.boundary.BOUNDARIES).
RING_BOUNDARIES = ("circle",)


def ring_radius(packing, what: str) -> float:
    """The wall radius R (d_S) of ``packing``'s container, which the ring is built on; InputError naming
    ``what`` when the container is not one pymunk can model."""
    if not isinstance(packing, Packing):
        raise InputError(f"{what} needs a jamkit.Packing, got a {type(packing).__name__}.")
    if packing.boundary.kind not in RING_BOUNDARIES:
        raise InputError(f"{what} needs a jamkit.Packing in a CircularWall, got a {packing.boundary.kind!r} "
                         "container: pymunk models a circular wall as a ring of segments and has no periodic "
                         "boundaries.")
    return float(packing.boundary.size)
