"""A live view of a :class:`~jamkit.space.Space`: redrawn in place in a Jupyter notebook while it steps.

The figure is a ``matplotlib.figure.Figure`` on the Agg canvas (no pyplot, no display needed). In a
notebook each :meth:`LiveView.update` renders it to PNG and replaces the previous picture in the same
output cell (``IPython.display.display(..., display_id=True)`` then ``handle.update``), which works
with every notebook front end and backend. In a plain script it draws off-screen and, with
``out_dir``, writes numbered frames (``frame_00000.png``, ...) that an image viewer or
``jamkit.animate`` can show. Headless-safe: nothing here needs a display.
"""

from __future__ import annotations

import io as _io
import os
import sys
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from .errors import InputError
from .io import atomic_write_bytes
from .plot import contact_summary

__all__ = ["LiveView", "in_notebook"]


def in_notebook() -> bool:
    """True inside a Jupyter (IPython kernel) session, where pictures can be updated in place."""
    if "ipykernel" not in sys.modules:
        return False
    try:
        from IPython import get_ipython
    except ImportError:  # pragma: no cover - ipykernel always brings IPython
        return False
    shell = get_ipython()
    return shell is not None and hasattr(shell, "kernel")


class LiveView:
    """Watch ``space`` move: call :meth:`update` after stepping, or :meth:`run` to step and draw.

    ``force_scale`` (K_n d_S, a reduced force: :class:`jamkit.plot.SceneUnits`) is the reference force
    drawn FORCE_REF_WIDTH wide in every frame; by
    default the largest force of the first frame that has contacts, then kept, so that lines of later
    frames compare with earlier ones. ``out_dir`` writes every frame as a PNG (in a script; in a
    notebook too, when given). Attributes: ``fig``, ``ax``, ``frames`` (number drawn),
    ``last`` (the :class:`~jamkit.plot.Drawing` of the last frame).

    >>> import jamkit
    >>> space = jamkit.Space(jamkit.Packing([[0, 1.0]], [0.5], boundary=jamkit.CircularWall(radius=3.0)))
    >>> space.gravity = (0, -1)
    >>> view = LiveView(space)
    >>> view.run(dt=0.1, n_frames=3, steps_per_frame=5); view.frames
    3
    """

    __slots__ = ("space", "fig", "ax", "frames", "last", "_force_scale", "_out_dir", "_handle", "_notebook",
                 "_dpi")

    def __init__(self, space, *, force_scale: float | None = None, out_dir: str | os.PathLike | None = None,
                 figsize: tuple[float, float] = (6.5, 5.5), dpi: int = 80) -> None:
        from .space import Space

        if not isinstance(space, Space):
            raise InputError(f"LiveView needs a jamkit.Space, got {type(space).__name__}.")
        if force_scale is not None and not (np.isfinite(force_scale) and force_scale > 0):
            raise InputError(f"force_scale is a reference force in K_n d_S and must be positive, got {force_scale!r}.")
        self.space = space
        self.fig = Figure(figsize=figsize, dpi=dpi, layout="constrained")
        FigureCanvasAgg(self.fig)
        self.ax = self.fig.add_subplot()
        self.frames = 0
        self.last = None
        self._force_scale = force_scale
        self._out_dir = None if out_dir is None else Path(out_dir)
        self._handle = None
        self._notebook = in_notebook()
        self._dpi = dpi

    def update(self, title: str | None = None):
        """Draw the Space's current state (and show it in place in a notebook); return the Drawing.

        The default title gives the time, ρ_V and the contacts as :func:`jamkit.plot.contact_summary`
        counts them everywhere: disk-disk (``space.contacts.n_contacts``, measure's ``n_contacts``) and
        wall contacts apart."""
        s = self.space
        self.ax.clear()
        d = s.debug_draw(self.ax, force_scale=self._force_scale, legend=True)
        if self._force_scale is None and d.forces is not None:
            self._force_scale = d.force_scale  # fixed from now on: frames compare
        self.ax.set_title(title if title is not None else
                          f"t = {s.time:.2f}, ρ_V = {s.rho_v:.4f}, {contact_summary(s.contacts)}", fontsize="medium")
        self.fig.canvas.draw()
        if self._notebook or self._out_dir is not None:
            buf = _io.BytesIO()
            self.fig.savefig(buf, format="png", dpi=self._dpi)
            png = buf.getvalue()
            if self._out_dir is not None:
                atomic_write_bytes(self._out_dir / f"frame_{self.frames:05d}.png", png)
            if self._notebook:
                from IPython.display import Image, display

                if self._handle is None:
                    self._handle = display(Image(data=png), display_id=True)
                else:
                    self._handle.update(Image(data=png))
        self.frames += 1
        self.last = d
        return d

    def run(self, dt: float, n_frames: int, steps_per_frame: int = 1) -> None:
        """Step the Space ``steps_per_frame`` steps of ``dt`` between frames, ``n_frames`` times."""
        if isinstance(n_frames, bool) or not isinstance(n_frames, int) or n_frames < 1:
            raise InputError(f"n_frames must be a positive integer, got {n_frames!r}.")
        for _ in range(n_frames):
            self.space.step(dt, steps_per_frame)
            self.update()
