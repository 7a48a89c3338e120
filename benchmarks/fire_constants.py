"""FIRE's constants at one N: do the values tuned at N = 2000 (issue 13) still hold where FIRE's steps grow
with N (issue 27)?

A chain of ``--states`` 0.1 % shrinks of ``scale.py``'s cached start (rho_V = 0.85, seed 0, ``--mu``),
each relaxed to the default tolerance by ``jamkit.relax`` with FIRE's default constants and then with one
constant changed at a time (``jamkit.relax.variants.VARIANTS["fire"]`` replaced in this process only; jamkit
is not modified), every variant from the same starts (the chain goes on from the default's result). Steps
are exact and deterministic; wall seconds are for orientation (measure idle).

    python benchmarks/fire_constants.py                       # N = 20000, 3 states (~1.5 min)
    python benchmarks/fire_constants.py --n 2000 --states 5
    python benchmarks/fire_constants.py --n 2000 --mu 0.5 --states 16   # frictional (FIRE's cap 0.5 t0)

Writes ``benchmarks/out/fire_constants.json`` and ``benchmarks/out/fire_constants.png``.
"""

from __future__ import annotations

import os

for _name in ("OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "OMP_NUM_THREADS"):
    os.environ[_name] = "1"  # before numpy is imported: threaded BLAS on 2 shared cores is much slower

import argparse  # noqa: E402
import dataclasses  # noqa: E402
import json  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
import _machine  # noqa: E402
from _machine import OUT  # noqa: E402

import jamkit  # noqa: E402
from jamkit.protocols import scale_container  # noqa: E402
from jamkit.relax import variants  # noqa: E402

#: One change each against jamkit's constants (n_min 5, f_inc 1.1, f_dec 0.5, alpha0 0.1, f_alpha 0.99).
CHANGES = (("n_min", 10), ("n_min", 2), ("f_alpha", 0.995), ("f_alpha", 0.98), ("alpha0", 0.05),
           ("alpha0", 0.2), ("f_dec", 0.7), ("f_inc", 1.2), ("f_inc", 1.5))


def chain(n: int, mu: float, states: int) -> list:
    """The starts of ``states`` consecutive shrinks (each relaxed with the default constants)."""
    import scale  # its cached start (built there if missing)

    starts, p = [], scale.start_packing(n, mu, 0)
    for _ in range(states):
        starts.append(scale_container(p, scale.SHRINK))
        p, _ = jamkit.relax(starts[-1])
    return starts


def run(starts: list, change: tuple | None) -> dict:
    """Steps per state and wall seconds with FIRE's constants changed by ``change`` (None: the default)."""
    default = variants.VARIANTS["fire"]
    if change is not None:
        variants.VARIANTS["fire"] = dataclasses.replace(default, **{change[0]: change[1]})
    try:
        steps, wall = [], 0.0
        for s in starts:
            t = time.perf_counter()
            _, rep = jamkit.relax(s)
            wall += time.perf_counter() - t
            steps.append(rep.steps)
    finally:
        variants.VARIANTS["fire"] = default
    return {"change": "default" if change is None else f"{change[0]} = {change[1]:g}", "steps": steps,
            "wall_s": wall}


def chart(rows: list[dict], path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    base = sum(rows[0]["steps"])
    fig, ax = plt.subplots(figsize=(6.4, 3.8))
    names = [r["change"] for r in rows]
    ax.barh(names, [sum(r["steps"]) / base for r in rows], color=["0.4"] + ["C0"] * (len(rows) - 1))
    ax.axvline(1.0, color="k", lw=0.8)
    ax.invert_yaxis()
    ax.set_xlabel("FIRE steps over the chain / the default's")
    ax.set_title("FIRE's constants, one changed at a time")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=20000)
    ap.add_argument("--states", type=int, default=3)
    ap.add_argument("--mu", type=float, default=0.0)
    a = ap.parse_args()
    if a.n < 2 or a.states < 1 or not a.mu >= 0:
        ap.error("--n must be at least 2, --states at least 1 and --mu at least 0.")
    OUT.mkdir(parents=True, exist_ok=True)
    info = _machine.print_machine()
    starts = chain(a.n, a.mu, a.states)
    rows = [run(starts, None)] + [run(starts, c) for c in CHANGES]
    base = sum(rows[0]["steps"])
    print(f"\nN = {a.n}, mu = {a.mu:g}, {a.states} shrinks of 0.1 %\n")
    print("| FIRE constants | steps per state | steps, all states | / default | wall s |")
    print("|---|---|---:|---:|---:|")
    for r in rows:
        print(f"| {r['change']} | {', '.join(map(str, r['steps']))} | {sum(r['steps'])} | "
              f"{sum(r['steps']) / base:.2f} | {r['wall_s']:.2f} |")
    end = _machine.machine_info()["load_average"]
    print(f"load at the end: {end}")
    (OUT / "fire_constants.json").write_text(json.dumps({"machine": info, "load_average_end": end, "n": a.n, "mu": a.mu,
                                                         "rows": rows}, indent=1))
    chart(rows, OUT / "fire_constants.png")
    print(f"wrote {OUT / 'fire_constants.json'} and {OUT / 'fire_constants.png'}")


if __name__ == "__main__":
    main()
