"""Run directories: a compression written state by state, atomically, resumable after a kill.

Layout of a run directory::

    run.json        every parameter, seed, jamkit version, kernel and method, timings, status, jamming
    states.csv      one row per static state (columns STATE_COLUMNS); derived from the checkpoint
    checkpoint.npz  the last finished state's packing plus all rows so far: the single commit point
    packings/       state_XXXXX.npz every ``save_every`` states, the last state, and the jamming bracket

Each finished state is committed by one atomic rename of ``checkpoint.npz``; ``states.csv`` is then
rewritten from it (also atomically). A run killed at any moment resumes from the checkpoint and ends
with the same ``states.csv`` as an uninterrupted run (``wall_seconds`` aside, which measures time).
Derived columns are recomputed from the whole curve at every write: ``delta_rho_v`` = rho_V - rho_VC
(first jammed state's rho_V while running; the bisected rho_VC at the end) and ``k_star`` (Eq. 30, see
:func:`jamkit.measure.bulk_modulus`).
"""

from __future__ import annotations

import csv
import io as _io
import json
import math
import os
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from . import __version__
from .errors import InputError, RunDirectoryError
from .io import atomic_write_text, load_packing, save_packing, write_json
from .measure import bulk_modulus, is_jammed
from .packing import Packing
from .protocols import PROTOCOLS, compress, compress_to, find_jamming_point, jam_at_pressure, refine_jamming
from .relax import METHODS, relax
from .scenarios import loose, squeeze

__all__ = ["RunParams", "run_compression", "read_states", "STATE_COLUMNS"]

RUN_FORMAT = "jamkit-run"
LOOSE_RHO = 0.4
STATE_COLUMNS = (
    "index", "rho_v", "delta_rho_v", "d_rho", "z", "z_no_rattlers", "n_rattlers", "n_wall_contacts",
    "n_contacts", "p_wall", "p_stress", "p_stress_branch", "p_star", "k_star", "u_mean", "u2_mean",
    "cor_du", "d2_over_r2", "d2u_over_r2", "relax_steps", "relax_residual", "relax_reason", "wall_seconds",
)


@dataclass(frozen=True)
class RunParams:
    """Everything that determines a compression run (units: lengths d_S, K_n force per length)."""

    n: int = 500
    size_ratio: float = 1.4
    big_fraction: float = 0.5
    mu: float = 0.0
    seed: int = 0
    kn: float = 1.0
    boundary: str = "circle"
    protocol: str = "nonaffine"
    rho_start: float = 0.70
    rho_end: float = 1.2
    d_rho: float = 0.005
    adaptive: bool = False
    rescale_positions: bool = False
    method: str = "fire"
    kernel: str | None = None
    tol: float = 1e-6
    save_every: int = 1
    refine_jamming: bool = True
    jamming_precision: float = 1e-4
    from_packing: str | None = None
    stepwise_start: bool = False
    log_steps: int = 0

    def __post_init__(self) -> None:
        if isinstance(self.n, bool) or not isinstance(self.n, int) or self.n <= 0:
            raise InputError(f"N must be a positive integer, got {self.n!r}.")
        if not (math.isfinite(self.mu) and self.mu >= 0):
            raise InputError(f"friction coefficient mu must be >= 0, got {self.mu!r}.")
        if not (math.isfinite(self.kn) and self.kn > 0):
            raise InputError(f"K_n must be > 0, got {self.kn!r}.")
        if self.boundary not in ("circle", "periodic"):
            raise InputError(f"boundary must be 'circle' or 'periodic', got {self.boundary!r}.")
        if self.protocol not in PROTOCOLS:
            raise InputError(f"protocol must be one of {', '.join(PROTOCOLS)}, got {self.protocol!r}.")
        if self.method not in METHODS:
            raise InputError(f"method must be one of {', '.join(METHODS)}, got {self.method!r}.")
        if not (0 < self.rho_start and math.isfinite(self.rho_start)):
            raise InputError(f"rho_start must be > 0, got {self.rho_start!r}.")
        if not self.rho_end > self.rho_start:
            raise InputError(f"rho_end ({self.rho_end}) must be larger than rho_start ({self.rho_start}).")
        if not (self.d_rho > 0 and math.isfinite(self.d_rho)):
            raise InputError(f"d_rho must be > 0, got {self.d_rho!r}.")
        if not (self.tol > 0):
            raise InputError(f"tol must be > 0, got {self.tol!r}.")
        if not (isinstance(self.save_every, int) and self.save_every >= 1):
            raise InputError(f"save_every must be a positive integer, got {self.save_every!r}.")
        if isinstance(self.log_steps, bool) or not isinstance(self.log_steps, int) or self.log_steps < 0:
            raise InputError(f"log_steps (points per decade, 0 = off) must be an integer >= 0, got {self.log_steps!r}.")
        if self.log_steps and (self.adaptive or self.protocol != "nonaffine"):
            raise InputError("log_steps works with the nonaffine protocol and without adaptive steps.")
        if self.kernel not in (None, "numba", "numpy"):
            raise InputError(f"kernel must be 'numba' or 'numpy', got {self.kernel!r}.")


