"""What committing a state costs against the number of states already in the run (issue 27).

A run commits every finished state (:meth:`jamkit.runs.RunDirectory.commit`): the state's packing file,
the checkpoint (the commit point) and the tables (states.csv, timings.csv, packings/SHA256SUMS). This
times that call alone, N = 2000 by default, for a run of ``--states`` states shaped like the paper run
(161 states; jammed from state ``--jam-at`` on, so that the first jammed state rewrites every row's
delta_rho_v, the bracket packings join the checkpoint there, and each later state changes the k_star of
the one before), and splits each commit into the zlib compression of the packing file, the fsyncs and
the rest. Nothing is relaxed: each state is the start packing with its positions moved by a random
1e-3 d_S (every state's file has other bytes, and compresses like a relaxed packing's random mantissas),
its rows made up from random numbers and derived with :func:`jamkit.runs.rows.derive` as the driver does.
Commits are ``--gap-ms`` apart (a sleep standing in for the state's relaxation: the last packing file's
fsync runs meanwhile on jamkit's fsync thread, as in a run).

    python benchmarks/commit_cost.py                 # N = 2000, 161 states (the paper run's)
    python benchmarks/commit_cost.py --states 20     # the test's size
    python benchmarks/commit_cost.py --gap-ms 0      # commits back to back (no state computed between)
    PYTHONPATH=/tmp/before python benchmarks/commit_cost.py   # the same against another tree's jamkit

Prints the machine, a table of the commit's cost per state in blocks of states and the total, and
writes ``benchmarks/out/commit_cost.json`` and ``benchmarks/out/commit_cost.png`` (ms per state against
the state's index).
"""

from __future__ import annotations

import os

