"""The ``jamkit`` command line: parsing, calling the library, printing. No physics lives here.

Every :class:`~jamkit.errors.JamkitError` (bad input, unreadable file, numerical blow-up, no
convergence) is printed as one line on stderr and exits with status 2, without a traceback.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

from .errors import InputError, JamkitError

EXIT_USER_ERROR = 2


def _json_safe(obj):
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    if isinstance(obj, dict):
        return {k: _json_safe(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_json_safe(v) for v in obj]
    return obj


def _fmt(v) -> str:
    if v is None:
        return "-"
    if isinstance(v, float):
        if not math.isfinite(v):
            return "nan"
        return f"{v:.6g}"
    return str(v)


def format_table(rows: list[dict], columns: list[str]) -> str:
    """A plain fixed-width text table of ``rows`` restricted to ``columns``."""
    cells = [[_fmt(r.get(c)) for c in columns] for r in rows]
    widths = [max(len(c), *(len(row[k]) for row in cells)) if cells else len(c) for k, c in enumerate(columns)]
    line = lambda vals: "  ".join(v.rjust(w) for v, w in zip(vals, widths))  # noqa: E731
    return "\n".join([line(columns), line(["-" * w for w in widths])] + [line(r) for r in cells])


def _print_mapping(m: dict) -> None:
    width = max(len(k) for k in m)
    for k, v in m.items():
        print(f"{k.ljust(width)}  {_fmt(v)}")


# --- commands ------------------------------------------------------------------------------------

def cmd_init(a) -> int:
    from .io import save_packing
    from .law import LinearContact
    from .scene import random_loose_packing, random_overlapping_packing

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

    p = load_packing(a.input)
    if a.squeeze is not None:
        from .scenarios import squeeze
        p = squeeze(p, a.squeeze)
    q, rep = relax(p, method=a.method, tol=a.tol, kernel=a.kernel, max_steps=a.max_steps)
    save_packing(q, a.out)
    out = {"report": rep.as_dict(), "measure": measure(q)}
    if a.json:
        print(json.dumps(_json_safe(out), indent=2))
    else:
        print(f"relaxed {a.input} -> {a.out}: {rep.reason} after {rep.steps} steps "
              f"(residual {rep.residual:.3g}, {rep.wall_seconds:.3g} s, kernel {rep.kernel})")
        _print_mapping(out["measure"])
    return 0


def cmd_measure(a) -> int:
    from .io import load_packing
    from .measure import measure

    m = measure(load_packing(a.packing), phi=a.phi)
    if a.json:
        print(json.dumps(_json_safe(m), indent=2))
    else:
        _print_mapping(m)
    return 0


SUMMARY_COLUMNS = ["index", "rho_v", "delta_rho_v", "z", "z_no_rattlers", "p_star", "k_star", "u_mean",
                   "relax_steps", "wall_seconds"]


def _params_from_args(a):

    given = {k: getattr(a, k) for k in ("n", "mu", "seed", "kn", "boundary", "protocol", "rho_start", "rho_end",
                                         "d_rho", "method", "kernel", "tol", "save_every")
             if getattr(a, k) is not None}
    if a.adaptive:
        given["adaptive"] = True
    if a.rescale_positions:
        given["rescale_positions"] = True
    if a.from_packing:
        given["from_packing"] = a.from_packing
    return given


def cmd_compress(a) -> int:
    from .runs import RunParams, run_compression

    given = _params_from_args(a)
    if a.resume:
        res = _resume(a.out, given, a)
    else:
        if "n" not in given and not a.from_packing:
            raise InputError("compress needs --n N (the number of disks) or --from PACKING.npz.")
        res = run_compression(a.out, RunParams(**given), progress=not a.quiet)
    _summary(res)
    return 0


def _resume(out, given, a):
    import json as _json

    from .errors import RunDirectoryError
    from .runs import run_compression

    meta_path = Path(out) / "run.json"
    if not meta_path.is_file():
        raise RunDirectoryError(f"cannot resume: {out!r} is not a jamkit run directory (no run.json).")
    try:
        stored = _json.loads(meta_path.read_text())["params"]
    except (ValueError, KeyError):
        raise RunDirectoryError(f"cannot resume: {str(meta_path)!r} is not a jamkit run description.") from None
    clash = [k for k, v in given.items() if stored.get(k) != v]
    if clash:
        raise RunDirectoryError(f"--resume with parameters that differ from the run's: {', '.join(clash)}.")
    return run_compression(out, None, resume=True, progress=not a.quiet)


def _summary(res) -> None:
    rows = res.rows
    print(f"\nrun directory: {res.directory}  ({len(rows)} states)")
    jam = res.jamming
    if jam:
        print(f"jamming point: rho_VC = {jam['rho_vc']:.5f}   Z_C = {jam['z_c']:.3f}   "
              f"Z_C (no rattlers) = {jam['z_c_no_rattlers']:.3f}")
    else:
        print("jamming point: not reached in this range")
    t = res.timings
    print("timings: " + ", ".join(f"{k} {v:.2f} s" for k, v in t.items()))
    stuck = [r["index"] for r in rows if r.get("relax_reason") not in ("converged", "force floor", "none")]
    if stuck:
        print(f"warning: {len(stuck)} state(s) hit the relaxation step limit and are not static "
              f"(indices {stuck[:10]}); see relax_residual in states.csv.", file=sys.stderr)
    step = max(1, len(rows) // 12)
    shown = rows[::step] + ([rows[-1]] if (len(rows) - 1) % step else [])
    print(format_table(shown, SUMMARY_COLUMNS))


def cmd_plot(a) -> int:
    from .plot import plot_run

    out = plot_run(a.rundir, a.out)
    print(f"wrote {out}")
    return 0


def cmd_draw(a) -> int:
    from .io import load_packing
    from .plot import draw_packing

    out = a.out or str(Path(a.packing).with_suffix(".png"))
    draw_packing(load_packing(a.packing), out)
    print(f"wrote {out}")
    return 0


def cmd_export(a) -> int:
    from .io import load_packing, write_lammps_data, write_xyz

    p = load_packing(a.packing)
    if a.format == "xyz":
        write_xyz(p, a.out)
    else:
        write_lammps_data(p, a.out)
    print(f"wrote {a.out}")
    return 0


def cmd_theory_check(a) -> int:
    from .theory_check import check_run

    print(check_run(a.rundir, as_json=a.json))
    return 0


def cmd_crosscheck(a) -> int:
    try:
        from .crosscheck import format_table as ctable, run_crosscheck
    except ImportError as exc:
        raise InputError(f"the pymunk cross-check needs pymunk: pip install jamkit[pymunk] ({exc}).") from None
    rows = run_crosscheck(n=a.n, seeds=a.seeds, mu=a.mu, progress=not a.json)
    if a.json:
        print(json.dumps(_json_safe(rows), indent=2))
    else:
        print(ctable(rows))
    return 0 if all(r.get("passed", True) for r in rows) else 1


def cmd_ensemble(a) -> int:
    from .ensemble import run_ensemble
    from .runs import RunParams

    given = _params_from_args(a)
    given.pop("seed", None)
    if "n" not in given:
        raise InputError("ensemble needs --n N (the number of disks).")
    seeds = list(range(a.first_seed, a.first_seed + a.seeds))
    summary = run_ensemble(a.out, RunParams(**given), seeds, workers=a.workers, scheduler=a.scheduler)
    print(f"ensemble of {len(seeds)} runs in {a.out}: rho_VC = {summary['rho_vc_mean']} "
          f"+- {summary['rho_vc_sem']} (sem), Z_C = {summary['z_c_mean']}; averages in {a.out}/ensemble.csv")
    return 0


def cmd_demo(a) -> int:
    """The main job in one command: a small compression through jamming, a table and a figure."""
    from .plot import plot_run
    from .runs import RunParams, run_compression

    out = Path(a.out)
    par = RunParams(n=a.n, mu=a.mu, seed=a.seed, rho_start=0.70, rho_end=1.10, d_rho=0.01, kernel=a.kernel)
    res = run_compression(out, par, progress=True)
    _summary(res)
    fig = plot_run(out)
    print(f"figure: {fig}")
    return 0


def _add_run_options(s: argparse.ArgumentParser) -> None:
    """The options of a compression run shared by ``compress`` and ``ensemble`` (None = RunParams default)."""
    s.add_argument("--n", type=int)
    s.add_argument("--mu", type=float)
    s.add_argument("--kn", type=float)
    s.add_argument("--boundary", choices=["circle", "periodic"])
    s.add_argument("--protocol", choices=["nonaffine", "affine", "affine-fixed"])
    s.add_argument("--rho-start", type=float, dest="rho_start")
    s.add_argument("--rho-end", type=float, dest="rho_end")
    s.add_argument("--d-rho", type=float, dest="d_rho")
    s.add_argument("--adaptive", action="store_true", help="fine steps near jamming, coarse elsewhere")
    s.add_argument("--rescale-positions", action="store_true", help="rescale positions affinely before relaxing")
    s.add_argument("--method", choices=["fire", "damped", "lbfgs"])
    s.add_argument("--kernel", choices=["numba", "numpy"])
    s.add_argument("--tol", type=float)
    s.add_argument("--save-every", type=int, dest="save_every", help="keep every k-th packing file")


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="jamkit", description="Jammed soft-disk packings under isotropic compression.")
    ap.add_argument("--version", action="version", version=f"jamkit {_version()}")
    sub = ap.add_subparsers(dest="command", required=True, metavar="COMMAND")

    s = sub.add_parser("init", help="write a random start to a file: loose (no overlaps) or --overlapping")
    s.add_argument("--n", type=int, required=True)
    s.add_argument("--rho", type=float, default=0.4,
                   help="volume density rho_V (loose: <= 0.5; --overlapping: <= 1.6)")
    s.add_argument("--overlapping", action="store_true",
                   help="uniformly random centres, overlaps allowed (the fixed-density quench start; relax it)")
    s.add_argument("--mu", type=float, default=0.0)
    s.add_argument("--kn", type=float, default=1.0)
    s.add_argument("--seed", type=int, default=0)
    s.add_argument("--boundary", choices=["circle", "periodic"], default="circle")
    s.add_argument("--out", required=True)
    s.set_defaults(func=cmd_init)

    s = sub.add_parser("relax", help="relax a packing to static equilibrium")
    s.add_argument("input")
    s.add_argument("--out", required=True)
    s.add_argument("--method", default="fire", help="fire | damped | lbfgs")
    s.add_argument("--tol", type=float, default=1e-6)
    s.add_argument("--kernel", default=None, help="numba | numpy")
    s.add_argument("--max-steps", type=int, default=200_000)
    s.add_argument("--squeeze", type=float, default=None, metavar="RHO",
                   help="first rescale container and positions affinely to this rho_V")
    s.add_argument("--json", action="store_true")
    s.set_defaults(func=cmd_relax)

    s = sub.add_parser("measure", help="measure a static packing")
    s.add_argument("packing")
    s.add_argument("--json", action="store_true")
    s.add_argument("--phi", action="store_true", help="also compute phi (exact union area; slower)")
    s.set_defaults(func=cmd_measure)

    s = sub.add_parser("compress", help="isotropic compression run into a run directory")
    _add_run_options(s)
    s.add_argument("--seed", type=int)
    s.add_argument("--from", dest="from_packing", metavar="PACKING.npz", help="start from this packing")
    s.add_argument("--out", required=True)
    s.add_argument("--resume", action="store_true", help="continue a killed run in --out")
    s.add_argument("--quiet", action="store_true", help="no progress bar")
    s.set_defaults(func=cmd_compress)

    s = sub.add_parser("ensemble", help="the same compression for several seeds in parallel, and averages")
    _add_run_options(s)
    s.add_argument("--seeds", type=int, default=4, help="number of seeds")
    s.add_argument("--first-seed", type=int, default=0)
    s.add_argument("--workers", type=int, default=2)
    s.add_argument("--scheduler", choices=["auto", "dask", "processes"], default="auto")
    s.add_argument("--out", required=True)
    s.set_defaults(func=cmd_ensemble, seed=None, from_packing=None)

    s = sub.add_parser("plot", help="plot P*, Z, <U> (and K*) versus excess density of a run")
    s.add_argument("rundir")
    s.add_argument("--out", default=None)
    s.set_defaults(func=cmd_plot)

    s = sub.add_parser("draw", help="draw a packing with its force network")
    s.add_argument("packing")
    s.add_argument("--out", default=None)
    s.set_defaults(func=cmd_draw)

    s = sub.add_parser("export", help="export a packing to extended XYZ (OVITO) or a LAMMPS data file")
    s.add_argument("packing")
    s.add_argument("--format", choices=["xyz", "lammps"], default="xyz")
    s.add_argument("--out", required=True)
    s.set_defaults(func=cmd_export)

    s = sub.add_parser("theory-check", help="compare a run's states with the paper's formulas")
    s.add_argument("rundir")
    s.add_argument("--json", action="store_true")
    s.set_defaults(func=cmd_theory_check)

    s = sub.add_parser("crosscheck", help="cross-check collision handling and hard-disk jamming against pymunk")
    s.add_argument("--n", type=int, default=500)
    s.add_argument("--seeds", type=int, default=5)
    s.add_argument("--mu", type=float, default=0.0)
    s.add_argument("--json", action="store_true")
    s.set_defaults(func=cmd_crosscheck)

    s = sub.add_parser("demo", help="the main job: a small compression through jamming, a table and a figure")
    s.add_argument("--n", type=int, default=300)
    s.add_argument("--mu", type=float, default=0.0)
    s.add_argument("--seed", type=int, default=1)
    s.add_argument("--kernel", choices=["numba", "numpy"], default=None)
    s.add_argument("--out", default="runs/demo")
    s.set_defaults(func=cmd_demo)
    return ap


def _version() -> str:
    from . import __version__
    return __version__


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


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
