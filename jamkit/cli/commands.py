"""The handlers of ``jamkit``'s file and picture commands: each reads its parsed options ``a``, calls the
library, prints what it wrote and returns the exit status (0 done, 1 a cross-check failed). No physics
lives here; errors are the library's :class:`~jamkit.errors.JamkitError`, printed by
:func:`jamkit.cli.main`.
"""

from __future__ import annotations

import sys
from pathlib import Path

from ..errors import InputError
from ..report import format_mapping, json_text

__all__ = ["cmd_init", "cmd_relax", "cmd_measure", "cmd_plot", "cmd_draw", "cmd_animate", "cmd_export", "cmd_view",
           "cmd_lab", "cmd_theory_check", "cmd_crosscheck", "give_umask_mode"]


def cmd_init(a) -> int:
    """``jamkit init``: a random loose (or ``--overlapping``) start of N disks written to ``--out``."""
    from ..io import save_packing
    from ..law import LinearContact
    from ..scenarios import random_loose_packing, random_overlapping_packing

    build = random_overlapping_packing if a.overlapping else random_loose_packing
    p = build(a.n, a.rho, boundary=a.boundary, law=LinearContact(kn=a.kn, mu=a.mu), seed=a.seed)
    save_packing(p, a.out)
    kind = "random overlapping" if a.overlapping else "random loose"
    print(f"wrote {a.out}: {kind} start, N={p.n}, rho_V={p.rho_v:.4f}, {p.boundary.kind} boundary")
    return 0


def cmd_relax(a) -> int:
    """``jamkit relax``: a packing (optionally squeezed to ``--squeeze`` rho_V first) relaxed to static
    equilibrium, saved, and its report and measures printed (or as JSON)."""
    from ..io import load_packing, save_packing
    from ..measure import measure
    from ..relax import relax

    p = load_packing(a.input, format=a.format)
    if a.squeeze is not None:
        from ..protocols import squeeze_to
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
    """``jamkit measure``: the measures of a packing file, or of a run directory's last saved state (its
    files checked against the run's record first)."""
    from ..io import load_packing, run_states
    from ..measure import measure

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


def cmd_plot(a) -> int:
    """``jamkit plot``: a run's curves, or an ensemble's means (a directory with ensemble.json or
    ensemble.csv and no states.csv)."""
    from ..plot import plot_ensemble, plot_run

    d = Path(a.rundir)
    is_ensemble = d.is_dir() and not (d / "states.csv").exists() and any(
        (d / f).exists() for f in ("ensemble.json", "ensemble.csv"))
    out = (plot_ensemble if is_ensemble else plot_run)(a.rundir, a.out)
    print(f"wrote {out}")
    return 0


def cmd_draw(a) -> int:
    """``jamkit draw``: a picture of a packing with its force network (default: beside it, as .png)."""
    from ..io import load_packing
    from ..plot import draw_packing

    out = a.out or str(Path(a.packing).with_suffix(".png"))
    draw_packing(load_packing(a.packing, format=a.format), out, force_scale=a.force_scale, color=a.color)
    print(f"wrote {out}")
    return 0


def cmd_animate(a) -> int:
    """``jamkit animate``: a movie of a run's saved states, after checking its files; refuses an
    ``--every`` that would leave a movie of one frame."""
    from ..animate import animate_run
    from ..io import verify_run_files

    verify_run_files(a.rundir)  # before any frame is drawn: every state's file is the one the run wrote
    saved = len(list((Path(a.rundir) / "packings").glob("state_*.npz")))
    if saved > 1 and a.every >= saved:
        raise InputError(f"--every {a.every} would keep only the first of the {saved} saved states of "
                         f"{a.rundir}, a movie of one frame; use --every {saved - 1} or less.")

    out = animate_run(a.rundir, a.out, fps=a.fps, every=a.every, color=a.color, force_scale=a.force_scale)
    give_umask_mode(out)
    print(f"wrote {out}")
    return 0


def give_umask_mode(path) -> None:
    """The umask's permissions for a file a writer outside jamkit.io made (matplotlib's movie writers
    write into a mkstemp file, private 0o600, that is renamed into place)."""
    import os

    from ..io import new_file_mode

    if Path(path).is_file():
        os.chmod(path, new_file_mode())


def cmd_export(a) -> int:
    """``jamkit export``: a packing as extended XYZ or LAMMPS data, or a run directory as a trajectory."""
    from ..io import export_run, load_packing, write_lammps_data, write_xyz

    if a.format == "lammps" and a.pos_columns != 3:
        raise InputError("--pos-columns applies to --format xyz only; LAMMPS files always have x, y and z.")
    if Path(a.packing).is_dir():
        frames = export_run(a.packing, a.out, format=a.format, forces=not a.no_forces, pos_columns=a.pos_columns)
        kind = "extended XYZ" if a.format == "xyz" else "LAMMPS dump"
        print(f"wrote {a.out}: {frames} states of {a.packing} as a {kind} trajectory")
        return 0
    p = load_packing(a.packing, format=a.input_format)
    if a.format == "xyz":
        write_xyz(p, a.out, forces=not a.no_forces, pos_columns=a.pos_columns)
    else:
        write_lammps_data(p, a.out)
    print(f"wrote {a.out}")
    return 0


def cmd_view(a) -> int:
    """``jamkit view``: a run's classroom page, one self-contained HTML file."""
    from ..view import write_view

    out = write_view(a.rundir, a.out, fps=a.fps, every=a.every)
    print(f"wrote {out}: open it in a browser (one self-contained file, no network needed)")
    return 0


def cmd_lab(a) -> int:
    """``jamkit lab``: serve the classroom lab until Ctrl-C, warning when it listens beyond this machine."""
    import time

    from ..lab import LabSchedule, start_lab

    server = start_lab(a.host, a.port, schedule=LabSchedule(kernel=a.kernel))
    if server.host not in ("127.0.0.1", "::1", "localhost"):
        print(f"jamkit: warning: the lab listens on {server.host}: anyone who can reach this machine can start "
              "compressions.", file=sys.stderr)
    print(f"jamkit lab: open {server.url} in a browser (Ctrl-C stops the lab)", flush=True)
    try:
        while True:
            # Short sleeps: Linux may hand Ctrl-C's SIGINT to any thread of the process (the server's), and then
            # Python only sets a flag that the main thread reads when it next runs; one long sleep read it an
            # hour late (a CI run waited in vain here).
            time.sleep(0.5)
    except KeyboardInterrupt:
        print("jamkit lab: stopped.")
    finally:
        server.close()
    return 0


def cmd_theory_check(a) -> int:
    """``jamkit theory-check``: a run's states against the paper's formulas, as a table or JSON."""
    from ..theory_check import check_run

    print(check_run(a.rundir, as_json=a.json))
    return 0


def cmd_crosscheck(a) -> int:
    """``jamkit crosscheck``: the pymunk cross-check table; exit status 1 when a row failed."""
    try:
        from ..crosscheck import format_table as ctable
        from ..crosscheck import run_crosscheck
    except ImportError as exc:
        raise InputError(f"the pymunk cross-check needs pymunk: pip install jamkit[pymunk] ({exc}).") from None
    rows = run_crosscheck(n=a.n, seeds=a.seeds, mu=a.mu, progress=not a.json)
    if a.json:
        print(json_text(rows))
    else:
        print(ctable(rows))
    return 0 if all(r.get("passed", True) for r in rows) else 1
