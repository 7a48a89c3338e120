"""The ``jamkit`` command line: parsing, calling the library, printing. No physics lives here.

Every :class:`~jamkit.errors.JamkitError` (bad input, unreadable file, numerical blow-up, no
convergence) is printed as one line on stderr and exits with status 2, without a traceback; so are bad
options (checked while parsing, before any work: the argument types below) and, as a last resort, an
``OSError`` no check foresaw. Any other exception is a bug and keeps its traceback.
"""

from __future__ import annotations

import argparse
import inspect
import math
import sys
from pathlib import Path

from . import constants as C
from ._version import __version__
from .errors import InputError, JamkitError
from .report import format_mapping, format_table, json_text

EXIT_USER_ERROR = 2


# --- argument types: each refuses a bad value with one sentence, before any work is done ----------

def _number(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number.") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"{text!r} is not a finite number.")
    return value


def _positive_number(text: str) -> float:
    value = _number(text)
    if value <= 0:
        raise argparse.ArgumentTypeError(f"{text!r} must be a positive number.")
    return value


def _integer(text: str, what: str, minimum: int) -> int:
    try:
        value = int(text, 10)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{what} must be an integer >= {minimum}, got {text!r}.") from None
    if value < minimum:
        raise argparse.ArgumentTypeError(f"{what} must be an integer >= {minimum}, got {value}.")
    return value


def _disk_count(text: str) -> int:
    """N: a positive integer whose run fits in the available memory (checked before allocating)."""
    from .packing import require_memory

    try:
        value = int(text, 10)
    except ValueError:
        value = None
    if value is None or value <= 0:
        raise argparse.ArgumentTypeError(f"the number of disks N must be a positive integer, got {text!r}.")
    try:
        require_memory(value)
    except InputError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
    return value


def _seed(text: str) -> int:
    return _integer(text, "a seed", 0)  # numpy seeds any non-negative integer, however large


def _count(text: str) -> int:
    return _integer(text, "a count", 1)


#: Bounds of the count, rate and scale options that no library call checks before the work starts,
#: each with its reason (the run options' bounds live in RunParams: MAX_RUN_STATES).
MAX_STEPS = 2**62  # the compiled kernels count steps in 64-bit integers
MAX_SEEDS = 10_000
MAX_WORKERS = 61  # the largest process pool Windows allows (concurrent.futures)
FPS_RANGE = (0.01, 100.0)  # GIF frame delays: whole hundredths of a second, at most 655.35 s
FORCE_SCALE_RANGE = (1e-12, 1e3)  # K_n d_S


def _bounded_count(text: str, what: str, maximum: int, reason: str) -> int:
    value = _integer(text, what, 1)
    if value > maximum:
        raise argparse.ArgumentTypeError(f"{what} must be at most {maximum}, got {value}: {reason}.")
    return value


def _steps(text: str) -> int:
    return _bounded_count(text, "a step limit", MAX_STEPS, "the compiled kernels count steps in 64-bit integers")


def _seed_count(text: str) -> int:
    return _bounded_count(text, "the number of seeds", MAX_SEEDS, "each seed is a run directory of its own, "
                          "and more runs than that in one ensemble directory is a mistyped option")


def _workers(text: str) -> int:
    return _bounded_count(text, "the number of workers", MAX_WORKERS, "a process pool holds at most 61 worker "
                          "processes on Windows, and more single-threaded workers than cores only share them")


def _in_range(text: str, what: str, bounds: tuple[float, float], reason: str) -> float:
    value = _positive_number(text)
    lo, hi = bounds
    if not lo <= value <= hi:
        raise argparse.ArgumentTypeError(f"{what} must lie in [{lo:g}, {hi:g}], got {text}: {reason}.")
    return value


def _fps(text: str) -> float:
    return _in_range(text, "fps", FPS_RANGE, "a GIF stores each frame's delay in whole hundredths of a second "
                     "(at most 655.35 s), so above 100 frames per second the delay rounds to 0, which viewers "
                     "replace by their own")


def _force_scale(text: str) -> float:
    return _in_range(text, "the force scale", FORCE_SCALE_RANGE,
                     "lines are drawn 0.1 d_S wide at this force, so below 1e-12 K_n d_S (the round-off of "
                     "float64 positions) every contact is drawn at the widest and above 1e3 (700 times the "
                     "largest normal force two disks can exert, 1.4 K_n d_S) every line is thinner than 1e-4 d_S")


def _writable(text: str, directory: bool) -> str:
    from .io import check_writable

    try:
        check_writable(text, directory=directory)
    except InputError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
    return text


def _output_file(text: str) -> str:
    return _writable(text, directory=False)


def _output_dir(text: str) -> str:
    return _writable(text, directory=True)


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors: ``jamkit: error: <command>: <sentence>`` and exit status 2."""

    def error(self, message: str):  # noqa: D401 - argparse's hook
        message = " ".join(message.split())
        self.exit(EXIT_USER_ERROR, f"jamkit: error: {self.prog}: {message} (see {self.prog} --help)\n")


class _HelpFormatter(argparse.ArgumentDefaultsHelpFormatter):
    """Append "(default: X)" to an option's help unless it has none worth saying (None, False) or
    already says it."""

    def _get_help_string(self, action):
        text = action.help or ""
        if ("default" in text or action.default is None or action.default is False
                or action.default == argparse.SUPPRESS or not action.option_strings):
            return text
        return super()._get_help_string(action)




# --- commands ------------------------------------------------------------------------------------

def cmd_init(a) -> int:
    from .io import save_packing
    from .law import LinearContact
    from .scenarios import random_loose_packing, random_overlapping_packing

    build = random_overlapping_packing if a.overlapping else random_loose_packing
    p = build(a.n, a.rho, boundary=a.boundary, law=LinearContact(kn=a.kn, mu=a.mu), seed=a.seed)
    save_packing(p, a.out)
    kind = "random overlapping" if a.overlapping else "random loose"
    print(f"wrote {a.out}: {kind} start, N={p.n}, rho_V={p.rho_v:.4f}, {p.boundary.kind} boundary")
    return 0


def cmd_relax(a) -> int:
    from .io import load_packing, save_packing
    from .measure import measure
    from .relax import relax

    p = load_packing(a.input, format=a.format)
    if a.squeeze is not None:
        from .protocols import squeeze_to
        p = squeeze_to(p, a.squeeze)
    q, rep = relax(p, method=a.method, tol=a.tol, kernel=a.kernel, max_steps=a.max_steps)
    save_packing(q, a.out)
    out = {"report": rep.as_dict(), "measure": measure(q)}
    if a.json:
        print(json_text(out))
    else:
        print(f"relaxed {a.input} -> {a.out}: {rep.reason} after {rep.steps} steps "
              f"(residual {rep.residual:.3g}, {rep.wall_seconds:.3g} s, kernel {rep.kernel})")
        print(format_mapping(out["measure"]))
    return 0


def cmd_measure(a) -> int:
    from .io import load_packing, run_states
    from .measure import measure

    path = a.packing
    if Path(path).is_dir():  # a run directory: its last saved state, its files checked against the run's record
        path = run_states(path)[-1]
        print(f"measuring {path}", file=sys.stderr)
    m = measure(load_packing(path, format=a.format), phi=a.phi)
    if a.json:
        print(json_text(m))
    else:
        print(format_mapping(m))
    return 0


SUMMARY_COLUMNS = ["index", "rho_v", "delta_rho_v", "z", "z_no_rattlers", "p_star", "k_star", "u_mean",
                   "relax_steps"]


def _params_from_args(a):

    given = {k: getattr(a, k) for k in ("n", "mu", "seed", "kn", "boundary", "protocol", "rho_start", "rho_end",
                                         "d_rho", "method", "kernel", "tol", "save_every", "stepwise_start",
                                         "log_steps")
             if getattr(a, k) is not None}
    if a.adaptive:
        given["adaptive"] = True
    if a.rescale_positions:
        given["rescale_positions"] = True
    return given


def _run_params(given: dict, from_packing: str | None, command: str):
    """RunParams from the given options; with --from, N, boundary and rho_start come from the file."""
    from .runs import RunParams, params_from_packing

    if from_packing:
        return params_from_packing(from_packing, **given)
    if "n" not in given:
        raise InputError(f"{command} needs --n N (the number of disks) or --from PACKING.npz.")
    return RunParams(**given)


def cmd_compress(a) -> int:
    from .runs import run_compression

    given = _params_from_args(a)
    if a.resume:
        res = _resume(a.out, given, a)
    else:
        res = run_compression(a.out, _run_params(given, a.from_packing, "compress"), progress=not a.quiet)
    _summary(res)
    return 0


def _resume(out, given, a):
    """Continue the run in ``out``; the options typed with --resume must be the run's own."""
    from .runs import run_compression

    if a.from_packing:
        given["from_packing"] = a.from_packing
    return run_compression(out, None, resume=True, given=given, progress=not a.quiet)


def _jamming_line(jam) -> str:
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


def _summary(res) -> None:
    rows = res.rows
    print(f"\nrun directory: {res.directory}  ({len(rows)} states)")
    print(_jamming_line(res.jamming))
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


def cmd_plot(a) -> int:
    from .plot import plot_ensemble, plot_run

    d = Path(a.rundir)
    is_ensemble = d.is_dir() and not (d / "states.csv").exists() and any(
        (d / f).exists() for f in ("ensemble.json", "ensemble.csv"))
    out = (plot_ensemble if is_ensemble else plot_run)(a.rundir, a.out)
    print(f"wrote {out}")
    return 0


def cmd_draw(a) -> int:
    from .io import load_packing
    from .plot import draw_packing

    out = a.out or str(Path(a.packing).with_suffix(".png"))
    draw_packing(load_packing(a.packing, format=a.format), out, force_scale=a.force_scale, color=a.color)
    print(f"wrote {out}")
    return 0


def cmd_animate(a) -> int:
    from .animate import animate_run
    from .io import verify_run_files

    verify_run_files(a.rundir)  # before any frame is drawn: every state's file is the one the run wrote
    saved = len(list((Path(a.rundir) / "packings").glob("state_*.npz")))
    if saved > 1 and a.every >= saved:
        raise InputError(f"--every {a.every} would keep only the first of the {saved} saved states of "
                         f"{a.rundir}, a movie of one frame; use --every {saved - 1} or less.")

    out = animate_run(a.rundir, a.out, fps=a.fps, every=a.every, color=a.color, force_scale=a.force_scale)
    _give_umask_mode(out)
    print(f"wrote {out}")
    return 0


def _give_umask_mode(path) -> None:
    """The umask's permissions for a file a writer outside jamkit.io made (matplotlib's movie writers
    write into a mkstemp file, private 0o600, that is renamed into place)."""
    import os

    from .io import new_file_mode

    if Path(path).is_file():
        os.chmod(path, new_file_mode())


def cmd_export(a) -> int:
    from .io import export_run, load_packing, write_lammps_data, write_xyz

    if Path(a.packing).is_dir():
        frames = export_run(a.packing, a.out, format=a.format, forces=not a.no_forces)
        kind = "extended XYZ" if a.format == "xyz" else "LAMMPS dump"
        print(f"wrote {a.out}: {frames} states of {a.packing} as a {kind} trajectory")
        return 0
    p = load_packing(a.packing, format=a.input_format)
    if a.format == "xyz":
        write_xyz(p, a.out, forces=not a.no_forces)
    else:
        write_lammps_data(p, a.out)
    print(f"wrote {a.out}")
    return 0


def cmd_view(a) -> int:
    from .view import write_view

    out = write_view(a.rundir, a.out, fps=a.fps, every=a.every)
    print(f"wrote {out}: open it in a browser (one self-contained file, no network needed)")
    return 0


def cmd_lab(a) -> int:
    import time

    from .lab import LabSchedule, start_lab

    server = start_lab(a.host, a.port, schedule=LabSchedule(kernel=a.kernel))
    if server.host not in ("127.0.0.1", "::1", "localhost"):
        print(f"jamkit: warning: the lab listens on {server.host}: anyone who can reach this machine can start "
              "compressions.", file=sys.stderr)
    print(f"jamkit lab: open {server.url} in a browser (Ctrl-C stops the lab)", flush=True)
    try:
        while True:
            time.sleep(3600)
    except KeyboardInterrupt:
        print("jamkit lab: stopped.")
    finally:
        server.close()
    return 0


def _port(text: str) -> int:
    value = _integer(text, "a port", 0)
    if value > 65535:
        raise argparse.ArgumentTypeError(f"a port must be an integer from 0 to 65535, got {value}.")
    return value


def _add_format_option(s: argparse.ArgumentParser, flag: str = "--format") -> None:
    from .io import READ_FORMATS

    s.add_argument(flag, choices=READ_FORMATS, default=None, dest=flag.lstrip("-").replace("-", "_"),
                   help="format of the packing file (default: from its extension: .npz; .xyz/.extxyz "
                        "extended XYZ; .data/.lmp/.lammps LAMMPS data). For a file without jamkit's "
                        "record, ':circle' reads the container as the circle inscribed in the box and "
                        "':periodic' as the periodic box itself")


def cmd_theory_check(a) -> int:
    from .theory_check import check_run

    print(check_run(a.rundir, as_json=a.json))
    return 0


def cmd_crosscheck(a) -> int:
    try:
        from .crosscheck import format_table as ctable
        from .crosscheck import run_crosscheck
    except ImportError as exc:
        raise InputError(f"the pymunk cross-check needs pymunk: pip install jamkit[pymunk] ({exc}).") from None
    rows = run_crosscheck(n=a.n, seeds=a.seeds, mu=a.mu, progress=not a.json)
    if a.json:
        print(json_text(rows))
    else:
        print(ctable(rows))
    return 0 if all(r.get("passed", True) for r in rows) else 1


def cmd_ensemble(a) -> int:
    from .ensemble import run_ensemble, run_ensemble_from
    from .runs import RunParams

    given = _params_from_args(a)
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
    for line in _ensemble_lines(summary, a.out):
        print(line)
    if summary["failed"]:
        print(f"jamkit: error: {len(summary['failed'])} of {summary['n_runs']} runs failed: "
              + "; ".join(f"{Path(k).name}: {v}" for k, v in summary["failed"].items()), file=sys.stderr)
        return 1
    return 0


def _announce(line: str) -> None:
    print(f"ensemble: {line}", file=sys.stderr, flush=True)


def _ensemble_lines(s: dict, out) -> list[str]:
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
    from .plot import plot_run
    from .runs import RunParams, run_compression

    out = Path(a.out)
    par = RunParams(n=a.n, mu=a.mu, seed=a.seed, rho_start=C.DEMO_RHO_START, rho_end=C.DEMO_RHO_END,
                    d_rho=C.DEMO_D_RHO, kernel=a.kernel)
    res = run_compression(out, par, resume="auto", progress=True)
    _summary(res)
    fig = plot_run(out)
    print(f"figure: {fig}")
    return 0


def cmd_reproduce(a) -> int:
    """Every figure tutorial at one size, sharing their runs, and DIR/report.md (rerun: only what is missing)."""
    from .reproduce import reproduce

    try:
        res = reproduce(a.out, a.size, command=f"jamkit reproduce --size {a.size} --out {a.out}",
                        progress=lambda line: print(line, flush=True))
    except KeyboardInterrupt:
        print("jamkit: interrupted; run the same command again to rerun only the tutorials that had not "
              "finished (their runs resume).", file=sys.stderr)
        return 130
    print(f"{len(res.ran)} of {len(res.seconds)} tutorials ran now; report: {res.report}")
    return 0


def _default(func, name: str):
    """The default of parameter ``name`` of the library function ``func``: the one source of an option's
    default where the command calls that function."""
    return inspect.signature(func).parameters[name].default


def _run_default(name: str):
    """RunParams' default for ``name``: the one source of compress's and ensemble's defaults."""
    from dataclasses import fields

    from .runs import RunParams

    return {f.name: f.default for f in fields(RunParams)}[name]


def _add_run_options(s: argparse.ArgumentParser) -> None:
    """The options of a compression run shared by ``compress`` and ``ensemble`` (None = RunParams default)."""
    from .boundary import BOUNDARIES
    from .constants import LOOSE_RHO
    from .kernels import KERNELS
    from .protocols import LOG_STEP_START, P_TARGET, PROTOCOLS
    from .relax import METHODS

    d = _run_default
    s.add_argument("--n", type=_disk_count, metavar="N",
                   help="number of disks (50:50 bidisperse, radius ratio 1.4); required, except that compress "
                        "can start --from a packing instead (default: none)")
    s.add_argument("--mu", type=_number, metavar="MU",
                   help=f"Coulomb friction coefficient of disk-disk and disk-wall contacts (default {d('mu')})")
    s.add_argument("--kn", type=_number, metavar="KN",
                   help=f"normal stiffness K_n, force per length; reduced results do not depend on it "
                        f"(default {d('kn')})")
    s.add_argument("--boundary", choices=tuple(BOUNDARIES),
                   help=f"circular wall (the paper's container) or periodic square box (default {d('boundary')})")
    s.add_argument("--protocol", choices=PROTOCOLS,
                   help=f"nonaffine: shrink the container and relax (the paper's); affine: rescale positions "
                        f"from the jamming point; affine-fixed: affine with the contact network kept "
                        f"(default {d('protocol')})")
    s.add_argument("--rho-start", type=_number, dest="rho_start", metavar="RHO",
                   help=f"first volume density rho_V = disk area / container area (default {d('rho_start')})")
    s.add_argument("--rho-end", type=_number, dest="rho_end", metavar="RHO",
                   help=f"last volume density rho_V (default {d('rho_end')})")
    s.add_argument("--d-rho", type=_number, dest="d_rho", metavar="DRHO",
                   help=f"compression step in rho_V (default {d('d_rho')})")
    s.add_argument("--adaptive", action="store_true",
                   help="fine steps in rho_V near jamming, coarse elsewhere (default: uniform steps of --d-rho)")
    s.add_argument("--rescale-positions", action="store_true",
                   help="rescale positions affinely with the container before relaxing (default: positions kept)")
    s.add_argument("--method", choices=METHODS,
                   help=f"relaxation to static equilibrium at each state (default {d('method')})")
    s.add_argument("--kernel", choices=KERNELS,
                   help="force kernel (default: numba when it is installed, else numpy)")
    s.add_argument("--tol", type=_number, metavar="TOL",
                   help=f"equilibrium tolerance: largest net force (and torque / r) over the mean contact force, "
                        f"dimensionless (default {d('tol')})")
    s.add_argument("--save-every", type=_count, dest="save_every", metavar="K",
                   help=f"keep the packing file of every K-th state, besides the last and the jamming bracket "
                        f"(default {d('save_every')})")
    s.add_argument("--stepwise-start", action="store_true", default=None, dest="stepwise_start",
                   help=f"reach --rho-start by compressing the loose rho_V = {LOOSE_RHO} start in steps of --d-rho "
                        "(the paper's protocol; default: one affine squeeze and one relaxation)")
    s.add_argument("--log-steps", type=_count, dest="log_steps", metavar="K",
                   help=f"K log-spaced states per decade of Delta rho_V, from {LOG_STEP_START:g} above a "
                        f"pressure-targeted jamming packing (P* ~ {P_TARGET:g}) of the start (or above the --from "
                        "packing) up to --rho-end; "
                        f"0 means uniform steps of --d-rho (default {d('log_steps')})")


def build_parser() -> argparse.ArgumentParser:
    from .boundary import BOUNDARIES
    from .constants import DEFAULT_BOUNDARY, DEFAULT_METHOD, DEFAULT_TOL, LOOSE_RHO
    from .ensemble import run_ensemble
    from .kernels import KERNELS
    from .lab import start_lab
    from .law import LinearContact
    from .relax import METHODS, relax
    from .scenarios import OVERLAP_START_LIMIT, RSA_LIMIT, random_loose_packing
    from .view import view_html

    law = LinearContact()  # the law's defaults are init's

    ap = _Parser(prog="jamkit", description="Jammed soft-disk packings under isotropic compression. Units: "
                 "small-disk diameter d_S = 1, areal mass density 1, time t0 = sqrt(m_S / K_n).",
                 formatter_class=_HelpFormatter)
    ap.add_argument("--version", action="version", version=f"jamkit {__version__}")
    sub = ap.add_subparsers(dest="command", required=True, metavar="COMMAND")

    def command(name: str, help: str) -> argparse.ArgumentParser:
        return sub.add_parser(name, help=help, description=help, formatter_class=_HelpFormatter)

    s = command("init", "write a random start to a file: loose (no overlaps) or --overlapping")
    s.add_argument("--n", type=_disk_count, required=True, metavar="N", help="number of disks (50:50 bidisperse, "
                   "radius ratio 1.4)")
    s.add_argument("--rho", type=_number, default=LOOSE_RHO, metavar="RHO",
                   help=f"volume density rho_V = disk area / container area (loose: at most {RSA_LIMIT}; "
                        f"--overlapping: at most {OVERLAP_START_LIMIT})")
    s.add_argument("--overlapping", action="store_true",
                   help="uniformly random centres, overlaps allowed (the fixed-density quench start; relax it) "
                        "(default: a loose start without overlaps)")
    s.add_argument("--mu", type=_number, default=law.mu, metavar="MU", help="Coulomb friction coefficient")
    s.add_argument("--kn", type=_number, default=law.kn, metavar="KN", help="normal stiffness K_n, force per length")
    s.add_argument("--seed", type=_seed, default=_default(random_loose_packing, "seed"),
                   help="random seed, a non-negative integer")
    s.add_argument("--boundary", choices=tuple(BOUNDARIES), default=DEFAULT_BOUNDARY,
                   help="circular wall or periodic square box")
    s.add_argument("--out", required=True, type=_output_file, metavar="PACKING.npz", help="packing file to write")
    s.set_defaults(func=cmd_init)

    s = command("relax", "relax a packing to static equilibrium")
    s.add_argument("input", metavar="PACKING", help="packing file to relax (.npz, extended XYZ or LAMMPS data)")
    s.add_argument("--out", required=True, type=_output_file, metavar="PACKING.npz",
                   help="packing file to write the relaxed state to")
    s.add_argument("--method", choices=METHODS, default=DEFAULT_METHOD,
                   help=f"relaxation method: {' | '.join(METHODS)}")
    s.add_argument("--tol", type=_number, default=DEFAULT_TOL, metavar="TOL",
                   help="equilibrium tolerance: largest net force over the mean contact force, dimensionless")
    s.add_argument("--kernel", choices=KERNELS, default=None, help=f"force kernel: {' | '.join(KERNELS)} "
                   "(default: numba when it is installed)")
    s.add_argument("--max-steps", type=_steps, metavar="STEPS",
                   default=_default(relax, "max_steps"),
                   help="step (or iteration) limit of the relaxation")
    s.add_argument("--squeeze", type=_positive_number, default=None, metavar="RHO",
                   help="first rescale container and positions affinely to this rho_V (default: no squeeze)")
    s.add_argument("--json", action="store_true", help="print the report and measures as JSON")
    _add_format_option(s)
    s.set_defaults(func=cmd_relax)

    s = command("measure", "measure a static packing")
    s.add_argument("packing", metavar="PACKING.npz", help="packing file to measure, or a run directory (its last "
                   "saved state, after checking its packing files against the run's record)")
    s.add_argument("--json", action="store_true", help="print the measures as JSON")
    s.add_argument("--phi", action="store_true", help="also compute phi (exact union area; slower)")
    _add_format_option(s)
    s.set_defaults(func=cmd_measure)

    s = command("compress", "isotropic compression run into a run directory")
    _add_run_options(s)
    s.add_argument("--seed", type=_seed, help=f"random seed of the loose start, a non-negative integer "
                   f"(default {_run_default('seed')})")
    s.add_argument("--from", dest="from_packing", metavar="PACKING.npz",
                   help="start from this packing (default: a random loose start of --n disks)")
    s.add_argument("--out", required=True, type=_output_dir, metavar="RUNDIR",
                   help="run directory to create (new or empty), or to continue with --resume")
    s.add_argument("--resume", action="store_true", help="continue a killed run in --out")
    s.add_argument("--quiet", action="store_true", help="no progress bar")
    s.set_defaults(func=cmd_compress)

    s = command("ensemble", "the same compression for several seeds in parallel, and averages")
    _add_run_options(s)
    s.add_argument("--seeds", type=_seed_count, default=4, help=f"number of seeds (runs), at most {MAX_SEEDS}")
    s.add_argument("--first-seed", type=_seed, default=0, metavar="SEED",
                   help="seeds are FIRST_SEED, FIRST_SEED + 1, ...")
    s.add_argument("--workers", type=_workers, default=_default(run_ensemble, "workers"),
                   help="number of parallel worker processes")
    s.add_argument("--scheduler", default=None, metavar="auto|dask|processes|tcp://HOST:PORT",
                   help="where the runs execute: auto (dask when it is installed, else a process pool), a local "
                        "dask cluster, a process pool, or a running dask scheduler at an address (default: "
                        "$JAMKIT_SCHEDULER when set, else auto)")
    s.add_argument("--out", required=True, type=_output_dir, metavar="DIR",
                   help="ensemble directory (one run directory per seed, and ensemble.csv)")
    s.add_argument("--from", dest="from_packing", nargs="+", metavar="PACKING.npz",
                   help="one run per start packing (N, boundary, rho_start from each file) instead of seeds (default: "
                        "random loose starts, one per seed)")
    s.add_argument("--quiet", action="store_true", help="no progress bar over the runs (none either when "
                   "stderr is not a terminal)")
    s.set_defaults(func=cmd_ensemble, seed=None)

    s = command("plot", "plot P*, Z, <U> (and K*) versus excess density of a run, or an ensemble's means "
                        "with their standard error")
    s.add_argument("rundir", metavar="RUNDIR", help="run directory (or its states.csv), or an ensemble "
                   "directory (its ensemble.csv)")
    s.add_argument("--out", default=None, type=_output_file, metavar="FIGURE",
                   help="figure file, format from its extension (default: RUNDIR/run.png, or "
                        "ENSEMBLE_DIR/ensemble.png)")
    s.set_defaults(func=cmd_plot)

    s = command("draw", "draw a packing with its force network")
    s.add_argument("packing", metavar="PACKING", help="packing file to draw")
    s.add_argument("--out", default=None, type=_output_file, metavar="FIGURE",
                   help="figure file (default: the packing file's name with .png)")
    s.add_argument("--force-scale", type=_force_scale, default=None, metavar="F", dest="force_scale",
                   help="reference force for the line widths, units K_n d_S, in [1e-12, 1e3] (default: this "
                        "packing's largest force); give the same value to compare pictures")
    s.add_argument("--color", default="species", metavar="MODE",
                   help="colour disks by 'species' or by their own 'pressure', or colour the force lines by "
                        "'force' (0 to --force-scale, with a colour bar)")
    _add_format_option(s)
    s.set_defaults(func=cmd_draw)

    s = command("animate", "a movie of a run directory: the packing frame by frame beside its P* and Z curves")
    s.add_argument("rundir", metavar="RUNDIR", help="run directory (its packings/state_*.npz)")
    s.add_argument("--out", default=None, type=_output_file, metavar="MOVIE",
                   help="movie file, .gif, .mp4 (needs ffmpeg) or .html (default: RUNDIR/run.gif)")
    s.add_argument("--fps", type=_fps, default=4.0, help="frames per second, in [0.01, 100]")
    s.add_argument("--every", type=_count, default=1, help="use every k-th saved state")
    s.add_argument("--color", default="species", metavar="MODE",
                   help="colour disks by 'species' or by their own 'pressure', or force lines by 'force'")
    s.add_argument("--force-scale", type=_force_scale, default=None, metavar="F", dest="force_scale",
                   help="reference force for the line widths, units K_n d_S, in [1e-12, 1e3] (default: the "
                        "densest frame's largest force, one scale for the whole movie)")
    s.set_defaults(func=cmd_animate)

    s = command("view", "write a run's classroom page: one self-contained HTML file (no network) with the "
                        "packing of each saved state, a range and play/pause, and the P* and Z curves")
    s.add_argument("rundir", metavar="RUNDIR", help="run directory (its packings/state_*.npz and states.csv)")
    s.add_argument("--out", default=None, type=_output_file, metavar="PAGE.html",
                   help="HTML file to write (default: RUNDIR/view.html)")
    s.add_argument("--fps", type=_positive_number, default=_default(view_html, "fps"),
                   help="states per second while playing")
    s.add_argument("--every", type=_count, default=_default(view_html, "every"),
                   help="keep every k-th saved state (an N = 2000 state adds ~170 kB to the page)")
    s.set_defaults(func=cmd_view)

    s = command("lab", "serve the classroom lab on this machine: a page where a class sets N and mu, presses "
                       "compress and watches the packing jam")
    s.add_argument("--host", default=_default(start_lab, "host"),
                   help="address to listen on (127.0.0.1: this machine only)")
    s.add_argument("--port", type=_port, default=_default(start_lab, "port"),
                   help="TCP port to listen on; 0 picks a free one (printed)")
    s.add_argument("--kernel", choices=KERNELS, default=None,
                   help="force kernel of the lab's compressions (default: numba when it is installed)")
    s.set_defaults(func=cmd_lab)

    s = command("export", "export a packing to extended XYZ (OVITO, ASE) or a LAMMPS data file, "
                          "or a whole run directory as a trajectory")
    s.add_argument("packing", metavar="PACKING", help="a packing file, or a run directory (all its "
                   "packings/state_*.npz)")
    from .io import EXPORT_FORMATS

    s.add_argument("--format", choices=EXPORT_FORMATS, default=EXPORT_FORMATS[0],
                   help="output: xyz = extended XYZ (multi-frame for a run directory); lammps = LAMMPS data "
                        "file, atom_style sphere (a LAMMPS text dump for a run directory)")
    s.add_argument("--out", required=True, type=_output_file, metavar="FILE", help="file to write")
    s.add_argument("--no-forces", action="store_true", dest="no_forces",
                   help="leave out the XYZ force column (net contact force per disk, units K_n d_S)")
    _add_format_option(s, "--input-format")
    s.set_defaults(func=cmd_export)

    s = command("theory-check", "compare a run's states with the paper's formulas")
    s.add_argument("rundir", metavar="RUNDIR", help="run directory (or its states.csv)")
    s.add_argument("--json", action="store_true", help="print the comparison as JSON")
    s.set_defaults(func=cmd_theory_check)

    s = command("crosscheck", "cross-check collision handling and hard-disk jamming against pymunk")
    s.add_argument("--n", type=_disk_count, default=500, metavar="N", help="number of disks per scene")
    s.add_argument("--seeds", type=_count, default=5, help="number of seeded scenes")
    s.add_argument("--mu", type=_number, default=0.0, metavar="MU", help="Coulomb friction coefficient")
    s.add_argument("--json", action="store_true", help="print the table as JSON")
    s.set_defaults(func=cmd_crosscheck)

    s = command("demo", "the main job: a small compression through jamming, a table and a figure")
    s.add_argument("--n", type=_disk_count, default=C.DEMO_N, metavar="N", help="number of disks")
    s.add_argument("--mu", type=_number, default=_run_default("mu"), metavar="MU", help="Coulomb friction coefficient")
    s.add_argument("--seed", type=_seed, default=C.DEMO_SEED, help="random seed, a non-negative integer")
    s.add_argument("--kernel", choices=KERNELS, default=None,
                   help="force kernel (default: numba when it is installed)")
    s.add_argument("--out", default="runs/demo", type=_output_dir, metavar="RUNDIR",
                   help="run directory (a finished run with the same options is shown again, a killed one "
                        "resumed)")
    s.set_defaults(func=cmd_demo)

    s = command("reproduce", "run every figure tutorial at one size, sharing their runs, and write DIR/report.md: "
                             "the figures and one table against the paper's values (rerun: only what is missing)")
    s.add_argument("--size", default="small", metavar="SIZE",
                   help="tutorial size: smoke (seconds), small (minutes) or paper (N = 2000, 4 seeds; see "
                        "tutorials/README.md)")
    s.add_argument("--out", required=True, type=_output_dir, metavar="DIR",
                   help="output directory: report.md, figures, runs/, logs/ (a directory of another size is refused)")
    s.set_defaults(func=cmd_reproduce)
    return ap


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except JamkitError as exc:
        print(f"jamkit: error: {exc}", file=sys.stderr)
        return EXIT_USER_ERROR
    except KeyboardInterrupt:
        print("jamkit: interrupted; finished states are on disk (use --resume).", file=sys.stderr)
        return 130
    except OSError as exc:
        # Last resort for a file system refusal no check foresaw (disk full, a path vanishing meanwhile):
        # the user's environment, not a bug. Everything else is a bug and keeps its traceback.
        where = f" {exc.filename!r}" if exc.filename else ""
        print(f"jamkit: error: cannot access{where}: {exc.strerror or exc}.", file=sys.stderr)
        return EXIT_USER_ERROR


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
