"""Kernel benchmark (issue 2): force-kernel cost per contact, FIRE step cost, and the relaxation of a
0.1 % radius shrink, for N = 2000 and 5000 at rho_V = 0.86 (built with ``jamkit.scenarios.dense``),
numba and NumPy kernels, frictionless and frictional (mu = 0.5).

Targets on this machine (issue 2):

* numba force kernel <= 8 ns per contact (frictionless) at N = 2000;
* numba frictionless FIRE step <= 60 us at N = 2000;
* NumPy frictionless FIRE step <= 0.5 ms at N = 2000;
* relaxation after a 0.1 % radius shrink at N = 2000 in <= 1000 FIRE steps to tol = 1e-6.

How it measures (the machine has 2 shared, noisy cores):

* every time is a median over repeats; each repeat times a batch of calls. Both wall-clock
  (``perf_counter``) and CPU time of this process (``process_time``) are recorded; the table quotes the
  wall-clock median and, in brackets, the CPU-time median, which is what the code costs when another
  process steals the core. Targets are judged on the CPU-time median (wall-clock is printed beside it);
* "per contact" divides a kernel call by the number of force-bearing contacts (disk-disk + disk-wall);
  the Verlet list is about 8 % longer;
* a FIRE step is timed as (T(S) - T(1)) / (S - 1) of ``jamkit.relax`` runs from the 0.1 %-shrunk packing,
  S being the steps that relaxation needs to reach tol (capped; runs are deterministic, so the two share
  their first step): set-up, the time-step check and the first force call cancel; the pair-list rebuilds
  at the rate a real relaxation has them, the stopping rule and the blow-up guard are included;
* the step breakdown times ``System.forces``, ``kick`` and ``mix_drift`` alone on the same arrays; the
  rest of a step is the Python loop of ``jamkit.relax.fire`` (criterion, FIRE bookkeeping, guard, rebuild test);
* "relax after 0.1 % shrink": a static packing's wall radius is multiplied by 0.999 (positions kept) and
  FIRE relaxes it to tol = 1e-6 (default settings, time-step check included); this is repeated on a chain
  of successive shrinks for several seeds, the quasi-static step of the paper's protocol.

    python benchmarks/kernels.py            # N = 2000 and 5000, all repeats (a few minutes)
    python benchmarks/kernels.py --quick    # N = 2000 only, fewer repeats (about a minute)

Writes ``benchmarks/out/kernels.json`` and ``benchmarks/out/kernels.png`` (benchmarks/out is gitignored).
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

import jamkit  # noqa: E402
from jamkit import scenarios  # noqa: E402
from jamkit.kernels import KernelStats  # noqa: E402
from jamkit.system import System  # noqa: E402

OUT = _machine.OUT
RHO_V = 0.86
MU = 0.5
TOL = 1e-6
TARGETS = {
    "numba_force_ns_per_contact": 8.0,
    "numba_fire_step_us": 60.0,
    "numpy_fire_step_us": 500.0,
    "relax_steps": 1000,
}


def _timed(fn, batch: int, repeats: int) -> dict:
    """Per-call wall and CPU times (seconds) of ``fn``: medians (and minima) over ``repeats`` batches."""
    wall, cpu = [], []
    for _ in range(repeats):
        t0, c0 = time.perf_counter(), time.process_time()
        for _ in range(batch):
            fn()
        wall.append((time.perf_counter() - t0) / batch)
        cpu.append((time.process_time() - c0) / batch)
    return {"wall": statistics.median(wall), "cpu": statistics.median(cpu), "wall_min": min(wall),
            "cpu_min": min(cpu), "repeats": repeats, "batch": batch}


def _frictional_scene(p):
    """The same packing with Coulomb friction mu = 0.5 (springs start at zero; ``bench_forces`` loads
    them with small random values so that the kernel exercises the spring rotation)."""
    return p.replace(law=jamkit.LinearContact(mu=MU))


# --- 1. force kernels ---------------------------------------------------------------------------

def bench_forces(p, repeats: int) -> list[dict]:
    rows = []
    g = np.random.default_rng(0)
    for frictional in (False, True):
        q = _frictional_scene(p) if frictional else p
        for kernel in ("numba", "numpy"):
            s = System(q, kernel)
            k = s.kernel
            if frictional:
                springs = g.normal(0.0, 1e-3, s.springs.shape)
                walls = g.normal(0.0, 1e-3, s.wall_springs.shape)
                dq = g.normal(0.0, 1e-5, s.dq.shape)
                args = (s.pos, s.vel, dq, s.radii, s.masses, s.pairs, springs, walls, s.params, s.near_wall)
                call = lambda: k.frictional_forces(*args)  # noqa: E731
                stats = call()[3]
            else:
                args = (s.pos, None, s.radii, s.masses, s.pairs, s.params, s.near_wall)
                call = lambda: k.frictionless_forces(*args)  # noqa: E731
                stats = call()[1]
            call()  # warm (numba compiles or loads its cache on the first call)
            per_call = _timed(call, batch=200 if kernel == "numba" else 20, repeats=repeats)
            contacts = int(KernelStats._make(stats).n_contacts)
            rows.append(dict(kernel=kernel, law="frictional" if frictional else "frictionless",
                             contacts=contacts, pairs=int(s.pairs.shape[0]),
                             call_us=per_call["cpu"] * 1e6, call_us_wall=per_call["wall"] * 1e6,
                             ns_per_contact=per_call["cpu"] / contacts * 1e9,
                             ns_per_contact_wall=per_call["wall"] / contacts * 1e9, raw=per_call))
    return rows


# --- 2. FIRE steps ------------------------------------------------------------------------------

def _relax_time(start, kernel, steps):
    t0, c0 = time.perf_counter(), time.process_time()
    _, rep = jamkit.relax(start, tol=1e-14, kernel=kernel, max_steps=steps, on_limit="flag", check_dt=False)
    assert rep.steps == steps, "the relaxation converged before the timed steps were done"
    return time.perf_counter() - t0, time.process_time() - c0, rep.n_rebuilds


def bench_fire_steps(p, repeats: int, max_steps: int) -> list[dict]:
    """Average cost of a FIRE step over a real relaxation: the 0.1 %-shrunk packing relaxed to tol, its
    step count S found first; then (T(S) - T(1)) / (S - 1), so set-up and the first force call cancel and
    the relaxation's own pair-list rebuilds are included at the rate they occur."""
    rows = []
    for frictional in (False, True):
        q = _frictional_scene(p) if frictional else p
        start = q.replace(boundary=q.boundary.scaled(0.999))
        _, rep = jamkit.relax(start, tol=TOL, check_dt=False, max_steps=max_steps, on_limit="flag")
        s2 = max(rep.steps, 50)
        for kernel in ("numba", "numpy"):
            reps = repeats if kernel == "numba" else max(2, repeats // 5)
            wall, cpu, rebuilds = [], [], 0
            _relax_time(start, kernel, 1)  # warm
            for _ in range(reps):
                w1, c1, _ = _relax_time(start, kernel, 1)
                w2, c2, rebuilds = _relax_time(start, kernel, s2)
                wall.append((w2 - w1) / (s2 - 1))
                cpu.append((c2 - c1) / (s2 - 1))
            rows.append(dict(kernel=kernel, law="frictional" if frictional else "frictionless",
                             step_us=statistics.median(cpu) * 1e6, step_us_wall=statistics.median(wall) * 1e6,
                             step_us_min=min(cpu) * 1e6, steps=s2, rebuilds=rebuilds, repeats=reps))
    return rows


def bench_step_breakdown(p, repeats: int) -> list[dict]:
    """Time the pieces of one FIRE step in isolation (CPU medians, us)."""
    rows = []
    for frictional in (False, True):
        q = _frictional_scene(p) if frictional else p
        for kernel in ("numba", "numpy"):
            s = System(q, kernel)
            k = s.kernel
            force, _ = s.forces()
            batch = 200 if kernel == "numba" else 20
            parts = {
                "System.forces": _timed(s.forces, batch, repeats)["cpu"],
                "kick": _timed(lambda: k.kick(s.vel, force, s.inv_mass, 0.0), batch, repeats)["cpu"],
                "mix_drift": _timed(lambda: k.mix_drift(s.pos, s.vel, force, 1.0, 0.0, 0.0, s.dq, s.disp),
                                    batch, repeats)["cpu"],
            }
            rows.append(dict(kernel=kernel, law="frictional" if frictional else "frictionless",
                             **{name: t * 1e6 for name, t in parts.items()}))
    return rows


# --- 3. relaxation after a 0.1 % shrink ---------------------------------------------------------

#: A shrink "rearranges" the packing when more than this fraction of the disk-disk contacts opens or
#: closes. Measured at N = 2000: a calm 0.1 % step changes about 1 % (contacts near u = 0 open or close,
#: median displacement ~0.02 d_S); the plastic events change 7-8 % (median displacement 0.03-0.05 d_S,
#: tens of pair-list rebuilds).
REARRANGED = 0.03


def _network_change(a, b) -> float:
    """Fraction of disk-disk contacts that differ between packings ``a`` and ``b`` (lost + gained)."""
    ca = set(map(tuple, jamkit.contacts(a).pairs.tolist()))
    cb = set(map(tuple, jamkit.contacts(b).pairs.tolist()))
    return len(ca ^ cb) / max(len(ca), 1)


def bench_shrinks(n: int, seeds, chain: int, mu: float = 0.0, numpy_too: bool = False) -> dict:
    runs = []
    for seed in seeds:
        t0 = time.perf_counter()
        q = scenarios.dense(n, rho_v=RHO_V, seed=seed, mu=mu, tol=TOL)
        build = time.perf_counter() - t0
        for link in range(chain):
            start = q.replace(boundary=q.boundary.scaled(0.999))
            kernels = ("numba", "numpy") if (numpy_too and link == 0 and seed == seeds[0]) else ("numba",)
            for kernel in kernels:
                w0, c0 = time.perf_counter(), time.process_time()
                r, rep = jamkit.relax(start, tol=TOL, kernel=kernel)
                wall, cpu = time.perf_counter() - w0, time.process_time() - c0
                disp = np.hypot(*(r.positions - start.positions).T)
                runs.append(dict(seed=seed, link=link, kernel=kernel, steps=rep.steps, seconds=wall,
                                 cpu_seconds=cpu, rebuilds=rep.n_rebuilds, max_displacement=float(disp.max()),
                                 median_displacement=float(np.median(disp)),
                                 contacts_changed=_network_change(q, r), converged=rep.converged,
                                 build_seconds=build if link == 0 else None))
                if kernel == "numba":
                    nxt = r
            q = nxt
    numba = [r for r in runs if r["kernel"] == "numba"]
    calm = [r["steps"] for r in numba if r["contacts_changed"] < REARRANGED]
    return dict(n=n, mu=mu, runs=runs, median_steps=statistics.median(r["steps"] for r in numba),
                median_steps_without_rearrangement=statistics.median(calm) if calm else None,
                median_seconds=statistics.median(r["seconds"] for r in numba),
                median_cpu_seconds=statistics.median(r["cpu_seconds"] for r in numba))


# --- report ---------------------------------------------------------------------------------------

def _status(value, target):
    return "ok" if value <= target else "MISSED"


def print_table(results: dict) -> None:
    print()
    print(f"{'N':>5}  {'quantity':<44} {'kernel':<6} {'median (CPU)':>14} {'wall':>10}  {'target':>8}  status")
    print("-" * 104)
    for n, res in results["sizes"].items():
        for r in res["forces"]:
            tgt = TARGETS["numba_force_ns_per_contact"] if (r["kernel"], r["law"], n) == ("numba", "frictionless", "2000") else None
            print(f"{n:>5}  {'force, ' + r['law'] + ' [ns/contact]':<44} {r['kernel']:<6} {r['ns_per_contact']:>14.2f} "
                  f"{r['ns_per_contact_wall']:>10.2f}  {'' if tgt is None else f'<= {tgt:g}':>8}  "
                  f"{'' if tgt is None else _status(r['ns_per_contact'], tgt)}")
        for r in res["forces"]:
            print(f"{n:>5}  {'force call, ' + r['law'] + ' [us] (' + str(r['contacts']) + ' contacts)':<44} {r['kernel']:<6} "
                  f"{r['call_us']:>14.1f} {r['call_us_wall']:>10.1f}")
        for r in res["fire"]:
            tgt = None
            if n == "2000" and r["law"] == "frictionless":
                tgt = TARGETS["numba_fire_step_us" if r["kernel"] == "numba" else "numpy_fire_step_us"]
            print(f"{n:>5}  {'FIRE step, ' + r['law'] + ' [us] (' + str(r['steps']) + ' steps)':<44} {r['kernel']:<6} {r['step_us']:>14.1f} "
                  f"{r['step_us_wall']:>10.1f}  {'' if tgt is None else f'<= {tgt:g}':>8}  "
                  f"{'' if tgt is None else _status(r['step_us'], tgt)}")
        for r in res["breakdown"]:
            fire = next(f for f in res["fire"] if f["kernel"] == r["kernel"] and f["law"] == r["law"])
            loop = fire["step_us"] - r["System.forces"] - r["kick"] - r["mix_drift"]
            print(f"{n:>5}  {'  of which forces/kick/mix_drift/loop [us]':<44} {r['kernel']:<6} "
                  f"{r['System.forces']:.1f} / {r['kick']:.1f} / {r['mix_drift']:.1f} / {loop:.1f} ({r['law']})")
        for sh in res["shrinks"]:
            tgt = TARGETS["relax_steps"] if (n == "2000" and sh["mu"] == 0.0) else None
            steps = [f"{r['steps']}{'*' if r['contacts_changed'] >= REARRANGED else ''}"
                     for r in sh["runs"] if r["kernel"] == "numba"]
            label = f"relax 0.1% shrink, mu={sh['mu']:g} [steps]"
            print(f"{n:>5}  {label:<44} {'numba':<6} {sh['median_steps']:>14.0f} {'':>10}  "
                  f"{'' if tgt is None else f'<= {tgt}':>8}  {'' if tgt is None else _status(sh['median_steps'], tgt)}"
                  f"   runs: {' '.join(steps)}")
            calm = sh["median_steps_without_rearrangement"]
            print(f"{'':>5}  {'  (median without rearrangement: ' + ('-' if calm is None else format(calm, '.0f')) + ')':<44}"
                  f"        * = more than {REARRANGED:.0%} of the contacts changed (a plastic event)")
            print(f"{n:>5}  {'relax 0.1% shrink, mu=' + format(sh['mu'], 'g') + ' [s]':<44} {'numba':<6} "
                  f"{sh['median_cpu_seconds']:>14.3f} {sh['median_seconds']:>10.3f}")
            for r in sh["runs"]:
                if r["kernel"] == "numpy":
                    print(f"{n:>5}  {'relax 0.1% shrink, mu=' + format(sh['mu'], 'g') + ' [s] (one run)':<44} "
                          f"{'numpy':<6} {r['cpu_seconds']:>14.3f} {r['seconds']:>10.3f}   steps {r['steps']}")
    print()


def plot(results: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 3, figsize=(15, 4.2))
    sizes = list(results["sizes"])
    combos = [("numba", "frictionless"), ("numba", "frictional"), ("numpy", "frictionless"), ("numpy", "frictional")]
    width = 0.8 / len(sizes)
    for si, n in enumerate(sizes):
        res = results["sizes"][n]
        f = [next(r["ns_per_contact"] for r in res["forces"] if (r["kernel"], r["law"]) == c) for c in combos]
        s = [next(r["step_us"] for r in res["fire"] if (r["kernel"], r["law"]) == c) for c in combos]
        x = np.arange(len(combos)) + si * width
        ax[0].bar(x, f, width, label=f"N = {n}")
        ax[1].bar(x, s, width, label=f"N = {n}")
    for a, ylabel, targets in ((ax[0], "force kernel [ns / contact]", [(TARGETS["numba_force_ns_per_contact"], "numba target")]),
                               (ax[1], "FIRE step [us]", [(TARGETS["numba_fire_step_us"], "numba target"),
                                                          (TARGETS["numpy_fire_step_us"], "NumPy target")])):
        a.set_xticks(np.arange(len(combos)) + 0.4 - width / 2)
        a.set_xticklabels([f"{k}\n{law}" for k, law in combos], fontsize=8)
        a.set_yscale("log")
        a.set_ylabel(ylabel)
        for t, lab in targets:
            a.axhline(t, ls="--", lw=1, color="k")
            a.text(len(combos) - 0.5, t * 1.08, lab, ha="right", fontsize=8)
        a.legend(fontsize=8)
    for n in sizes:
        for sh in results["sizes"][n]["shrinks"]:
            runs = [r for r in sh["runs"] if r["kernel"] == "numba"]
            ax[2].plot(range(len(runs)), [r["steps"] for r in runs], "o-", label=f"N = {n}, mu = {sh['mu']:g}")
    ax[2].axhline(TARGETS["relax_steps"], ls="--", lw=1, color="k")
    ax[2].set_xlabel("run (seed x successive 0.1 % shrinks)")
    ax[2].set_ylabel(f"FIRE steps to tol = {TOL:g}")
    ax[2].set_yscale("log")
    ax[2].legend(fontsize=8)
    fig.suptitle(f"jamkit kernels, rho_V = {RHO_V}, CPU-time medians ({results['machine']['cpu_model']})", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="N = 2000 only, fewer repeats and shrinks")
    ap.add_argument("--sizes", type=int, nargs="+", help="override the system sizes")
    ap.add_argument("--out", type=Path, default=OUT, help="output directory (default benchmarks/out)")
    args = ap.parse_args(argv)
    sizes = args.sizes or ([2000] if args.quick else [2000, 5000])
    repeats = 5 if args.quick else 15
    seeds = (0,) if args.quick else (0, 1, 2)
    chain = 2 if args.quick else 3
    max_fire = 400 if args.quick else 3000  # cap on the steps timed per FIRE-step measurement

    info = _machine.print_machine()
    results = {"machine": info, "rho_v": RHO_V, "tol": TOL, "targets": TARGETS, "quick": args.quick, "sizes": {}}
    t_all = time.perf_counter()
    for n in sizes:
        print(f"\nN = {n}: building the static packing (scenarios.dense, rho_V = {RHO_V}) ...", flush=True)
        t0 = time.perf_counter()
        p = scenarios.dense(n, rho_v=RHO_V, seed=0, tol=TOL)
        print(f"  built in {time.perf_counter() - t0:.1f} s; timing force kernels ...", flush=True)
        res = {"build_seconds": time.perf_counter() - t0}
        res["forces"] = bench_forces(p, repeats)
        print("  timing FIRE steps ...", flush=True)
        res["fire"] = bench_fire_steps(p, repeats, max_fire)
        res["breakdown"] = bench_step_breakdown(p, repeats)
        print("  relaxing 0.1 % shrinks ...", flush=True)
        res["shrinks"] = [bench_shrinks(n, seeds, chain, 0.0, numpy_too=(n == 2000))]
        if n == 2000 and not args.quick:
            res["shrinks"].append(bench_shrinks(n, seeds[:1], chain, MU))
        results["sizes"][str(n)] = res
    results["total_seconds"] = time.perf_counter() - t_all
    results["machine_end"] = {"load_average": [round(x, 2) for x in os.getloadavg()]}
    print_table(results)
    print(f"load average at the end: {' '.join(f'{x:.2f}' for x in results['machine_end']['load_average'])}; "
          f"total {results['total_seconds']:.0f} s")
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "kernels.json").write_text(json.dumps(results, indent=2, default=float) + "\n")
    plot(results, args.out / "kernels.png")
    print(f"wrote {args.out / 'kernels.json'} and {args.out / 'kernels.png'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
