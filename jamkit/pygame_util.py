"""Draw a :class:`jamkit.Space` on a pygame Surface: ``space.debug_draw(DrawOptions(surface))``.

jamkit's counterpart of ``pymunk.pygame_util`` (pymunk's own module works too): the same
``DrawOptions(surface)``, ``to_pygame``, ``from_pygame``, ``get_mouse_pos`` and ``positive_y_is_up``
(False: y grows downwards, as on screen and in pymunk's default). pygame is imported when the module is;
install it with ``pip install pygame`` (headless: ``SDL_VIDEODRIVER=dummy``).
"""

from __future__ import annotations

import os

os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")  # pygame greets on stdout at import otherwise

try:
    import pygame
except ImportError as exc:  # pragma: no cover - depends on the environment
    from .errors import InputError
    raise InputError("jamkit.pygame_util needs pygame: pip install pygame") from exc

from .bodies import Vec2
from .debug_draw import DebugDrawOptions

__all__ = ["DrawOptions", "to_pygame", "from_pygame", "get_mouse_pos", "positive_y_is_up"]

#: Make y point up (True) or down (False, the default, as on screen).
positive_y_is_up: bool = False


def to_pygame(p, surface) -> tuple:
    """Scene point to surface pixel (ints), flipping y when :data:`positive_y_is_up`."""
    if positive_y_is_up:
        return round(p[0]), surface.get_height() - round(p[1])
    return round(p[0]), round(p[1])


def from_pygame(p, surface) -> Vec2:
    """Surface pixel to scene point (the inverse of :func:`to_pygame`)."""
    x, y = to_pygame(p, surface)
    return Vec2(float(x), float(y))


def get_mouse_pos(surface) -> Vec2:
    """The mouse position in scene coordinates."""
    return from_pygame(pygame.mouse.get_pos(), surface)


class DrawOptions(DebugDrawOptions):
    """Drawing options that paint on a pygame ``surface``."""

    def __init__(self, surface) -> None:
        super().__init__()
        self.surface = surface

    def draw_circle(self, pos, angle, radius, outline_color, fill_color):
        """A circle at ``pos`` (pixels, y flipped when positive_y_is_up) and a line at ``angle``."""
        p = to_pygame(pos, self.surface)
        pygame.draw.circle(self.surface, fill_color.as_int(), p, round(radius), 0)
        edge = Vec2(*pos) + Vec2(radius, 0.0).rotated(angle)
        pygame.draw.line(self.surface, outline_color.as_int(), p, to_pygame(edge, self.surface), 1)

    def draw_segment(self, a, b, color):
        """A line from a to b."""
        pygame.draw.aaline(self.surface, color.as_int(), to_pygame(a, self.surface), to_pygame(b, self.surface))

    def draw_fat_segment(self, a, b, radius, outline_color, fill_color):
        """A segment of half thickness ``radius`` with rounded ends."""
        pa, pb = to_pygame(a, self.surface), to_pygame(b, self.surface)
        width = max(1, round(2 * radius))
        pygame.draw.line(self.surface, fill_color.as_int(), pa, pb, width)
        if radius >= 1:
            pygame.draw.circle(self.surface, fill_color.as_int(), pa, round(radius))
            pygame.draw.circle(self.surface, fill_color.as_int(), pb, round(radius))

    def draw_polygon(self, verts, radius, outline_color, fill_color):
        """A filled polygon through ``verts``."""
        pygame.draw.polygon(self.surface, fill_color.as_int(), [to_pygame(v, self.surface) for v in verts])

    def draw_dot(self, size, pos, color):
        """A dot of ``size`` (pixels) at ``pos``."""
        pygame.draw.circle(self.surface, color.as_int(), to_pygame(pos, self.surface), round(size), 0)
