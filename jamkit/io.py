"""Packing files, atomic writes and exports (extended XYZ for OVITO, LAMMPS data).

A packing file is a self-describing ``.npz``: positions (N, 2), radii (N,), boundary kind and size, the
wall's own K_n and mu (NaN = the disks'), the contact law's parameters and, when mu > 0, spins and the
tangential springs, so that measuring a saved packing gives the numbers of the run that made it.
"""

from __future__ import annotations

import io as _io
import json
import os
import tempfile
from pathlib import Path

import numpy as np

from .boundary import CircularWall, boundary_from_record
from .errors import InputError
from .law import LinearContact
from .packing import Packing

__all__ = ["save_packing", "load_packing", "atomic_write_bytes", "atomic_write_text", "write_xyz", "write_lammps_data"]

FORMAT = "jamkit-packing"
FORMAT_VERSION = 1


def atomic_write_bytes(path: str | os.PathLike, data: bytes) -> None:
    """Write ``data`` to ``path`` atomically: a temporary file in the same directory, fsync, rename."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def atomic_write_text(path: str | os.PathLike, text: str) -> None:
    atomic_write_bytes(path, text.encode("utf-8"))


def _version() -> str:
    from . import __version__
    return __version__


def save_packing(p: Packing, path: str | os.PathLike, *, compress: bool = True, **extra: np.ndarray) -> None:
    """Save ``p`` to a ``.npz`` packing file (atomically); ``extra`` arrays are stored alongside.
    ``compress=False`` skips zlib (15x faster for a file that is rewritten every state)."""
    buf = _io.BytesIO()
    (np.savez_compressed if compress else np.savez)(buf, **packing_arrays(p), **extra)
    atomic_write_bytes(path, buf.getvalue())


def packing_arrays(p: Packing) -> dict[str, np.ndarray]:
    """The named arrays of a packing file."""
    b, law = p.boundary, p.law
    wall_kn = b.kn if isinstance(b, CircularWall) and b.kn is not None else np.nan
    wall_mu = b.mu if isinstance(b, CircularWall) and b.mu is not None else np.nan
    arrays = dict(
        format=np.array(FORMAT), format_version=np.array(FORMAT_VERSION), jamkit_version=np.array(_version()),
        positions=p.positions, radii=p.radii,
        boundary_kind=np.array(b.kind), boundary_size=np.array(b.size),
        wall_kn=np.array(wall_kn), wall_mu=np.array(wall_mu),
        kn=np.array(law.kn), mu=np.array(law.mu), ks_ratio=np.array(law.ks_ratio),
        normal_damping=np.array(law.normal_damping), tangential_damping=np.array(law.tangential_damping),
    )
    if p.velocities is not None:
        arrays["velocities"] = p.velocities
    if law.frictional:
        arrays.update(spins=p.spins, spring_pairs=p.spring_pairs, spring_vectors=p.spring_vectors,
                      wall_springs=p.wall_springs)
    return arrays


def load_packing(path: str | os.PathLike) -> Packing:
    """Load a packing file written by :func:`save_packing`; bad files raise :class:`InputError`."""
    path = Path(path)
    if not path.is_file():
        raise InputError(f"packing file {str(path)!r} does not exist.")
    try:
        with np.load(path, allow_pickle=False) as z:
            data = {k: z[k] for k in z.files}
    except Exception as exc:  # zipfile/pickle/format errors all mean "not a packing file"
        raise InputError(f"{str(path)!r} is not a readable .npz packing file ({exc}).") from None
    if str(data.get("format", "")) != FORMAT:
        raise InputError(f"{str(path)!r} is not a jamkit packing file (no 'format' field).")
    try:
        def opt(key):
            v = float(data[key])
            return None if np.isnan(v) else v
        boundary = boundary_from_record(str(data["boundary_kind"]), float(data["boundary_size"]),
                                        opt("wall_kn"), opt("wall_mu"))
        law = LinearContact(kn=float(data["kn"]), mu=float(data["mu"]), ks_ratio=float(data["ks_ratio"]),
                            normal_damping=float(data["normal_damping"]),
                            tangential_damping=float(data["tangential_damping"]))
        return Packing(data["positions"], data["radii"], boundary=boundary, law=law,
                       velocities=data.get("velocities"), spins=data.get("spins"),
                       spring_pairs=data.get("spring_pairs"), spring_vectors=data.get("spring_vectors"),
                       wall_springs=data.get("wall_springs"))
    except KeyError as exc:
        raise InputError(f"packing file {str(path)!r} lacks the field {exc}.") from None


def write_xyz(p: Packing, path: str | os.PathLike, forces: bool = True) -> None:
    """Extended XYZ (OVITO reads it): species S/B, position (z = 0), radius, and the net contact force."""
    from .measure import contacts

    n = p.n
    f = np.zeros((n, 2))
    if forces:
        c = contacts(p)
        fi = -c.fn[:, None] * c.normal + c.ft
        np.add.at(f, c.pairs[:, 0], fi)
        np.add.at(f, c.pairs[:, 1], -fi)
    if isinstance(p.boundary, CircularWall):
        L = 2 * p.boundary.radius
        origin = f'Origin="{-p.boundary.radius} {-p.boundary.radius} -0.5" pbc="F F F"'
    else:
        L = p.boundary.side
        origin = 'Origin="0 0 -0.5" pbc="T T F"'
    small = p.radii.min()
    lines = [str(n), f'Lattice="{L} 0 0 0 {L} 0 0 0 1" {origin} '
             f'Properties=species:S:1:pos:R:3:radius:R:1:force:R:2 boundary="{p.boundary.kind}"']
    for k in range(n):
        s = "S" if p.radii[k] <= small * (1 + 1e-9) else "B"
        lines.append(f"{s} {p.positions[k, 0]:.12g} {p.positions[k, 1]:.12g} 0 {p.radii[k]:.12g} "
                     f"{f[k, 0]:.12g} {f[k, 1]:.12g}")
    atomic_write_text(path, "\n".join(lines) + "\n")


def write_lammps_data(p: Packing, path: str | os.PathLike) -> None:
    """LAMMPS data file, ``atom_style sphere`` (id type diameter density x y z); 2D, z in [-0.5, 0.5]."""
    if isinstance(p.boundary, CircularWall):
        lo, hi = -p.boundary.radius, p.boundary.radius
    else:
        lo, hi = 0.0, p.boundary.side
    small = p.radii.min()
    # LAMMPS "density" for 2D spheres with atom_style sphere is mass per area when `dimension 2`.
    lines = ["LAMMPS data file written by jamkit " + _version(), "", f"{p.n} atoms", "2 atom types", "",
             f"{lo:.12g} {hi:.12g} xlo xhi", f"{lo:.12g} {hi:.12g} ylo yhi", "-0.5 0.5 zlo zhi", "", "Atoms # sphere", ""]
    for k in range(p.n):
        t = 1 if p.radii[k] <= small * (1 + 1e-9) else 2
        lines.append(f"{k + 1} {t} {2 * p.radii[k]:.12g} 1 {p.positions[k, 0]:.12g} {p.positions[k, 1]:.12g} 0")
    atomic_write_text(path, "\n".join(lines) + "\n")


def write_json(path: str | os.PathLike, obj) -> None:
    atomic_write_text(path, json.dumps(obj, indent=2, sort_keys=True, allow_nan=False, default=_json_default) + "\n")


def _json_default(o):
    if isinstance(o, (np.integer,)):
        return int(o)
    if isinstance(o, (np.floating,)):
        return float(o)
    raise TypeError(f"not JSON serialisable: {type(o)}")
