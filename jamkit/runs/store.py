"""The run directory on disk: :class:`RunDirectory` (run.json, the lock, the commit of each state),
:class:`Checkpoint` (what one commit holds) and the CSV tables derived from it.

See :mod:`jamkit.runs` for the layout and the life of a run. Every write that the run's correctness
rests on is atomic (temporary file + rename); the checkpoint's rename is the commit of a state.
"""

from __future__ import annotations

import concurrent.futures
import hashlib
import json
import math
import os
import shutil
import tempfile
from collections.abc import Mapping
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from .._version import __version__
from ..errors import InputError, RunDirectoryError
from ..io import (
    RUN_DIGESTS,
    atomic_write_text,
    digests_text,
    load_packing,
    save_packing_digest,
    sha256_file,
    verify_run_files,
    write_json,
)
from ..io.files import atomic_write_bytes, fsync_in_background
from ..io.npz import packing_file_bytes
from ..io.tables import CsvLines, GrowingFile, csv_text
from ..packing import Packing
from ..records import STATE_COLUMNS, TIMING_COLUMNS
from .faults import Faults, installed
from .lock import acquire_lock
from .params import RunParams
from .rows import derive

__all__ = ["RUN_FORMAT", "RunDirectory", "RunResult", "Checkpoint", "csv_text"]

RUN_FORMAT = "jamkit-run"


@dataclass
class RunResult:
    """What :func:`jamkit.runs.run_compression` returns: the rows of states.csv, the jamming record
    (run.json's ``jamming``: a dict whose ``kind`` is a :class:`jamkit.protocols.JammingKind` value, or
    None), the timings in seconds (run.json), the directory and the per-state wall-clock seconds (the
    rows of timings.csv)."""

    rows: list[dict]
    jamming: dict | None
    timings: dict = field(default_factory=dict)
    directory: Path | None = None
    state_timings: list[dict] = field(default_factory=list)  # the rows of timings.csv


@dataclass
class Checkpoint:
    """The committed state of a run: the last finished packing, every row and timing so far, the seconds
    spent compressing (summed over sessions), and the jamming bracket once there is one: the packings of
    the last unjammed and the first jammed state (``bracket`` holds their state indices); ``digests``:
    packings/ file name -> sha256 of what the run wrote."""

    packing: Packing
    rows: list[dict]
    timings: list[dict]
    elapsed: float = 0.0
    bracket: tuple[int, int] | None = None
    lower: Packing | None = None
    upper: Packing | None = None
    digests: dict[str, str] = field(default_factory=dict)

    def save_file(self, path: Path, p: Packing) -> None:
        """Save a packing file of the run and record its sha256 in ``digests`` (committed with the rest)."""
        self.digests[path.name] = save_packing_digest(p, path)


# --- file helpers -----------------------------------------------------------------------------------

def _save_checkpoint(path: Path, p: Packing, arrays: dict) -> None:
    """The commit point of a state: its packing and the run's bookkeeping ``arrays``, in one atomic,
    fsynced file (uncompressed: it is rewritten at every state)."""
    atomic_write_bytes(path, packing_file_bytes(p, compress=False, **arrays))


def _lost_newest_file(d: Path, ck: Checkpoint) -> tuple[Path, bytes] | None:
    """The packing file of the checkpoint's own state, when it is missing or not the one recorded (a crash
    of the machine before its fsync, which follows the commit: :meth:`RunDirectory.commit`), with the
    bytes that restore it: the checkpoint's packing written again, when they have the recorded sha256
    (else None, and the file is refused as any other)."""
    if not ck.rows:
        return None
    name = f"state_{ck.rows[-1]['index']:05d}.npz"
    want, f = ck.digests.get(name), d / "packings" / name
    if want is None or (f.is_file() and sha256_file(f) == want):
        return None
    data = packing_file_bytes(ck.packing)
    return (f, data) if hashlib.sha256(data).hexdigest() == want else None


