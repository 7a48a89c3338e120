"""Measurement: is the pressure-targeted jamming packing of a periodic box isostatic on every seed?

For each seed: N bidisperse frictionless disks placed at rho_V = 0.4, squeezed affinely to 0.80 and
relaxed (a run's default start), then :func:`jamkit.protocols.jam_at_pressure` (P* = 1e-7 within a
factor 2). Printed per seed: phi_J (the packing's rho_V) and the extrapolation P* -> 0, P*, N' (non-
rattlers), the non-rattler Z and the isostatic value 4 - 2/N' (a rigid periodic packing of N' disks
needs N_c >= 2 (N' - 1) + 1 contacts), the excess N_c - (2N' - 1), the number of disk pairs among
non-rattlers that overlap (u > 0) but fall below the contact cut CONTACT_OVERLAP, the same counts after
re-relaxing at tol = 1e-8 (with ``--force-floor`` F the re-relaxation's absolute floor is F instead of
1e-11 K_n d_S: is the floor what stops it short?), the trials and the seconds.

    nice python benchmarks/periodic_isostatic.py                  # N = 1024, seeds 0-11
    nice python benchmarks/periodic_isostatic.py --n 256 --seeds 4
    nice python benchmarks/periodic_isostatic.py --force-floor 1e-15   # is the floor the cause?

Results (N = 1024, branch jamming at cc5cf94, relaxation as on main: FIRE, absolute force floor 1e-11)
-------
* P* = 1e-7 (default target), seeds 0-11: 0 of 12 at least isostatic; N_c - (2N' - 1) = -1 .. -9,
  N' = 954-974, 0-3 overlapping non-rattler pairs below the 1e-9 cut; re-relaxing at tol 1e-8 changes
  nothing, also with the floor lowered to 1e-16 (seeds 0-3). phi_J = 0.8395-0.8443.
* P* = 1e-6 (``--p-target 1e-6``), seeds 0-11: 11 of 12 isostatic or above (excess 0, 1, 0, 0, 1, 2,
  1, 1, 0, 0, -2, 0); phi_J = 0.8411 +- 0.0015 (sd).
* P* = 1e-5, seeds 0-2: excess 2, 5, 7 (as expected above jamming).
So at P* -> 1e-7 the counts are not yet sound with the present relaxation (it stops at the absolute
force floor, a relative residual ~1e-4 there); see issue 9 item 3 (relative thresholds, CG/Newton
finish).
"""

from __future__ import annotations

import os

for _name in ("OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "OMP_NUM_THREADS"):
    os.environ[_name] = "1"  # before numpy is imported

import argparse  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
import numpy as np  # noqa: E402
from _machine import print_machine  # noqa: E402

from jamkit.constants import CONTACT_OVERLAP  # noqa: E402
from jamkit.measure import contacts, rattlers  # noqa: E402
from jamkit.neighbors import verlet_pairs  # noqa: E402
from jamkit.protocols import jam_at_pressure, squeeze_to  # noqa: E402
from jamkit.relax import relax  # noqa: E402
from jamkit.scenarios import loose  # noqa: E402


def counts(p) -> dict:
    c = contacts(p)
    rat = rattlers(p, c)
    n_prime = p.n - int(rat.sum())
    keep = ~rat[c.pairs[:, 0]] & ~rat[c.pairs[:, 1]]
    nc = int(keep.sum())
    pairs = verlet_pairs(p.positions, p.radii, p.boundary, 0.01)
    d = np.linalg.norm(p.boundary.displacement(p.positions[pairs[:, 1]] - p.positions[pairs[:, 0]]), axis=1)
    u = p.radii[pairs[:, 0]] + p.radii[pairs[:, 1]] - d
    nr = ~rat[pairs[:, 0]] & ~rat[pairs[:, 1]]
    below_cut = int(np.sum(nr & (u > 0) & (u <= CONTACT_OVERLAP)))
    return dict(n_prime=n_prime, z=2 * nc / n_prime, z_iso=4 - 2 / n_prime, excess=nc - (2 * n_prime - 1),
                below_cut=below_cut)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=1024)
    ap.add_argument("--seeds", type=int, default=12)
    ap.add_argument("--p-target", type=float, default=1e-7)
    ap.add_argument("--force-floor", type=float, default=None,
                    help="diagnosis: the re-relaxation (tol 1e-8) uses this force floor (K_n d_S)")
    args = ap.parse_args()
    import jamkit.constants

    floor = jamkit.constants.FORCE_FLOOR
    if args.force_floor is not None:
        print(f"the re-relaxation uses FORCE_FLOOR = {args.force_floor:g} K_n d_S instead of {floor:g}")
    print_machine()
    print(f"{'seed':>4} {'phi_J':>9} {'extrap':>9} {'P*':>8} {'N_prime':>7} {'Z_nr':>7} {'4-2/Np':>7} {'excess':>6} "
          f"{'u<cut':>5} | {'Z_nr re':>7} {'excess':>6} {'u<cut':>5} {'trials':>6} {'s':>6}", flush=True)
    n_iso = 0
    for seed in range(args.seeds):
        t = time.perf_counter()
        start, _ = relax(squeeze_to(loose(args.n, seed, boundary="periodic"), 0.80))
        jp = jam_at_pressure(start, args.p_target, d_rho=0.005)
        a = counts(jp.packing)
        jamkit.constants.FORCE_FLOOR = floor if args.force_floor is None else args.force_floor  # read at call time
        b = counts(relax(jp.packing, tol=1e-8, on_limit="flag")[0])
        jamkit.constants.FORCE_FLOOR = floor
        n_iso += a["excess"] >= 0 and b["excess"] >= 0
        ex = jp.rho_vc_extrapolated if jp.rho_vc_extrapolated is not None else float("nan")
        print(f"{seed:4d} {jp.rho_vc:9.6f} {ex:9.6f} {jp.p_star:8.2e} {a['n_prime']:7d} {a['z']:7.4f} "
              f"{a['z_iso']:7.4f} "
              f"{a['excess']:6d} {a['below_cut']:5d} | {b['z']:7.4f} {b['excess']:6d} {b['below_cut']:5d} "
              f"{jp.n_relaxations:6d} {time.perf_counter() - t:6.1f}", flush=True)
    print(f"at least isostatic (excess >= 0) before and after re-relaxing: {n_iso} of {args.seeds} seeds")


if __name__ == "__main__":
    main()
