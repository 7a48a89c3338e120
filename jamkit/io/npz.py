"""Packing files: the self-describing ``.npz`` that holds a packing losslessly.

A packing file holds positions (N, 2) in d_S, radii (N,) in d_S, the boundary's kind and size, the
wall's own K_n and mu (NaN = the disks'), the contact law's parameters and, when mu > 0, spins and the
tangential springs, so that measuring a saved packing gives the numbers of the run that made it. It is
read without ever unpickling, and its expanded size is checked against the available memory first.
"""

from __future__ import annotations

import hashlib
import io as _io
import os
import zipfile
import zlib
from pathlib import Path

import numpy as np

from .._version import __version__
from ..boundary import boundary_from_record
from ..errors import InputError
from ..law import LinearContact
from ..packing import Packing
from .files import atomic_write_bytes

__all__ = ["FORMAT", "FORMAT_VERSION", "NPZ_ZLIB_LEVEL", "save_packing", "save_packing_digest", "savez_deflated",
           "packing_arrays", "packing_file_bytes", "read_npz_packing"]


FORMAT = "jamkit-packing"
FORMAT_VERSION = 1


#: zlib level of compressed packing files. Level 1 writes an N = 2000 frictional packing in 3.0 ms
#: against 4.7 ms for numpy's savez_compressed (level 6), for a file 2 % larger (108 against 106 KiB);
#: a compression run writes one per state. Any .npz reader (np.load) reads either.
NPZ_ZLIB_LEVEL = 1


def save_packing(p: Packing, path: str | os.PathLike, *, compress: bool = True, **extra: np.ndarray) -> None:
    """Save ``p`` to a ``.npz`` packing file (atomically, fsynced); ``extra`` arrays are stored alongside.
    ``compress=False`` skips zlib (15x faster for a file that is rewritten every state)."""
    atomic_write_bytes(path, packing_file_bytes(p, compress=compress, **extra))


def save_packing_digest(p: Packing, path: str | os.PathLike, *, compress: bool = True, **extra: np.ndarray) -> str:
    """:func:`save_packing`, returning the sha256 (hex) of the bytes written (a run directory's record)."""
    data = packing_file_bytes(p, compress=compress, **extra)
    atomic_write_bytes(path, data)
    return hashlib.sha256(data).hexdigest()


def packing_file_bytes(p: Packing, *, compress: bool = True, **extra: np.ndarray) -> bytes:
    """The bytes of the ``.npz`` packing file of ``p`` (with ``extra`` arrays) that :func:`save_packing`
    writes: deflated at :data:`NPZ_ZLIB_LEVEL`, or stored as :func:`numpy.savez` does (``compress=False``)."""
    buf = _io.BytesIO()
    (savez_deflated if compress else np.savez)(buf, **packing_arrays(p), **extra)
    return buf.getvalue()


def savez_deflated(file, **arrays: np.ndarray) -> None:
    """np.savez's layout (one NAME.npy member per array) with every member deflated at NPZ_ZLIB_LEVEL."""
    with zipfile.ZipFile(file, "w", compression=zipfile.ZIP_DEFLATED, compresslevel=NPZ_ZLIB_LEVEL) as z:
        for name, value in arrays.items():
            with z.open(f"{name}.npy", "w", force_zip64=True) as member:
                np.lib.format.write_array(member, np.asanyarray(value), allow_pickle=False)


def packing_arrays(p: Packing) -> dict[str, np.ndarray]:
    """The named arrays of a packing file."""
    b, law = p.boundary.record(), p.law
    arrays = dict(
        format=np.array(FORMAT), format_version=np.array(FORMAT_VERSION), jamkit_version=np.array(__version__),
        positions=p.positions, radii=p.radii,
        boundary_kind=np.array(b["kind"]), boundary_size=np.array(b["size"]),
        wall_kn=np.array(np.nan if b["kn"] is None else b["kn"]),
        wall_mu=np.array(np.nan if b["mu"] is None else b["mu"]),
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
    from ..packing import available_memory_bytes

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


def read_npz_packing(path: str | os.PathLike) -> Packing:
    """The packing in a jamkit ``.npz`` packing file (:func:`save_packing`); every malformed file raises
    :class:`InputError` naming it (see :func:`jamkit.io.load_packing`)."""
    path = Path(path)
    try:
        data = _read_npz(path)
    except OSError as exc:  # unreadable: permissions, I/O errors
        raise InputError(f"cannot read packing file {str(path)!r} ({exc.strerror or exc}).") from None
    fmt = data.get("format")
    if fmt is None or fmt.ndim != 0 or fmt.dtype.kind != "U" or str(fmt) != FORMAT:
        raise InputError(f"{str(path)!r} is an .npz file but not a jamkit packing file (no 'format' field "
                         f"saying {FORMAT!r}).")
    try:
        boundary = boundary_from_record({
            "kind": _field(data, "boundary_kind", text=True), "size": _field(data, "boundary_size"),
            "kn": _field(data, "wall_kn", optional=True), "mu": _field(data, "wall_mu", optional=True)})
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
