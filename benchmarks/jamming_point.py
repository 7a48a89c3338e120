"""Benchmark: what the jamming point costs next to the compression, and whether it is the run's own.

For each friction coefficient mu and seed, one ``jamkit compress`` run (circular container, the run's
defaults: d rho_V = 0.005, FIRE, numba) from rho_V = 0.70 to 0.90, exactly as

    jamkit compress --n 1000 --mu MU --seed S --rho-start 0.70 --rho-end 0.90 --out DIR

(:func:`jamkit.runs.run_compression` with the same RunParams). Printed per run: rho_VC (the bracketed
midpoint) with its bracket, the extrapolation of P*(rho_V) -> 0 through the jammed trial states, Z_C
(rattlers included) and without rattlers, the number of trial relaxations, the compression time and
the jamming-search time, and two checks of "the run's own": rho_VC inside the run's bracket (last
unjammed, first jammed state of states.csv) and no jammed state with Delta rho_V <= 0.

    nice python benchmarks/jamming_point.py                        # mu in {0, 0.1, 0.5, 1, 10}, seed 1
    nice python benchmarks/jamming_point.py --seeds 1 2 3 --n 1000
    nice python benchmarks/jamming_point.py --quick                # N = 200, for a smoke check

Writes ``benchmarks/out/jamming_point.json``.

Results (N = 1000, seeds 1-3, commit fd27114, load 5-8 on 2 cores: times are noisy)
-------
=====  ==============  ===========  ==========  ==============  =================  ================
mu     rho_VC (+-)     extrap.      Z_C         compression s   jamming search s   search / compr.
=====  ==============  ===========  ==========  ==============  =================  ================
0      0.8289-0.8303   0.8253-0.8301  3.61-3.68   5.4-7.5         5.5-6.1            0.74-1.13
0.1    0.8102-0.8130   0.8101-0.8131  3.15-3.23   6.4-9.5         1.9-3.0            0.20-0.45
0.5    0.7808-0.7833   0.7806-0.7834  2.58-2.68   6.1-8.8         2.5-7.5            0.39-1.23
1      0.7673-0.7719   0.7661-0.7707  2.51-2.57   4.7-6.1         5.0-11.9           1.07-2.16
10     0.7538-0.7588   (one point)  2.55-2.68   5.1-20.2        6.2-9.7            0.31-1.88
=====  ==============  ===========  ==========  ==============  =================  ================

Half-widths 1.6e-4 (4 halvings of 0.005) to 2.5e-3 (mu = 10: the first trial already creeps past its
step limit, so the bracket stays the run's own). Every rho_VC lies in its run's bracket and every jammed
state has Delta rho_V > 0 (smallest 1.1e-3). On main (bisection plus the 1e-4 walk) mu = 10 took 340 s
of search after ~8 s of compression (issue 9). With the bisection alone but no cap (6 halvings, commit
9835bb2) mu = 10 seed 3 still took 102 s of search after 12 s of compression: 6 unjammed trials of
58k-193k FIRE steps each (a frictional packing just below jamming creeps), search/compression 0.4-9.6.
"""

from __future__ import annotations

import os

for _name in ("OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "OMP_NUM_THREADS"):
    os.environ[_name] = "1"  # before numpy is imported

import argparse  # noqa: E402
import json  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
import numpy as np  # noqa: E402
from _machine import OUT, print_machine  # noqa: E402

from jamkit.constants import ZERO_PRESSURE  # noqa: E402
from jamkit.runs import RunParams, read_states, run_compression  # noqa: E402


def one_run(n: int, mu: float, seed: int, rho_start: float, rho_end: float, d_rho: float) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        par = RunParams(n=n, mu=mu, seed=seed, rho_start=rho_start, rho_end=rho_end, d_rho=d_rho)
        t = time.perf_counter()
        res = run_compression(Path(tmp) / "run", par)
        total = time.perf_counter() - t
        s = read_states(Path(tmp) / "run")
    jam = res.jamming or {}
    jammed = s["p_star"] > ZERO_PRESSURE
    row = dict(n=n, mu=mu, seed=seed, total_seconds=total, **res.timings)
    if jammed.any() and jammed.argmax() > 0:
        k = int(jammed.argmax())
        row["run_bracket"] = [float(s["rho_v"][k - 1]), float(s["rho_v"][k])]
    row.update({k: jam.get(k) for k in ("rho_vc", "rho_vc_extrapolated", "z_c", "z_c_no_rattlers", "p_star",
                                        "bracket", "n_relaxations", "n_unconverged", "kind")})
    row["min_delta_jammed"] = float(np.min(s["delta_rho_v"][jammed])) if jammed.any() else None
    return row


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=1000)
    ap.add_argument("--mus", type=float, nargs="+", default=[0.0, 0.1, 0.5, 1.0, 10.0])
    ap.add_argument("--seeds", type=int, nargs="+", default=[1])
    ap.add_argument("--rho-start", type=float, default=0.70)
    ap.add_argument("--rho-end", type=float, default=0.90)
    ap.add_argument("--d-rho", type=float, default=0.005)
    ap.add_argument("--quick", action="store_true", help="N = 200: a smoke check of the script")
    args = ap.parse_args()
    if args.quick:
        args.n = 200
    print_machine()
    rows = []
    head = (f"{'mu':>5} {'seed':>4} {'rho_VC':>9} {'+-':>7} {'extrap':>9} {'Z_C':>6} {'Z_C nr':>6} {'trials':>6} "
            f"{'compr s':>8} {'jam s':>7} {'jam/compr':>9} {'in run bracket':>14} {'min dRho(P>0)':>13}")
    print(head, flush=True)
    for mu in args.mus:
        for seed in args.seeds:
            r = one_run(args.n, mu, seed, args.rho_start, args.rho_end, args.d_rho)
            rows.append(r)
            if r.get("rho_vc") is None:
                print(f"{mu:5g} {seed:4d}  no jamming point in this range "
                      f"(compression {r.get('compression_seconds', 0):.1f} s)", flush=True)
                continue
            lo, hi = r["bracket"]
            rb = r.get("run_bracket")
            inside = rb is not None and rb[0] <= r["rho_vc"] <= rb[1]
            ex = r["rho_vc_extrapolated"]
            jam_s = r.get("jamming_seconds", 0.0)
            comp_s = r.get("compression_seconds", float("nan"))
            print(f"{mu:5g} {seed:4d} {r['rho_vc']:9.5f} {0.5 * (hi - lo):7.1e} "
                  f"{ex if ex is not None else float('nan'):9.5f} {r['z_c']:6.3f} {r['z_c_no_rattlers']:6.3f} "
                  f"{r['n_relaxations']:6d} {comp_s:8.1f} {jam_s:7.1f} {jam_s / comp_s:9.2f} "
                  f"{str(inside):>14} {r['min_delta_jammed']:13.2e}", flush=True)
    out = OUT
    out.mkdir(parents=True, exist_ok=True)
    (out / "jamming_point.json").write_text(json.dumps(rows, indent=1))
    print(f"[json] {out / 'jamming_point.json'}")


if __name__ == "__main__":
    main()
