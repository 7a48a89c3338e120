"""Run directories: a compression written state by state, atomically, resumable after a kill.

Layout of a run directory (one :class:`RunDirectory` owns it)::

    run.json        parameters, start packing (N, boundary, law), jamkit version, status, jamming point
    run.lock        advisory lock (flock on POSIX, msvcrt.locking on Windows): one writer at a time
    checkpoint.npz  the commit point: the last finished state's packing, every row so far, the timings,
                    and, once the run has jammed, the jamming bracket's two packings (springs included)
    states.csv      one row per static state (columns STATE_COLUMNS), rewritten from the checkpoint;
                    deterministic: same parameters -> same bytes, killed and resumed or not
    timings.csv     wall-clock seconds per state (TIMING_COLUMNS); the only file that measures time
    packings/       state_XXXXX.npz every ``save_every`` states and the last; bracket_lower/upper.npz;
                    jamming.npz (the refined jamming packing); SHA256SUMS, the sha256 of each of these
                    files as the run wrote it (kept in the checkpoint; names relative to packings/)

The life of a run is a small state machine: *created* (run.json, status "running", written only after
every option has been validated; a start that fails before its first state leaves nothing behind) ->
*states committed* one by one (each by one atomic rename of checkpoint.npz) -> *finished* (jamming
point refined from the bracket stored in the checkpoint, status "complete"). ``--resume`` re-enters the
machine wherever a kill left it: before the first state, between states, after the last state, or
during the refinement, and ends with the same states.csv and jamming point as a run never killed.

Derived columns are recomputed from the whole curve at every write: ``delta_rho_v`` = rho_V - rho_VC
(the first jammed state's rho_V while running; the refined rho_VC at the end; empty when the start is
already jammed, since rho_VC is then only known to lie at or below the start) and ``k_star`` (Eq. 30,
see :func:`jamkit.measure.bulk_modulus`).
"""

from __future__ import annotations

import csv
import hashlib
import io as _io
import json
import math
import os
import shutil
import signal
import tempfile
import time
import warnings
from collections.abc import Mapping
from dataclasses import asdict, dataclass, field, fields, replace
from pathlib import Path

import numpy as np

from ._version import __version__
from .boundary import BOUNDARIES
from .constants import (
    BIG_FRACTION,
    D_RHO,
    DEFAULT_BOUNDARY,
    DEFAULT_METHOD,
    DEFAULT_PROTOCOL,
    DEFAULT_TOL,
    JAMMING_PRECISION,
    LOOSE_RHO,
    RUN_N,
    RUN_RHO_END,
    RUN_RHO_START,
    SIZE_RATIO,
)
from .errors import InputError, JamkitError, RunDirectoryError
from .io import (
    RUN_DIGESTS,
    atomic_write_bytes,
    atomic_write_text,
    check_input_file,
    digests_text,
    load_packing,
    packing_arrays,
    save_packing,
    save_packing_digest,
    sha256_file,
    verify_run_files,
    write_json,
)
from .kernels import KERNELS
from .measure import bulk_modulus, is_jammed
from .packing import Packing, require_memory
from .protocols import (
    LOG_STEP_START,
    PROTOCOLS,
    PressureDropWarning,
    compress,
    compress_to,
    find_jamming_point,
    jam_at_pressure,
    refine_jamming,
    squeeze_to,
)
from .relax import METHODS, relax
from .scenarios import loose

__all__ = ["RunParams", "RunDirectory", "RunResult", "run_compression", "params_from_packing", "read_states",
           "STATE_COLUMNS", "TIMING_COLUMNS"]

RUN_FORMAT = "jamkit-run"
STATE_COLUMNS = (
    "index", "rho_v", "delta_rho_v", "d_rho", "z", "z_no_rattlers", "n_rattlers", "n_wall_contacts",
    "n_contacts", "p_wall", "p_stress", "p_stress_branch", "p_star", "k_star", "u_mean", "u2_mean",
    "cor_du", "d2_over_r2", "d2u_over_r2", "relax_steps", "relax_residual", "relax_reason", "unjammed",
)
#: timings.csv: the state, its wall-clock seconds, and the session (0 = first, k = k-th resume) that made it.
TIMING_COLUMNS = ("index", "wall_seconds", "session")
#: The most states one run may make (checked from d_rho and log_steps before it starts): each state is a
#: relaxation, a row and a packing file, so more (days of relaxations, a states.csv of megabytes) is a
#: mistyped option (log_steps = 1e9 used to ask for a 33.9 GiB density grid before the first state).
MAX_RUN_STATES = 100_000
#: A state counts as the last one when its rho_V is within this relative distance of rho_end
#: (compress lands on rho_end exactly up to round-off of the stretch ratios).
_END_RTOL = 1e-12


