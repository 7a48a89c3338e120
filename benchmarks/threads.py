"""Both cores in FIRE's compiled segment (issue 27, item 4): the force kernel, the kick and the drift in two
chunks of disks on numba's threads, against the serial kernels, and whole relaxations with and without the
chunks.

The chunks (``jamkit.kernels.numba_fast``: ``_frictionless_chunked``, ``_frictional_chunked``, ``_kick_chunked``,
``_mix_drift_chunked``)
split the disks into 0 .. N/2 - 1 and N/2 .. N - 1 and the pair list at the first pair whose i is in the
second half; each chunk writes only its own disks' forces and hands the other's back as a short list of
cross terms (pairs i < N/2 <= j), added after both. With the disks in Morton order (what a relaxation
uses from ``REORDER_MIN_N``) the halves are compact in space and the cross pairs are a line across the
packing (O(sqrt N)); in the packing's own order half the pairs would cross, so the kernel table orders the
disks along the Morton curve at every N.

1. Kernels: wall-clock microseconds per call (``time.perf_counter``, medians of ``--repeats``
   batches) at each N of ``--sizes``: serial; chunked on 1 thread (the cost of the split itself); chunked on
   2 threads. Scenes: ``scenarios.loose(N)`` squeezed to rho_V = 0.86, not relaxed (a kernel's cost depends
   on its pair list and contacts, not on force balance).
2. ``--relax-sizes``: one 0.1 % shrink (as ``scale.py``'s states: its cached start at rho_V = 0.85, seed 0,
   ``--mu``, default 0) relaxed by ``jamkit.relax`` at each N of ``--relax-sizes`` with the chunks off
   (``THREADS_MIN_N`` above N: the serial kernels), with them on 1 and on 2 threads, and on 2 threads as a
   background job the main thread waits for (``jamkit.runs.background``: a run's jamming bisection). Steps,
   wall seconds, and whether the positions are bit for bit the same in all the chunked runs (they must: the
   bits depend on the chunks, not on the threads).

A parallel region costs a few microseconds to start and both threads must be scheduled to finish it: on
a machine whose second core is busy the chunked kernels are slower than the serial ones (measure idle).

    python benchmarks/threads.py                                  # both parts (~3 min)
    python benchmarks/threads.py --mu 0.5                         # the frictional kernel and shrinks
    python benchmarks/threads.py --sizes 2000 5000 --relax-sizes none --repeats 3   # the smoke size

Writes ``benchmarks/out/threads.json`` and ``benchmarks/out/threads.png``.
"""

from __future__ import annotations

import os

