"""The record of a run directory's packing files: ``packings/SHA256SUMS``, written as the run writes
them and checked by everything that reads them back (resume, ``animate``, ``export``, ``plot``,
``measure RUNDIR``), so that a changed or swapped packing is named instead of used.
"""

from __future__ import annotations

import hashlib
import os
import re
from pathlib import Path

from ..errors import InputError, RunDirectoryError
from .files import check_input_file

__all__ = ["RUN_DIGESTS", "sha256_file", "digests_text", "read_run_digests", "verify_run_files", "run_states"]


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


def verify_run_files(rundir: str | os.PathLike, *, states_only: bool = False, allow_unrecorded: bool = False,
                     digests: dict[str, str] | None = None, skip: tuple[str, ...] = ()) -> None:
    """Check a run directory's packing files against the sha256 digests the run recorded when it wrote
    them (``packings/SHA256SUMS``, :data:`RUN_DIGESTS`); raise :class:`RunDirectoryError` naming the
    first state whose file is missing, differs (changed or swapped for another packing) or, unless
    ``allow_unrecorded``, is a ``state_*.npz`` the record does not know. ``states_only``: check only the
    ``state_*.npz`` files. A run directory without the record (an older jamkit's) is not checked.
    ``digests``: the record to check against instead of the file (a resume's: its checkpoint's, of which
    SHA256SUMS is only a copy); ``skip``: file names not checked (a file the caller writes again).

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
    if digests is None:
        digests = read_run_digests(d)
    if digests is None:
        return
    for name, want in sorted(digests.items()):
        if (states_only and not _STATE_NAME.fullmatch(name)) or name in skip:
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

