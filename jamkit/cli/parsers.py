"""One parser builder per ``jamkit`` command: each adds its sub-command with its options and their help.

Choices come from the registries (boundaries: :data:`jamkit.boundaries.BOUNDARIES`; relaxation methods:
:data:`jamkit.relax.METHODS`; protocols: :data:`jamkit.protocols.PROTOCOLS`; kernels:
:data:`jamkit.kernels.KERNELS`; file formats: :mod:`jamkit.io`), defaults from the library functions the
command calls (:func:`~jamkit.cli.options.library_default`) or from RunParams
(:func:`~jamkit.cli.options.run_default`), bounds from :mod:`jamkit.cli.options`. The library modules are
imported inside the builders, when the parser is built, not when ``jamkit`` is imported. Every builder
takes the sub-parsers action and returns its sub-parser; :func:`jamkit.cli.build_parser` attaches the
command's handler.
"""

from __future__ import annotations

import argparse

from .. import constants as C
from ..constants import LOOSE_RHO
from .options import (
    MAX_SEEDS,
    HelpFormatter,
    add_format_option,
    count,
    disk_count,
    force_scale,
    fps,
    library_default,
    number,
    output_dir,
    output_file,
    port,
    positive_number,
    run_default,
    seed,
    seed_count,
    steps,
    workers,
)

__all__ = ["command", "spoken_list", "add_run_options", "add_init", "add_relax", "add_measure", "add_compress",
           "add_ensemble", "add_plot", "add_draw", "add_animate", "add_view", "add_lab", "add_export",
           "add_theory_check", "add_crosscheck", "add_demo", "add_reproduce"]


def command(sub, name: str, help: str) -> argparse.ArgumentParser:
    """The sub-parser of command ``name``, its ``help`` shown in ``jamkit --help`` and as its description."""
    return sub.add_parser(name, help=help, description=help, formatter_class=HelpFormatter)


def _boundary_option(s: argparse.ArgumentParser, default, default_text: str) -> None:
    """``--boundary``, one of :data:`jamkit.boundaries.BOUNDARIES`, its help naming each boundary by its
    ``description`` (so that a boundary added to the registry is described without an edit here)."""
    from ..boundary import BOUNDARIES

    classes = BOUNDARIES if isinstance(BOUNDARIES, dict) else {}  # a registry of bare names: described by them
    names = [getattr(classes.get(kind), "description", "") or kind for kind in BOUNDARIES]
    s.add_argument("--boundary", choices=tuple(BOUNDARIES), default=default, help=spoken_list(names) + default_text)


def spoken_list(names: list[str]) -> str:
    """``names`` as a sentence lists them: "a", "a or b", "a, b, or c".

    >>> spoken_list(["circle", "periodic box", "box"])
    'circle, periodic box, or box'
    """
    if len(names) < 3:
        return " or ".join(names)
    return ", ".join(names[:-1]) + ", or " + names[-1]


def _kernel_option(s: argparse.ArgumentParser, help: str) -> None:
    """``--kernel``, the force kernel, one of :data:`jamkit.kernels.KERNELS` (None: numba when installed)."""
    from ..kernels import KERNELS

    s.add_argument("--kernel", choices=KERNELS, default=None, help=help)


