"""When to start the Newton finish: the fixed schedule against a settled contact set (issue 27, item 3).

Chains of 0.1 % wall-radius shrinks (positions kept, mu = 0, circle container: the paper's protocol) from
``scale.py``'s cached static start at rho_V = 0.85 (seed 0), each state relaxed to tol 1e-6 three ways
from the same begin state:

(a) ``Fire(newton=False)``: FIRE alone (its result is the next state's begin, so all three see the
    same chain);
(b) ``Fire()``: the default, Newton tried every ``newton_spacing(N)`` FIRE steps below NEWTON_SWITCH;
(c) ``Fire(newton_trigger="settled")``: Newton tried once the contact count has not changed for
    NEWTON_SETTLED_STEPS kicks and max |F| / fbar <= NEWTON_SETTLED_SWITCH (K doubles after a failure).

Per state: FIRE steps, Newton attempts / successes / iterations, CPU seconds (``time.process_time``:
waiting for a core on the shared machine is not counted). Each Newton attempt is logged (the step, the
ratio it started from, its iterations, success) by wrapping ``jamkit.relax.fire.newton_finish``.

``--sweep`` measures the trigger's two numbers instead: for every (K, switch) in ``--ks`` x
``--switches`` the settled trigger on the same states, with every attempt's starting ratio and
iterations; the threshold is the largest switch at which the attempts that start below it succeed in 1-3
iterations (benchmarks/README.md).

    python benchmarks/newton_trigger.py                        # N = 2000 (6 states), 5000 (4), 20000 (2)
    python benchmarks/newton_trigger.py --sweep --sizes 2000 5000
    python benchmarks/newton_trigger.py --smoke                # N = 300, 2 states (the test's size)

Writes ``benchmarks/out/newton_trigger.json`` and ``benchmarks/out/newton_trigger.png`` (the sweep:
``newton_trigger_sweep.json``).
"""

from __future__ import annotations

import os