@dataclass(frozen=True)
class RunParams:
    """Everything that determines a compression run (units: lengths d_S, K_n force per length)."""

    n: int = RUN_N
    size_ratio: float = SIZE_RATIO
    big_fraction: float = BIG_FRACTION
    mu: float = 0.0
    seed: int = 0
    kn: float = 1.0
    boundary: str = DEFAULT_BOUNDARY
    protocol: str = DEFAULT_PROTOCOL
    rho_start: float = RUN_RHO_START
    rho_end: float = RUN_RHO_END
    d_rho: float = D_RHO
    adaptive: bool = False
    rescale_positions: bool = False
    method: str = DEFAULT_METHOD
    kernel: str | None = None
    tol: float = DEFAULT_TOL
    save_every: int = 1
    refine_jamming: bool = True
    jamming_precision: float = JAMMING_PRECISION
    from_packing: str | None = None
    stepwise_start: bool = False
    log_steps: int = 0

    def __post_init__(self) -> None:
        # Every field is checked for type as well as range: a hand-edited run.json arrives here as-is.
        def real(name: str, low: float = -math.inf, low_ok: bool = True) -> float:
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise InputError(f"{name} must be a finite number, got {v!r}.")
            if v < low or (v == low and not low_ok):
                raise InputError(f"{name} must be {'>=' if low_ok else '>'} {low:g}, got {v!r}.")
            return float(v)

        def integer(name: str, low: int) -> int:
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < low:
                raise InputError(f"{name} must be an integer >= {low}, got {v!r}.")
            return v

        def choice(name: str, options) -> None:
            v = getattr(self, name)
            if v not in options:
                raise InputError(f"{name} must be one of {', '.join(map(repr, options))}, got {v!r}.")

        if isinstance(self.n, bool) or not isinstance(self.n, int) or self.n <= 0:
            raise InputError(f"N must be a positive integer, got {self.n!r}.")
        require_memory(self.n, "a compression run")
        if isinstance(self.mu, bool) or not isinstance(self.mu, (int, float)) or not (
                math.isfinite(self.mu) and self.mu >= 0):
            raise InputError(f"friction coefficient mu must be >= 0, got {self.mu!r}.")
        if isinstance(self.kn, bool) or not isinstance(self.kn, (int, float)) or not (
                math.isfinite(self.kn) and self.kn > 0):
            raise InputError(f"K_n must be > 0, got {self.kn!r}.")
        real("size_ratio", 1.0)
        if not 0.0 <= real("big_fraction") <= 1.0:
            raise InputError(f"big_fraction must be in [0, 1], got {self.big_fraction!r}.")
        integer("seed", 0)
        choice("boundary", tuple(BOUNDARIES))
        choice("protocol", PROTOCOLS)
        choice("method", METHODS)
        choice("kernel", (None, *KERNELS))
        real("rho_start", 0.0, low_ok=False)
        if not real("rho_end") > self.rho_start:
            raise InputError(f"rho_end ({self.rho_end}) must be larger than rho_start ({self.rho_start}).")
        real("d_rho", 0.0, low_ok=False)
        real("tol", 0.0, low_ok=False)
        real("jamming_precision", 0.0, low_ok=False)
        integer("save_every", 1)
        if isinstance(self.log_steps, bool) or not isinstance(self.log_steps, int) or self.log_steps < 0:
            raise InputError(f"log_steps (points per decade, 0 = off) must be an integer >= 0, got {self.log_steps!r}.")
        if self.log_steps and (self.adaptive or self.protocol != "nonaffine"):
            raise InputError("log_steps works with the nonaffine protocol and without adaptive steps.")
        self._check_state_count()
        for name in ("adaptive", "rescale_positions", "refine_jamming", "stepwise_start"):
            if not isinstance(getattr(self, name), bool):
                raise InputError(f"{name} must be true or false, got {getattr(self, name)!r}.")
        if self.from_packing is not None and not isinstance(self.from_packing, str):
            raise InputError(f"from_packing must be a file name, got {self.from_packing!r}.")

    def _check_state_count(self) -> None:
        """Refuse a d_rho or log_steps that would make more than MAX_RUN_STATES states (an upper estimate:
        log-spaced states run from LOG_STEP_START above a jamming density that is > 0)."""
        if self.log_steps:
            decades = max(math.log10(self.rho_end / LOG_STEP_START), 0.0)
            count, what = self.log_steps * decades, (f"log_steps = {self.log_steps} states per decade over up to "
                                                     f"{decades:.1f} decades of Delta rho_V")
            fix = f"use at most {int(MAX_RUN_STATES / max(decades, 1.0))} per decade"
        else:
            count = (self.rho_end - self.rho_start) / self.d_rho
            what = f"d_rho = {self.d_rho!r} from rho_start = {self.rho_start!r} to rho_end = {self.rho_end!r}"
            fix = f"use d_rho >= {(self.rho_end - self.rho_start) / MAX_RUN_STATES:.3g}"
        if count > MAX_RUN_STATES:
            raise InputError(f"{what} would make about {count:.3g} states, more than the {MAX_RUN_STATES} a run may "
                             f"hold (each is a relaxation and a packing file); {fix}.")


def params_from_packing(path: str | os.PathLike, **overrides) -> RunParams:
    """RunParams for a compression that starts from the packing file ``path`` (``--from``).

    N, the boundary kind, the start density rho_start, the size ratio and big fraction, K_n and mu are
    the file's; ``overrides`` may change mu and K_n (the law is then replaced for the run, and run.json
    records both) and every protocol option, but not what the file fixes (N, boundary, rho_start).
    """
    p = load_packing(path)
    fixed = _start_fields(p)
    clash = [k for k in ("n", "boundary", "rho_start", "size_ratio", "big_fraction")
             if k in overrides and overrides[k] != fixed[k]]
    if clash:
        raise InputError(f"--from {str(path)!r} fixes {', '.join(clash)} (the file has "
                         + ", ".join(f"{k} = {fixed[k]!r}" for k in clash) + "); drop those options.")
    # The absolute path: a resume from another working directory must find the same file.
    fields = {**fixed, "mu": p.law.mu, "kn": p.law.kn, **overrides, "from_packing": str(Path(path).resolve())}
    return RunParams(**fields)


def _start_fields(p: Packing) -> dict:
    """The RunParams fields a start packing fixes."""
    small = float(p.radii.min())
    big = p.radii > small * (1 + 1e-9)
    return dict(n=p.n, boundary=p.boundary.kind, rho_start=float(p.rho_v),
                size_ratio=float(p.radii.max() / small), big_fraction=float(big.mean()))


def _start_record(path: str, p: Packing, run_law) -> dict:
    """What run.json says about a ``--from`` start: the file (path, sha256) and its N, boundary and law."""
    law = p.law
    return {
        "file": str(Path(path).resolve()), "sha256": hashlib.sha256(Path(path).read_bytes()).hexdigest(),
        "n": p.n, "rho_v": float(p.rho_v), "boundary": {"kind": p.boundary.kind, "size": float(p.boundary.size)},
        "law": {"kn": law.kn, "mu": law.mu, "ks_ratio": law.ks_ratio, "normal_damping": law.normal_damping,
                "tangential_damping": law.tangential_damping},
        "law_replaced": run_law != (law.kn, law.mu),
    }


