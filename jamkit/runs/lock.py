"""One writer at a time: an exclusive, non-blocking advisory file lock (a run's run.lock, an
ensemble's ensemble.lock)."""

from __future__ import annotations

import os
from pathlib import Path

from ..errors import RunDirectoryError

__all__ = ["acquire_lock"]


def acquire_lock(path: Path, busy: str) -> int:
    """Take an exclusive, non-blocking advisory lock on the file ``path`` (created if need be) and return
    its descriptor (closing it, or the process dying, releases the lock); raise
    :class:`RunDirectoryError` with the sentence ``busy`` when another process holds it.

    The lock is ``fcntl.flock(LOCK_EX | LOCK_NB)`` where fcntl exists (POSIX) and
    ``msvcrt.locking(LK_NBLCK)`` on the file's first byte on Windows; both modules are imported here,
    lazily, so that importing jamkit needs neither."""
    try:
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
    except OSError as exc:
        raise RunDirectoryError(f"cannot create the lock file {str(path)!r} ({exc.strerror}).") from None
    try:
        locked = _try_lock(fd)
    except BaseException:
        os.close(fd)
        raise
    if not locked:
        os.close(fd)
        raise RunDirectoryError(busy)
    return fd


def _try_lock(fd: int) -> bool:
    """True when this call took the exclusive lock on ``fd``, False when another process holds it."""
    try:
        import fcntl
    except ImportError:
        fcntl = None
    if fcntl is not None:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            return False
        return True
    try:
        import msvcrt
    except ImportError:
        raise RunDirectoryError("this system offers neither fcntl nor msvcrt file locks, so jamkit cannot make "
                                "sure one process at a time writes a run directory.") from None
    try:
        os.lseek(fd, 0, os.SEEK_SET)
        msvcrt.locking(fd, msvcrt.LK_NBLCK, 1)
    except OSError:
        return False
    return True
