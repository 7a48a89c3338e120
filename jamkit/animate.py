"""Movies of a compression: one frame per saved state, on one force scale for the whole movie.

Each frame is :func:`jamkit.plot.draw_on_axes` of a packing, with the *same* reference force (and the
same colour range when disks are coloured by pressure) in every frame, taken from the densest frame
unless given: a line twice as thick carries twice the force, in any two frames, so a frame near
jamming (P* ~ 1e-4) shows thin lines and a dense one thick lines. The axis range is fixed by the
largest container, so the wall is seen moving in. Beside the packing, optionally, the run's P* and Z
curves with a marker at the frame's state.

Files: ``.gif`` through pillow (matplotlib's PillowWriter), ``.mp4`` through ffmpeg when it is on the
PATH, ``.html`` (a self-contained page with a player, matplotlib's HTMLWriter; needs nothing else). The
file is written to a temporary name and renamed when complete. Lengths in d_S, forces in K_n d_S.
"""

from __future__ import annotations

import os
import re
import tempfile
from pathlib import Path
from typing import NamedTuple, Sequence

import numpy as np
from matplotlib import animation
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from .errors import InputError, RunDirectoryError
from .io import load_packing
from .packing import Packing
from .plot import COLOR_MODES, disk_pressure, draw_on_axes, max_force
from .runs import read_states

__all__ = ["Curves", "MOVIE_SUFFIXES", "animate_packings", "animate_run", "movie_scales"]

#: File types a movie can be written to.
MOVIE_SUFFIXES = (".gif", ".mp4", ".html")


class Curves(NamedTuple):
    """Curves drawn beside the packing: ``x`` (Δρ_V or ρ_V, with its axis label ``xlabel``),
    ``p_star`` and ``z`` of every state, and ``frame_x``, the x of each frame (the moving marker)."""

    x: np.ndarray
    p_star: np.ndarray
    z: np.ndarray
    frame_x: np.ndarray
    xlabel: str = r"$\Delta\rho_V$"


class MovieScales(NamedTuple):
    """The scales fixed for a whole movie: ``force`` (K_n d_S, drawn FORCE_REF_WIDTH wide),
    ``pressure`` (K_n, top of the colour range) and ``limits`` (lo, hi) of both axes in d_S."""

    force: float
    pressure: float
    limits: tuple


def movie_scales(packings: Sequence[Packing]) -> MovieScales:
    """Reference force and disk-pressure range of the densest packing (largest ρ_V), and axis limits
    holding the largest container: chosen once, used for every frame.

    >>> import jamkit
    >>> w = jamkit.CircularWall(radius=2.0)
    >>> a = jamkit.Packing([[-0.45, 0], [0.45, 0]], [0.5, 0.5], boundary=w)
    >>> b = jamkit.Packing([[-0.4, 0], [0.4, 0]], [0.5, 0.5], boundary=w.scaled(0.9))
    >>> s = movie_scales([a, b]); round(s.force, 6), s.limits
    (0.2, (-2.0, 2.0))
    """
    if not packings:
        raise InputError("a movie needs at least one packing.")
    densest = max(packings, key=lambda p: p.rho_v)
    f = max_force(densest)
    if f <= 0:  # nothing carries force even at the densest state: any positive scale draws nothing
        f = max((max_force(p) for p in packings), default=0.0) or 1.0
    pressure = float(disk_pressure(densest).max(initial=0.0)) or 1.0
    lo = min(p.boundary.cell().lo for p in packings)
    hi = max(p.boundary.cell().hi for p in packings)
    return MovieScales(float(f), pressure, (float(lo), float(hi)))


