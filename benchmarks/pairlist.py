"""Pair-list builders and disk order (issue 13, item 2): cKDTree vs the numba cell list, and the force
kernels' cost per contact with disks in their stored (random) order vs sorted along a Morton curve.

Scenes: ``protocols.squeeze_to(scenarios.loose(N, seed=0), rho_V = 0.86)`` (the affine squeeze of the
paper's random start; static relaxation is not needed to time a pair list or a kernel call), in a
circular wall and in a periodic box, N = 2000, 5000, 20000 (and 100000 with --big).

* *build*: ``jamkit.neighbors._kdtree_pairs`` (scipy cKDTree + filter + sort) against
  ``jamkit.cells.cell_pairs``; both must return the identical array (checked here too);
* *kernel*: numba ``frictionless_forces`` / ``frictional_forces`` (mu = 0.5, springs and dq random and
  small, as in kernels.py) per force-bearing contact, stored order vs Morton order (the disks permuted
  by the Z-order key of their cell of side 2 r_max + skin, the pair list rebuilt for that order).

Every time is the median over repeats of CPU time of this process (2 shared cores: other jobs steal
wall-clock time, not CPU time); the wall-clock medians are in the JSON.

    python benchmarks/pairlist.py            # N = 2000, 5000, 20000
    python benchmarks/pairlist.py --big      # also N = 100000
    python benchmarks/pairlist.py --relax    # also whole FIRE relaxations of a 0.1 % shrink, N = 2000, 5000

Writes ``benchmarks/out/pairlist.json``.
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
from jamkit.cells import cell_pairs, morton_order  # noqa: E402
from jamkit.constants import SKIN  # noqa: E402
from jamkit.kernels import kernel_params, numba_fast  # noqa: E402
from jamkit.neighbors import _kdtree_pairs, near_wall  # noqa: E402
from jamkit.protocols import squeeze_to  # noqa: E402

OUT = _machine.OUT


def _cpu(fn, batch, repeats):
    cpu, wall = [], []
    for _ in range(repeats):
        c0, w0 = time.process_time(), time.perf_counter()
        for _ in range(batch):
            fn()
        cpu.append((time.process_time() - c0) / batch)
        wall.append((time.perf_counter() - w0) / batch)
    return statistics.median(cpu), statistics.median(wall)


def _kernel_costs(p, pairs, repeats):
    g = np.random.default_rng(0)
    params = kernel_params(p)
    pos, radii, masses = p.positions, p.radii, p.masses
    vel = np.zeros((p.n, 3))
    near = near_wall(pos, radii, p.boundary, SKIN)
    fl = lambda: numba_fast.frictionless_forces(pos, None, radii, masses, pairs, params, near)  # noqa: E731
    fr_p = kernel_params(p.replace(law=jamkit.LinearContact(mu=0.5)))
    springs = g.normal(0.0, 1e-3, (pairs.shape[0], 2))
    walls = g.normal(0.0, 1e-3, (p.n, 2))
    dq = g.normal(0.0, 1e-5, (p.n, 3))
    fr = lambda: numba_fast.frictional_forces(pos, vel, dq, radii, masses, pairs, springs, walls, fr_p,  # noqa: E731
                                              near)
    ncont = fl()[1][2]
    fr()
    batch = max(2, int(2e6 / max(pairs.shape[0], 1)))
    out = {}
    for name, fn in (("frictionless", fl), ("frictional", fr)):
        c, w = _cpu(fn, batch, repeats)
        out[name] = dict(ns_per_contact=c / ncont * 1e9, ns_per_contact_wall=w / ncont * 1e9)
    out["contacts"] = int(ncont)
    return out


def bench(n, boundary, repeats):
    p = squeeze_to(scenarios.loose(n, seed=0, boundary=boundary), 0.86)
    pos, radii, bnd = p.positions, p.radii, p.boundary
    a = _kdtree_pairs(pos, radii, bnd, SKIN)
    b = cell_pairs(pos, radii, bnd, SKIN)
    same = b is not None and np.array_equal(a, b)
    batch = max(1, int(20000 / n))
    kd_c, kd_w = _cpu(lambda: _kdtree_pairs(pos, radii, bnd, SKIN), batch, repeats)
    ce_c, ce_w = _cpu(lambda: cell_pairs(pos, radii, bnd, SKIN), batch, repeats)
    stored = _kernel_costs(p, a, repeats)
    perm = morton_order(pos, 2.0 * float(radii.max()) + SKIN)
    q = p.replace(positions=pos[perm], radii=radii[perm])
    morton = _kernel_costs(q, cell_pairs(q.positions, q.radii, q.boundary, SKIN), repeats)
    return dict(n=n, boundary=boundary, pairs=int(a.shape[0]), identical=bool(same),
                kdtree_ms=kd_c * 1e3, kdtree_ms_wall=kd_w * 1e3, cells_ms=ce_c * 1e3, cells_ms_wall=ce_w * 1e3,
                kernel_stored=stored, kernel_morton=morton)


def bench_relax(n, repeats):
    """CPU seconds of FIRE relaxing a 0.1 % shrink of ``scenarios.dense(n, 0.86)`` with the System's pair
    lists from the cell list and from cKDTree (``jamkit.system.verlet_pairs`` swapped), alternating."""
    import jamkit.system as system_module

    q = scenarios.dense(n, 0.86, seed=0)
    start = q.replace(boundary=q.boundary.scaled(0.999))
    builders = {"cells": system_module.verlet_pairs, "cKDTree": _kdtree_pairs}
    t = {k: [] for k in builders}
    steps = rebuilds = None
    try:
        for _ in range(repeats):
            for name, fn in builders.items():
                system_module.verlet_pairs = fn
                c0 = time.process_time()
                _, rep = jamkit.relax(start, tol=1e-6)
                t[name].append(time.process_time() - c0)
                steps, rebuilds = rep.steps, rep.n_rebuilds
    finally:
        system_module.verlet_pairs = builders["cells"]
    return dict(n=n, steps=steps, rebuilds=rebuilds, **{f"{k}_s": statistics.median(v) for k, v in t.items()})


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--big", action="store_true", help="also N = 100000")
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--relax", action="store_true", help="also time whole relaxations, cells vs cKDTree")
    a = ap.parse_args(argv)
    info = _machine.print_machine()
    sizes = [2000, 5000, 20000] + ([100000] if a.big else [])
    rows = []
    print(f"{'N':>6} {'boundary':<9} {'pairs':>7} {'same':>5} {'cKDTree ms':>10} {'cells ms':>9} {'ratio':>6} "
          f"{'fl ns/c':>8} {'fl Morton':>9} {'fr ns/c':>8} {'fr Morton':>9}")
    for n in sizes:
        for boundary in ("circle", "periodic"):
            r = bench(n, boundary, a.repeats)
            rows.append(r)
            ks, km = r["kernel_stored"], r["kernel_morton"]
            print(f"{n:>6} {boundary:<9} {r['pairs']:>7} {str(r['identical']):>5} {r['kdtree_ms']:>10.2f} "
                  f"{r['cells_ms']:>9.2f} {r['kdtree_ms'] / r['cells_ms']:>6.1f} "
                  f"{ks['frictionless']['ns_per_contact']:>8.2f} {km['frictionless']['ns_per_contact']:>9.2f} "
                  f"{ks['frictional']['ns_per_contact']:>8.2f} {km['frictional']['ns_per_contact']:>9.2f}",
                  flush=True)
    relax_rows = []
    if a.relax:
        print(f"\n{'N':>6} {'steps':>6} {'rebuilds':>8} {'cells s':>8} {'cKDTree s':>9} {'ratio':>6}")
        for n in (2000, 5000):
            r = bench_relax(n, 3)
            relax_rows.append(r)
            print(f"{n:>6} {r['steps']:>6} {r['rebuilds']:>8} {r['cells_s']:>8.3f} {r['cKDTree_s']:>9.3f} "
                  f"{r['cKDTree_s'] / r['cells_s']:>6.2f}", flush=True)
    OUT.mkdir(parents=True, exist_ok=True)
    (OUT / "pairlist.json").write_text(json.dumps(dict(machine=info, rows=rows, relax=relax_rows), indent=1,
                                                  default=str))
    return 0


if __name__ == "__main__":
    sys.exit(main())