def add_run_options(s: argparse.ArgumentParser) -> None:
    """The options of a compression run shared by ``compress`` and ``ensemble`` (None = RunParams default)."""
    from ..protocols import LOG_STEP_START, P_TARGET, PROTOCOLS
    from ..relax import METHODS

    d = run_default
    s.add_argument("--n", type=disk_count, metavar="N",
                   help="number of disks (50:50 bidisperse, radius ratio 1.4); required, except that compress "
                        "can start --from a packing instead (default: none)")
    s.add_argument("--mu", type=number, metavar="MU",
                   help=f"Coulomb friction coefficient of disk-disk and disk-wall contacts (default {d('mu')})")
    s.add_argument("--kn", type=number, metavar="KN",
                   help=f"normal stiffness K_n, force per length; reduced results do not depend on it "
                        f"(default {d('kn')})")
    _boundary_option(s, None, f" (default {d('boundary')})")
    s.add_argument("--protocol", choices=tuple(PROTOCOLS),
                   help=f"nonaffine: shrink the container and relax (the paper's); affine: rescale positions "
                        f"from the jamming point; affine-fixed: affine with the contact network kept "
                        f"(default {d('protocol')})")
    s.add_argument("--rho-start", type=number, dest="rho_start", metavar="RHO",
                   help=f"first volume density rho_V = disk area / container area (default {d('rho_start')})")
    s.add_argument("--rho-end", type=number, dest="rho_end", metavar="RHO",
                   help=f"last volume density rho_V (default {d('rho_end')})")
    s.add_argument("--d-rho", type=number, dest="d_rho", metavar="DRHO",
                   help=f"compression step in rho_V (default {d('d_rho')})")
    s.add_argument("--adaptive", action="store_true",
                   help="fine steps in rho_V near jamming, coarse elsewhere (default: uniform steps of --d-rho)")
    s.add_argument("--rescale-positions", action="store_true",
                   help="rescale positions affinely with the container before relaxing (default: positions kept)")
    s.add_argument("--method", choices=tuple(METHODS),
                   help=f"relaxation to static equilibrium at each state (default {d('method')})")
    _kernel_option(s, "force kernel (default: numba when it is installed, else numpy)")
    s.add_argument("--tol", type=number, metavar="TOL",
                   help=f"equilibrium tolerance: largest net force (and torque / r) over the mean contact force, "
                        f"dimensionless (default {d('tol')})")
    s.add_argument("--save-every", type=count, dest="save_every", metavar="K",
                   help=f"keep the packing file of every K-th state, besides the last and the jamming bracket "
                        f"(default {d('save_every')})")
    s.add_argument("--stepwise-start", action="store_true", default=None, dest="stepwise_start",
                   help=f"reach --rho-start by compressing the loose rho_V = {LOOSE_RHO} start in steps of --d-rho "
                        "(the paper's protocol; default: one affine squeeze and one relaxation)")
    s.add_argument("--log-steps", type=count, dest="log_steps", metavar="K",
                   help=f"K log-spaced states per decade of Delta rho_V, from {LOG_STEP_START:g} above a "
                        f"pressure-targeted jamming packing (P* ~ {P_TARGET:g}) of the start (or above the --from "
                        "packing) up to --rho-end; "
                        f"0 means uniform steps of --d-rho (default {d('log_steps')})")


def add_init(sub) -> argparse.ArgumentParser:
    """``jamkit init``: a random start, loose or overlapping, written to a packing file."""
    from ..law import LinearContact
    from ..scenarios import OVERLAP_START_LIMIT, RSA_LIMIT, random_loose_packing

    law = LinearContact()  # the law's defaults are init's
    s = command(sub, "init", "write a random start to a file: loose (no overlaps) or --overlapping")
    s.add_argument("--n", type=disk_count, required=True, metavar="N", help="number of disks (50:50 bidisperse, "
                   "radius ratio 1.4)")
    s.add_argument("--rho", type=number, default=LOOSE_RHO, metavar="RHO",
                   help=f"volume density rho_V = disk area / container area (loose: at most {RSA_LIMIT}; "
                        f"--overlapping: at most {OVERLAP_START_LIMIT})")
    s.add_argument("--overlapping", action="store_true",
                   help="uniformly random centres, overlaps allowed (the fixed-density quench start; relax it) "
                        "(default: a loose start without overlaps)")
    s.add_argument("--mu", type=number, default=law.mu, metavar="MU", help="Coulomb friction coefficient")
    s.add_argument("--kn", type=number, default=law.kn, metavar="KN", help="normal stiffness K_n, force per length")
    s.add_argument("--seed", type=seed, default=library_default(random_loose_packing, "seed"),
                   help="random seed, a non-negative integer")
    _boundary_option(s, C.DEFAULT_BOUNDARY, "")
    s.add_argument("--out", required=True, type=output_file, metavar="PACKING.npz", help="packing file to write")
    return s


