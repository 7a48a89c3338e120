"""The handlers of ``jamkit``'s run commands (compress, ensemble, demo, reproduce) and the summaries they
print: the run options turned into RunParams keywords, the jamming point in one line, a short table of
states. Densities are rho_V, pressures P* = P / K_n (dimensionless), as in states.csv.
"""

from __future__ import annotations

import sys
from pathlib import Path

from .. import constants as C
from ..errors import InputError
from ..report import format_table

__all__ = ["SUMMARY_COLUMNS", "RUN_OPTIONS", "params_from_args", "run_params", "jamming_line", "print_summary",
           "ensemble_lines", "cmd_compress", "cmd_ensemble", "cmd_demo", "cmd_reproduce"]

#: The states.csv columns of the table a run prints.
SUMMARY_COLUMNS = ["index", "rho_v", "delta_rho_v", "z", "z_no_rattlers", "p_star", "k_star", "u_mean",
                   "relax_steps"]

#: The run options that pass to RunParams as given (None: not given, RunParams' default applies).
RUN_OPTIONS = ("n", "mu", "seed", "kn", "boundary", "protocol", "rho_start", "rho_end", "d_rho", "method", "kernel",
               "tol", "save_every", "stepwise_start", "log_steps")


def params_from_args(a) -> dict:
    """The RunParams keywords the user typed: every :data:`RUN_OPTIONS` entry that is not None, and the
    ``--adaptive`` and ``--rescale-positions`` switches when set (the rest keep RunParams' defaults)."""
    given = {k: getattr(a, k) for k in RUN_OPTIONS if getattr(a, k) is not None}
    if a.adaptive:
        given["adaptive"] = True
    if a.rescale_positions:
        given["rescale_positions"] = True
    return given


def run_params(given: dict, from_packing: str | None, command: str):
    """RunParams from the given options; with --from, N, boundary and rho_start come from the file."""
    from ..runs import RunParams, params_from_packing

    if from_packing:
        return params_from_packing(from_packing, **given)
    if "n" not in given:
        raise InputError(f"{command} needs --n N (the number of disks) or --from PACKING.npz.")
    return RunParams(**given)


def cmd_compress(a) -> int:
    """``jamkit compress``: a new run in ``--out``, or with ``--resume`` the killed run there continued
    (the options typed with --resume must be the run's own); then its summary."""
    from ..runs import run_compression

    given = params_from_args(a)
    if a.resume:
        if a.from_packing:
            given["from_packing"] = a.from_packing
        res = run_compression(a.out, None, resume=True, given=given, progress=not a.quiet)
    else:
        res = run_compression(a.out, run_params(given, a.from_packing, "compress"), progress=not a.quiet)
    print_summary(res)
    return 0


def jamming_line(jam) -> str:
    """The jamming point in one line: rho_VC, Z_C with and without rattlers and how it was found; or why
    there is none (not reached, or the start already jammed)."""
    if not jam:
        return "jamming point: not reached in this range"
    if jam.get("kind") == "at_or_below_start":
        return (f"jamming point: at or below the start (rho_V = {jam['rho_vc_upper_bound']:.5f}, "
                f"P* = {jam['p_star_start']:.3g}): the start is already jammed, so delta_rho_v is left empty")
    line = (f"jamming point: rho_VC = {jam['rho_vc']:.5f}   Z_C = {jam['z_c']:.3f}   "
            f"Z_C (no rattlers) = {jam['z_c_no_rattlers']:.3f}   ({jam.get('kind', 'refined')})")
    if jam.get("rho_vc_extrapolated") is not None:
        line += f"; P* -> 0 extrapolated from the first jammed states: {jam['rho_vc_extrapolated']:.5f}"
    return line


