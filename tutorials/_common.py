"""Shared helpers for the jamkit tutorials: run sizes, cached compression runs, ensemble curves,
figure saving and the paper's numbers.

Nothing here is physics. The runs come from :func:`jamkit.runs.run_compression`, the theory from
:mod:`jamkit.formulas`, K* from :func:`jamkit.measure.bulk_modulus`; this module only decides *which*
runs to make, keeps them on disk so that the tutorials share them, and averages curves over seeds.

Environment
-----------
``JAMKIT_TUTORIAL_SIZE``  ``smoke`` | ``small`` (default) | ``paper``, see :data:`SIZES`.
``JAMKIT_TUTORIAL_OUT``   output directory (default ``tutorials/out/``): figures at the top level,
                          cached runs under ``runs/<size>/``, each script's printed table as JSON
                          under ``results/<size>/`` (read by ``jamkit reproduce``).
"""

from __future__ import annotations

import json
import os
import shutil
import sys
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import NamedTuple, Sequence

import matplotlib

if "ipykernel" not in sys.modules:  # a script: draw off-screen; in Jupyter keep the inline backend
    matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import jamkit  # noqa: E402
from jamkit import formulas  # noqa: E402
from jamkit.constants import ZERO_PRESSURE  # noqa: E402
from jamkit.errors import ConvergenceError  # noqa: E402
from jamkit.io import atomic_write_text  # noqa: E402
from jamkit.runs import RunParams, params_from_packing, read_states, run_compression  # noqa: E402
from jamkit.theory_check import fit_k_u  # noqa: E402

__all__ = [
    "SIZES", "SIZE", "CFG", "OUT", "PAPER", "D2_R2", "RHO_START", "RHO_END", "Run", "cached_run",
    "nonaffine_runs", "affine_runs", "friction_runs", "mu_colours", "curve", "pooled", "fit_ku", "at",
    "save", "report", "mean_of", "per_seed", "Row", "RESULTS",
]

# --- sizes -------------------------------------------------------------------------------------------

#: One row per size. ``n``: disks per packing; ``d_rho``: density increment of a compression step;
#: ``seeds``: independent packings averaged; ``mus``: friction coefficients of Figs. 9-12 (Fig. 2 uses
#: 0 and the largest); ``n_watch``/``d_rho_watch``: the small packing of tutorial 00.
#: Timings on a 2-core machine, all tutorials together (runs are shared): smoke about 30 s, small
#: about 1.5 min, paper about 15 min.
SIZES = {
    "smoke": dict(n=120, d_rho=0.02, seeds=(0,), mus=(0.0, 0.5, 10.0), n_watch=60, d_rho_watch=0.01),
    "small": dict(n=500, d_rho=0.005, seeds=(0, 1), mus=(0.0, 0.1, 0.5, 1.0, 10.0), n_watch=150,
                  d_rho_watch=0.005),
    "paper": dict(n=2000, d_rho=0.005, seeds=(0, 1, 2, 3), mus=(0.0, 0.1, 0.5, 1.0, 10.0), n_watch=400,
                  d_rho_watch=0.0025),
}

#: Every compression starts below jamming for every mu (frictional packings jam near rho_V ~ 0.75)...
RHO_START = 0.62
#: ...and ends at rho_V = 1.3 (Delta rho_V ~ 0.45-0.55), where Z approaches its saturation.
RHO_END = 1.30

SIZE = os.environ.get("JAMKIT_TUTORIAL_SIZE", "small").strip() or "small"
if SIZE not in SIZES:
    raise SystemExit(f"JAMKIT_TUTORIAL_SIZE must be one of {', '.join(SIZES)}; got {SIZE!r}.")
CFG = SIZES[SIZE]

_HERE = Path(__file__).resolve().parent
OUT = Path(os.environ.get("JAMKIT_TUTORIAL_OUT") or _HERE / "out").resolve()

# --- the paper's numbers -----------------------------------------------------------------------------

#: Values quoted in section 4 of the paper (N = 2000-5000 disks).
PAPER = {
    "rho_vc_0": 0.831,    # critical volume density, mu = 0 (Fig. 2)
    "rho_vc_10": 0.756,   # critical volume density, mu = 10 (Fig. 2)
    "z_c": 3.79,          # contact number at jamming, rattlers included (Fig. 5)
    "k_u": 0.345,         # slope of <U> = K_U Delta rho_V (Fig. 4)
    "k_star_c": 0.3,      # reduced bulk modulus at jamming (Fig. 8)
    "d2_over_r2": 3.95,   # <D^2>/<r^2> from Eq. 20 at lambda = 1.4, k_B = 0.5
}

