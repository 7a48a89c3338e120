"""Pictures: a run's curves versus the excess volume density, and a packing with its force network.

Figures are built on matplotlib's object API with the Agg canvas (``matplotlib.figure.Figure`` +
``FigureCanvasAgg``), so nothing here touches pyplot's global state, needs a display, or calls
``plt.show``. Files are written atomically (:func:`jamkit.io.atomic_write_bytes`); the format follows
the file suffix (png, pdf, svg, ...). Lengths are in small-disk diameters d_S, forces in K_n d_S.
"""

from __future__ import annotations

import io as _io
import json
import os
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import EllipseCollection, LineCollection
from matplotlib.figure import Figure
from matplotlib.patches import Circle, Rectangle

from .boundary import CircularWall
from .errors import InputError, RunDirectoryError
from .io import atomic_write_bytes
from .measure import contacts as _contacts
from .measure import rattlers as _rattlers
from .packing import Packing
from .runs import read_states

__all__ = ["plot_run", "draw_packing", "REQUIRED_COLUMNS"]

#: Columns :func:`plot_run` needs in ``states.csv``; ``delta_rho_v``, ``z_no_rattlers``, ``u2_mean``
#: and ``k_star`` are drawn when present.
REQUIRED_COLUMNS = ("rho_v", "p_star", "z", "u_mean")

_SMALL_COLOUR = "#9ecae1"
_BIG_COLOUR = "#fdae6b"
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


def _periodic_images(pos: np.ndarray, r: np.ndarray, side: float) -> tuple[np.ndarray, np.ndarray]:
    """Indices and shifted centres of the periodic images of disks that cross the box edges."""
    idx, cen = [np.arange(pos.shape[0])], [pos]
    need = {0: (np.ones(pos.shape[0], bool),) * 2,
            1: (pos[:, 0] - r < 0, pos[:, 1] - r < 0),
            -1: (pos[:, 0] + r > side, pos[:, 1] + r > side)}
    for sx in (-1, 0, 1):
        for sy in (-1, 0, 1):
            if sx == 0 and sy == 0:
                continue
            k = np.flatnonzero(need[sx][0] & need[sy][1])
            if k.size:
                idx.append(k)
                cen.append(pos[k] + side * np.array([sx, sy], float))
    return np.concatenate(idx), np.vstack(cen)


def draw_packing(packing: Packing, out: str | os.PathLike, *, forces: bool = True, rattlers: bool = True,
                 dpi: int = 150, title: str | None = None) -> Path:
    """Draw ``packing``: disks, container, force network, wall contacts and rattlers; return the file.

    Small and big disks get two colours (a disk is small when its radius equals the smallest one).
    With ``forces`` each disk-disk contact is a line between the centres, of width proportional to the
    normal force K_n u (the largest force gets the width of 0.3 d_S); in a periodic box a contact
    across the edge is drawn as the minimum-image segment from each end, clipped to the box. Wall
    contacts are lines from the centre to the contact point. With ``rattlers`` the rattlers
    (:func:`jamkit.measure.rattlers`) are drawn grey. Disks crossing a periodic edge are drawn with
    their images. Collections keep N = 5000 fast.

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
    p = packing
    b = p.boundary
    circle = isinstance(b, CircularWall)
    pos, r = p.positions, p.radii
    small = r <= r.min() * (1 + 1e-9)
    face = np.where(small[:, None], np.array(_rgba(_SMALL_COLOUR)), np.array(_rgba(_BIG_COLOUR)))
    c = _contacts(p) if (forces or rattlers) else None
    n_rat = 0
    if rattlers:
        rat = _rattlers(p, c)
        n_rat = int(rat.sum())
        face[rat] = _rgba(_RATTLER_COLOUR)
    if circle:
        lo, hi = -b.radius, b.radius
        idx, centres = np.arange(p.n), pos
    else:
        lo, hi = 0.0, b.side
        idx, centres = _periodic_images(pos, r, b.side)
    if title is None:
        title = f"N = {p.n}, ρ_V = {p.rho_v:.4f}, μ = {p.law.mu:g}"
        if c is not None:
            title += f", contacts = {c.n_contacts}"
        if rattlers:
            title += f", rattlers = {n_rat}"
    fig = Figure(figsize=(7.0, 7.0), dpi=dpi, layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    margin = 0.03 * (hi - lo)
    ax.set_xlim(lo - margin, hi + margin)
    ax.set_ylim(lo - margin, hi + margin)
    ax.set_aspect("equal")
    ax.set_xlabel(r"$x$ / $d_S$")
    ax.set_ylabel(r"$y$ / $d_S$")
    ax.set_title(title, fontsize="medium")
    # Lay the empty axes out once, so that force widths can be given in points per d_S.
    fig.canvas.draw()
    clip = (Circle((0.0, 0.0), b.radius, transform=ax.transData) if circle else
            Rectangle((0.0, 0.0), b.side, b.side, transform=ax.transData))
    ppu = _points_per_data_unit(fig, ax)
    disks = EllipseCollection(2 * r[idx], 2 * r[idx], np.zeros(idx.size), units="xy", offsets=centres,
                              offset_transform=ax.transData, facecolors=face[idx], edgecolors="#404040",
                              linewidths=min(0.4, 0.02 * ppu), zorder=1)
    ax.add_collection(disks)
    if not circle:
        disks.set_clip_path(clip)  # after add_collection, which would reset it to the axes box
    if forces and c is not None:
        fmax = max(float(c.fn.max(initial=0.0)), float(c.wall_fn.max(initial=0.0)))
        if fmax > 0:
            scale = 0.3 * ppu / fmax  # points per unit force
            i, j = c.pairs[:, 0], c.pairs[:, 1]
            segs, w = [np.stack((pos[i], pos[i] + c.branch), axis=1)], [scale * c.fn]
            if not circle:
                # Across an edge the segment from i leaves the box; draw the one from j as well.
                cross = np.any(np.abs(pos[i] + c.branch - pos[j]) > 1e-9 * b.side, axis=1)
                segs.append(np.stack((pos[j[cross]], pos[j[cross]] - c.branch[cross]), axis=1))
                w.append(scale * c.fn[cross])
            if circle and c.wall_index.size:
                k = c.wall_index
                tip = pos[k] + (r[k] - 0.5 * c.wall_u)[:, None] * c.wall_normal
                segs.append(np.stack((pos[k], tip), axis=1))
                w.append(scale * c.wall_fn)
            lines = LineCollection(np.concatenate(segs), linewidths=np.concatenate(w), colors=_FORCE_COLOUR,
                                   capstyle="round", zorder=2)
            ax.add_collection(lines)
            lines.set_clip_path(clip)
    outline = (Circle((0.0, 0.0), b.radius, fill=False, lw=1.2, ec="k", zorder=3) if circle else
               Rectangle((0.0, 0.0), b.side, b.side, fill=False, lw=1.2, ec="k", ls="--", zorder=3))
    ax.add_patch(outline)
    return _save(fig, out)


def _rgba(colour: str) -> tuple[float, float, float, float]:
    from matplotlib.colors import to_rgba

    return to_rgba(colour)


def _points_per_data_unit(fig: Figure, ax) -> float:
    """Printer's points per data unit along x, from the axes box as last drawn (equal aspect applied)."""
    ax.apply_aspect()
    bbox = ax.get_position()
    x0, x1 = ax.get_xlim()
    return bbox.width * fig.get_figwidth() * 72.0 / (x1 - x0)
