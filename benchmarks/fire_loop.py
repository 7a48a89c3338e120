"""FIRE's compiled inner loop against the Python loop, on the same quasi-static states (issue 13, item 2).

A chain of ``--states`` 0.1 % radius shrinks of the cached static start of ``scale.py`` (circle, rho_V
0.85, seed 0; built by scale.py if missing), each relaxed by ``jamkit.relax`` with every default and the
numba kernels, once with ``jamkit.relax.fire.COMPILED_LOOP = False`` (the Python loop) and once with the
compiled loop (``kernels.numba_fast.fire_segment``), alternating, ``--repeats`` times. The script checks
that both end on byte-identical packings with the same step counts (what tests/test_fire_loop.py holds)
and prints the CPU-time median per state of each, and their ratio.

    python benchmarks/fire_loop.py                      # N = 2000, mu = 0 and 0.5, 4 states, 3 repeats
    python benchmarks/fire_loop.py --n 20000 --mu 0 --states 2 --repeats 1
"""

from __future__ import annotations

import os

for _name in ("OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "OMP_NUM_THREADS"):
    os.environ[_name] = "1"  # before numpy is imported: threaded BLAS on 2 shared cores is much slower

import argparse  # noqa: E402
import importlib  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _machine import print_machine  # noqa: E402
from scale import SHRINK, start_packing  # noqa: E402

import jamkit  # noqa: E402
from jamkit.protocols import scale_container  # noqa: E402

fire_module = importlib.import_module("jamkit.relax.fire")


def relax_chain(starts, compiled: bool):
    """(CPU seconds, report, packing) of each start relaxed with the chosen loop."""
    fire_module.COMPILED_LOOP = compiled
    out = []
    for b in starts:
        t = time.process_time()
        q, rep = jamkit.relax(b, kernel="numba")
        out.append((time.process_time() - t, rep, q))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=2000)
    ap.add_argument("--mu", type=float, nargs="+", default=[0.0, 0.5])
    ap.add_argument("--states", type=int, default=4)
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    print_machine()
    print(f"\n{'mu':>4} {'state':>5} {'steps':>6} {'Python loop s':>14} {'compiled s':>11} {'ratio':>6} same")
    for mu in args.mu:
        p = start_packing(args.n, mu, 0)
        starts = []
        for _ in range(args.states):  # the chain of states, relaxed once by the reference loop
            starts.append(scale_container(p, SHRINK))
            p = relax_chain(starts[-1:], compiled=False)[0][2]
        for compiled in (False, True):  # compile both paths outside the timing
            fire_module.COMPILED_LOOP = compiled
            jamkit.relax(starts[0], kernel="numba", max_steps=20, on_limit="flag")
        runs = {False: [], True: []}
        for _ in range(args.repeats):
            for compiled in (False, True):
                runs[compiled].append(relax_chain(starts, compiled))
        fire_module.COMPILED_LOOP = True
        ratios = []
        for k in range(args.states):
            a = statistics.median(r[k][0] for r in runs[False])
            b = statistics.median(r[k][0] for r in runs[True])
            ra, qa = runs[False][0][k][1:]
            rb, qb = runs[True][0][k][1:]
            same = ra.steps == rb.steps and np.array_equal(qa.positions, qb.positions)
            ratios.append(a / b)
            print(f"{mu:4g} {k + 1:5d} {ra.steps:6d} {a:14.4f} {b:11.4f} {a / b:6.2f} {'yes' if same else 'NO'}")
            if not same:
                raise SystemExit("the compiled loop left the Python loop's trajectory: see tests/test_fire_loop.py")
        print(f"{mu:4g} median ratio {statistics.median(ratios):.2f}")


if __name__ == "__main__":
    main()