#: <D^2>/<r^2> of Eq. 20 for the paper's mixture (lambda = 1.4, k_B = 0.5): 146/37 = 3.946.
D2_R2 = float(formulas.d2_over_r2(1.4, 0.5))

# --- cached runs -------------------------------------------------------------------------------------


@dataclass
class Run:
    """One finished run directory: its parameters, jamming point (run.json) and states (states.csv)."""

    path: Path
    params: dict
    jamming: dict
    s: dict

    @classmethod
    def load(cls, path: Path) -> "Run":
        meta = json.loads((path / "run.json").read_text())
        jamming = meta.get("jamming")
        if not jamming and (path / _FALLBACK).is_file():
            jamming = json.loads((path / _FALLBACK).read_text())
        return cls(path, meta["params"], jamming or {}, read_states(path))

    @property
    def rho_vc(self) -> float:
        """Critical volume density rho_VC (bisected; for affine runs the start = the jamming packing)."""
        return float(self.jamming["rho_vc"])

    @property
    def z_c(self) -> float:
        """Contact number at jamming, rattlers included (Eq. 7)."""
        return float(self.jamming["z_c"])

    @property
    def jammed(self) -> np.ndarray:
        """Mask of the jammed states (P* above jamkit's zero-pressure threshold)."""
        return self.s["p_star"] > ZERO_PRESSURE

    @property
    def jamming_packing(self) -> Path:
        """The packing at jamming (the first jammed state when the bisection failed, see _fallback)."""
        return self.path / self.jamming.get("packing", "packings/jamming.npz")


#: Written into a run directory whose jamming-point bisection failed (see :func:`_fallback`).
_FALLBACK = "tutorial_jamming_fallback.json"


def _fallback(d: Path, params: RunParams, exc: Exception) -> bool:
    """When jamkit's bisection of the jamming point stops with a ConvergenceError after the whole
    compression was recorded, take the first jammed state as the jamming point (rho_VC to within one
    step d_rho, as states.csv's delta_rho_v already is) and say so. Returns False when the compression
    itself is incomplete (then the error stands)."""
    s = read_states(d)
    jammed = np.flatnonzero(s["p_star"] > ZERO_PRESSURE)
    if s["rho_v"].size == 0 or s["rho_v"][-1] < params.rho_end * (1 - 1e-9) or jammed.size == 0:
        return False
    i = int(jammed[0])
    fb = {"rho_vc": float(s["rho_v"][i]), "z_c": float(s["z"][i]), "z_c_no_rattlers": float(s["z_no_rattlers"][i]),
          "p_star": float(s["p_star"][i]), "packing": f"packings/state_{int(s['index'][i]):05d}.npz",
          "note": f"first jammed state; the bisection failed: {exc}"}
    (d / _FALLBACK).write_text(json.dumps(fb, indent=1))
    print(f"[warning] {d.name}: jamkit's jamming-point bisection failed ({type(exc).__name__}); using the "
          f"first jammed state, rho_V = {fb['rho_vc']:.4f}, as the jamming point", flush=True)
    return True


def _tty() -> bool:
    return sys.stderr.isatty()


_LOADED: dict[str, Run] = {}


def cached_run(params: RunParams, name: str, depends_on: Path | None = None) -> Run:
    """Run ``params`` into ``OUT/runs/<size>/<name>``, or reuse that directory when its run.json holds
    the same parameters and jamkit version (resuming it if it was interrupted). A directory made
    otherwise is replaced: it is a cache, owned by the tutorials. ``depends_on``: a file the run
    starts from (an affine run's jamming packing); the run is redone when that file is newer."""
    d = OUT / "runs" / SIZE / name
    key = json.dumps([str(d), asdict(params)])
    if key not in _LOADED:
        _LOADED[key] = _cached_run(params, d, name, depends_on)
    return _LOADED[key]


def _cached_run(params: RunParams, d: Path, name: str, depends_on: Path | None) -> Run:
    meta_path = d / "run.json"
    if meta_path.is_file():
        meta = json.loads(meta_path.read_text())
        same = (meta.get("params") == json.loads(json.dumps(asdict(params)))
                and meta.get("jamkit_version") == jamkit.__version__
                and (depends_on is None or depends_on.stat().st_mtime <= meta_path.stat().st_mtime))
        if same:
            if meta.get("status") == "complete" or (d / _FALLBACK).is_file():
                print(f"[cache] reusing {d.relative_to(OUT)}")
                return Run.load(d)
            print(f"[cache] resuming {d.relative_to(OUT)}")
            try:
                run_compression(d, params, resume=True, progress=_tty())
            except ConvergenceError as exc:
                if not _fallback(d, params, exc):
                    raise
            return Run.load(d)
        print(f"[cache] {d.relative_to(OUT)} is out of date (parameters, jamkit version or start "
              "packing changed): recomputing it")
    if d.exists():
        shutil.rmtree(d)
    print(f"[run] {name}: N = {params.n}, mu = {params.mu:g}, protocol = {params.protocol}, "
          f"d_rho = {params.d_rho:g}", flush=True)
    try:
        run_compression(d, params, progress=_tty())
    except ConvergenceError as exc:
        if not _fallback(d, params, exc):
            raise
    return Run.load(d)