def add_relax(sub) -> argparse.ArgumentParser:
    """``jamkit relax``: one packing relaxed to static equilibrium."""
    from ..kernels import KERNELS
    from ..relax import METHODS, relax

    s = command(sub, "relax", "relax a packing to static equilibrium")
    s.add_argument("input", metavar="PACKING", help="packing file to relax (.npz, extended XYZ or LAMMPS data)")
    s.add_argument("--out", required=True, type=output_file, metavar="PACKING.npz",
                   help="packing file to write the relaxed state to")
    s.add_argument("--method", choices=tuple(METHODS), default=C.DEFAULT_METHOD,
                   help=f"relaxation method: {' | '.join(METHODS)}")
    s.add_argument("--tol", type=number, default=C.DEFAULT_TOL, metavar="TOL",
                   help="equilibrium tolerance: largest net force over the mean contact force, dimensionless")
    _kernel_option(s, f"force kernel: {' | '.join(KERNELS)} (default: numba when it is installed)")
    s.add_argument("--max-steps", type=steps, metavar="STEPS", default=library_default(relax, "max_steps"),
                   help="step (or iteration) limit of the relaxation")
    s.add_argument("--squeeze", type=positive_number, default=None, metavar="RHO",
                   help="first rescale container and positions affinely to this rho_V (default: no squeeze)")
    s.add_argument("--json", action="store_true", help="print the report and measures as JSON")
    add_format_option(s)
    return s


def add_measure(sub) -> argparse.ArgumentParser:
    """``jamkit measure``: the bulk measures of a packing file or of a run's last state."""
    s = command(sub, "measure", "measure a static packing")
    s.add_argument("packing", metavar="PACKING.npz", help="packing file to measure, or a run directory (its last "
                   "saved state, after checking its packing files against the run's record)")
    s.add_argument("--json", action="store_true", help="print the measures as JSON")
    s.add_argument("--phi", action="store_true", help="also compute phi (exact union area; slower)")
    add_format_option(s)
    return s


def add_compress(sub) -> argparse.ArgumentParser:
    """``jamkit compress``: one isotropic compression run into a run directory."""
    s = command(sub, "compress", "isotropic compression run into a run directory")
    add_run_options(s)
    s.add_argument("--seed", type=seed, help=f"random seed of the loose start, a non-negative integer "
                   f"(default {run_default('seed')})")
    s.add_argument("--from", dest="from_packing", metavar="PACKING.npz",
                   help="start from this packing (default: a random loose start of --n disks)")
    s.add_argument("--out", required=True, type=output_dir, metavar="RUNDIR",
                   help="run directory to create (new or empty), or to continue with --resume")
    s.add_argument("--resume", action="store_true", help="continue a killed run in --out")
    s.add_argument("--quiet", action="store_true", help="no progress bar")
    return s


def add_ensemble(sub) -> argparse.ArgumentParser:
    """``jamkit ensemble``: the same compression for several seeds (or start packings) in parallel."""
    from ..ensemble import run_ensemble

    s = command(sub, "ensemble", "the same compression for several seeds in parallel, and averages")
    add_run_options(s)
    s.add_argument("--seeds", type=seed_count, default=4, help=f"number of seeds (runs), at most {MAX_SEEDS}")
    s.add_argument("--first-seed", type=seed, default=0, metavar="SEED",
                   help="seeds are FIRST_SEED, FIRST_SEED + 1, ...")
    s.add_argument("--workers", type=workers, default=library_default(run_ensemble, "workers"),
                   help="number of parallel worker processes")
    s.add_argument("--scheduler", default=None, metavar="auto|dask|processes|tcp://HOST:PORT",
                   help="where the runs execute: auto (dask when it is installed, else a process pool), a local "
                        "dask cluster, a process pool, or a running dask scheduler at an address (default: "
                        "$JAMKIT_SCHEDULER when set, else auto)")
    s.add_argument("--out", required=True, type=output_dir, metavar="DIR",
                   help="ensemble directory (one run directory per seed, and ensemble.csv)")
    s.add_argument("--from", dest="from_packing", nargs="+", metavar="PACKING.npz",
                   help="one run per start packing (N, boundary, rho_start from each file) instead of seeds (default: "
                        "random loose starts, one per seed)")
    s.add_argument("--quiet", action="store_true", help="no progress bar over the runs (none either when "
                   "stderr is not a terminal)")
    s.set_defaults(seed=None)
    return s


