"""Ensembles: the same compression for several seeds (or start packings), in parallel, and their averages.

The paper averages over initial configurations (section 2, step 3). Each member is an ordinary,
resumable run directory ``OUT/seed_XXXX`` (or ``OUT/start_XXXX`` for ``--from`` starts); a killed
ensemble resumes run by run, and the ensemble directory is locked against a second ensemble
(``OUT/ensemble.lock``). Runs execute in parallel on a ``dask.distributed`` local cluster when dask
is installed (``pip install jamkit[dask]``; one single-threaded worker process per core), else on a
process pool, or on a running dask scheduler given by address (``scheduler='tcp://host:8786'``, or the
environment variable ``JAMKIT_SCHEDULER`` when no scheduler is given; the argument wins). A run
whose worker process dies (killed, out of memory) is retried, resuming from its last committed state:
once on a local cluster or process pool, as often as a given scheduler's own
``distributed.scheduler.allowed-failures`` allows (dask's default 3); a further death, or an error
inside the run, is reported by name. Each start of a run appends its name to ``OUT/ensemble.attempts``,
so that ``retried`` names exactly the runs that ran again. An ``OUT`` that holds anything else than an
ensemble's own files is refused before the lock is taken, and a refusal (an unreachable scheduler)
leaves neither the lock nor a directory it made.

The average is taken at equal excess density over the runs that have a jamming point: each run's
columns are interpolated linearly onto a common grid of Delta rho_V = rho_V - rho_VC (its own rho_VC),
over the range every such run covers, and ``ensemble.csv`` holds the mean and the standard error of
the mean (std / sqrt(n_runs)) of each column. Nothing is averaged silently over fewer runs: the
summary (``ensemble.json``) gives, for each mean, how many runs it uses, and names every run left out
and why (failed, no jamming point in the range, start already jammed).
"""

from __future__ import annotations

import csv
import io as _io
import os
import re
import sys
import warnings
from concurrent.futures import ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool
from dataclasses import asdict, replace
from pathlib import Path

import numpy as np

from .errors import InputError, JamkitError, RunDirectoryError
from .io import atomic_write_text, write_json
from .kernels.threads import one_thread
from .runs import RunParams, acquire_lock, params_from_packing, read_states, run_compression
from .runs.faults import Faults, installed

__all__ = ["run_ensemble", "run_ensemble_from", "average_runs", "resolve_scheduler", "AVERAGED_COLUMNS",
           "SCHEDULER_ENV"]

AVERAGED_COLUMNS = ("rho_v", "z", "z_no_rattlers", "p_star", "k_star", "u_mean", "u2_mean", "cor_du")
#: Environment variable naming the scheduler when none is given (an address such as tcp://host:8786, or
#: 'auto' / 'dask' / 'processes'); an explicit ``scheduler`` argument or ``--scheduler`` option wins.
SCHEDULER_ENV = "JAMKIT_SCHEDULER"
_SCHEDULER_KINDS = ("auto", "dask", "processes")
#: How long to try to reach a scheduler given by address before refusing it.
_CONNECT_TIMEOUT = "10s"
#: What a run's entry says when its worker process died on both attempts.
_DIED_TWICE = "its worker process died twice (killed or out of memory); rerun the command to resume it"


def _one(out: str, params: dict, faults: Faults | None = None) -> dict:
    """Run, resume or reuse one member (in a worker process); returns its jamming point and timings, or
    the sentence of the error that stopped it (so that the error crosses the process boundary intact).
    Each call first notes its start in the ensemble's attempts log (:func:`_note_attempt`). ``faults``:
    the run's test seam (:mod:`jamkit.runs.faults`), handed over from the process that submitted it."""
    _note_attempt(Path(out))
    try:
        with one_thread():  # the workers share the cores already: no chunked segment on two threads
            res = run_compression(Path(out), RunParams(**params), resume="auto", faults=faults)
    except JamkitError as exc:
        return {"dir": out, "error": str(exc)}
    return {"dir": out, "jamming": res.jamming, "timings": res.timings}