def _writer(out: Path, fps: float):
    suffix = out.suffix.lower()
    if suffix == ".gif":
        if not animation.writers.is_available("pillow"):
            raise InputError("writing a GIF needs pillow (pip install pillow); or write .html instead.")
        return animation.PillowWriter(fps=fps)
    if suffix == ".mp4":
        if not animation.writers.is_available("ffmpeg"):
            raise InputError("writing an MP4 needs ffmpeg on the PATH (e.g. apt-get install ffmpeg, or conda "
                             "install ffmpeg); or write .gif or .html instead.")
        return animation.FFMpegWriter(fps=fps)
    if suffix == ".html":
        return animation.HTMLWriter(fps=fps, embed_frames=True)
    raise InputError(f"cannot write a movie to {str(out)!r}: use one of {', '.join(MOVIE_SUFFIXES)}.")


def animate_packings(packings: Sequence[Packing], out: str | os.PathLike, *, fps: float = 4.0,
                     color: str = "species", force_scale: float | None = None,
                     curves: Curves | None = None, titles: Sequence[str] | None = None, dpi: int = 80,
                     progress: bool = True) -> Path:
    """Write a movie with one frame per packing; return the file.

    ``force_scale`` (K_n d_S) is the reference force of every frame (default: :func:`movie_scales`,
    the largest force of the densest packing); ``color`` 'species' or 'pressure' (one colour range
    for the movie, from the densest packing); ``curves`` draws P* and Z beside the packing with a
    marker at each frame's state; ``titles`` one per frame (default ρ_V and P*). A progress bar
    (tqdm) is shown when ``progress``.

    >>> import jamkit, tempfile, pathlib
    >>> w = jamkit.CircularWall(radius=2.0)
    >>> frames = [jamkit.Packing([[-0.45, 0], [0.45, 0]], [0.5, 0.7], boundary=w.scaled(f)) for f in (1, 0.95)]
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     out = animate_packings(frames, pathlib.Path(tmp) / "m.gif", progress=False)
    ...     out.read_bytes()[:3]
    b'GIF'
    """
    packings = list(packings)
    if not packings or not all(isinstance(p, Packing) for p in packings):
        raise InputError("animate_packings needs a non-empty sequence of jamkit.Packing objects.")
    if color not in COLOR_MODES:
        raise InputError(f"unknown colouring {color!r}; choose one of {', '.join(map(repr, COLOR_MODES))}.")
    if not (np.isfinite(fps) and fps > 0):
        raise InputError(f"fps must be a positive number of frames per second, got {fps!r}.")
    if titles is not None and len(titles) != len(packings):
        raise InputError(f"got {len(titles)} titles for {len(packings)} frames.")
    if curves is not None and len(curves.frame_x) != len(packings):
        raise InputError(f"curves.frame_x has {len(curves.frame_x)} entries for {len(packings)} frames.")
    out = Path(out)
    writer = _writer(out, fps)
    scales = movie_scales(packings)
    force = scales.force if force_scale is None else float(force_scale)
    if curves is None:
        fig = Figure(figsize=(6.0, 6.4), dpi=dpi, layout="constrained")
        ax = fig.add_subplot()
        ax_p = ax_z = None
    else:
        fig = Figure(figsize=(10.0, 6.0), dpi=dpi, layout="constrained")
        grid = fig.add_gridspec(2, 2, width_ratios=(1.6, 1.0))
        ax = fig.add_subplot(grid[:, 0])
        ax_p, ax_z = fig.add_subplot(grid[0, 1]), fig.add_subplot(grid[1, 1])
        ok = np.isfinite(curves.x)
        ax_p.plot(curves.x[ok], curves.p_star[ok], "k.-", lw=1, ms=3)
        ax_p.set_ylabel(r"$P^* = P / K_n$")
        ax_z.plot(curves.x[ok], curves.z[ok], "k.-", lw=1, ms=3)
        ax_z.set(xlabel=curves.xlabel, ylabel=r"$Z$")
        for a in (ax_p, ax_z):
            a.grid(alpha=0.3)
        fx = np.asarray(curves.frame_x, dtype=float)
        marker_p, = ax_p.plot([], [], "o", color="tab:red", ms=8)
        marker_z, = ax_z.plot([], [], "o", color="tab:red", ms=8)
    FigureCanvasAgg(fig)
    from tqdm.auto import tqdm

    out.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{out.stem}.", suffix=out.suffix, dir=out.parent)
    os.close(fd)
    try:
        with writer.saving(fig, tmp, dpi=dpi):
            for k, p in enumerate(tqdm(packings, desc="frames", unit="frame", disable=not progress)):
                ax.clear()
                draw_on_axes(ax, p, force_scale=force, color=color, pressure_scale=scales.pressure,
                             limits=scales.limits, colorbar=(k == 0))
                if titles is not None:
                    ax.set_title(titles[k], fontsize="medium")
                else:
                    from .measure import measure

                    ax.set_title(f"ρ_V = {p.rho_v:.4f}, P* = {measure(p)['p_star']:.2e}", fontsize="medium")
                if curves is not None:
                    i = int(np.nanargmin(np.abs(curves.x - fx[k]))) if np.isfinite(fx[k]) else None
                    if i is not None:
                        marker_p.set_data([curves.x[i]], [curves.p_star[i]])
                        marker_z.set_data([curves.x[i]], [curves.z[i]])
                writer.grab_frame()
        os.replace(tmp, out)
    finally:
        if os.path.exists(tmp):
            os.remove(tmp)
        frames_dir = Path(tmp).with_suffix("").parent / (Path(tmp).stem + "_frames")
        if frames_dir.is_dir():  # HTMLWriter's scratch directory (empty when frames are embedded)
            for f in frames_dir.iterdir():
                f.unlink()
            frames_dir.rmdir()
    return out


