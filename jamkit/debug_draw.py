"""``space.debug_draw(options)``: a Space drawn through pymunk-style drawing options.

The options object is anything with pymunk's drawing methods, ``draw_circle(pos, angle, radius,
outline_color, fill_color)``, ``draw_segment(a, b, color)``, ``draw_fat_segment(a, b, radius,
outline_color, fill_color)`` and ``draw_dot(size, pos, color)``: jamkit's own
:class:`jamkit.matplotlib_util.DrawOptions` and :class:`jamkit.pygame_util.DrawOptions`, or pymunk's
(``pymunk.pygame_util.DrawOptions``, ``pymunk.matplotlib_util.DrawOptions``). Its ``flags`` choose what
is drawn (``DRAW_SHAPES`` = 1, ``DRAW_COLLISION_POINTS`` = 4, as in pymunk) and its
``color_for_shape(shape)``, when it has one, the fill colours. Coordinates are the scene's own.
"""

from __future__ import annotations

import math

import numpy as np

from .bodies import Body, Circle, SpaceDebugColor, Vec2

__all__ = ["DebugDrawOptions", "draw_space", "DRAW_SHAPES", "DRAW_CONSTRAINTS", "DRAW_COLLISION_POINTS"]

DRAW_SHAPES, DRAW_CONSTRAINTS, DRAW_COLLISION_POINTS = 1, 2, 4

#: Segments drawn for a circular container's outline (a polygon close enough to a circle on screen).
WALL_SEGMENTS = 96


class DebugDrawOptions:
    """What jamkit's drawing options share (pymunk's ``SpaceDebugDrawOptions``): ``flags`` and the
    colours. Subclasses draw; :meth:`color_for_shape` picks a shape's fill: its ``color`` when set, else
    by body type (static grey, kinematic green, dynamic blue), as pymunk does."""

    DRAW_SHAPES = DRAW_SHAPES
    DRAW_CONSTRAINTS = DRAW_CONSTRAINTS
    DRAW_COLLISION_POINTS = DRAW_COLLISION_POINTS

    def __init__(self) -> None:
        self.flags = DRAW_SHAPES | DRAW_COLLISION_POINTS
        self.shape_outline_color = SpaceDebugColor(44, 62, 80, 255)
        self.shape_static_color = SpaceDebugColor(149, 165, 166, 255)
        self.shape_kinematic_color = SpaceDebugColor(39, 174, 96, 255)
        self.shape_dynamic_color = SpaceDebugColor(52, 152, 219, 255)
        self.collision_point_color = SpaceDebugColor(231, 76, 60, 255)

    def color_for_shape(self, shape) -> SpaceDebugColor:
        """The fill colour of ``shape``: its own ``color``, else by its body's type."""
        color = getattr(shape, "color", None)
        if color is not None:
            return SpaceDebugColor(*color)
        body = getattr(shape, "body", None)
        if body is None or body.body_type == Body.STATIC:
            return self.shape_static_color
        if body.body_type == Body.KINEMATIC:
            return self.shape_kinematic_color
        return self.shape_dynamic_color

    def draw_circle(self, pos, angle, radius, outline_color, fill_color):  # pragma: no cover - abstract
        """Draw a circle at ``pos`` (radius in scene units) with a line at ``angle`` (rad)."""
        raise NotImplementedError

    def draw_segment(self, a, b, color):  # pragma: no cover - abstract
        """Draw a thin line from a to b."""
        raise NotImplementedError

    def draw_fat_segment(self, a, b, radius, outline_color, fill_color):  # pragma: no cover - abstract
        """Draw a segment with rounded ends of ``radius`` from a to b."""
        raise NotImplementedError

    def draw_dot(self, size, pos, color):  # pragma: no cover - abstract
        """Draw a dot of ``size`` (points) at ``pos``."""
        raise NotImplementedError


def _color(options, name: str, default: SpaceDebugColor):
    return getattr(options, name, default)


def draw_space(space, options) -> None:
    """Draw ``space`` through ``options`` (module notes): disks, scenery, the container, and the open
    contacts' points."""
    flags = int(getattr(options, "flags", DRAW_SHAPES | DRAW_COLLISION_POINTS))
    outline = _color(options, "shape_outline_color", SpaceDebugColor(44, 62, 80, 255))
    fill_of = getattr(options, "color_for_shape", None) or DebugDrawOptions().color_for_shape
    if flags & DRAW_SHAPES:
        shapes = space.shapes  # the disks' circles in disk order, then the scenery
        if space.n:
            p, angles = space.packing, space.angles
            for k in range(space.n):
                options.draw_circle(Vec2(*map(float, p.positions[k])), float(angles[k]), float(p.radii[k]),
                                    outline, fill_of(shapes[k]))
        for shape in shapes[space.n:]:
            body = shape.body
            pos, angle = body.position, body.angle
            if isinstance(shape, Circle):
                options.draw_circle(pos + shape.offset.rotated(angle), angle, shape.radius, outline, fill_of(shape))
            else:
                options.draw_fat_segment(pos + shape.a.rotated(angle), pos + shape.b.rotated(angle), shape.radius,
                                         outline, fill_of(shape))
        _draw_container(space, options, outline)
    if flags & DRAW_COLLISION_POINTS and space.n:
        color = _color(options, "collision_point_color", SpaceDebugColor(231, 76, 60, 255))
        for a, b in space.contact_points():
            options.draw_segment(Vec2(*map(float, a)), Vec2(*map(float, b)), color)


def _draw_container(space, options, color) -> None:
    """The container's outline as segments (pymunk's scenes build theirs from segments too)."""
    boundary = space.boundary
    radius = getattr(boundary, "radius", None)
    if radius is not None:
        t = np.linspace(0.0, 2.0 * math.pi, WALL_SEGMENTS + 1)
        pts = [Vec2(radius * math.cos(a), radius * math.sin(a)) for a in t]
        for a, b in zip(pts[:-1], pts[1:]):
            options.draw_segment(a, b, color)
    side = getattr(boundary, "side", None)
    if side is not None:
        corners = [Vec2(0.0, 0.0), Vec2(side, 0.0), Vec2(side, side), Vec2(0.0, side), Vec2(0.0, 0.0)]
        for a, b in zip(corners[:-1], corners[1:]):
            options.draw_segment(a, b, color)
