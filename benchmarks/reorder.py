"""Does numbering the disks along a space-filling curve pay for a whole FIRE relaxation? (issue 13, item 2)

Measures ``jamkit.constants.REORDER_MIN_N``: from that many disks up, ``System.for_relaxation`` sorts
the disks along a Morton (Z-order) curve (``jamkit.cells.morton_order``, cells of side 2 r_max + skin)
before a relaxation and hands them back in the packing's order after it. In a quasi-static state disks
move a fraction of a diameter, so one sort before the relaxation gives the locality a sort at every
rebuild would keep. For each N: the cached static start of ``scale.py``
(``benchmarks/out/scale_start_n{N}_mu0_seed0.npz``, rho_V 0.85, circle), shrunk by 0.1 %, relaxed by
``jamkit.relax`` for exactly ``--steps`` FIRE steps (``check_dt=False``, ``on_limit='flag'``: the
time-step check and the Newton finish are the same work in either order and would only dilute the
ratio) with the reorder off and on (``jamkit.system.REORDER_MIN_N`` set above and below N in this
process), alternating, ``--repeats`` times; CPU-time medians, FIRE steps per second. The sort, the
permutation of the packing and its way back are inside the timed call. mu = 0 (the start) and mu = 0.5
(the same start with a frictional law, springs starting at zero). The two runs' final positions are
compared: they agree to summation-order round-off (printed: the largest distance).

Then the Newton finish's linear solve on the same start's Hessian, disks in stored and in Morton order,
with SuperLU's minimum-degree ordering given the matrix as is and with the disks relabelled by
``jamkit.newton._scrambled_dofs`` (what ``newton_direction`` does since the Morton order went in: the
ordering is far slower on spatially numbered disks, for the same fill).

    python benchmarks/scale.py --sizes 20000 --big --lammps-sizes none   # builds the starts (once)
    python benchmarks/reorder.py --sizes 2000 5000 20000 100000
"""

from __future__ import annotations

import os

for _name in ("OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "OMP_NUM_THREADS"):
    os.environ[_name] = "1"  # before numpy is imported: threaded BLAS on 2 shared cores is much slower

import argparse  # noqa: E402
import dataclasses  # noqa: E402
import json  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
import _machine  # noqa: E402
import numpy as np  # noqa: E402
from scale import start_packing  # noqa: E402

import jamkit  # noqa: E402
from jamkit import newton, system  # noqa: E402
from jamkit.protocols import scale_container  # noqa: E402

OUT = _machine.OUT


def timed_relax(p, steps, reorder: bool):
    system.REORDER_MIN_N = 0 if reorder else p.n + 1
    c0 = time.process_time()
    q, rep = jamkit.relax(p, max_steps=steps, check_dt=False, on_limit="flag")
    return time.process_time() - c0, q, rep


def measure(n: int, mu: float, steps: int, repeats: int) -> dict:
    start = start_packing(n, 0.0, 0)  # scale.py's cached start (built once when missing)
    if mu > 0:
        start = start.replace(law=dataclasses.replace(start.law, mu=mu))
    p = scale_container(start, 0.999)
    timed_relax(p, 20, False)
    timed_relax(p, 20, True)  # compile and warm both
    stored, morton = [], []
    for _ in range(repeats):
        t, q_stored, rep_s = timed_relax(p, steps, False)
        stored.append(t)
        t, q_morton, rep_m = timed_relax(p, steps, True)
        morton.append(t)
    dmax = float(np.max(np.hypot(*(q_morton.positions - q_stored.positions).T)))
    row = dict(n=n, mu=mu, steps=rep_s.steps, rebuilds_stored=rep_s.n_rebuilds, rebuilds_morton=rep_m.n_rebuilds,
               stored_s=statistics.median(stored), morton_s=statistics.median(morton), max_distance=dmax)
    row["stored_steps_per_s"] = rep_s.steps / row["stored_s"]
    row["morton_steps_per_s"] = rep_m.steps / row["morton_s"]
    row["speedup"] = row["stored_s"] / row["morton_s"] * rep_m.steps / rep_s.steps
    print(f"N={n} mu={mu:g}: {rep_s.steps} steps ({rep_s.n_rebuilds} / {rep_m.n_rebuilds} rebuilds), "
          f"stored {row['stored_steps_per_s']:.0f} steps/s, Morton {row['morton_steps_per_s']:.0f} steps/s, "
          f"x{row['speedup']:.2f}; final positions apart by at most {dmax:.2e}", flush=True)
    return row


def newton_solve(n: int, repeats: int) -> dict:
    """CPU time of one Newton factorisation and solve (``jamkit.newton``) of the start's Hessian with
    the disks in stored and in Morton order, SuperLU given the matrix as is and relabelled
    (``newton._scrambled_dofs``, what ``newton_direction`` does)."""
    p = start_packing(n, 0.0, 0)
    row = dict(n=n)
    for order, reorder in (("stored", False), ("morton", True)):
        s = system.System(p, reorder=reorder)
        H = newton._hessian(s, p.law.kn, s.boundary.wall_law(p.law).kn)
        b = s.forces()[0].ravel()
        d = newton._scrambled_dofs(b.size)
        for label, A, rhs in (("as_is", H, b), ("relabelled", H[d][:, d].tocsc(), b[d])):
            times = []
            for _ in range(repeats):
                c0 = time.process_time()
                newton._symmetric_lu(A).solve(rhs)
                times.append(time.process_time() - c0)
            row[f"{order}_{label}_s"] = statistics.median(times)
    print(f"N={n} Newton factor+solve CPU s: stored order {row['stored_as_is_s']:.3f} (relabelled "
          f"{row['stored_relabelled_s']:.3f}), Morton order {row['morton_as_is_s']:.3f} (relabelled "
          f"{row['morton_relabelled_s']:.3f})", flush=True)
    return row


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[2000, 5000, 20000])
    ap.add_argument("--steps", type=int, default=300, help="FIRE steps per timed relaxation")
    ap.add_argument("--repeats", type=int, default=3)
    a = ap.parse_args()
    info = _machine.print_machine()
    rows = [measure(n, mu, a.steps, a.repeats) for n in a.sizes for mu in (0.0, 0.5)]
    solves = [newton_solve(n, a.repeats) for n in a.sizes]
    OUT.mkdir(parents=True, exist_ok=True)
    (OUT / "reorder.json").write_text(json.dumps({"machine": info, "rows": rows, "newton": solves}, indent=1))
    print(f"wrote {OUT / 'reorder.json'}")


if __name__ == "__main__":
    main()
