"""Movies of a compression: one frame per saved state, on one force scale for the whole movie.

Each frame is :func:`jamkit.plot.draw_on_axes` of a packing, with the *same* reference force (and the
same colour range when disks are coloured by pressure) in every frame, taken from the densest frame
unless given: a line twice as thick carries twice the force, in any two frames, so a frame near
jamming (P* ~ 1e-4) shows thin lines and a dense one thick lines. The axis range is fixed by the
largest container, so the wall is seen moving in. Beside the packing, optionally, the run's P* and Z
curves with a marker at the frame's state.

Files: ``.gif`` through pillow (matplotlib's PillowWriter), ``.mp4`` through ffmpeg when it is on the
PATH, ``.html`` (a self-contained page with a player, matplotlib's HTMLWriter; needs nothing else). The
file is written to a temporary name and renamed when complete. Units are the scene's own
(:class:`jamkit.plot.SceneUnits`): lengths labelled in d_S, forces reduced to f / (K_n d_S), K_n stated.

The figure is built once (:class:`MovieFigure`) and each frame updates its artists.
"""

from __future__ import annotations

import os
import re
from pathlib import Path
from typing import NamedTuple, Sequence

import matplotlib as mpl
import numpy as np
from matplotlib import animation
from matplotlib.artist import Artist
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from .errors import InputError, RunDirectoryError
from .io import atomic_output, load_packing, verify_run_files
from .packing import Packing
from .plot import COLOR_MODES, SceneUnits, disk_pressure, draw_legend, draw_on_axes, max_force, picture, update_drawing
from .runs import read_states

__all__ = ["Curves", "MOVIE_SUFFIXES", "MovieFigure", "animate_packings", "animate_run", "movie_scales"]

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
    """The scales fixed for a whole movie, reduced (:class:`jamkit.plot.SceneUnits`): ``force`` (K_n d_S,
    drawn FORCE_REF_WIDTH wide), ``pressure`` (a disk pressure over K_n, top of the colour range) and
    ``limits`` (lo, hi) of both axes in the scene's length unit."""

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
    pressure = float(disk_pressure(densest).max(initial=0.0)) / SceneUnits.of(densest).kn or 1.0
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


#: rcParams under which ``Figure.set_layout_engine(None)`` means no layout engine.
_NO_LAYOUT = {"figure.autolayout": False, "figure.constrained_layout.use": False}