_STATE_FILE = re.compile(r"state_(\d+)\.npz$")


def animate_run(rundir: str | os.PathLike, out: str | os.PathLike | None = None, *, fps: float = 4.0,
                every: int = 1, color: str = "species", force_scale: float | None = None, dpi: int = 80,
                progress: bool = True) -> Path:
    """A movie of a run directory (:mod:`jamkit.runs`): one frame per saved state (every ``every``-th),
    beside the run's P*(Δρ_V) and Z(Δρ_V) curves from ``states.csv``; default ``out`` rundir/run.gif.

    The saved states are ``packings/state_XXXXX.npz`` (one every ``save_every`` states of the run).
    Raises :class:`~jamkit.errors.RunDirectoryError` when the directory holds none.
    """
    rundir = Path(rundir)
    if isinstance(every, bool) or not isinstance(every, int) or every < 1:
        raise InputError(f"every must be a positive integer (use every K-th saved state), got {every!r}.")
    if not rundir.is_dir():
        raise RunDirectoryError(f"run directory {str(rundir)!r} does not exist; pass a directory 'jamkit run' wrote.")
    files = sorted((int(m.group(1)), f) for f in (rundir / "packings").glob("state_*.npz")
                   if (m := _STATE_FILE.search(f.name)))
    if not files:
        raise RunDirectoryError(f"{str(rundir)!r} holds no saved states (packings/state_XXXXX.npz); is it a "
                                f"jamkit run directory, and has the run recorded a state yet?")
    files = files[::every]
    packings = [load_packing(f) for _, f in files]
    curves = None
    states = rundir / "states.csv"
    if states.is_file():
        cols = read_states(states)
        if all(k in cols for k in ("index", "rho_v", "p_star", "z")) and cols["index"].size:
            use_delta = "delta_rho_v" in cols and np.any(np.isfinite(cols["delta_rho_v"]))
            x = cols["delta_rho_v"] if use_delta else cols["rho_v"]
            row = {int(i): k for k, i in enumerate(cols["index"]) if np.isfinite(i)}
            fx = np.array([x[row[i]] if i in row else np.nan for i, _ in files])
            curves = Curves(x, cols["p_star"], cols["z"], fx,
                            r"$\Delta\rho_V = \rho_V - \rho_{VC}$" if use_delta else r"$\rho_V$")
    return animate_packings(packings, rundir / "run.gif" if out is None else out, fps=fps, color=color,
                            force_scale=force_scale, curves=curves, dpi=dpi, progress=progress)
