"""Reading any packing file by its format (``.npz``, extended XYZ, LAMMPS data) and exporting a run
directory as one trajectory.
"""

from __future__ import annotations

import os
import stat
from pathlib import Path

from ..boundary import BOUNDARIES, Boundary
from ..errors import InputError
from ..packing import Packing
from .digests import run_states
from .files import check_input_file
from .lammps import read_lammps_data, write_lammps_dump
from .npz import read_npz_packing
from .xyz import read_xyz, write_xyz_trajectory

__all__ = ["EXPORT_FORMATS", "READ_FORMATS", "packing_format", "load_packing", "export_run"]


#: Formats that :func:`load_packing` reads, for ``format=`` and the CLI's ``--format``. ``X:circle`` and
#: ``X:periodic`` say which container a file without jamkit's record holds (see :func:`read_xyz`).
#: Text formats jamkit writes (a packing, or a run directory as a trajectory): ``jamkit export --format``.
EXPORT_FORMATS = ("xyz", "lammps")
READ_FORMATS = ("npz", *EXPORT_FORMATS, *(f"{fmt}:{kind}" for fmt in EXPORT_FORMATS for kind in BOUNDARIES))
_EXTENSIONS = {".npz": "npz", ".xyz": "xyz", ".extxyz": "xyz", ".data": "lammps", ".lmp": "lammps",
               ".lammps": "lammps"}


def packing_format(path: str | os.PathLike, format: str | None = None) -> tuple[str, str | None]:
    """``(format, container)`` of a packing file: from ``format`` (one of :data:`READ_FORMATS`) or else
    from the file itself (a zip archive is an .npz, whatever its name) and its extension; ``container``
    is ``"circle"``, ``"periodic"`` or None (from the file)."""
    if format is None:
        suffix = Path(path).suffix.lower()
        if _is_zip(path):
            return "npz", None
        if suffix not in _EXTENSIONS:
            raise InputError(f"cannot tell the format of {str(path)!r} from its extension; name it "
                             f"{', '.join(sorted(_EXTENSIONS))} or pass format= (--format) one of "
                             f"{', '.join(READ_FORMATS)}.")
        return _EXTENSIONS[suffix], None
    if format not in READ_FORMATS:
        raise InputError(f"unknown packing format {format!r}; expected one of {', '.join(READ_FORMATS)}.")
    fmt, _, container = format.partition(":")
    return fmt, container or None


def _is_zip(path: str | os.PathLike) -> bool:
    try:
        if not stat.S_ISREG(os.stat(path).st_mode):
            return False  # never open a FIFO or device to sniff it: the reader refuses it by name
        with open(path, "rb") as fh:
            return fh.read(4) == b"PK\x03\x04"
    except OSError:
        return False  # a missing file is reported by the reader



def load_packing(path: str | os.PathLike, format: str | None = None,
                 container: str | Boundary | None = None) -> Packing:
    """Load a packing file written by :func:`save_packing`, or an extended XYZ / LAMMPS data file.

    Extended XYZ (``.xyz``, ``.extxyz``) and LAMMPS data files (``.data``, ``.lmp``, ``.lammps``) are
    read by :func:`read_xyz` and :func:`read_lammps_data`; ``format`` (one of :data:`READ_FORMATS`)
    overrides the extension and ``container`` is passed on to them.

    Every malformed file (not an .npz, truncated, pickled content, a missing field, a field of the wrong
    shape or type, a packing that :class:`Packing` refuses) raises :class:`InputError` naming the file.
    Pickled arrays are never loaded.
    """
    check_input_file(path)  # before anything opens it: a FIFO would block the first read
    fmt, given = packing_format(path, format)
    if fmt == "xyz":
        return read_xyz(path, container=container or given)
    if fmt == "lammps":
        return read_lammps_data(path, container=container or given)
    return read_npz_packing(path)



def export_run(rundir: str | os.PathLike, path: str | os.PathLike, format: str = "xyz",
               forces: bool = True, *, pos_columns: int = 3) -> int:
    """Write every saved state of a run directory as one trajectory: a multi-frame extended XYZ
    (``format="xyz"``; each frame's comment carries ``state=INDEX rho_v=...``; ``pos_columns`` as in
    :func:`~jamkit.io.xyz.write_xyz`) or a LAMMPS text dump (``format="lammps"``, timestep = state index).
    Returns the number of frames."""
    if format == "lammps" and pos_columns != 3:
        raise InputError("pos_columns applies to extended XYZ only; a LAMMPS dump always has x, y and z.")
    files = run_states(rundir)
    packings = [load_packing(f) for f in files]
    index = [int(f.stem.split("_")[1]) for f in files]
    if format == "xyz":
        infos = [{"state": str(i), "rho_v": repr(p.rho_v)} for i, p in zip(index, packings)]
        return write_xyz_trajectory(packings, path, forces=forces, infos=infos, pos_columns=pos_columns)
    if format == "lammps":
        return write_lammps_dump(packings, path, timesteps=index)
    raise InputError(f"unknown trajectory format {format!r}; expected one of {', '.join(EXPORT_FORMATS)}.")