class _Tables:
    """states.csv, timings.csv and packings/SHA256SUMS of a run directory, each a
    :class:`jamkit.io.tables.GrowingFile`: appended per state when the rows already on disk are
    unchanged, rewritten whole otherwise. None of them is fsynced: they are derived from the checkpoint
    (which is) and rewritten whole from it by every resume (:meth:`RunDirectory.open`), so only the
    checkpoint needs to survive a crash of the machine; a killed process loses no page cache."""

    def __init__(self, d: Path):
        self.states = GrowingFile(d / "states.csv")
        self.timings = GrowingFile(d / "timings.csv")
        self.digests = GrowingFile(d / "packings" / RUN_DIGESTS)
        self._state_lines, self._timing_lines = CsvLines(STATE_COLUMNS), CsvLines(TIMING_COLUMNS)

    def forget(self) -> None:
        """Rewrite every table whole at its next write (after a write not made through this object)."""
        for t in (self.states, self.timings, self.digests):
            t.forget()


def _write_states(tables: _Tables, rows: list[dict], before_append=None) -> str:
    """states.csv from ``rows`` (what :class:`jamkit.io.tables.GrowingFile` did: 'append', 'whole', ...)."""
    return tables.states.write(tables._state_lines.lines(rows), before_append)


class _RowsJson:
    """``json.dumps(rows, allow_nan=True)`` of a run's rows with each row encoded once while unchanged
    (a list's JSON is its items' JSON joined by ", " inside brackets)."""

    def __init__(self):
        self._memo: list[tuple[tuple, str]] = []

    def dumps(self, rows: list[dict]) -> str:
        memo = self._memo
        del memo[len(rows):]
        parts = []
        for i, r in enumerate(rows):
            items = tuple(r.items())
            if i >= len(memo) or memo[i][0] != items:
                text = json.dumps(r, allow_nan=True)
                if i < len(memo):
                    memo[i] = (items, text)
                else:
                    memo.append((items, text))
            parts.append(memo[i][1])
        return "[" + ", ".join(parts) + "]"


def _packing_bytes(p: Packing) -> np.ndarray:
    """A packing as the bytes of its (deflated) .npz file, to nest the bracket packings inside the
    checkpoint: made once per run (:meth:`RunDirectory._bracket_arrays`), written with every checkpoint
    after it, so the smaller the better (a third of the uncompressed file at N = 2000)."""
    return np.frombuffer(packing_file_bytes(p), dtype=np.uint8)


def _text_array(text: str) -> np.ndarray:
    """``text`` as a checkpoint array: its UTF-8 bytes (uint8), a quarter of NumPy's 4-byte-per-character
    str array, which the fsync of every checkpoint pays for (the rows' JSON: 0.5 MB at 161 states)."""
    return np.frombuffer(text.encode("utf-8"), dtype=np.uint8)


def _array_text(a: np.ndarray) -> str:
    """The text of a checkpoint array: UTF-8 bytes (:func:`_text_array`), or a str array (checkpoints
    written before jamkit stored them as bytes)."""
    return a.tobytes().decode("utf-8") if a.dtype == np.uint8 else str(a)


def _packing_from_bytes(data: np.ndarray) -> Packing:
    with tempfile.TemporaryDirectory() as tmp:
        f = Path(tmp) / "p.npz"
        f.write_bytes(data.tobytes())
        return load_packing(f)


def _check_empty(d: Path, allow: set[str] = frozenset()) -> None:
    if d.exists() and (not d.is_dir() or set(os.listdir(d)) - set(allow)):
        raise RunDirectoryError(f"output directory {str(d)!r} exists and is not empty; choose another --out "
                                "or pass --resume to continue the run in it.")


