"""Packing files, the file-writing layer, and the text formats other tools read: extended XYZ (OVITO,
ASE) and LAMMPS data files, each read back by :func:`load_packing`, plus trajectories of a run.

One module per idea:

* :mod:`jamkit.io.files` -- the layer every output goes through (atomic writes, umask modes, refusal of
  special files and trailing slashes) and the regular-file check every input passes first;
* :mod:`jamkit.io.npz` -- the lossless ``.npz`` packing file;
* :mod:`jamkit.io.digests` -- a run directory's record of its packing files (``packings/SHA256SUMS``);
* :mod:`jamkit.io.tables` -- tables that grow by rows (a run's states.csv), appended instead of rewritten;
* :mod:`jamkit.io.text` -- what the two text formats share (jamkit's record as ``key=value`` text);
* :mod:`jamkit.io.xyz`, :mod:`jamkit.io.lammps` -- the text formats;
* :mod:`jamkit.io.formats` -- reading any of them by format, exporting a run as a trajectory.

Units as everywhere in jamkit: lengths in d_S, masses pi r^2, forces in K_n d_S.
"""

from __future__ import annotations

# Names used across jamkit but not in __all__ are re-exported with "as" (kept importable from jamkit.io).
from .digests import RUN_DIGESTS, verify_run_files
from .digests import digests_text as digests_text
from .digests import read_run_digests as read_run_digests
from .digests import run_states as run_states
from .digests import sha256_file as sha256_file
from .files import atomic_output, atomic_write_bytes, atomic_write_text, check_input_file, check_writable
from .files import new_file_mode as new_file_mode
from .files import write_json as write_json
from .formats import EXPORT_FORMATS, READ_FORMATS, export_run, load_packing, packing_format
from .lammps import read_lammps_data, write_lammps_data, write_lammps_dump
from .npz import FORMAT as FORMAT
from .npz import FORMAT_VERSION as FORMAT_VERSION
from .npz import NPZ_ZLIB_LEVEL as NPZ_ZLIB_LEVEL
from .npz import packing_arrays as packing_arrays
from .npz import save_packing
from .npz import save_packing_digest as save_packing_digest
from .npz import savez_deflated as savez_deflated
from .xyz import read_xyz, read_xyz_frames, write_xyz, write_xyz_trajectory

__all__ = ["save_packing", "load_packing", "check_writable", "check_input_file", "atomic_output", "atomic_write_bytes",
           "atomic_write_text",
           "write_xyz", "write_lammps_data", "read_xyz", "read_xyz_frames", "read_lammps_data",
           "write_xyz_trajectory", "write_lammps_dump", "export_run", "packing_format", "READ_FORMATS",
           "EXPORT_FORMATS", "RUN_DIGESTS", "verify_run_files"]
