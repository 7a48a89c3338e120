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
import zipfile
import zlib
from pathlib import Path

import numpy as np

from .boundary import CircularWall, boundary_from_record
from .errors import InputError
from .law import LinearContact
from .packing import Packing

__all__ = ["save_packing", "load_packing", "check_writable", "atomic_write_bytes", "atomic_write_text", "write_xyz",
           "write_lammps_data"]

FORMAT = "jamkit-packing"
FORMAT_VERSION = 1


def _exists(p: Path) -> bool:
    try:
        return p.exists()
    except OSError:  # a name too long for the file system cannot exist
        return False


def _nearest_existing(path: Path) -> Path:
    p = path
    while not _exists(p) and p != p.parent:
        p = p.parent
    return p


def check_writable(path: str | os.PathLike, *, directory: bool = False) -> Path:
    """Check, without creating anything, that ``path`` can be written: as a file, or (``directory``) as
    a directory to be created or filled. Raises :class:`InputError` with the reason; returns the Path.

    Checked: every name fits the file system's name limit, no existing file stands where a directory is
    needed (or a directory where the file goes), and the nearest existing ancestor is a directory this
    process may write into. (A file system can still refuse later, e.g. when full; writers report that
    too.)
    """
    path = Path(path)
    name = repr(str(path))
    if str(path) in ("", "."):
        raise InputError("the output path is empty; give a file or directory name.")
    if "\x00" in str(path):
        raise InputError(f"output path {name} contains a NUL character.")
    base = _nearest_existing(path.absolute())
    try:
        name_max = os.pathconf(base if base.is_dir() else base.parent, "PC_NAME_MAX")
    except (OSError, ValueError, AttributeError):
        name_max = 255
    long = [part for part in path.parts if len(os.fsencode(part)) > name_max]
    if long:
        raise InputError(f"cannot write {name}: the name {long[0][:40]!r}... is longer than the {name_max} "
                         "bytes the file system allows.")
    if path.exists():
        if directory and not path.is_dir():
            raise InputError(f"output {name} exists and is not a directory; choose another path.")
        if not directory and path.is_dir():
            raise InputError(f"output {name} is a directory; give the name of a file (in it or elsewhere).")
    if not base.is_dir() and base != path.absolute():
        raise InputError(f"cannot write {name}: {str(base)!r} is a file, not a directory.")
    target = path if path.exists() else base
    if not os.access(target, os.W_OK | (os.X_OK if target.is_dir() else 0)):
        raise InputError(f"cannot write {name}: no write permission in {str(target)!r}.")
    return path


def _make_parents(path: Path) -> list[Path]:
    """Create the missing parent directories of ``path``; return those created (outermost first)."""
    missing = []
    p = path.parent
    while not p.exists() and p != p.parent:
        missing.append(p)
        p = p.parent
    for d in reversed(missing):
        d.mkdir()
    return list(reversed(missing))


def atomic_write_bytes(path: str | os.PathLike, data: bytes) -> None:
    """Write ``data`` to ``path`` atomically: a temporary file in the same directory, fsync, rename.

    Missing parent directories are created. If the write fails, nothing is left behind (neither the
    temporary file nor directories this call created) and :class:`InputError` names the path and the
    system's reason.
    """
    path = Path(path)
    created: list[Path] = []
    tmp = None
    try:
        created = _make_parents(path)
        # The temporary name is bounded, so a final name near the file system's limit still works.
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name[:32]}.", suffix=".tmp", dir=path.parent)
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException as exc:
        if tmp is not None and os.path.exists(tmp):
            os.unlink(tmp)
        for d in reversed(created):
            try:
                d.rmdir()
            except OSError:
                break
        if isinstance(exc, OSError):
            raise InputError(f"cannot write {str(path)!r} ({exc.strerror or exc}).") from None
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


_ZIP_MAGIC = b"PK\x03\x04"
_NPY_MAGIC = b"\x93NUMPY"


def _sniff(path: Path) -> str:
    """What the first bytes say a file is: 'npz', 'npy', 'empty', 'text' or 'binary'."""
    with open(path, "rb") as fh:
        head = fh.read(512)
    if head.startswith(_ZIP_MAGIC):
        return "npz"
    if head.startswith(_NPY_MAGIC):
        return "npy"
    if not head:
        return "empty"
    try:
        head.decode("utf-8")
        return "text"
    except UnicodeDecodeError:
        # a multi-byte character cut at byte 512 is still text
        return "text" if _decodes_but_last(head) else "binary"