def _note_attempt(member: Path) -> None:
    """Append the member's name to ``OUT/ensemble.attempts``, one line per start of a run in any worker:
    the record of which runs ran again after their worker died (``retried``), whatever rescheduled them
    (a process pool or dask). One short O_APPEND write per start, so lines from workers do not interleave."""
    fd = os.open(member.parent / _ATTEMPTS, os.O_WRONLY | os.O_CREAT | os.O_APPEND, 0o666)
    try:
        os.write(fd, f"{member.name}\n".encode())
    finally:
        os.close(fd)


def _ran_again(d: Path, offset: int, dirs: list[str]) -> list[str]:
    """The members that started more than once since byte ``offset`` of the attempts log (this call)."""
    try:
        with open(d / _ATTEMPTS, "rb") as fh:
            fh.seek(offset)
            names = fh.read().decode("utf-8", errors="replace").split()
    except FileNotFoundError:
        names = []
    return [out for out in dirs if names.count(Path(out).name) > 1]


def _log_size(d: Path) -> int:
    try:
        return (d / _ATTEMPTS).stat().st_size
    except FileNotFoundError:
        return 0


def resolve_scheduler(scheduler: str | None = None) -> str:
    """The scheduler an ensemble uses: ``scheduler`` when given, else ``$JAMKIT_SCHEDULER`` when set and
    not empty, else 'auto'. Raises InputError for anything but 'auto', 'dask', 'processes' or an address.

    >>> resolve_scheduler("processes")
    'processes'
    """
    source = "scheduler"
    if scheduler is None:
        scheduler = os.environ.get(SCHEDULER_ENV, "").strip() or "auto"
        source = f"the environment variable {SCHEDULER_ENV}"
    if not isinstance(scheduler, str) or (scheduler not in _SCHEDULER_KINDS and "://" not in scheduler):
        raise InputError(f"{source} must be 'auto', 'dask', 'processes' or a dask scheduler address such as "
                         f"tcp://host:8786, got {scheduler!r}.")
    return scheduler


def run_ensemble(out: str | Path, par: RunParams, seeds: list[int], *, workers: int = 2,
                 scheduler: str | None = None, grid_step: float | None = None, client=None, announce=None,
                 progress: bool = False, faults: Faults | None = None) -> dict:
    """Run ``par`` for every seed into ``out/seed_XXXX`` in parallel, then average (see module doc).

    ``scheduler``: 'dask' (a dask.distributed LocalCluster with its dashboard on a free port),
    'processes' (concurrent.futures), 'auto' (dask when it imports), or the address of a running dask
    scheduler ('tcp://host:port'); None (the default) reads ``$JAMKIT_SCHEDULER``, else 'auto'
    (:func:`resolve_scheduler`). A worker that dies mid-run costs at most its unfinished state: the
    run is rescheduled and resumes from its run directory. ``client``: a ``dask.distributed.Client`` to
    use instead (left open).
    Workers of a remote scheduler must import the same jamkit and see ``out`` on a shared file system.
    ``announce``: called with one line naming the scheduler (and dashboard) once the runs are submitted;
    ``progress``: a tqdm bar on stderr counting finished runs. ``faults``: the test seam handed to every
    run (:mod:`jamkit.runs.faults`; None: the hook installed in this process, which does nothing unless
    a test installed one).
    Returns the summary written to ``out/ensemble.json``: ``n_runs``,
    ``failed`` {dir: reason}, ``retried`` [dir], ``no_jamming_point`` [dir], ``jammed_at_start`` [dir],
    ``rho_vc_mean`` / ``rho_vc_sem`` / ``rho_vc_n``, ``z_c_mean`` / ``z_c_n``, ``curves_n`` (the runs
    averaged in ensemble.csv), the ``scheduler`` used and its ``dashboard`` link (dask; else None).
    """
    if not seeds:
        raise InputError("an ensemble needs at least one seed.")
    if len(set(seeds)) != len(seeds):
        raise InputError("ensemble seeds must be distinct.")
    jobs = [(str(Path(out) / f"seed_{s:04d}"), asdict(replace(par, seed=s))) for s in seeds]
    return _run_members(Path(out), jobs, asdict(par), {"seeds": list(seeds)}, workers, scheduler,
                        grid_step or par.d_rho, client, announce, progress, faults)