class MovieFigure:
    """The figure of a movie, built once: packing ``start`` drawn by :func:`jamkit.plot.draw_on_axes`
    (with the run's P* and Z curves beside it when ``curves`` is given), then each frame shown by
    updating those artists (:meth:`show`, :func:`jamkit.plot.update_drawing`: disk offsets and colours,
    force bars, the container, the scale label, the legend when its entries change, the title and the
    markers on the curves).

    :meth:`render` passes the frame to a writer's ``grab_frame``. The first render computes the
    layout (matplotlib's constrained layout, with room for a legend holding the entries of every
    frame), which is then kept, and stores the picture of every artist that does not change (axes,
    ticks, labels, curves, colour bar, with the legend and the scale label: one image for each distinct
    legend) as a background; each render restores it and draws the changing artists only (Agg, the
    renderer of every writer here). The pictures are those of a figure drawn from scratch
    (tests/test_animate.py compares the pixels); a frame costs a fraction of one
    (``benchmarks/animate_frame.py``). Keywords and scales as :func:`animate_packings`; ``dpi`` is the
    figure's and must be the writer's.

    >>> import jamkit
    >>> w = jamkit.CircularWall(radius=2.0)
    >>> frames = [jamkit.Packing([[-0.45, 0], [0.45, 0]], [0.5, 0.7], boundary=w.scaled(f)) for f in (1, 0.95)]
    >>> movie = MovieFigure(frames)
    >>> movie.show(1); movie.ax.get_title()
    'ρ_V = 0.2050, P* = 0.00e+00'
    """

    def __init__(self, packings: Sequence[Packing], *, color: str = "species", force_scale: float | None = None,
                 curves: Curves | None = None, titles: Sequence[str] | None = None, dpi: int = 80,
                 start: int = 0) -> None:
        self.packings = list(packings)
        self.scales = movie_scales(self.packings)
        self.force = self.scales.force if force_scale is None else float(force_scale)
        self.color, self.curves, self.titles = color, curves, titles
        if curves is None:
            fig = Figure(figsize=(6.0, 6.4), dpi=dpi, layout="constrained")
            self.ax = fig.add_subplot()
            self.markers = ()
        else:
            fig = Figure(figsize=(10.0, 6.0), dpi=dpi, layout="constrained")
            grid = fig.add_gridspec(2, 2, width_ratios=(1.6, 1.0))
            self.ax = fig.add_subplot(grid[:, 0])
            ax_p, ax_z = fig.add_subplot(grid[0, 1]), fig.add_subplot(grid[1, 1])
            ok = np.isfinite(curves.x)
            ax_p.plot(curves.x[ok], curves.p_star[ok], "k.-", lw=1, ms=3)
            ax_p.set_ylabel(r"$P^* = P / K_n$")
            ax_z.plot(curves.x[ok], curves.z[ok], "k.-", lw=1, ms=3)
            ax_z.set(xlabel=curves.xlabel, ylabel=r"$Z$")
            for a in (ax_p, ax_z):
                a.grid(alpha=0.3)
            # Above the axes' frame (zorder 2.5): the cursor drawn over the background image is on top anyway.
            self.markers = (ax_p.plot([], [], "o", color="tab:red", ms=8, zorder=3)[0],
                            ax_z.plot([], [], "o", color="tab:red", ms=8, zorder=3)[0])
        FigureCanvasAgg(fig)
        self.fig = fig
        self.drawing = draw_on_axes(self.ax, self.packings[start], **self._style(), limits=self.scales.limits,
                                    colorbar=True)
        self.frame = start
        self._laid_out = False
        self._title_y = None  # the title's height in axes units, fixed by the layout
        self._background = None  # the _Background artist, once laid out
        self._regions: dict = {}  # its pictures, one per legend and scale label
        self._held: list = []  # the artists hidden while the background image stands in for them
        self._label(start)

    def _style(self) -> dict:
        return dict(force_scale=self.force, color=self.color, pressure_scale=self.scales.pressure)

    def show(self, k: int) -> None:
        """Make the figure show frame ``k``."""
        if k != self.frame:
            p = self.packings[k]
            self.drawing = update_drawing(self.ax, self.drawing, p, picture(p, **self._style()))
            self.frame = k
        self._label(k)

    def render(self, grab) -> None:
        """Render the frame shown through ``grab`` (a writer's ``grab_frame``, which draws the figure)."""
        if not self._laid_out:
            self.lay_out()
        self._release()
        key = self._key()
        if key not in self._regions:
            self._regions[key] = self._render_background()
        self._background.region = self._regions[key]
        self._hold()
        # savefig sets the layout engine back with set_layout_engine(None), which these rcParams would
        # turn into a new layout of the figure with its artists hidden.
        with mpl.rc_context(_NO_LAYOUT):
            grab()

    def _key(self) -> tuple:
        """What the background of a frame shows besides the unchanging artists: its legend and scale label."""
        return self.drawing.picture.legend, self.drawing.picture.scale_text

    def lay_out(self) -> None:
        """Lay the figure out once (the first :meth:`render` does): constrained layout around a legend
        holding every entry of any frame, so that each frame's own legend fits in its room; then no
        layout engine (None, not 'none', which would cost savefig a second draw)."""
        entries = []
        for p in self.packings:
            entries += [e for e in picture(p, **self._style()).legend if e not in entries]
        if entries:
            if self.drawing.legend is not None:
                self.drawing.legend.remove()
            widest = draw_legend(self.ax, entries)
            self.fig.draw_without_rendering()
            widest.remove()
            own = self.drawing.picture.legend
            self.drawing = self.drawing._replace(legend=draw_legend(self.ax, own) if own else None)
        else:
            self.fig.draw_without_rendering()
        with mpl.rc_context(_NO_LAYOUT):
            self.fig.set_layout_engine(None)
        # Where the layout put the title, kept: matplotlib places it from the tick labels, which the
        # background hides.
        self._title_y = float(self.ax.title.get_position()[1])
        self._label(self.frame)
        self._background = _Background()
        self.fig.add_artist(self._background)
        self._laid_out = True

    def _changing(self) -> list:
        """The artists drawn anew in every frame (the rest is in the background)."""
        d = self.drawing
        parts = [d.disks, d.forces, d.angles, d.outline, d.scale_bar, self.ax.title, *self.markers]
        return [a for a in parts if a is not None]

    def _hold(self) -> None:
        """Hide the visible artists that the background image holds, and show the image."""
        changing = {id(a) for a in self._changing()}
        self._held = [a for ax in self.fig.axes for a in ax.get_children() if id(a) not in changing and a.get_visible()]
        for a in self._held:
            a.set_visible(False)
        self._background.set_visible(True)

    def _release(self) -> None:
        """Show the artists :meth:`_hold` hid, and hide the background image."""
        for a in self._held:
            a.set_visible(True)
        self._held = []
        if self._background is not None:
            self._background.set_visible(False)

    def _render_background(self):
        """Draw everything but the changing artists once; return that picture (an Agg buffer region)."""
        changing = [a for a in self._changing() if a.get_visible()]
        for a in changing:
            a.set_visible(False)
        canvas = self.fig.canvas
        canvas.draw()
        region = canvas.copy_from_bbox(self.fig.bbox)
        for a in changing:
            a.set_visible(True)
        return region

    def _label(self, k: int) -> None:
        p = self.packings[k]
        kw = {} if self._title_y is None else {"y": self._title_y}
        if self.titles is not None:
            self.ax.set_title(self.titles[k], fontsize="medium", **kw)
        else:
            from .measure import measure

            self.ax.set_title(f"ρ_V = {p.rho_v:.4f}, P* = {measure(p)['p_star']:.2e}", fontsize="medium", **kw)
        if self.curves is not None:
            c = self.curves
            fx = float(c.frame_x[k])
            i = int(np.nanargmin(np.abs(c.x - fx))) if np.isfinite(fx) and np.isfinite(c.x).any() else None
            self.markers[0].set_data([] if i is None else [c.x[i]], [] if i is None else [c.p_star[i]])
            self.markers[1].set_data([] if i is None else [c.x[i]], [] if i is None else [c.z[i]])


