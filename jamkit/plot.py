"""Pictures: a run's (or an ensemble's) curves versus the excess volume density, and a packing with its
force network.

Figures are built on matplotlib's object API with the Agg canvas (``matplotlib.figure.Figure`` +
``FigureCanvasAgg``), so nothing here touches pyplot's global state, needs a display, or calls
``plt.show``. Files are written atomically (:func:`jamkit.io.atomic_write_bytes`); the format follows
the file suffix (png, pdf, svg, ...). Packings are drawn in the scene's own units (:class:`SceneUnits`):
lengths labelled in small-disk diameters d_S, forces reduced to f / (K_n d_S) with the packing's K_n, which
every force label states, so one geometry gives one picture whatever its stiffness.
"""

from __future__ import annotations

import io as _io
import json
import os
from pathlib import Path
from typing import NamedTuple

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import EllipseCollection, LineCollection, PolyCollection
from matplotlib.figure import Figure
from matplotlib.ticker import MaxNLocator

from .errors import InputError, RunDirectoryError
from .io import atomic_write_bytes
from .measure import contacts as _contacts
from .measure import rattlers as _rattlers
from .packing import Packing
from .runs import read_states

__all__ = ["plot_run", "plot_ensemble", "draw_packing", "draw_on_axes", "update_drawing", "picture", "Picture",
           "Drawing", "SceneUnits", "contact_summary", "draw_legend", "force_widths", "max_force", "NO_NETWORK_NOTE",
           "disk_pressure", "REQUIRED_COLUMNS", "FORCE_REF_WIDTH", "FORCE_MAX_WIDTH", "COLOR_MODES",
           "FORCE_COLORMAP"]

#: Columns :func:`plot_run` needs in ``states.csv``; ``delta_rho_v``, ``z_no_rattlers``, ``u2_mean``
#: and ``k_star`` are drawn when present.
REQUIRED_COLUMNS = ("rho_v", "p_star", "z", "u_mean")

_SMALL_COLOUR = "#9ecae1"
_BIG_COLOUR = "#fdae6b"
_PALE_SMALL = "#eff3ff"
_PALE_BIG = "#bdd7e7"
_RATTLER_COLOUR = "#d9d9d9"
_FORCE_COLOUR = "#b2182b"


