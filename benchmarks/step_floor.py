"""FIRE's steps per 0.1 % shrink against the Krylov floor of any force-only method (issue 13, item 1).

Issue 13 asks for <= 200 FIRE steps per 0.1 % shrink at N = 2000, mu = 0. This benchmark measures how
far below FIRE any method can go that moves the disks only along the forces it has evaluated
(:mod:`jamkit.relax.floor`): on the linear model of each shrink (the Hessian H at the static state
reached, the start displaced from it as the shrink left it), the fewest force evaluations after which
the stopping rule max |F| / fbar <= 1e-6 can hold, in the mass metric (methods scaled by M^-1) and in
the identity metric (methods moving along F). It also prints the Chebyshev estimate of that floor from
the spectrum, (sqrt(kappa) / 2) ln(2 r_0 / target), and the cost of one Newton factorisation (the
step that leaves the Krylov space) in FIRE steps, and FIRE's steps on the same problem made linear (the
start moved towards the static state until no contact changes, LINEAR_EPS = 1e-3 of the way out, with
the tolerance scaled alike): FIRE's own distance from the floor, apart from the contact changes.

With ``--mu`` the chains are frictional and the linear model is the sticking stiffness K of each static
state (:func:`jamkit.relax.floor.sticking_stiffness`: no contact slides; x, y and the turned arc r theta
per disk), the floor GMRES's (K is not symmetric: the springs turn with their contacts); sqrt(kappa) and
the Chebyshev estimate are those of K's symmetric part, the "Newton step" one sparse LU of K with a solve
(no frictional Newton finish exists to time), and the linear-regime FIRE run is skipped (the start's
springs, not only its positions, differ from the static state's).

The states: chains of successive 0.1 % wall-radius shrinks (positions kept) from ``scale.py``'s cached
static start at rho_V = 0.85 for each N (or ``scenarios.dense`` at the densities ``--rho``), each link relaxed by the default FIRE (the same links as
``scale.py``'s jamkit rows).

    python benchmarks/step_floor.py                          # N = 500, 2000, 5000; 4 links each (~2 min)
    python benchmarks/step_floor.py --sizes 2000 --links 8
    python benchmarks/step_floor.py --sizes 2000 --rho 0.85 1.0 1.2 1.6 --links 3   # floor vs density
    python benchmarks/step_floor.py --mu 0.5 --sizes 2000 5000 --links 6      # with friction (~1 min)

Writes ``benchmarks/out/step_floor.json`` and ``benchmarks/out/step_floor.png`` (``step_floor_mu0.5.*``
with ``--mu 0.5``).
"""

from __future__ import annotations

import os