for _name in ("OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "OMP_NUM_THREADS"):
    os.environ[_name] = "1"  # before numpy is imported: threaded BLAS on 2 shared cores is much slower

import argparse  # noqa: E402
import json  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import threading  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
import _machine  # noqa: E402
import numpy as np  # noqa: E402

import jamkit  # noqa: E402
import jamkit.io.files as _files  # noqa: E402
import jamkit.io.npz as _npz  # noqa: E402
from jamkit.protocols import squeeze_to  # noqa: E402
from jamkit.records import STATE_COLUMNS  # noqa: E402
from jamkit.runs import Checkpoint, RunDirectory, RunParams  # noqa: E402
from jamkit.runs.rows import derive  # noqa: E402
from jamkit.scenarios import loose  # noqa: E402

OUT = _machine.OUT


class _Clock:
    """Seconds spent inside wrapped functions, by name, in the main thread only (the commit's: an fsync
    on jamkit's fsync thread overlaps the next state and is not part of the commit's cost)."""

    def __init__(self):
        self.seconds: dict[str, float] = {}
        self._saved = []

    def wrap(self, module, attr: str, name: str) -> None:
        fn = getattr(module, attr)

        def timed(*a, **k):
            if threading.current_thread() is not threading.main_thread():
                return fn(*a, **k)
            t = time.perf_counter()
            try:
                return fn(*a, **k)
            finally:
                self.seconds[name] = self.seconds.get(name, 0.0) + time.perf_counter() - t
        self._saved.append((module, attr, fn))
        setattr(module, attr, timed)

    def restore(self) -> None:
        for module, attr, fn in reversed(self._saved):
            setattr(module, attr, fn)


def _row(rng, index: int, rho: float, jammed: bool) -> dict:
    row = {k: float(rng.random()) for k in STATE_COLUMNS}
    row.update(index=index, rho_v=rho, d_rho=0.005, p_star=float(rng.random()) * 1e-2 if jammed else 0.0,
               n_rattlers=int(rng.integers(100)), n_contacts=int(rng.integers(5000)), relax_steps=int(rng.integers(9000)),
               relax_reason="converged", unjammed=None)
    return row


def one_run(n: int, states: int, jam_at: int, seed: int = 1, gap: float = 0.0) -> dict:
    """Commit ``states`` states of an N-disk run into a new run directory, ``gap`` seconds apart (the
    time a run computes each state, during which the last packing file's fsync proceeds); the seconds
    of each commit and the split of all of them (zlib, fsync in this thread)."""
    rng = np.random.default_rng(seed)
    p0 = squeeze_to(loose(n, seed=seed), 0.8)
    clock = _Clock()
    clock.wrap(_npz, "savez_deflated", "zlib")
    clock.wrap(_files.os, "fsync", "fsync")
    per_state = []
    try:
        with tempfile.TemporaryDirectory(prefix="jamkit-commit-", dir=OUT) as tmp:
            par = RunParams(n=n, rho_start=0.8, rho_end=0.8 + 0.005 * (states - 1), d_rho=0.005)
            rd = RunDirectory.create(Path(tmp) / "run", par)
            ck = Checkpoint(p0, [], [])
            prev = p0
            for i in range(states):
                pos = p0.positions + rng.normal(scale=1e-3, size=p0.positions.shape)
                p = jamkit.Packing(pos, p0.radii, boundary=p0.boundary, law=p0.law,
                                   velocities=rng.normal(scale=1e-7, size=pos.shape))
                ck.rows.append(_row(rng, i, 0.8 + 0.005 * i, i >= jam_at))
                ck.timings.append({"index": i, "wall_seconds": float(rng.random()), "session": 0})
                if i == jam_at and i > 0:  # the first jammed state: the bracket joins the checkpoint
                    ck.bracket, ck.lower, ck.upper = (i - 1, i), prev, p
                    ck.save_file(rd.path / "packings" / "bracket_lower.npz", prev)
                    ck.save_file(rd.path / "packings" / "bracket_upper.npz", p)
                ck.packing = p
                derive(ck.rows, ck.rows[jam_at]["rho_v"] if i >= jam_at else None)
                time.sleep(gap)
                t = time.perf_counter()
                rd.commit(ck, True)
                per_state.append(time.perf_counter() - t)
                prev = p
            rd.close()
    finally:
        clock.restore()
    return {"n": n, "states": states, "jam_at": jam_at, "gap_seconds": gap, "commit_seconds": per_state,
            "split": clock.seconds}


def _table(res: dict) -> str:
    sec = np.array(res["commit_seconds"])
    lines = ["| states | commit ms/state (mean) | of which zlib + fsync (whole run) |", "|---|---|---|"]
    edges = [0, 10, 40, 80, 120, len(sec)]
    for a, b in zip(edges, edges[1:]):
        if b > a and a < len(sec):
            lines.append(f"| {a}-{min(b, len(sec)) - 1} | {1e3 * sec[a:b].mean():.2f} | |")
    split = res["split"]
    lines.append(f"| all {len(sec)} | {1e3 * sec.mean():.2f} (total {sec.sum():.3f} s) | zlib {split.get('zlib', 0):.3f} s, "
                 f"fsync {split.get('fsync', 0):.3f} s (in the commit's thread) |")
    return "\n".join(lines)


def _chart(res: dict, path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 3.5))
    ax.plot(1e3 * np.array(res["commit_seconds"]), ".", ms=3)
    ax.axhline(5.0, color="grey", lw=0.8, ls="--", label="goal: 5 ms per state")
    ax.set(xlabel="state index", ylabel="commit (ms)", title=f"RunDirectory.commit, N = {res['n']} (jamkit {jamkit.__file__})")
    ax.title.set_fontsize(7)
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=2000)
    ap.add_argument("--states", type=int, default=161)
    ap.add_argument("--jam-at", type=int, default=None, help="first jammed state (default: a tenth of the states)")
    ap.add_argument("--repeats", type=int, default=1, help="runs; the one with the least total is reported")
    ap.add_argument("--gap-ms", type=float, default=65.0,
                    help="milliseconds between commits, standing in for a state's computation (paper run: ~65)")
    args = ap.parse_args(argv)
    _machine.print_machine()
    print(f"jamkit from {jamkit.__file__}")
    OUT.mkdir(parents=True, exist_ok=True)
    jam_at = args.states // 10 if args.jam_at is None else args.jam_at
    runs = [one_run(args.n, args.states, jam_at, seed=1, gap=args.gap_ms / 1e3) for _ in range(args.repeats)]
    res = min(runs, key=lambda r: sum(r["commit_seconds"]))
    print(_table(res))
    (OUT / "commit_cost.json").write_text(json.dumps(res, indent=1) + "\n")
    _chart(res, OUT / "commit_cost.png")
    print(f"wrote {OUT / 'commit_cost.json'} and {OUT / 'commit_cost.png'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
