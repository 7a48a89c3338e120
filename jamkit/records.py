"""Reading a run's states.csv: the file format's columns and the one reader (below the plots, the
teaching Space and the run machinery, which all read it).

``states.csv`` holds one row per static state of a compression (columns :data:`STATE_COLUMNS`, floats
written by ``repr`` so that they read back bit for bit, an empty cell for "none"); ``timings.csv`` holds
the wall-clock seconds of each state (:data:`TIMING_COLUMNS`). :mod:`jamkit.runs` writes both.
"""

from __future__ import annotations

import csv
import io as _io
import math
import os
from pathlib import Path

import numpy as np

from .errors import RunDirectoryError
from .io import check_input_file, verify_run_files

__all__ = ["STATE_COLUMNS", "TIMING_COLUMNS", "read_states", "cell_float"]

#: states.csv: one row per static state (reduced units: rho_V dimensionless, P* = P / K_n, K* = K / K_n,
#: overlaps u / D; see the README's table of columns).
STATE_COLUMNS = (
    "index", "rho_v", "delta_rho_v", "d_rho", "z", "z_no_rattlers", "n_rattlers", "n_wall_contacts",
    "n_contacts", "p_wall", "p_stress", "p_stress_branch", "p_star", "k_star", "u_mean", "u2_mean",
    "cor_du", "d2_over_r2", "d2u_over_r2", "relax_steps", "relax_residual", "relax_reason", "unjammed",
)
#: timings.csv: the state, its wall-clock seconds, and the session (0 = first, k = k-th resume) that made it.
TIMING_COLUMNS = ("index", "wall_seconds", "session")


def cell_float(text: str | None) -> float:
    """A CSV cell as a float: empty, 'None', 'null', 'nan', 'NA' and non-numeric cells are NaN.

    >>> cell_float("0.25"), math.isnan(cell_float("")), math.isnan(cell_float("converged"))
    (0.25, True, True)
    """
    if text is None:
        return math.nan
    text = text.strip()
    if text == "" or text.lower() in ("none", "null", "nan", "na"):
        return math.nan
    try:
        return float(text)
    except ValueError:
        return math.nan


def read_states(path: str | os.PathLike) -> dict[str, np.ndarray]:
    """Read a run's ``states.csv`` (``path`` is the file or its run directory) into a dict of float
    columns (each of shape (n_states,), in the units of :data:`STATE_COLUMNS`); empty, 'None' or
    non-numeric cells (e.g. ``relax_reason``) become NaN (:func:`cell_float`). A file cut mid-row (a row
    with fewer cells than the header, or no final newline) raises :class:`RunDirectoryError` naming the
    line; the packing files beside it are checked against the run's recorded digests.

    >>> import tempfile, pathlib
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     f = pathlib.Path(tmp) / "states.csv"
    ...     _ = f.write_text("rho_v,p_star\\n0.8,0\\n0.85,\\n")
    ...     cols = read_states(f)
    >>> cols["rho_v"].tolist(), bool(np.isnan(cols["p_star"][1]))
    ([0.8, 0.85], True)
    """
    path = Path(path)
    if path.is_dir():
        path = path / "states.csv"
    check_input_file(path, "states file")  # a FIFO named states.csv would block the read
    verify_run_files(path.parent)  # the packings beside it are the ones the run wrote (no record: not checked)
    try:
        with open(path, newline="", encoding="utf-8") as fh:
            text = fh.read()
        reader = csv.reader(_io.StringIO(text))
        names = next(reader, None)
        rows = list(reader)
    except OSError as exc:
        raise RunDirectoryError(f"cannot read {str(path)!r} ({exc.strerror}).") from None
    except (csv.Error, UnicodeDecodeError) as exc:
        raise RunDirectoryError(f"{str(path)!r} is not a readable CSV file ({exc}).") from None
    if not names:
        raise RunDirectoryError(f"{str(path)!r} is empty; a run writes a header line and one row per state.")
    _check_whole_lines(path, text, names, rows)
    return {name.strip(): np.array([cell_float(r[i]) for r in rows], dtype=float) for i, name in enumerate(names)}


def _check_whole_lines(path: Path, text: str, names: list[str], rows: list[list[str]]) -> None:
    """A run writes whole lines, each ending in a newline; a short row or a missing final newline means
    the file was cut (a copy interrupted, a disk full) and its last state must not be read as data."""
    for k, row in enumerate(rows, start=2):
        if len(row) != len(names):
            raise RunDirectoryError(f"{str(path)!r} line {k} has {len(row)} of {len(names)} columns: the file "
                                    "is cut or damaged; rewrite it from the run (jamkit compress --resume).")
    if not text.endswith("\n"):
        raise RunDirectoryError(f"{str(path)!r} line {len(rows) + 1} does not end in a newline: the file was "
                                "cut mid-row; rewrite it from the run (jamkit compress --resume).")