@dataclass
class RunResult:
    """What :func:`run_compression` returns: the rows of states.csv, the jamming point (dict or None;
    its ``kind`` is explained in :func:`_jamming`), the timings in seconds (run.json), the directory and
    the per-state wall-clock seconds (the rows of timings.csv)."""

    rows: list[dict]
    jamming: dict | None
    timings: dict = field(default_factory=dict)
    directory: Path | None = None
    state_timings: list[dict] = field(default_factory=list)  # the rows of timings.csv


@dataclass
class Checkpoint:
    """The committed state of a run: the last finished packing, every row and timing so far, the seconds
    spent compressing (summed over sessions), and the jamming bracket once there is one: the packings of
    the last unjammed and the first jammed state (``bracket`` holds their state indices)."""

    packing: Packing
    rows: list[dict]
    timings: list[dict]
    elapsed: float = 0.0
    bracket: tuple[int, int] | None = None
    lower: Packing | None = None
    upper: Packing | None = None
    digests: dict[str, str] = field(default_factory=dict)  # packings/ file name -> sha256 of what was written


# --- file helpers -----------------------------------------------------------------------------------

def _csv_cell(v) -> str:
    """A states.csv cell: floats by repr (they read back bit for bit), None as an empty cell."""
    if v is None:
        return ""
    if isinstance(v, float):
        return repr(v)
    return str(v)


def _csv_text(columns, rows: list[dict]) -> str:
    buf = _io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(columns)
    for r in rows:
        w.writerow([_csv_cell(r.get(k)) for k in columns])
    return buf.getvalue()


def _to_float(text: str | None) -> float:
    if text is None:
        return math.nan
    text = text.strip()
    if text == "" or text.lower() in ("none", "null", "nan", "na"):
        return math.nan
    try:
        return float(text)
    except ValueError:
        return math.nan


def read_states(path: str | os.PathLike) -> dict[str, np.ndarray]:
    """Read a run's ``states.csv`` (``path`` is the file or its run directory) into a dict of float
    columns; empty, 'None' or non-numeric cells (e.g. ``relax_reason``) become NaN. A file cut mid-row
    (a row with fewer cells than the header, or no final newline) raises :class:`RunDirectoryError`
    naming the line.

    >>> import tempfile, pathlib
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     f = pathlib.Path(tmp) / "states.csv"
    ...     _ = f.write_text("rho_v,p_star\\n0.8,0\\n0.85,\\n")
    ...     cols = read_states(f)
    >>> cols["rho_v"].tolist(), bool(np.isnan(cols["p_star"][1]))
    ([0.8, 0.85], True)
    """
    path = Path(path)
    if path.is_dir():
        path = path / "states.csv"
    check_input_file(path, "states file")  # a FIFO named states.csv would block the read
    verify_run_files(path.parent)  # the packings beside it are the ones the run wrote (no record: not checked)
    try:
        with open(path, newline="", encoding="utf-8") as fh:
            text = fh.read()
        reader = csv.reader(_io.StringIO(text))
        names = next(reader, None)
        rows = list(reader)
    except OSError as exc:
        raise RunDirectoryError(f"cannot read {str(path)!r} ({exc.strerror}).") from None
    except (csv.Error, UnicodeDecodeError) as exc:
        raise RunDirectoryError(f"{str(path)!r} is not a readable CSV file ({exc}).") from None
    if not names:
        raise RunDirectoryError(f"{str(path)!r} is empty; a run writes a header line and one row per state.")
    # A run writes whole lines, each ending in a newline; a short row or a missing final newline means
    # the file was cut (a copy interrupted, a disk full) and its last state must not be read as data.
    for k, row in enumerate(rows, start=2):
        if len(row) != len(names):
            raise RunDirectoryError(f"{str(path)!r} line {k} has {len(row)} of {len(names)} columns: the file "
                                    "is cut or damaged; rewrite it from the run (jamkit compress --resume).")
    if not text.endswith("\n"):
        raise RunDirectoryError(f"{str(path)!r} line {len(rows) + 1} does not end in a newline: the file was "
                                "cut mid-row; rewrite it from the run (jamkit compress --resume).")
    return {name.strip(): np.array([_to_float(r[i]) for r in rows], dtype=float) for i, name in enumerate(names)}


def _save_recorded(ck: Checkpoint, path: Path, p: Packing) -> None:
    """Save a packing file of the run and record its sha256 in ``ck.digests`` (committed with ``ck``)."""
    ck.digests[path.name] = save_packing_digest(p, path)


def _save_checkpoint(path: Path, p: Packing, arrays: dict) -> None:
    """The commit point of a state: its packing and the run's bookkeeping ``arrays``, in one atomic file
    (uncompressed: it is rewritten at every state)."""
    save_packing(p, path, compress=False, **arrays)


def _write_states(path: Path, rows: list[dict]) -> None:
    _write_derived(path, _csv_text(STATE_COLUMNS, rows))


def _write_derived(path: Path, text: str) -> None:
    """Replace ``path`` atomically (temporary file + rename) but without fsync: states.csv and
    timings.csv are derived from the checkpoint (which is fsynced) and rewritten from it on resume, so
    only the checkpoint needs to survive a crash of the machine; a killed process loses no page cache.
    A state then costs two fsyncs (checkpoint, packing file) instead of four: fsync was a third of the
    time of ``benchmarks/compression.py --quick`` on a busy disk."""
    atomic_write_bytes(path, text.encode("utf-8"), fsync=False)


def _packing_bytes(p: Packing) -> np.ndarray:
    """A packing as the bytes of its .npz file (to nest the bracket packings inside the checkpoint)."""
    buf = _io.BytesIO()
    np.savez(buf, **packing_arrays(p))
    return np.frombuffer(buf.getvalue(), dtype=np.uint8)


def _packing_from_bytes(data: np.ndarray) -> Packing:
    with tempfile.TemporaryDirectory() as tmp:
        f = Path(tmp) / "p.npz"
        f.write_bytes(data.tobytes())
        return load_packing(f)


