"""Benchmark: a full paper-style compression run against the targets of issue 3.

Targets (this machine, numba kernel): N = 2000, rho_V from 0.80 to 1.60 with d rho_V = 0.005 (161 static
states) in <= 30 s for mu = 0 and <= 60 s for mu = 0.5. The compared number is
``RunResult.timings["compression_seconds"]`` (the recorded stretch, I/O included); the preparation of
the start (loose rho_V = 0.4 -> 0.80: one affine squeeze and one relaxation) is ``start_seconds`` and
the bisection of the jamming point after the stretch is ``jamming_seconds``; both are reported apart.

How the time splits: the benchmark wraps (at run time, in this process only; jamkit is not modified)
the functions a run calls -- the relaxation, the Verlet-list rebuild, the time-step check, the
measurements, the checkpoint, the states.csv rewrite and the packing files -- and adds up their
*self* times, so the split sums to the measured compression time ("other" is the rest: shrinking,
the generator, row bookkeeping). Per-step cost = relaxation time (rebuilds and checks included) /
relaxation steps. ``--profile`` also writes a cProfile of one run for a finer look.

The numpy kernel is timed on a shorter stretch (0.80 -> 0.90 by default, no bisection) next to the
numba kernel on the same stretch and seed, for the kernel ratio.

Because the machine is shared (2 vCPU, noisy), every time is quoted as the median over seeds
(``--seeds``) and repeats; the load average is printed at the start and the end.

    python benchmarks/compression.py            # the targets: 3 seeds x mu in {0, 0.5}, + numpy ratio
    python benchmarks/compression.py --quick    # smoke: N = 500, 0.80 -> 1.00 in steps of 0.01

Writes ``benchmarks/out/compression.json`` and ``benchmarks/out/compression.png``.

Results (full run, commit 74f79b2, load 1-2.3, medians over seeds 1-3)
--------
* mu = 0: compression 14.1 s (worst seed 14.2 s) -> PASS (<= 30 s); 139k FIRE steps, 79 us/step with
  rebuilds; start 0.25 s; the jamming bisection after it 15.9 s (7-10 relaxations, ~360k steps: more
  than the whole stretch, each trial lands right at jamming).
* mu = 0.5: compression 12.8 s (worst 13.2 s) -> PASS (<= 60 s); 45k steps, 188 us/step; start 0.5 s.
  rho_VC(0.5) < 0.80, so the first state is already jammed: no bracket, no bisection, and the costly
  near-jamming states are not part of this stretch.
* Where the time goes (mu = 0 / 0.5): FIRE loop 55 / 58 %, Verlet rebuilds 23 / 4 % (~2000 rebuilds of
  1.6 ms at mu = 0), time-step checks 2 / 5 %, measurements 3 / 4 %, run-directory I/O 15 / 29 %
  (zlib compression of the .npz files alone 8 / 21 %). Per state: 69 + 3 + 13 ms and 53 + 3 + 23 ms
  (relax + measure + I/O). The states near jamming cost 0.2-1 s each; at mu = 0 the states above
  rho_V ~ 1.45 cost 3x the steps and 14x the rebuilds of those at 1.2-1.45 (rearrangements).
* numpy kernel on 0.80 -> 0.90: 5.9x (mu = 0) and 6.6x (mu = 0.5) the numba time per step. Whole-run
  ratios (4.8x, 5.4x) also contain a different step count: the kernels differ by round-off, and near
  jamming that changes the path (54k vs 65k steps at mu = 0).
"""

from __future__ import annotations

import os

