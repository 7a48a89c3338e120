"""Draw a :class:`jamkit.Space` on a matplotlib Axes the pymunk way: ``space.debug_draw(DrawOptions(ax))``.

jamkit's counterpart of ``pymunk.matplotlib_util`` (pymunk's own module works too). Shapes become
patches in data coordinates (the scene's own units), so any backend draws them, Agg included.

>>> import jamkit
>>> from matplotlib.figure import Figure
>>> ax = Figure().add_subplot()
>>> space = jamkit.Space()
>>> space.add(jamkit.Segment(space.static_body, (0, 0), (10, 0), 1.0))
>>> space.debug_draw(DrawOptions(ax)); len(ax.patches)
1
"""

from __future__ import annotations

import math

import numpy as np

from .debug_draw import DebugDrawOptions

__all__ = ["DrawOptions"]


class DrawOptions(DebugDrawOptions):
    """Drawing options that add matplotlib patches and lines to ``ax`` (an Axes); the artists made are
    kept in ``self.artists``. Set ``ax.set_aspect("equal")`` and limits as for any plot."""

    def __init__(self, ax) -> None:
        super().__init__()
        self.ax = ax
        self.artists: list = []

    def _keep(self, artist):
        self.artists.append(artist)
        return artist

    def draw_circle(self, pos, angle, radius, outline_color, fill_color):
        """A circle patch at ``pos`` (scene units) and a line from its centre at ``angle`` (rad)."""
        from matplotlib.lines import Line2D
        from matplotlib.patches import Circle
        self._keep(self.ax.add_patch(Circle(tuple(pos), radius, facecolor=fill_color.as_float(),
                                            edgecolor=outline_color.as_float(), linewidth=0.8)))
        end = (pos[0] + radius * math.cos(angle), pos[1] + radius * math.sin(angle))
        self._keep(self.ax.add_line(Line2D([pos[0], end[0]], [pos[1], end[1]], color=outline_color.as_float(),
                                           linewidth=0.8)))

    def draw_segment(self, a, b, color):
        """A line from a to b."""
        from matplotlib.lines import Line2D
        self._keep(self.ax.add_line(Line2D([a[0], b[0]], [a[1], b[1]], color=color.as_float(), linewidth=1.0)))

    def draw_fat_segment(self, a, b, radius, outline_color, fill_color):
        """The rounded outline of a segment of half thickness ``radius`` (a line when 0)."""
        from matplotlib.patches import Polygon
        a, b = np.asarray(a, float), np.asarray(b, float)
        if radius <= 0:
            return self.draw_segment(a, b, fill_color)
        d = b - a
        phi = math.atan2(d[1], d[0]) if np.any(d) else 0.0
        # the rounded outline: a half circle around b, then one around a
        t1 = np.linspace(phi - math.pi / 2, phi + math.pi / 2, 16)
        t2 = t1 + math.pi
        pts = np.vstack((b + radius * np.column_stack((np.cos(t1), np.sin(t1))),
                         a + radius * np.column_stack((np.cos(t2), np.sin(t2)))))
        self._keep(self.ax.add_patch(Polygon(pts, closed=True, facecolor=fill_color.as_float(),
                                             edgecolor=outline_color.as_float(), linewidth=0.8)))

    def draw_polygon(self, verts, radius, outline_color, fill_color):
        """A filled polygon through ``verts`` (pymunk's drawing options have it; jamkit draws none)."""
        from matplotlib.patches import Polygon
        self._keep(self.ax.add_patch(Polygon([tuple(v) for v in verts], closed=True,
                                             facecolor=fill_color.as_float(), edgecolor=outline_color.as_float())))

    def draw_dot(self, size, pos, color):
        """A dot of ``size`` (points) at ``pos``."""
        from matplotlib.lines import Line2D
        self._keep(self.ax.add_line(Line2D([pos[0]], [pos[1]], marker="o", markersize=size, color=color.as_float())))
