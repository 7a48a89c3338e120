"""Contact and collision analytics on pymunk scenes: what pymunk's collision detection finds on a static
configuration, which disks touch within a gap, and the outcome of an isolated two-disk impact.

pymunk has no contact stiffness (contacts are velocity constraints solved by sequential impulses), so
overlaps and forces are not comparable with jamkit's soft disks; geometry and collision outcomes are.
Lengths in d_S; see docs/pymunk.md.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
import pymunk

from ...boundary import CircularWall
from ...errors import InputError
from ...packing import Packing
from ._chipmunk import collide
from .ring import ring_radius, segments_for
from .scene import PymunkContacts, PymunkScene

__all__ = ["GEOMETRY_RING_TOLERANCE", "contact_geometry", "touching", "Touching", "two_disk_collision",
           "DiskPairState"]

#: Polygon error of the ring used by the geometry cross-check (``contact_geometry(wall='ring')``):
#: 1e-6 d_S (R = 15: 8600 segments; only one collision pass is run).
GEOMETRY_RING_TOLERANCE = 1e-6


def contact_geometry(packing: Packing, *, wall: str = "tangent", n_segments: int | None = None) -> PymunkContacts:
    """The contacts of a static configuration according to pymunk's collision detection.

    Disk-disk contacts come from a Space holding the disks (circle-circle test
    :math:`|x_j - x_i|^2 < (r_i + r_j)^2`, normal (x_j - x_i)/|x_j - x_i|, depth r_i + r_j - |x_j - x_i|).
    Disk-wall contacts against

    * ``wall='tangent'`` (exact): for every disk a segment tangent to the container circle at the disk's
      polar angle, i.e. the line :math:`x\\cdot\\hat x_k = R`; pymunk's distance from the disk to that
      line is exactly R - |x_k|, so its depth is jamkit's :math:`u = |x_k| + r_k - R` and its normal the
      radial direction. Contacts of a disk with another disk's tangent segment are discarded.
    * ``wall='ring'``: the scene's segment ring (the container pymunk simulates; default
      :data:`GEOMETRY_RING_TOLERANCE`), depths within :func:`~jamkit.backends.pymunk.ring.ring_error`
      below jamkit's and normals within pi/n. A disk pressed into the ring also touches neighbouring chords: see
      :meth:`PymunkContacts.deepest_wall`.

    >>> import jamkit
    >>> p = jamkit.Packing([[0.0, 0.0], [2.4, 0.0]], [0.5, 0.7], boundary=jamkit.CircularWall(radius=3.0))
    >>> c = contact_geometry(p)
    >>> c.wall_index.tolist(), round(float(c.wall_u[0]), 12), c.wall_normal[0].round(12).tolist()
    ([1], 0.1, [1.0, 0.0])
    """
    R = ring_radius(packing, "contact_geometry")
    if wall == "ring":
        n = segments_for(R, GEOMETRY_RING_TOLERANCE) if n_segments is None else n_segments
        return PymunkScene(packing, n_segments=n).contacts()
    if wall != "tangent":
        raise InputError(f"wall must be 'tangent' or 'ring', got {wall!r}.")
    scene = PymunkScene(packing, open_space=True)
    c = scene.contacts()
    pos = packing.positions
    rr = np.hypot(pos[:, 0], pos[:, 1])
    holder = pymunk.Body(body_type=pymunk.Body.STATIC)
    widx, wu, wn, wp = [], [], [], []
    # Candidates: disks within 2 r of the wall (a farther disk cannot reach its tangent line). Each is
    # tested against its own tangent segment with pymunk's pairwise collision routine (the one the
    # space uses), so no disk meets another disk's segment.
    for k in np.flatnonzero(rr + 2 * packing.radii > R):
        cx, sx = (pos[k] / rr[k]) if rr[k] > 0 else (1.0, 0.0)
        half = 2.0 * float(packing.radii[k])
        seg = pymunk.Segment(holder, (float(R * cx - half * sx), float(R * sx + half * cx)),
                             (float(R * cx + half * sx), float(R * sx - half * cx)), 0.0)
        seg.cache_bb()
        hit = collide(scene.shapes[k], seg)
        if hit is not None:
            widx.append(int(k))
            wu.append(-hit.distance)
            wn.append(hit.normal)
            wp.append((0.5 * (hit.point_a[0] + hit.point_b[0]), 0.5 * (hit.point_a[1] + hit.point_b[1])))
    return PymunkContacts(
        pairs=c.pairs, u=c.u, normal=c.normal, point=c.point, impulse=c.impulse,
        wall_index=np.array(widx, np.int64), wall_u=np.array(wu, float),
        wall_normal=np.array(wn, float).reshape(-1, 2), wall_point=np.array(wp, float).reshape(-1, 2),
        wall_impulse=np.zeros(len(widx)),
    )


class Touching(NamedTuple):
    """Contacts with gap below a tolerance: disk ``pairs`` (M, 2) i < j and their ``gap`` (M,), disk
    indices ``wall_index`` (K,) at the polygon wall and their ``wall_gap`` (K,). Gaps are signed
    (negative: overlap), in d_S."""

    pairs: np.ndarray
    gap: np.ndarray
    wall_index: np.ndarray
    wall_gap: np.ndarray


def touching(scene: PymunkScene, gap_tol: float, positions: np.ndarray | None = None) -> Touching:
    """The :class:`Touching` contacts of ``scene`` (at ``positions``, default the current ones): gap
    below ``gap_tol`` (d_S), disk-disk :math:`|x_j - x_i| - r_i - r_j` and disk-ring
    :meth:`PymunkScene.wall_gaps`."""
    from ...neighbors import verlet_pairs

    pos = scene.positions if positions is None else positions
    r = scene.radii
    pairs = verlet_pairs(pos, r, CircularWall(radius=1e9), max(float(gap_tol), 0.0))
    d = pos[pairs[:, 1]] - pos[pairs[:, 0]]
    gap = np.hypot(d[:, 0], d[:, 1]) - r[pairs[:, 0]] - r[pairs[:, 1]]
    keep = gap < gap_tol
    wg = scene.wall_gaps(pos)
    w = np.flatnonzero(wg < gap_tol)
    return Touching(pairs[keep], gap[keep], w, wg[w])


# --- two-disk collisions ----------------------------------------------------------------------------

class DiskPairState(NamedTuple):
    """Velocities (2, 2) and spins (2,) of two disks."""

    velocities: np.ndarray
    spins: np.ndarray


def two_disk_collision(radii, velocities, spins=(0.0, 0.0), *, normal=(1.0, 0.0), restitution: float = 1.0,
                       mu: float = 0.0, dt: float = 1e-3, approach: float = 0.0,
                       iterations: int = 10) -> DiskPairState:
    """Collide two free disks in pymunk; return their :class:`DiskPairState` (velocities (2, 2) and
    spins (2,)) afterwards.

    Disk 0 sits at the origin, disk 1 at distance r_0 + r_1 along ``normal`` at the moment of impact.
    ``approach`` = 0: the disks are placed so that after pymunk's first position update (which comes
    before collision detection) they overlap by |g_n| dt *exactly along* ``normal``; the impact is then
    resolved with the intended normal. ``approach`` > 0: they start that many time units before
    touching and fly in; pymunk then detects the contact only after they overlap, with a normal rotated
    by ~ |g_t| dt / (r_0 + r_1), so the outcome converges to the rigid result as O(dt).
    Units: lengths in d_S, masses pi r^2, any time unit.
    """
    from ...law import LinearContact

    r = np.asarray(radii, float).reshape(2)
    v = np.asarray(velocities, float).reshape(2, 2)
    w = np.asarray(spins, float).reshape(2)
    n = np.asarray(normal, float)
    n = n / np.hypot(n[0], n[1])
    D = r[0] + r[1]
    g = v[1] - v[0]
    if np.dot(g, n) >= 0:
        raise InputError("the disks must approach: (v_1 - v_0) . n < 0.")
    if approach > 0:
        # straight flight back from the touching configuration
        x1 = D * n - g * approach
        x0 = np.zeros(2)
    else:
        # positions after the first position update must be (0, D n - |g_n| dt n)
        x0 = -v[0] * dt
        x1 = (D + np.dot(g, n) * dt) * n - v[1] * dt
    p = Packing(np.array([x0, x1]), r, boundary=CircularWall(radius=1e6), law=LinearContact(mu=mu),
                velocities=v, spins=w if mu > 0 else None)
    scene = PymunkScene(p, restitution=restitution, mu=mu, open_space=True, iterations=iterations,
                        collision_slop=0.0)
    if mu == 0:
        scene.set_velocities(spins=w)  # a frictionless Packing carries no spins; pymunk's disks still turn
    steps = int(math.ceil(approach / dt)) + 20
    scene.step(dt, steps)
    _, vel, spin = scene.state()
    return DiskPairState(vel, spin)