def nonaffine_runs(mu: float) -> list[Run]:
    """The paper's compression (shrink the wall, relax, record) for each seed of the size."""
    return [cached_run(RunParams(n=CFG["n"], mu=float(mu), seed=seed, rho_start=RHO_START, rho_end=RHO_END,
                                 d_rho=CFG["d_rho"]), f"nonaffine_mu{mu:g}_seed{seed}")
            for seed in CFG["seeds"]]


def affine_runs(protocol: str) -> list[Run]:
    """Affine compression ('affine', contacts may form; or 'affine-fixed', no new contacts) of each
    seed's frictionless jamming packing up to rho_V = RHO_END."""
    runs = []
    for base in nonaffine_runs(0.0):
        seed = base.params["seed"]
        # The start density is the packing's own (rho_VC is the bracket's midpoint, not the packing's).
        par = params_from_packing(base.jamming_packing, seed=seed, protocol=protocol, rho_end=RHO_END,
                                  d_rho=CFG["d_rho"])
        runs.append(cached_run(par, f"{protocol}_mu0_seed{seed}", depends_on=base.jamming_packing))
    return runs


def friction_runs() -> dict[float, list[Run]]:
    """Non-affine runs for every friction coefficient of the size (Figs. 9-12), keyed by mu."""
    return {mu: nonaffine_runs(mu) for mu in CFG["mus"]}


def mu_colours(mus) -> dict:
    """One colour per friction coefficient, dark (mu = 0) to light (largest mu)."""
    mus = list(mus)
    return {mu: plt.cm.viridis(0.9 * i / max(len(mus) - 1, 1)) for i, mu in enumerate(mus)}


# --- curves ------------------------------------------------------------------------------------------

def _values(run: Run, key):
    return key(run) if callable(key) else run.s[key]


def curve(runs: list[Run], key, *, x: str = "delta_rho_v", jammed_only: bool = True):
    """(x, y) of column ``key`` (or ``key(run)`` -> array) versus column ``x``, averaged over seeds.

    One run: its own states. Several: each run interpolated onto a common grid of step d_rho over
    the x range all runs cover, then averaged (the runs' rho_VC differ, so their Delta rho_V differ).
    ``jammed_only`` keeps the states with P* > 0.
    """
    xs, ys = [], []
    for r in runs:
        m = r.jammed if jammed_only else np.ones_like(r.s["rho_v"], bool)
        y = np.asarray(_values(r, key), float)[m]
        xx = r.s[x][m]
        ok = np.isfinite(xx) & np.isfinite(y)
        xs.append(xx[ok])
        ys.append(y[ok])
    if len(runs) == 1:
        return xs[0], ys[0]
    lo, hi = max(a.min() for a in xs), min(a.max() for a in xs)
    step = float(runs[0].params["d_rho"])
    grid = np.arange(lo, hi + 1e-12, step)
    if hi - grid[-1] > 0.5 * step:
        grid = np.append(grid, hi)
    return grid, np.mean([np.interp(grid, a, b) for a, b in zip(xs, ys)], axis=0)


def pooled(runs: list[Run], key, *, jammed_only: bool = True):
    """(Delta rho_V, values) of every state of every run, concatenated (for fits)."""
    m = [r.jammed if jammed_only else np.ones_like(r.s["rho_v"], bool) for r in runs]
    x = np.concatenate([r.s["delta_rho_v"][k] for r, k in zip(runs, m)])
    y = np.concatenate([np.asarray(_values(r, key), float)[k] for r, k in zip(runs, m)])
    return x, y


def fit_ku(runs: list[Run], *, max_delta: float = np.inf) -> float:
    """K_U of <U> = K_U Delta rho_V over all jammed states of ``runs`` (jamkit.theory_check.fit_k_u)."""
    x, y = pooled(runs, "u_mean")
    keep = x <= max_delta
    return fit_k_u(x[keep], y[keep])


def mean_of(runs: list[Run], attr: str) -> float:
    """Seed average of a Run property, e.g. ``mean_of(runs, 'rho_vc')``."""
    return float(np.mean([getattr(r, attr) for r in runs]))