for _name in ("OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "OMP_NUM_THREADS"):
    os.environ[_name] = "1"  # before numpy is imported: threaded BLAS on 2 shared cores is much slower

import argparse  # noqa: E402
import cProfile  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402
import pstats  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from collections import defaultdict  # noqa: E402
from pathlib import Path  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
import importlib  # noqa: E402

import _machine  # noqa: E402
import numpy as np  # noqa: E402

# importlib, not "import jamkit.relax as ...": jamkit re-exports functions named like their modules
# (jamkit.relax is the function), which shadows the submodule attribute.
_kinds, _base, _jamming, _steps = (importlib.import_module(f"jamkit.protocols.{m}")
                                   for m in ("kinds", "base", "jamming", "steps"))
_steplimit = importlib.import_module("jamkit.relax.steplimit")
_driver, _store = (importlib.import_module(f"jamkit.runs.{m}") for m in ("driver", "store"))
_system = importlib.import_module("jamkit.system")
_jfiles, _jnpz = (importlib.import_module(f"jamkit.io.{m}") for m in ("files", "npz"))
from jamkit.runs import RunParams, run_compression  # noqa: E402

OUT = _machine.OUT
TARGETS = {0.0: 30.0, 0.5: 60.0}  # seconds for the compression stretch, N = 2000, numba

SPLIT_KEYS = ("relax", "rebuild", "dt_check", "measure", "io_checkpoint", "io_states_csv", "io_packings",
              "io_fsync", "io_npz_zlib", "other")
IO_KEYS = tuple(k for k in SPLIT_KEYS if k.startswith("io_"))


# --- timing split by wrapping jamkit's functions (self time, nested calls subtracted) ----------------

class Split:
    """Self-time accounting of wrapped functions, per phase ('start', 'compression', 'jamming')."""

    def __init__(self):
        self.phase = "start"
        self.t = defaultdict(float)
        self.n = defaultdict(int)
        self.reports = defaultdict(list)
        self._stack: list[list] = []  # [name, time spent in timed callees]

    def wrap(self, name, fn, keep_report=False, inside=None):
        """Time ``fn`` as ``name``; when ``inside`` is given and the innermost timed caller is named
        ``inside``, the call is left to that caller (e.g. the checkpoint's own packing write)."""
        def wrapper(*args, **kwargs):
            if inside is not None and self._stack and self._stack[-1][0] == inside:
                return fn(*args, **kwargs)
            t0 = time.perf_counter()
            self._stack.append([name, 0.0])
            try:
                out = fn(*args, **kwargs)
            finally:
                child = self._stack.pop()[1]
                el = time.perf_counter() - t0
                self.t[self.phase, name] += el - child
                self.n[self.phase, name] += 1
                if self._stack:
                    self._stack[-1][1] += el
            if keep_report:
                self.reports[self.phase].append(out[1])
            return out
        wrapper.__wrapped__ = fn
        return wrapper


class _Instrumented:
    """Context manager: patch jamkit's module attributes with timing wrappers, restore on exit."""

    def __init__(self, split: Split):
        self.split = split
        self.saved = []

    def _patch(self, obj, attr, new):
        self.saved.append((obj, attr, getattr(obj, attr)))
        setattr(obj, attr, new)

    def __enter__(self):
        s = self.split

        def phase(name, fn):
            def w(*a, **k):
                s.phase = name
                return fn(*a, **k)
            return w

        for mod in (_kinds, _base, _jamming):  # the steps, the start's relaxation, the jamming trials
            self._patch(mod, "relax", s.wrap("relax", mod.relax, keep_report=True))
        for mod in (_steps, _kinds):
            self._patch(mod, "state_measures", s.wrap("measure", mod.state_measures))
        for mod in (_steps, _jamming):
            self._patch(mod, "measure", s.wrap("measure", mod.measure))
        self._patch(_store, "_save_checkpoint", s.wrap("io_checkpoint", _store._save_checkpoint))
        self._patch(_store, "_write_states", s.wrap("io_states_csv", _store._write_states))
        for mod in (_driver,):  # the state files are written with the checkpoint (io_checkpoint)
            self._patch(mod, "save_packing", s.wrap("io_packings", mod.save_packing, inside="io_checkpoint"))
        # Inside every write: the fsync of the atomic write and the zlib compression of the .npz.
        self._patch(_jfiles.os, "fsync", s.wrap("io_fsync", _jfiles.os.fsync))
        self._patch(_jnpz, "savez_deflated", s.wrap("io_npz_zlib", _jnpz.savez_deflated))
        self._patch(_driver, "compress", phase("compression", _driver.compress))
        self._patch(_driver, "refine_jamming", phase("jamming", _driver.refine_jamming))
        self._patch(_system.System, "rebuild", s.wrap("rebuild", _system.System.rebuild))
        self._patch(_steplimit, "stable_bound", s.wrap("dt_check", _steplimit.stable_bound))
        return s

    def __exit__(self, *exc):
        for obj, attr, old in reversed(self.saved):
            setattr(obj, attr, old)
        return False


# --- one run ----------------------------------------------------------------------------------------

def one_run(par: RunParams, profile_to: Path | None = None) -> dict:
    split = Split()
    with tempfile.TemporaryDirectory(prefix="jamkit-bench-") as tmp:
        prof = cProfile.Profile() if profile_to else None
        t0 = time.perf_counter()
        with _Instrumented(split):
            if prof:
                prof.enable()
            res = run_compression(Path(tmp) / "run", par)
            if prof:
                prof.disable()
        total = time.perf_counter() - t0
    if prof:
        prof.dump_stats(str(profile_to))
        with open(profile_to.with_suffix(".txt"), "w") as fh:
            pstats.Stats(prof, stream=fh).sort_stats("tottime").print_stats(40)
    tm = res.timings
    comp = float(tm.get("compression_seconds", float("nan")))
    rows = res.rows
    sp = {k: split.t["compression", k] for k in SPLIT_KEYS if k != "other"}
    sp["other"] = comp - sum(sp.values())
    steps = int(sum(r["relax_steps"] for r in rows))
    relax_time = sp["relax"] + sp["rebuild"] + sp["dt_check"]
    reps = split.reports["compression"]
    jam = res.jamming
    return {
        "n": par.n, "mu": par.mu, "seed": par.seed, "kernel": par.kernel,
        "rho_start": par.rho_start, "rho_end": par.rho_end, "d_rho": par.d_rho,
        "states": len(rows),
        "start_seconds": float(tm.get("start_seconds", float("nan"))),
        "compression_seconds": comp,
        "jamming_seconds": float(tm["jamming_seconds"]) if "jamming_seconds" in tm else None,
        "total_seconds": total,
        "relax_steps": steps,
        "jamming_steps": int(sum(r.steps for r in split.reports["jamming"])),
        "jamming_relaxations": len(split.reports["jamming"]),
        "n_rebuilds": int(sum(r.n_rebuilds for r in reps)),
        "n_dt_checks": split.n["compression", "dt_check"],
        "us_per_step": 1e6 * relax_time / steps if steps else float("nan"),
        "split_seconds": sp,
        "rho_vc": jam["rho_vc"] if jam else None,
        "first_state_jammed": bool(rows and rows[0]["p_star"] > 1e-8),
        "per_state": {"rho_v": [r["rho_v"] for r in rows], "relax_steps": [r["relax_steps"] for r in rows],
                      "wall_seconds": [t["wall_seconds"] for t in res.state_timings], "p_star": [r["p_star"] for r in rows],
                      "n_rebuilds": [rp.n_rebuilds for rp in reps] if len(reps) == len(rows) else None},
    }


def warm_up(kernels, mus) -> float:
    """Load (or compile) the numba functions before timing: a tiny run per kernel and friction."""
    t = time.perf_counter()
    for kernel in kernels:
        for mu in mus:
            with tempfile.TemporaryDirectory() as tmp:
                run_compression(Path(tmp) / "w", RunParams(n=60, mu=mu, seed=0, rho_start=0.80, rho_end=0.86,
                                                           d_rho=0.02, kernel=kernel))
    return time.perf_counter() - t


def med(xs):
    xs = [x for x in xs if x is not None and not math.isnan(x)]
    return statistics.median(xs) if xs else None


def fmt(x, spec=".2f", none="-"):
    return none if x is None else format(x, spec)


# --- main -------------------------------------------------------------------------------------------

def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="smoke version: N=500, 0.80 -> 1.00, d_rho 0.01, 1 seed")
    ap.add_argument("--n", type=int, default=None)
    ap.add_argument("--mu", type=float, nargs="+", default=[0.0, 0.5])
    ap.add_argument("--seeds", type=int, nargs="+", default=None, help="default 1 2 3 (quick: 1)")
    ap.add_argument("--numpy-stretch", type=float, nargs=2, default=None, metavar=("RHO0", "RHO1"),
                    help="stretch timed with both kernels for the ratio (default 0.80 0.90; quick 0.80 0.84)")
    ap.add_argument("--numpy-repeats", type=int, default=None, help="repeats of the ratio runs (default 3; quick 1)")
    ap.add_argument("--no-numpy", action="store_true", help="skip the numpy-kernel ratio")
    ap.add_argument("--profile", action="store_true", help="also write a cProfile of the first run per mu")
    ap.add_argument("--out", type=Path, default=OUT)
    a = ap.parse_args(argv)

    quick = a.quick
    n = a.n or (500 if quick else 2000)
    seeds = a.seeds or ([1] if quick else [1, 2, 3])
    rho0, rho1, drho = (0.80, 1.00, 0.01) if quick else (0.80, 1.60, 0.005)
    np_stretch = a.numpy_stretch or ((0.80, 0.84) if quick else (0.80, 0.90))
    np_reps = a.numpy_repeats or (1 if quick else 3)
    full_target = (n == 2000 and (rho0, rho1, drho) == (0.80, 1.60, 0.005))
    a.out.mkdir(parents=True, exist_ok=True)

    print("== jamkit compression benchmark" + (" (--quick)" if quick else ""))
    machine0 = _machine.print_machine()
    kernels = ["numba"] + ([] if a.no_numpy else ["numpy"])
    print(f"warm-up (numba cache load / compile): {warm_up(['numba'], a.mu):.1f} s", flush=True)

    runs = []
    for mu in a.mu:
        for k, seed in enumerate(seeds):
            par = RunParams(n=n, mu=mu, seed=seed, rho_start=rho0, rho_end=rho1, d_rho=drho, kernel="numba")
            prof = a.out / f"compression_profile_mu{mu:g}.prof" if (a.profile and k == 0) else None
            r = one_run(par, prof)
            runs.append(r)
            print(f"  mu={mu:g} seed={seed}: start {r['start_seconds']:.2f} s, compression "
                  f"{r['compression_seconds']:.2f} s ({r['states']} states, {r['relax_steps']} steps), jamming "
                  f"{fmt(r['jamming_seconds'])} s  [load {os.getloadavg()[0]:.2f}]", flush=True)
            if prof:  # a profiled run is slower; time it again unprofiled
                r2 = one_run(par)
                runs[-1] = r2
                print(f"    (profile in {prof}; unprofiled re-run: compression {r2['compression_seconds']:.2f} s)")

    # ---- table 1: the target runs
    print()
    print(f"Target runs: N={n}, rho_V {rho0:.2f} -> {rho1:.2f}, d_rho_V={drho:g}, kernel numba, FIRE tol 1e-6; "
          f"times in s, median over seeds {seeds}")
    hdr = (f"{'mu':>4} {'seed':>6} {'start':>6} {'compress':>9} {'jamming':>8} {'states':>6} {'steps':>7} "
           f"{'jam.steps':>9} {'rebuilds':>8} {'us/step':>7} {'rho_VC':>8}  target")
    print(hdr)
    print("-" * len(hdr))
    summary = {}
    for mu in a.mu:
        rs = [r for r in runs if r["mu"] == mu]
        for r in rs:
            print(f"{mu:>4g} {r['seed']:>6} {r['start_seconds']:>6.2f} {r['compression_seconds']:>9.2f} "
                  f"{fmt(r['jamming_seconds']):>8} {r['states']:>6} {r['relax_steps']:>7} {r['jamming_steps']:>9} "
                  f"{r['n_rebuilds']:>8} {r['us_per_step']:>7.1f} {fmt(r['rho_vc'], '.5f'):>8}")
        m = {key: med([r[key] for r in rs]) for key in ("start_seconds", "compression_seconds", "jamming_seconds",
                                                        "relax_steps", "jamming_steps", "n_rebuilds",
                                                        "us_per_step", "states")}
        m["split_seconds"] = {key: med([r["split_seconds"][key] for r in rs]) for key in SPLIT_KEYS}
        m["max_compression_seconds"] = max(r["compression_seconds"] for r in rs)
        target = TARGETS.get(mu)
        if full_target and target is not None:
            verdict = "PASS" if m["compression_seconds"] <= target else "FAIL"
            vtxt = f"{verdict} (<= {target:.0f} s; worst seed {m['max_compression_seconds']:.1f} s)"
        else:
            verdict, vtxt = None, "n/a (not the target size)" if target is not None else "n/a (no target)"
        m["target_seconds"], m["verdict"] = target, verdict
        m["first_state_jammed"] = any(r["first_state_jammed"] for r in rs)
        summary[str(mu)] = m
        print(f"{mu:>4g} {'median':>6} {m['start_seconds']:>6.2f} {m['compression_seconds']:>9.2f} "
              f"{fmt(m['jamming_seconds']):>8} {m['states']:>6.0f} {m['relax_steps']:>7.0f} {m['jamming_steps']:>9.0f} "
              f"{m['n_rebuilds']:>8.0f} {m['us_per_step']:>7.1f} {'':>8}  {vtxt}")
        if m["first_state_jammed"]:
            print(f"{'':>4} note: the start state rho_V = {rho0} is already jammed at mu = {mu:g} (rho_VC(mu) < {rho0}):"
                  " no jamming bracket, no bisection.")
        print("-" * len(hdr))

    # ---- table 2: where the compression time goes
    print()
    print("Split of the compression time (median s over seeds, and share); relax = FIRE loop incl. force kernel,")
    print("rebuild = Verlet-list rebuilds, dt_check = 2/omega_max checks, io_* = run-directory writes (checkpoint,")
    print("states.csv rewrite, packings/*.npz; fsync and zlib of all writes apart); other = the rest (< 0: the last")
    print("state's writes fall after compression_seconds stops)")
    hdr2 = f"{'part':>14} " + " ".join(f"{'mu = ' + format(mu, 'g'):>20}" for mu in a.mu)
    print(hdr2)
    print("-" * len(hdr2))
    splits = {mu: summary[str(mu)]["split_seconds"] for mu in a.mu}
    tots = {mu: sum(splits[mu].values()) for mu in a.mu}
    groups = [("relax", "rebuild", "dt_check"), ("measure",), IO_KEYS, ("other",)]
    for g in groups:
        for k in g:
            print(f"{k:>14} " + " ".join(f"{splits[mu][k]:>11.2f} s ({100 * splits[mu][k] / tots[mu]:>3.0f}%)"
                                         for mu in a.mu))
        if len(g) > 1:
            name = "= relaxation" if g[0] == "relax" else "= I/O"
            print(f"{name:>14} " + " ".join(
                f"{sum(splits[mu][k] for k in g):>11.2f} s ({100 * sum(splits[mu][k] for k in g) / tots[mu]:>3.0f}%)"
                for mu in a.mu))
    print(f"{'total':>14} " + " ".join(f"{tots[mu]:>11.2f} s       " for mu in a.mu))
    print(f"{'per state':>14} " + " ".join(
        f"{1e3 * sum(splits[mu][k] for k in groups[0]) / summary[str(mu)]['states']:>5.0f}"
        f"+{1e3 * splits[mu]['measure'] / summary[str(mu)]['states']:.0f}"
        f"+{1e3 * sum(splits[mu][k] for k in IO_KEYS) / summary[str(mu)]['states']:.0f} ms" for mu in a.mu)
        + "   (relax + measure + I/O)")
    print("-" * len(hdr2))

    # ---- table 3: numpy kernel ratio on a shorter stretch
    ratio = []
    if not a.no_numpy:
        print()
        r0, r1 = np_stretch
        print(f"Kernel ratio: N={n}, rho_V {r0:.2f} -> {r1:.2f}, d_rho_V={drho:g}, seed {seeds[0]}, no bisection; "
              f"median of {np_reps} repeat(s)")
        hdr3 = (f"{'mu':>4} {'kernel':>7} {'compress s':>10} {'steps':>7} {'us/step':>8} {'relax s':>8}  "
                f"{'ratio (time)':>12} {'ratio (us/step)':>15}")
        print(hdr3)
        print("-" * len(hdr3))
        warm_up(["numpy"], a.mu)
        for mu in a.mu:
            res = {}
            for kernel in kernels:
                par = RunParams(n=n, mu=mu, seed=seeds[0], rho_start=r0, rho_end=r1, d_rho=drho, kernel=kernel,
                                refine_jamming=False)
                rr = [one_run(par) for _ in range(np_reps)]
                res[kernel] = {
                    "compression_seconds": med([x["compression_seconds"] for x in rr]),
                    "all_compression_seconds": [x["compression_seconds"] for x in rr],
                    "relax_steps": rr[0]["relax_steps"],
                    "us_per_step": med([x["us_per_step"] for x in rr]),
                    "relax_seconds": med([x["split_seconds"]["relax"] + x["split_seconds"]["rebuild"]
                                          + x["split_seconds"]["dt_check"] for x in rr]),
                }
            for kernel in kernels:
                x = res[kernel]
                rt = x["compression_seconds"] / res["numba"]["compression_seconds"]
                rs_ = x["us_per_step"] / res["numba"]["us_per_step"]
                print(f"{mu:>4g} {kernel:>7} {x['compression_seconds']:>10.2f} {x['relax_steps']:>7} "
                      f"{x['us_per_step']:>8.1f} {x['relax_seconds']:>8.2f}  {rt:>12.2f} {rs_:>15.2f}")
            ratio.append({"mu": mu, "stretch": [r0, r1], "seed": seeds[0], "repeats": np_reps, **res,
                          "ratio_time": res["numpy"]["compression_seconds"] / res["numba"]["compression_seconds"],
                          "ratio_us_per_step": res["numpy"]["us_per_step"] / res["numba"]["us_per_step"]})
        print("-" * len(hdr3))

    print()
    machine1 = _machine.machine_info()
    print(f"load at the end: {' '.join(f'{x:.2f}' for x in machine1['load_average'])}")
    if full_target:
        for mu in a.mu:
            m = summary[str(mu)]
            if m["verdict"]:
                print(f"TARGET mu={mu:g}: compression {m['compression_seconds']:.1f} s (median) vs {m['target_seconds']:.0f} s "
                      f"-> {m['verdict']}")

    data = {"benchmark": "compression", "quick": quick, "machine_start": machine0, "machine_end": machine1,
            "params": {"n": n, "seeds": seeds, "mu": a.mu, "rho_start": rho0, "rho_end": rho1, "d_rho": drho,
                       "kernel": "numba", "method": "fire", "tol": 1e-6},
            "targets_seconds": {str(k): v for k, v in TARGETS.items()}, "summary": summary, "runs": runs,
            "kernel_ratio": ratio}
    json_path = a.out / ("compression_quick.json" if quick else "compression.json")
    json_path.write_text(json.dumps(data, indent=1, allow_nan=True))
    png = a.out / ("compression_quick.png" if quick else "compression.png")
    chart(summary, runs, a.mu, png, full_target)
    print(f"wrote {json_path} and {png}")
    return 0


