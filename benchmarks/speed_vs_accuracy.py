"""Benchmark: speed against accuracy of the relaxation methods, and their stability limits.

Findings (full run, commit 45c95a2, N = 2000, seed 1, numba, medians of 3; the numbers are in
``benchmarks/out/speed_vs_accuracy.json``; step counts are deterministic, times are noisy)
--------
* FIRE (dt_max 0.7 t0) is the fastest route to any accuracy, 8-20x ahead of the next method.
  ``dense``: P* within 3e-6 of the reference from tol 1e-3 (0.07 s, 940 steps) and within 1e-8 from
  tol 1e-6 (0.085 s, 1.37k steps); contact set exact from tol 1e-7 (0.09 s). ``nearjam`` (Δρ_V =
  1e-3): P* within 5e-8 at tol 1e-6 (0.43 s, 11.2k steps), contacts exact. Tight tolerances are
  nearly free: tol 1e-4 -> 1e-8 costs +50 % steps (dense) and +20 % (nearjam), because FIRE converges
  exponentially at the end; the P* error falls faster than tol (nearjam: 5e-5 at 1e-4, 5e-8 at 1e-6).
  The default tol 1e-6 is a good choice.
* The static state depends on the path, and near jamming strongly: damped runs end in *other* static
  states -- near jamming P* differs by 1e-2 ... 0.3 and 230-480 contacts differ (L-BFGS: 9e-5 and 54
  contacts here, 0.6 and 590 on the scene of an earlier kernel version); on ``dense`` the under-damped
  runs (local 0.3, viscous 0.05) and L-BFGS differ by 1e-2 in P* and ~200 contacts (non-rattlers
  moved by 0.5 d_S); FIRE itself lands elsewhere with dt_max 0.1-0.2 near jamming. No tolerance
  removes that; the "self" columns (each method against its own tightest tol) show that every method
  does converge. Compare ensembles across methods, never single states; keep one method within a run.
* Damped dynamics (dt 0.3 t0): at its best (local 0.7) 7.5k steps to 1e-6 on ``dense`` (FIRE 1.4k) and
  ~130-150 us/step against FIRE's ~62 (its step is NumPy code around the kernel) -> 11x the time; near
  jamming 63k steps (local 0.7) and 72k (local 0.3), the other strengths hit the 100k-step limit from
  tol 1e-3 on. Steps vary 5x and more with the strength (dense, 1e-6: 6.1k viscous 0.05 ... 33k
  viscous 0.5); strong viscous damping (2/t0) creeps and does not reach 1e-6 in 100k steps.
* L-BFGS needs fewer iterations (1.2k dense, 5.6k nearjam to 1e-5) but 600-700 us each (scipy overhead,
  two force evaluations per iteration) -> 10x FIRE's time, and it stalls at residual 1.5-2e-6
  (round-off in the energy): tol <= 1e-6 is out of its reach near jamming.
* The damped method tests its residual on the *damped* force (elastic + damping): with viscous damping
  the run stops while the disks still creep against the damping. Viscous 2/t0 "converged" at tol 1e-3
  (reported residual 1.8e-4) returns a packing whose elastic residual is 3.0e-3; viscous 0.5 at tol
  1e-4 reports 1.6e-7 for a true 7e-5. The residual column understates the viscous runs.
* The FIRE reference at tol 1e-10 stops at the absolute force floor (1e-11 K_n d_S): residual 4e-10 on
  ``dense``, 2e-8 near jamming. Tolerances below ~1e-8 are set by the floor there, not by tol.
* FIRE dt_max: steps fall monotonically from 0.1 to 0.7 t0 (dense 7.1k -> 1.37k, nearjam 24k -> 11.2k),
  rise a little at 0.8; above 2/omega_max (0.88 t0 on both scenes; Gershgorin 0.71-0.72) FIRE does
  not blow up (its uphill restart halves dt) but stalls: 7-9x the steps on ``dense``, the 100k limit
  near jamming. The pre-run check refuses dt_max >= 0.9 t0 ("unstable"), right at the stall onset.
* Damped (Cundall 0.7) time step: converges up to 0.75 x 2/omega_max (10.3k, 5.5k, 4.0k steps at
  0.25, 0.5, 0.75 x on ``dense``). From 0.9 x to just below the bound it neither converges nor blows
  up: the energy grows 1.3-4.5x and stays, disks oscillate by more than half the skin so the Verlet
  list is rebuilt every step (1.5 ms/step: 150 s for the 100k steps), and the 100x energy guard does
  not fire. InstabilityError at run time from 1.01 x (dense) / 1.2 x (nearjam). So the practical limit
  of the damped method is ~0.8 x 2/omega_max, and the pre-check (dt >= 2/omega_max) does not cover
  0.8-1.0 x. (At N = 300 near jamming, 1.05 x shook the packing into an overlap-free state and the
  relaxation returned "force floor", i.e. converged, with P* = 0.)

What it does
------------
Two fixed frictionless scenes (N = 2000, seed 1; ``--quick``: N = 300):

* ``dense``: ``jamkit.scenarios.dense(N, 0.86)``, its container radius then shrunk by 0.1 % with the
  positions kept (one quasi-static compression step, Δρ_V ≈ 0.03 above jamming);
* ``nearjam``: the jamming point bisected to 1e-4 (``find_jamming_point`` from a relaxed ρ_V = 0.75
  start, d ρ_V = 0.005), then its container shrunk so that ρ_V = ρ_VC + 1e-3 (Δρ_V ≈ 1e-3).

Each is relaxed with fire (jamkit's default dt_max, 0.7 t0 frictionless), damped dynamics (dt 0.3 t0)
with Cundall local damping (0.3, 0.7, 0.9) and global viscous damping (0.05, 0.5, 2.0 / t0), and scipy
L-BFGS-B, at tol = 1e-2 ... 1e-8 (max force / mean contact force). For each run: the wall time (median
over ``--repeats``), steps (L-BFGS: iterations), final residual and stop reason, and the errors against
a reference relaxed by FIRE to tol 1e-10: the relative error of P* (= P_a / K_n), the number of
contacts (overlap > 1e-9 d_S, disk-disk and disk-wall) in the symmetric difference of the two contact
sets, and the largest position difference of a non-rattler; and the same errors against the method's
own run at the tightest tol it reached ("self"). An L-BFGS relaxation to 1e-10 is compared with the reference
too: where two exact minimisers disagree, that disagreement is the floor of any "error".

Stability: FIRE's dt_max swept over 0.1 ... 1.2 t0 (tol 1e-6), once with the pre-run time-step check
(``check_dt=True``: an ``InstabilityError`` before the first step when dt_max >= 2/omega_max) and once
without it (what the integrator actually does); and the damped method (local 0.7) at time steps
around 2/omega_max (``jamkit.stability.omega_max``). An ``InstabilityError`` is recorded as "unstable",
a step limit as "step limit".

    python benchmarks/speed_vs_accuracy.py            # full: N = 2000, both scenes, 3 repeats
    python benchmarks/speed_vs_accuracy.py --quick    # smoke: N = 300, fewer tolerances and sweeps

Writes ``benchmarks/out/speed_vs_accuracy.json`` and ``benchmarks/out/speed_vs_accuracy.png``.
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

from jamkit import constants as C  # noqa: E402
from jamkit import formulas  # noqa: E402
from jamkit.errors import ConvergenceError, InstabilityError  # noqa: E402
from jamkit.measure import contacts, measure, rattlers  # noqa: E402
from jamkit.protocols import find_jamming_point, scale_container, squeeze_to  # noqa: E402
from jamkit.relax import relax  # noqa: E402
from jamkit.scenarios import dense, loose  # noqa: E402
from jamkit.stability import omega_max  # noqa: E402

OUT = _machine.OUT
KERNEL = "numba"
REF_TOL = 1e-10

#: (label, relax keyword arguments)
METHODS_FULL = [
    (f"fire (dt_max {C.FIRE_DT_MAX:g})", dict(method="fire")),  # jamkit's frictionless default
    ("damped local 0.3", dict(method="damped", damping="local", damping_strength=0.3)),
    ("damped local 0.7", dict(method="damped", damping="local", damping_strength=0.7)),
    ("damped local 0.9", dict(method="damped", damping="local", damping_strength=0.9)),
    ("damped viscous 0.05", dict(method="damped", damping="viscous", damping_strength=0.05)),
    ("damped viscous 0.5", dict(method="damped", damping="viscous", damping_strength=0.5)),
    ("damped viscous 2", dict(method="damped", damping="viscous", damping_strength=2.0)),
    ("lbfgs", dict(method="lbfgs")),
]
METHODS_QUICK = [METHODS_FULL[i] for i in (0, 2, 5, 7)]


# --- scenes -----------------------------------------------------------------------------------------

def build_scenes(n: int, seed: int) -> tuple[dict, dict]:
    info = {}
    t = time.perf_counter()
    base = dense(n, 0.86, seed=seed, kernel=KERNEL)
    a = scale_container(base, 0.999)  # 0.1 % of the radius, positions kept: one quasi-static step
    info["dense"] = {"rho_v": a.rho_v, "build_seconds": time.perf_counter() - t,
                     "description": f"dense({n}, 0.86, seed={seed}), radius shrunk by 0.1 %"}
    t = time.perf_counter()
    p0, _ = relax(squeeze_to(loose(n, seed), 0.75), kernel=KERNEL)
    jp = find_jamming_point(p0, d_rho=0.005, precision=1e-4, kernel=KERNEL)
    rho_vc = 0.5 * (jp.bracket[0] + jp.bracket[1])
    target = rho_vc + 1e-3
    b = scale_container(jp.packing, formulas.stretch_ratio(jp.packing.rho_v, target - jp.packing.rho_v))
    info["nearjam"] = {"rho_v": b.rho_v, "rho_vc": rho_vc, "rho_vc_bracket": list(jp.bracket),
                       "delta_rho_v": b.rho_v - rho_vc, "build_seconds": time.perf_counter() - t,
                       "description": f"jamming point of loose({n}, seed={seed}) (bisected to 1e-4), "
                                      "container shrunk to rho_VC + 1e-3"}
    return {"dense": a, "nearjam": b}, info


# --- one relaxation, its errors ---------------------------------------------------------------------

def contact_keys(p) -> set:
    c = contacts(p)
    keys = set((c.pairs[:, 0] * p.n + c.pairs[:, 1]).tolist())
    keys.update((-1 - c.wall_index).tolist())
    return keys


def timed_relax(p, kwargs, tol, max_steps, repeats, long_run=10.0):
    """Relax ``p``; return (packing or None, report or None, outcome, median seconds, all seconds).

    A run longer than ``long_run`` seconds is not repeated (its median is the single time)."""
    times, q, rep, outcome = [], None, None, "ok"
    for _ in range(repeats):
        t = time.perf_counter()
        try:
            q, rep = relax(p, tol=tol, kernel=KERNEL, max_steps=max_steps, on_limit="flag", **kwargs)
            outcome = "ok" if rep.converged else ("step limit" if rep.reason == "max_steps" else rep.reason)
        except InstabilityError as exc:
            q, rep, outcome = None, None, "unstable: " + str(exc).split(";")[0]
        except ConvergenceError as exc:  # not expected with on_limit="flag"
            q, rep, outcome = None, None, "step limit: " + str(exc)
        times.append(time.perf_counter() - t)
        if times[-1] > long_run or q is None:
            break
    return q, rep, outcome, statistics.median(times), times


def make_ref(q) -> dict:
    """What a relaxed packing is compared by: P*, contact set, positions of its non-rattlers."""
    return {"keys": contact_keys(q), "p_star": measure(q)["p_star"], "positions": q.positions.copy(),
            "backbone": ~rattlers(q)}


def errors(q, ref: dict, prefix: str = "") -> dict:
    """P* relative error, contacts in the symmetric difference, largest displacement of a non-rattler."""
    names = [prefix + k for k in ("dp_rel", "contacts_diff", "contacts_frac", "dx_max")]
    if q is None or ref is None:
        return dict.fromkeys(names)
    ps = measure(q)["p_star"]
    diff = len(contact_keys(q) ^ ref["keys"])
    dx = np.hypot(*(q.positions - ref["positions"]).T)[ref["backbone"]]
    vals = [abs(ps - ref["p_star"]) / ref["p_star"], diff, diff / len(ref["keys"]), float(np.max(dx, initial=0.0))]
    out = dict(zip(names, vals))
    if not prefix:
        out["p_star"] = ps
    return out


def record(scene, label, tol, q, rep, outcome, med, times, ref, **extra) -> dict:
    r = {"scene": scene, "method": label, "tol": tol, "outcome": outcome, "seconds": med, "all_seconds": times,
         "steps": rep.steps if rep else None, "residual": rep.residual if rep else None,
         "reason": rep.reason if rep else None, "n_rebuilds": rep.n_rebuilds if rep else None}
    r.update(errors(q, ref) if ref is not None else {})
    r.update(extra)
    return r


# --- formatting -------------------------------------------------------------------------------------

def e(x, spec=".1e"):
    if x is None:
        return "-"
    if isinstance(x, float) and x == 0.0:
        return "0"
    return format(x, spec)


def short(stop: str) -> str:
    for word in ("unstable", "stalled", "step limit"):
        if stop.startswith(word):
            return word
    return stop[:11]


def print_accuracy_table(rows, scene, info):
    print()
    i = info[scene]
    extra = f", rho_VC = {i['rho_vc']:.5f}, Delta rho_V = {i['delta_rho_v']:.2e}" if "rho_vc" in i else ""
    print(f"Scene '{scene}': {i['description']}; rho_V = {i['rho_v']:.5f}{extra}")
    print("errors against the reference (FIRE to 1e-10) and, 'self', against the same method at the tightest tol it reached;")
    print("d cont. = contacts in the symmetric difference of the contact sets; max|dx| over non-rattlers (d_S)")
    hdr = (f"{'method':>20} {'tol':>6} {'time s':>8} {'steps':>7} {'residual':>9} {'stop':>11} "
           f"{'|dP*|/P*':>9} {'d cont.':>7} {'max|dx|':>8} {'self dP*':>9} {'self dc':>7}")
    print(hdr)
    print("-" * len(hdr))
    last = None
    for r in rows:
        if r["scene"] != scene or r["method"].startswith("REF"):
            continue
        if last is not None and r["method"] != last:
            print()
        last = r["method"]
        stop = r["outcome"] if r["outcome"] != "ok" else r["reason"]
        stop = short(stop) + ("*" if r.get("reused_from_tol") else "")
        print(f"{r['method']:>20} {r['tol']:>6.0e} {r['seconds']:>8.3f} {e(r['steps'], 'd'):>7} {e(r['residual']):>9} "
              f"{stop:>11} {e(r['dp_rel']):>9} {e(r['contacts_diff'], 'd'):>7} {e(r['dx_max']):>8} "
              f"{e(r.get('self_dp_rel')):>9} {e(r.get('self_contacts_diff'), 'd'):>7}")
    print("-" * len(hdr))
    print("* = not re-run: a tighter tol follows the same trajectory, so it ends at the same step limit or stall")


def time_to_accuracy(rows, scene, methods, thresholds=(1e-3, 1e-6)):
    """Per method: the fastest run whose P* error is below each threshold and whose contact set is exact."""
    out = {}
    for label, _ in methods:
        rs = [r for r in rows if r["scene"] == scene and r["method"] == label and r["dp_rel"] is not None]
        entry = {}
        for th in thresholds:
            ok = [r for r in rs if r["dp_rel"] <= th]
            entry[f"dp<{th:g}"] = min(ok, key=lambda r: r["seconds"]) if ok else None
        exact = [r for r in rs if r["contacts_diff"] == 0]
        entry["contacts exact"] = min(exact, key=lambda r: r["seconds"]) if exact else None
        own = [r for r in rs if r.get("self_dp_rel") is not None and r["self_dp_rel"] <= thresholds[-1]
               and r["tol"] > r["self_ref_tol"]]
        entry[f"self dp<{thresholds[-1]:g}"] = min(own, key=lambda r: r["seconds"]) if own else None
        out[label] = entry
    return out


def print_time_to_accuracy(tta, scene):
    print()
    print(f"Time to accuracy, scene '{scene}': fastest run (s, at tol) reaching the criterion; '-' = none")
    keys = list(next(iter(tta.values())).keys())
    hdr = f"{'method':>20} " + " ".join(f"{k:>22}" for k in keys)
    print(hdr)
    print("-" * len(hdr))
    for label, entry in tta.items():
        cells = []
        for k in keys:
            r = entry[k]
            cells.append(f"{r['seconds']:>8.3f} s @ {r['tol']:.0e}" if r else "-")
        print(f"{label:>20} " + " ".join(f"{c:>22}" for c in cells))
    print("-" * len(hdr))


def print_sweep(rows, title, xname):
    print()
    print(title)
    hdr = (f"{'scene':>8} {xname:>10} {'dt/t0':>6} {'check':>6} {'outcome':>11} {'steps':>7} {'time s':>8} "
           f"{'|dP*|/P*':>9} {'d cont.':>8}")
    print(hdr)
    print("-" * len(hdr))
    for r in rows:
        out = short(r["outcome"] if r["outcome"] != "ok" else r["reason"])
        print(f"{r['scene']:>8} {r['x']:>10.3g} {r.get('dt_t0', r['x']):>6.3f} {('yes' if r['check_dt'] else 'no'):>6} {out:>11} "
              f"{e(r['steps'], 'd'):>7} {r['seconds']:>8.3f} {e(r.get('dp_rel')):>9} {e(r.get('contacts_diff'), 'd'):>8}")
    print("-" * len(hdr))


# --- main -------------------------------------------------------------------------------------------

def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="smoke version: N=300, 3 tolerances, short sweeps")
    ap.add_argument("--n", type=int, default=None)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--repeats", type=int, default=None, help="timing repeats (default 3; quick 1)")
    ap.add_argument("--max-steps", type=int, default=None, help="step limit per relaxation (default 100000)")
    ap.add_argument("--out", type=Path, default=OUT)
    ap.add_argument("--chart-only", type=Path, default=None, metavar="JSON",
                    help="redraw the chart from a JSON this script wrote, without running anything")
    a = ap.parse_args(argv)
    if a.chart_only:
        d = json.loads(a.chart_only.read_text())
        ms = METHODS_QUICK if d["quick"] else METHODS_FULL
        chart(d["relaxations"], d["fire_dt_sweep"], d["damped_dt_sweep"], ms, list(d["scenes"]), d["bounds"],
              d["params"]["max_steps"], a.chart_only.with_suffix(".png"))
        print(f"wrote {a.chart_only.with_suffix('.png')}")
        return 0
    quick = a.quick
    n = a.n or (300 if quick else 2000)
    repeats = a.repeats or (1 if quick else 3)
    max_steps = a.max_steps or (30_000 if quick else 100_000)
    tols = [1e-2, 1e-4, 1e-6] if quick else [10.0 ** -k for k in range(2, 9)]
    methods = METHODS_QUICK if quick else METHODS_FULL
    fire_dts = [0.2, 0.5, 0.9, 1.2] if quick else [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0, 1.1, 1.2]
    damped_fracs = [0.5, 0.95, 1.05] if quick else [0.25, 0.5, 0.75, 0.9, 0.95, 0.99, 1.01, 1.05, 1.2]
    a.out.mkdir(parents=True, exist_ok=True)

    print("== jamkit speed-vs-accuracy benchmark" + (" (--quick)" if quick else ""))
    machine0 = _machine.print_machine()
    t = time.perf_counter()
    for _label, kw in METHODS_QUICK:  # load the numba functions before any timing
        relax(squeeze_to(loose(40, 0), 0.9), tol=1e-4, kernel=KERNEL, **kw)
    print(f"warm-up: {time.perf_counter() - t:.1f} s")
    scenes, info = build_scenes(n, a.seed)
    for name, i in info.items():
        print(f"scene {name}: {i['description']}: rho_V = {i['rho_v']:.5f} (built in {i['build_seconds']:.1f} s)")

    refs, rows, bounds = {}, [], {}
    for name, p in scenes.items():
        t0 = p.time_unit
        om = omega_max(p)
        om_g = omega_max(p, exact=False)
        bounds[name] = {"omega_max": om * t0, "bound_t0": 2.0 / (om * t0), "gershgorin_bound_t0": 2.0 / (om_g * t0)}
        print(f"scene {name}: omega_max = {om * t0:.4f} / t0 -> stable bound 2/omega_max = {2 / (om * t0):.4f} t0 "
              f"(Gershgorin {2 / (om_g * t0):.4f} t0)")
        q, rep, outcome, med, times = timed_relax(p, dict(method="fire"), REF_TOL, 10 * max_steps, 1)
        refs[name] = make_ref(q)
        rows.append(record(name, "REF fire", REF_TOL, q, rep, outcome, med, times, refs[name]))
        print(f"  reference fire tol {REF_TOL:g}: {rep.steps} steps, {med:.2f} s, residual {rep.residual:.2e} "
              f"({rep.reason}), P* = {refs[name]['p_star']:.6e}, {len(refs[name]['keys'])} contacts")
        q, rep, outcome, med, times = timed_relax(p, dict(method="lbfgs"), REF_TOL, 10 * max_steps, 1)
        r = record(name, "REF lbfgs", REF_TOL, q, rep, outcome, med, times, refs[name])
        rows.append(r)
        print(f"  lbfgs tol {REF_TOL:g} vs reference: {e(r['steps'], 'd')} it, {med:.2f} s, residual {e(r['residual'])} "
              f"({r['reason']}), |dP*|/P* = {e(r['dp_rel'])}, contacts differing {e(r['contacts_diff'], 'd')}, "
              f"max|dx| = {e(r['dx_max'])}")

    for name, p in scenes.items():
        for label, kw in methods:
            finals = []
            for tol in tols:
                prev = rows[-1] if finals else None
                if prev is not None and prev["outcome"] != "ok" and not prev["outcome"].startswith("unstable"):
                    # A run to a tighter tol follows the same deterministic trajectory and has to pass the
                    # looser criterion first: it ends at the same step limit (or stall) in the same state.
                    rows.append(dict(prev, tol=tol, reused_from_tol=prev.get("reused_from_tol", prev["tol"])))
                    finals.append(finals[-1])
                    continue
                q, rep, outcome, med, times = timed_relax(p, kw, tol, max_steps, repeats)
                rows.append(record(name, label, tol, q, rep, outcome, med, times, refs[name]))
                finals.append(q)
            # Self-convergence: against the same method at the tightest tolerance it reached.
            mine = rows[-len(tols):]
            ok = [k for k, r in enumerate(mine) if r["outcome"] == "ok" and finals[k] is not None]
            own = make_ref(finals[ok[-1]]) if ok else None
            for r, q in zip(mine, finals):
                r.update(errors(q, own, prefix="self_"), self_ref_tol=mine[ok[-1]]["tol"] if ok else None)
            last = rows[-1]
            print(f"  {name:>8} {label:>20}: tol {tols[-1]:.0e} in {last['seconds']:.2f} s, {last['outcome']} "
                  f"[load {os.getloadavg()[0]:.2f}]", flush=True)

    fire_rows, damped_rows = [], []
    for name, p in scenes.items():
        for dtm in fire_dts:
            for check in (True, False):
                q, rep, outcome, med, times = timed_relax(p, dict(method="fire", dt_max=dtm, check_dt=check), 1e-6,
                                                          max_steps, 1)
                fire_rows.append(record(name, "fire", 1e-6, q, rep, outcome, med, times, refs[name], x=dtm,
                                        check_dt=check, bound_t0=bounds[name]["bound_t0"]))
        bound = bounds[name]["bound_t0"]
        for f in damped_fracs:
            dt = f * bound
            q, rep, outcome, med, times = timed_relax(
                p, dict(method="damped", damping="local", damping_strength=0.7, dt_max=dt, check_dt=False), 1e-6,
                max_steps, 1)
            damped_rows.append(record(name, "damped local 0.7", 1e-6, q, rep, outcome, med, times, refs[name], x=f,
                                      dt_t0=dt, check_dt=False, bound_t0=bound,
                                      precheck="raises" if f >= 1.0 else "passes"))
        print(f"  {name}: dt sweeps done [load {os.getloadavg()[0]:.2f}]", flush=True)

    # ---- tables
    for name in scenes:
        print_accuracy_table(rows, name, info)
    tta = {name: time_to_accuracy(rows, name, methods) for name in scenes}
    for name in scenes:
        print_time_to_accuracy(tta[name], name)
    print_sweep(fire_rows, "FIRE dt_max sweep (tol 1e-6; check = pre-run 2/omega_max check; bounds: "
                + ", ".join(f"{k} {v['bound_t0']:.3f} t0" for k, v in bounds.items()) + ")", "dt_max/t0")
    print_sweep(damped_rows, "Damped (Cundall 0.7) time step around the bound, no pre-check (tol 1e-6); x = dt / (2/omega_max)",
                "dt/bound")
    machine1 = _machine.machine_info()
    print(f"\nload at the end: {' '.join(f'{x:.2f}' for x in machine1['load_average'])}")

    data = {"benchmark": "speed_vs_accuracy", "quick": quick, "machine_start": machine0, "machine_end": machine1,
            "params": {"n": n, "seed": a.seed, "kernel": KERNEL, "repeats": repeats, "max_steps": max_steps,
                       "tols": tols, "reference": f"fire tol {REF_TOL:g}"},
            "scenes": info, "bounds": bounds, "relaxations": rows, "fire_dt_sweep": fire_rows,
            "damped_dt_sweep": damped_rows,
            "time_to_accuracy": {s: {m: {k: (None if r is None else {"seconds": r["seconds"], "tol": r["tol"]})
                                         for k, r in ent.items()} for m, ent in v.items()} for s, v in tta.items()}}
    stem = "speed_vs_accuracy_quick" if quick else "speed_vs_accuracy"
    (a.out / f"{stem}.json").write_text(json.dumps(data, indent=1, allow_nan=True))
    chart(rows, fire_rows, damped_rows, methods, list(scenes), bounds, max_steps, a.out / f"{stem}.png")
    print(f"wrote {a.out / (stem + '.json')} and {a.out / (stem + '.png')}")
    return 0


def chart(rows, fire_rows, damped_rows, methods, scene_names, bounds, max_steps, path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 4, figsize=(21, 9))
    colors = plt.get_cmap("tab10").colors
    floor = 1e-16
    panels = [(scene_names[0], "dp_rel", "|P* - P*_ref| / P*_ref", f"'{scene_names[0]}': P* error vs FIRE 1e-10 reference"),
              (scene_names[1], "dp_rel", "|P* - P*_ref| / P*_ref", f"'{scene_names[1]}': P* error vs FIRE 1e-10 reference"),
              (None, "self_dp_rel", "|P* - P*(own tightest tol)| / P*", "self-convergence (o: dense, s: nearjam)"),
              (None, "contacts_frac", "contacts differing / reference contacts", "contact-set error (o: dense, s: nearjam)")]
    for col, (scene, key, ylabel, title) in enumerate(panels):
        ax = axes[0, col]
        for k, (label, _) in enumerate(methods):
            for s_i, scene_ in enumerate(scene_names if scene is None else [scene]):
                rs = [r for r in rows if r["scene"] == scene_ and r["method"] == label and r.get(key) is not None]
                if not rs:
                    continue
                ax.loglog([r["seconds"] for r in rs], [max(r[key], floor) for r in rs],
                          "o-" if scene_ == scene_names[0] else "s--", color=colors[k % 10], ms=4, lw=1,
                          label=label if s_i == 0 else None)
                for r in rs:
                    if r["outcome"] != "ok":
                        ax.plot(r["seconds"], max(r[key], floor), "x", color="k", ms=7)
        ax.set_xlabel("wall time (s, median)")
        ax.set_ylabel(ylabel)
        ax.set_title(title + "\n(points: tol 1e-2 ... 1e-8; x = step limit / stalled)", fontsize=9)
        ax.grid(True, which="both", alpha=0.3)
        if col == 0:
            ax.legend(fontsize=7)
        if key == "contacts_frac":
            ax.set_ylim(bottom=1e-5)
    for col, (rs_all, xlabel) in enumerate([(fire_rows, "FIRE dt_max (t0)"), (damped_rows, "damped dt / (2/omega_max)")]):
        ax = axes[1, col]
        for s_i, scene in enumerate(scene_names):
            rs = [r for r in rs_all if r["scene"] == scene and not r["check_dt"]]
            ok = [r for r in rs if r["outcome"] == "ok"]
            ax.semilogy([r["x"] for r in ok], [r["steps"] for r in ok], "o-", color=colors[s_i], label=f"{scene}")
            for r in rs:
                if r["outcome"] == "ok":
                    continue
                unstable = r["outcome"].startswith("unstable")
                ax.semilogy(r["x"], 1.5 * max_steps if unstable else max_steps, "X" if unstable else "v",
                            color=colors[s_i], ms=10, mec="k")
            if col == 0:
                ax.axvline(bounds[scene]["bound_t0"], color=colors[s_i], ls=":", lw=1)
        if col == 1:
            ax.axvline(1.0, color="k", ls=":", lw=1)
        ax.axhline(max_steps, color="0.6", lw=0.8)
        ax.set_xlabel(xlabel)
        ax.set_ylabel("steps to tol 1e-6")
        ax.set_title(("FIRE, no pre-check" if col == 0 else "damped (local 0.7), no pre-check")
                     + ": X = unstable (drawn at 1.5 x limit),\nv = step limit; dotted: 2/omega_max", fontsize=9)
        ax.legend(fontsize=8)
        ax.grid(True, which="both", alpha=0.3)
    ax = axes[1, 2]
    for s_i, scene in enumerate(scene_names):
        rs = [r for r in fire_rows if r["scene"] == scene and not r["check_dt"] and r["outcome"] == "ok"]
        ax.plot([r["x"] for r in rs], [r["seconds"] for r in rs], "o-", color=colors[s_i], label=scene)
    ax.set_xlabel("FIRE dt_max (t0)")
    ax.set_ylabel("wall time to tol 1e-6 (s)")
    ax.set_yscale("log")
    ax.set_title("FIRE dt_max: wall time (converged runs)", fontsize=9)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    ax = axes[1, 3]
    labels = [label for label, _ in methods]
    for s_i, scene in enumerate(scene_names):
        per = []
        for label in labels:
            rs = [r for r in rows if r["scene"] == scene and r["method"] == label and r["steps"]]
            per.append(statistics.median([1e6 * r["seconds"] / r["steps"] for r in rs]) if rs else 0.0)
        y = np.arange(len(labels)) + (0.2 if s_i else -0.2)
        ax.barh(y, per, height=0.4, color=colors[s_i], label=scene)
    ax.set_yticks(np.arange(len(labels)), labels, fontsize=8)
    ax.set_xlabel("median wall time per step / iteration (us)")
    ax.set_title("cost per step (numba kernel)", fontsize=9)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


if __name__ == "__main__":
    raise SystemExit(main())