def per_seed(runs: list[Run], quantity) -> list[float]:
    """``quantity([run])`` for each run (seed) alone: the values whose mean and spread ``report`` prints,
    e.g. ``per_seed(runs, fit_ku)`` or ``per_seed(runs, lambda rs: at(*curve(rs, "z"), 0.2))``."""
    return [float(quantity([r])) for r in runs]


def at(x: np.ndarray, y: np.ndarray, x0: float) -> float:
    """y(x0) by linear interpolation (NaN outside the data)."""
    return float(np.interp(x0, x, y, left=np.nan, right=np.nan))


# --- output ------------------------------------------------------------------------------------------

plt.rcParams.update({"figure.dpi": 110, "axes.grid": True, "grid.alpha": 0.3, "legend.fontsize": "small",
                     "figure.constrained_layout.use": True})


def save(fig, name: str) -> Path:
    """Write ``fig`` to ``OUT/name`` (PNG) and print where; close it unless we are in Jupyter."""
    OUT.mkdir(parents=True, exist_ok=True)
    path = OUT / name
    fig.savefig(path, dpi=120)
    print(f"[figure] {path}")
    if "ipykernel" not in sys.modules:
        plt.close(fig)
    return path


class Row(NamedTuple):
    """One printed number. ``ours``: a value, or one value per seed (from :func:`per_seed`; the table
    prints their mean and spread); ``paper``: the paper's value or None; ``note``: printed after it;
    ``cause``: the measured cause of a deviation from the paper, for ``jamkit reproduce``'s report."""

    quantity: str
    ours: float | Sequence[float] | None
    paper: float | None = None
    note: str = ""
    cause: str = ""


#: Where :func:`report` writes each table as JSON (``jamkit reproduce`` collects them).
RESULTS = OUT / "results" / SIZE


def _mean_spread(ours) -> tuple[list[float], float | None, float | None]:
    """(values, mean, spread): spread is the sample standard deviation over seeds (ddof = 1), None
    for a single value, since one seed says nothing about the scatter between seeds."""
    if ours is None:
        return [], None, None
    values = [float(v) for v in np.atleast_1d(np.asarray(ours, float))]
    mean = float(np.mean(values))
    spread = float(np.std(values, ddof=1)) if len(values) > 1 else None
    return values, mean, spread


def _slug(title: str) -> str:
    """'Fig. 2' -> 'fig02': the results file of a table."""
    word, _, num = title.lower().replace(".", "").partition(" ")
    return f"{word}{int(num):02d}" if num.isdigit() else "".join(c if c.isalnum() else "_" for c in title.lower())


def report(title: str, rows: list[tuple]) -> Path:
    """Print a small table of :class:`Row` (or tuples ``(quantity, ours, paper[, note[, cause]])``);
    with per-seed values, print mean +- spread (sample standard deviation over the seeds). Also write
    it to ``RESULTS/<fig..>.json`` (atomically) and return that path."""
    rows = [Row(*r) for r in rows]
    print(f"\n{title}  (size '{SIZE}': N = {CFG['n']}, d_rho = {CFG['d_rho']}, "
          f"{len(CFG['seeds'])} seed{'s' if len(CFG['seeds']) > 1 else ''})")
    w = max(len(r.quantity) for r in rows)
    print(f"  {'quantity'.ljust(w)}  {'jamkit':>17}  {'paper':>8}")
    records, parent = [], ""
    for r in rows:
        # An indented label continues the one above it ("P* at 0.1" / "  Eq. 29 / DEM"): say so in the file.
        name = r.quantity.strip()
        if r.quantity[:1].isspace() and parent:
            name = f"{parent}: {name}"
        else:
            parent = name
        values, mean, spread = _mean_spread(r.ours)
        ours_s = "-" if mean is None else f"{mean:.4g}" + ("" if spread is None else f" +- {spread:.2g}")
        paper_s = f"{r.paper:8.4g}" if r.paper is not None else f"{'-':>8}"
        note = f"  {r.note}" if r.note else ""
        print(f"  {r.quantity.ljust(w)}  {ours_s:>17}  {paper_s}{note}")
        records.append({"quantity": name, "values": values, "mean": mean, "spread": spread,
                        "paper": r.paper, "note": r.note, "cause": r.cause})
    path = RESULTS / f"{_slug(title)}.json"
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(path, json.dumps({"title": title, "size": SIZE, "n": CFG["n"], "d_rho": CFG["d_rho"],
                                        "seeds": list(CFG["seeds"]), "rows": records}, indent=1, allow_nan=True))
    return path