for _name in ("OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "OMP_NUM_THREADS"):
    os.environ[_name] = "1"  # before numpy is imported: threaded BLAS on 2 shared cores is much slower

import argparse  # noqa: E402
import importlib  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
import _machine  # noqa: E402
import numpy as np  # noqa: E402
import scale  # noqa: E402

import jamkit  # noqa: E402
from jamkit import constants as C  # noqa: E402
from jamkit.protocols import scale_container  # noqa: E402
from jamkit.relax import Fire  # noqa: E402
from jamkit.relax.criterion import residual  # noqa: E402

fire_module = importlib.import_module("jamkit.relax.fire")
OUT = _machine.OUT
STATES = {2000: 6, 5000: 4, 20000: 2}
VARIANTS = {"fire": Fire(newton=False), "schedule": Fire(), "settled": Fire(newton_trigger="settled")}


class AttemptLog:
    """Wraps ``jamkit.relax.fire.newton_finish`` while in use: each attempt's step, starting ratio
    max |F| / fbar, iterations and success."""

    def __init__(self):
        self.attempts: list[dict] = []

    def __enter__(self):
        self._real = real = fire_module.newton_finish

        def logged(s, criterion, *args, **kwargs):
            force, stats = s.forces()
            ratio = residual(float(np.max(np.sum(force**2, axis=1))), stats).ratio
            out = real(s, criterion, *args, **kwargs)
            self.attempts.append(dict(ratio=ratio, iterations=out.iterations, success=out.reason is not None))
            return out

        fire_module.newton_finish = logged
        return self

    def __exit__(self, *exc):
        fire_module.newton_finish = self._real
        return False


def relax_logged(begin, method) -> tuple:
    """(packing, report, attempts, CPU seconds) of relaxing ``begin`` with ``method`` to tol 1e-6."""
    with AttemptLog() as log:
        t = time.process_time()
        q, rep = jamkit.relax(begin, method)
        cpu = time.process_time() - t
    if not rep.converged:
        raise RuntimeError(f"a relaxation did not converge: {rep.reason}")
    return q, rep, log.attempts, cpu


def chain(n: int, states: int, variants: dict) -> list[dict]:
    """One row per (state, variant) along the chain of FIRE alone's states."""
    p = scale.start_packing(n, 0.0, 0)
    rows = []
    for k in range(states):
        begin = scale_container(p, scale.SHRINK)
        ref = None
        for name, method in variants.items():
            q, rep, attempts, cpu = relax_logged(begin, method)
            if ref is None:
                ref = q
            row = dict(n=n, state=k + 1, variant=name, steps=rep.steps, newton_iterations=rep.newton_iterations,
                       attempts=attempts, cpu_s=cpu, residual=rep.residual,
                       max_dx=float(np.max(np.abs(q.positions - ref.positions))))
            rows.append(row)
            starts = ", ".join(f"{a['ratio']:.0e}" for a in attempts) or "-"
            print(f"  N={n} state {k + 1} {name:>9}: {rep.steps:>6} FIRE steps, {len(attempts)} attempts "
                  f"({sum(a['success'] for a in attempts)} ok, {rep.newton_iterations} iterations; starting "
                  f"ratios {starts}), {cpu:.3f} s CPU, "
                  f"residual {rep.residual:.1e}, max |dx| vs FIRE {row['max_dx']:.1e}", flush=True)
        p = ref
    return rows


def _med(vals) -> float:
    vals = list(vals)
    return statistics.median(vals) if vals else math.nan


def table(rows: list[dict], sizes: list[int]) -> list[dict]:
    """Print the per-N medians and the saving of each variant against FIRE alone; return them."""
    head = (f"{'N':>6} {'states':>6} {'variant':>9} | {'FIRE steps med':>14} {'mean':>7} | {'attempts':>8} "
            f"{'ok':>3} {'Newton it':>9} | {'CPU s/state med':>15} {'mean':>7} | {'FIRE / this (mean s)':>20}")
    print(head)
    print("-" * len(head))
    summary = []
    for n in sizes:
        base = [r["cpu_s"] for r in rows if r["n"] == n and r["variant"] == "fire"]
        for v in VARIANTS:
            rs = [r for r in rows if r["n"] == n and r["variant"] == v]
            if not rs:
                continue
            att = [a for r in rs for a in r["attempts"]]
            s = dict(n=n, variant=v, states=len(rs), steps_median=_med(r["steps"] for r in rs),
                     steps_mean=statistics.fmean(r["steps"] for r in rs), attempts=len(att),
                     successes=sum(a["success"] for a in att),
                     newton_iterations=sum(r["newton_iterations"] for r in rs),
                     cpu_median=_med(r["cpu_s"] for r in rs), cpu_mean=statistics.fmean(r["cpu_s"] for r in rs))
            s["saving"] = statistics.fmean(base) / s["cpu_mean"] if base else math.nan
            summary.append(s)
            print(f"{n:>6} {len(rs):>6} {v:>9} | {s['steps_median']:>14.0f} {s['steps_mean']:>7.0f} | "
                  f"{s['attempts']:>8} {s['successes']:>3} {s['newton_iterations']:>9} | {s['cpu_median']:>15.3f} "
                  f"{s['cpu_mean']:>7.3f} | {s['saving']:>20.2f}")
    return summary


def sweep(sizes: list[int], states: int | None, ks: list[int], switches: list[float]) -> list[dict]:
    """The settled trigger for every (K, switch): one row per attempt (and per state for the cost)."""
    rows = []
    for n in sizes:
        for k in ks:
            for sw in switches:
                C.NEWTON_SETTLED_STEPS, C.NEWTON_SETTLED_SWITCH = k, sw
                for r in chain(n, states or STATES.get(n, 2), {"settled": VARIANTS["settled"]}):
                    rows.append(dict(r, k=k, switch=sw))
    return rows


def sweep_table(rows: list[dict]) -> None:
    head = (f"{'N':>6} {'K':>5} {'switch':>7} | {'attempts':>8} {'ok':>3} {'it. of ok (median, max)':>24} "
            f"{'start ratio of ok (max)':>23} | {'FIRE steps mean':>15} {'CPU s mean':>10}")
    print(head)
    print("-" * len(head))
    for key in sorted({(r["n"], r["k"], r["switch"]) for r in rows}):
        rs = [r for r in rows if (r["n"], r["k"], r["switch"]) == key]
        att = [a for r in rs for a in r["attempts"]]
        ok = [a for a in att if a["success"]]
        its = f"{_med(a['iterations'] for a in ok):.0f}, {max((a['iterations'] for a in ok), default=0)}"
        print(f"{key[0]:>6} {key[1]:>5} {key[2]:>7.0e} | {len(att):>8} {len(ok):>3} {its:>24} "
              f"{max((a['ratio'] for a in ok), default=math.nan):>23.1e} | "
              f"{statistics.fmean(r['steps'] for r in rs):>15.0f} {statistics.fmean(r['cpu_s'] for r in rs):>10.3f}")


def chart(summary: list[dict], sizes: list[int], path: Path) -> None:
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    for v, mark in zip(VARIANTS, "osd"):
        ss = [s for s in summary if s["variant"] == v]
        ax.plot([s["n"] for s in ss], [s["cpu_mean"] for s in ss], marker=mark, label=v)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xticks(sizes, [str(n) for n in sizes])
    ax.set_xlabel("N")
    ax.set_ylabel("CPU s per 0.1 % shrink (mean over states)")
    ax.set_title("Newton finish: off, on schedule, on a settled contact set (mu = 0, tol 1e-6)", fontsize=9)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=sorted(STATES))
    ap.add_argument("--states", type=int, default=None, help="states per N (default: 6, 4, 2 at 2000, 5000, 20000)")
    ap.add_argument("--smoke", action="store_true", help="N = 300, 2 states (seconds)")
    ap.add_argument("--sweep", action="store_true", help="measure K and the switch instead (settled trigger only)")
    ap.add_argument("--ks", type=int, nargs="+", default=[25, 100, 400])
    ap.add_argument("--switches", type=float, nargs="+", default=[1e-2, 1e-3, 1e-4, 1e-5])
    a = ap.parse_args()
    if a.smoke:
        a.sizes, a.states = [300], 2
        if a.sweep:
            a.ks, a.switches = [25], [1e-3]
    info = _machine.print_machine()
    print(f"0.1 % shrinks from rho_V {scale.RHO_V}, mu = 0, circle, tol 1e-6; K = {C.NEWTON_SETTLED_STEPS}, "
          f"switch = {C.NEWTON_SETTLED_SWITCH:g}; the machine is shared with 3 other engineers, so CPU times "
          f"are indicative, step counts exact", flush=True)
    jamkit.relax(scale_container(scale.start_packing(a.sizes[0], 0.0, 0), scale.SHRINK), max_steps=20,
                 on_limit="flag")  # load the compiled kernels first
    OUT.mkdir(parents=True, exist_ok=True)
    if a.sweep:
        rows = sweep(a.sizes, a.states, a.ks, a.switches)
        print()
        sweep_table(rows)
        (OUT / "newton_trigger_sweep.json").write_text(json.dumps(dict(machine=info, rows=rows), indent=1))
        print(f"wrote {OUT / 'newton_trigger_sweep.json'}")
        return
    rows = []
    for n in a.sizes:
        rows += chain(n, a.states or STATES.get(n, 2), VARIANTS)
    print()
    summary = table(rows, a.sizes)
    (OUT / "newton_trigger.json").write_text(json.dumps(dict(machine=info, rows=rows, summary=summary), indent=1))
    chart(summary, a.sizes, OUT / "newton_trigger.png")
    print(f"wrote {OUT / 'newton_trigger.json'} and {OUT / 'newton_trigger.png'}")


if __name__ == "__main__":
    main()
