"""Pictures: a run's (or an ensemble's) curves versus the excess volume density, and a packing with its
force network.

Figures are built on matplotlib's object API with the Agg canvas (``matplotlib.figure.Figure`` +
``FigureCanvasAgg``), so nothing here touches pyplot's global state, needs a display, or calls
``plt.show``. Files are written atomically (:func:`jamkit.io.atomic_write_bytes`); the format follows
the file suffix (png, pdf, svg, ...). Packings are drawn in the scene's own units (:class:`SceneUnits`):
lengths labelled in small-disk diameters d_S, forces reduced to f / (K_n d_S) with the packing's K_n, which
every force label states, so one geometry gives one picture whatever its stiffness.

This module holds the run curves (:func:`plot_run`, :func:`plot_ensemble`) and the packing picture as a
file (:func:`draw_packing`); a packing's picture as data is :mod:`jamkit.packing_picture`, its drawing on
axes :mod:`jamkit.packing_drawing` (both re-exported here), and the boundary's outline the boundary's own
:meth:`~jamkit.boundaries.base.Boundary.draw`.
"""

from __future__ import annotations

import io as _io
import json
import os
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.ticker import MaxNLocator

from .errors import InputError, RunDirectoryError
from .io import atomic_write_bytes
from .measure import contacts as _contacts
from .measure import rattlers as _rattlers
from .packing import Packing
from .packing_drawing import Drawing, draw_legend, draw_on_axes, update_drawing
from .packing_picture import (
    COLOR_MODES,
    FORCE_COLORMAP,
    FORCE_MAX_WIDTH,
    FORCE_REF_WIDTH,
    NO_NETWORK_NOTE,
    Picture,
    SceneUnits,
    contact_summary,
    disk_pressure,
    force_widths,
    max_force,
    picture,
)
from .runs import read_states

__all__ = ["plot_run", "plot_ensemble", "draw_packing", "draw_on_axes", "update_drawing", "picture", "Picture",
           "Drawing", "SceneUnits", "contact_summary", "draw_legend", "force_widths", "max_force", "NO_NETWORK_NOTE",
           "disk_pressure", "REQUIRED_COLUMNS", "FORCE_REF_WIDTH", "FORCE_MAX_WIDTH", "COLOR_MODES",
           "FORCE_COLORMAP"]

#: Columns :func:`plot_run` needs in ``states.csv``; ``delta_rho_v``, ``z_no_rattlers``, ``u2_mean``
#: and ``k_star`` are drawn when present.
REQUIRED_COLUMNS = ("rho_v", "p_star", "z", "u_mean")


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
    """Whether column ``a`` exists and holds a finite value."""
    return a is not None and bool(np.any(np.isfinite(a)))


def _save(fig: Figure, out: Path, dpi: float | None = None) -> Path:
    """Write ``fig`` atomically to ``out`` in the format of its suffix; InputError for an unknown one."""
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
    """The figure of :func:`plot_ensemble` for the ensemble directory ``d`` (RunDirectoryError naming what
    is missing when ensemble.csv is absent, incomplete or empty)."""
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