def run_ensemble_from(out: str | Path, starts: list[str], options: dict | None = None, *, workers: int = 2,
                      scheduler: str | None = None, grid_step: float | None = None, client=None,
                      announce=None, progress: bool = False, faults: Faults | None = None) -> dict:
    """One run per start packing file into ``out/start_XXXX`` (``--from``), then average as
    :func:`run_ensemble` does (``faults`` as there). N, boundary, rho_start and, unless ``options`` sets
    them, mu and K_n come from each file (:func:`jamkit.runs.params_from_packing`); ``options`` sets
    everything else."""
    if not starts:
        raise InputError("an ensemble needs at least one start packing.")
    if len(set(starts)) != len(starts):
        raise InputError("ensemble start packings must be distinct files.")
    options = dict(options or {})
    members = [params_from_packing(f, **options) for f in starts]  # validates every file before any run
    jobs = [(str(Path(out) / f"start_{i:04d}"), asdict(p)) for i, p in enumerate(members)]
    return _run_members(Path(out), jobs, options, {"starts": [str(f) for f in starts]}, workers, scheduler,
                        grid_step or members[0].d_rho, client, announce, progress, faults)


def _run_members(d: Path, jobs, params: dict, which: dict, workers: int, scheduler: str | None, grid_step: float,
                 client=None, announce=None, progress: bool = False, faults: Faults | None = None) -> dict:
    scheduler = resolve_scheduler(scheduler)
    faults = installed() if faults is None else faults
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise InputError(f"workers must be a positive integer, got {workers!r}.")
    _check_ensemble_dir(d)  # before anything is created or locked: a refusal leaves the directory as it was
    created = _make_dirs(d)
    lock = d / _LOCK
    lock_existed = lock.exists()
    try:
        fd = acquire_lock(lock, f"{str(d)!r} is in use by another jamkit ensemble; wait for it to "
                          "finish or choose another --out.")
    except BaseException:
        _remove_made(d, created, lock if not lock_existed else None)
        raise
    finished = False
    try:
        from tqdm import tqdm

        announce = announce or (lambda line: None)

        def say(line: str) -> None:  # the bar steps aside for the line, then redraws below it
            with tqdm.external_write_mode(file=sys.stderr):
                announce(line)

        offset = _log_size(d)
        with tqdm(total=len(jobs), desc="ensemble", unit="run", disable=not progress, file=sys.stderr) as bar:
            results, used, dashboard = _map(jobs, workers, scheduler, client, say, lambda: bar.update(1), faults)
        retried = _ran_again(d, offset, [out for out, _ in jobs])
        summary = {"params": params, **which, **_summarise(d, jobs, results, retried, grid_step), "scheduler": used,
                   "dashboard": dashboard}
        write_json(d / "ensemble.json", summary)
        finished = True
    finally:
        if not finished:  # a refusal (an unreachable scheduler) or an interruption: no debris of this call
            _remove_made(d, created, lock if not lock_existed else None)
        os.close(fd)  # after the unlink: the lock is held until the file is gone
    return summary


_LOCK = "ensemble.lock"
_ATTEMPTS = "ensemble.attempts"
#: What an ensemble directory holds besides its member run directories (seed_XXXX, start_XXXX).
_ENSEMBLE_FILES = frozenset({"ensemble.json", "ensemble.csv", "ensemble.png", _LOCK, _ATTEMPTS})
_MEMBER = re.compile(r"(seed|start)_\d{4,}")


