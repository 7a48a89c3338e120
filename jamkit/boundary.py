"""The boundaries' old address, kept so that ``from jamkit.boundary import ...`` works: every name is
re-exported from the :mod:`jamkit.boundaries` package (one file per boundary)."""

from __future__ import annotations

from .boundaries import (  # noqa: F401  (re-exported)
    BOUNDARIES,
    KERNEL_CIRCLE,
    KERNEL_PERIODIC,
    KERNEL_SEGMENTS,
    WALL_ROUNDOFF,
    Boundary,
    Cell,
    CircularWall,
    DiskImages,
    KernelBoundary,
    LammpsBox,
    PeriodicBox,
    SegmentBox,
    WallContacts,
    WallLaw,
    boundary_class,
    boundary_from_record,
    circle_wall_contacts,
    segment_wall_contacts,
)