def add_plot(sub) -> argparse.ArgumentParser:
    """``jamkit plot``: the curves of a run or of an ensemble's means."""
    s = command(sub, "plot", "plot P*, Z, <U> (and K*) versus excess density of a run, or an ensemble's means "
                             "with their standard error")
    s.add_argument("rundir", metavar="RUNDIR", help="run directory (or its states.csv), or an ensemble "
                   "directory (its ensemble.csv)")
    s.add_argument("--out", default=None, type=output_file, metavar="FIGURE",
                   help="figure file, format from its extension (default: RUNDIR/run.png, or "
                        "ENSEMBLE_DIR/ensemble.png)")
    return s


def _color_option(s: argparse.ArgumentParser, help: str) -> None:
    """``--color``: disks by species or pressure, or force lines by force (:data:`jamkit.plot.COLOR_MODES`)."""
    s.add_argument("--color", default="species", metavar="MODE", help=help)


def _force_scale_option(s: argparse.ArgumentParser, default_text: str) -> None:
    """``--force-scale``: the reference force of the line widths, K_n d_S, bounded by
    :data:`~jamkit.cli.options.FORCE_SCALE_RANGE`; ``default_text`` says what is used without it."""
    s.add_argument("--force-scale", type=force_scale, default=None, metavar="F", dest="force_scale",
                   help=f"reference force for the line widths, units K_n d_S, in [1e-12, 1e3] {default_text}")


def add_draw(sub) -> argparse.ArgumentParser:
    """``jamkit draw``: a picture of one packing with its force network."""
    s = command(sub, "draw", "draw a packing with its force network")
    s.add_argument("packing", metavar="PACKING", help="packing file to draw")
    s.add_argument("--out", default=None, type=output_file, metavar="FIGURE",
                   help="figure file (default: the packing file's name with .png)")
    _force_scale_option(s, "(default: this packing's largest force); give the same value to compare pictures")
    _color_option(s, "colour disks by 'species' or by their own 'pressure', or colour the force lines by "
                     "'force' (0 to --force-scale, with a colour bar)")
    add_format_option(s)
    return s


def add_animate(sub) -> argparse.ArgumentParser:
    """``jamkit animate``: a movie of a run directory's saved states."""
    s = command(sub, "animate", "a movie of a run directory: the packing frame by frame beside its P* and Z curves")
    s.add_argument("rundir", metavar="RUNDIR", help="run directory (its packings/state_*.npz)")
    s.add_argument("--out", default=None, type=output_file, metavar="MOVIE",
                   help="movie file, .gif, .mp4 (needs ffmpeg) or .html (default: RUNDIR/run.gif)")
    s.add_argument("--fps", type=fps, default=4.0, help="frames per second, in [0.01, 100]")
    s.add_argument("--every", type=count, default=1, help="use every k-th saved state")
    _color_option(s, "colour disks by 'species' or by their own 'pressure', or force lines by 'force'")
    _force_scale_option(s, "(default: the densest frame's largest force, one scale for the whole movie)")
    return s


def add_view(sub) -> argparse.ArgumentParser:
    """``jamkit view``: a run's classroom page, one self-contained HTML file."""
    from ..view import view_html

    s = command(sub, "view", "write a run's classroom page: one self-contained HTML file (no network) with the "
                             "packing of each saved state, a range and play/pause, and the P* and Z curves")
    s.add_argument("rundir", metavar="RUNDIR", help="run directory (its packings/state_*.npz and states.csv)")
    s.add_argument("--out", default=None, type=output_file, metavar="PAGE.html",
                   help="HTML file to write (default: RUNDIR/view.html)")
    s.add_argument("--fps", type=positive_number, default=library_default(view_html, "fps"),
                   help="states per second while playing")
    s.add_argument("--every", type=count, default=library_default(view_html, "every"),
                   help="keep every k-th saved state (an N = 2000 state adds ~170 kB to the page)")
    return s


def add_lab(sub) -> argparse.ArgumentParser:
    """``jamkit lab``: serve the classroom lab page on this machine."""
    from ..lab import start_lab

    s = command(sub, "lab", "serve the classroom lab on this machine: a page where a class sets N and mu, presses "
                            "compress and watches the packing jam")
    s.add_argument("--host", default=library_default(start_lab, "host"),
                   help="address to listen on (127.0.0.1: this machine only)")
    s.add_argument("--port", type=port, default=library_default(start_lab, "port"),
                   help="TCP port to listen on; 0 picks a free one (printed)")
    _kernel_option(s, "force kernel of the lab's compressions (default: numba when it is installed)")
    return s