def _check_ensemble_dir(d: Path) -> None:
    """Refuse an ``out`` that exists and is not an ensemble directory: a file, or a directory holding
    anything but ensemble.* files and seed_XXXX / start_XXXX run directories (the rule ``compress``
    follows for a run directory: nothing is written into a directory jamkit did not make)."""
    if not d.exists():
        return
    if not d.is_dir():
        raise RunDirectoryError(f"output {str(d)!r} exists and is not a directory; choose another --out.")
    foreign = sorted(name for name in os.listdir(d) if name not in _ENSEMBLE_FILES
                     and not (_MEMBER.fullmatch(name) and (d / name).is_dir()))
    if foreign:
        shown = ", ".join(foreign[:3]) + (", ..." if len(foreign) > 3 else "")
        raise RunDirectoryError(f"output directory {str(d)!r} exists and holds files that are not a jamkit "
                                f"ensemble's ({shown}); choose another --out (an empty or new directory, or an "
                                "ensemble's own to resume it).")


def _make_dirs(d: Path) -> list[Path]:
    """Create ``d`` and its missing parents; return those created (outermost first)."""
    missing = []
    p = d
    while not p.exists() and p != p.parent:
        missing.append(p)
        p = p.parent
    try:
        for m in reversed(missing):
            m.mkdir()
    except OSError as exc:
        _remove_made(d, [m for m in reversed(missing) if m.exists()], None)
        raise RunDirectoryError(f"cannot create the ensemble directory {str(d)!r} ({exc.strerror}).") from None
    return list(reversed(missing))


def _remove_made(d: Path, created: list[Path], lock: Path | None) -> None:
    """Undo what one ensemble call made when it ends without a summary: its lock file, and the
    directories it created as long as they are empty (member runs that started stay, to be resumed)."""
    if lock is not None:
        lock.unlink(missing_ok=True)
    for m in reversed(created):
        try:
            m.rmdir()
        except OSError:
            break


def _summarise(d: Path, jobs, results: dict, retried: list[str], grid_step: float) -> dict:
    dirs = [out for out, _ in jobs]
    failed = {out: results[out]["error"] for out in dirs if "error" in results[out]}
    ok = [results[out] for out in dirs if out not in failed]
    jammed_at_start = [r["dir"] for r in ok if r["jamming"] and r["jamming"].get("rho_vc") is None]
    no_jam = [r["dir"] for r in ok if not r["jamming"]]
    located = [r for r in ok if r["jamming"] and r["jamming"].get("rho_vc") is not None]
    rho_vc = np.array([r["jamming"]["rho_vc"] for r in located])
    z_c = np.array([r["jamming"]["z_c"] for r in located])
    table = average_runs([r["dir"] for r in located], grid_step=grid_step) if located else None
    if table is not None:
        _write_table(d / "ensemble.csv", table)
    else:
        (d / "ensemble.csv").unlink(missing_ok=True)  # no stale averages from an earlier call
    return {
        "runs": dirs, "n_runs": len(dirs), "failed": failed, "retried": retried,
        "no_jamming_point": no_jam, "jammed_at_start": jammed_at_start,
        "rho_vc_mean": float(rho_vc.mean()) if rho_vc.size else None,
        "rho_vc_sem": float(rho_vc.std(ddof=1) / np.sqrt(rho_vc.size)) if rho_vc.size > 1 else None,
        "rho_vc_n": int(rho_vc.size),
        "z_c_mean": float(z_c.mean()) if z_c.size else None, "z_c_n": int(z_c.size),
        "curves_n": len(located) if table is not None else 0,
    }


def _map(jobs, workers: int, scheduler: str, client, announce, tick, faults: Faults) -> tuple[dict, str, str | None]:
    """Run every job; return {dir: result}, the scheduler used and its dashboard link. ``tick()`` is
    called once per finished job (the progress bar); ``faults`` goes to every run."""
    if client is not None or "://" in scheduler:
        return _on_dask_scheduler(jobs, scheduler, client, announce, tick, faults)
    if scheduler in ("auto", "dask"):
        try:
            import dask
            from dask.distributed import Client, LocalCluster
        except ImportError:
            if scheduler == "dask":
                raise InputError("the dask scheduler needs dask.distributed: pip install jamkit[dask].") from None
        else:
            # One single-threaded process per worker: numba and NumPy are not shared across threads.
            # allowed-failures = 1: a task whose worker dies is rescheduled once, then reported.
            # The dashboard takes a free port (":0"), so two ensembles on one machine do not collide.
            with dask.config.set({"distributed.scheduler.allowed-failures": 1}), \
                    LocalCluster(n_workers=min(workers, len(jobs)), threads_per_worker=1, processes=True,
                                 dashboard_address=":0") as cluster, Client(cluster) as client:
                used = f"dask LocalCluster ({cluster.scheduler_address})"
                announce(f"{len(jobs)} runs on {used}, dashboard {client.dashboard_link}")
                return _dask_gather(client, jobs, tick, faults), used, client.dashboard_link
    used = f"process pool ({workers} workers)"
    announce(f"{len(jobs)} runs on a {used}")
    return _pool_map(jobs, workers, tick, faults), used, None


