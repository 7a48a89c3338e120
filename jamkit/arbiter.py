"""What a collision callback of :class:`jamkit.Space` receives: :class:`Arbiter` and its :class:`ContactPoint`
(pymunk's names). Units: those of the scene (lengths, forces and impulses as the Space's contacts give
them)."""

from __future__ import annotations

from typing import NamedTuple

from .vec2d import Vec2

__all__ = ["Arbiter", "ContactPoint"]


class ContactPoint(NamedTuple):
    """One contact point (pymunk's ``ContactPoint``): the surface points of both shapes and
    ``distance`` = -overlap (negative while they overlap)."""

    point_a: Vec2
    point_b: Vec2
    distance: float


class Arbiter:
    """What an on_collision callback receives first (pymunk's ``Arbiter``).

    ``shapes`` (a, b) ordered as the handler's collision types; ``normal`` the unit vector from a to b;
    ``points`` (and ``contact_point_set``) the contact points; ``overlap`` u = r_a + r_b - |x_b - x_a| (for
    the wall u = |x| + r - R; at ``separate`` u <= 0); ``force`` the elastic normal force that a exerts on
    b, along ``normal`` (zero at ``separate``); ``total_impulse`` the impulse the contact gave b during
    the last step (soft contacts: the time integral of the force over its substeps; zero where the
    Space follows the paper's law); ``elasticity`` and ``friction`` the pair's (products of the shapes');
    ``is_first_contact`` True in ``begin``; ``is_removal`` True when the contact ends because a shape was
    removed. ``process_collision`` (pymunk 7) may be set False in ``begin`` or ``pre_solve`` to switch
    the contact's forces off for that step.
    """

    __slots__ = ("shapes", "normal", "points", "overlap", "force", "is_first_contact", "is_removal",
                 "total_impulse", "elasticity", "friction", "process_collision")

    def __init__(self, shapes, normal, points, overlap, force, is_first_contact=False, is_removal=False,
                 total_impulse=None, elasticity=0.0, friction=0.0) -> None:
        self.shapes = tuple(shapes)
        self.normal = normal
        self.points = tuple(points)
        self.overlap = overlap
        self.force = force
        self.is_first_contact = is_first_contact
        self.is_removal = is_removal
        self.total_impulse = Vec2(0.0, 0.0) if total_impulse is None else total_impulse
        self.elasticity = elasticity
        self.friction = friction
        self.process_collision = True

    @property
    def bodies(self) -> tuple:
        """The bodies of the two shapes (None for the wall), in the order of ``shapes``."""
        return tuple(s.body for s in self.shapes)

    @property
    def contact_point_set(self):
        """``(normal, points)`` like pymunk's ContactPointSet."""
        return _PointSet(self.normal, self.points)

    def __repr__(self) -> str:
        return f"Arbiter(shapes={self.shapes}, overlap={self.overlap:.4g})"


class _PointSet(NamedTuple):
    normal: Vec2
    points: tuple