def chart(summary, runs, mus, path: Path, full_target: bool) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(13, 4.8))
    colors = plt.get_cmap("tab10").colors
    labels = [f"mu = {mu:g}" for mu in mus]
    for k, key in enumerate(SPLIT_KEYS):
        left = [sum(summary[str(mu)]["split_seconds"][kk] for kk in SPLIT_KEYS[:k]) for mu in mus]
        w = [summary[str(mu)]["split_seconds"][key] for mu in mus]
        ax1.barh(labels, w, left=left, color=colors[k % 10], label=key)
    for i, mu in enumerate(mus):
        t = summary[str(mu)]["target_seconds"]
        if full_target and t is not None:
            ax1.plot([t, t], [i - 0.4, i + 0.4], "k--", lw=1.5)
            ax1.text(t, i + 0.42, f"target {t:.0f} s", ha="center", fontsize=8)
    ax1.set_xlabel("compression stretch: median wall time (s)")
    ax1.set_title("where the time goes (self times of wrapped functions)")
    ax1.legend(fontsize=7, loc="lower right")
    for i, mu in enumerate(mus):
        for r in runs:
            if r["mu"] != mu:
                continue
            ps = r["per_state"]
            ax2.semilogy(ps["rho_v"], np.maximum(ps["wall_seconds"], 1e-4), ".-", ms=2, lw=0.7,
                         color=colors[i % 10], alpha=0.8, label=f"mu = {mu:g}" if r["seed"] == runs[0]["seed"] else None)
            if r.get("rho_vc"):
                ax2.axvline(r["rho_vc"], color=colors[i % 10], lw=0.5, ls=":")
    ax2.set_xlabel("rho_V")
    ax2.set_ylabel("relax + measure time per state (s)")
    ax2.set_title("per-state cost (all seeds; dotted: rho_VC)")
    ax2.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    raise SystemExit(main())