def _kill_point(name: str) -> None:
    """Test hook: ``JAMKIT_TEST_KILL_AT=name:k`` SIGKILLs this process at the k-th pass through the point
    ``name`` ('start', 'checkpoint', 'commit', 'refined'); with ``JAMKIT_TEST_KILL_TOKEN=FILE`` only the
    first process to create FILE dies (to kill one ensemble worker once). Unset, it costs a dict lookup."""
    spec = os.environ.get("JAMKIT_TEST_KILL_AT")
    if not spec:
        return
    _KILL_COUNTS[name] = _KILL_COUNTS.get(name, 0) + 1
    for item in spec.split(","):
        point, _, k = item.partition(":")
        if point == name and _KILL_COUNTS[name] == int(k or 1):
            token = os.environ.get("JAMKIT_TEST_KILL_TOKEN")
            if token:
                try:
                    os.close(os.open(token, os.O_CREAT | os.O_EXCL | os.O_WRONLY))
                except FileExistsError:
                    return
            os.kill(os.getpid(), signal.SIGKILL)


_KILL_COUNTS: dict[str, int] = {}


def _row(st) -> tuple[dict, dict]:
    """The states.csv row and the timings.csv row of a compression state."""
    m, rep = st.measures, st.relax_report
    row = {k: m.get(k) for k in STATE_COLUMNS if k in m}
    row.update(index=st.index, d_rho=float(st.d_rho),
               relax_steps=rep.steps if rep else 0, relax_residual=float(rep.residual) if rep else None,
               relax_reason=rep.reason if rep else "none")
    if isinstance(row.get("relax_residual"), float) and not math.isfinite(row["relax_residual"]):
        row["relax_residual"] = None
    return row, {"index": st.index, "wall_seconds": float(st.wall_seconds)}


def _derive(rows: list[dict], rho_vc: float | None) -> None:
    """Fill the derived columns delta_rho_v, k_star and unjammed from the whole curve (in place)."""
    rho = np.array([r["rho_v"] for r in rows])
    ps = np.array([r["p_star"] for r in rows])
    k = bulk_modulus(rho, ps) if len(rows) else []
    for r, kk in zip(rows, k):
        r["k_star"] = float(kk)
        r["delta_rho_v"] = None if rho_vc is None else float(r["rho_v"] - rho_vc)
    for r, why in zip(rows, _unjammed(rows)):
        r["unjammed"] = why


def _unjammed(rows: list[dict]) -> list[str | None]:
    """Per row, why the state has left the jammed branch, or None: a state whose P* is zero (not
    jammed, :func:`jamkit.measure.is_jammed`) after an earlier jammed state (the latest is named).
    Such a state is recorded as it is and marked; its delta_rho_v is still measured from the run's
    jamming point, which it has left (the mark says so; the jamming point is not re-found)."""
    out, jammed_at = [], None
    for r in rows:
        if is_jammed(r["p_star"]):
            jammed_at = r["index"]
            out.append(None)
        elif jammed_at is not None:
            out.append(f"P* = {r['p_star']:.3g} (zero: not above ZERO_PRESSURE) after the jammed state {jammed_at}; "
                       "the packing has left the jamming point that delta_rho_v is measured from")
        else:
            out.append(None)
    return out


def _warn_unjammed(rows: list[dict], before: int) -> None:
    """Warn once per run, when the first unjammed state is among ``rows[before:]`` (just recorded)."""
    marked = [k for k, r in enumerate(rows) if r.get("unjammed")]
    if marked and marked[0] >= before:
        r = rows[marked[0]]
        warnings.warn(f"state {r['index']} (rho_V = {r['rho_v']:.6g}) unjammed: {r['unjammed']}; it is marked in "
                      "the unjammed column of states.csv.", PressureDropWarning, stacklevel=3)


def _first_jammed(rows: list[dict]) -> int | None:
    for i, r in enumerate(rows):
        if is_jammed(r["p_star"]):
            return i
    return None


def _is_last(rho_v: float, par: RunParams) -> bool:
    return rho_v >= par.rho_end * (1 - _END_RTOL)


# --- the run directory ------------------------------------------------------------------------------