@dataclass
class RunResult:
    """What :func:`run_compression` returns: the rows of states.csv, the jamming point (dict or None)
    and the timings in seconds."""

    rows: list[dict]
    jamming: dict | None
    timings: dict = field(default_factory=dict)
    directory: Path | None = None


# --- file helpers -----------------------------------------------------------------------------------

def _fmt(v) -> str:
    if v is None:
        return ""
    if isinstance(v, float):
        return repr(v)
    return str(v)


def _write_states(path: Path, rows: list[dict]) -> None:
    buf = _io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(STATE_COLUMNS)
    for r in rows:
        w.writerow([_fmt(r.get(k)) for k in STATE_COLUMNS])
    atomic_write_text(path, buf.getvalue())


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
    columns; empty, 'None' or non-numeric cells (e.g. ``relax_reason``) become NaN.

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
    try:
        with open(path, newline="", encoding="utf-8") as fh:
            reader = csv.DictReader(fh)
            names = reader.fieldnames
            rows = list(reader)
    except OSError as exc:
        raise RunDirectoryError(f"cannot read {str(path)!r} ({exc.strerror}).") from None
    except (csv.Error, UnicodeDecodeError) as exc:
        raise RunDirectoryError(f"{str(path)!r} is not a readable CSV file ({exc}).") from None
    if not names:
        raise RunDirectoryError(f"{str(path)!r} is empty; a run writes a header line and one row per state.")
    return {name.strip(): np.array([_to_float(r.get(name)) for r in rows], dtype=float) for name in names}


def _save_checkpoint(d: Path, p: Packing, rows: list[dict], extra: dict) -> None:
    """The commit point of a state: packing + every row + bookkeeping, in one atomic file."""
    save_packing(p, d / "checkpoint.npz", compress=False, run_rows=np.array(json.dumps(rows, allow_nan=True)),
                 run_extra=np.array(json.dumps(extra)))


def _load_checkpoint(d: Path) -> tuple[Packing, list[dict], dict]:
    path = d / "checkpoint.npz"
    if not path.is_file():
        raise RunDirectoryError(f"{str(d)!r} has no checkpoint.npz: no state was finished; start it afresh.")
    p = load_packing(path)
    with np.load(path) as z:
        rows = json.loads(str(z["run_rows"]))
        extra = json.loads(str(z["run_extra"]))
    return p, rows, extra


def _row(st) -> dict:
    m, rep = st.measures, st.relax_report
    row = {k: m.get(k) for k in STATE_COLUMNS if k in m}
    row.update(index=st.index, d_rho=float(st.d_rho), wall_seconds=float(st.wall_seconds),
               relax_steps=rep.steps if rep else 0, relax_residual=float(rep.residual) if rep else None,
               relax_reason=rep.reason if rep else "none")
    if isinstance(row.get("relax_residual"), float) and not math.isfinite(row["relax_residual"]):
        row["relax_residual"] = None
    return row


