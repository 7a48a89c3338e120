"""Packing files, atomic writes, and the text formats other tools read: extended XYZ (OVITO, ASE) and
LAMMPS data files, each read back by :func:`load_packing`, plus trajectories of a run.

A packing file is a self-describing ``.npz``: positions (N, 2), radii (N,), boundary kind and size, the
wall's own K_n and mu (NaN = the disks'), the contact law's parameters and, when mu > 0, spins and the
tangential springs, so that measuring a saved packing gives the numbers of the run that made it.
Units as everywhere in jamkit: lengths in d_S, masses pi r^2, forces in K_n d_S.
"""

from __future__ import annotations

import hashlib
import io as _io
import json
import os
import re
import stat
import tempfile
import zipfile
import zlib
from pathlib import Path

import numpy as np

from ._version import __version__
from .boundary import BOUNDARIES, Boundary, boundary_from_record
from .errors import InputError, RunDirectoryError
from .law import LinearContact
from .packing import Packing

__all__ = ["save_packing", "load_packing", "check_writable", "check_input_file", "atomic_write_bytes",
           "atomic_write_text",
           "write_xyz", "write_lammps_data", "read_xyz", "read_xyz_frames", "read_lammps_data",
           "write_xyz_trajectory", "write_lammps_dump", "export_run", "packing_format", "READ_FORMATS",
           "EXPORT_FORMATS", "RUN_DIGESTS", "verify_run_files"]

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
    if not directory:
        _check_file_target(path)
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


#: What a file that is not a regular file is, by its stat type (for the sentence that refuses it).
_SPECIAL_KINDS = {stat.S_IFDIR: "a directory", stat.S_IFCHR: "a character device", stat.S_IFBLK: "a block device",
                  stat.S_IFIFO: "a FIFO (named pipe)", stat.S_IFSOCK: "a socket"}


def _kind_of(mode: int) -> str:
    return _SPECIAL_KINDS.get(stat.S_IFMT(mode), "not a regular file")


def _ends_in_separator(text: str) -> bool:
    return text.endswith("/") or (os.altsep is not None and text.endswith(os.altsep)) or text.endswith(os.sep)


def _check_file_target(path: str | os.PathLike) -> None:
    """Refuse an output file path that names a directory (a trailing slash, or an existing directory) or
    an existing file that is not a regular file (a device, FIFO or socket): an atomic rename would
    replace that node with a regular file, so it is left as it is."""
    text = os.fspath(path)
    if isinstance(text, bytes):
        text = os.fsdecode(text)
    if text and _ends_in_separator(text):
        raise InputError(f"output {text!r} ends in {text[-1]!r}, which names a directory; give the name of a "
                         "file (in it or elsewhere).")
    try:
        mode = os.stat(text).st_mode
    except (OSError, ValueError):  # absent (the usual case), or unreachable: the writer says why
        return
    if stat.S_ISDIR(mode):
        raise InputError(f"output {text!r} is a directory; give the name of a file (in it or elsewhere).")
    if not stat.S_ISREG(mode):
        raise InputError(f"output {text!r} exists and is {_kind_of(mode)}, not a regular file; jamkit writes "
                         "only regular files and leaves it as it is: choose another path.")


def check_input_file(path: str | os.PathLike, what: str = "packing file") -> Path:
    """Check, before opening it, that ``path`` is an existing regular file (a symbolic link to one is
    fine); raise :class:`InputError` saying what it is otherwise. A FIFO is refused at once instead of
    blocking the reader until something writes into it, a device instead of being read for ever.

    >>> check_input_file("/dev/null")
    Traceback (most recent call last):
    ...
    jamkit.errors.InputError: packing file '/dev/null' is a character device, not a regular file; give a file.
    """
    p = Path(path)
    name = repr(os.fspath(path) if not isinstance(path, bytes) else os.fsdecode(path))
    try:
        mode = os.stat(p).st_mode
    except FileNotFoundError:
        if p.is_symlink():
            raise InputError(f"{what} {name} is a symbolic link to a file that does not exist.") from None
        raise InputError(f"{what} {name} does not exist.") from None
    except (OSError, ValueError) as exc:
        reason = getattr(exc, "strerror", None) or exc
        raise InputError(f"cannot read {what} {name} ({reason}).") from None
    if not stat.S_ISREG(mode):
        raise InputError(f"{what} {name} is {_kind_of(mode)}, not a regular file; give a file.")
    return p


def _umask() -> int:
    """The process's umask, read without changing it where the system says it (Linux's
    /proc/self/status), else by setting and restoring it."""
    try:
        with open("/proc/self/status", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError, IndexError):
        pass
    old = os.umask(0o022)
    os.umask(old)
    return old


def new_file_mode() -> int:
    """The permissions a newly created file gets, ``0o666 & ~umask`` (0o644 under umask 022), which
    :func:`atomic_write_bytes` gives its output instead of ``mkstemp``'s private 0o600.

    >>> old = os.umask(0o027); mode = new_file_mode(); _ = os.umask(old); oct(mode)
    '0o640'
    """
    return 0o666 & ~_umask()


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


