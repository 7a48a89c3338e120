"""The Newton finish's factorisation: CHOLMOD against SuperLU, against N (issue 27, item 3, first bullet).

For each N and state of a chain of 0.1 % shrinks from ``scale.py``'s cached static start at
rho_V = 0.85 (built once at a new N; each link relaxed by the default FIRE), the shrunk state relaxed by
FIRE alone (no Newton) to max |F| / fbar <= 1e-4, where the issue measured Newton to
finish in 1-2 iterations (``--start-tol`` sets it). At that state, for CHOLMOD's step
(jamkit.newton's, NEWTON_FACTOR = 'cholmod', via ``benchmarks/_cholmod.py``) and jamkit's SuperLU step
(:func:`jamkit.newton.newton_direction`):

- factorisation: CHOLMOD's analyse + factor of H + sigma I (scikit-sparse, the extra ``jamkit[cholmod]``),
  SuperLU's symmetric-mode factorisation of the relabelled Hessian
  (the relabelling included), medians of ``--repeats`` (CPU seconds: the machine is shared); and
  whether CHOLMOD's refined step passes its residual check (else the step is SuperLU's, after CHOLMOD's
  cost);
- one Newton step: Hessian assembly excluded, factor + solve (+ refinement) + the residual check (CHOLMOD
  falling back to SuperLU, SuperLU to the general solver, where a check fails);
- the whole finish: :func:`jamkit.newton.newton_finish` from that state to the stopping rule 1e-6
  (Hessian assembly, factorisations, the line search's force evaluations), once per solver, with the
  iterations it took and the ratio it reached.

    pip install -e ".[cholmod]"                               # CHOLMOD (the script says so without it)
    python benchmarks/newton_factor.py                        # N = 2000, 18000, 3 states each
    python benchmarks/newton_factor.py --big                  # and one state at N = 98000 (minutes)
    python benchmarks/newton_factor.py --sizes 300 --states 1 --repeats 1     # the smoke size

Writes ``benchmarks/out/newton_factor.json`` and ``benchmarks/out/newton_factor.png``.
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
import _cholmod  # noqa: E402
import _machine  # noqa: E402
import numpy as np  # noqa: E402
import scale  # noqa: E402

import jamkit  # noqa: E402
from jamkit import newton  # noqa: E402
from jamkit.protocols import scale_container  # noqa: E402
from jamkit.relax.criterion import force_floor, residual, stop_reason  # noqa: E402
from jamkit.system import System  # noqa: E402

OUT = _machine.OUT
START_TOL = 1e-4  # FIRE alone to here, then Newton
TOL = 1e-6  # the default stopping rule


def _median_time(fn, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t = time.process_time()
        fn()
        times.append(time.process_time() - t)
    return statistics.median(times)


def _superlu_factor(H):
    d = newton._scrambled_dofs(H.shape[0])
    return newton._symmetric_lu(H[d][:, d].tocsc())


def measure(n: int, state: int, begin, repeats: int, start_tol: float) -> dict:
    t = time.process_time()
    q, rep = jamkit.relax(begin, tol=start_tol, newton=False)
    fire_s = time.process_time() - t
    s = System(q)
    force, _ = s.forces()
    H = newton._hessian(s, q.law.kn, s.boundary.wall_law(q.law).kn)
    b = force.ravel()
    row = dict(n=n, state=state, fire_steps_to_start=rep.steps, fire_s=fire_s, nnz=int(H.nnz))
    try:
        row["factor_cholmod_s"] = _median_time(lambda: _cholmod.factor(H), repeats)
    except _cholmod.refused():  # not positive definite even with the shift
        row["factor_cholmod_s"] = float("nan")
    row["factor_superlu_s"] = _median_time(lambda: _superlu_factor(H), repeats)
    cholmod_ok = _cholmod.step(H, b) is not None  # its own check, off the soft modes
    row["cholmod_step_taken"] = cholmod_ok
    steps = {}
    for solver in ("cholmod", "superlu"):
        with _cholmod.only(solver):
            row[f"step_{solver}_s"] = _median_time(lambda: newton.newton_direction(H, force), repeats)
            steps[solver] = newton.newton_direction(H, force)
            s2 = System(q)
            floor = force_floor(q)
            t = time.process_time()
            out = newton.newton_finish(s2, lambda m, st: stop_reason(residual(m, st), TOL, floor))
            row[f"finish_{solver}_s"] = time.process_time() - t
            row[f"finish_{solver}_iterations"] = out.iterations
            row[f"finish_{solver}_reason"] = out.reason
            row[f"finish_{solver}_ratio"] = residual(float(np.max(np.sum(out.force**2, axis=1))), out.stats).ratio
    row["step_difference"] = float(np.max(np.abs(steps["cholmod"] - steps["superlu"])) /
                                   np.max(np.abs(steps["superlu"])))
    row["residual_cholmod"] = float(np.linalg.norm(H @ steps["cholmod"].ravel() - b) / np.linalg.norm(b))
    print(f"  N={n} state {state}: FIRE to {start_tol:g} in {rep.steps} steps ({fire_s:.1f} s); H nnz {H.nnz}; factor CHOLMOD "
          f"{row['factor_cholmod_s'] * 1e3:.1f} ms (its step {'taken' if cholmod_ok else 'refused'}), "
          f"SuperLU {row['factor_superlu_s'] * 1e3:.1f} ms; finish CHOLMOD {row['finish_cholmod_s']:.2f} s "
          f"({row['finish_cholmod_iterations']} it, {row['finish_cholmod_reason']}), SuperLU "
          f"{row['finish_superlu_s']:.2f} s ({row['finish_superlu_iterations']} it, {row['finish_superlu_reason']}); "
          f"steps differ by {row['step_difference']:.1e}", flush=True)
    return row


def chart(rows: list[dict], start_tol: float, path: Path) -> None:
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(5.2, 4.0))
    ns = sorted({r["n"] for r in rows})
    for key, label, style in (("factor_cholmod_s", "factorise, CHOLMOD", "o-"),
                              ("factor_superlu_s", "factorise, SuperLU", "s-"),
                              ("finish_cholmod_s", "whole finish, CHOLMOD", "o--"),
                              ("finish_superlu_s", "whole finish, SuperLU", "s--")):
        ax.loglog(ns, [statistics.median(r[key] for r in rows if r["n"] == n) for n in ns], style, label=label)
    ax.set_xlabel("N (disks)")
    ax.set_ylabel("seconds (medians; shared 2-core machine)")
    ax.set_title(f"Newton finish from max |F| / fbar = {start_tol:g} to {TOL:g}", fontsize=9)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[2000, 18000])
    ap.add_argument("--big", action="store_true", help="add N = 98000 (builds its start once: minutes)")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--start-tol", type=float, default=START_TOL, help="FIRE alone to this max |F| / fbar first")
    ap.add_argument("--states", type=int, default=3, help="successive 0.1 % shrinks per N (one at N = 98000)")
    a = ap.parse_args()
    sizes = a.sizes + ([98000] if a.big else [])
    info = _machine.print_machine()
    if not _cholmod.AVAILABLE:
        print("scikit-sparse is not installed (pip install -e '.[cholmod]'): no CHOLMOD to compare with SuperLU")
        return
    print(f"0.1 % shrink from rho_V {scale.RHO_V}, mu = 0, FIRE alone to {a.start_tol:g}, then Newton to {TOL:g}; "
          f"medians of {a.repeats}; the machine is shared with 3 other engineers this session: compare the "
          f"ratios (one run), not the seconds", flush=True)
    rows = []
    for n in sizes:
        p = scale.start_packing(n, 0.0, 0)
        for k in range(a.states if n < 50000 else 1):
            begin = scale_container(p, scale.SHRINK)
            rows.append(measure(n, k + 1, begin, a.repeats, a.start_tol))
            p, _ = jamkit.relax(begin)  # the chain's next state, as scale.py and step_split.py walk it
    print()
    head = (f"{'N':>6} {'state':>5} {'nnz(H)':>9} | {'factor CHOLMOD':>14} {'SuperLU':>9} {'ratio':>6} | {'step CHOLMOD':>12} "
            f"{'SuperLU':>9} {'ratio':>6} | {'finish CHOLMOD':>14} {'SuperLU':>9} {'ratio':>6} | {'iterations':>10} "
            f"{'step diff':>9} {'CHOLMOD step taken':>18}")
    print(head)
    print("-" * len(head))
    for r in rows:
        print(f"{r['n']:>6} {r['state']:>5} {r['nnz']:>9} | {r['factor_cholmod_s'] * 1e3:>11.1f} ms {r['factor_superlu_s'] * 1e3:>6.1f} ms "
              f"{r['factor_superlu_s'] / r['factor_cholmod_s']:>6.2f} | {r['step_cholmod_s'] * 1e3:>9.1f} ms "
              f"{r['step_superlu_s'] * 1e3:>6.1f} ms {r['step_superlu_s'] / r['step_cholmod_s']:>6.2f} | "
              f"{r['finish_cholmod_s']:>12.2f} s {r['finish_superlu_s']:>7.2f} s "
              f"{r['finish_superlu_s'] / r['finish_cholmod_s']:>6.2f} | "
              f"{r['finish_cholmod_iterations']:>4} / {r['finish_superlu_iterations']:<4} {r['step_difference']:>9.1e} "
              f"{'yes' if r['cholmod_step_taken'] else 'no':>18}")
    ns = sorted({r["n"] for r in rows})
    for n in ns:
        rs = [r for r in rows if r["n"] == n]
        print(f"N = {n}: medians over {len(rs)} states: factorisation SuperLU / CHOLMOD "
              f"{statistics.median(r['factor_superlu_s'] / r['factor_cholmod_s'] for r in rs):.2f}, whole finish "
              f"SuperLU / CHOLMOD {statistics.median(r['finish_superlu_s'] / r['finish_cholmod_s'] for r in rs):.2f}; "
              f"CHOLMOD's step taken in {sum(r['cholmod_step_taken'] for r in rs)} of {len(rs)}; finish converged "
              f"in {sum(r['finish_cholmod_reason'] is not None for r in rs)} (CHOLMOD) / "
              f"{sum(r['finish_superlu_reason'] is not None for r in rs)} (SuperLU) of {len(rs)}")
    if len(ns) >= 2:
        ln = np.log(ns)
        for key in ("factor_cholmod_s", "factor_superlu_s"):
            med = [statistics.median(r[key] for r in rows if r["n"] == n) for n in ns]
            print(f"growth of the median {key} with N: N^{np.polyfit(ln, np.log(med), 1)[0]:.2f}")
    OUT.mkdir(parents=True, exist_ok=True)
    (OUT / "newton_factor.json").write_text(json.dumps(dict(machine=info, start_tol=a.start_tol, rows=rows), indent=1))
    chart(rows, a.start_tol, OUT / "newton_factor.png")
    print(f"wrote {OUT / 'newton_factor.json'} and {OUT / 'newton_factor.png'}")


if __name__ == "__main__":
    main()