class RunDirectory:
    """A run directory and the one process allowed to write it (see the module docstring).

    Use :meth:`create` for a new run (after validating everything: it leaves nothing behind if it
    fails) or :meth:`open` to resume one; both take the advisory lock, released by :meth:`close` (or
    leaving a ``with`` block). :meth:`commit` records one finished state atomically; :meth:`finish`
    writes the jamming point and marks the run complete.
    """

    LOCK = "run.lock"

    def __init__(self, path: Path, meta: dict, created: bool = False):
        self.path, self.meta, self._created_dir = path, meta, created
        self._lock_fd: int | None = None
        self._committed = False

    # -- lifecycle ----------------------------------------------------------------------------------
    @classmethod
    def create(cls, path: str | os.PathLike, par: RunParams, start: dict | None = None) -> "RunDirectory":
        """Create a new run directory for ``par`` (``start``: the ``--from`` record) and lock it.

        ``path`` must not exist or be an empty directory. run.json is serialised before anything
        touches the disk, so parameters JSON cannot hold (inf, nan) are refused without debris."""
        d = Path(path)
        meta = {"format": RUN_FORMAT, "jamkit_version": __version__, "params": asdict(par), "start": start,
                "status": "running", "timings": {}, "jamming": None}
        try:
            json.dumps(meta, allow_nan=False)
        except ValueError:
            bad = [k for k, v in asdict(par).items() if isinstance(v, float) and not math.isfinite(v)]
            raise InputError(f"run parameters must be finite numbers ({', '.join(bad) or 'a value'} is not).") from None
        _check_empty(d, allow={cls.LOCK})  # a lock file alone: a start killed before writing run.json
        try:
            created = not d.exists()
            d.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise RunDirectoryError(f"cannot create the run directory {str(d)!r} ({exc.strerror}); "
                                    "choose another --out.") from None
        rd = cls(d, meta, created)
        try:
            rd._lock()
            _check_empty(d, allow={cls.LOCK})  # another process may have started here before we locked
            rd._write_meta()
        except BaseException:
            rd.discard()
            raise
        _kill_point("start")
        return rd

    @classmethod
    def open(cls, path: str | os.PathLike) -> "RunDirectory":
        """Open an existing run directory to resume it (locks it, and rewrites states.csv and
        timings.csv of an unfinished run from the checkpoint, in case a kill fell between the commit and
        those writes)."""
        d = Path(path)
        meta = _read_meta(d)
        rd = cls(d, meta)
        _ = rd.params  # validate the stored parameters and checkpoint before anything is touched
        rd.checkpoint()
        # The committed states' files must be the run's own; a state file saved but not yet committed
        # (a kill between the two) is not in the record and is written again.
        verify_run_files(d, states_only=True, allow_unrecorded=True)
        rd._lock()
        try:
            ck = rd.checkpoint()  # again under the lock: another writer may have committed meanwhile
            if ck is not None and rd.status != "complete":  # a complete run's states.csv is final
                rd._write_tables(ck)
        except BaseException:
            rd.close()
            raise
        return rd

    def close(self) -> None:
        if self._lock_fd is not None:
            os.close(self._lock_fd)  # closing the descriptor releases the flock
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
        try:
            return RunParams(**self.meta["params"])
        except (TypeError, KeyError, InputError) as exc:
            raise RunDirectoryError(f"{str(self.path / 'run.json')!r} holds no valid run parameters ({exc}).") from None

    @property
    def status(self) -> str:
        return self.meta.get("status", "running")

    def checkpoint(self) -> Checkpoint | None:
        """The last committed state, or None when no state was finished yet."""
        path = self.path / "checkpoint.npz"
        if not path.is_file():
            return None
        try:
            p = load_packing(path)
            with np.load(path, allow_pickle=False) as z:
                extra = json.loads(str(z["run_extra"]))
                rows = json.loads(str(z["run_rows"]))
                lower = _packing_from_bytes(z["bracket_lower"]) if "bracket_lower" in z.files else None
                upper = _packing_from_bytes(z["bracket_upper"]) if "bracket_upper" in z.files else None
            bracket = tuple(extra["bracket"]) if extra.get("bracket") else None
            digests = extra.get("digests")
            if digests is None:  # written by jamkit before the digests: take the files as they are now
                digests = {f.name: sha256_file(f) for f in sorted((self.path / "packings").glob("*.npz"))}
            timings = extra.get("timings")
            if timings is None:  # written by jamkit before timings.csv: the timings were a column
                timings = [{"index": r["index"], "wall_seconds": r.pop("wall_seconds", None), "session": 0}
                           for r in rows]
            if bracket is not None and lower is None:  # ... and kept the bracket in packings/ only
                lower, upper = (load_packing(self.path / "packings" / f"state_{i:05d}.npz") for i in bracket)
            return Checkpoint(p, rows, timings, extra["elapsed"], bracket, lower, upper, dict(digests))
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
        ck = self.checkpoint()
        return RunResult(ck.rows if ck else [], self.meta.get("jamming"), self.meta.get("timings") or {}, self.path,
                         ck.timings if ck else [])

    # -- writing -----------------------------------------------------------------------------------
    def commit(self, ck: Checkpoint, save_packing_file: bool) -> None:
        """Record the state ``ck.packing`` (the last of ``ck.rows``) atomically: the checkpoint's rename is
        the commit; states.csv and timings.csv follow from it."""
        index = ck.rows[-1]["index"]
        if save_packing_file:
            _save_recorded(ck, self.path / "packings" / f"state_{index:05d}.npz", ck.packing)
        extra = {"timings": ck.timings, "elapsed": ck.elapsed, "bracket": list(ck.bracket) if ck.bracket else None,
                 "digests": ck.digests}
        arrays = {"run_rows": np.array(json.dumps(ck.rows, allow_nan=True)), "run_extra": np.array(json.dumps(extra))}
        if ck.lower is not None:
            arrays.update(bracket_lower=_packing_bytes(ck.lower), bracket_upper=_packing_bytes(ck.upper))
        (self.path / "packings").mkdir(exist_ok=True)
        _save_checkpoint(self.path / "checkpoint.npz", ck.packing, arrays)
        self._committed = True
        _kill_point("checkpoint")
        self._write_tables(ck)
        _kill_point("commit")

    def finish(self, jamming: dict | None, timings: dict, rows: list[dict], kernel_used: str,
               digests: dict[str, str] | None = None) -> None:
        rho_vc = jamming.get("rho_vc") if jamming else None
        _derive(rows, rho_vc)
        if digests is not None:  # the record of packings/, with the jamming packing just written
            digests = dict(digests)
            if (self.path / "packings" / "jamming.npz").is_file():
                digests["jamming.npz"] = sha256_file(self.path / "packings" / "jamming.npz")
            if digests:
                atomic_write_text(self.path / "packings" / RUN_DIGESTS, digests_text(digests))
        # fsynced: once run.json says "complete", resume no longer rewrites states.csv from the checkpoint.
        atomic_write_text(self.path / "states.csv", _csv_text(STATE_COLUMNS, rows))
        self.meta.update(status="complete", timings=timings, jamming=jamming, kernel_used=kernel_used)
        self.meta.pop("error", None)
        self._write_meta()

    def fail(self, exc: BaseException) -> None:
        """Record why the run stopped (after at least one committed state); ``--resume`` retries it."""
        self.meta.update(status="failed", error=str(exc))
        self._write_meta()

    def _write_tables(self, ck: Checkpoint) -> None:
        _write_states(self.path / "states.csv", ck.rows)
        _write_derived(self.path / "timings.csv", _csv_text(TIMING_COLUMNS, ck.timings))
        if ck.digests:
            _write_derived(self.path / "packings" / RUN_DIGESTS, digests_text(ck.digests))

    def _write_meta(self) -> None:
        write_json(self.path / "run.json", self.meta)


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


# --- the run ----------------------------------------------------------------------------------------