def _read_meta(d: Path) -> dict:
    meta_path = d / "run.json"
    if not meta_path.is_file():
        raise RunDirectoryError(f"cannot resume: {str(d)!r} is not a jamkit run directory (no run.json).")
    try:
        meta = json.loads(meta_path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError, OSError):
        raise RunDirectoryError(f"cannot resume: {str(meta_path)!r} is not valid JSON.") from None
    if not isinstance(meta, dict) or meta.get("format") != RUN_FORMAT or not isinstance(meta.get("params"), dict):
        raise RunDirectoryError(f"cannot resume: {str(meta_path)!r} is not a jamkit run description.")
    return meta


def _new_meta(par: RunParams, start: dict | None) -> dict:
    """run.json of a new run, serialised once to refuse what JSON cannot hold (inf, nan)."""
    meta = {"format": RUN_FORMAT, "jamkit_version": __version__, "params": asdict(par), "start": start,
            "status": "running", "timings": {}, "jamming": None}
    try:
        json.dumps(meta, allow_nan=False)
    except ValueError:
        bad = [k for k, v in asdict(par).items() if isinstance(v, float) and not math.isfinite(v)]
        raise InputError(f"run parameters must be finite numbers ({', '.join(bad) or 'a value'} is not).") from None
    return meta


def _load_checkpoint(path: Path, packings: Path) -> Checkpoint:
    """Read checkpoint.npz, including those of earlier jamkit versions (no digests, timings as a row
    column, the bracket in packings/ only)."""
    p = load_packing(path)
    with np.load(path, allow_pickle=False) as z:
        extra = json.loads(_array_text(z["run_extra"]))
        rows = json.loads(_array_text(z["run_rows"]))
        lower = _packing_from_bytes(z["bracket_lower"]) if "bracket_lower" in z.files else None
        upper = _packing_from_bytes(z["bracket_upper"]) if "bracket_upper" in z.files else None
    bracket = tuple(extra["bracket"]) if extra.get("bracket") else None
    digests = extra.get("digests")
    if digests is None:  # written by jamkit before the digests: take the files as they are now
        digests = {f.name: sha256_file(f) for f in sorted(packings.glob("*.npz"))}
    timings = extra.get("timings")
    if timings is None:  # written by jamkit before timings.csv: the timings were a column
        timings = [{"index": r["index"], "wall_seconds": r.pop("wall_seconds", None), "session": 0} for r in rows]
    if bracket is not None and lower is None:  # ... and kept the bracket in packings/ only
        lower, upper = (load_packing(packings / f"state_{i:05d}.npz") for i in bracket)
    return Checkpoint(p, rows, timings, extra["elapsed"], bracket, lower, upper, dict(digests))


# --- the run directory ------------------------------------------------------------------------------

