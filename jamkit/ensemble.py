"""Ensembles: the same compression for several seeds, in parallel, and their average curves.

The paper averages over initial configurations (section 2, step 3). Each seed is an ordinary,
resumable run directory ``OUT/seed_XXXX``; a killed ensemble resumes run by run. Runs execute in
parallel on a ``dask.distributed`` local cluster when dask is installed (``pip install
jamkit[dask]``; one single-threaded worker process per core), else on a process pool. The average is
taken at equal excess density: each run's columns are interpolated linearly onto a common grid of
Delta rho_V = rho_V - rho_VC (its own rho_VC), over the range every run covers, and ``ensemble.csv``
holds the mean and the standard error of the mean (std / sqrt(n_runs)) of each column.
"""

from __future__ import annotations

import csv
import io as _io
import json
import warnings
from concurrent.futures import ProcessPoolExecutor
from dataclasses import asdict, replace
from pathlib import Path

import numpy as np

from .errors import InputError, RunDirectoryError
from .io import atomic_write_text, write_json
from .runs import RunParams, read_states, run_compression

__all__ = ["run_ensemble", "average_runs", "AVERAGED_COLUMNS"]

AVERAGED_COLUMNS = ("rho_v", "z", "z_no_rattlers", "p_star", "k_star", "u_mean", "u2_mean", "cor_du")


def _one(out: str, params: dict) -> dict:
    """Run or resume one seed (in a worker process); returns its jamming point and timings."""
    d = Path(out)
    par = RunParams(**params)
    if (d / "run.json").is_file():
        meta = json.loads((d / "run.json").read_text())
        if meta.get("params") != params:
            raise RunDirectoryError(f"{out!r} holds a run with other parameters; use a new ensemble directory.")
        if meta.get("status") == "complete":
            return {"dir": out, "jamming": meta.get("jamming"), "timings": meta.get("timings")}
        res = run_compression(d, None, resume=True)
    else:
        res = run_compression(d, par)
    return {"dir": out, "jamming": res.jamming, "timings": res.timings}


def run_ensemble(out: str | Path, par: RunParams, seeds: list[int], *, workers: int = 2,
                 scheduler: str = "auto", grid_step: float | None = None) -> dict:
    """Run ``par`` for every seed into ``out/seed_XXXX`` in parallel, then average (see module doc).

    ``scheduler``: 'dask' (dask.distributed LocalCluster), 'processes' (concurrent.futures) or 'auto'
    (dask when it imports). Returns the summary written to ``out/ensemble.json``.
    """
    if not seeds:
        raise InputError("an ensemble needs at least one seed.")
    if len(set(seeds)) != len(seeds):
        raise InputError("ensemble seeds must be distinct.")
    if not isinstance(workers, int) or workers < 1:
        raise InputError(f"workers must be a positive integer, got {workers!r}.")
    d = Path(out)
    d.mkdir(parents=True, exist_ok=True)
    jobs = [(str(d / f"seed_{s:04d}"), asdict(replace(par, seed=s))) for s in seeds]
    results = _map(jobs, workers, scheduler)
    dirs = [r["dir"] for r in results]
    table = average_runs(dirs, grid_step=grid_step or par.d_rho)
    _write_table(d / "ensemble.csv", table)
    rho_vc = np.array([r["jamming"]["rho_vc"] for r in results if r["jamming"]])
    summary = {
        "params": asdict(par), "seeds": list(seeds), "runs": dirs,
        "rho_vc_mean": float(rho_vc.mean()) if rho_vc.size else None,
        "rho_vc_sem": float(rho_vc.std(ddof=1) / np.sqrt(rho_vc.size)) if rho_vc.size > 1 else None,
        "z_c_mean": float(np.mean([r["jamming"]["z_c"] for r in results if r["jamming"]])) if rho_vc.size else None,
    }
    write_json(d / "ensemble.json", summary)
    return summary


def _map(jobs, workers: int, scheduler: str) -> list[dict]:
    if scheduler not in ("auto", "dask", "processes"):
        raise InputError(f"scheduler must be 'auto', 'dask' or 'processes', got {scheduler!r}.")
    if scheduler in ("auto", "dask"):
        try:
            from dask.distributed import Client, LocalCluster
        except ImportError:
            if scheduler == "dask":
                raise InputError("the dask scheduler needs dask.distributed: pip install jamkit[dask].") from None
        else:
            # One single-threaded process per worker: numba and NumPy are not shared across threads.
            with LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                              dashboard_address=None) as cluster, Client(cluster) as client:
                futures = [client.submit(_one, out, params, pure=False) for out, params in jobs]
                return client.gather(futures)
    with ProcessPoolExecutor(max_workers=workers) as pool:
        return list(pool.map(_one, *zip(*jobs)))


def average_runs(dirs: list[str | Path], grid_step: float = 0.005) -> dict[str, np.ndarray]:
    """Mean and standard error of :data:`AVERAGED_COLUMNS` of several runs at equal Delta rho_V."""
    curves = []
    for d in dirs:
        s = read_states(d)
        if not np.isfinite(s["delta_rho_v"]).all():
            raise RunDirectoryError(f"run {str(d)!r} has no jamming point; cannot align it at equal Delta rho_V.")
        curves.append(s)
    lo = max(c["delta_rho_v"].min() for c in curves)
    hi = min(c["delta_rho_v"].max() for c in curves)
    if not hi > lo:
        raise RunDirectoryError("the runs share no range of Delta rho_V.")
    grid = np.arange(np.ceil(lo / grid_step) * grid_step, hi + 1e-12, grid_step)
    out = {"delta_rho_v": grid, "n_runs": np.full(grid.shape, len(curves), float)}
    for col in AVERAGED_COLUMNS:
        vals = np.array([np.interp(grid, c["delta_rho_v"], c[col]) for c in curves])
        with warnings.catch_warnings():  # all-NaN columns (Cor(D, U) below jamming) stay NaN, quietly
            warnings.simplefilter("ignore", RuntimeWarning)
            out[col] = np.nanmean(vals, axis=0)
            out[col + "_sem"] = (np.nanstd(vals, axis=0, ddof=1) / np.sqrt(len(curves))
                                 if len(curves) > 1 else np.full(grid.shape, np.nan))
    return out


def _write_table(path: Path, table: dict[str, np.ndarray]) -> None:
    buf = _io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    keys = list(table)
    w.writerow(keys)
    for row in zip(*(table[k] for k in keys)):
        w.writerow([repr(float(v)) for v in row])
    atomic_write_text(path, buf.getvalue())