def _derive(rows: list[dict], rho_vc: float | None) -> None:
    """Fill the derived columns delta_rho_v and k_star from the whole curve (in place)."""
    rho = np.array([r["rho_v"] for r in rows])
    ps = np.array([r["p_star"] for r in rows])
    k = bulk_modulus(rho, ps) if len(rows) else []
    for r, kk in zip(rows, k):
        r["k_star"] = float(kk)
        r["delta_rho_v"] = None if rho_vc is None else float(r["rho_v"] - rho_vc)


def _first_jammed(rows: list[dict]) -> int | None:
    for i, r in enumerate(rows):
        if is_jammed(r["p_star"]):
            return i
    return None


# --- the run ----------------------------------------------------------------------------------------

def _start_packing(par: RunParams) -> tuple[Packing, float]:
    """The packing the recorded compression starts from, and the seconds it took to prepare it."""
    t = time.perf_counter()
    if par.from_packing:
        p = load_packing(par.from_packing)
        if p.law.mu != par.mu or p.law.kn != par.kn:
            p = p.replace(law=type(p.law)(kn=par.kn, mu=par.mu, ks_ratio=p.law.ks_ratio))
        return p, time.perf_counter() - t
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
        base, _ = relax(squeeze(base, par.rho_start), method=par.method, tol=par.tol, kernel=par.kernel)
    if par.log_steps:
        # Log-spaced steps start from a pressure-targeted jamming packing (P* ~ P_TARGET).
        base = jam_at_pressure(base, d_rho=par.d_rho, method=par.method, tol=par.tol, kernel=par.kernel,
                               rescale_positions=par.rescale_positions).packing
    return base, time.perf_counter() - t


def _prepare_dir(d: Path, par: RunParams, resume: bool) -> dict:
    meta_path = d / "run.json"
    if resume:
        if not meta_path.is_file():
            raise RunDirectoryError(f"cannot resume: {str(d)!r} is not a jamkit run directory (no run.json).")
        try:
            meta = json.loads(meta_path.read_text())
        except json.JSONDecodeError:
            raise RunDirectoryError(f"cannot resume: {str(meta_path)!r} is not valid JSON.") from None
        if meta.get("format") != RUN_FORMAT:
            raise RunDirectoryError(f"cannot resume: {str(meta_path)!r} is not a jamkit run description.")
        return meta
    if d.exists() and (not d.is_dir() or any(d.iterdir())):
        raise RunDirectoryError(f"output directory {str(d)!r} exists and is not empty; choose another --out "
                                "or pass --resume to continue the run in it.")
    (d / "packings").mkdir(parents=True, exist_ok=True)
    meta = {"format": RUN_FORMAT, "jamkit_version": __version__, "params": asdict(par), "status": "running",
            "timings": {}, "jamming": None}
    write_json(meta_path, meta)
    return meta