for _name in ("OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "OMP_NUM_THREADS"):
    os.environ[_name] = "1"  # before numpy is imported: threaded BLAS on 2 shared cores is much slower

import argparse  # noqa: E402
import contextlib  # noqa: E402
import json  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
import _machine  # noqa: E402
import numba  # noqa: E402
import numpy as np  # noqa: E402

import jamkit  # noqa: E402
from jamkit import constants as C  # noqa: E402
from jamkit import scenarios  # noqa: E402
from jamkit.cells import morton_order  # noqa: E402
from jamkit.kernels import numba_fast as F  # noqa: E402
from jamkit.kernels import threads  # noqa: E402
from jamkit.protocols import scale_container  # noqa: E402
from jamkit.protocols.steps import squeeze_to  # noqa: E402
from jamkit.runs.background import Background  # noqa: E402
from jamkit.system import System  # noqa: E402

OUT = _machine.OUT
SIZES = (2000, 5000, 10000, 20000, 50000, 100000)
RELAX_SIZES = (20000,)


def _median_us(fn, repeats: int, calls: int) -> float:
    fn()  # compiled and warm
    out = []
    for _ in range(repeats):
        t = time.perf_counter()
        for _ in range(calls):
            fn()
        out.append((time.perf_counter() - t) / calls * 1e6)
    return statistics.median(out)


def kernel_row(n: int, repeats: int, mu: float = 0.0) -> dict:
    """Microseconds per call of the three kernels, serial and chunked on 1 and 2 threads, at N disks (with
    mu > 0 the frictional kernel: springs and increments random and small, undamped, as FIRE calls it)."""
    p = squeeze_to(scenarios.loose(n, 0, mu=mu), 0.86)
    order = morton_order(p.positions, 2.0 * float(p.radii.max()))
    p = jamkit.Packing(p.positions[order], p.radii[order], p.boundary, p.law)
    s = System.for_relaxation(p, "numba")
    pos, radii, masses, pairs, near, params = s.pos, s.radii, s.masses, s.pairs, s.near_wall, s.params
    start = F.chunk_split(pairs, n)
    if start < 0:
        raise RuntimeError(f"the pair list at N = {n} is not sorted by i with i < j: no chunks.")
    dof = 3 if mu > 0 else 2
    cross_j, cross_f = np.empty(start, np.int64), np.empty((start, dof))
    g = np.random.default_rng(1)
    vel, disp = np.zeros((n, dof)), np.zeros((n, 2))
    dq = g.normal(0.0, 1e-4, (n, dof)) if mu > 0 else np.zeros((n, 2))
    springs, walls = g.normal(0.0, 1e-3, (pairs.shape[0], 2)), np.zeros((n, 2))
    if mu > 0:
        def serial_forces():
            return F._frictional(pos, vel, dq, radii, masses, pairs, near, springs, walls, params)

        def chunked_forces():
            return F._frictional_chunked(pos, vel, dq, radii, masses, pairs, near, springs, walls, params, start,
                                         cross_j, cross_f)
    else:
        def serial_forces():
            return F._frictionless(pos, vel, False, radii, masses, pairs, near, params)

        def chunked_forces():
            return F._frictionless_chunked(pos, vel, False, radii, masses, pairs, near, params, start, cross_j,
                                           cross_f)
    force, stats = serial_forces()[0], serial_forces()[-1]
    rel = float(np.abs(chunked_forces()[0] - force).max() / np.abs(force).max())
    inv_mass = 1.0 / np.column_stack([masses] * dof)
    x = pos.copy()
    calls = max(5, int(3e6 / max(pairs.shape[0], 1)))
    kernels = {
        "forces": (serial_forces, chunked_forces),
        "kick": (lambda: F._kick(vel, force, inv_mass, 0.0), lambda: F._kick_chunked(vel, force, inv_mass, 0.0)),
        "drift": (lambda: F._mix_drift(x, vel, force, 1.0, 0.0, 0.0, dq, disp),
                  lambda: F._mix_drift_chunked(x, vel, force, 1.0, 0.0, 0.0, dq, disp)),
    }
    row = {"n": n, "mu": mu, "pairs": int(pairs.shape[0]), "contacts": int(stats[2]),
           "cross": int(np.sum(pairs[:start, 1] >= n // 2)), "chunked_vs_serial_rel": rel}
    threads = numba.get_num_threads()
    for name, (serial, split) in kernels.items():
        numba.set_num_threads(1)
        a = _median_us(serial, repeats, calls)
        b = _median_us(split, repeats, calls)
        numba.set_num_threads(min(2, threads))
        c = _median_us(split, repeats, calls)
        numba.set_num_threads(threads)
        row[name] = {"serial": a, "chunked_1": b, "chunked_2": c}
    row["step"] = {k: sum(row[name][k] for name in kernels) for k in ("serial", "chunked_1", "chunked_2")}
    return row


def relax_row(n: int, mu: float = 0.0) -> dict:
    """One 0.1 % shrink of scale.py's start at N: the serial kernels, then the chunks on 1 and on 2 threads."""
    import scale  # its cached start (built there if missing)

    begin = scale_container(scale.start_packing(n, mu, 0), scale.SHRINK)
    runs = {}
    saved = C.THREADS_MIN_N
    for name, limit, one in (("serial", n + 1, True), ("chunked_1", 0, True), ("chunked_2", 0, False)):
        C.THREADS_MIN_N = limit
        try:
            # jamkit.kernels.threads decides the count at every segment: one_thread() asks for 1.
            with threads.one_thread() if one else contextlib.nullcontext():
                jamkit.relax(begin, max_steps=50, on_limit="flag")  # the segment compiled (a stale cache)
                t = time.perf_counter()
                out, rep = jamkit.relax(begin)
                wall = time.perf_counter() - t
        finally:
            C.THREADS_MIN_N = saved
        runs[name] = {"steps": rep.steps, "wall_s": wall, "ms_per_step": 1e3 * wall / max(rep.steps, 1),
                      "positions": out.positions}
        print(f"  relax N={n} {name}: {rep.steps} steps, {wall:.2f} s", flush=True)
    # The same relaxation as a background job that the main thread waits for (a run's jamming bisection
    # once its compression is done; the main thread has run chunked segments above, so it owns OpenMP threads).
    t = time.perf_counter()
    out, rep = Background(lambda: jamkit.relax(begin)).result()
    wall = time.perf_counter() - t
    runs["background_2"] = {"steps": rep.steps, "wall_s": wall, "ms_per_step": 1e3 * wall / max(rep.steps, 1),
                            "positions": out.positions}
    print(f"  relax N={n} background_2: {rep.steps} steps, {wall:.2f} s", flush=True)
    same = bool(np.array_equal(runs["chunked_1"]["positions"], runs["chunked_2"]["positions"])
                and np.array_equal(runs["chunked_2"]["positions"], runs["background_2"]["positions"]))
    for r in runs.values():
        del r["positions"]
    return {"n": n, "mu": mu, "runs": runs, "same_bits_1_2_threads": same}


def chart(rows: list[dict], path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4.2))
    ns = [r["n"] for r in rows]
    for name, style in (("forces", "o-"), ("kick", "s--"), ("drift", "^:"), ("step", "D-")):
        ax.semilogx(ns, [r[name]["chunked_2"] / r[name]["serial"] for r in rows], style, label=name)
    ax.axhline(1.0, color="k", lw=0.8)
    ax.axhline(0.5, color="0.6", lw=0.8, ls="--")
    ax.set_xlabel("N (disks, Morton order)")
    ax.set_ylabel("two chunks on 2 threads / serial (wall)")
    ax.set_title("both cores: frictionless FIRE step")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="*", default=list(SIZES))
    ap.add_argument("--relax-sizes", nargs="+", default=[str(n) for n in RELAX_SIZES],
                    help="N for the whole relaxations ('none' to skip)")
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--mu", type=float, default=0.0, help="> 0: the frictional kernel and frictional shrinks")
    a = ap.parse_args()
    if a.repeats < 1:
        ap.error("--repeats must be at least 1.")
    relax_sizes = [] if a.relax_sizes == ["none"] else [int(x) for x in a.relax_sizes]
    OUT.mkdir(parents=True, exist_ok=True)
    info = _machine.print_machine()
    print(f"numba threads: {numba.get_num_threads()}; mu = {a.mu:g}", flush=True)
    rows = [kernel_row(n, a.repeats, a.mu) for n in a.sizes]
    if rows:
        print(f"threading layer: {numba.threading_layer()}")
        print()
        print("| N | pairs | cross pairs | kernel | serial us | 2 chunks, 1 thread | 2 chunks, 2 threads | "
              "2 threads / serial |")
        print("|---:|---:|---:|---|---:|---:|---:|---:|")
        for r in rows:
            for name in ("forces", "kick", "drift", "step"):
                k = r[name]
                print(f"| {r['n']} | {r['pairs']} | {r['cross']} | {name} | {k['serial']:.1f} | "
                      f"{k['chunked_1']:.1f} | {k['chunked_2']:.1f} | {k['chunked_2'] / k['serial']:.2f} |")
        pays = [r["n"] for r in rows if r["step"]["chunked_2"] < r["step"]["serial"]]
        print(f"\ncrossover (smallest N from which a step on 2 threads beats the serial one): "
              f"{min(pays) if pays else 'none measured'}")
    relax = [relax_row(n, a.mu) for n in relax_sizes]
    if relax:
        print()
        print("| N | variant | FIRE steps | wall s | ms / step | vs serial (wall) |")
        print("|---:|---|---:|---:|---:|---:|")
        for r in relax:
            base = r["runs"]["serial"]["wall_s"]
            for name, run in r["runs"].items():
                print(f"| {r['n']} | {name} | {run['steps']} | {run['wall_s']:.2f} | {run['ms_per_step']:.3f} | "
                      f"{run['wall_s'] / base:.2f} |")
            print(f"| {r['n']} | 1 and 2 threads (and the job) bit for bit the same | {r['same_bits_1_2_threads']} "
                  "| | | |")
    end = _machine.machine_info()["load_average"]
    print(f"load at the end: {end}")
    (OUT / "threads.json").write_text(json.dumps({"machine": info, "load_average_end": end, "kernels": rows,
                                                  "relax": relax}, indent=1))
    if rows:
        chart(rows, OUT / "threads.png")
    print(f"wrote {OUT / 'threads.json'}" + (f" and {OUT / 'threads.png'}" if rows else ""))


if __name__ == "__main__":
    main()