class RunDirectory:
    """A run directory and the one process allowed to write it (see :mod:`jamkit.runs`).

    Use :meth:`create` for a new run (after validating everything: it leaves nothing behind if it
    fails) or :meth:`open` to resume one; both take the advisory lock, released by :meth:`close` (or
    leaving a ``with`` block). :meth:`commit` records one finished state atomically; :meth:`finish`
    writes the jamming point and marks the run complete. ``faults`` is the test seam
    (:mod:`jamkit.runs.faults`; default: the installed hook, which does nothing unless a test set one).
    """

    LOCK = "run.lock"

    def __init__(self, path: Path, meta: dict, created: bool = False, faults: Faults | None = None):
        self.path, self.meta, self._created_dir = path, meta, created
        self.faults = installed() if faults is None else faults
        self._lock_fd: int | None = None
        self._committed = False
        self._tables = _Tables(path)
        self._rows_json = _RowsJson()
        self._bracket: tuple[Packing, Packing, dict] | None = None  # the bracket packings and their bytes
        self._packing_fsync: tuple | None = None  # (the fsync's Future, the file) of the last commit's packing

    # -- lifecycle ----------------------------------------------------------------------------------
    @classmethod
    def create(cls, path: str | os.PathLike, par: RunParams, start: dict | None = None,
               faults: Faults | None = None) -> "RunDirectory":
        """Create a new run directory for ``par`` (``start``: the ``--from`` record) and lock it.

        ``path`` must not exist or be an empty directory. run.json is serialised before anything
        touches the disk, so parameters JSON cannot hold (inf, nan) are refused without debris."""
        d = Path(path)
        meta = _new_meta(par, start)
        _check_empty(d, allow={cls.LOCK})  # a lock file alone: a start killed before writing run.json
        try:
            created = not d.exists()
            d.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise RunDirectoryError(f"cannot create the run directory {str(d)!r} ({exc.strerror}); "
                                    "choose another --out.") from None
        rd = cls(d, meta, created, faults)
        try:
            rd._lock()
            _check_empty(d, allow={cls.LOCK})  # another process may have started here before we locked
            rd._write_meta()
        except BaseException:
            rd.discard()
            raise
        rd.faults.at("start")
        return rd

    @classmethod
    def open(cls, path: str | os.PathLike, faults: Faults | None = None) -> "RunDirectory":
        """Open an existing run directory to resume it (locks it, and rewrites states.csv, timings.csv
        and packings/SHA256SUMS of an unfinished run whole from the checkpoint, in case a kill fell
        between the commit and those writes or inside an append, which leaves a table cut short or a
        row torn)."""
        d = Path(path)
        rd = cls(d, _read_meta(d), faults=faults)
        _ = rd.params  # validate the stored parameters and checkpoint before anything is touched
        ck = rd.checkpoint()
        running = ck is not None and rd.status != "complete"
        # The committed states' files must be the run's own (checked against the checkpoint, the commit,
        # while running); a state file saved but not yet committed (a kill between the two) is not in the
        # record and is written again, and the checkpoint's own state's file is restored from it.
        lost = _lost_newest_file(d, ck) if running else None
        verify_run_files(d, states_only=True, allow_unrecorded=True, digests=ck.digests if running else None,
                         skip=(lost[0].name,) if lost else ())
        rd._lock()
        try:
            ck = rd.checkpoint()  # again under the lock: another writer may have committed meanwhile
            if ck is not None and rd.status != "complete":  # a complete run's states.csv is final
                lost = _lost_newest_file(d, ck)
                if lost is not None:
                    atomic_write_bytes(*lost)
                rd._write_tables(ck)
        except BaseException:
            rd.close()
            raise
        return rd

    def close(self) -> None:
        """Release the lock (closing its descriptor releases the flock), once the last packing file's
        fsync is done (its error, if any, is not raised here: the next resume restores that file)."""
        if self._packing_fsync is not None:
            concurrent.futures.wait([self._packing_fsync[0]])
            self._packing_fsync = None
        if self._lock_fd is not None:
            os.close(self._lock_fd)
            self._lock_fd = None

    def __enter__(self) -> "RunDirectory":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def discard(self) -> None:
        """Remove what :meth:`create` made, as long as no state was committed (a failed start)."""
        if self._committed:
            return
        for name in ("run.json", "checkpoint.npz", "states.csv", "timings.csv", self.LOCK):
            (self.path / name).unlink(missing_ok=True)
        shutil.rmtree(self.path / "packings", ignore_errors=True)
        self.close()
        if self._created_dir:
            try:
                self.path.rmdir()
            except OSError:
                pass

    def _lock(self) -> None:
        self._lock_fd = acquire_lock(self.path / self.LOCK, f"{str(self.path)!r} is being written by another "
                                     "jamkit process; wait for it to finish or choose another --out.")

    # -- reading -----------------------------------------------------------------------------------
    @property
    def params(self) -> RunParams:
        """The run's parameters, validated (:class:`RunDirectoryError` when run.json's are not valid)."""
        try:
            return RunParams(**self.meta["params"])
        except (TypeError, KeyError, InputError) as exc:
            raise RunDirectoryError(f"{str(self.path / 'run.json')!r} holds no valid run parameters ({exc}).") from None

    @property
    def status(self) -> str:
        """'running', 'failed' or 'complete' (run.json's status)."""
        return self.meta.get("status", "running")

    @property
    def committed(self) -> bool:
        """Whether this process committed a state into the directory (then it is never discarded)."""
        return self._committed

    def checkpoint(self) -> Checkpoint | None:
        """The last committed state, or None when no state was finished yet."""
        path = self.path / "checkpoint.npz"
        if not path.is_file():
            return None
        try:
            return _load_checkpoint(path, self.path / "packings")
        except (KeyError, ValueError, TypeError, InputError) as exc:
            raise RunDirectoryError(f"{str(path)!r} is damaged ({exc}); start the run afresh in a new --out.") from None

    def check_resume(self, given: Mapping) -> None:
        """Refuse to resume with run parameters that differ from the run's own: ``given`` holds the
        ones a caller states (a full ``asdict(RunParams)``, or only the options a user typed); each must
        equal the stored value. A ``from_packing`` path is compared as an absolute path, as stored."""
        stored = asdict(self.params)
        given = dict(given)
        if given.get("from_packing"):
            given["from_packing"] = str(Path(given["from_packing"]).resolve())
        clash = [k for k, v in given.items() if k not in stored or stored[k] != v]
        if clash:
            raise RunDirectoryError(f"cannot resume {str(self.path)!r} with different parameters ({', '.join(clash)}); "
                                    "resume with the run's own parameters or choose another --out.")

    def result(self) -> RunResult:
        """The run as recorded (rows, jamming record, timings) without computing anything."""
        ck = self.checkpoint()
        return RunResult(ck.rows if ck else [], self.meta.get("jamming"), self.meta.get("timings") or {}, self.path,
                         ck.timings if ck else [])

    # -- writing -----------------------------------------------------------------------------------
    def record_timings(self, timings: dict) -> None:
        """Write ``timings`` (seconds: start_seconds, ...) into run.json now."""
        self.meta["timings"] = timings
        self._write_meta()

    def commit(self, ck: Checkpoint, save_packing_file: bool) -> None:
        """Record the state ``ck.packing`` (the last of ``ck.rows``) atomically: the checkpoint's rename is
        the commit; states.csv, timings.csv and SHA256SUMS follow from it (appended, see :class:`_Tables`)."""
        # What each write of a commit needs, and why (issue 27; timings at N = 2000, busy machine):
        # * The state's packing file is written once and never replaced. Its rename is what makes it
        #   atomic: a process killed while writing leaves a temporary file, never half a file under the
        #   state's name, and a file renamed but not yet in a committed checkpoint is written again on
        #   resume (RunDirectory.open: allow_unrecorded). Its deflate (3-4 ms) stays: the golden runs fix
        #   its bytes, which np.savez (1 ms) would change; its sha256 costs 0.03 ms.
        # * Its fsync (3-4 ms) is needed only against a crash of the machine (a killed process loses no
        #   page cache): a surviving checkpoint must not record a file whose bytes never reached the disk.
        #   It runs after the commit, on jamkit's fsync thread, while the next state is computed, and is
        #   waited for before the next checkpoint (or finish) is written. Until then the file is the one
        #   file a crash can lose, and the checkpoint that records it holds its packing: the resume writes
        #   it again, byte for byte (the recorded sha256 checks it; _lost_newest_file). The checkpoint
        #   itself is fsynced before its rename, as before.
        # * No directory fsync (none before this change either): the renames reach the file system's
        #   journal in order, so a crash that loses a checkpoint's rename leaves the checkpoint before,
        #   whose packing files were renamed, and fsynced, earlier.
        # * The tables are not fsynced and are appended to (_Tables): a resume rewrites them whole.
        index = ck.rows[-1]["index"]
        saved = None
        if save_packing_file:
            name, data = f"state_{index:05d}.npz", packing_file_bytes(ck.packing)
            ck.digests[name] = hashlib.sha256(data).hexdigest()
            saved = self.path / "packings" / name
            atomic_write_bytes(saved, data, fsync=False)  # fsynced below, after the commit
        extra = {"timings": ck.timings, "elapsed": ck.elapsed, "bracket": list(ck.bracket) if ck.bracket else None,
                 "digests": ck.digests}
        arrays = {"run_rows": _text_array(self._rows_json.dumps(ck.rows)), "run_extra": _text_array(json.dumps(extra))}
        if ck.lower is not None:
            arrays.update(self._bracket_arrays(ck.lower, ck.upper))
        (self.path / "packings").mkdir(exist_ok=True)
        self._await_packing_fsync()  # the last commit's packing file: this checkpoint cannot restore it
        _save_checkpoint(self.path / "checkpoint.npz", ck.packing, arrays)
        if saved is not None:
            self._packing_fsync = (fsync_in_background(saved), saved)
        self._committed = True
        self.faults.at("checkpoint")
        self._write_tables(ck, before_append=lambda: self.faults.at("append"))
        self.faults.at("commit")

    def _await_packing_fsync(self) -> None:
        """Wait for the fsync of the last commit's packing file; an error writing it ends the run."""
        if self._packing_fsync is None:
            return
        (future, path), self._packing_fsync = self._packing_fsync, None
        exc = future.exception()
        if exc is not None:
            raise InputError(f"cannot write {str(path)!r} ({getattr(exc, 'strerror', None) or exc}).")

    def _bracket_arrays(self, lower: Packing, upper: Packing) -> dict:
        """The checkpoint's arrays of the jamming bracket's packings, serialised once: they do not change
        after the first jammed state, and are rewritten with every later checkpoint."""
        if self._bracket is None or self._bracket[0] is not lower or self._bracket[1] is not upper:
            self._bracket = (lower, upper, {"bracket_lower": _packing_bytes(lower),
                                            "bracket_upper": _packing_bytes(upper)})
        return self._bracket[2]

    def finish(self, jamming: dict | None, timings: dict, rows: list[dict], kernel_used: str,
               digests: dict[str, str] | None = None) -> None:
        """Mark the run complete: states.csv with delta_rho_v from the jamming record's rho_vc, the
        packings' digests (the jamming packing included), and run.json (status, timings, jamming)."""
        self._await_packing_fsync()  # a complete run's files are final: the last state's is then durable
        derive(rows, jamming.get("rho_vc") if jamming else None)
        if digests is not None:  # the record of packings/, with the jamming packing just written
            digests = dict(digests)
            if (self.path / "packings" / "jamming.npz").is_file():
                digests["jamming.npz"] = sha256_file(self.path / "packings" / "jamming.npz")
            if digests:
                atomic_write_text(self.path / "packings" / RUN_DIGESTS, digests_text(digests))
        # fsynced: once run.json says "complete", resume no longer rewrites states.csv from the checkpoint.
        atomic_write_text(self.path / "states.csv", csv_text(STATE_COLUMNS, rows))
        self._tables.forget()
        self.meta.update(status="complete", timings=timings, jamming=jamming, kernel_used=kernel_used)
        self.meta.pop("error", None)
        self._write_meta()

    def fail(self, exc: BaseException) -> None:
        """Record why the run stopped (after at least one committed state); ``--resume`` retries it."""
        self.meta.update(status="failed", error=str(exc))
        self._write_meta()

    def _write_tables(self, ck: Checkpoint, before_append=None) -> None:
        """The tables of ``ck``: appended where only rows were added (``before_append``: called inside
        states.csv's append, the fault seam's 'append' point), else rewritten whole."""
        t = self._tables
        _write_states(t, ck.rows, before_append)
        t.timings.write(t._timing_lines.lines(ck.timings))
        if ck.digests:
            t.digests.write(digests_text(ck.digests).encode("utf-8").splitlines(keepends=True))

    def _write_meta(self) -> None:
        write_json(self.path / "run.json", self.meta)