def atomic_write_bytes(path: str | os.PathLike, data: bytes, *, fsync: bool = True) -> None:
    """Write ``data`` to ``path`` atomically: a temporary file in the same directory, fsync (unless
    ``fsync=False``), rename. The one file-writing layer of jamkit; its rules:

    * a path ending in a slash, an existing directory, device, FIFO or socket is refused
      (:class:`InputError`) and left as it is; only a regular file is replaced;
    * the file gets the umask's permissions (:func:`new_file_mode`, 0o644 under umask 022);
    * missing parent directories are created; if the write fails, nothing is left behind (neither the
      temporary file nor directories this call created) and :class:`InputError` names the path and
      the system's reason.

    >>> import tempfile
    >>> d = tempfile.mkdtemp()
    >>> atomic_write_bytes(os.path.join(d, "sub/"), b"x")
    Traceback (most recent call last):
    ...
    jamkit.errors.InputError: output '.../sub/' ends in '/', which names a directory; give the name of ...
    """
    _check_file_target(path)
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
            if fsync:
                os.fsync(fh.fileno())
        os.chmod(tmp, new_file_mode())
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


#: zlib level of compressed packing files. Level 1 writes an N = 2000 frictional packing in 3.0 ms
#: against 4.7 ms for numpy's savez_compressed (level 6), for a file 2 % larger (108 against 106 KiB);
#: a compression run writes one per state. Any .npz reader (np.load) reads either.
NPZ_ZLIB_LEVEL = 1


def save_packing(p: Packing, path: str | os.PathLike, *, compress: bool = True, **extra: np.ndarray) -> None:
    """Save ``p`` to a ``.npz`` packing file (atomically); ``extra`` arrays are stored alongside.
    ``compress=False`` skips zlib (15x faster for a file that is rewritten every state)."""
    save_packing_digest(p, path, compress=compress, **extra)


def save_packing_digest(p: Packing, path: str | os.PathLike, *, compress: bool = True, **extra: np.ndarray) -> str:
    """:func:`save_packing`, returning the sha256 (hex) of the bytes written (a run directory's record)."""
    buf = _io.BytesIO()
    (savez_deflated if compress else np.savez)(buf, **packing_arrays(p), **extra)
    data = buf.getvalue()
    atomic_write_bytes(path, data)
    return hashlib.sha256(data).hexdigest()


# --- the record of a run directory's packing files ---------------------------------------------------

#: The digests of a run directory's packing files: ``packings/SHA256SUMS``, one ``HEX  NAME`` line per
#: file as ``sha256sum`` writes them (``cd RUNDIR/packings && sha256sum -c SHA256SUMS`` checks them too).
#: The names are relative, so a run directory copied or moved elsewhere still verifies.
RUN_DIGESTS = "SHA256SUMS"
_DIGEST_LINE = re.compile(r"([0-9a-f]{64}) [ *](\S+)")
_STATE_NAME = re.compile(r"state_(\d+)\.npz")


