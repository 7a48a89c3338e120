"""This machine's memory bandwidth and the force kernels' bytes per contact (issue 27, item 5, the measuring half).

1. Streaming bandwidth, medians of ``--repeats``: a copy of a large float64 array (``--mb`` MB, far above
   the L3 cache: main memory) by NumPy (``np.copyto``) and by a numba loop, counted as bytes read plus
   bytes written (the STREAM convention: 2 x the array's size, no write-allocate traffic); a numba
   read-only sum of the same array; and the same copy of an array that fits in the L3 cache (4 MB).
2. Bytes per contact of the frictionless and frictional numba kernels (jamkit/kernels/numba_fast.py,
   read, not changed), counted from their data layout, per pair-list entry p = (i, j) and per disk:

   =============  =====================================================  ============================
   kernel         streamed per pair entry (read once, in order)          gathered per pair entry (j)
   =============  =====================================================  ============================
   frictionless   pairs 2 x int64 = 16 B                                 pos 16, radii 8, force 16 r + 16 w
   frictional     pairs 16, springs 16 r, new springs 16 w = 48 B        pos 16, radii 8, dq 24, 1/r 8,
                                                                         force 24 r + 24 w
   =============  =====================================================  ============================

   and per disk, each array touched once: frictionless pos 16, radii 8, force 16 w = 40 B; frictional
   pos 16, radii 8, dq 24, 1/r 8 w + 8 r, force 24 w, wall springs 16 r + 16 w = 120 B (velocities are
   not read: FIRE's kernels are undamped). The compulsory traffic is streamed + per-disk bytes: what a
   force evaluation must move if every gathered j is a cache hit (disks in space order, neighbours
   close in memory); "touched" adds the gathers, as if none were.
3. ns per contact of both kernels at N = 2000 and 20000 (``scale.py``'s cached static start at
   rho_V = 0.85, shrunk by 0.1 %; the frictional kernel on the same positions and pair list with
   mu = 0.5, springs at zero), medians of ``--repeats`` batches (CPU time: the machine is shared), set against the time the compulsory
   and the touched bytes take at the measured main-memory and L3 copy bandwidths.

    python benchmarks/bandwidth.py
    python benchmarks/bandwidth.py --sizes 2000 --mb 64 --repeats 3     # the smoke size

Writes ``benchmarks/out/bandwidth.json`` and ``benchmarks/out/bandwidth.png``.
"""

from __future__ import annotations

import os

