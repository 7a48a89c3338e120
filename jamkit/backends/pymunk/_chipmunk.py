"""The one place that touches pymunk's private API (its cffi binding of Chipmunk2D).

Everything else in :mod:`jamkit.backends.pymunk` uses pymunk's public API. One thing the public API
cannot do: :func:`collide`, pymunk's pairwise collision routine for two shapes that may *not* touch. The
public ``Shape.shapes_collide`` builds a ``ContactPointSet`` that asserts a contact exists (``assert
_points.count in (1, 2)``: an ``AssertionError`` for a separated pair, and under ``python -O`` a contact
set built from an empty result), so a geometry check cannot ask it "do these touch?". Testing first
with the public ``point_query`` would put a different routine in front of the one under test.

(A second private call, ``cpSpaceSetCurrentTimeStep`` after ``PymunkScene._probe``, was removed: the
probe leaves every cached impulse exactly 0, so the warm start it guarded against is 0 either way;
``tests/test_pymunk_backend.py`` holds the trajectory with and without a probe bit-identical.)

Checked against pymunk 7.4.0 (Chipmunk 2.4.1 fork), the version installed for the tests; the
``shapes_collide`` assertion was first met in 7.3.
:func:`check_private_api` runs at import and raises :class:`jamkit.errors.JamkitError` naming the
missing symbol, so a pymunk release that drops one fails loudly here instead of misbehaving later.
"""

from __future__ import annotations

from typing import NamedTuple

from ...errors import InputError, JamkitError

try:
    import pymunk
    import pymunk.batch  # noqa: F401  (the bulk reads; imported here so a missing pymunk fails in one place)
    from pymunk._chipmunk_cffi import lib as _lib  # private: the cffi module holding the C functions
except ImportError as _exc:  # pragma: no cover - exercised in a subprocess test
    raise InputError(
        "the pymunk backend needs pymunk >= 7, which is not installed: pip install jamkit[pymunk]"
    ) from _exc

#: pymunk versions the private calls below were checked against.
CHECKED_VERSIONS = ("7.4.0",)

#: The C functions used, and the private attributes that hold the C pointers of pymunk objects.
PRIVATE_FUNCTIONS = ("cpShapesCollide",)
PRIVATE_ATTRIBUTES = {"Shape": "_shape"}


def _missing(what: str) -> JamkitError:
    return JamkitError(
        f"pymunk {pymunk.version} has no {what}, which jamkit.backends.pymunk relies on (checked against "
        f"pymunk {', '.join(CHECKED_VERSIONS)}); install one of those versions, e.g. "
        f"pip install 'pymunk=={CHECKED_VERSIONS[-1]}'.")


def check_private_api(lib=None, shape=None) -> None:
    """Raise :class:`~jamkit.errors.JamkitError` if a private symbol this shim uses is missing.

    ``lib`` and ``shape`` default to pymunk's cffi module and a fresh ``Circle`` (the arguments exist so
    that a test can hand in objects without them)."""
    lib = _lib if lib is None else lib
    for name in PRIVATE_FUNCTIONS:
        if not hasattr(lib, name):
            raise _missing(f"private C function {name} in pymunk._chipmunk_cffi.lib")
    shape = pymunk.Circle(None, 1.0) if shape is None else shape
    if not hasattr(shape, PRIVATE_ATTRIBUTES["Shape"]):
        raise _missing(f"private attribute Shape.{PRIVATE_ATTRIBUTES['Shape']} (the C pointer)")


class Contact(NamedTuple):
    """First contact point of two shapes as Chipmunk reports it: unit ``normal`` from shape a to shape
    b, surface points ``point_a``, ``point_b`` and signed ``distance`` (negative: overlap), in d_S."""

    normal: tuple[float, float]
    point_a: tuple[float, float]
    point_b: tuple[float, float]
    distance: float


def collide(shape_a, shape_b) -> Contact | None:
    """Chipmunk's pairwise collision of two shapes (the routine the space uses), or None if they do not
    touch. The shapes' bounding boxes must be current (``cache_bb``)."""
    # Private: cpShapesCollide on the C pointers; the public Shape.shapes_collide asserts a contact.
    cps = _lib.cpShapesCollide(shape_a._shape, shape_b._shape)
    if cps.count <= 0:
        return None
    pt = cps.points[0]
    return Contact((cps.normal.x, cps.normal.y), (pt.pointA.x, pt.pointA.y), (pt.pointB.x, pt.pointB.y),
                   pt.distance)


check_private_api()
