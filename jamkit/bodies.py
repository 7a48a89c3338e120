"""pymunk-style objects for :class:`jamkit.Space`: :class:`Body`, :class:`Circle` and :class:`Arbiter`.

They are handles, not state: once a body and its circle are added to a Space, the disk lives in the
Space's :class:`~jamkit.packing.Packing` and ``body.position`` reads (and writes) that packing's row.
Before they are added, a Body keeps its own values. One Body carries exactly one Circle, centred on
it (a jamkit disk); the Space's boundary plays the part of pymunk's static segments.

Units: lengths in small-disk diameters d_S, masses at areal density 1 (m = pi r^2 by default), forces
in K_n d_S, times in the unit of the Space's velocities (t0 = sqrt(m_S / K_n) with K_n = 1).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from .errors import InputError

if TYPE_CHECKING:  # pragma: no cover
    from .space import Space

__all__ = ["Vec2", "Body", "Circle", "Wall", "Arbiter", "ContactPoint", "moment_for_circle"]


class Vec2(NamedTuple):
    """A 2D vector as pymunk's ``Vec2d`` reads: ``v.x``, ``v.y``, ``x, y = v`` (units of the quantity)."""

    x: float
    y: float


def moment_for_circle(mass: float, inner_radius: float, outer_radius: float) -> float:
    """Moment of inertia of a ring (pymunk's ``moment_for_circle``): :math:`I = m (r_i^2 + r_o^2) / 2`.

    A full disk (inner radius 0) has :math:`I = m r^2 / 2`, the moment jamkit's packings use.

    >>> moment_for_circle(2.0, 0.0, 0.5)
    0.25
    """
    return 0.5 * float(mass) * (float(inner_radius) ** 2 + float(outer_radius) ** 2)


