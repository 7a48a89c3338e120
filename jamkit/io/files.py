"""The file-writing layer every jamkit output goes through, and the check every input passes first.

Rules (README, "What you can rely on with bad input"): an output that exists and is not a regular file
(a device, FIFO, socket or directory), or a path ending in a separator, is refused with
:class:`~jamkit.errors.InputError` and left as it is; a file is written to a temporary name in its
directory and renamed over the target (atomic); it gets the umask's permissions (``0o666 & ~umask``,
0o644 under umask 022); an input is checked to be a regular file before it is opened, so a FIFO is
refused at once instead of blocking the reader.
"""

from __future__ import annotations

import concurrent.futures
import contextlib
import json
import os
import stat
import tempfile
from collections.abc import Iterator
from pathlib import Path

import numpy as np

from ..errors import InputError

__all__ = ["check_writable", "check_input_file", "new_file_mode", "atomic_output", "atomic_write_bytes",
           "atomic_write_text", "fsync_in_background", "write_json"]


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


@contextlib.contextmanager
def atomic_output(path: str | os.PathLike, *, suffix: str = ".tmp") -> Iterator[Path]:
    """A temporary file next to ``path`` for a writer that wants a file name (matplotlib's movie
    writers): yielded as a Path, given the umask's permissions (:func:`new_file_mode`) and renamed onto
    ``path`` when the block ends without an exception. The rules of :func:`atomic_write_bytes` hold: a
    path ending in a separator or an existing directory, device, FIFO or socket is refused
    (:class:`InputError`) before anything is made and left as it is; missing parents are created; if
    the block fails, nothing is left behind (neither the temporary file nor the directories made) and an
    operating-system error becomes :class:`InputError` naming ``path``. ``suffix`` ends the temporary
    name (a writer may pick its format from it).

    >>> import tempfile
    >>> d = Path(tempfile.mkdtemp())
    >>> with atomic_output(d / "sub" / "a.txt") as tmp:
    ...     _ = tmp.write_text("x")
    >>> sorted(p.name for p in d.rglob("*")), stat.S_IMODE(os.stat(d / "sub" / "a.txt").st_mode) == new_file_mode()
    (['a.txt', 'sub'], True)
    """
    _check_file_target(path)
    path = Path(path)
    created: list[Path] = []
    tmp = None
    try:
        created = _make_parents(path)
        # The temporary name is bounded, so a final name near the file system's limit still works.
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name[:32]}.", suffix=suffix, dir=path.parent)
        os.close(fd)
        yield Path(tmp)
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


def atomic_write_bytes(path: str | os.PathLike, data: bytes, *, fsync: bool = True) -> None:
    """Write ``data`` to ``path`` atomically: a temporary file in the same directory, fsync (unless
    ``fsync=False``), rename (:func:`atomic_output`). The one file-writing layer of jamkit; its rules:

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
    with atomic_output(path) as tmp, open(tmp, "wb") as fh:
        fh.write(data)
        fh.flush()
        if fsync:
            os.fsync(fh.fileno())


def fsync_in_background(path: str | os.PathLike) -> concurrent.futures.Future:
    """Start the fsync of the file at ``path`` on jamkit's fsync thread and return at once; the Future's
    ``result()`` waits for it and raises its :class:`OSError`, if any. fsync releases the GIL, so a run
    goes on computing its next state meanwhile (see :meth:`jamkit.runs.RunDirectory.commit`, which
    waits for it before its next commit)."""
    def sync() -> None:
        fd = os.open(path, os.O_WRONLY | getattr(os, "O_BINARY", 0))  # Windows' fsync needs a writable handle
        try:
            os.fsync(fd)
        finally:
            os.close(fd)
    return _fsync_worker().submit(sync)


_FSYNC_WORKER: list = []  # [(pid, ThreadPoolExecutor)]: one thread per process, made on first use


def _fsync_worker() -> concurrent.futures.ThreadPoolExecutor:
    """The thread of :func:`fsync_in_background`: kept, since starting a thread per call cost 2.3 ms on
    the busy 2-core machine (the caller waits for it to run); made anew in a forked child, which
    inherits the executor but not its thread."""
    if not _FSYNC_WORKER or _FSYNC_WORKER[0][0] != os.getpid():
        _FSYNC_WORKER[:] = [(os.getpid(), concurrent.futures.ThreadPoolExecutor(1, "jamkit-fsync"))]
    return _FSYNC_WORKER[0][1]


def atomic_write_text(path: str | os.PathLike, text: str) -> None:
    """:func:`atomic_write_bytes` of ``text`` encoded as UTF-8."""
    atomic_write_bytes(path, text.encode("utf-8"))



def write_json(path: str | os.PathLike, obj) -> None:
    """``obj`` as indented JSON with sorted keys (NumPy scalars as numbers; NaN refused), atomically."""
    atomic_write_text(path, json.dumps(obj, indent=2, sort_keys=True, allow_nan=False, default=_json_default) + "\n")


def _json_default(o):
    if isinstance(o, (np.integer,)):
        return int(o)
    if isinstance(o, (np.floating,)):
        return float(o)
    raise TypeError(f"not JSON serialisable: {type(o)}")