def print_summary(res) -> None:
    """A finished run's summary: directory, jamming point, timings, a warning naming the states that hit
    the relaxation step limit, and about a dozen rows of :data:`SUMMARY_COLUMNS` (first to last)."""
    rows = res.rows
    print(f"\nrun directory: {res.directory}  ({len(rows)} states)")
    print(jamming_line(res.jamming))
    t = res.timings
    print("timings: " + ", ".join(f"{k} {v:.2f} s" for k, v in t.items()) + " (per state: timings.csv)")
    stuck = [r["index"] for r in rows if r.get("relax_reason") not in ("converged", "force floor", "none")]
    if stuck:
        print(f"warning: {len(stuck)} state(s) hit the relaxation step limit and are not static "
              f"(indices {stuck[:10]}); see relax_residual in states.csv.", file=sys.stderr)
    if not rows:
        return
    step = max(1, len(rows) // 12)
    shown = rows[::step] + ([rows[-1]] if (len(rows) - 1) % step else [])
    print(format_table(shown, SUMMARY_COLUMNS))


def cmd_ensemble(a) -> int:
    """``jamkit ensemble``: one run per seed (or per ``--from`` packing) and the averages; exit status 1
    when some runs failed (each named with its error on stderr)."""
    from ..ensemble import run_ensemble, run_ensemble_from
    from ..runs import RunParams

    given = params_from_args(a)
    given.pop("seed", None)
    progress = not a.quiet and sys.stderr.isatty()  # a bar in a log file is noise
    if a.from_packing:
        summary = run_ensemble_from(a.out, a.from_packing, given, workers=a.workers, scheduler=a.scheduler,
                                    announce=_announce, progress=progress)
    else:
        if "n" not in given:
            raise InputError("ensemble needs --n N (the number of disks) or --from PACKING.npz ...")
        seeds = list(range(a.first_seed, a.first_seed + a.seeds))
        summary = run_ensemble(a.out, RunParams(**given), seeds, workers=a.workers, scheduler=a.scheduler,
                               announce=_announce, progress=progress)
    for line in ensemble_lines(summary, a.out):
        print(line)
    if summary["failed"]:
        print(f"jamkit: error: {len(summary['failed'])} of {summary['n_runs']} runs failed: "
              + "; ".join(f"{Path(k).name}: {v}" for k, v in summary["failed"].items()), file=sys.stderr)
        return 1
    return 0


def _announce(line: str) -> None:
    """An ensemble's progress line on stderr."""
    print(f"ensemble: {line}", file=sys.stderr, flush=True)


def ensemble_lines(s: dict, out) -> list[str]:
    """The printed summary of an ensemble: every mean with the number of runs it uses, every run left out."""
    name = lambda dirs: ", ".join(Path(x).name for x in dirs)  # noqa: E731
    rho = ("-" if s["rho_vc_mean"] is None else f"{s['rho_vc_mean']:.5f}"
           + ("" if s["rho_vc_sem"] is None else f" +- {s['rho_vc_sem']:.5f} (sem)"))
    z = "-" if s["z_c_mean"] is None else f"{s['z_c_mean']:.3f}"
    lines = [f"ensemble of {s['n_runs']} runs in {out} ({s['scheduler']}): rho_VC = {rho} over {s['rho_vc_n']} runs, "
             f"Z_C = {z} over {s['z_c_n']} runs; curves of {s['curves_n']} runs averaged in {out}/ensemble.csv"]

    if s["no_jamming_point"]:
        lines.append(f"left out (no jamming point in the range): {name(s['no_jamming_point'])}")
    if s["jammed_at_start"]:
        lines.append(f"left out (start already jammed, rho_VC unknown): {name(s['jammed_at_start'])}")
    if s["retried"]:
        lines.append(f"ran again after their worker process died: {name(s['retried'])}")
    return lines


def cmd_demo(a) -> int:
    """The main job in one command: a small compression through jamming, a table and a figure. Run again
    with the same options it reuses the finished run (or resumes a killed one) in --out."""
    from ..plot import plot_run
    from ..runs import RunParams, run_compression

    out = Path(a.out)
    par = RunParams(n=a.n, mu=a.mu, seed=a.seed, rho_start=C.DEMO_RHO_START, rho_end=C.DEMO_RHO_END,
                    d_rho=C.DEMO_D_RHO, kernel=a.kernel)
    res = run_compression(out, par, resume="auto", progress=True)
    print_summary(res)
    fig = plot_run(out)
    print(f"figure: {fig}")
    return 0


def cmd_reproduce(a) -> int:
    """Every figure tutorial at one size, sharing their runs, and DIR/report.md (rerun: only what is missing)."""
    from ..reproduce import reproduce

    try:
        res = reproduce(a.out, a.size, command=f"jamkit reproduce --size {a.size} --out {a.out}",
                        progress=lambda line: print(line, flush=True))
    except KeyboardInterrupt:
        print("jamkit: interrupted; run the same command again to rerun only the tutorials that had not "
              "finished (their runs resume).", file=sys.stderr)
        return 130
    print(f"{len(res.ran)} of {len(res.seconds)} tutorials ran now; report: {res.report}")
    return 0
