"""Steps per quasi-static state with and without a predictor (issue 13, item 1).

A chain of successive 0.1 % wall-radius shrinks (R -> 0.999 R, positions kept: the non-affine step) from
a static packing ``scenarios.dense(N, rho_V, seed, mu)``, each relaxed by FIRE to tol = 1e-6. The chain
is walked with the plain relaxation; every link is also relaxed from the *same* shrunk state after each
predictor (jamkit.predict), so the comparison is paired: same start, same target minimum. Links are
called plastic when more than 3 % of the disk-disk contacts open or close (as in kernels.py).

Reported per predictor: median FIRE steps over elastic and over plastic links, median seconds (predictor
plus relaxation, CPU time of this process), the fraction of predictions accepted, and the largest
distance between the static state reached with and without the predictor (max over disks, units d_S).

    python benchmarks/predictor.py                    # N = 2000, mu = 0 and 0.5, 3 seeds x 6 links
    python benchmarks/predictor.py --n 500 --seeds 1 --links 3   # a quick look

Writes ``benchmarks/out/predictor.json``.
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
from jamkit import predict, scenarios  # noqa: E402

OUT = _machine.OUT
TOL = 1e-6
SHRINK = 0.999
REARRANGED = 0.03


def _network_change(a, b) -> float:
    ca = set(map(tuple, jamkit.contacts(a).pairs.tolist()))
    cb = set(map(tuple, jamkit.contacts(b).pairs.tolist()))
    return len(ca ^ cb) / max(len(ca), 1)


def _timed_relax(start, make):
    c0 = time.process_time()
    pred = make(start) if make else None
    begin = pred.packing if pred else start
    c1 = time.process_time()
    q, rep = jamkit.relax(begin, tol=TOL)
    c2 = time.process_time()
    return q, rep, pred, c1 - c0, c2 - c1


def chain(n, mu, rho, seeds, links):
    rows = []
    for seed in seeds:
        q = scenarios.dense(n, rho_v=rho, seed=seed, mu=mu, tol=TOL)
        prev_disp = None
        for link in range(links):
            start = q.replace(boundary=q.boundary.scaled(SHRINK))
            makers = {"none": None}
            if mu == 0:
                makers["linear"] = predict.predict_linear
            if prev_disp is not None:
                makers["extrapolate"] = lambda p, d=prev_disp: predict.predict_extrapolate(p, d)
            results = {}
            for name, make in makers.items():
                r, rep, pred, tp, tr = _timed_relax(start, make)
                results[name] = (r, rep, pred, tp, tr)
            base = results["none"][0]
            changed = _network_change(q, base)
            for name, (r, rep, pred, tp, tr) in results.items():
                d = base.boundary.displacement(r.positions - base.positions)
                rows.append(dict(seed=seed, link=link, predictor=name, steps=rep.steps, converged=rep.converged,
                                 predict_cpu=tp, relax_cpu=tr, accepted=bool(pred.accepted) if pred else None,
                                 plastic=changed > REARRANGED, contacts_changed=changed,
                                 max_distance_to_plain=float(np.hypot(d[:, 0], d[:, 1]).max())))
                print(f"  seed {seed} link {link} {name:<12} steps {rep.steps:>6}  predict {tp * 1e3:7.1f} ms  "
                      f"relax {tr * 1e3:7.1f} ms  plastic {changed > REARRANGED}  "
                      f"accepted {rows[-1]['accepted']}  |x - x_plain| {rows[-1]['max_distance_to_plain']:.2e}",
                      flush=True)
            prev_disp = base.positions - q.positions
            q = base
    return rows


def summarise(rows):
    out = {}
    for name in sorted({r["predictor"] for r in rows}):
        rs = [r for r in rows if r["predictor"] == name]
        el = [r["steps"] for r in rs if not r["plastic"]]
        pl = [r["steps"] for r in rs if r["plastic"]]
        out[name] = dict(
            runs=len(rs), median_steps=statistics.median(r["steps"] for r in rs),
            median_steps_elastic=statistics.median(el) if el else None, n_elastic=len(el),
            median_steps_plastic=statistics.median(pl) if pl else None, n_plastic=len(pl),
            median_cpu_seconds=statistics.median(r["predict_cpu"] + r["relax_cpu"] for r in rs),
            accepted=sum(1 for r in rs if r["accepted"]) if name != "none" else None,
            max_distance_to_plain=max(r["max_distance_to_plain"] for r in rs))
    return out


def paired(rows):
    """Per predictor and kind of link: median steps of the same links without and with it, the median
    of the per-link ratio, and median CPU seconds (prediction included) without and with it."""
    out = []
    for name in ("linear", "extrapolate"):
        for plastic in (False, True):
            mine = {(r["seed"], r["link"]): r for r in rows if r["predictor"] == name and r["plastic"] == plastic}
            if not mine:
                continue
            base = {(r["seed"], r["link"]): r for r in rows
                    if r["predictor"] == "none" and (r["seed"], r["link"]) in mine}
            keys = sorted(mine)
            cpu = lambda r: r["predict_cpu"] + r["relax_cpu"]  # noqa: E731
            out.append(dict(predictor=name, kind="plastic" if plastic else "elastic", links=len(keys),
                            steps_none=statistics.median(base[k]["steps"] for k in keys),
                            steps_with=statistics.median(mine[k]["steps"] for k in keys),
                            ratio=statistics.median(mine[k]["steps"] / base[k]["steps"] for k in keys),
                            cpu_none=statistics.median(cpu(base[k]) for k in keys),
                            cpu_with=statistics.median(cpu(mine[k]) for k in keys)))
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=2000)
    ap.add_argument("--rho", type=float, default=0.86)
    ap.add_argument("--mu", type=float, nargs="+", default=[0.0, 0.5])
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--links", type=int, default=6)
    a = ap.parse_args(argv)
    info = _machine.print_machine()
    res = dict(machine=info, n=a.n, rho=a.rho, results={})
    for mu in a.mu:
        print(f"N = {a.n}, mu = {mu:g}, rho_V = {a.rho}", flush=True)
        rows = chain(a.n, mu, a.rho, range(a.seeds), a.links)
        s = summarise(rows)
        res["results"][str(mu)] = dict(rows=rows, summary=s)
        print(f"\n{'mu':>4} {'predictor':<12} {'median':>7} {'elastic (n)':>13} {'plastic (n)':>13} "
              f"{'cpu s':>7} {'accepted':>9} {'max |dx|':>9}")
        for name, v in s.items():
            el = f"{v['median_steps_elastic']} ({v['n_elastic']})"
            pl = f"{v['median_steps_plastic']} ({v['n_plastic']})"
            print(f"{mu:>4g} {name:<12} {v['median_steps']:>7} {el:>13} {pl:>13} {v['median_cpu_seconds']:>7.3f} "
                  f"{str(v['accepted']):>9} {v['max_distance_to_plain']:>9.2e}")
        pr = paired(rows)
        res["results"][str(mu)]["paired"] = pr
        print(f"\npaired (same links): {'predictor':<12} {'kind':<8} {'links':>5} {'steps none':>10} "
              f"{'with':>6} {'ratio':>6} {'cpu s none':>10} {'with':>6}")
        for v in pr:
            print(f"{'':<21}{v['predictor']:<12} {v['kind']:<8} {v['links']:>5} {v['steps_none']:>10} "
                  f"{v['steps_with']:>6} {v['ratio']:>6.3f} {v['cpu_none']:>10.3f} {v['cpu_with']:>6.3f}")
        print(flush=True)
    OUT.mkdir(parents=True, exist_ok=True)
    (OUT / "predictor.json").write_text(json.dumps(res, indent=1, default=str))
    return 0


if __name__ == "__main__":
    sys.exit(main())