class _Background(Artist):
    """A stored Agg picture of a figure's unchanging artists, put back first when the figure is drawn."""

    def __init__(self) -> None:
        super().__init__()
        self.region = None
        self.set_zorder(-10)

    def draw(self, renderer) -> None:
        if not self.get_visible() or self.region is None:
            return
        if not hasattr(renderer, "restore_region"):
            raise RuntimeError("a movie figure renders through Agg (its writers all do); got another renderer.")
        renderer.restore_region(self.region)


def animate_packings(packings: Sequence[Packing], out: str | os.PathLike, *, fps: float = 4.0,
                     color: str = "species", force_scale: float | None = None,
                     curves: Curves | None = None, titles: Sequence[str] | None = None, dpi: int = 80,
                     progress: bool = True) -> Path:
    """Write a movie with one frame per packing; return the file.

    ``force_scale`` (K_n d_S, a reduced force, :class:`jamkit.plot.SceneUnits`) is the reference force
    of every frame (default: :func:`movie_scales`, the largest force of the densest packing); ``color``
    'species' or 'pressure' (one colour range for the movie, from the densest packing); ``curves``
    draws P* and Z beside the packing with a marker at each frame's state; ``titles`` one per frame
    (default ρ_V and P*). The figure is built once (:class:`MovieFigure`). A progress bar (tqdm) is
    shown when ``progress``.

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
    given, out = out, Path(out)  # Path() drops a trailing slash, which the io layer must see
    writer = _writer(out, fps)
    movie = MovieFigure(packings, color=color, force_scale=force_scale, curves=curves, titles=titles, dpi=dpi)
    from tqdm.auto import tqdm

    # Through jamkit.io's layer: a special file or a trailing slash is refused before anything is made,
    # the movie gets the umask's mode, and a failed movie leaves nothing behind.
    with atomic_output(given, suffix=out.suffix) as tmp:
        try:
            with writer.saving(movie.fig, tmp, dpi=dpi):
                for k in tqdm(range(len(packings)), desc="frames", unit="frame", disable=not progress):
                    movie.show(k)
                    movie.render(writer.grab_frame)
        finally:
            frames_dir = tmp.parent / (tmp.stem + "_frames")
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
    Raises :class:`~jamkit.errors.RunDirectoryError` when the directory holds none, or when one is not
    the file the run wrote (:func:`jamkit.io.verify_run_files`, checked before any frame is drawn).
    """
    rundir = Path(rundir)
    if isinstance(every, bool) or not isinstance(every, int) or every < 1:
        raise InputError(f"every must be a positive integer (use every K-th saved state), got {every!r}.")
    if not rundir.is_dir():
        raise RunDirectoryError(f"run directory {str(rundir)!r} does not exist; pass a directory 'jamkit run' wrote.")
    verify_run_files(rundir)  # before any frame is loaded: every state's file is the one the run wrote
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
