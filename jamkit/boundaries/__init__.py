"""Boundaries behind one interface (:class:`Boundary`), one file each: the paper's circular container
(``circle``), the periodic box (``periodic``) and a convex container of straight walls (``segments``).

Code outside this package (and the kernels, which take plain arrays) never asks which boundary it has;
it asks the boundary. A new boundary is one more file here, one more entry in :data:`BOUNDARIES` and one
more branch in each kernel's wall contacts. Lengths are in units of the small-disk diameter d_S.
"""

from __future__ import annotations

from ..errors import InputError
from .base import (
    KERNEL_CIRCLE,
    KERNEL_PERIODIC,
    KERNEL_SEGMENTS,
    WALL_ROUNDOFF,
    Boundary,
    Cell,
    DiskImages,
    KernelBoundary,
    LammpsBox,
    WallContacts,
    WallLaw,
)
from .circle import CircularWall, circle_wall_contacts
from .periodic import PeriodicBox
from .segments import SegmentBox, segment_wall_contacts

__all__ = ["Boundary", "CircularWall", "PeriodicBox", "SegmentBox", "BOUNDARIES", "boundary_class",
           "boundary_from_record", "WallContacts", "WallLaw", "KernelBoundary", "Cell", "DiskImages", "LammpsBox",
           "circle_wall_contacts", "segment_wall_contacts", "WALL_ROUNDOFF", "KERNEL_CIRCLE", "KERNEL_PERIODIC",
           "KERNEL_SEGMENTS"]

#: The boundaries by name (``kind``), for scene builders, file readers and the CLI's ``choices=``.
BOUNDARIES: dict[str, type[Boundary]] = {"circle": CircularWall, "periodic": PeriodicBox, "box": SegmentBox}


def boundary_class(kind: str) -> type[Boundary]:
    """The boundary class called ``kind`` (a key of :data:`BOUNDARIES`); InputError naming the choices.

    >>> boundary_class("box").__name__
    'SegmentBox'
    """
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