def _decodes_but_last(head: bytes) -> bool:
    for cut in (1, 2, 3):
        try:
            head[:-cut].decode("utf-8")
            return True
        except UnicodeDecodeError:
            continue
    return False


def _read_npz(path: Path) -> dict[str, np.ndarray]:
    """The arrays of an .npz file, never unpickling, with the memory they need checked first."""
    from .packing import available_memory_bytes

    name = repr(str(path))
    kind = _sniff(path)
    if kind != "npz":
        what = {"npy": "a single-array .npy file", "empty": "an empty file", "text": "a text file",
                "binary": "a binary file of another format"}[kind]
        raise InputError(f"{name} is {what}, not a readable .npz packing file; a packing file is the NumPy "
                         ".npz archive that jamkit writes (save_packing, jamkit init/relax/compress).")
    try:
        with zipfile.ZipFile(path) as zf:
            size = sum(info.file_size for info in zf.infolist())
        if size > available_memory_bytes():
            raise InputError(f"{name} would expand to {size / 2**30:.1f} GiB, more memory than is available; "
                             "it is not a packing file jamkit can load.")
        with np.load(path, allow_pickle=False) as z:
            return {k: z[k] for k in z.files}
    except InputError:
        raise
    except ValueError as exc:
        if "pickle" in str(exc):
            raise InputError(f"{name} contains pickled (object) arrays; jamkit packing files hold plain "
                             "numeric arrays only and are never unpickled, since unpickling can run code.") from None
        raise InputError(f"{name} is not a readable .npz packing file ({exc}).") from None
    except (OSError, EOFError, zipfile.BadZipFile, zlib.error, KeyError, RuntimeError, NotImplementedError) as exc:
        # truncated archives, bad CRCs, damaged deflate streams or member headers, unsupported compression
        raise InputError(f"{name} is a damaged .npz file ({type(exc).__name__}: {exc}); "
                         "write it again.") from None


def _field(data: dict, key: str, *, text: bool = False, optional: bool = False):
    """One scalar field of a packing file: a float (NaN -> None when ``optional``) or, ``text=True``, a str."""
    if key not in data:
        raise InputError(f"it lacks the field {key!r}.")
    v = data[key]
    if v.ndim != 0:
        raise InputError(f"field {key!r} must be a single value, got an array of shape {v.shape}.")
    if text:
        if v.dtype.kind != "U":
            raise InputError(f"field {key!r} must be text, got dtype {v.dtype}.")
        return str(v)
    if v.dtype.kind not in "iuf":
        raise InputError(f"field {key!r} must be a real number, got dtype {v.dtype}.")
    f = float(v)
    return None if optional and np.isnan(f) else f


def load_packing(path: str | os.PathLike) -> Packing:
    """Load a packing file written by :func:`save_packing`.

    Every malformed file (not an .npz, truncated, pickled content, a missing field, a field of the wrong
    shape or type, a packing that :class:`Packing` refuses) raises :class:`InputError` naming the file.
    Pickled arrays are never loaded.
    """
    path = Path(path)
    if not path.exists():
        raise InputError(f"packing file {str(path)!r} does not exist.")
    if not path.is_file():
        raise InputError(f"packing file {str(path)!r} is not a regular file.")
    try:
        data = _read_npz(path)
    except OSError as exc:  # unreadable: permissions, I/O errors
        raise InputError(f"cannot read packing file {str(path)!r} ({exc.strerror or exc}).") from None
    fmt = data.get("format")
    if fmt is None or fmt.ndim != 0 or fmt.dtype.kind != "U" or str(fmt) != FORMAT:
        raise InputError(f"{str(path)!r} is an .npz file but not a jamkit packing file (no 'format' field "
                         f"saying {FORMAT!r}).")
    try:
        boundary = boundary_from_record(_field(data, "boundary_kind", text=True), _field(data, "boundary_size"),
                                        _field(data, "wall_kn", optional=True), _field(data, "wall_mu", optional=True))
        law = LinearContact(**{k: _field(data, k) for k in
                               ("kn", "mu", "ks_ratio", "normal_damping", "tangential_damping")})
        for key in ("positions", "radii"):
            if key not in data:
                raise InputError(f"it lacks the field {key!r}.")
        return Packing(data["positions"], data["radii"], boundary=boundary, law=law,
                       velocities=data.get("velocities"), spins=data.get("spins"),
                       spring_pairs=data.get("spring_pairs"), spring_vectors=data.get("spring_vectors"),
                       wall_springs=data.get("wall_springs"))
    except InputError as exc:
        raise InputError(f"packing file {str(path)!r}: {exc}") from None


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