def _on_dask_scheduler(jobs, address: str, client, announce, tick, faults: Faults) -> tuple[dict, str, str | None]:
    """A user's dask: their ``client`` (left open) or a new client of the scheduler at ``address``."""
    try:
        from dask.distributed import Client
    except ImportError:
        raise InputError("a dask scheduler needs dask.distributed: pip install jamkit[dask].") from None
    if client is not None and not isinstance(client, Client):
        raise InputError(f"client must be a dask.distributed.Client, got {type(client).__name__}.")
    own = None
    if client is None:
        try:
            client = own = Client(address, timeout=_CONNECT_TIMEOUT)
        except (OSError, TimeoutError, ValueError) as exc:
            raise InputError(f"cannot reach the dask scheduler at {address} ({exc}); start it with "
                             "`dask scheduler` or check the address.") from None
    try:
        used = f"dask scheduler ({client.scheduler.address})"
        announce(f"{len(jobs)} runs on {used}, dashboard {client.dashboard_link}")
        return _dask_gather(client, jobs, tick, faults), used, client.dashboard_link
    finally:
        if own is not None:
            own.close()


def _dask_gather(client, jobs, tick, faults: Faults) -> dict:
    from distributed import KilledWorker
    from distributed import as_completed as dask_completed

    futures = {client.submit(_one, out, params, faults, pure=False): out for out, params in jobs}
    results = {}
    for fut in dask_completed(list(futures)):
        out = futures[fut]
        tick()
        try:
            results[out] = fut.result()
        except KilledWorker:
            results[out] = {"dir": out, "error": _DIED_TWICE}
        except Exception as exc:  # anything else a worker raised: reported by name, never a traceback
            results[out] = {"dir": out, "error": f"{type(exc).__name__}: {exc}"}
    return results  # which tasks dask rescheduled: the attempts log says (_ran_again)


def _pool_map(jobs, workers: int, tick, faults: Faults) -> dict:
    """Run every job on a process pool; the jobs of a pool broken by a dead worker go to a fresh pool once
    (those that had not started yet too: they have not run, so only the attempts log calls them retried)."""
    results, pending = {}, list(jobs)
    for _attempt in (0, 1):
        broken = []
        with ProcessPoolExecutor(max_workers=min(workers, len(pending))) as pool:
            futures = {pool.submit(_one, out, params, faults): (out, params) for out, params in pending}
            for fut in as_completed(futures):
                out = futures[fut][0]
                try:
                    results[out] = fut.result()
                    tick()
                except BrokenProcessPool:
                    # Some worker died; every job still in the pool fails with it. Runs resume, so a
                    # retry costs at most the states that were in progress.
                    broken.append(futures[fut])
                except Exception as exc:
                    results[out] = {"dir": out, "error": f"{type(exc).__name__}: {exc}"}
                    tick()
        pending = broken
        if not pending:
            break
    for out, _ in pending:
        results[out] = {"dir": out, "error": _DIED_TWICE}
        tick()
    return results


def average_runs(dirs: list[str | Path], grid_step: float = 0.005) -> dict[str, np.ndarray]:
    """Mean and standard error of :data:`AVERAGED_COLUMNS` of several runs at equal Delta rho_V.

    Every run must have a jamming point (a finite ``delta_rho_v`` column); ``n_runs`` in the result is
    the number of runs each grid point averages (the same for all: only the shared range is used)."""
    if not dirs:
        raise InputError("average_runs needs at least one run directory.")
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
