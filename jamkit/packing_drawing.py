"""A packing's picture on matplotlib axes: :func:`draw_on_axes` puts a :class:`~jamkit.packing_picture.Picture`
(disks, force bars, angle marks, legend, force scale bar, colour bar) and the boundary's own outline
(:meth:`~jamkit.boundaries.base.Boundary.draw`, clipped by its :meth:`~jamkit.boundaries.base.Boundary.clip_path`)
on an Axes, and :func:`update_drawing` shows the next frame in the same artists. Units are the scene's own
(:class:`~jamkit.packing_picture.SceneUnits`): lengths in d_S, forces in K_n d_S. Nothing here asks which
boundary it draws, and nothing here writes files (:func:`jamkit.plot.draw_packing` does).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from matplotlib.collections import EllipseCollection, LineCollection, PolyCollection

from .packing import Packing
from .packing_picture import FORCE_REF_WIDTH, Picture, force_bars, picture

__all__ = ["Drawing", "draw_on_axes", "update_drawing", "draw_legend"]


class Drawing(NamedTuple):
    """The artists :func:`draw_on_axes` added: ``disks`` (EllipseCollection, one ellipse per disk and
    periodic image), ``forces`` (PolyCollection, one quadrilateral per force line, or None),
    ``angles`` (LineCollection of body-angle marks, or None), ``outline`` (the container patch),
    ``legend`` and ``scale_bar`` (or None), ``force_scale``, the reference force in K_n d_S (reduced,
    f / (K_n d_S), see :class:`SceneUnits`) drawn FORCE_REF_WIDTH wide (NaN when nothing carries
    force), ``colors``, the ScalarMappable of the colour scale (disk pressure or force; None with
    ``color='species'``), ``scale_label`` (the Text beside the scale bar, or None) and ``picture``
    (the :class:`Picture` drawn)."""

    disks: EllipseCollection
    forces: PolyCollection | None
    angles: LineCollection | None
    outline: object
    legend: object | None
    scale_bar: object | None
    force_scale: float
    colors: object | None = None
    scale_label: object | None = None
    picture: "Picture | None" = None


def draw_legend(ax, entries):
    """The legend of :func:`draw_on_axes` beside ``ax`` for ``entries`` ((label, RGBA or None), ...,
    :attr:`Picture.legend`); returns it.

    >>> from matplotlib.figure import Figure
    >>> [t.get_text() for t in draw_legend(Figure().add_subplot(), [("small", (0, 0, 1, 1))]).get_texts()]
    ['small']
    """
    from matplotlib.patches import Patch

    handles = [Patch(fc=fc, ec="#404040", label=label) if fc is not None else Patch(fc="none", ec="none", label=label)
               for label, fc in entries]
    return ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize="small")


def draw_on_axes(ax, packing: Packing, *, forces: bool = True, rattlers: bool = True,
                 force_scale: float | None = None, color: str = "species", pressure_scale: float | None = None,
                 legend: bool = True, scale_bar: bool = True, angles: np.ndarray | None = None,
                 limits: tuple[float, float] | None = None, colorbar: bool = True) -> Drawing:
    """Draw ``packing`` on a matplotlib Axes: disks, container, force network; return the artists.

    Units are the scene's own (:class:`SceneUnits`): lengths in the packing's unit, labelled in d_S
    (the small-disk diameter), forces reduced to f / (K_n d_S) with the packing's K_n, which the scale
    bar states. Disks: small and big in two colours (``color='species'`` or ``'force'``; a disk is
    small when its radius equals the smallest) or coloured by :func:`disk_pressure` / K_n
    (``color='pressure'``, colour range 0 to ``pressure_scale`` (a pressure over K_n), default the
    largest of this state); with ``rattlers`` the rattlers (:func:`jamkit.measure.rattlers`) grey,
    unless every disk is one (see :func:`picture`). Forces: each disk-disk contact is a bar between the
    centres and each wall contact a bar from the centre to the contact point, of width
    :func:`force_widths` (in d_S): ``force_scale`` (K_n d_S) is drawn FORCE_REF_WIDTH wide,
    default the largest force of this state (:func:`max_force`); pass one value for several pictures
    to compare them. With ``color='force'`` the lines are also coloured by |f| on the same absolute
    scale, :data:`FORCE_COLORMAP` from 0 to ``force_scale`` (stronger forces take the top colour, as
    their widths are capped), so the same force has the same colour in every picture of one scale.
    In a periodic box a contact across the edge is drawn from each end, clipped to the box.
    ``angles`` (N,) adds a mark from each centre showing the body's angle (pymunk's debug draw).
    ``legend`` labels the colours; ``scale_bar`` draws a bar of the reference force below the
    container. ``limits`` fixes the axis range (lo, hi) in d_S (frames of a movie), default the
    container's. ``colorbar`` adds the colour bar of pressure or force (once per figure).

    >>> import jamkit
    >>> from matplotlib.figure import Figure
    >>> p = jamkit.Packing([[-0.45, 0], [0.45, 0]], [0.5, 0.7], boundary=jamkit.CircularWall(radius=1.3))
    >>> d = draw_on_axes(Figure().add_subplot(), p)
    >>> len(d.disks.get_offsets()), len(d.forces.get_paths()), round(d.force_scale, 4)
    (2, 1, 0.3)
    """
    pic = picture(packing, forces=forces, rattlers=rattlers, force_scale=force_scale, color=color,
                  pressure_scale=pressure_scale, angles=angles, legend=legend)
    b = packing.boundary
    lo, hi, _ = b.cell()
    view_lo, view_hi = (lo, hi) if limits is None else limits
    margin = 0.03 * (view_hi - view_lo)
    bar_room = 0.07 * (view_hi - view_lo) if scale_bar else 0.0
    ax.set_xlim(view_lo - margin, view_hi + margin)
    ax.set_ylim(view_lo - margin - bar_room, view_hi + margin)
    ax.set_aspect("equal")
    ax.grid(False)  # grid lines would read as force lines
    ax.set_xlabel(pic.units.axis_label("x"))
    ax.set_ylabel(pic.units.axis_label("y"))
    disks = EllipseCollection(pic.diameters, pic.diameters, np.zeros(pic.diameters.size), units="xy",
                              offsets=pic.centres, offset_transform=ax.transData, facecolors=pic.faces,
                              edgecolors="#404040", linewidths=0.3, zorder=1)
    ax.add_collection(disks)
    if pic.clip_images:
        disks.set_clip_path(b.clip_path(ax.transData))  # after add_collection, which would reset it to the axes box
    bars = None
    if pic.bars.shape[0]:
        bars = PolyCollection(pic.bars, edgecolors="none", zorder=2, facecolors=pic.bar_faces)
        ax.add_collection(bars)
        bars.set_clip_path(b.clip_path(ax.transData))
    marks = None
    if pic.marks is not None:
        marks = LineCollection(pic.marks, colors="#404040", linewidths=0.6, zorder=3)
        ax.add_collection(marks)
    outline = b.draw(ax)
    bar = label = None
    if scale_bar and np.isfinite(pic.force_scale):
        length = 0.15 * (view_hi - view_lo)
        y = view_lo - margin - 0.5 * bar_room
        x0 = view_lo
        bar = PolyCollection(force_bars(np.array([[x0, y]]), np.array([[x0 + length, y]]),
                                   np.array([FORCE_REF_WIDTH * pic.units.d_s])),
                             facecolors=[pic.bar_face], edgecolors="none", zorder=4)
        ax.add_collection(bar)
        label = ax.text(x0 + 1.05 * length, y, pic.scale_text, va="center", fontsize="small")
    leg = draw_legend(ax, pic.legend) if pic.legend else None
    if pic.colors is not None and colorbar:
        if color == "pressure":
            ax.figure.colorbar(pic.colors, ax=ax, shrink=0.7, label=r"disk pressure / $K_n$")
        else:
            # Below the picture, beside the force scale bar it extends.
            ax.figure.colorbar(pic.colors, ax=ax, location="bottom", shrink=0.6, extend="max",
                               label=r"normal force $|f|$ / $K_n d_S$")
    return Drawing(disks, bars, marks, outline, leg, bar, pic.force_scale, pic.colors, label, pic)


def update_drawing(ax, drawing: Drawing, packing: Packing, pic: Picture) -> Drawing:
    """Show ``pic``, the :func:`picture` of ``packing``, in the artists of ``drawing`` (made by
    :func:`draw_on_axes` on ``ax`` with the same keywords and ``limits``): a movie's next frame without
    a new figure. The disks, force bars, angle marks, scale label and colours are updated in place, the
    container outline redrawn, the legend rebuilt only when its entries change; the axis range and the
    colour bar stay. Returns the updated :class:`Drawing`.

    >>> import jamkit
    >>> from matplotlib.figure import Figure
    >>> w = jamkit.CircularWall(radius=1.3)
    >>> a, b = (jamkit.Packing([[-x, 0], [x, 0]], [0.5, 0.7], boundary=w) for x in (0.45, 0.4))
    >>> ax = Figure().add_subplot()
    >>> d = update_drawing(ax, draw_on_axes(ax, a, force_scale=0.3), b, picture(b, force_scale=0.3))
    >>> len(ax.collections), d.disks.get_offsets().tolist()
    (3, [[-0.4, 0.0], [0.4, 0.0]])
    """
    b = packing.boundary
    d = drawing
    d.disks.set_offsets(pic.centres)
    d.disks.set_widths(pic.diameters)
    d.disks.set_heights(pic.diameters)
    d.disks.set_angles(np.zeros(pic.diameters.size))
    d.disks.set_facecolors(pic.faces)
    if pic.clip_images:
        d.disks.set_clip_path(b.clip_path(ax.transData))
    bars = d.forces
    if bars is None and pic.bars.shape[0]:
        bars = PolyCollection(pic.bars, edgecolors="none", zorder=2, facecolors=pic.bar_faces)
        ax.add_collection(bars)
    elif bars is not None:
        bars.set_verts(pic.bars)
        bars.set_facecolors(pic.bar_faces)
    if bars is not None:
        bars.set_clip_path(b.clip_path(ax.transData))
    if d.angles is not None and pic.marks is not None:
        d.angles.set_segments(pic.marks)
    d.outline.remove()
    outline = b.draw(ax)
    if d.scale_bar is not None:
        d.scale_bar.set_facecolors([pic.bar_face])
        d.scale_label.set_text(pic.scale_text)
    leg = d.legend
    if d.picture is None or pic.legend != d.picture.legend:
        if leg is not None:
            leg.remove()
        leg = draw_legend(ax, pic.legend) if pic.legend else None
    return d._replace(forces=bars, outline=outline, legend=leg, force_scale=pic.force_scale, colors=pic.colors,
                      picture=pic)
