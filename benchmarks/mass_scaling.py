"""FIRE with per-disk mass scaling, and FIRE 2.0, on the same chains of 0.1 % shrinks; and whether the
scaling changes the physics of frictional jamming (issue 27, item 2).

**Chains.** From ``scale.py``'s cached static start at rho_V = 0.85 (circle, seed 0), each state is the
previous one's wall radius times 0.999 (positions kept), relaxed to tol 1e-6 by four methods from the
*same* start: ``fire`` (the default), ``fire+mass`` (``Fire(mass_scaling=True)``), ``fire2``
(``Fire(variant="fire2")``) and ``fire2+mass``; the chain goes on from the default's relaxed state. Per
method: FIRE steps per state, force evaluations (steps + FIRE 2.0's half steps back, each one force call
more), Newton iterations, and CPU seconds per state (``time.process_time``, which is what the code costs
when another process takes the core; wall-clock in the JSON): medians and means over the states, and the
ratios to ``fire`` of the per-state medians, all from this one run.

**Jamming.** For ``--jam-seeds`` seeds at each mu of ``--jam-mus``: the start of ``jamkit compress``
(a loose start squeezed affinely to ``--jam-rho-start`` and relaxed), then the jamming search it uses
(:func:`jamkit.protocols.find_jamming_point`: steps of ``--jam-d-rho``, bisection of the bracket), every
relaxation by ``Fire()`` or by ``Fire(mass_scaling=True)``. Reports rho_VC and Z_C (without rattlers) of
each: means, seed standard deviations, and the test chosen before the numbers were seen: the two agree
when the difference of their means is within 2 standard errors of that difference,
|m_a - m_b| <= 2 sqrt(s_a^2 / n + s_b^2 / n).

    python benchmarks/mass_scaling.py                 # N = 2000 chains (8 states, mu = 0 and 0.5); N = 500 jamming, 8 seeds, mu 0/0.5/10
    python benchmarks/mass_scaling.py --smoke         # N = 200, 2 states; N = 60, 2 seeds (the test's size)
    python benchmarks/mass_scaling.py --no-jamming    # the chains only

Writes ``benchmarks/out/mass_scaling.json`` and ``benchmarks/out/mass_scaling.png``.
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
import scale  # noqa: E402

import jamkit  # noqa: E402
from jamkit import scenarios  # noqa: E402
from jamkit.protocols import find_jamming_point, scale_container, squeeze_to  # noqa: E402
from jamkit.relax import Fire  # noqa: E402

OUT = _machine.OUT
_fire = importlib.import_module("jamkit.relax.fire")
METHODS = {"fire": Fire(), "fire+mass": Fire(mass_scaling=True), "fire2": Fire(variant="fire2"),
           "fire2+mass": Fire(variant="fire2", mass_scaling=True)}
TOL = 1e-6


class _Counted(_fire.FireControl):
    """FireControl that remembers the last one built: its half-step-back count after a run."""

    last = None

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        _Counted.last = self


def relax_counted(begin, method) -> dict:
    """One relaxation of ``begin`` by ``method``: steps, force evaluations, Newton iterations, CPU and wall s."""
    _fire.FireControl = _Counted
    try:
        c0, w0 = time.process_time(), time.perf_counter()
        q, rep = jamkit.relax(begin, tol=TOL, method=method, on_limit="flag")
        cpu, wall = time.process_time() - c0, time.perf_counter() - w0
    finally:
        _fire.FireControl = _Counted.__bases__[0]
    n_back = _Counted.last.n_back if _Counted.last is not None else 0
    return dict(q=q, steps=rep.steps, forces=rep.steps + n_back, newton=rep.newton_iterations, cpu=cpu, wall=wall,
                converged=bool(rep.converged), residual=float(rep.residual))


def chain(n: int, mu: float, states: int) -> list[dict]:
    """The chain of ``states`` 0.1 % shrinks, every method from the same start (see the docstring)."""
    p = scale.start_packing(n, mu, 0)
    for method in METHODS.values():  # compile and warm every path once, untimed
        jamkit.relax(scale_container(p, scale.SHRINK), tol=TOL, method=method, max_steps=50, on_limit="flag")
    rows = []
    for k in range(states):
        begin = scale_container(p, scale.SHRINK)
        row = dict(n=n, mu=mu, state=k)
        for name, method in METHODS.items():
            r = relax_counted(begin, method)
            row[name] = {key: v for key, v in r.items() if key != "q"}
            if name == "fire":
                p = r["q"]
        rows.append(row)
        print(f"  N = {n} mu = {mu:g} state {k}: " + ", ".join(
            f"{m} {row[m]['steps']} steps {row[m]['cpu']:.3f} s" for m in METHODS), flush=True)
    return rows


def chain_table(rows: list[dict]) -> list[dict]:
    head = (f"{'N':>6} {'mu':>4} {'method':>11} | {'steps med':>9} {'mean':>7} | {'forces med':>10} | "
            f"{'newton':>6} | {'CPU s med':>9} {'mean':>7} | {'steps / fire':>12} {'s / fire':>8} | conv")
    print(head)
    print("-" * len(head))
    out = []
    for n, mu in sorted({(r["n"], r["mu"]) for r in rows}):
        rs = [r for r in rows if r["n"] == n and r["mu"] == mu]
        base_steps = statistics.median(r["fire"]["steps"] for r in rs)
        base_cpu = statistics.median(r["fire"]["cpu"] for r in rs)
        for m in METHODS:
            steps = [r[m]["steps"] for r in rs]
            cpu = [r[m]["cpu"] for r in rs]
            s = dict(n=n, mu=mu, method=m, states=len(rs), steps_median=statistics.median(steps),
                     steps_mean=statistics.fmean(steps), forces_median=statistics.median(r[m]["forces"] for r in rs),
                     newton_total=sum(r[m]["newton"] for r in rs), cpu_median=statistics.median(cpu),
                     cpu_mean=statistics.fmean(cpu), wall_median=statistics.median(r[m]["wall"] for r in rs),
                     converged=sum(r[m]["converged"] for r in rs))
            s["steps_ratio"] = s["steps_median"] / base_steps
            s["cpu_ratio"] = s["cpu_median"] / base_cpu
            out.append(s)
            print(f"{n:>6} {mu:>4g} {m:>11} | {s['steps_median']:>9.0f} {s['steps_mean']:>7.0f} | "
                  f"{s['forces_median']:>10.0f} | {s['newton_total']:>6} | {s['cpu_median']:>9.4f} "
                  f"{s['cpu_mean']:>7.4f} | {s['steps_ratio']:>12.2f} {s['cpu_ratio']:>8.2f} | "
                  f"{s['converged']}/{len(rs)}")
    return out


def jamming_runs(n: int, mus: list[float], seeds: int, rho_start: float, d_rho: float) -> list[dict]:
    """rho_VC and Z_C of each (mu, seed, scaling) by the jamming search of ``jamkit compress``."""
    rows = []
    for mu in mus:
        for seed in range(seeds):
            for scaled in (False, True):
                method = Fire(mass_scaling=scaled)
                t = time.process_time()
                start, _ = jamkit.relax(squeeze_to(scenarios.loose(n, seed, mu=mu), rho_start), method=method)
                jp = find_jamming_point(start, d_rho=d_rho, method=method)
                rows.append(dict(n=n, mu=mu, seed=seed, scaled=scaled, rho_vc=jp.rho_vc, z_c=jp.z_c_no_rattlers,
                                 z_c_with_rattlers=jp.z_c, bracket=list(jp.bracket), relaxations=jp.n_relaxations,
                                 unconverged=jp.n_unconverged, cpu=time.process_time() - t))
                r = rows[-1]
                print(f"  mu = {mu:g} seed {seed} scaled {scaled!s:>5}: rho_VC {r['rho_vc']:.5f} Z_C {r['z_c']:.3f} "
                      f"({r['cpu']:.1f} s CPU)", flush=True)
    return rows


def agree(a: list[float], b: list[float]) -> tuple[float, float, bool]:
    """(difference of means, its standard error, |difference| <= 2 standard errors): the test chosen
    before the numbers were seen. With one seed each the standard error is undefined: NaN, not agreeing."""
    if len(a) < 2 or len(b) < 2:
        return statistics.fmean(a) - statistics.fmean(b), math.nan, False
    se = math.sqrt(statistics.variance(a) / len(a) + statistics.variance(b) / len(b))
    diff = statistics.fmean(a) - statistics.fmean(b)
    return diff, se, abs(diff) <= 2.0 * se


def jamming_table(rows: list[dict]) -> list[dict]:
    head = (f"{'mu':>4} {'quantity':>8} | {'plain mean':>10} {'sd':>8} | {'scaled mean':>11} {'sd':>8} | "
            f"{'diff':>9} {'2 SE':>8} agree | {'CPU s plain':>11} {'scaled':>7}")
    print(head)
    print("-" * len(head))
    out = []
    for mu in sorted({r["mu"] for r in rows}):
        plain = [r for r in rows if r["mu"] == mu and not r["scaled"]]
        scaled = [r for r in rows if r["mu"] == mu and r["scaled"]]
        for q in ("rho_vc", "z_c"):
            a, b = [r[q] for r in plain], [r[q] for r in scaled]
            diff, se, ok = agree(b, a)
            sd = [statistics.stdev(v) if len(v) > 1 else math.nan for v in (a, b)]
            cpu = [statistics.fmean(r["cpu"] for r in rs) for rs in (plain, scaled)]
            out.append(dict(mu=mu, quantity=q, seeds=len(a), plain_mean=statistics.fmean(a), plain_sd=sd[0],
                            scaled_mean=statistics.fmean(b), scaled_sd=sd[1], diff=diff, two_se=2 * se, agree=ok,
                            cpu_plain_mean=cpu[0], cpu_scaled_mean=cpu[1]))
            print(f"{mu:>4g} {q:>8} | {statistics.fmean(a):>10.5f} {sd[0]:>8.5f} | {statistics.fmean(b):>11.5f} "
                  f"{sd[1]:>8.5f} | {diff:>9.5f} {2 * se:>8.5f} {'yes' if ok else 'NO':>5} | {cpu[0]:>11.1f} "
                  f"{cpu[1]:>7.1f}")
    return out


def chart(summary: list[dict], jam: list[dict], path: Path) -> None:
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3 if jam else 2, figsize=(13.0 if jam else 9.0, 4.2))
    groups = sorted({(s["n"], s["mu"]) for s in summary})
    for ax, key, label in ((axes[0], "steps_median", "FIRE steps per state (median)"),
                           (axes[1], "cpu_median", "CPU s per state (median)")):
        for g, (n, mu) in enumerate(groups):
            for k, m in enumerate(METHODS):
                s = next(x for x in summary if x["n"] == n and x["mu"] == mu and x["method"] == m)
                ax.bar(g * (len(METHODS) + 1) + k, s[key], color=f"C{k}", label=m if g == 0 else None)
        ax.set_xticks([g * (len(METHODS) + 1) + 1.5 for g in range(len(groups))],
                      [f"N = {n}, mu = {mu:g}" for n, mu in groups])
        ax.set_ylabel(label)
    axes[0].legend(fontsize=8)
    if jam:
        ax = axes[2]
        for k, scaled in enumerate((False, True)):
            rs = [r for r in jam if r["scaled"] == scaled]
            ax.plot([r["mu"] + (0.03 if scaled else -0.03) for r in rs], [r["rho_vc"] for r in rs], "o",
                    color=f"C{k}", alpha=0.6, label="mass scaling" if scaled else "plain FIRE")
        ax.set_xlabel("mu")
        ax.set_ylabel("rho_VC (each seed)")
        ax.legend(fontsize=8)
    fig.suptitle("FIRE, mass scaling and FIRE 2.0 on the same 0.1 % shrinks; rho_VC with and without scaling")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=2000, help="disks of the chains")
    ap.add_argument("--states", type=int, default=8, help="0.1 %% shrinks per chain")
    ap.add_argument("--mus", type=float, nargs="+", default=[0.0, 0.5], help="friction of the chains")
    ap.add_argument("--no-jamming", action="store_true", help="skip the jamming comparison")
    ap.add_argument("--jam-n", type=int, default=500)
    ap.add_argument("--jam-seeds", type=int, default=8)
    ap.add_argument("--jam-mus", type=float, nargs="+", default=[0.0, 0.5, 10.0])
    ap.add_argument("--jam-rho-start", type=float, default=0.70, help="below jamming at every mu")
    ap.add_argument("--jam-d-rho", type=float, default=0.005)
    ap.add_argument("--smoke", action="store_true", help="N = 200, 2 states; jamming N = 60, 2 seeds")
    a = ap.parse_args()
    if a.smoke:
        a.n, a.states, a.jam_n, a.jam_seeds, a.jam_d_rho, a.jam_rho_start = 200, 2, 60, 2, 0.02, 0.55
    info = _machine.print_machine()
    print("the machine is shared with 3 other engineers' jobs: CPU time is quoted, ratios are from this run")
    rows = [r for mu in a.mus for r in chain(a.n, mu, a.states)]
    summary = chain_table(rows)
    jam = [] if a.no_jamming else jamming_runs(a.jam_n, a.jam_mus, a.jam_seeds, a.jam_rho_start, a.jam_d_rho)
    jam_summary = jamming_table(jam) if jam else []
    OUT.mkdir(parents=True, exist_ok=True)
    (OUT / "mass_scaling.json").write_text(json.dumps(dict(
        machine=info, end_load=_machine.machine_info()["load_average"], args=vars(a), chains=rows,
        chain_summary=summary, jamming=jam, jamming_summary=jam_summary), indent=1))
    chart(summary, jam, OUT / "mass_scaling.png")
    print(f"wrote {OUT / 'mass_scaling.json'} and {OUT / 'mass_scaling.png'}")


if __name__ == "__main__":
    main()
