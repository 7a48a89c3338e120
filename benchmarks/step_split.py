"""Where FIRE's steps go in a 0.1 % shrink: until the contact set settles, and the tail after it (issue 27, item 1).

For chains of 0.1 % wall-radius shrinks (positions kept, mu = 0, circle container: the paper's
protocol) from ``scale.py``'s cached static start at rho_V = 0.85, each state relaxed by the default
FIRE (Newton finish included, tol 1e-6), this splits FIRE's steps per state into

(a) the steps until the contact set (disk pairs with overlap > 0, and disks touching the wall) stops
    changing for good: the first step k_c after which it equals the final state's at every later step;
(b) the tail after k_c, in which FIRE solves a problem that is linear up to the overlaps' curvature,

and sets the Krylov floor of the state's linearised shrink (:func:`jamkit.relax.floor.krylov_floor`,
mass metric; up to ``--floor-max-n``, 5000 by default: at N = 20000 it takes minutes per state, and
``step_floor.py --sizes 20000 --links 2`` has it for the same two states) beside them: the fewest force evaluations a force-only method needs on the linear model,
which bounds the tail from below if the tail were the whole linear problem; and the force ratio
max |F| / fbar at k_c (where a Newton finish, whose model is the fixed contact set, could start).

How k_c is found, from outside the relaxation (jamkit/relax is not touched): FIRE is deterministic, so
``relax(begin, max_steps=k, on_limit="flag")`` stops on the same trajectory after exactly k steps; the
contact set there is compared with the final one at ``--grid`` evenly spaced k, then bisected inside
the last interval where it differed down to 1 % of the steps (a change that reverts inside that interval
and comes back is not seen). Cost ~ (grid / 2 + log2(100 / grid)) relaxations per state.

    python benchmarks/step_split.py                         # N = 2000 (6 states), 5000 (4), 20000 (2)
    python benchmarks/step_split.py --smoke                 # N = 200, 2 states (the test's size)
    python benchmarks/step_split.py --sizes 2000 --states 8

Writes ``benchmarks/out/step_split.json`` and ``benchmarks/out/step_split.png``.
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
import scale  # noqa: E402
from scipy.spatial import cKDTree  # noqa: E402

import jamkit  # noqa: E402
from jamkit.protocols import scale_container  # noqa: E402
from jamkit.relax.floor import krylov_floor  # noqa: E402

OUT = _machine.OUT
STATES = {2000: 6, 5000: 4, 20000: 2}  # states per N by default: N = 20000 costs minutes per state here
GRID = {20000: 4}  # fewer probes where each costs seconds (default: --grid)
RESOLUTION = 0.01  # k_c is bisected to this fraction of the state's steps


def contact_set(p) -> frozenset:
    """The contacts of packing ``p``: disk pairs (i, j), i < j, with r_i + r_j - |x_j - x_i| > 0, and
    wall contacts (i, -1) (a circle container: no periodic images)."""
    pos, radii = p.positions, p.radii
    tree = cKDTree(pos)
    cand = tree.query_pairs(2.0 * float(radii.max()), output_type="ndarray")
    i, j = cand[:, 0], cand[:, 1]
    touching = radii[i] + radii[j] - np.hypot(*(pos[j] - pos[i]).T) > 0
    pairs = {(int(a), int(b)) for a, b in zip(i[touching], j[touching])}
    wall = p.boundary.wall_contacts(pos, radii)
    return frozenset(pairs | {(int(k), -1) for k in wall.index})


def settle_step(begin, final_contacts: frozenset, total: int, grid: int) -> tuple[int, int]:
    """k_c (see the module docstring) and the number of probe relaxations it took."""
    probes = 0

    def same(k: int) -> bool:
        nonlocal probes
        probes += 1
        q, rep = jamkit.relax(begin, max_steps=k, on_limit="flag")
        if rep.converged:  # stopped early: k reached the end (the Newton finish can end before k)
            return True
        assert rep.steps == k, (rep.steps, k)
        return contact_set(q) == final_contacts

    if total <= 1:
        return 0, probes
    ks = sorted({max(1, round(total * g / grid)) for g in range(1, grid)})
    lo = 0  # the last probed k where the contact set differed (0: the start, taken as different)
    for k in ks:
        if not same(k):
            lo = k
    hi = next((k for k in ks if k > lo), total)  # the contact set is final here and at every probe after
    while hi - lo > max(1, RESOLUTION * total):
        mid = (lo + hi) // 2
        if same(mid):
            hi = mid
        else:
            lo = mid
    return hi, probes


def chain(n: int, states: int, grid: int, floor_max_n: int) -> list[dict]:
    p = scale.start_packing(n, 0.0, 0)
    rows = []
    for k in range(states):
        begin = scale_container(p, scale.SHRINK)
        t = time.perf_counter()
        q, rep = jamkit.relax(begin)
        relax_s = time.perf_counter() - t
        t = time.perf_counter()
        kc, probes = settle_step(begin, contact_set(q), rep.steps, grid)
        probe_s = time.perf_counter() - t
        at_settle = jamkit.relax(begin, max_steps=max(kc, 1), on_limit="flag")[1].residual if kc < rep.steps else None
        t = time.perf_counter()
        floor = krylov_floor(begin, q) if n <= floor_max_n else None
        floor_s = time.perf_counter() - t
        row = dict(n=n, state=k + 1, steps=rep.steps, newton_iterations=rep.newton_iterations,
                   settle=kc, tail=rep.steps - kc, ratio_at_settle=at_settle,
                   floor=floor.steps if floor else None,
                   n_contacts=len(contact_set(q)),
                   relax_s=relax_s, probes=probes, probe_s=probe_s, floor_s=floor_s)
        rows.append(row)
        print(f"  N={n} state {k + 1}: {rep.steps} FIRE steps ({rep.newton_iterations} Newton) = "
              f"{kc} until the contacts settle (max |F| / fbar there "
              f"{'-' if at_settle is None else f'{at_settle:.1e}'}) + {rep.steps - kc} tail; floor "
              f"{floor.steps if floor else 'not computed'}  "
              f"[relax {relax_s:.2f} s, {probes} probes {probe_s:.1f} s, floor {floor_s:.1f} s]", flush=True)
        p = q
    return rows


def _stats(vals: list[float]) -> str:
    return (f"{statistics.median(vals):>7.0f} {statistics.fmean(vals):>7.0f} "
            f"{min(vals):>6.0f}-{max(vals):<6.0f}")


def table(rows: list[dict], sizes: list[int]) -> list[dict]:
    head = (f"{'N':>6} {'states':>6} | {'steps: median':>13} {'mean':>7} {'range':>13} | "
            f"{'settle: median':>14} {'mean':>7} {'range':>13} | {'tail: median':>12} {'mean':>7} {'range':>13} | "
            f"{'floor: median':>13} {'mean':>7} {'range':>13} | {'tail/steps':>10} {'tail/floor':>10} {'ratio at settle':>15}")
    print(head)
    print("-" * len(head))
    summary = []
    for n in sizes:
        rs = [r for r in rows if r["n"] == n]
        tail_frac = statistics.median(r["tail"] / r["steps"] for r in rs)
        with_floor = [r["tail"] / r["floor"] for r in rs if r["floor"]]
        tail_floor = statistics.median(with_floor) if with_floor else float("nan")
        ratios = [r["ratio_at_settle"] for r in rs if r["ratio_at_settle"] is not None]
        ratio_settle = statistics.median(ratios) if ratios else float("nan")
        print(f"{n:>6} {len(rs):>6} | {_stats([r['steps'] for r in rs]):>35} | "
              f"{_stats([r['settle'] for r in rs]):>36} | {_stats([r['tail'] for r in rs]):>34} | "
              f"{_stats([r['floor'] for r in rs if r['floor']]) if with_floor else '-':>35} | {tail_frac:>10.2f} {tail_floor:>10.2f} "
              f"{ratio_settle:>15.1e}")
        summary.append(dict(n=n, states=len(rs), **{
            f"{key}_{f.__name__}": f([r[key] for r in rs if r[key] is not None])
            for key in ("steps", "settle", "tail", "floor") for f in (statistics.median, statistics.fmean, min, max)
            if any(r[key] is not None for r in rs)},
            tail_over_steps_median=tail_frac, tail_over_floor_median=tail_floor,
            ratio_at_settle_median=ratio_settle))
    return summary


def chart(rows: list[dict], sizes: list[int], path: Path) -> None:
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7.0, 4.2))
    x, ticks, labels = 0.0, [], []
    for n in sizes:
        rs = [r for r in rows if r["n"] == n]
        xs = x + np.arange(len(rs))
        ax.bar(xs, [r["settle"] for r in rs], color="tab:orange", label="until the contacts settle" if n == sizes[0] else None)
        ax.bar(xs, [r["tail"] for r in rs], bottom=[r["settle"] for r in rs], color="tab:blue",
               label="tail (contacts fixed)" if n == sizes[0] else None)
        ax.plot(xs, [r["floor"] or np.nan for r in rs], "k_", ms=14, mew=2,
                label="Krylov floor (linear model)" if n == sizes[0] else None)
        ticks.append(x + (len(rs) - 1) / 2)
        labels.append(f"N = {n}")
        x += len(rs) + 1.5
    ax.set_xticks(ticks, labels)
    ax.set_yscale("log")
    ax.set_ylabel("FIRE steps per 0.1 % shrink (one bar per state)")
    ax.set_title("Where FIRE's steps go (mu = 0, circle, rho_V from 0.85, tol 1e-6)", fontsize=9)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=sorted(STATES))
    ap.add_argument("--states", type=int, default=None, help="states per N (default: 6, 4, 3 at 2000, 5000, 20000)")
    ap.add_argument("--grid", type=int, default=8, help="evenly spaced probes per state before the bisection")
    ap.add_argument("--smoke", action="store_true", help="N = 200, 2 states, a grid of 4 (seconds)")
    ap.add_argument("--floor-max-n", type=int, default=5000,
                    help="compute the floor up to this N (at 20000 it takes minutes per state: step_floor.py has it)")
    a = ap.parse_args()
    if a.smoke:
        a.sizes, a.states, a.grid = [200], 2, 4
    info = _machine.print_machine()
    print(f"0.1 % shrinks from rho_V {scale.RHO_V}, mu = 0, circle, default FIRE to tol 1e-6; times move with "
          f"the machine's other load (its load average above), step counts are exact", flush=True)
    jamkit.relax(scale_container(scale.start_packing(a.sizes[0], 0.0, 0), scale.SHRINK), max_steps=20,
                 on_limit="flag")  # load the compiled kernels first
    rows = []
    for n in a.sizes:
        rows += chain(n, a.states or STATES.get(n, 3), GRID.get(n, a.grid), a.floor_max_n)
    print()
    summary = table(rows, a.sizes)
    OUT.mkdir(parents=True, exist_ok=True)
    (OUT / "step_split.json").write_text(json.dumps(dict(machine=info, rho_v=scale.RHO_V, shrink=scale.SHRINK,
                                                         rows=rows, summary=summary), indent=1))
    chart(rows, a.sizes, OUT / "step_split.png")
    print(f"wrote {OUT / 'step_split.json'} and {OUT / 'step_split.png'}")


if __name__ == "__main__":
    main()
