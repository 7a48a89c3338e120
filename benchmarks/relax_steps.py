"""Steps and time per relaxation on the standard case and near jamming (issue 8 item 1, issue 9 item 3).

* "shrink": a static packing (``scenarios.dense``, rho_V = 0.86, N = 2000, circle) whose wall radius is
  multiplied by 0.999 (positions kept), relaxed by ``jamkit.relax`` with every default (FIRE, tol 1e-6,
  numba, the default time step) -- the quasi-static step of the paper's protocol; mu = 0 and 0.5,
  seeds 0-2. The starts are written once to benchmarks/out/relax_steps_*.npz so that two versions of
  jamkit can be compared on identical starts (``PYTHONPATH=<other checkout> python ...``).
* "near jamming": frictionless periodic N = 1024 packings decompressed to P* ~ 1e-7 (secant steps on
  P*(rho_V), as tests/test_vanishing_pressure.py), then the last state's relaxation re-run with and
  without the Newton finish: reason, residual, FIRE steps, Newton iterations, non-rattler Z against
  4 - 2/N'.

    python benchmarks/relax_steps.py              # both parts
    python benchmarks/relax_steps.py --shrink     # the standard case only (works with older jamkit)
"""

from __future__ import annotations

import os

for _name in ("OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "OMP_NUM_THREADS"):
    os.environ[_name] = "1"

import argparse  # noqa: E402
import inspect  # noqa: E402
import math  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _machine import OUT, print_machine  # noqa: E402

import jamkit  # noqa: E402
from jamkit import constants as C  # noqa: E402
from jamkit import scenarios  # noqa: E402
from jamkit.io import load_packing, save_packing  # noqa: E402
from jamkit.protocols import squeeze_to  # noqa: E402


def shrink_case() -> None:
    OUT.mkdir(parents=True, exist_ok=True)
    print_machine()
    print(f"jamkit from {Path(jamkit.__file__).parent}")
    for mu in (0.0, 0.5):
        steps, times = [], []
        for seed in range(3):
            f = OUT / f"relax_steps_mu{mu}_seed{seed}.npz"
            if not f.exists():
                p = scenarios.dense(2000, 0.86, seed=seed, mu=mu)
                save_packing(p.replace(boundary=p.boundary.scaled(0.999)), f)
            start = load_packing(f)
            jamkit.relax(start, max_steps=5, on_limit="flag")  # numba compiled, caches warm
            best = math.inf
            for _ in range(3):
                t = time.perf_counter()
                _, rep = jamkit.relax(start)
                best = min(best, time.perf_counter() - t)
            steps.append(rep.steps)
            times.append(best)
            print(f"  shrink mu={mu} seed={seed}: {rep.reason}, {rep.steps} steps, {rep.n_rebuilds} rebuilds, "
                  f"{best * 1e3:.1f} ms (best of 3)", flush=True)
        print(f"shrink mu={mu}: steps/state {statistics.mean(steps):.0f}, ms/state {1e3 * statistics.mean(times):.1f}")


def near_jamming(n: int = 1024, seeds=(1, 2, 3), target: float = 1e-7) -> None:
    for seed in seeds:
        p = scenarios.dense(n, 0.86, seed=seed, boundary="periodic")
        jammed, lo, q, t0 = [(p.rho_v, jamkit.measure(p)["p_star"], p)], 0.0, None, time.perf_counter()
        for _ in range(30):
            r1, p1, q1 = jammed[-1]
            slope = (p1 - jammed[-2][1]) / (r1 - jammed[-2][0]) if len(jammed) > 1 else p1 / 0.02
            rho = r1 - (p1 - target) / slope
            if rho <= lo + 0.1 * (r1 - lo):
                rho = 0.5 * (lo + r1)
            start = squeeze_to(q1, rho)
            q, rep = jamkit.relax(start, on_limit="flag")
            if not rep.converged:
                print(f"  seed {seed}: a trial at rho_V = {rho:.9f} did not relax ({rep.reason}, residual "
                      f"{rep.residual:.2e} after {rep.steps} steps, {rep.newton_iterations} Newton iterations)")
                break
            ps = jamkit.measure(q)["p_star"]
            if ps > C.ZERO_PRESSURE:
                jammed.append((rho, ps, q))
                if abs(math.log(ps / target)) < math.log(1.5):
                    break
            else:
                lo = rho
        else:
            print(f"  seed {seed}: pressure search did not converge")
            continue
        if not rep.converged:
            continue
        print(f"near jamming N={n} seed={seed}: P* = {ps:.3g} after {time.perf_counter() - t0:.1f} s of search")
        for newton in (True, False):
            t = time.perf_counter()
            qq, rep = jamkit.relax(start, on_limit="flag", newton=newton)
            m = jamkit.measure(qq)
            n_live = n - m["n_rattlers"]
            print(f"  newton={newton!s:5}: {rep.reason:>11}, residual {rep.residual:.2e}, FIRE steps {rep.steps}, "
                  f"Newton iterations {rep.newton_iterations}, {time.perf_counter() - t:.2f} s; "
                  f"Z' = {m['z_no_rattlers']:.5f} (4 - 2/N' = {4 - 2 / n_live:.5f})", flush=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--shrink", action="store_true", help="the standard case only")
    a = ap.parse_args()
    shrink_case()
    if not a.shrink and "newton" in inspect.signature(jamkit.relax).parameters:
        near_jamming()


if __name__ == "__main__":
    main()