def _start_packing(par: RunParams, start: Packing | None) -> tuple[Packing, float]:
    """The packing the recorded compression starts from, and the seconds it took to prepare it."""
    t = time.perf_counter()
    if start is not None:
        if start.law.mu != par.mu or start.law.kn != par.kn:
            # Only what the options change: ks_ratio and the damping coefficients stay the file's.
            start = start.replace(law=replace(start.law, kn=par.kn, mu=par.mu))
        return start, time.perf_counter() - t
    base = loose(par.n, par.seed, rho_v=min(LOOSE_RHO, par.rho_start), mu=par.mu, kn=par.kn, boundary=par.boundary,
                 size_ratio=par.size_ratio, big_fraction=par.big_fraction)
    if par.protocol != "nonaffine":
        jp = find_jamming_point(base, d_rho=max(par.d_rho, 0.002), precision=par.jamming_precision,
                                method=par.method, tol=par.tol, kernel=par.kernel)
        return jp.packing, time.perf_counter() - t
    if par.rho_start > base.rho_v and par.stepwise_start:
        # The paper's protocol: compressed in steps of d_rho from the loose start (not recorded).
        base = compress_to(base, par.rho_start, par.d_rho, method=par.method, tol=par.tol, kernel=par.kernel,
                           rescale_positions=par.rescale_positions)
    elif par.rho_start > base.rho_v:
        # Preparing the start: an affine squeeze and one relaxation (the paper's path to rho_start
        # is not recorded; its cost is reported separately as start_seconds).
        base, _ = relax(squeeze_to(base, par.rho_start), method=par.method, tol=par.tol, kernel=par.kernel)
    if par.log_steps:
        # Log-spaced steps start from a pressure-targeted jamming packing (P* ~ P_TARGET).
        base = jam_at_pressure(base, d_rho=par.d_rho, method=par.method, tol=par.tol, kernel=par.kernel,
                               rescale_positions=par.rescale_positions).packing
    return base, time.perf_counter() - t


def _load_start(par: RunParams) -> Packing | None:
    """The ``--from`` packing, checked against ``par`` (which must carry the file's N, boundary, rho_start;
    :func:`params_from_packing` builds such params)."""
    if not par.from_packing:
        return None
    p = load_packing(par.from_packing)
    fixed = _start_fields(p)
    bad = [k for k in ("n", "boundary") if getattr(par, k) != fixed[k]]
    if not math.isclose(par.rho_start, fixed["rho_start"], rel_tol=1e-12):
        bad.append("rho_start")
    if bad:
        raise InputError(f"the start packing {par.from_packing!r} has " + ", ".join(f"{k} = {fixed[k]!r}" for k in bad)
                         + " but the run parameters say " + ", ".join(f"{k} = {getattr(par, k)!r}" for k in bad)
                         + "; build them with jamkit.runs.params_from_packing.")
    return p


def run_compression(out: str | Path, par: RunParams | None = None, *, resume: bool | str = False,
                    given: Mapping | None = None, progress: bool = False) -> RunResult:
    """Run (or resume) a compression into run directory ``out``; see the module docstring.

    ``resume=False`` starts a new run (``out`` must not exist or be empty); ``True`` continues the run in
    ``out`` with its own parameters (``par`` must be None or equal to them); ``"auto"`` starts, resumes,
    or returns a complete run with parameters ``par`` as it is. A ``--from`` start is given by
    ``par.from_packing`` (see :func:`params_from_packing`). ``given``: on resume, some run parameters
    (field name -> value, e.g. the options typed with ``--resume``) that must equal the run's own
    (:meth:`RunDirectory.check_resume`).
    """
    d = Path(out)
    if resume not in (False, True, "auto"):
        raise InputError(f"resume must be False, True or 'auto', got {resume!r}.")
    if resume == "auto":
        resume = (d / "run.json").is_file()
    if resume:
        rd = RunDirectory.open(d)
        try:
            rd.check_resume({**(asdict(par) if par is not None else {}), **(given or {})})
        except BaseException:
            rd.close()
            raise
        par = rd.params
        if rd.status == "complete":
            with rd:
                return rd.result()
        start = None  # loaded by _run if no state was committed yet
    else:
        par = par or RunParams()
        start = _load_start(par)
        if start is not None and not par.rho_end > start.rho_v:
            raise InputError(f"rho_end = {par.rho_end!r} must exceed the start packing's rho_V = {start.rho_v:.6g}.")
        record = _start_record(par.from_packing, start, (par.kn, par.mu)) if start is not None else None
        rd = RunDirectory.create(d, par, record)
    with rd:
        try:
            return _run(rd, par, start, progress)
        except BaseException as exc:
            if not rd._committed and rd.checkpoint() is None and not resume:
                rd.discard()
            elif isinstance(exc, JamkitError):
                rd.fail(exc)
            raise


def _run(rd: RunDirectory, par: RunParams, start: Packing | None, progress: bool) -> RunResult:
    timings = dict(rd.meta.get("timings") or {})
    ck = rd.checkpoint()
    session = 0 if ck is None else max((t.get("session", 0) for t in ck.timings), default=-1) + 1
    if ck is None:
        p, start_s = _start_packing(par, start if start is not None else _load_start(par))
        timings["start_seconds"] = start_s
        rd.meta["timings"] = timings
        rd._write_meta()
        ck = Checkpoint(p, [], [])
    t_run, elapsed0 = time.perf_counter(), ck.elapsed
    fresh, replay = not ck.rows, None
    if not fresh and not _is_last(ck.rows[-1]["rho_v"], par) and not _resumable_from_any_state(par):
        # The compression carries state of its own that the checkpoint does not hold: recompute the
        # path from the start, checking it against the recorded states, and go on from there.
        replay = Checkpoint(ck.packing, ck.rows, ck.timings)
        ck = Checkpoint(_start_packing(par, _load_start(par))[0], [], [], elapsed=ck.elapsed, digests=ck.digests)
        fresh = True
    if fresh or not _is_last(ck.rows[-1]["rho_v"], par):
        _compress_into(rd, par, ck, fresh, session, t_run, elapsed0, progress, replay)
    timings["compression_seconds"] = ck.elapsed  # summed over sessions
    jamming = _jamming(rd, par, ck, timings)
    rd.finish(jamming, timings, ck.rows, _kernel_name(par.kernel), ck.digests)
    return RunResult(ck.rows, jamming, timings, rd.path, ck.timings)