def sha256_file(path: str | os.PathLike) -> str:
    """The sha256 (hex) of a file's bytes."""
    h = hashlib.sha256()
    with open(check_input_file(path, "file"), "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def digests_text(digests: dict[str, str]) -> str:
    """The text of ``packings/SHA256SUMS`` for ``{file name: sha256 hex}``, sorted by name."""
    return "".join(f"{h}  {name}\n" for name, h in sorted(digests.items()))


def read_run_digests(rundir: str | os.PathLike) -> dict[str, str] | None:
    """``{file name: sha256 hex}`` from a run directory's ``packings/SHA256SUMS``; None when the run was
    written by a jamkit that kept no digests. A damaged line raises :class:`RunDirectoryError`."""
    f = Path(rundir) / "packings" / RUN_DIGESTS
    if not os.path.lexists(f):
        return None
    check_input_file(f, "digest file")
    out = {}
    for k, line in enumerate(f.read_text(encoding="utf-8", errors="replace").splitlines(), start=1):
        m = _DIGEST_LINE.fullmatch(line.strip())
        if not m or "/" in m.group(2) or m.group(2) in ("..", "."):
            raise RunDirectoryError(f"{str(f)!r} line {k} is not a 'SHA256  NAME' line; the run's record of its "
                                    "packing files is damaged.")
        out[m.group(2)] = m.group(1)
    return out


def _what(name: str) -> str:
    m = _STATE_NAME.fullmatch(name)
    return f"state {int(m.group(1))} (packings/{name})" if m else f"packings/{name}"


def verify_run_files(rundir: str | os.PathLike, *, states_only: bool = False, allow_unrecorded: bool = False) -> None:
    """Check a run directory's packing files against the sha256 digests the run recorded when it wrote
    them (``packings/SHA256SUMS``, :data:`RUN_DIGESTS`); raise :class:`RunDirectoryError` naming the
    first state whose file is missing, differs (changed or swapped for another packing) or, unless
    ``allow_unrecorded``, is a ``state_*.npz`` the record does not know. ``states_only``: check only the
    ``state_*.npz`` files. A run directory without the record (an older jamkit's) is not checked.

    >>> import tempfile, pathlib
    >>> d = pathlib.Path(tempfile.mkdtemp())
    >>> (d / "packings").mkdir()
    >>> _ = (d / "packings" / "state_00003.npz").write_bytes(b"x")
    >>> _ = (d / "packings" / RUN_DIGESTS).write_text(64 * "0" + "  state_00003.npz\\n")
    >>> verify_run_files(d)
    Traceback (most recent call last):
    ...
    jamkit.errors.RunDirectoryError: ... state 3 (packings/state_00003.npz) is not the file the run wrote ...
    """
    d = Path(rundir)
    digests = read_run_digests(d)
    if digests is None:
        return
    for name, want in sorted(digests.items()):
        if states_only and not _STATE_NAME.fullmatch(name):
            continue
        f = d / "packings" / name
        if not os.path.lexists(f):
            raise RunDirectoryError(f"run directory {str(d)!r}: {_what(name)} is missing, though the run wrote it "
                                    "and recorded its sha256; restore it or run the compression again.")
        try:
            have = sha256_file(f)
        except InputError as exc:
            raise RunDirectoryError(f"run directory {str(d)!r}: {_what(name)}: {exc}") from None
        if have != want:
            raise RunDirectoryError(f"run directory {str(d)!r}: {_what(name)} is not the file the run wrote (its "
                                    f"sha256 differs from the one in packings/{RUN_DIGESTS}): it was changed or "
                                    "replaced; restore it or run the compression again.")
    if not allow_unrecorded:
        extra = sorted(f.name for f in (d / "packings").glob("state_*.npz") if f.name not in digests)
        if extra:
            raise RunDirectoryError(f"run directory {str(d)!r}: {_what(extra[0])} is not in the run's record "
                                    f"(packings/{RUN_DIGESTS}): the run did not write it, or is writing it now; "
                                    "remove it, or wait for the run (or resume it).")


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


# --- text formats: extended XYZ and LAMMPS data ----------------------------------------------------
#
# Both carry the same scalar record as a .npz file (the names of packing_arrays): the boundary kind and
# size, the wall's K_n and mu, and the contact law. Floats are written with repr(), the shortest text
# that reads back as the same double, so a periodic packing and a LAMMPS circle come back bit for bit.
# Not carried: spins and tangential springs. Springs belong to contacts, not to disks, and neither
# format has a place for per-contact history; the scalar measures do not depend on them (tangential
# forces are perpendicular to the branch vectors, so they drop out of the trace of the stress tensor and
# out of P), but the off-diagonal stress and a continued relaxation do: use .npz to restart a run.

#: Formats that :func:`load_packing` reads, for ``format=`` and the CLI's ``--format``. ``X:circle`` and
#: ``X:periodic`` say which container a file without jamkit's record holds (see :func:`read_xyz`).
#: Text formats jamkit writes (a packing, or a run directory as a trajectory): ``jamkit export --format``.
EXPORT_FORMATS = ("xyz", "lammps")
READ_FORMATS = ("npz", *EXPORT_FORMATS, *(f"{fmt}:{kind}" for fmt in EXPORT_FORMATS for kind in BOUNDARIES))
_EXTENSIONS = {".npz": "npz", ".xyz": "xyz", ".extxyz": "xyz", ".data": "lammps", ".lmp": "lammps",
               ".lammps": "lammps"}
_RECORD_FLOATS = ("boundary_size", "wall_kn", "wall_mu", "kn", "mu", "ks_ratio", "normal_damping",
                  "tangential_damping")
_KEY_VALUE = re.compile(r'([A-Za-z_][A-Za-z0-9_-]*)=("[^"]*"|\S+)')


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


def _record(p: Packing) -> dict[str, str]:
    """The scalar fields of a packing file as text (repr: exact round trip); unset wall values left out."""
    arrays = packing_arrays(p)
    rec = {"boundary": str(arrays["boundary_kind"])}
    for key in _RECORD_FLOATS:
        v = float(arrays[key])
        if not np.isnan(v):
            rec[key] = repr(v)
    rec["jamkit_version"] = __version__
    return rec


def _law_and_boundary(rec: dict[str, str], where: str):
    """The contact law and boundary of a text record (keys as in :func:`_record`); defaults for absent
    law fields, so a foreign file is a frictionless packing with K_n = 1."""
    def num(key, default=None):
        if key not in rec:
            return default
        try:
            return float(rec[key])
        except ValueError:
            raise InputError(f"{where}: {key}={rec[key]!r} is not a number.") from None
    default = LinearContact()
    law = LinearContact(kn=num("kn", default.kn), mu=num("mu", default.mu),
                        ks_ratio=num("ks_ratio", default.ks_ratio),
                        normal_damping=num("normal_damping", default.normal_damping),
                        tangential_damping=num("tangential_damping", default.tangential_damping))
    if "boundary_size" not in rec:
        raise InputError(f"{where}: the jamkit record has boundary={rec['boundary']} but no boundary_size.")
    boundary = boundary_from_record({"kind": rec["boundary"], "size": num("boundary_size"),
                                     "kn": num("wall_kn"), "mu": num("wall_mu")})
    return law, boundary


def _check_flat(z: np.ndarray, where: str) -> None:
    if z.size and np.any(z != z[0]):
        raise InputError(f"{where}: the z coordinates differ between disks; jamkit packings are 2D "
                         f"(all z equal), this file holds a 3D configuration.")


def _box_container(container: str | Boundary, lo: np.ndarray, length: np.ndarray, where: str):
    """Boundary and origin shift for a file without jamkit's record: ``"periodic"`` = the box itself,
    ``"circle"`` = the circle inscribed in the box, centred in it; a Boundary is used as given (positions
    in jamkit's frame, the circle centred at the origin)."""
    if isinstance(container, Boundary):
        return container, np.zeros(2)
    if not isinstance(container, str) or container not in BOUNDARIES:
        raise InputError(f"container must be {', '.join(map(repr, BOUNDARIES))} or a boundary, got {container!r}.")
    if not (np.all(length > 0) and length[0] == length[1]):
        raise InputError(f"{where}: the box is {length[0]:g} x {length[1]:g}; jamkit reads a square box as "
                         f"a periodic box or as the circle inscribed in it, so the box must be square.")
    return BOUNDARIES[container].from_cell(lo, length)


def _no_second_container(container, where: str) -> None:
    if container is not None:
        raise InputError(f"{where}: the file carries jamkit's own boundary record, so a container "
                         f"({container}) must not be given as well; drop it (or the ':{container}' of "
                         f"--format).")


def _rows(lines: list[str], start: int, count: int, ncols: int | tuple[int, ...], where: str, what: str):
    """``count`` rows of numbers from ``lines[start:]``, each with ``ncols`` columns; errors name the line."""
    allowed = (ncols,) if isinstance(ncols, int) else ncols
    rows = []
    for k in range(start, start + count):
        if k >= len(lines):
            raise InputError(f"{where}: the file ends at line {len(lines)}, but {count} {what} lines were "
                             f"announced (line {start + 1} on).")
        tokens = lines[k].split()
        if len(tokens) not in allowed:
            raise InputError(f"{where} line {k + 1}: expected {' or '.join(map(str, allowed))} columns "
                             f"({what}), found {len(tokens)}: {lines[k].strip()[:60]!r}.")
        rows.append(tokens)
    return rows


def _floats(tokens: list[str], where: str, line: int) -> list[float]:
    try:
        return [float(t) for t in tokens]
    except ValueError:
        bad = next(t for t in tokens if not _is_float(t))
        raise InputError(f"{where} line {line}: {bad!r} is not a number.") from None


def _is_float(t: str) -> bool:
    try:
        float(t)
        return True
    except ValueError:
        return False


# --- extended XYZ ----------------------------------------------------------------------------------

def _xyz_frame(p: Packing, forces: bool, info: dict[str, str] | None = None) -> str:
    from .measure import contacts

    n = p.n
    cols = ["species:S:1", "pos:R:3", "radius:R:1", "masses:R:1"]
    f = np.zeros((n, 2))
    if forces:
        c = contacts(p)
        fi = -c.fn[:, None] * c.normal + c.ft
        np.add.at(f, c.pairs[:, 0], fi)
        np.add.at(f, c.pairs[:, 1], -fi)
        cols.append("forces:R:3")  # ASE's name and shape for per-atom forces (get_forces), z = 0
    if p.velocities is not None:
        cols.append("velo:R:2")
    rec = _record(p)
    lo, hi, periodic = p.boundary.cell()
    # ASE ignores Origin, so the cell starts at 0 for every reader: positions are shifted by -lo and a
    # walled container's centre is stated (the reader shifts back).
    L, shift, pbc = hi - lo, np.array([-lo, -lo]), ("T T F" if periodic else "F F F")
    if not periodic:
        rec["wall_center"] = f'"{-lo!r} {-lo!r}"'
    pos = p.positions + shift
    header = (f'Lattice="{L!r} 0.0 0.0 0.0 {L!r} 0.0 0.0 0.0 1.0" Properties={":".join(cols)} pbc="{pbc}" '
              + " ".join(f"{k}={v}" for k, v in {**rec, **(info or {})}.items()))
    small = p.radii.min()
    masses = p.masses
    lines = [str(n), header]
    for k in range(n):
        s = "S" if p.radii[k] <= small * (1 + 1e-9) else "B"
        row = [s, repr(float(pos[k, 0])), repr(float(pos[k, 1])), "0.0", repr(float(p.radii[k])),
               repr(float(masses[k]))]
        if forces:
            row += [f"{f[k, 0]:.12g}", f"{f[k, 1]:.12g}", "0.0"]
        if p.velocities is not None:
            row += [repr(float(p.velocities[k, 0])), repr(float(p.velocities[k, 1]))]
        lines.append(" ".join(row))
    return "\n".join(lines) + "\n"


def write_xyz(p: Packing, path: str | os.PathLike, forces: bool = True) -> None:
    """Extended XYZ (OVITO, ASE), one frame; :func:`read_xyz` reads it back.

    Columns: ``species`` S (small) / B (big) — labels, not sulphur and boron: the ``masses`` column
    (m = pi r^2, areal density 1) is what ASE's ``Atoms.get_masses()`` returns — ``pos`` (z = 0),
    ``radius``, ``forces`` (net disk-disk contact force, units K_n d_S, three columns with z = 0: ASE's
    ``Atoms.get_forces()``; with ``forces=True``) and ``velo``
    (d_S per time unit, when the packing has velocities). The comment line holds the cell
    (``Lattice``; a circle's cell is its bounding square, from 0), ``pbc`` and jamkit's record:
    ``boundary``, ``boundary_size`` (R or L), ``wall_center`` (circle: the wall's centre in the file's
    frame, (R, R)), ``wall_kn``, ``wall_mu``, ``kn``, ``mu``, ``ks_ratio``, the damping coefficients
    and ``jamkit_version``. Tangential springs and spins are not written (see the module notes).

    >>> import os, tempfile, jamkit
    >>> p = jamkit.Packing([[0.0, 0.0], [0.9, 0.0]], [0.5, 0.7], boundary=jamkit.CircularWall(radius=3.0))
    >>> path = os.path.join(tempfile.mkdtemp(), "p.xyz")
    >>> jamkit.io.write_xyz(p, path)
    >>> q = jamkit.load_packing(path)
    >>> q.boundary, bool(abs(q.positions - p.positions).max() <= 6 * 2.3e-16)
    (CircularWall(radius=3.0, kn=None, mu=None), True)
    """
    atomic_write_text(path, _xyz_frame(p, forces))


def write_xyz_trajectory(packings, path: str | os.PathLike, forces: bool = True,
                         infos: list[dict[str, str]] | None = None) -> int:
    """A multi-frame extended XYZ file (OVITO's trajectory, ASE ``read(path, index=":")``), one frame
    per packing in order, each as :func:`write_xyz` writes it plus the ``infos`` key-values; returns the
    number of frames."""
    frames = [_xyz_frame(p, forces, infos[k] if infos else None) for k, p in enumerate(packings)]
    if not frames:
        raise InputError("a trajectory needs at least one packing.")
    atomic_write_text(path, "".join(frames))
    return len(frames)


def run_states(rundir: str | os.PathLike) -> list[Path]:
    """The packing files ``packings/state_*.npz`` of a run directory, in state order, each checked
    against the run's record of them (:func:`verify_run_files`)."""
    d = Path(rundir)
    files = sorted((d / "packings").glob("state_*.npz"))
    if not files:
        raise InputError(f"{str(d)!r} holds no packings/state_*.npz; is it a run directory of "
                         f"`jamkit compress`?")
    verify_run_files(d)
    return files


def export_run(rundir: str | os.PathLike, path: str | os.PathLike, format: str = "xyz",
               forces: bool = True) -> int:
    """Write every saved state of a run directory as one trajectory: a multi-frame extended XYZ
    (``format="xyz"``; each frame's comment carries ``state=INDEX rho_v=...``) or a LAMMPS text dump
    (``format="lammps"``, timestep = state index). Returns the number of frames."""
    files = run_states(rundir)
    packings = [load_packing(f) for f in files]
    index = [int(f.stem.split("_")[1]) for f in files]
    if format == "xyz":
        infos = [{"state": str(i), "rho_v": repr(p.rho_v)} for i, p in zip(index, packings)]
        return write_xyz_trajectory(packings, path, forces=forces, infos=infos)
    if format == "lammps":
        return write_lammps_dump(packings, path, timesteps=index)
    raise InputError(f"unknown trajectory format {format!r}; expected one of {', '.join(EXPORT_FORMATS)}.")


def _xyz_frames(path: Path, container) -> list[Packing]:
    lines = path.read_text(encoding="utf-8", errors="replace").splitlines()
    while lines and not lines[-1].strip():
        lines.pop()
    frames, k, where = [], 0, str(path)
    while k < len(lines):
        try:
            n = int(lines[k].strip())
        except ValueError:
            raise InputError(f"{where} line {k + 1}: expected the number of disks of a frame, found "
                             f"{lines[k].strip()[:60]!r}.") from None
        if n <= 0 or k + 1 >= len(lines):
            raise InputError(f"{where} line {k + 1}: a frame needs a positive disk count and a comment line.")
        frames.append(_xyz_parse_frame(lines, k, n, where, container))
        k += n + 2
    if not frames:
        raise InputError(f"{where} is empty.")
    return frames


def _xyz_properties(spec: str, where: str, line: int) -> dict[str, tuple[int, int, str]]:
    """``name -> (first column, number of columns, type)`` from a Properties string."""
    parts = spec.split(":")
    if len(parts) % 3:
        raise InputError(f"{where} line {line}: Properties={spec!r} is not a list of name:type:columns.")
    cols, at = {}, 0
    for name, kind, count in zip(parts[::3], parts[1::3], parts[2::3]):
        if kind not in ("S", "R", "I", "L") or not count.isdigit():
            raise InputError(f"{where} line {line}: Properties entry {name}:{kind}:{count} is not "
                             f"name:S|R|I|L:columns.")
        cols[name.lower()] = (at, int(count), kind)
        at += int(count)
    return cols


def _xyz_parse_frame(lines: list[str], k: int, n: int, where: str, container) -> Packing:
    info = {m.group(1).lower(): m.group(2).strip('"') for m in _KEY_VALUE.finditer(lines[k + 1])}
    props = _xyz_properties(info.get("properties", "species:S:1:pos:R:3"), where, k + 2)
    if "pos" not in props or props["pos"][1] < 2:
        raise InputError(f"{where} line {k + 2}: the Properties have no pos column with x and y.")
    if "radius" not in props:
        raise InputError(f"{where} line {k + 2}: the Properties have no radius column; jamkit needs "
                         f"each disk's radius (Properties=...:radius:R:1).")
    width = sum(c for _, c, _ in props.values())
    rows = _rows(lines, k + 2, n, width, where, "disk")

    def column(name, ncol):
        at = props[name][0]
        out = []
        for r, toks in enumerate(rows):
            out.append(_floats(toks[at:at + ncol], where, k + 3 + r))
        return np.array(out, dtype=float)

    pos = column("pos", props["pos"][1])
    radii = column("radius", 1)[:, 0]
    if pos.shape[1] == 3:
        _check_flat(pos[:, 2], where)
    velocities = column("velo", 2) if "velo" in props and props["velo"][1] >= 2 else None
    try:
        lattice = np.array([float(x) for x in info["lattice"].split()]) if "lattice" in info else None
    except ValueError:
        raise InputError(f"{where} line {k + 2}: Lattice={info['lattice']!r} is not 9 numbers.") from None
    if lattice is not None and (lattice.size != 9 or np.any(lattice[[1, 2, 3, 5]] != 0)):
        raise InputError(f"{where} line {k + 2}: jamkit reads an axis-aligned cell (Lattice=\"Lx 0 0 0 Ly 0 "
                         f"0 0 Lz\"), not {info['lattice']!r}.")
    if "boundary" in info:  # jamkit's record
        _no_second_container(container, f"{where} line {k + 2}")
        law, boundary = _law_and_boundary(info, f"{where} line {k + 2}")
        try:  # a walled container's centre in the file's frame (absent for a periodic box: no shift)
            shift = np.array([float(x) for x in info.get("wall_center", "0 0").split()])
        except ValueError:
            shift = np.zeros(0)
        if shift.size != 2:
            raise InputError(f"{where} line {k + 2}: wall_center={info['wall_center']!r} is not two numbers.")
    else:
        law = LinearContact()
        if container is None:
            if info.get("pbc", "F F F").split()[:2] == ["T", "T"]:
                container = "periodic"
            else:
                raise InputError(f"{where} line {k + 2}: no jamkit record and no periodic cell (pbc); say "
                                 f"which container the disks are in: --format xyz:circle (the circle "
                                 f"inscribed in the Lattice cell) or xyz:periodic, or container= a boundary.")
        if lattice is None and not isinstance(container, Boundary):
            raise InputError(f"{where} line {k + 2}: no Lattice cell to take the {container} container from.")
        origin = np.array([float(x) for x in info.get("origin", "0 0 0").split()][:2]) if lattice is not None \
            else np.zeros(2)
        length = lattice[[0, 4]] if lattice is not None else np.zeros(2)
        boundary, shift = _box_container(container, origin, length, f"{where} line {k + 2}")
    try:
        return Packing(pos[:, :2] - shift, radii, boundary=boundary, law=law, velocities=velocities)
    except InputError as exc:
        raise InputError(f"{where} (frame at line {k + 1}): {exc}") from None


def read_xyz(path: str | os.PathLike, *, frame: int = -1, container: str | Boundary | None = None) -> Packing:
    """Read one frame (default: the last, as ASE does) of an extended XYZ file.

    Needs ``pos`` (x, y; a z column must be the same for all disks) and ``radius`` columns; ``velo`` is
    read when present, ``species`` and ``masses`` are optional and not used (jamkit's disks have areal
    density 1, m = pi r^2; static measures do not depend on masses). The container and contact law come
    from jamkit's record (:func:`write_xyz`); a file without it is a frictionless packing with K_n = 1 in
    ``container``: ``"periodic"`` (the Lattice cell, which must be square; the default when pbc="T T
    ..."), ``"circle"`` (the circle inscribed in the cell) or a :class:`CircularWall` /
    :class:`PeriodicBox` for positions already in jamkit's frame. Malformed files raise
    :class:`InputError` naming the line.
    """
    frames = read_xyz_frames(path, container=container)
    try:
        return frames[frame]
    except IndexError:
        raise InputError(f"{str(path)!r} has {len(frames)} frame(s); there is no frame {frame}.") from None


def read_xyz_frames(path: str | os.PathLike, *, container: str | Boundary | None = None) -> list[Packing]:
    """Every frame of an extended XYZ file (a trajectory), as :func:`read_xyz` reads one."""
    path = check_input_file(path)
    return _xyz_frames(path, container)


# --- LAMMPS ------------------------------------------------------------------------------------------

def _lammps_mass_density(radii: np.ndarray) -> np.ndarray:
    """Per-atom ``density`` for ``atom_style sphere`` such that LAMMPS's mass is jamkit's pi r^2.

    LAMMPS's read_data sets mass = density * (4/3) pi r^3 for sphere-style atoms also when the
    simulation is 2D (read_data docs: "for 2d simulations of spheres, this command will treat them as
    spheres when converting density to mass"; atom_vec_sphere.cpp), so density = 3 / (4 r).
    """
    return 3.0 / (4.0 * radii)


def write_lammps_data(p: Packing, path: str | os.PathLike) -> None:
    """LAMMPS data file for ``atom_style sphere`` and ``dimension 2``: ``id type diameter density x y z``
    (type 1 small, 2 big; z = 0, box z in [-0.5, 0.5]), with a ``Velocities`` section when the packing
    has velocities. The density column is 3 / (4 r), so that LAMMPS's mass is pi r^2 (areal density 1,
    see :func:`_lammps_mass_density`). The title line carries jamkit's record (boundary, size, law) so
    that :func:`read_lammps_data` restores the packing; a circular wall of radius R centred at the origin
    lives in the box [-R, R]^2 and the header comments give the LAMMPS commands for it
    (``region ... cylinder`` and ``fix wall/gran/region``). Spins go into the Velocities section (wz);
    tangential springs are not written.

    >>> import os, tempfile, jamkit
    >>> p = jamkit.Packing([[0.0, 0.0], [0.9, 0.0]], [0.5, 0.7], boundary=jamkit.PeriodicBox(side=4.0))
    >>> path = os.path.join(tempfile.mkdtemp(), "p.data")
    >>> jamkit.io.write_lammps_data(p, path)
    >>> [line.split()[2:4] for line in open(path).read().splitlines()[-2:]]  # diameter, density 3/(4r)
    [['1.0', '1.5'], ['1.4', '1.0714285714285714']]
    >>> jamkit.load_packing(path).positions.tolist() == p.positions.tolist()
    True
    """
    b = p.boundary
    rec = _record(p)
    title = "LAMMPS data file written by jamkit (2D disks, atom_style sphere): " + " ".join(
        f"{k}={v}" for k, v in rec.items())
    law = p.law
    # LAMMPS's Hooke contact is F_n = K_n u like jamkit's; friction needs the history variant (springs).
    pair = "hooke/history" if law.frictional else "hooke"
    lo, hi, _ = b.cell()
    box = b.lammps(law, pair)
    notes = [*(f"# {line}" for line in box.description), "#   dimension 2", f"#   boundary {box.flags}",
             "#   atom_style sphere", "#   read_data THIS_FILE", *(f"#   {line}" for line in box.commands)]
    notes += ["#   comm_modify vel yes",
              f"#   pair_style gran/{pair} {law.kn!r} {law.ks!r} 0.0 0.0 {law.mu!r} 0",
              "#   pair_coeff * *",
              "#   fix flat all enforce2d",
              "#   fix move all nve/sphere disc    # disc: I = m r^2 / 2 as in jamkit",
              "# Units: d_S = 1 (small-disk diameter), masses pi r^2, K_n as above; the density column is",
              "# 3 / (4 r) because LAMMPS's mass is density * (4/3) pi r^3 even in 2D."]
    small = p.radii.min()
    dens = _lammps_mass_density(p.radii)
    lines = [title, *notes, "", f"{p.n} atoms", "2 atom types", "",
             f"{lo!r} {hi!r} xlo xhi", f"{lo!r} {hi!r} ylo yhi", "-0.5 0.5 zlo zhi", "", "Atoms # sphere", ""]
    for k in range(p.n):
        t = 1 if p.radii[k] <= small * (1 + 1e-9) else 2
        lines.append(f"{k + 1} {t} {2 * float(p.radii[k])!r} {float(dens[k])!r} "
                     f"{float(p.positions[k, 0])!r} {float(p.positions[k, 1])!r} 0.0")
    if p.velocities is not None:
        lines += ["", "Velocities", ""]
        spins = p.spins if p.spins is not None else np.zeros(p.n)
        for k in range(p.n):
            lines.append(f"{k + 1} {float(p.velocities[k, 0])!r} {float(p.velocities[k, 1])!r} 0.0 "
                         f"0.0 0.0 {float(spins[k])!r}")
    atomic_write_text(path, "\n".join(lines) + "\n")


def write_lammps_dump(packings, path: str | os.PathLike, timesteps: list[int] | None = None) -> int:
    """A LAMMPS text dump (``dump custom``: ``id type radius mass x y z``), one snapshot per packing, for
    OVITO or LAMMPS's ``rerun``; a circle's box is [-R, R]^2 with fixed (``ff``) bounds. Returns the
    number of snapshots."""
    out = []
    for k, p in enumerate(packings):
        b = p.boundary
        lo, hi, periodic = b.cell()
        flag = "pp" if periodic else "ff"
        small = p.radii.min()
        out += ["ITEM: TIMESTEP", str(timesteps[k] if timesteps else k), "ITEM: NUMBER OF ATOMS", str(p.n),
                f"ITEM: BOX BOUNDS {flag} {flag} ff", f"{lo!r} {hi!r}", f"{lo!r} {hi!r}", "-0.5 0.5",
                "ITEM: ATOMS id type radius mass x y z"]
        for j in range(p.n):
            t = 1 if p.radii[j] <= small * (1 + 1e-9) else 2
            out.append(f"{j + 1} {t} {float(p.radii[j])!r} {float(p.masses[j])!r} "
                       f"{float(p.positions[j, 0])!r} {float(p.positions[j, 1])!r} 0.0")
    if not out:
        raise InputError("a trajectory needs at least one packing.")
    atomic_write_text(path, "\n".join(out) + "\n")
    return sum(1 for line in out if line == "ITEM: TIMESTEP")


def read_lammps_data(path: str | os.PathLike, *, container: str | Boundary | None = None) -> Packing:
    """Read a LAMMPS data file with ``atom_style sphere`` atoms (``id type diameter density x y z``
    [image flags]; the ``Velocities`` section when present; other sections are skipped).

    The container and law come from jamkit's record on the title line (:func:`write_lammps_data`). A
    data file does not say whether the box is periodic, so for any other file give ``container``:
    ``"periodic"`` (the box, which must be square) or ``"circle"`` (the circle inscribed in the box), or
    a :class:`CircularWall` / :class:`PeriodicBox` for positions in jamkit's frame; the law is then
    frictionless with K_n = 1. The density column is not used: jamkit's masses are pi r^2. A triclinic
    box, other atom styles and malformed lines raise :class:`InputError` naming the line.
    """
    path = check_input_file(path)
    where = str(path)
    lines = path.read_text(encoding="utf-8", errors="replace").splitlines()
    if not lines:
        raise InputError(f"{where} is empty.")
    title = lines[0]
    rec = {m.group(1): m.group(2).strip('"') for m in _KEY_VALUE.finditer(title)} if "jamkit" in title else {}
    header: dict[str, list[float]] = {}
    k = 1
    while k < len(lines):
        text = lines[k].split("#", 1)[0].strip()
        if text and not _is_float(text.split()[0]):
            break  # first section keyword
        if text:
            tokens = text.split()
            nums = [t for t in tokens if _is_float(t)]
            key = " ".join(t for t in tokens if not _is_float(t))
            header[key] = _floats(nums, where, k + 1)
        k += 1
    if "atoms" not in header:
        raise InputError(f"{where}: the header has no 'N atoms' line.")
    for key in ("xlo xhi", "ylo yhi"):
        if key not in header or len(header[key]) != 2:
            raise InputError(f"{where}: the header has no '{key}' line with two numbers.")
    if any(v != 0 for v in header.get("xy xz yz", [])):
        raise InputError(f"{where}: a triclinic box (xy xz yz) cannot hold a jamkit packing.")
    n = int(header["atoms"][0])
    atoms = vel = None
    spins = None
    while k < len(lines):
        text = lines[k].split("#", 1)[0].strip()
        style = lines[k].split("#", 1)[1].strip() if "#" in lines[k] else ""
        if not text:
            k += 1
            continue
        name = text
        k += 1
        while k < len(lines) and not lines[k].split("#", 1)[0].strip():
            k += 1
        start = k
        while k < len(lines) and (not lines[k].split("#", 1)[0].strip()
                                  or _is_float(lines[k].split("#", 1)[0].split()[0])):
            k += 1
        body = [i for i in range(start, k) if lines[i].split("#", 1)[0].strip()]
        if name == "Atoms":
            if style and style != "sphere":
                raise InputError(f"{where} line {start}: the Atoms section is '{style}'; jamkit reads "
                                 f"atom_style sphere (id type diameter density x y z).")
            if len(body) != n:
                raise InputError(f"{where} line {start}: the Atoms section has {len(body)} lines, the header "
                                 f"announced {n} atoms.")
            atoms = [(i, lines[i]) for i in body]
        elif name == "Velocities":
            vel = [(i, lines[i]) for i in body]
    if atoms is None:
        raise InputError(f"{where}: no Atoms section.")
    data = []
    for i, line in atoms:
        toks = line.split("#", 1)[0].split()
        if len(toks) not in (7, 10):
            raise InputError(f"{where} line {i + 1}: expected 7 or 10 columns (id type diameter density x y "
                             f"z [ix iy iz]), found {len(toks)}: {line.strip()[:60]!r}.")
        data.append(_floats(toks[:7], where, i + 1))
    data = np.array(data)
    order = np.argsort(data[:, 0], kind="stable")
    data = data[order]
    ids = data[:, 0]
    if np.unique(ids).size != n:
        raise InputError(f"{where}: atom IDs in the Atoms section are not unique.")
    _check_flat(data[:, 6], where)
    velocities = None
    if vel is not None:
        vmap = {}
        for i, line in vel:
            toks = line.split("#", 1)[0].split()
            if len(toks) != 7:
                raise InputError(f"{where} line {i + 1}: expected 7 columns (id vx vy vz wx wy wz), found "
                                 f"{len(toks)}.")
            vals = _floats(toks, where, i + 1)
            vmap[vals[0]] = vals[1:3] + vals[6:7]
        missing = [int(x) for x in ids if x not in vmap]
        if missing:
            raise InputError(f"{where}: the Velocities section lacks atom {missing[0]}.")
        table = np.array([vmap[x] for x in ids])
        velocities, spins = table[:, :2], table[:, 2]
    lo = np.array([header["xlo xhi"][0], header["ylo yhi"][0]])
    length = np.array([header["xlo xhi"][1], header["ylo yhi"][1]]) - lo
    if rec.get("boundary"):
        _no_second_container(container, f"{where} line 1")
        law, boundary = _law_and_boundary(rec, f"{where} line 1")
        shift = np.zeros(2)
    else:
        if container is None:
            raise InputError(f"{where}: a LAMMPS data file does not say whether its box is periodic and this "
                             f"one has no jamkit record; give the container: --format lammps:periodic or "
                             f"lammps:circle (the circle inscribed in the box), or container=.")
        law = LinearContact()
        boundary, shift = _box_container(container, lo, length, where)
    try:
        return Packing(data[:, 4:6] - shift, data[:, 2] / 2, boundary=boundary, law=law, velocities=velocities,
                       spins=spins if law.frictional else None)
    except InputError as exc:
        raise InputError(f"{where}: {exc}") from None


def write_json(path: str | os.PathLike, obj) -> None:
    atomic_write_text(path, json.dumps(obj, indent=2, sort_keys=True, allow_nan=False, default=_json_default) + "\n")


def _json_default(o):
    if isinstance(o, (np.integer,)):
        return int(o)
    if isinstance(o, (np.floating,)):
        return float(o)
    raise TypeError(f"not JSON serialisable: {type(o)}")