def _vec(name: str, value) -> np.ndarray:
    try:
        v = np.asarray(value, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be a pair of numbers (x, y), got {value!r}.") from None
    if v.shape != (2,) or not np.all(np.isfinite(v)):
        raise InputError(f"{name} must be a pair of finite numbers (x, y), got {value!r}.")
    return v


def _scalar(name: str, value, positive: bool = False) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be a number, got {value!r}.") from None
    if not math.isfinite(v) or (positive and v <= 0):
        raise InputError(f"{name} must be a {'positive' if positive else 'finite'} number, got {value!r}.")
    return v


class Body:
    """A rigid disk's body (pymunk: ``pymunk.Body(mass, moment)``), dynamic.

    ``mass`` and ``moment`` of None (or 0, pymunk's "compute it from the shapes") take the values of
    its circle at areal density 1: :math:`m = \\pi r^2`, :math:`I = m r^2 / 2`. Given values are used
    by :meth:`Space.step` (inertia and the weight m g); relaxations and compressions are quasi-static
    and do not depend on masses.

    ``position``, ``velocity`` (d_S per time unit), ``angle`` (rad) and ``angular_velocity`` (rad per
    time unit) are read and written between steps. In a frictionless Space no torque acts, so disks
    carry no spin: ``angular_velocity`` reads 0 and writing another value raises InputError. Any other
    attribute raises AttributeError (no silent typos).

    >>> b = Body(); b.position = (1.0, 2.0); b.position
    Vec2(x=1.0, y=2.0)
    >>> b.positon = (0, 0)
    Traceback (most recent call last):
    ...
    AttributeError: 'Body' object has no attribute 'positon'
    """

    __slots__ = ("_mass", "_moment", "_position", "_velocity", "_angle", "_angular_velocity", "_space",
                 "_shape", "__weakref__")

    def __init__(self, mass: float | None = None, moment: float | None = None) -> None:
        self._mass = None if mass in (None, 0) else _scalar("mass", mass, positive=True)
        self._moment = None if moment in (None, 0) else _scalar("moment", moment, positive=True)
        self._position = np.zeros(2)
        self._velocity = np.zeros(2)
        self._angle = 0.0
        self._angular_velocity = 0.0
        self._space: Space | None = None
        self._shape: Circle | None = None

    # --- inertia -------------------------------------------------------------------------------
    @property
    def mass(self) -> float:
        """Mass: the given one, else :math:`\\pi r^2` of the circle (NaN while it has none)."""
        if self._mass is not None:
            return self._mass
        return math.pi * self._shape.radius ** 2 if self._shape is not None else math.nan

    @property
    def moment(self) -> float:
        """Moment of inertia: the given one, else :math:`m r^2 / 2` of the circle."""
        if self._moment is not None:
            return self._moment
        return 0.5 * self.mass * self._shape.radius ** 2 if self._shape is not None else math.nan

    @property
    def shapes(self) -> set:
        """The circle attached to this body (a set, as in pymunk)."""
        return set() if self._shape is None else {self._shape}

    @property
    def space(self):
        """The Space this body was added to, or None."""
        return self._space

    def _index(self) -> int | None:
        return None if self._space is None else self._space._index_of(self)

    # --- kinematics ----------------------------------------------------------------------------
    @property
    def position(self) -> Vec2:
        k = self._index()
        return Vec2(*map(float, self._position if k is None else self._space._row("positions", k)))

    @position.setter
    def position(self, value) -> None:
        v = _vec("position", value)
        k = self._index()
        if k is None:
            self._position = v
        else:
            self._space._set_row("positions", k, v)

    @property
    def velocity(self) -> Vec2:
        k = self._index()
        return Vec2(*map(float, self._velocity if k is None else self._space._row("velocities", k)))

    @velocity.setter
    def velocity(self, value) -> None:
        v = _vec("velocity", value)
        k = self._index()
        if k is None:
            self._velocity = v
        else:
            self._space._set_row("velocities", k, v)

    @property
    def angle(self) -> float:
        k = self._index()
        return self._angle if k is None else float(self._space._angles[k])

    @angle.setter
    def angle(self, value) -> None:
        a = _scalar("angle", value)
        k = self._index()
        if k is None:
            self._angle = a
        else:
            self._space._angles[k] = a

    @property
    def angular_velocity(self) -> float:
        k = self._index()
        return self._angular_velocity if k is None else float(self._space._row("spins", k))

    @angular_velocity.setter
    def angular_velocity(self, value) -> None:
        w = _scalar("angular_velocity", value)
        k = self._index()
        if k is None:
            self._angular_velocity = w
        else:
            self._space._set_row("spins", k, w)

    def __repr__(self) -> str:
        return f"Body(position={tuple(self.position)}, mass={self.mass:.4g})"


class Circle:
    """A circle shape on a body (pymunk: ``pymunk.Circle(body, radius, offset=(0, 0))``), radius in d_S.

    jamkit disks are centred circles, one per body: a non-zero ``offset`` or a second circle on the
    same body raises InputError. ``collision_type`` (an int, default 0) selects the handlers of
    :meth:`Space.on_collision`, as in pymunk.

    >>> b = Body(); c = Circle(b, 0.5); (c.radius, c.body is b, round(b.mass, 4))
    (0.5, True, 0.7854)
    """

    __slots__ = ("_body", "_radius", "collision_type", "__weakref__")

    def __init__(self, body: Body | None, radius: float, offset=(0, 0)) -> None:
        if not isinstance(body, Body):
            raise InputError(f"Circle(body, radius) needs a jamkit.Body, got {type(body).__name__}.")
        if np.any(_vec("offset", offset) != 0):
            raise InputError("jamkit disks are centred on their body: Circle offset must be (0, 0).")
        if body._shape is not None:
            raise InputError("this body already has a circle; jamkit bodies carry exactly one disk.")
        self._radius = _scalar("radius", radius, positive=True)
        self._body = body
        self.collision_type = 0
        body._shape = self

    @property
    def body(self) -> Body:
        return self._body

    @property
    def radius(self) -> float:
        return self._radius

    @property
    def offset(self) -> Vec2:
        return Vec2(0.0, 0.0)

    def __setattr__(self, name, value) -> None:
        if name in _LAW_ATTRIBUTES:
            raise AttributeError(f"'Circle' object has no attribute {name!r}: {_LAW_ATTRIBUTES[name]}")
        object.__setattr__(self, name, value)

    def __repr__(self) -> str:
        return f"Circle(radius={self._radius:g})"


#: pymunk shape attributes that jamkit keeps elsewhere, and where.
_LAW_ATTRIBUTES = {
    "elasticity": "every contact follows the Space's law; use Space(boundary=..., "
                  "law=jamkit.LinearContact.with_restitution(e, mu=...)).",
    "friction": "every contact follows the Space's law; use Space(boundary=..., law=jamkit.LinearContact(mu=...)).",
    "density": "disks have areal density 1; give the body its own mass instead: jamkit.Body(mass=m).",
    "mass": "give the body its mass: jamkit.Body(mass=m).",
}


class Wall:
    """The Space's boundary seen as a shape (the partner of a disk-wall contact in an Arbiter).

    ``collision_type`` is settable as for circles; ``body`` is None (a static boundary).
    """

    __slots__ = ("collision_type",)

    def __init__(self) -> None:
        self.collision_type = 0

    @property
    def body(self) -> None:
        return None

    def __repr__(self) -> str:
        return "Wall()"


class ContactPoint(NamedTuple):
    """One contact point (pymunk's ``ContactPoint``): the surface points of both shapes (d_S) and
    ``distance`` = -overlap (negative while they overlap)."""

    point_a: Vec2
    point_b: Vec2
    distance: float


class Arbiter(NamedTuple):
    """What an on_collision callback receives first (pymunk's ``Arbiter``), read-only.

    ``shapes`` (a, b) ordered as the handler's collision types; ``normal`` the unit vector from a to b;
    ``points`` the contact points; ``overlap`` u = r_a + r_b - |x_b - x_a| in d_S (for the wall
    u = |x| + r - R; at ``separate`` u <= 0); ``force`` the elastic normal force K_n u (K_n d_S) that
    a exerts on b, as a vector along ``normal`` (zero at ``separate``); ``is_first_contact`` True in
    ``begin``, ``is_removal`` True when the contact ends because a shape was removed.
    """

    shapes: tuple
    normal: Vec2
    points: tuple
    overlap: float
    force: Vec2
    is_first_contact: bool = False
    is_removal: bool = False

    @property
    def bodies(self) -> tuple:
        return tuple(s.body for s in self.shapes)

    @property
    def contact_point_set(self):
        """``(normal, points)`` like pymunk's ContactPointSet."""
        return _PointSet(self.normal, self.points)


class _PointSet(NamedTuple):
    normal: Vec2
    points: tuple