def _resumable_from_any_state(par: RunParams) -> bool:
    """Whether :func:`jamkit.protocols.compress` continues from any recorded state exactly as it would
    have gone on: its next states then depend only on the state's packing, index and the first jammed
    rho_V. Not so with ``adaptive`` (a fine walk towards a target set before the kill) or 'affine-fixed'
    (the contact set of the start state); those resume by replaying the path from the start, and so
    does any option not listed in :data:`_MEMORYLESS_OPTIONS` that is set away from its default (a
    new step schedule is replayed until it is shown to be memoryless and listed)."""
    if par.protocol not in ("nonaffine", "affine") or par.adaptive:
        return False
    return all(f.name in _MEMORYLESS_OPTIONS or getattr(par, f.name) == f.default for f in fields(RunParams))


#: RunParams fields whose values keep a compression resumable from any recorded state.
_MEMORYLESS_OPTIONS = frozenset({
    "n", "size_ratio", "big_fraction", "mu", "seed", "kn", "boundary", "protocol", "rho_start", "rho_end",
    "d_rho", "adaptive", "rescale_positions", "method", "kernel", "tol", "save_every", "refine_jamming",
    "jamming_precision", "from_packing", "stepwise_start",
})


def _same_row(row: dict, recorded: dict) -> bool:
    """``row`` equals the recorded one in every column it has (derived columns aside), NaN == NaN."""
    keys = sorted(row)
    return json.dumps([row[k] for k in keys]) == json.dumps([recorded.get(k) for k in keys])


def _compress_into(rd, par, ck: Checkpoint, fresh: bool, session: int, t_run: float, elapsed0: float,
                   progress: bool, replay: Checkpoint | None = None) -> None:
    """Compress from the checkpoint's state to rho_end, committing every state into ``ck`` and ``rd``.
    With ``replay`` (the recorded checkpoint), ``ck`` is the start and the states already recorded are
    recomputed, checked and kept with their original timings, not committed again."""
    p0 = ck.packing
    bar = _progress(par, p0.rho_v, progress)
    fj = _first_jammed(ck.rows)
    states = compress(
        p0, par.rho_end, par.d_rho, protocol=par.protocol, adaptive=par.adaptive,
        rescale_positions=par.rescale_positions, method=par.method, tol=par.tol, kernel=par.kernel,
        start_index=ck.rows[-1]["index"] if ck.rows else 0,
        rho_first_jammed=None if fj is None else ck.rows[fj]["rho_v"], relax_start=fresh,
        log_steps=par.log_steps or None, rho_jamming=ck.rows[0]["rho_v"] if ck.rows else None,
    )
    if not fresh:
        next(states)  # the checkpoint state itself is already recorded
    for st in states:
        row, timing = _row(st)
        prev = ck.packing
        replaying = replay is not None and len(ck.rows) < len(replay.rows)
        if replaying:
            recorded = replay.rows[len(ck.rows)]
            if not _same_row(row, recorded):
                raise RunDirectoryError(f"resuming {str(rd.path)!r} did not reproduce its recorded state "
                                        f"{recorded.get('index')} (another jamkit version or machine?); "
                                        "start the run afresh in a new --out.")
            ck.rows.append(recorded)
            ck.timings.append(replay.timings[len(ck.rows) - 1])
        else:
            ck.rows.append(row)
            ck.timings.append({**timing, "session": session})
        fj = _first_jammed(ck.rows)
        if fj is not None and fj == len(ck.rows) - 1 and fj > 0:
            # The first jammed state: keep the bracket (last unjammed, first jammed) with the checkpoint.
            ck.bracket, ck.lower, ck.upper = (ck.rows[fj - 1]["index"], st.index), prev, st.packing
            _save_recorded(ck, rd.path / "packings" / "bracket_lower.npz", prev)
            _save_recorded(ck, rd.path / "packings" / "bracket_upper.npz", st.packing)
        ck.packing = st.packing
        _derive(ck.rows, None if fj is None else ck.rows[fj]["rho_v"])
        if not replaying:
            _warn_unjammed(ck.rows, len(ck.rows) - 1)
        ck.elapsed = elapsed0 + time.perf_counter() - t_run
        if not replaying:
            rd.commit(ck, st.index % par.save_every == 0 or _is_last(st.rho_v, par))
        if bar is not None:
            bar.update(max(round((st.rho_v - p0.rho_v) * 1e4) - bar.n, 0))
            bar.set_postfix_str(f"rho_V={st.rho_v:.4f} Z={st.measures['z']:.3f} P*={st.measures['p_star']:.3e}")
    if bar is not None:
        bar.close()


