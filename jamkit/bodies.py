"""pymunk-style objects for :class:`jamkit.Space`: :class:`Body`, :class:`Circle`, :class:`Segment`,
:class:`Arbiter` (from :mod:`jamkit.arbiter`) and :class:`Vec2d`.

They are handles, not state: once a dynamic body and its circle are added to a Space, the disk is one
row of the Space's arrays (:class:`jamkit.rows.DiskRows`, from which its
:class:`~jamkit.packing.Packing` is built) and ``body.position`` reads and writes that row. Before they
are added, a Body keeps its own values. A dynamic Body carries exactly one Circle, centred
on it (a jamkit disk). Static and kinematic bodies (``Body(body_type=Body.STATIC)``,
``space.static_body``) carry any number of circles and segments: the scenery disks collide with.

Units: whatever the scene's numbers are in (pymunk's pixels, masses and seconds work as they are). The
paper's packings use lengths in small-disk diameters d_S, masses at areal density 1 (m = pi r^2 by
default) and forces in K_n d_S.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, ClassVar

import numpy as np

from .arbiter import Arbiter, ContactPoint
from .errors import InputError
from .vec2d import SpaceDebugColor, Vec2, Vec2d

if TYPE_CHECKING:  # pragma: no cover
    from .rows import DiskRows

__all__ = ["Vec2", "Vec2d", "Body", "Shape", "Circle", "Segment", "Poly", "Wall", "Arbiter", "ContactPoint",
           "SpaceDebugColor", "moment_for_circle", "moment_for_segment"]


def moment_for_circle(mass: float, inner_radius: float, outer_radius: float, offset=(0, 0)) -> float:
    r"""Moment of inertia of a ring about its body's centre (pymunk's ``moment_for_circle``):
    :math:`I = m (r_i^2 + r_o^2) / 2 + m |\mathrm{offset}|^2` (parallel axes).

    A full disk (inner radius 0) has :math:`I = m r^2 / 2`, the moment jamkit's packings use.

    >>> moment_for_circle(2.0, 0.0, 0.5), moment_for_circle(10, 0, 25, (0, 0))
    (0.25, 3125.0)
    """
    m = _scalar("mass", mass)
    dx, dy = map(float, _vec("offset", offset))
    return 0.5 * m * (_scalar("inner_radius", inner_radius) ** 2 + _scalar("outer_radius", outer_radius) ** 2) \
        + m * (dx * dx + dy * dy)


def moment_for_segment(mass: float, a, b, radius: float) -> float:
    """Moment of a thin rod from a to b about the body's centre (pymunk's ``moment_for_segment``, the
    rounded ends neglected): :math:`I = m (|b - a|^2 / 12 + |(a + b)/2|^2)`.

    >>> moment_for_segment(3.0, (-1, 0), (1, 0), 0.0)
    1.0
    """
    m = _scalar("mass", mass)
    a, b = _vec("a", a), _vec("b", b)
    mid = 0.5 * (a + b)
    return m * (float((b - a) @ (b - a)) / 12.0 + float(mid @ mid))


def _vec(name: str, value) -> np.ndarray:
    try:
        v = np.asarray(value, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be a pair of numbers (x, y), got {value!r}.") from None
    if v.shape != (2,) or not np.all(np.isfinite(v)):
        raise InputError(f"{name} must be a pair of finite numbers (x, y), got {value!r}.")
    return v


def _scalar(name: str, value, positive: bool = False, non_negative: bool = False) -> float:
    """A real number (int or float; text, booleans and complex numbers refused), finite, with its sign."""
    if isinstance(value, (bool, str, bytes)) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise InputError(f"{name} must be a number, got {value!r}.")
    v = float(value)
    if not math.isfinite(v) or (positive and v <= 0) or (non_negative and v < 0):
        want = "positive" if positive else "non-negative" if non_negative else "finite"
        raise InputError(f"{name} must be a {want} number, got {value!r}.")
    return v


class Body:
    r"""A rigid body (pymunk: ``pymunk.Body(mass=0, moment=0, body_type=Body.DYNAMIC)``).

    **Dynamic** bodies (the default) are jamkit disks: one centred :class:`Circle` each. ``mass`` and
    ``moment`` of 0 (pymunk's "compute it from the shapes") take the values of the circle at areal
    density 1: :math:`m = \pi r^2`, :math:`I = m r^2 / 2`; before it has a circle such a body reads
    mass 0, as in pymunk. Given values are used by :meth:`Space.step` (inertia and the weight m g);
    relaxations and compressions are quasi-static and do not depend on masses.

    **Static** (``Body.STATIC``, or the Space's ``space.static_body``) and **kinematic**
    (``Body.KINEMATIC``: moved by its ``velocity`` and ``angular_velocity``, never by forces) bodies
    carry the scenery: any number of :class:`Circle` and :class:`Segment` shapes, offsets allowed.

    ``position``, ``velocity`` (length per time unit), ``angle`` (rad) and ``angular_velocity`` (rad per
    time unit) are read and written between steps. ``apply_impulse_at_*_point`` changes the velocities
    at once; ``apply_force_at_*_point`` adds to ``force`` and ``torque``, which act through the next
    :meth:`Space.step` and are then reset to zero, as in pymunk. In a Space with the paper's
    frictionless law no torque acts, so disks carry no spin: ``angular_velocity`` reads 0 and writing
    another value raises InputError. Any other attribute raises AttributeError (no silent typos).

    >>> b = Body(); b.position = (1.0, 2.0); b.position
    Vec2(x=1.0, y=2.0)
    >>> b.positon = (0, 0)
    Traceback (most recent call last):
    ...
    AttributeError: 'Body' object has no attribute 'positon'
    """

    DYNAMIC: ClassVar[int] = 0
    KINEMATIC: ClassVar[int] = 1
    STATIC: ClassVar[int] = 2

    __slots__ = ("_mass", "_moment", "_body_type", "_position", "_velocity", "_angle", "_angular_velocity",
                 "_space", "_rows", "_shape", "_scenery", "_force", "_torque", "__weakref__")

    def __init__(self, mass: float = 0, moment: float = 0, body_type: int = 0) -> None:
        if body_type not in (Body.DYNAMIC, Body.KINEMATIC, Body.STATIC) or isinstance(body_type, bool):
            raise InputError(f"body_type must be Body.DYNAMIC, Body.KINEMATIC or Body.STATIC, got {body_type!r}.")
        self._body_type = int(body_type)
        self._mass = self._moment = None
        self._set_inertia("mass", mass)
        self._set_inertia("moment", moment)
        self._position = np.zeros(2)
        self._velocity = np.zeros(2)
        self._angle = 0.0
        self._angular_velocity = 0.0
        # The jamkit.Space holding this body (not imported: the Space sits above its bodies).
        self._space = None
        self._rows: DiskRows | None = None  # where a dynamic body's state lives while it is in a Space
        self._shape: Circle | None = None
        self._scenery: list = []
        self._force = np.zeros(2)
        self._torque = 0.0

    def _set_inertia(self, name: str, value) -> None:
        v = None if value is None else _scalar(name, value, non_negative=True)
        if v is not None and v > 0 and self._body_type != Body.DYNAMIC:
            raise InputError(f"a static or kinematic body has no {name} (it is not moved by forces); "
                             f"create it as Body(body_type=Body.{'STATIC' if self._body_type == 2 else 'KINEMATIC'}).")
        setattr(self, f"_{name}", None if not v else v)

    # --- type and inertia ----------------------------------------------------------------------
    @property
    def body_type(self) -> int:
        """Body.DYNAMIC (0), Body.KINEMATIC (1) or Body.STATIC (2), as in pymunk."""
        return self._body_type

    @property
    def is_sleeping(self) -> bool:
        """Always False: jamkit bodies do not sleep (pymunk's drawing options ask)."""
        return False

    @property
    def mass(self) -> float:
        r"""Mass: the given one, else :math:`\pi r^2` of the circle, else 0 (no circle yet); inf for
        static and kinematic bodies."""
        if self._body_type != Body.DYNAMIC:
            return math.inf
        if self._mass is not None:
            return self._mass
        return math.pi * self._shape.radius ** 2 if self._shape is not None else 0.0

    @mass.setter
    def mass(self, value) -> None:
        self._set_inertia("mass", value)

    @property
    def moment(self) -> float:
        """Moment of inertia: the given one, else :math:`m r^2 / 2` of the circle (0 without one)."""
        if self._body_type != Body.DYNAMIC:
            return math.inf
        if self._moment is not None:
            return self._moment
        return 0.5 * self.mass * self._shape.radius ** 2 if self._shape is not None else 0.0

    @moment.setter
    def moment(self, value) -> None:
        self._set_inertia("moment", value)

    @property
    def shapes(self) -> set:
        """The shapes attached to this body (a set, as in pymunk)."""
        return set(self._scenery) if self._shape is None else {self._shape}

    @property
    def space(self):
        """The Space this body was added to, or None."""
        return self._space

    # --- kinematics ----------------------------------------------------------------------------
    # In a Space a dynamic body's state is its row there (jamkit.rows.DiskRows.read / write); before it
    # is added, and for static and kinematic bodies, the body keeps its own.
    @property
    def position(self) -> Vec2:
        """Centre of the body (length unit of the scene; d_S with the paper's law)."""
        return Vec2(*map(float, self._position if self._rows is None else self._rows.read(self, "position")))

    @position.setter
    def position(self, value) -> None:
        v = _vec("position", value)
        if self._rows is None:
            self._position = v
        else:
            self._rows.write(self, "position", v)

    @property
    def velocity(self) -> Vec2:
        """Velocity of the centre (length per time unit)."""
        return Vec2(*map(float, self._velocity if self._rows is None else self._rows.read(self, "velocity")))

    @velocity.setter
    def velocity(self, value) -> None:
        v = _vec("velocity", value)
        if self._rows is None:
            self._velocity = v
        else:
            self._rows.write(self, "velocity", v)

    @property
    def angle(self) -> float:
        """Rotation of the body (rad, counter-clockwise)."""
        return self._angle if self._rows is None else self._rows.read(self, "angle")

    @angle.setter
    def angle(self, value) -> None:
        a = _scalar("angle", value)
        if self._rows is None:
            self._angle = a
        else:
            self._rows.write(self, "angle", a)

    @property
    def angular_velocity(self) -> float:
        """Spin w (rad per time unit, counter-clockwise)."""
        return self._angular_velocity if self._rows is None else self._rows.read(self, "angular_velocity")

    @angular_velocity.setter
    def angular_velocity(self, value) -> None:
        w = _scalar("angular_velocity", value)
        if self._rows is None:
            self._angular_velocity = w
        else:
            self._rows.write(self, "angular_velocity", w)

    @property
    def rotation_vector(self) -> Vec2:
        """(cos angle, sin angle)."""
        return Vec2(math.cos(self.angle), math.sin(self.angle))

    def local_to_world(self, point) -> Vec2:
        """A point in the body's frame, in world coordinates."""
        return self.position + Vec2(*_vec("point", point)).rotated(self.angle)

    def world_to_local(self, point) -> Vec2:
        """A world point in the body's frame."""
        return (Vec2(*_vec("point", point)) - self.position).rotated(-self.angle)

    @property
    def kinetic_energy(self) -> float:
        """m |v|^2 / 2 + I w^2 / 2 (0 for static and kinematic bodies)."""
        if self._body_type != Body.DYNAMIC:
            return 0.0
        v = self.velocity
        return 0.5 * self.mass * (v.x * v.x + v.y * v.y) + 0.5 * self.moment * self.angular_velocity ** 2

    # --- forces and impulses -------------------------------------------------------------------
    @property
    def force(self) -> Vec2:
        """The force applied for the next step (reset to zero after it), world frame."""
        return Vec2(*map(float, self._force))

    @force.setter
    def force(self, value) -> None:
        self._force = _vec("force", value)

    @property
    def torque(self) -> float:
        """The torque applied for the next step (force times length; reset to zero after it)."""
        return self._torque

    @torque.setter
    def torque(self, value) -> None:
        self._torque = _scalar("torque", value)

    def _dynamic(self, what: str) -> None:
        if self._body_type != Body.DYNAMIC:
            raise InputError(f"{what} acts on dynamic bodies only; a static or kinematic body is moved by "
                             "setting its position or velocity.")

    def apply_force_at_world_point(self, force, point) -> None:
        """Add ``force`` at the world ``point`` to :attr:`force` and its moment to :attr:`torque`."""
        self._dynamic("apply_force_at_world_point")
        f, p = _vec("force", force), _vec("point", point)
        arm = p - np.asarray(self.position)
        self._force = self._force + f
        self._torque += float(arm[0] * f[1] - arm[1] * f[0])

    def apply_force_at_local_point(self, force, point=(0, 0)) -> None:
        """Add ``force`` (in the body's frame) at the body-frame ``point``."""
        f = Vec2(*_vec("force", force)).rotated(self.angle)
        self.apply_force_at_world_point(f, self.local_to_world(point))

    def apply_impulse_at_world_point(self, impulse, point) -> None:
        r"""Change the velocities at once: :math:`\Delta v = J / m`, :math:`\Delta\omega = (p - x) \times J / I`."""
        self._dynamic("apply_impulse_at_world_point")
        j, p = _vec("impulse", impulse), _vec("point", point)
        arm = p - np.asarray(self.position)
        m = self.mass
        if not m > 0:
            raise InputError("this body has no mass yet: add its circle (or give it a mass) before pushing it.")
        self.velocity = np.asarray(self.velocity) + j / m
        turn = float(arm[0] * j[1] - arm[1] * j[0])
        if turn != 0.0:
            self.angular_velocity = self.angular_velocity + turn / self.moment

    def apply_impulse_at_local_point(self, impulse, point=(0, 0)) -> None:
        """:meth:`apply_impulse_at_world_point` with the impulse and the point in the body's frame."""
        j = Vec2(*_vec("impulse", impulse)).rotated(self.angle)
        self.apply_impulse_at_world_point(j, self.local_to_world(point))

    def __repr__(self) -> str:
        kind = {0: "", 1: "KINEMATIC, ", 2: "STATIC, "}[self._body_type]
        return f"Body({kind}position={tuple(self.position)}, mass={self.mass:.4g})"


def _material(name: str, value) -> float:
    v = _scalar(name, value, non_negative=True)
    if name == "elasticity" and v > 1.0:
        raise InputError(f"elasticity must be in [0, 1] (1: no energy lost in a collision); got {value!r}. "
                         "pymunk's values above 1 add energy, which a soft contact can not do.")
    return v


class Shape:
    """What pymunk's shapes share: ``body``, ``collision_type`` (int, default 0), ``elasticity`` and
    ``friction`` (default 0, as in pymunk; a contact takes the products e_a e_b and mu_a mu_b),
    ``sensor`` (True: contacts are reported, no force acts) and an optional ``color`` (RGBA 0-255) for
    the drawing options. Materials act in a Space with the default soft contacts (see
    :class:`jamkit.soft.SoftContact`); a Space with the paper's law refuses shapes that set them."""

    __slots__ = ("_body", "collision_type", "_elasticity", "_friction", "sensor", "color", "_space",
                 "__weakref__")

    def __init__(self, body) -> None:
        if not isinstance(body, Body):
            raise InputError(f"{type(self).__name__}(body, ...) needs a jamkit.Body, got {type(body).__name__}.")
        self._body = body
        self.collision_type = 0
        self._elasticity = None
        self._friction = None
        self.sensor = False
        self._space = None

    @property
    def body(self) -> Body:
        """The body this shape is attached to."""
        return self._body

    @property
    def space(self):
        """The Space this shape is in (a disk's: its body's), or None."""
        return self._space if self._body._body_type != Body.DYNAMIC else self._body._space

    @property
    def elasticity(self) -> float:
        """Elasticity e in [0, 1] (default 0); a contact's is the product e_a e_b."""
        return 0.0 if self._elasticity is None else self._elasticity

    @elasticity.setter
    def elasticity(self, value) -> None:
        self._elasticity = _material("elasticity", value)

    @property
    def friction(self) -> float:
        """Friction coefficient mu >= 0 (default 0); a contact's is the product mu_a mu_b."""
        return 0.0 if self._friction is None else self._friction

    @friction.setter
    def friction(self, value) -> None:
        self._friction = _material("friction", value)

    @property
    def has_material(self) -> bool:
        """Whether elasticity or friction was set (a Space with the paper's law refuses that)."""
        return self._elasticity is not None or self._friction is not None

    def __setattr__(self, name, value) -> None:
        if name in _SHAPE_HINTS:
            raise AttributeError(f"'{type(self).__name__}' object has no attribute {name!r}: {_SHAPE_HINTS[name]}")
        object.__setattr__(self, name, value)


class Circle(Shape):
    """A circle shape on a body (pymunk: ``pymunk.Circle(body, radius, offset=(0, 0))``), radius in the
    scene's length unit.

    On a dynamic body it is the body's one disk, centred: a non-zero ``offset`` or a second circle on
    the same body raises InputError. On a static or kinematic body it is scenery (a peg, a bumper),
    offsets allowed. ``collision_type`` selects the handlers of :meth:`Space.on_collision`, as in pymunk.

    >>> b = Body(); c = Circle(b, 0.5); (c.radius, c.body is b, round(b.mass, 4))
    (0.5, True, 0.7854)
    """

    __slots__ = ("_radius", "_offset")

    def __init__(self, body: Body | None, radius: float, offset=(0, 0)) -> None:
        super().__init__(body)
        off = _vec("offset", offset)
        self._radius = _scalar("radius", radius, positive=True)
        self._offset = off
        if body._body_type == Body.DYNAMIC:
            if np.any(off != 0):
                raise InputError("jamkit disks are centred on their body: a dynamic body's Circle offset must be "
                                 "(0, 0) (offsets are for static and kinematic scenery).")
            if body._shape is not None:
                raise InputError("this body already has a circle; jamkit bodies carry exactly one disk.")
            body._shape = self
        else:
            body._scenery.append(self)

    @property
    def radius(self) -> float:
        """Radius (the scene's length unit)."""
        return self._radius

    @property
    def offset(self) -> Vec2:
        """Centre in the body's frame ((0, 0) on a dynamic body)."""
        return Vec2(*map(float, self._offset))

    def __repr__(self) -> str:
        return f"Circle(radius={self._radius:g})"


class Segment(Shape):
    """A segment with rounded ends (pymunk: ``pymunk.Segment(body, a, b, radius)``): the points within
    ``radius`` of the line from a to b (body frame), on a static or kinematic body. Disks collide with it
    by the same soft contact as with each other.

    >>> s = Segment(Body(body_type=Body.STATIC), (0, 0), (10, 0), 1.0); (s.a, s.b, s.radius)
    (Vec2(x=0.0, y=0.0), Vec2(x=10.0, y=0.0), 1.0)
    """

    __slots__ = ("_a", "_b", "_radius")

    def __init__(self, body: Body | None, a, b, radius: float) -> None:
        if isinstance(body, Body) and body._body_type == Body.DYNAMIC:
            raise InputError("a Segment goes on a static or kinematic body (space.static_body, or "
                             "Body(body_type=Body.STATIC)); a dynamic jamkit body is one disk.")
        super().__init__(body)
        self._a, self._b = _vec("a", a), _vec("b", b)
        self._radius = _scalar("radius", radius, non_negative=True)
        body._scenery.append(self)

    @property
    def a(self) -> Vec2:
        """First end of the segment's line, in the body's frame."""
        return Vec2(*map(float, self._a))

    @property
    def b(self) -> Vec2:
        """Second end of the segment's line, in the body's frame."""
        return Vec2(*map(float, self._b))

    @property
    def radius(self) -> float:
        """Half thickness: the segment is every point within this distance of a-b (length unit)."""
        return self._radius

    @property
    def normal(self) -> Vec2:
        """The unit normal to the left of a -> b (body frame)."""
        return (Vec2(*self._b) - Vec2(*self._a)).perpendicular().normalized()

    def __repr__(self) -> str:
        return f"Segment(a={tuple(self.a)}, b={tuple(self.b)}, radius={self._radius:g})"


class Poly:
    """pymunk's polygons are not part of jamkit (disks and the segments around them model every scene
    here); building one raises InputError saying so."""

    def __init__(self, *args, **kwargs) -> None:
        raise InputError(_NO_POLY)

    @classmethod
    def create_box(cls, *args, **kwargs):
        """pymunk's box polygon: raises InputError (build a box from four Segments)."""
        raise InputError(_NO_POLY)


_NO_POLY = ("jamkit has no polygons: its bodies are disks, and walls, floors, ramps and boxes are built from "
            "Segment(space.static_body, a, b, radius) pieces (a box: four segments).")

#: pymunk shape attributes that jamkit keeps elsewhere, and where.
_SHAPE_HINTS = {
    "density": "disks have areal density 1; give the body its own mass instead: jamkit.Body(mass=m).",
    "mass": "give the body its mass: jamkit.Body(mass=m).",
    "filter": "jamkit has no collision filters; use collision_type with space.on_collision, or sensor=True.",
    "surface_velocity": "jamkit shapes have no surface velocity; move a kinematic body instead.",
}


class Wall:
    """The Space's container seen as a shape (the partner of a disk-wall contact in an Arbiter).

    ``collision_type`` is settable as for circles; ``elasticity`` and ``friction`` (default 1, so that
    the contact takes the disk's own values) act with the Space's default soft contacts; ``body`` is
    None (a static boundary).
    """

    __slots__ = ("collision_type", "_elasticity", "_friction", "sensor")

    def __init__(self) -> None:
        self.collision_type = 0
        self._elasticity = 1.0
        self._friction = 1.0
        self.sensor = False

    @property
    def body(self) -> None:
        """None: the container is not a body."""
        return None

    @property
    def elasticity(self) -> float:
        """Elasticity of the container (default 1: a disk-wall contact takes the disk's own)."""
        return self._elasticity

    @elasticity.setter
    def elasticity(self, value) -> None:
        self._elasticity = _material("elasticity", value)

    @property
    def friction(self) -> float:
        """Friction of the container (default 1: a disk-wall contact takes the disk's own)."""
        return self._friction

    @friction.setter
    def friction(self, value) -> None:
        self._friction = _material("friction", value)

    def __repr__(self) -> str:
        return "Wall()"
