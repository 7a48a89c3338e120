"""The same scene in pymunk (Chipmunk2D), an impulse-based rigid-body engine, for cross-checks.

pymunk has no contact stiffness: contacts are velocity constraints solved by sequential impulses, and
overlaps are pushed out by a separate "bias" pseudo-velocity. So overlaps, forces and absolute pressures
are not comparable with jamkit's soft disks. What pymunk checks independently is *geometry* (which pairs
touch, where, along which normal, how deep), *collision outcomes* (restitution, Coulomb stick/slip) and
*hard-disk jamming* (the soft solver's zero-pressure limit). See ``docs/pymunk.md``.

One module per idea:

* :mod:`~jamkit.backends.pymunk.ring`: the segment ring standing for a circular container (pure
  geometry: :func:`ring_error`, :func:`segments_for`, :func:`ring_area`);
* :mod:`~jamkit.backends.pymunk.scene`: :class:`PymunkScene`, a :class:`jamkit.Packing` rebuilt as a
  ``pymunk.Space``, with bulk reads of positions, velocities and contacts, events and the moving wall;
* :mod:`~jamkit.backends.pymunk.analytics`: :func:`contact_geometry`, :func:`touching`,
  :func:`two_disk_collision`;
* :mod:`~jamkit.backends.pymunk.protocols`: :func:`compress_to_jamming` (hard disks, to jamming);
* :mod:`~jamkit.backends.pymunk._chipmunk`: the one shim over pymunk's private API.

Importing this package without pymunk raises :class:`jamkit.errors.InputError` naming the extra
(``pip install jamkit[pymunk]``); the core never imports it.
"""

from __future__ import annotations

from . import _chipmunk  # noqa: F401  (first: fails with the install hint when pymunk is missing)
from .analytics import (
    GEOMETRY_RING_TOLERANCE,
    DiskPairState,
    Touching,
    contact_geometry,
    touching,
    two_disk_collision,
)
from .protocols import HardJamming, compress_to_jamming
from .ring import RING_TOLERANCE, WALL_THICKNESS, ring_area, ring_error, segments_for
from .scene import WALL, PymunkContacts, PymunkEvents, PymunkScene

__all__ = [
    "PymunkScene", "PymunkContacts", "PymunkEvents", "ring_error", "segments_for", "contact_geometry",
    "two_disk_collision", "RING_TOLERANCE", "WALL", "HardJamming", "compress_to_jamming", "WALL_THICKNESS",
    "ring_area", "touching", "GEOMETRY_RING_TOLERANCE", "Touching", "DiskPairState",
]