for _name in ("OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "OMP_NUM_THREADS"):
    os.environ[_name] = "1"  # before numpy is imported: threaded BLAS on 2 shared cores is much slower

import argparse  # noqa: E402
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
from scipy.sparse.linalg import eigsh, splu  # noqa: E402

import jamkit  # noqa: E402
from jamkit import scenarios  # noqa: E402
from jamkit.io import load_packing, save_packing  # noqa: E402
from jamkit.newton import elastic_hessian, newton_direction  # noqa: E402
from jamkit.protocols import scale_container  # noqa: E402
from jamkit.relax.floor import krylov_floor, linear_operator  # noqa: E402
from jamkit.system import System  # noqa: E402

OUT = _machine.OUT
GOAL = 200  # issue 13: median FIRE steps per 0.1 % shrink at N = 2000, mu = 0
TOL = 1e-6  # the default stopping rule, max |F| / fbar
LINEAR_EPS = 1e-3  # the shrink's displacement scaled by this: the same problem, linear


def spectrum(static) -> tuple[float, float]:
    """lambda_min (the smallest eigenvalue above the zero modes) and lambda_max of M^-1/2 H M^-1/2 on the
    rigid network (rattlers removed), units K_n / m_S; with friction, of the symmetric part of K's."""
    A = linear_operator(static)[0]
    A = (0.5 * (A + A.T)).tocsc()
    v0 = np.random.default_rng(0).standard_normal(A.shape[0])
    lmax = float(eigsh(A, k=1, which="LA", return_eigenvectors=False, tol=1e-8, v0=v0)[0])
    # Shift-invert just below 0: the zero modes (rigid rotation in the wall, translations in a box) first.
    low = np.sort(eigsh(A, k=6, sigma=-1e-9 * lmax, which="LM", return_eigenvectors=False, v0=v0))
    return float(low[low > 1e-8 * lmax][0]), lmax


def factor_seconds(static) -> float:
    """CPU seconds of one Newton step at ``static`` (Hessian assembly, factorisation, solve); with friction
    one sparse LU of the sticking stiffness on the rigid network and a solve (assembly not counted)."""
    s = System(static, "numpy")
    force, _ = s.forces()
    if static.law.frictional:
        K, live = linear_operator(static, metric="identity")
        K = K.tocsc()
        t = time.process_time()
        splu(K, permc_spec="MMD_AT_PLUS_A").solve(force.ravel()[live])
        return time.process_time() - t
    t = time.process_time()
    newton_direction(elastic_hessian(s)[0], force)
    return time.process_time() - t


def start(n: int, rho: float, mu: float):
    """The static start at ``rho``: scale.py's cached one at its RHO_V, else scenarios.dense (cached too)."""
    if rho == scale.RHO_V:
        return scale.start_packing(n, mu, 0)
    f = OUT / f"step_floor_start_n{n}_rho{rho:g}{f'_mu{mu:g}' if mu else ''}.npz"
    if not f.exists():
        OUT.mkdir(parents=True, exist_ok=True)
        save_packing(scenarios.dense(n, rho, seed=0, mu=mu), f)
    return load_packing(f)


def chain(n: int, rho: float, links: int, mu: float) -> list[dict]:
    p = start(n, rho, mu)
    rows = []
    for k in range(links):
        begin = scale_container(p, scale.SHRINK)
        t = time.process_time()
        q, rep = jamkit.relax(begin)
        fire_cpu = time.process_time() - t
        # The same problem made linear: the shrink's displacement from the static state scaled by
        # LINEAR_EPS (no contact opens or closes), the tolerance scaled with it (the same reduction),
        # so the floor is the same and FIRE's steps show its own distance from it.
        lin = None
        if not mu:
            near = begin.replace(positions=q.positions + LINEAR_EPS * (begin.positions - q.positions))
            _, lin = jamkit.relax(near, tol=TOL * LINEAR_EPS, on_limit="flag")
        t = time.process_time()
        mass = krylov_floor(begin, q)
        ident = krylov_floor(begin, q, metric="identity")
        floor_cpu = time.process_time() - t
        lmin, lmax = spectrum(q)
        sqrt_kappa = math.sqrt(lmax / lmin)
        cheb = 0.5 * sqrt_kappa * math.log(2.0 * mass.residuals[0] / mass.target)
        per_step = fire_cpu / max(rep.steps, 1)
        newton = factor_seconds(q)
        row = dict(n=n, rho_v=rho, mu=mu, link=k + 1, fire_steps=rep.steps, newton_iterations=rep.newton_iterations,
                   fire_linear_steps=lin.steps if lin is not None and lin.converged else None,
                   fire_cpu_s=fire_cpu, floor_mass=mass.steps, floor_identity=ident.steps,
                   n_live=mass.n_live, r0_over_target=float(mass.residuals[0] / mass.target),
                   sqrt_kappa=sqrt_kappa, chebyshev=cheb, newton_step_s=newton,
                   newton_in_fire_steps=newton / per_step, floor_cpu_s=floor_cpu)
        rows.append(row)
        linear = "-" if lin is None else f"{lin.steps}{'' if lin.converged else ' (unconverged)'}"
        print(f"  N={n} rho_V={rho:g} mu={mu:g} link {k + 1}: FIRE {rep.steps} steps ({rep.newton_iterations} "
              f"Newton), linear regime {linear}, floor "
              f"{mass.steps} (mass) / {ident.steps} (identity), sqrt(kappa) {sqrt_kappa:.0f}, "
              f"Chebyshev {cheb:.0f}; one Newton step {newton * 1e3:.1f} ms = "
              f"{newton / per_step:.0f} FIRE steps  [floor {floor_cpu:.1f} s]", flush=True)
        p = q
    return rows


def _median(rows, key):
    vals = [r[key] for r in rows if r[key] is not None]
    return statistics.median(vals) if vals else None


def chart(rows: list[dict], path: Path) -> None:
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(5.2, 4.2))
    for n, rho in sorted({(r["n"], r["rho_v"]) for r in rows}):
        rs = [r for r in rows if r["n"] == n and r["rho_v"] == rho and r["floor_mass"]]
        ax.loglog([r["floor_mass"] for r in rs], [r["fire_steps"] for r in rs], "o",
                  label=f"N = {n}, rho_V = {rho:g}" + (f", mu = {rs[0]['mu']:g}" if rs and rs[0]["mu"] else ""))
    lo, hi = 50, 3 * max(r["fire_steps"] for r in rows)
    ax.plot([lo, hi], [lo, hi], "k-", lw=0.8, label="FIRE = floor")
    if not any(r["mu"] for r in rows):  # issue 13's goal was frictionless
        ax.axhline(GOAL, color="tab:red", ls="--", lw=0.8, label=f"issue 13 goal ({GOAL} steps)")
        ax.axvline(GOAL, color="tab:red", ls="--", lw=0.8)
    ax.set_xlabel("Krylov floor of the linear model (mass metric), steps")
    ax.set_ylabel("FIRE steps per 0.1 % shrink")
    ax.set_title("Below the diagonal: out of reach of force-only methods (linear model)", fontsize=9)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[500, 2000, 5000])
    ap.add_argument("--links", type=int, default=4, help="successive 0.1 % shrinks per N")
    ap.add_argument("--rho", type=float, nargs="+", default=[scale.RHO_V],
                    help=f"densities of the starts (default {scale.RHO_V}, scale.py's; others are built)")
    ap.add_argument("--mu", type=float, default=0.0, help="friction coefficient of the chains (default 0)")
    a = ap.parse_args()
    if not (math.isfinite(a.mu) and a.mu >= 0):
        ap.error(f"--mu must be a finite number >= 0, got {a.mu}")
    info = _machine.print_machine()
    print(f"0.1 % shrinks at rho_V {', '.join(f'{r:g}' for r in a.rho)}, mu = {a.mu:g}, FIRE to tol 1e-6, "
          f"{a.links} links per N and rho_V", flush=True)
    jamkit.relax(scale_container(scale.start_packing(a.sizes[0], a.mu, 0), scale.SHRINK), max_steps=20,
                 on_limit="flag")  # load the compiled kernels before anything is timed
    rows = []
    for n in a.sizes:
        for rho in a.rho:
            rows += chain(n, rho, a.links, a.mu)
    print()
    head = (f"{'N':>6} {'rho_V':>5} {'links':>5} {'FIRE steps':>10} {'linear':>6} {'floor mass':>10} {'floor id':>8} {'FIRE/floor':>10} "
            f"{'sqrt(kappa)':>11} {'Chebyshev':>9} {'Newton step = FIRE steps':>24}")
    print("medians over the links:")
    print(head)
    print("-" * len(head))
    summary = []
    for n, rho in [(n, rho) for n in a.sizes for rho in a.rho]:
        rs = [r for r in rows if r["n"] == n and r["rho_v"] == rho]
        ratio = [r["fire_steps"] / r["floor_mass"] for r in rs if r["floor_mass"]]
        srow = dict(n=n, rho_v=rho, links=len(rs), fire_steps=_median(rs, "fire_steps"),
                    fire_linear_steps=_median(rs, "fire_linear_steps"), floor_mass=_median(rs, "floor_mass"),
                    floor_identity=_median(rs, "floor_identity"),
                    fire_over_floor=statistics.median(ratio) if ratio else None,
                    sqrt_kappa=_median(rs, "sqrt_kappa"), chebyshev=_median(rs, "chebyshev"),
                    newton_in_fire_steps=_median(rs, "newton_in_fire_steps"))
        summary.append(srow)
        fmt = lambda v, w, f="{:.0f}": (f.format(v) if v is not None else "-").rjust(w)  # noqa: E731
        print(f"{n:>6} {rho:>5g} {len(rs):>5} {fmt(srow['fire_steps'], 10)} {fmt(srow['fire_linear_steps'], 6)} "
              f"{fmt(srow['floor_mass'], 10)} "
              f"{fmt(srow['floor_identity'], 8)} {fmt(srow['fire_over_floor'], 10, '{:.2f}')} "
              f"{fmt(srow['sqrt_kappa'], 11)} {fmt(srow['chebyshev'], 9)} {fmt(srow['newton_in_fire_steps'], 24)}")
    at_rho = [s for s in summary if s["rho_v"] == a.rho[0]]
    if len(at_rho) >= 2 and all(s["floor_mass"] for s in at_rho):
        ns = np.log([s["n"] for s in at_rho])
        for key in ("fire_steps", "floor_mass"):
            slope = np.polyfit(ns, np.log([s[key] for s in at_rho]), 1)[0]
            print(f"growth with N of the median {key} at rho_V {a.rho[0]:g}: N^{slope:.2f}")
    at_goal = [s for s in summary if s["n"] == 2000 and s["rho_v"] == scale.RHO_V and s["floor_mass"]]
    if at_goal and not a.mu:
        verdict = "below" if at_goal[0]["floor_mass"] > GOAL else "not below"
        print(f"N = 2000: the goal of {GOAL} steps is {verdict} the floor of the linearised problem "
              f"({at_goal[0]['floor_mass']:.0f} steps, mass metric).")
    OUT.mkdir(parents=True, exist_ok=True)
    stem = "step_floor" + (f"_mu{a.mu:g}" if a.mu else "")
    (OUT / f"{stem}.json").write_text(json.dumps(dict(machine=info, rho_v=a.rho, mu=a.mu, shrink=scale.SHRINK,
                                                      goal=GOAL, rows=rows, summary=summary), indent=1))
    chart(rows, OUT / f"{stem}.png")
    print(f"wrote {OUT / f'{stem}.json'} and {OUT / f'{stem}.png'}")


if __name__ == "__main__":
    main()