def run_compression(out: str | Path, par: RunParams | None = None, *, resume: bool = False,
                    progress: bool = False) -> RunResult:
    """Run (or resume) a compression into run directory ``out``; see the module docstring.

    On resume the parameters come from ``out/run.json`` (``par`` must be None or equal to them).
    """
    d = Path(out)
    if resume:
        meta = _prepare_dir(d, par, True)
        stored = RunParams(**meta["params"])
        if par is not None and par != stored:
            diff = [k for k in asdict(stored) if getattr(stored, k) != getattr(par, k)]
            raise RunDirectoryError(f"cannot resume {str(d)!r} with different parameters ({', '.join(diff)}); "
                                    "resume with the run's own parameters.")
        par = stored
    else:
        par = par or RunParams()
        meta = _prepare_dir(d, par, False)
    timings = meta.get("timings") or {}
    if resume and (d / "checkpoint.npz").is_file():
        p, rows, extra = _load_checkpoint(d)
        start_fresh = False
    else:
        p, start_s = _start_packing(par)
        timings["start_seconds"] = start_s
        meta["timings"] = timings
        write_json(d / "run.json", meta)
        rows, extra, start_fresh = [], {"elapsed": 0.0}, True
    t_run, elapsed0 = time.perf_counter(), extra.get("elapsed", 0.0)
    bar = _progress(par, p.rho_v, progress)
    prev_packing = None
    fj = _first_jammed(rows)
    states = compress(
        p, par.rho_end, par.d_rho, protocol=par.protocol, adaptive=par.adaptive,
        rescale_positions=par.rescale_positions, method=par.method, tol=par.tol, kernel=par.kernel,
        start_index=rows[-1]["index"] if rows else 0,
        rho_first_jammed=None if fj is None else rows[fj]["rho_v"], relax_start=start_fresh,
        log_steps=par.log_steps or None, rho_jamming=rows[0]["rho_v"] if rows else None,
    )
    if not start_fresh:
        next(states)  # the checkpoint state itself is already recorded
    for st in states:
        rows.append(_row(st))
        fj = _first_jammed(rows)
        last = st.rho_v >= par.rho_end * (1 - 1e-12)
        if st.index % par.save_every == 0 or last:
            save_packing(st.packing, d / "packings" / f"state_{st.index:05d}.npz")
        if fj is not None and fj == len(rows) - 1 and fj > 0 and prev_packing is not None:
            # Keep the jamming bracket on disk for the bisection at the end.
            save_packing(prev_packing, d / "packings" / f"state_{rows[fj - 1]['index']:05d}.npz")
            save_packing(st.packing, d / "packings" / f"state_{st.index:05d}.npz")
            extra["bracket"] = [rows[fj - 1]["index"], st.index]
        _derive(rows, None if fj is None else rows[fj]["rho_v"])
        extra["elapsed"] = elapsed0 + time.perf_counter() - t_run
        _save_checkpoint(d, st.packing, rows, extra)
        _write_states(d / "states.csv", rows)
        prev_packing = st.packing
        if bar is not None:
            bar.update(max(round((st.rho_v - p.rho_v) * 1e4) - bar.n, 0))
            bar.set_postfix_str(f"rho_V={st.rho_v:.4f} Z={st.measures['z']:.3f} P*={st.measures['p_star']:.3e}")
    if bar is not None:
        bar.close()
    timings["compression_seconds"] = extra.get("elapsed", 0.0)  # summed over resumed sessions
    jamming = meta.get("jamming")
    if par.protocol == "nonaffine" and "bracket" in extra and par.refine_jamming and jamming is None:
        t = time.perf_counter()
        lo_i, hi_i = extra["bracket"]
        lower = load_packing(d / "packings" / f"state_{lo_i:05d}.npz")
        upper = load_packing(d / "packings" / f"state_{hi_i:05d}.npz")
        jp = refine_jamming(lower, upper.rho_v, upper, precision=par.jamming_precision, method=par.method,
                            tol=par.tol, kernel=par.kernel, rescale_positions=par.rescale_positions)
        save_packing(jp.packing, d / "packings" / "jamming.npz")
        jamming = jp.as_dict()
        timings["jamming_seconds"] = time.perf_counter() - t
    elif par.protocol != "nonaffine" and rows:
        jamming = {"rho_vc": rows[0]["rho_v"], "z_c": rows[0]["z"], "z_c_no_rattlers": rows[0]["z_no_rattlers"],
                   "p_star": rows[0]["p_star"], "note": "start state of the affine protocol"}
    rho_vc = jamming["rho_vc"] if jamming else (rows[fj]["rho_v"] if fj is not None else None)
    _derive(rows, rho_vc)
    _write_states(d / "states.csv", rows)
    meta.update(status="complete", timings=timings, jamming=jamming, kernel_used=_kernel_name(par.kernel))
    write_json(d / "run.json", meta)
    return RunResult(rows, jamming, timings, d)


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