def add_export(sub) -> argparse.ArgumentParser:
    """``jamkit export``: a packing or a whole run to extended XYZ or LAMMPS."""
    from ..io import EXPORT_FORMATS
    from ..io.xyz import POS_COLUMNS

    s = command(sub, "export", "export a packing to extended XYZ (OVITO, ASE) or a LAMMPS data file, "
                               "or a whole run directory as a trajectory")
    s.add_argument("packing", metavar="PACKING", help="a packing file, or a run directory (all its "
                   "packings/state_*.npz)")
    s.add_argument("--format", choices=EXPORT_FORMATS, default=EXPORT_FORMATS[0],
                   help="output: xyz = extended XYZ (multi-frame for a run directory); lammps = LAMMPS data "
                        "file, atom_style sphere (a LAMMPS text dump for a run directory)")
    s.add_argument("--out", required=True, type=output_file, metavar="FILE", help="file to write")
    s.add_argument("--no-forces", action="store_true", dest="no_forces",
                   help="leave out the XYZ force column (net contact force per disk, units K_n d_S)")
    s.add_argument("--pos-columns", type=int, choices=POS_COLUMNS, default=3, dest="pos_columns",
                   help="XYZ pos columns: 3 = x, y, z = 0 (ASE's 2D slab; default), 2 = x, y only (the form "
                        "OVITO marks as a 2D cell; ASE cannot read it)")
    add_format_option(s, "--input-format")
    return s


def add_theory_check(sub) -> argparse.ArgumentParser:
    """``jamkit theory-check``: a run's states against the paper's formulas."""
    s = command(sub, "theory-check", "compare a run's states with the paper's formulas")
    s.add_argument("rundir", metavar="RUNDIR", help="run directory (or its states.csv)")
    s.add_argument("--json", action="store_true", help="print the comparison as JSON")
    return s


def add_crosscheck(sub) -> argparse.ArgumentParser:
    """``jamkit crosscheck``: collision handling and hard-disk jamming against pymunk."""
    s = command(sub, "crosscheck", "cross-check collision handling and hard-disk jamming against pymunk")
    s.add_argument("--n", type=disk_count, default=500, metavar="N", help="number of disks per scene")
    s.add_argument("--seeds", type=count, default=5, help="number of seeded scenes")
    s.add_argument("--mu", type=number, default=0.0, metavar="MU", help="Coulomb friction coefficient")
    s.add_argument("--json", action="store_true", help="print the table as JSON")
    return s


def add_demo(sub) -> argparse.ArgumentParser:
    """``jamkit demo``: the main job, a small compression through jamming, a table and a figure."""
    s = command(sub, "demo", "the main job: a small compression through jamming, a table and a figure")
    s.add_argument("--n", type=disk_count, default=C.DEMO_N, metavar="N", help="number of disks")
    s.add_argument("--mu", type=number, default=run_default("mu"), metavar="MU", help="Coulomb friction coefficient")
    s.add_argument("--seed", type=seed, default=C.DEMO_SEED, help="random seed, a non-negative integer")
    _kernel_option(s, "force kernel (default: numba when it is installed)")
    s.add_argument("--out", default="runs/demo", type=output_dir, metavar="RUNDIR",
                   help="run directory (a finished run with the same options is shown again, a killed one "
                        "resumed)")
    return s


def add_reproduce(sub) -> argparse.ArgumentParser:
    """``jamkit reproduce``: every figure tutorial at one size and DIR/report.md."""
    s = command(sub, "reproduce", "run every figure tutorial at one size, sharing their runs, and write DIR/report.md: "
                                  "the figures and one table against the paper's values (rerun: only what is missing)")
    s.add_argument("--size", default="small", metavar="SIZE",
                   help="tutorial size: smoke (seconds), small (minutes) or paper (N = 2000, 4 seeds; see "
                        "tutorials/README.md)")
    s.add_argument("--out", required=True, type=output_dir, metavar="DIR",
                   help="output directory: report.md, figures, runs/, logs/ (a directory of another size is refused)")
    return s
