"""pymunk's small value types: the 2D vector :class:`Vec2` (``Vec2d``) and the drawing colour
:class:`SpaceDebugColor`. Units: those of the quantity a vector holds."""

from __future__ import annotations

import math
from typing import NamedTuple

__all__ = ["Vec2", "Vec2d", "SpaceDebugColor"]


class Vec2(NamedTuple):
    """A 2D vector as pymunk's ``Vec2d`` reads: ``v.x``, ``v.y``, ``x, y = v``, and its arithmetic
    (``+``, ``-``, ``*`` and ``/`` by a number, ``length``, ``rotated``, ``dot`` ...), in the units of the
    quantity.

    >>> Vec2(3.0, 4.0).length, Vec2(1.0, 2.0) + (1.0, 1.0), 2 * Vec2(1.0, 0.0)
    (5.0, Vec2(x=2.0, y=3.0), Vec2(x=2.0, y=0.0))
    """

    x: float
    y: float

    def __add__(self, other):
        ox, oy = other
        return Vec2(self.x + ox, self.y + oy)

    __radd__ = __add__

    def __sub__(self, other):
        ox, oy = other
        return Vec2(self.x - ox, self.y - oy)

    def __rsub__(self, other):
        ox, oy = other
        return Vec2(ox - self.x, oy - self.y)

    def __mul__(self, k):
        if isinstance(k, tuple):
            raise TypeError("multiply a Vec2d by a number; use v.dot(w) for the scalar product")
        return Vec2(self.x * k, self.y * k)

    __rmul__ = __mul__

    def __truediv__(self, k):
        return Vec2(self.x / k, self.y / k)

    def __neg__(self):
        return Vec2(-self.x, -self.y)

    def __pos__(self):
        return self

    def __abs__(self) -> float:
        return self.length

    @property
    def length(self) -> float:
        """|v| = sqrt(x^2 + y^2)."""
        return math.hypot(self.x, self.y)

    @property
    def angle(self) -> float:
        """Angle from the x axis, radians."""
        return math.atan2(self.y, self.x)

    def dot(self, other) -> float:
        """Scalar product v . w = v_x w_x + v_y w_y."""
        ox, oy = other
        return self.x * ox + self.y * oy

    def cross(self, other) -> float:
        """z component of the cross product, v_x w_y - v_y w_x."""
        ox, oy = other
        return self.x * oy - self.y * ox

    def rotated(self, angle: float) -> "Vec2":
        """The vector turned counter-clockwise by ``angle`` (rad)."""
        c, s_ = math.cos(angle), math.sin(angle)
        return Vec2(c * self.x - s_ * self.y, s_ * self.x + c * self.y)

    def normalized(self) -> "Vec2":
        """v / |v| (the zero vector stays zero)."""
        n = self.length
        return Vec2(0.0, 0.0) if n == 0 else Vec2(self.x / n, self.y / n)

    def perpendicular(self) -> "Vec2":
        """The vector turned by +90 degrees: (-y, x)."""
        return Vec2(-self.y, self.x)

    def get_distance(self, other) -> float:
        """|v - w|, the distance between the two points."""
        ox, oy = other
        return math.hypot(self.x - ox, self.y - oy)

    def int_tuple(self) -> tuple:
        """(x, y) rounded to integers (pixel coordinates)."""
        return int(round(self.x)), int(round(self.y))

    @staticmethod
    def zero() -> "Vec2":
        """The zero vector (0, 0)."""
        return Vec2(0.0, 0.0)


#: pymunk's name for the vector type.
Vec2d = Vec2


class SpaceDebugColor(NamedTuple):
    """An RGBA colour, components 0-255, as pymunk's drawing options pass them."""

    r: float
    g: float
    b: float
    a: float = 255.0

    def as_int(self) -> tuple:
        """(r, g, b, a) as integers 0-255."""
        return int(self.r), int(self.g), int(self.b), int(self.a)

    def as_float(self) -> tuple:
        """(r, g, b, a) scaled to 0-1 (matplotlib's colours)."""
        return self.r / 255.0, self.g / 255.0, self.b / 255.0, self.a / 255.0
