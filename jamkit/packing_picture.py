"""A packing's picture as data: disk colours, force bars, legend entries and labels, in the scene's own
units (:class:`SceneUnits`: lengths in d_S, forces reduced to f / (K_n d_S)), with no artists and no
figure; :mod:`jamkit.packing_drawing` puts a :class:`Picture` on matplotlib axes.

Colours and widths follow one rule for every picture, movie frame and page: a force line of the
reference force is :data:`FORCE_REF_WIDTH` d_S wide (:func:`force_widths`), capped at
:data:`FORCE_MAX_WIDTH`.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .errors import InputError
from .measure import contacts as _contacts
from .measure import rattlers as _rattlers
from .packing import Packing

__all__ = ["picture", "Picture", "SceneUnits", "contact_summary", "force_widths", "force_bars", "max_force",
           "disk_pressure", "check_drawing_args", "rgba", "NO_NETWORK_NOTE", "FORCE_REF_WIDTH", "FORCE_MAX_WIDTH",
           "COLOR_MODES", "FORCE_COLORMAP", "FORCE_COLOUR"]

_SMALL_COLOUR = "#9ecae1"
_BIG_COLOUR = "#fdae6b"
_PALE_SMALL = "#eff3ff"
_PALE_BIG = "#bdd7e7"
_RATTLER_COLOUR = "#d9d9d9"
#: Colour of force lines (and of the scale bar) when they are not coloured by |f|.
FORCE_COLOUR = "#b2182b"


#: Width, in d_S, of a force line carrying the reference force (see :func:`force_widths`).
FORCE_REF_WIDTH = 0.1
#: Widest force line, in d_S. Why this cap: a contact line is at most 1.4 d_S long (two big radii) and
#: a disk has Z/2 <= 3 lines of its own up to rho_V ~ 1.3 (Z <= 6), so lines of width w cover at most
#: 3 * 1.4 w of the mean disk area pi (r_S^2 + r_B^2) / 2 = 1.16 d_S^2; w <= 0.14 keeps that below half
#: ("lines must not cover most of the disks"), whatever reference force a picture is given.
FORCE_MAX_WIDTH = 0.14

#: Colourings of :func:`draw_on_axes`: disks by species or by their pressure, or force lines by |f|.
COLOR_MODES = ("species", "pressure", "force")
#: Colour map of force lines with ``color='force'`` (light = weak, dark = strong, over light disks).
FORCE_COLORMAP = "inferno_r"

#: Legend line of a picture in which every disk is a rattler (no force-bearing network, e.g. below
#: jamming): the rattler rule then says nothing, so the disks keep their species colours.
NO_NETWORK_NOTE = "no rigid network: rattlers not marked"


class SceneUnits(NamedTuple):
    """The units a picture is labelled in, the scene's own: ``d_s``, the small-disk diameter 2 r_min
    (in the packing's length unit), and ``kn``, the disk-disk normal stiffness K_n of its law.

    Pictures show forces reduced, f / (K_n d_S) (the overlap in d_S a K_n spring needs to carry f), and
    pressures as p / K_n, so that one geometry gives one picture whatever K_n; the labels state K_n
    (and d_S when it is not 1), and line widths are in d_S.

    >>> import jamkit
    >>> p = jamkit.Packing([[-0.9, 0], [0.9, 0]], [1.0, 1.4], boundary=jamkit.CircularWall(radius=3.0),
    ...                    law=jamkit.LinearContact(kn=1e4))
    >>> u = SceneUnits.of(p); u, u.axis_label("x")
    (SceneUnits(d_s=2.0, kn=10000.0), '$x$ ($d_S$ = 2)')
    """

    d_s: float
    kn: float

    @classmethod
    def of(cls, packing: Packing) -> "SceneUnits":
        """The units of ``packing``: d_S = 2 r_min and its law's K_n."""
        return cls(2.0 * float(packing.radii.min()), float(packing.law.kn))

    @property
    def force(self) -> float:
        """The force unit K_n d_S of the reduced forces, in the packing's own force unit."""
        return self.kn * self.d_s

    def axis_label(self, name: str) -> str:
        """Axis label of a coordinate: in d_S when d_S is the length unit, otherwise saying what d_S is."""
        return f"${name}$ / $d_S$" if self.d_s == 1.0 else f"${name}$ ($d_S$ = {self.d_s:.3g})"

    def note(self) -> str:
        """What K_n (and d_S, unless 1) are in this scene, for labels of reduced forces."""
        return f"$K_n$ = {self.kn:.3g}" + ("" if self.d_s == 1.0 else f", $d_S$ = {self.d_s:.3g}")


class Picture(NamedTuple):
    """What :func:`draw_on_axes` draws of one packing, as data (no artists; :func:`picture` makes it).

    ``centres`` (k, 2) and ``diameters`` (k,) of the disks and their periodic images (scene length
    units), ``faces`` (k, 4) their RGBA colours, ``clip_images`` whether they are clipped to the box;
    ``bars`` (m, 4, 2) the force quadrilaterals and ``bar_faces`` (m, 4) their colours; ``marks``
    (N, 2, 2) the angle marks or None; ``force_scale`` the reduced reference force (NaN: none);
    ``bar_face`` the colour of the scale bar; ``legend`` ((label, RGBA or None), ...) its entries (None:
    a line of text without a patch); ``scale_text`` the label of the scale bar; ``units``;
    ``colors`` the ScalarMappable of the colour scale or None."""

    centres: np.ndarray
    diameters: np.ndarray
    faces: np.ndarray
    clip_images: bool
    bars: np.ndarray
    bar_faces: np.ndarray
    marks: np.ndarray | None
    force_scale: float
    bar_face: tuple
    legend: tuple
    scale_text: str
    units: SceneUnits
    colors: object | None


def force_widths(f: np.ndarray, force_scale: float) -> np.ndarray:
    """Line widths in d_S for forces ``f`` (K_n d_S): :math:`w = w_{ref} |f| / f_{ref}`, capped at
    :data:`FORCE_MAX_WIDTH`; ``force_scale`` is f_ref, drawn :data:`FORCE_REF_WIDTH` wide.

    One f_ref for several pictures makes their widths comparable (the same force, the same width).

    >>> force_widths(np.array([0.5, 1.0, 10.0]), 1.0).tolist()
    [0.05, 0.1, 0.14]
    """
    return np.minimum(FORCE_REF_WIDTH * np.abs(f) / force_scale, FORCE_MAX_WIDTH)


def max_force(packing: Packing, c=None) -> float:
    """Largest normal contact force (disk-disk or wall) of ``packing`` in units of K_n d_S, i.e.
    :math:`\\max |f| / (K_n d_S)` with the packing's own K_n and d_S (0 without contacts): the natural
    reference force of a picture, or of a movie when taken from its densest frame. It does not depend
    on K_n (an overlap of 0.1 d_S is 0.1 for any stiffness).

    >>> import jamkit
    >>> w = jamkit.CircularWall(radius=2.0)
    >>> [round(max_force(jamkit.Packing([[-0.45, 0], [0.45, 0]], [0.5, 0.5], boundary=w,
    ...                                 law=jamkit.LinearContact(kn=kn))), 6) for kn in (1.0, 1e4)]
    [0.1, 0.1]
    """
    c = _contacts(packing) if c is None else c
    return max(float(c.fn.max(initial=0.0)), float(c.wall_fn.max(initial=0.0))) / SceneUnits.of(packing).force


def disk_pressure(packing: Packing, c=None) -> np.ndarray:
    """Per-disk pressure (N,), in the packing's own units (K_n times a reduced pressure; pictures show
    it divided by K_n): half the trace of the disk's stress,
    :math:`p_\\alpha = \\frac{1}{2 A_\\alpha} \\sum_\\beta f_n^{\\alpha\\beta} (r_\\alpha - u^{\\alpha\\beta}/2)`,
    with A = pi r^2 and the contact point at r - u/2 from the centre (Eq. 2; wall contacts included).
    Its area-weighted sum over disks is the contact part of the stress pressure of Eq. 10.

    >>> import jamkit
    >>> p = jamkit.Packing([[-0.45, 0], [0.45, 0]], [0.5, 0.5], boundary=jamkit.PeriodicBox(side=10.0))
    >>> [round(float(x), 6) for x in disk_pressure(p)]
    [0.028648, 0.028648]
    """
    c = _contacts(packing) if c is None else c
    r = packing.radii
    i, j = c.pairs[:, 0], c.pairs[:, 1]
    s = np.zeros(packing.n)
    np.add.at(s, i, c.fn * (r[i] - 0.5 * c.u))
    np.add.at(s, j, c.fn * (r[j] - 0.5 * c.u))
    np.add.at(s, c.wall_index, c.wall_fn * (r[c.wall_index] - 0.5 * c.wall_u))
    return s / (2.0 * np.pi * r**2)


def contact_summary(c) -> str:
    """The contact count every picture and title shows: disk-disk contacts (``n_contacts`` of
    :func:`jamkit.measure`, the N_C of Z = 2 N_C / N) and wall contacts (``n_wall_contacts``), named
    apart and never added into one number.

    >>> import jamkit
    >>> p = jamkit.Packing([[-0.45, 0], [0.45, 0]], [0.5, 0.5], boundary=jamkit.CircularWall(radius=0.9))
    >>> contact_summary(jamkit.contacts(p))
    '1 disk–disk + 2 wall contacts'
    """
    return f"{c.n_contacts} disk–disk + {c.wall_index.size} wall contacts"


def force_bars(a: np.ndarray, b: np.ndarray, w: np.ndarray) -> np.ndarray:
    """Quadrilaterals (k, 4, 2) of widths ``w`` (data units) along the segments a -> b (k, 2 each).

    >>> force_bars(np.array([[0.0, 0.0]]), np.array([[2.0, 0.0]]), np.array([0.2])).tolist()
    [[[0.0, 0.1], [2.0, 0.1], [2.0, -0.1], [0.0, -0.1]]]
    """
    d = b - a
    length = np.hypot(d[:, 0], d[:, 1])
    t = np.column_stack((-d[:, 1], d[:, 0])) / np.where(length > 0, length, 1.0)[:, None] * (0.5 * w)[:, None]
    return np.stack((a + t, b + t, b - t, a - t), axis=1)


def check_drawing_args(packing, color: str, force_scale) -> None:
    """InputError unless ``packing`` is a Packing, ``color`` one of :data:`COLOR_MODES` and ``force_scale``
    None or a positive force (K_n d_S)."""
    if not isinstance(packing, Packing):
        raise InputError(f"drawing needs a jamkit.Packing, got {type(packing).__name__}; load a file "
                         f"with jamkit.load_packing first.")
    if color not in COLOR_MODES:
        raise InputError(f"unknown colouring {color!r}; choose one of {', '.join(map(repr, COLOR_MODES))}.")
    if force_scale is not None and not (np.isfinite(force_scale) and force_scale > 0):
        raise InputError(f"force_scale is a reference force in K_n d_S and must be positive, got {force_scale!r}.")


def _disk_faces(p: Packing, c, color: str, pressure_scale: float | None, units: SceneUnits):
    """Disk colours (N, 4) by species (pale under coloured force lines) or by disk pressure / K_n, with
    the species colours used (None with ``color='pressure'``) and the pressure's ScalarMappable (or None)."""
    from matplotlib.cm import ScalarMappable
    from matplotlib.colors import Normalize

    r = p.radii
    small = r <= r.min() * (1 + 1e-9)
    small_c = big_c = None
    if color in ("species", "force"):
        # Under coloured force lines, pale disks: the lines' light (weak) end must stay visible.
        small_c, big_c = (_SMALL_COLOUR, _BIG_COLOUR) if color == "species" else (_PALE_SMALL, _PALE_BIG)
        face = np.where(small[:, None], np.array(rgba(small_c)), np.array(rgba(big_c)))
        mappable = None
    else:
        pd = disk_pressure(p, c) / units.kn
        vmax = pressure_scale if pressure_scale is not None else float(pd.max(initial=0.0))
        mappable = ScalarMappable(Normalize(0.0, vmax if vmax > 0 else 1.0), "viridis")
        face = mappable.to_rgba(pd)
    return face, small, small_c, big_c, mappable


def _force_lines(p: Packing, c, units: SceneUnits, ref: float, force_colors):
    """Force bars (m, 4, 2) and their colours (m, 4): one bar per disk-disk contact between the centres
    (drawn from both ends when it crosses a periodic edge) and one per wall contact from the centre to
    the contact point, :func:`force_widths` wide against ``ref``."""
    pos, r = p.positions, p.radii
    i, j = c.pairs[:, 0], c.pairs[:, 1]
    a_pts, b_pts, fs = [pos[i]], [pos[i] + c.branch], [c.fn]
    # Across a periodic edge the segment from i leaves the box; draw the one from j as well (no pair
    # crosses without periodic images: the branch is then x_j - x_i itself).
    cross = np.any(np.abs(pos[i] + c.branch - pos[j]) > 1e-9 * p.boundary.size, axis=1)
    if cross.any():
        a_pts.append(pos[j[cross]])
        b_pts.append(pos[j[cross]] - c.branch[cross])
        fs.append(c.fn[cross])
    if c.wall_index.size:
        k = c.wall_index
        a_pts.append(pos[k])
        b_pts.append(pos[k] + (r[k] - 0.5 * c.wall_u)[:, None] * c.wall_normal)
        fs.append(c.wall_fn)
    f_all = np.concatenate(fs) / units.force
    bars = force_bars(np.concatenate(a_pts), np.concatenate(b_pts), force_widths(f_all, ref) * units.d_s)
    bar_faces = (np.tile(rgba(FORCE_COLOUR), (f_all.size, 1)) if force_colors is None
                 else force_colors.to_rgba(f_all))
    return bars, bar_faces


def _legend_entries(r: np.ndarray, small: np.ndarray, rat: np.ndarray, small_c, big_c, no_network: bool,
                    has_bars: bool, force_colors, bar_face) -> tuple:
    """The legend's (label, RGBA or None) entries: only colours some disk or line of the picture has."""
    entries = []
    coloured = ~rat
    if small_c is not None and (small & coloured).any():
        entries.append((f"small, r = {r.min():g}", rgba(small_c)))
    if big_c is not None and (~small & coloured).any():
        entries.append((f"big, r = {r.max():g}", rgba(big_c)))
    if rat.any():
        entries.append(("rattler (outside the rigid network)", rgba(_RATTLER_COLOUR)))
    if no_network:
        entries.append((NO_NETWORK_NOTE, None))
    if has_bars:
        entries.append(("normal force (width ∝ |f|)" if force_colors is None else
                        "normal force (width and colour ∝ |f|)", bar_face))
    return tuple(entries)


def picture(packing: Packing, *, forces: bool = True, rattlers: bool = True, force_scale: float | None = None,
            color: str = "species", pressure_scale: float | None = None, angles: np.ndarray | None = None,
            legend: bool = True) -> Picture:
    """The data of :func:`~jamkit.packing_drawing.draw_on_axes`'s picture of ``packing`` (same keywords):
    disk colours, force bars, legend entries and labels, in the scene's units (:class:`SceneUnits`). A
    movie draws its first frame and updates the artists with the pictures of the next ones
    (:func:`~jamkit.packing_drawing.update_drawing`).

    Rattlers (:func:`jamkit.measure.rattlers`) are grey only when some disk is not one: where every
    disk is a rattler (no force-bearing network, e.g. below jamming) the rule marks nothing, the disks
    keep their species colours and the legend says so (:data:`NO_NETWORK_NOTE`). The legend names
    only colours that some disk or line of the picture has.

    >>> import jamkit
    >>> from jamkit.scenarios import loose
    >>> pic = picture(loose(20, seed=1))
    >>> [label for label, _ in pic.legend]
    ['small, r = 0.5', 'big, r = 0.7', 'no rigid network: rattlers not marked']
    """
    check_drawing_args(packing, color, force_scale)
    from matplotlib.cm import ScalarMappable
    from matplotlib.colors import Normalize

    p = packing
    units = SceneUnits.of(p)
    pos, r = p.positions, p.radii
    c = _contacts(p)
    face, small, small_c, big_c, mappable = _disk_faces(p, c, color, pressure_scale, units)
    rat = _rattlers(p, c) if rattlers else np.zeros(p.n, bool)
    no_network = bool(rat.all())
    if no_network:
        rat = np.zeros(p.n, bool)
    face[rat] = rgba(_RATTLER_COLOUR)
    idx, centres, clip_images = p.boundary.images(pos, r)
    fr = max(float(c.fn.max(initial=0.0)), float(c.wall_fn.max(initial=0.0))) / units.force
    ref = force_scale if force_scale is not None else (fr if fr > 0 else float("nan"))
    force_colors = None
    if color == "force":
        # One absolute scale, the widths' f_ref: a picture's own largest force must not set the colours.
        force_colors = mappable = ScalarMappable(Normalize(0.0, ref if np.isfinite(ref) else 1.0, clip=True),
                                                 FORCE_COLORMAP)
    bars, bar_faces = np.zeros((0, 4, 2)), np.zeros((0, 4))
    if forces and fr > 0:
        bars, bar_faces = _force_lines(p, c, units, ref, force_colors)
    marks = None
    if angles is not None:
        ang = np.asarray(angles, dtype=float)
        tips = pos + 0.9 * r[:, None] * np.column_stack((np.cos(ang), np.sin(ang)))
        marks = np.stack((pos, tips), axis=1)
    bar_face = rgba(FORCE_COLOUR) if force_colors is None else tuple(force_colors.to_rgba(ref))
    entries = (_legend_entries(r, small, rat, small_c, big_c, no_network, bool(bars.shape[0]), force_colors,
                               bar_face) if legend else ())
    scale_text = (f"|f| = {ref:.3g} $K_n d_S$, {units.note()} (widths capped at "
                  f"{FORCE_MAX_WIDTH / FORCE_REF_WIDTH:g}x)")
    return Picture(centres, 2 * r[idx], face[idx], bool(clip_images), bars, bar_faces, marks, float(ref),
                   bar_face, entries, scale_text, units, mappable)


def rgba(colour: str) -> tuple[float, float, float, float]:
    """The RGBA tuple of a matplotlib colour.

    >>> rgba("#ff0000")
    (1.0, 0.0, 0.0, 1.0)
    """
    from matplotlib.colors import to_rgba

    return to_rgba(colour)