def _jamming(rd: RunDirectory, par: RunParams, ck: Checkpoint, timings: dict) -> dict | None:
    """The run's jamming point, as a dict whose ``kind`` says which it is:

    * 'refined': bisected inside the run's own bracket (last unjammed, first jammed state), starting
      from the stored lower packing (:func:`jamkit.protocols.refine_jamming`); rho_VC is the midpoint of
      the final bracket (the protocol's kind 'bracketed', bisected);
    * 'bracketed': refinement switched off; rho_VC is the midpoint of the run's own bracket, so that every
      jammed state has Delta rho_V > 0;
    * 'at_or_below_start': the start state is already jammed; rho_VC is only bounded, ``rho_vc`` is None
      and ``rho_vc_upper_bound`` the start's rho_V;
    * 'affine_start': the affine protocols start at a jamming packing found beforehand;
    * 'pressure-targeted' / 'given_start': a log-steps run starts at its jamming packing (found by
      :func:`jamkit.protocols.jam_at_pressure`, or the ``--from`` packing);
    None when the run never jammed.
    """
    rows = ck.rows
    if not rows:
        return None
    if par.protocol != "nonaffine":
        return {"kind": "affine_start", "rho_vc": rows[0]["rho_v"], "z_c": rows[0]["z"],
                "z_c_no_rattlers": rows[0]["z_no_rattlers"], "p_star": rows[0]["p_star"],
                "note": "start state of the affine protocol"}
    if par.log_steps:
        # A log-steps run starts at its jamming packing: pressure-targeted (jam_at_pressure), or the
        # --from packing the user gives as one; Delta rho_V is measured from it.
        r0 = rows[0]
        kind = "given_start" if par.from_packing else "pressure-targeted"
        return {"kind": kind, "rho_vc": r0["rho_v"], "p_star": r0["p_star"], "z_c": r0["z"],
                "z_c_no_rattlers": r0["z_no_rattlers"],
                "note": "log-spaced steps start at this jamming packing; delta_rho_v is measured from it"}
    fj = _first_jammed(rows)
    if fj is None:
        return None
    if fj == 0:
        return {"kind": "at_or_below_start", "rho_vc": None, "rho_vc_upper_bound": rows[0]["rho_v"],
                "p_star_start": rows[0]["p_star"], "z_c": None, "z_c_no_rattlers": None,
                "note": "the start packing is already jammed; start from a looser packing to locate rho_VC"}
    lo_i, hi_i = ck.bracket
    if not par.refine_jamming:
        r = rows[fj]
        return {"kind": "bracketed", "rho_vc": 0.5 * (rows[fj - 1]["rho_v"] + r["rho_v"]), "rho_packing": r["rho_v"],
                "z_c": r["z"], "z_c_no_rattlers": r["z_no_rattlers"],
                "p_star": r["p_star"], "bracket": [rows[fj - 1]["rho_v"], r["rho_v"]], "bracket_states": [lo_i, hi_i]}
    t = time.perf_counter()
    jp = refine_jamming(ck.lower, ck.upper.rho_v, ck.upper, precision=par.jamming_precision, method=par.method,
                        tol=par.tol, kernel=par.kernel, rescale_positions=par.rescale_positions)
    _kill_point("refined")
    save_packing(jp.packing, rd.path / "packings" / "jamming.npz")
    timings["jamming_seconds"] = time.perf_counter() - t
    return {**jp.as_dict(), "kind": "refined", "bracket_states": [lo_i, hi_i],
            **_jamming_record(jp, rows, fj, par)}


#: What run.json says for each reason the bisection stopped (JammingPoint.stopped).
_STOP_NOTES = {
    "converged_width": "the bracket reached jamming_precision",
    "trial_not_converged": "a trial did not reach equilibrium within its step limit, so neither end could move "
                           "to it (n_unconverged); the bracket is wider than jamming_precision",
    "step_budget": "the trial budget (JAMMING_MAX_HALVINGS halvings of the run's own bracket) was spent before "
                   "the bracket reached jamming_precision",
}


def _jamming_record(jp, rows: list[dict], fj: int, par: RunParams) -> dict:
    """What a refined jamming point adds to run.json: why the bisection stopped, whether the refinement
    learnt anything below the first jammed state, Z_C read three ways, and rho_VC extrapolated from every
    jammed state (the refinement's and the run's) with a check against the bracket."""
    from .protocols import extrapolate_contact_number, extrapolate_jamming  # kept beside the one user

    lo, hi = jp.bracket
    jammed_rows = [(r["rho_v"], r["p_star"], r["z"]) for r in rows[fj:] if is_jammed(r["p_star"])]
    points = dict((float(rho), float(ps)) for rho, ps in jp.jammed_points)
    points.update((float(rho), float(ps)) for rho, ps, _ in jammed_rows)
    rho_x = extrapolate_jamming(list(points), list(points.values())) if len(points) >= 2 else None
    zs = [(jp.p_star, jp.z_c)] + [(ps, z) for rho, ps, z in jammed_rows if rho != jp.rho_packing]
    record = {
        "bracket_width": float(hi - lo),
        "stopped": jp.stopped,
        "stopped_because": _STOP_NOTES[jp.stopped],
        "trial_below_first_jammed_jammed": jp.jammed_trials > 0,
        "rho_vc_extrapolated": rho_x,
        "rho_vc_extrapolated_in_bracket": None if rho_x is None else bool(lo <= rho_x <= hi),
        "z_c_readings": {
            "first_jammed_state": rows[fj]["z"],
            "refined_packing": jp.z_c,
            "extrapolated_p_star_to_0": extrapolate_contact_number(*zip(*zs)),
        },
        "z_c_note": ("z_c is refined_packing's (packings/jamming.npz, P* = p_star). The paper's Z_C ~ 3.79 (mu = 0) is "
                     "the contact number at the jamming point itself (Fig. 5, the Z_C of its fit Z = Z_C + Z_C "
                     "sqrt(Delta rho_V)); the paper does not say at which P* it read it. The reading that "
                     "matches that definition is extrapolated_p_star_to_0 (the line Z = Z_C + b sqrt(P*) through "
                     "the three jammed states of lowest P*); the other two are read at a finite P* above it."),
    }
    notes = []
    if not record["trial_below_first_jammed_jammed"] and par.mu > 0:
        notes.append("no trial below the run's first jammed state jammed: the refinement is uninformative here; "
                     "the jamming point is the first jammed state's path-dependent onset (rho_VC only bounded "
                     "by the bracket, whose upper end is that state)")
    if rho_x is None:
        notes.append("rho_vc_extrapolated is null: fewer than two jammed densities, or P* does not rise with rho_V")
    elif not record["rho_vc_extrapolated_in_bracket"]:
        notes.append(f"rho_vc_extrapolated = {rho_x:.8g} lies outside the bracket [{lo:.8g}, {hi:.8g}]: P* is not "
                     "linear in rho_V through the first jammed states (contacts still form there), so the "
                     "bracket's midpoint, not the line, is the jamming point")
    if notes:
        record["jamming_notes"] = notes
    return record


def _progress(par: RunParams, rho0: float, enabled: bool):
    if not enabled:
        return None
    from tqdm import tqdm

    # Progress counts rho_V in units of 1e-4 (integers: no float round-off past 100 %).
    bar = tqdm(total=round((par.rho_end - rho0) * 1e4), desc=f"compress N={par.n} mu={par.mu}",
               bar_format="{desc}: {percentage:3.0f}%|{bar}| {elapsed}<{remaining} {postfix}", leave=True,
               mininterval=0.5)
    return bar


def _kernel_name(kernel: str | None) -> str:
    from .kernels import get_kernel
    return get_kernel(kernel).NAME