def _run_title(rundir: Path) -> str:
    """Title from run.json: parameters at the top level or under "params" (as jamkit.runs writes them),
    plus rho_VC when the jamming point is recorded."""
    meta_path = rundir / "run.json"
    if not meta_path.is_file():
        return rundir.name
    try:
        meta = json.loads(meta_path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise RunDirectoryError(f"{str(meta_path)!r} is not valid JSON ({exc}); fix or remove it.") from None
    if not isinstance(meta, dict):
        raise RunDirectoryError(f"{str(meta_path)!r} must hold a JSON object.")
    params = dict(meta.get("params") or {}) if isinstance(meta.get("params"), dict) else {}
    params.update({k: v for k, v in meta.items() if k != "params"})
    parts = []
    for key, label in (("n", "N"), ("mu", "μ"), ("protocol", ""), ("boundary", ""), ("seed", "seed")):
        v = params.get(key)
        if v is not None and not isinstance(v, (dict, list)):
            parts.append(f"{label} = {v}" if label else str(v))
    jam = meta.get("jamming")
    if isinstance(jam, dict) and isinstance(jam.get("rho_vc"), (int, float)):
        parts.append(f"ρ_VC = {jam['rho_vc']:.4f}")
    return ", ".join(parts) if parts else rundir.name


def _finite_any(a: np.ndarray | None) -> bool:
    return a is not None and bool(np.any(np.isfinite(a)))


def _save(fig: Figure, out: Path, dpi: float | None = None) -> Path:
    fmt = out.suffix.lower().lstrip(".")
    supported = FigureCanvasAgg(fig).get_supported_filetypes()
    if fmt not in supported:
        raise InputError(f"cannot write a figure to {str(out)!r}: unknown suffix; use one of "
                         f"{', '.join('.' + k for k in sorted(supported))}.")
    buf = _io.BytesIO()
    fig.savefig(buf, format=fmt, dpi=dpi if dpi is not None else "figure")
    atomic_write_bytes(out, buf.getvalue())
    return out


def plot_run(rundir: str | os.PathLike, out: str | os.PathLike | None = None) -> Path:
    """Plot a run's P*, Z and <U> (and K* when present) versus Δρ_V = ρ_V - ρ_VC; return the file.

    Reads ``rundir/states.csv`` (columns :data:`REQUIRED_COLUMNS` at least; NaN-tolerant) and, for the
    title, ``rundir/run.json`` if present (keys such as ``n``, ``mu``, ``protocol``). The x axis is the
    ``delta_rho_v`` column, or ρ_V itself when the run has none. Panels: P* (Eq. 12; Fig. 7), Z with
    and without rattlers (Eq. 7; Fig. 5), <U> and <U²> (Figs. 4, 6) and K* (Eq. 30; Fig. 8). The default
    ``out`` is ``rundir/run.png``.

    >>> import tempfile, pathlib
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     d = pathlib.Path(tmp)
    ...     _ = (d / "states.csv").write_text("rho_v,delta_rho_v,z,p_star,u_mean\\n0.83,0,3.8,0.001,0.001\\n"
    ...                                       "0.85,0.02,4.4,0.01,0.007\\n")
    ...     plot_run(d).name
    'run.png'
    """
    rundir = Path(rundir)
    if not rundir.is_dir():
        raise RunDirectoryError(f"run directory {str(rundir)!r} does not exist; pass the directory a "
                                f"'jamkit run' wrote (it holds states.csv).")
    states = rundir / "states.csv"
    if not states.is_file():
        raise RunDirectoryError(f"{str(rundir)!r} holds no states.csv; is it a jamkit run directory, and "
                                f"has the run recorded its first state yet?")
    cols = read_states(states)
    missing = [c for c in REQUIRED_COLUMNS if c not in cols]
    if missing:
        raise RunDirectoryError(f"{str(states)!r} lacks the column(s) {', '.join(missing)}; it was not "
                                f"written by jamkit or is from an incompatible version.")
    if cols["rho_v"].size == 0:
        raise RunDirectoryError(f"{str(states)!r} has no rows yet; wait for the run to record a state.")
    if _finite_any(cols.get("delta_rho_v")):
        x, xlabel = cols["delta_rho_v"], r"$\Delta\rho_V = \rho_V - \rho_{VC}$"
    else:
        x, xlabel = cols["rho_v"], r"$\rho_V$"
    order = np.argsort(x, kind="stable")
    col = {k: v[order] for k, v in cols.items()}
    x = x[order]
    panels = [
        ("p_star", [("p_star", r"$P^*$")], r"$P^* = P/K_n$"),
        ("z", [("z", r"$Z$"), ("z_no_rattlers", r"$Z$ without rattlers")], r"$Z$"),
        ("u_mean", [("u_mean", r"$\langle U\rangle$"), ("u2_mean", r"$\langle U^2\rangle$")],
         r"$\langle U\rangle$"),
    ]
    if _finite_any(col.get("k_star")):
        panels.append(("k_star", [("k_star", r"$K^*$")], r"$K^* = K/K_n$"))
    fig = Figure(figsize=(4.0 * len(panels), 3.6), layout="constrained")
    axes = fig.subplots(1, len(panels), squeeze=False)[0]
    for ax, (_, series, ylabel) in zip(axes, panels):
        for key, label in series:
            y = col.get(key)
            if not _finite_any(y):
                continue
            ok = np.isfinite(x) & np.isfinite(y)
            ax.plot(x[ok], y[ok], "o-", ms=3, lw=1, label=label)
        ax.set_xlabel(xlabel)
        ax.set_ylabel(ylabel)
        ax.grid(alpha=0.3)
        if len([k for k, _ in series if _finite_any(col.get(k))]) > 1:
            ax.legend(fontsize="small")
    fig.suptitle(_run_title(rundir))
    return _save(fig, rundir / "run.png" if out is None else Path(out))


#: Panels of :func:`plot_ensemble`: (column, label) series per panel, with the y label.
_ENSEMBLE_PANELS = (
    ([("p_star", r"$P^*$")], r"$P^* = P/K_n$"),
    ([("z", r"$Z$"), ("z_no_rattlers", r"$Z$ without rattlers")], r"$Z$"),
    ([("u_mean", r"$\langle U\rangle$"), ("u2_mean", r"$\langle U^2\rangle$")], r"$\langle U\rangle$"),
    ([("k_star", r"$K^*$")], r"$K^* = K/K_n$"),
)


def _ensemble_title(d: Path) -> str:
    """Title from ensemble.json: the number of runs averaged, N, mu and the mean rho_VC with its sem."""
    meta_path = d / "ensemble.json"
    try:
        meta = json.loads(meta_path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError):
        return d.name
    if not isinstance(meta, dict):
        return d.name
    params = meta.get("params") if isinstance(meta.get("params"), dict) else {}
    parts = [f"ensemble of {meta.get('curves_n', '?')} of {meta.get('n_runs', '?')} runs"]
    parts += [f"{label} = {params[k]}" for k, label in (("n", "N"), ("mu", "μ")) if params.get(k) is not None]
    if isinstance(meta.get("rho_vc_mean"), (int, float)):
        sem = meta.get("rho_vc_sem")
        parts.append(f"ρ_VC = {meta['rho_vc_mean']:.4f}" + (f" ± {sem:.4f}" if isinstance(sem, (int, float)) else ""))
    return ", ".join(parts)


def plot_ensemble(ensdir: str | os.PathLike, out: str | os.PathLike | None = None) -> Path:
    """Plot an ensemble's means of P*, Z, <U> (and K*) versus Δρ_V with their seed spread; return the file.

    Reads ``ensdir/ensemble.csv`` (written by :func:`jamkit.ensemble.run_ensemble`: the mean of each
    column over the runs at equal Δρ_V = ρ_V - ρ_VC, and its standard error ``COL_sem`` = std/sqrt(n)).
    Each mean is a line in two bands: ± 1 standard error of the mean (dark; a 68 % interval for the
    ensemble mean when the runs scatter normally) and ± 1 standard deviation of the runs,
    sem * sqrt(n_runs) (light; the seed-to-seed spread of one run). ``n_runs`` and ρ_VC ± sem go in
    the title. The default ``out`` is ``ensdir/ensemble.png``.

    >>> import tempfile, pathlib
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     d = pathlib.Path(tmp)
    ...     _ = (d / "ensemble.csv").write_text("delta_rho_v,n_runs,p_star,p_star_sem,z,z_sem,u_mean,u_mean_sem\\n"
    ...                                         "0.0,2,0.001,0.0005,3.8,0.1,0.001,0.0002\\n"
    ...                                         "0.02,2,0.01,0.002,4.4,0.1,0.007,0.001\\n")
    ...     plot_ensemble(d).name
    'ensemble.png'
    """
    d = Path(ensdir)
    return _save(_ensemble_figure(d), d / "ensemble.png" if out is None else Path(out))


def _ensemble_figure(d: Path) -> Figure:
    table = d / "ensemble.csv"
    if not table.is_file():
        if (d / "ensemble.json").is_file():
            raise RunDirectoryError(f"{str(d)!r} holds no ensemble.csv: no run of the ensemble has a jamming "
                                    "point in its range (see ensemble.json); extend --rho-end and rerun.")
        raise RunDirectoryError(f"{str(d)!r} holds neither ensemble.csv nor states.csv; pass a directory "
                                "written by 'jamkit ensemble' or 'jamkit compress'.")
    cols = read_states(table)
    missing = [c for c in ("delta_rho_v", "p_star", "p_star_sem", "z", "z_sem") if c not in cols]
    if missing:
        raise RunDirectoryError(f"{str(table)!r} lacks the column(s) {', '.join(missing)}; it was not written "
                                "by jamkit or is from an incompatible version.")
    if cols["delta_rho_v"].size == 0:
        raise RunDirectoryError(f"{str(table)!r} has no rows; the runs share no range of Δρ_V.")
    order = np.argsort(cols["delta_rho_v"], kind="stable")
    col = {k: v[order] for k, v in cols.items()}
    x = col["delta_rho_v"]
    n_runs = col["n_runs"] if "n_runs" in col else np.full(x.shape, np.nan)
    panels = [(series, ylabel) for series, ylabel in _ENSEMBLE_PANELS if _finite_any(col.get(series[0][0]))]
    fig = Figure(figsize=(4.0 * len(panels), 3.6), layout="constrained")
    axes = fig.subplots(1, len(panels), squeeze=False)[0]
    for ax, (series, ylabel) in zip(axes, panels):
        first = True  # the bands are labelled once per panel: their meaning is the same for each series
        for key, label in series:
            y = col.get(key)
            if not _finite_any(y):
                continue
            sem = col.get(key + "_sem", np.full(y.shape, np.nan))
            std = sem * np.sqrt(n_runs)  # sem = std / sqrt(n) (ensemble.py): the run-to-run scatter
            ok = np.isfinite(x) & np.isfinite(y)
            line, = ax.plot(x[ok], y[ok], "-", lw=1.2, label=f"{label}, mean")
            band = ok & np.isfinite(sem)
            if band.any():
                ax.fill_between(x[band], (y - std)[band], (y + std)[band], color=line.get_color(), alpha=0.12,
                                lw=0, label="± 1 std (runs)" if first else "_nolegend_")
                ax.fill_between(x[band], (y - sem)[band], (y + sem)[band], color=line.get_color(), alpha=0.35,
                                lw=0, label="± 1 sem" if first else "_nolegend_")
                first = False
        ax.xaxis.set_major_locator(MaxNLocator(5))
        ax.set_xlabel(r"$\Delta\rho_V = \rho_V - \rho_{VC}$")
        ax.set_ylabel(ylabel)
        ax.grid(alpha=0.3)
        ax.legend(fontsize="small")
    n = col.get("n_runs")
    title = _ensemble_title(d)
    if n is not None and np.isfinite(n).any():
        title += f" (each mean over {int(np.nanmin(n))} runs)"
    fig.suptitle(title)
    return fig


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


def _bars(a: np.ndarray, b: np.ndarray, w: np.ndarray) -> np.ndarray:
    """Quadrilaterals (k, 4, 2) of widths ``w`` (data units) along the segments a -> b."""
    d = b - a
    length = np.hypot(d[:, 0], d[:, 1])
    t = np.column_stack((-d[:, 1], d[:, 0])) / np.where(length > 0, length, 1.0)[:, None] * (0.5 * w)[:, None]
    return np.stack((a + t, b + t, b - t, a - t), axis=1)


def _check_drawing_args(packing, color: str, force_scale) -> None:
    if not isinstance(packing, Packing):
        raise InputError(f"drawing needs a jamkit.Packing, got {type(packing).__name__}; load a file "
                         f"with jamkit.load_packing first.")
    if color not in COLOR_MODES:
        raise InputError(f"unknown colouring {color!r}; choose one of {', '.join(map(repr, COLOR_MODES))}.")
    if force_scale is not None and not (np.isfinite(force_scale) and force_scale > 0):
        raise InputError(f"force_scale is a reference force in K_n d_S and must be positive, got {force_scale!r}.")


def picture(packing: Packing, *, forces: bool = True, rattlers: bool = True, force_scale: float | None = None,
            color: str = "species", pressure_scale: float | None = None, angles: np.ndarray | None = None,
            legend: bool = True) -> Picture:
    """The data of :func:`draw_on_axes`'s picture of ``packing`` (same keywords): disk colours, force
    bars, legend entries and labels, in the scene's units (:class:`SceneUnits`). A movie draws its
    first frame and updates the artists with the pictures of the next ones (:func:`update_drawing`).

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
    _check_drawing_args(packing, color, force_scale)
    from matplotlib.cm import ScalarMappable
    from matplotlib.colors import Normalize

    p = packing
    units = SceneUnits.of(p)
    pos, r = p.positions, p.radii
    c = _contacts(p)
    small = r <= r.min() * (1 + 1e-9)
    small_c = big_c = None
    if color in ("species", "force"):
        # Under coloured force lines, pale disks: the lines' light (weak) end must stay visible.
        small_c, big_c = (_SMALL_COLOUR, _BIG_COLOUR) if color == "species" else (_PALE_SMALL, _PALE_BIG)
        face = np.where(small[:, None], np.array(_rgba(small_c)), np.array(_rgba(big_c)))
        mappable = None
    else:
        pd = disk_pressure(p, c) / units.kn
        vmax = pressure_scale if pressure_scale is not None else float(pd.max(initial=0.0))
        mappable = ScalarMappable(Normalize(0.0, vmax if vmax > 0 else 1.0), "viridis")
        face = mappable.to_rgba(pd)
    rat = _rattlers(p, c) if rattlers else np.zeros(p.n, bool)
    no_network = bool(rat.all())
    if no_network:
        rat = np.zeros(p.n, bool)
    face[rat] = _rgba(_RATTLER_COLOUR)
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
        bars = _bars(np.concatenate(a_pts), np.concatenate(b_pts), force_widths(f_all, ref) * units.d_s)
        bar_faces = (np.tile(_rgba(_FORCE_COLOUR), (f_all.size, 1)) if force_colors is None
                     else force_colors.to_rgba(f_all))
    marks = None
    if angles is not None:
        ang = np.asarray(angles, dtype=float)
        tips = pos + 0.9 * r[:, None] * np.column_stack((np.cos(ang), np.sin(ang)))
        marks = np.stack((pos, tips), axis=1)
    bar_face = _rgba(_FORCE_COLOUR) if force_colors is None else tuple(force_colors.to_rgba(ref))
    entries = []
    if legend:
        coloured = ~rat
        if small_c is not None and (small & coloured).any():
            entries.append((f"small, r = {r.min():g}", _rgba(small_c)))
        if big_c is not None and (~small & coloured).any():
            entries.append((f"big, r = {r.max():g}", _rgba(big_c)))
        if rat.any():
            entries.append(("rattler (outside the rigid network)", _rgba(_RATTLER_COLOUR)))
        if no_network:
            entries.append((NO_NETWORK_NOTE, None))
        if bars.shape[0]:
            entries.append(("normal force (width ∝ |f|)" if force_colors is None else
                            "normal force (width and colour ∝ |f|)", bar_face))
    scale_text = (f"|f| = {ref:.3g} $K_n d_S$, {units.note()} (widths capped at "
                  f"{FORCE_MAX_WIDTH / FORCE_REF_WIDTH:g}x)")
    return Picture(centres, 2 * r[idx], face[idx], bool(clip_images), bars, bar_faces, marks, float(ref),
                   bar_face, tuple(entries), scale_text, units, mappable)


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
        bar = PolyCollection(_bars(np.array([[x0, y]]), np.array([[x0 + length, y]]),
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


def draw_packing(packing: Packing, out: str | os.PathLike, *, forces: bool = True, rattlers: bool = True,
                 dpi: int = 150, title: str | None = None, force_scale: float | None = None,
                 color: str = "species", legend: bool = True) -> Path:
    """Draw ``packing`` into a file: disks, container, force network, wall contacts and rattlers.

    The picture is :func:`draw_on_axes`: force lines of width :func:`force_widths` relative to
    ``force_scale`` (K_n d_S; default the largest force of this packing; give the same value to
    several pictures to compare them, e.g. :func:`max_force` of the densest), a legend and a force
    scale bar; ``color``: disks by 'species' or 'pressure', or 'force' (force lines coloured by |f|
    on the same scale, with a colour bar). The default title counts contacts as
    :func:`contact_summary` does. Returns the file.

    >>> import jamkit, tempfile, pathlib
    >>> p = jamkit.Packing([[-0.45, 0], [0.45, 0]], [0.5, 0.7], boundary=jamkit.CircularWall(radius=1.3))
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     out = draw_packing(p, pathlib.Path(tmp) / "p.png")
    ...     out.read_bytes()[:4] == b"\\x89PNG"
    True
    """
    if not isinstance(packing, Packing):
        raise InputError(f"draw_packing needs a jamkit.Packing, got {type(packing).__name__}; load a "
                         f"file with jamkit.load_packing first.")
    out = Path(out)
    fig = Figure(figsize=(7.0, 7.0), dpi=dpi, layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    d = draw_on_axes(ax, packing, forces=forces, rattlers=rattlers, force_scale=force_scale, color=color,
                     legend=legend)
    if title is None:
        c = _contacts(packing)
        title = f"N = {packing.n}, ρ_V = {packing.rho_v:.4f}, μ = {packing.law.mu:g}, {contact_summary(c)}"
        if rattlers:
            title += f", rattlers = {int(_rattlers(packing, c).sum())}"
    fig.suptitle(title, fontsize="medium")  # the figure's width: the legend beside the axes leaves them narrow
    del d
    return _save(fig, out)


def _rgba(colour: str) -> tuple[float, float, float, float]:
    from matplotlib.colors import to_rgba

    return to_rgba(colour)
