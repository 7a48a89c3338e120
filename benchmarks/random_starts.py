"""Relaxation from random overlapping starts (issue 8 item 1): how many relax with the defaults.

Each start is :func:`jamkit.scenarios.overlapping` (uniformly random centres, the fixed-density quench of
the jamming literature), relaxed by ``jamkit.relax(p)`` with every default (FIRE, tol 1e-6, numba, the
time step from the network's stability bound). Seeds 0..S-1 for each (boundary, mu); seed k uses
N = (200, 500, 1000)[k % 3] and rho_V = 0.86 + 0.06 k / (S - 1). A start counts as relaxed when relax
returns converged; any exception is counted and named.

    python benchmarks/random_starts.py            # 10 seeds per (boundary, mu): 40 relaxations
    python benchmarks/random_starts.py --seeds 3  # quicker

Prints a table and a summary; writes benchmarks/out/random_starts.json.
"""

from __future__ import annotations

import os

for _name in ("OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "OMP_NUM_THREADS"):
    os.environ[_name] = "1"

import argparse  # noqa: E402
import json  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _machine import OUT, print_machine  # noqa: E402

import jamkit  # noqa: E402
from jamkit import scenarios  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=10)
    a = ap.parse_args()
    print_machine()
    rows = []
    print(f"{'boundary':>8} {'mu':>4} {'seed':>4} {'N':>5} {'rho_V':>6} {'outcome':>10} {'steps':>6} "
          f"{'rebuilds':>8} {'residual':>9} {'P*':>9} {'s':>6}")
    for boundary in ("circle", "periodic"):
        for mu in (0.0, 0.5):
            for k in range(a.seeds):
                n = (200, 500, 1000)[k % 3]
                rho = 0.86 + 0.06 * k / max(a.seeds - 1, 1)
                p = scenarios.overlapping(n, k, rho_v=rho, mu=mu, boundary=boundary)
                t = time.perf_counter()
                row = dict(boundary=boundary, mu=mu, seed=k, n=n, rho_v=rho)
                try:
                    q, rep = jamkit.relax(p)
                    row.update(outcome="relaxed" if rep.converged else rep.reason, steps=rep.steps,
                               rebuilds=rep.n_rebuilds, residual=rep.residual,
                               p_star=jamkit.measure(q)["p_star"])
                except jamkit.JamkitError as exc:
                    row.update(outcome=type(exc).__name__, error=str(exc), steps=0, rebuilds=0,
                               residual=float("nan"), p_star=float("nan"))
                row["seconds"] = time.perf_counter() - t
                rows.append(row)
                print(f"{boundary:>8} {mu:>4} {k:>4} {n:>5} {rho:>6.3f} {row['outcome']:>10} {row['steps']:>6} "
                      f"{row['rebuilds']:>8} {row['residual']:>9.3g} {row['p_star']:>9.3g} {row['seconds']:>6.2f}",
                      flush=True)
    ok = sum(r["outcome"] == "relaxed" for r in rows)
    print(f"relaxed with the defaults: {ok} of {len(rows)}")
    for boundary in ("circle", "periodic"):
        for mu in (0.0, 0.5):
            sub = [r for r in rows if r["boundary"] == boundary and r["mu"] == mu]
            print(f"  {boundary:>8} mu={mu}: {sum(r['outcome'] == 'relaxed' for r in sub)} of {len(sub)}, "
                  f"median steps {sorted(r['steps'] for r in sub)[len(sub) // 2]}")
    OUT.mkdir(parents=True, exist_ok=True)
    (OUT / "random_starts.json").write_text(json.dumps(rows, indent=1))


if __name__ == "__main__":
    main()