for _name in ("OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "OMP_NUM_THREADS"):
    os.environ[_name] = "1"  # before numpy is imported: threaded BLAS on 2 shared cores is much slower

import argparse  # noqa: E402
import json  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
import _machine  # noqa: E402
import numpy as np  # noqa: E402
import scale  # noqa: E402
from numba import njit  # noqa: E402

import jamkit  # noqa: E402
from jamkit.protocols import scale_container  # noqa: E402
from jamkit.system import System  # noqa: E402

OUT = _machine.OUT
L3_MB = 4  # a copy that stays in this machine's 32 MB L3 cache
#: Bytes per pair-list entry (streamed, gathered) and per disk, from the kernels' layout (module docstring).
LAYOUT = {
    "frictionless": dict(stream=16, gather=16 + 8 + 16 + 16, disk=16 + 8 + 16),
    "frictional": dict(stream=16 + 16 + 16, gather=16 + 8 + 24 + 8 + 24 + 24, disk=16 + 8 + 24 + 16 + 24 + 32),
}


@njit(cache=True)
def _copy_loop(dst, src):
    for k in range(src.shape[0]):
        dst[k] = src[k]


@njit(cache=True, fastmath=True)  # reassociation lets the sum vectorise: bandwidth, not add latency
def _sum_loop(src):
    acc = 0.0
    for k in range(src.shape[0]):
        acc += src[k]
    return acc


def _median_seconds(fn, repeats: int) -> float:
    """Median CPU seconds (process time: on a shared machine, time spent waiting for a core is not
    counted; time stalled on memory is) of ``repeats`` calls of ``fn``."""
    times = []
    for _ in range(repeats):
        t = time.process_time()
        fn()
        times.append(time.process_time() - t)
    return statistics.median(times)


def bandwidths(mb: int, repeats: int) -> dict:
    """GB/s (1e9 bytes per second) of each streaming measurement of the module docstring."""
    out = {}
    for label, size_mb in (("main", mb), ("l3", L3_MB)):
        n = size_mb * 2**20 // 8
        src = np.random.default_rng(0).random(n)
        dst = np.empty_like(src)
        inner = max(1, (256 // size_mb))  # enough bytes per timing that a small copy is not all overhead
        _copy_loop(dst[:8], src[:8])
        _sum_loop(src[:8])

        def np_copy():
            for _ in range(inner):
                np.copyto(dst, src)

        def nb_copy():
            for _ in range(inner):
                _copy_loop(dst, src)

        def nb_sum():
            for _ in range(inner):
                _sum_loop(src)

        nbytes = src.nbytes * inner
        out[f"{label}_numpy_copy"] = 2 * nbytes / _median_seconds(np_copy, repeats) / 1e9
        out[f"{label}_numba_copy"] = 2 * nbytes / _median_seconds(nb_copy, repeats) / 1e9
        out[f"{label}_numba_read"] = nbytes / _median_seconds(nb_sum, repeats) / 1e9
    return out


def kernel_times(n: int, repeats: int) -> list[dict]:
    begin = scale_container(scale.start_packing(n, 0.0, 0), scale.SHRINK)
    rows = []
    for kind in ("frictionless", "frictional"):
        p = begin if kind == "frictionless" else begin.replace(law=jamkit.LinearContact(mu=0.5))
        s = System(p)
        k = s.kernel
        if kind == "frictionless":
            def call():
                return k.frictionless_forces(s.pos, None, s.radii, s.masses, s.pairs, s.params, s.near_wall)
        else:
            def call():
                return k.frictional_forces(s.pos, s.vel, s.dq, s.radii, s.masses, s.pairs, s.springs,
                                           s.wall_springs, s.params, s.near_wall)
        stats = call()[-1]
        contacts = int(stats[2])
        inner = max(1, 2_000_000 // max(len(s.pairs), 1))  # ~2e6 pair entries per timing

        def batch():
            for _ in range(inner):
                call()

        batch()
        sec = _median_seconds(batch, repeats) / inner
        lay = LAYOUT[kind]
        entries = len(s.pairs)
        compulsory = (entries * lay["stream"] + n * lay["disk"]) / contacts
        touched = (entries * (lay["stream"] + lay["gather"]) + n * lay["disk"]) / contacts
        rows.append(dict(n=n, kernel=kind, pair_entries=entries, contacts=contacts,
                         ns_per_contact=sec * 1e9 / contacts, ns_per_entry=sec * 1e9 / entries,
                         compulsory_bytes_per_contact=compulsory, touched_bytes_per_contact=touched))
    return rows


def chart(rows: list[dict], bw: dict, path: Path) -> None:
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.0, 4.0))
    labels = [f"{r['kernel']}\nN = {r['n']}" for r in rows]
    x = np.arange(len(rows))
    ax.bar(x - 0.27, [r["ns_per_contact"] for r in rows], 0.27, label="measured")
    ax.bar(x, [r["compulsory_bytes_per_contact"] / bw["main_numba_copy"] for r in rows], 0.27,
           label="compulsory bytes at main-memory copy bandwidth")
    ax.bar(x + 0.27, [r["touched_bytes_per_contact"] / bw["l3_numba_copy"] for r in rows], 0.27,
           label="touched bytes at L3 copy bandwidth")
    ax.axhline(10.0, color="tab:red", ls="--", lw=0.8, label="issue 27 goal, frictional (10 ns)")
    ax.set_xticks(x, labels, fontsize=8)
    ax.set_ylabel("ns per contact (one force evaluation)")
    ax.set_title("Force kernels against this machine's bandwidth (shared 2-core machine)", fontsize=9)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[2000, 20000])
    ap.add_argument("--mb", type=int, default=256, help="MB of the main-memory arrays (each of two)")
    ap.add_argument("--repeats", type=int, default=7)
    a = ap.parse_args()
    info = _machine.print_machine()
    print(f"medians of {a.repeats}; bandwidths and times move with the machine's other load (its load average "
          f"above): compare ratios from this one run", flush=True)
    bw = bandwidths(a.mb, a.repeats)
    print()
    print(f"{'streaming (GB/s, read + write)':<34} {'numpy copy':>10} {'numba copy':>10} {'numba read':>10}")
    for label, name in (("main", f"main memory ({a.mb} MB arrays)"), ("l3", f"L3 cache ({L3_MB} MB arrays)")):
        print(f"{name:<34} {bw[label + '_numpy_copy']:>10.1f} {bw[label + '_numba_copy']:>10.1f} "
              f"{bw[label + '_numba_read']:>10.1f}")
    rows = []
    for n in a.sizes:
        rows += kernel_times(n, a.repeats)
    print()
    head = (f"{'kernel':<13} {'N':>6} {'entries/contact':>15} {'ns/contact':>10} | {'bytes/contact: compulsory':>25} "
            f"{'touched':>7} | {'ns at main BW':>13} {'(x of measured)':>15} | {'touched at L3 BW':>16} "
            f"{'(x of measured)':>15}")
    print(head)
    print("-" * len(head))
    for r in rows:
        t_main = r["compulsory_bytes_per_contact"] / bw["main_numba_copy"]
        t_l3 = r["touched_bytes_per_contact"] / bw["l3_numba_copy"]
        r.update(ns_compulsory_at_main=t_main, ns_touched_at_l3=t_l3)
        print(f"{r['kernel']:<13} {r['n']:>6} {r['pair_entries'] / r['contacts']:>15.2f} {r['ns_per_contact']:>10.2f} | "
              f"{r['compulsory_bytes_per_contact']:>25.0f} {r['touched_bytes_per_contact']:>7.0f} | "
              f"{t_main:>13.2f} {t_main / r['ns_per_contact']:>15.2f} | {t_l3:>16.2f} {t_l3 / r['ns_per_contact']:>15.2f}")
    for n in a.sizes:
        fl, fr = (next(r for r in rows if r["n"] == n and r["kernel"] == k) for k in ("frictionless", "frictional"))
        print(f"N = {n}: frictional / frictionless ns per contact {fr['ns_per_contact'] / fl['ns_per_contact']:.2f}, "
              f"compulsory bytes {fr['compulsory_bytes_per_contact'] / fl['compulsory_bytes_per_contact']:.2f}")
    OUT.mkdir(parents=True, exist_ok=True)
    (OUT / "bandwidth.json").write_text(json.dumps(dict(machine=info, bandwidth_gb_s=bw, layout=LAYOUT, rows=rows),
                                                   indent=1))
    chart(rows, bw, OUT / "bandwidth.png")
    print(f"wrote {OUT / 'bandwidth.json'} and {OUT / 'bandwidth.png'}")


if __name__ == "__main__":
    main()
