"""A/B timing of the numba force kernels: this worktree's ``numba_fast`` against the one of a git revision,
in one process, on the same arrays, alternating batches (ratios survive the shared machine's noise).

Scene as in kernels.py: ``scenarios.dense(N, 0.86, seed=0)``; frictional kernel with mu = 0.5, springs
and dq random and small (1e-3, 1e-5), undamped law (what FIRE calls), and once more with both dashpots
(xi = 0.3, velocities random, 1e-3: what the dynamics call). Prints CPU-time medians per force-bearing
contact, the ratio new / old and whether the two give the same bits, and checks they agree to 1e-12.

    python benchmarks/kernel_ab.py --against d4bb977 [--n 2000 5000]
"""

from __future__ import annotations

import os
import re

for _name in ("OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "OMP_NUM_THREADS"):
    os.environ[_name] = "1"  # before numpy is imported: threaded BLAS on 2 shared cores is much slower

import argparse  # noqa: E402
import inspect  # noqa: E402
import statistics  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
import types  # noqa: E402
from pathlib import Path  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
import _machine  # noqa: E402
import numpy as np  # noqa: E402

import jamkit  # noqa: E402
from jamkit import scenarios  # noqa: E402
from jamkit.kernels import KernelStats, kernel_params, numba_fast  # noqa: E402
from jamkit.system import System  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def _old_kernel(rev: str):
    src = subprocess.run(["git", "-C", str(ROOT), "show", f"{rev}:jamkit/kernels/numba_fast.py"],
                         check=True, capture_output=True, text=True).stdout
    # relative imports (``from . import``, ``from .layout import``) resolve against jamkit.kernels
    src = re.sub(r"^from \.(\w*) import", lambda m: f"from jamkit.kernels{'.' if m[1] else ''}{m[1]} import", src,
                 flags=re.M).replace("cache=True", "cache=False")
    mod = types.ModuleType(f"numba_fast_{rev}")
    exec(compile(src, mod.__name__, "exec"), mod.__dict__)
    return mod


def _near(kernel, s) -> tuple:
    """The system's near-wall list for a kernel that takes one (since the wall's Verlet list), else nothing:
    each kernel gets what its own callers pass it."""
    return (s.near_wall,) if "near" in inspect.signature(kernel.frictionless_forces).parameters else ()


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--against", required=True, help="git revision of the old kernel")
    ap.add_argument("--n", type=int, nargs="+", default=[2000])
    ap.add_argument("--repeats", type=int, default=15)
    a = ap.parse_args(argv)
    _machine.print_machine()
    old = _old_kernel(a.against)
    print(f"{'N':>6} {'kernel':<13} {'old ns/c':>9} {'new ns/c':>9} {'new/old':>8} same bits")
    for n in a.n:
        p = scenarios.dense(n, 0.86, seed=0)
        s = System(p)
        g = np.random.default_rng(0)
        fr = kernel_params(p.replace(law=jamkit.LinearContact(mu=0.5)))
        frd = kernel_params(p.replace(law=jamkit.LinearContact(mu=0.5, normal_damping=0.3, tangential_damping=0.3)))
        springs = g.normal(0.0, 1e-3, (s.pairs.shape[0], 2))
        walls = g.normal(0.0, 1e-3, (n, 2))
        dq = g.normal(0.0, 1e-5, (n, 3))
        vel = np.zeros((n, 3))
        vel_d = g.normal(0.0, 1e-3, (n, 3))
        calls = {
            "frictionless": lambda k: k.frictionless_forces(s.pos, None, s.radii, s.masses, s.pairs, s.params,
                                                            *_near(k, s)),
            "frictional": lambda k: k.frictional_forces(s.pos, vel, dq, s.radii, s.masses, s.pairs, springs, walls, fr,
                                                        *_near(k, s)),
            "fric-damped": lambda k: k.frictional_forces(s.pos, vel_d, dq, s.radii, s.masses, s.pairs, springs, walls,
                                                         frd, *_near(k, s)),
        }
        for name, call in calls.items():
            out_old, out_new = call(old), call(numba_fast)
            fo, fn = out_old[0], out_new[0]
            same = all(np.array_equal(a_, b_) for a_, b_ in zip(out_old[:-1], out_new[:-1])) and out_old[-1] == out_new[-1]
            stats = KernelStats._make(call(old)[-1])
            scale = stats.normal_force_sum / stats.n_contacts  # mean contact force: net forces of a static packing cancel to ~0
            diff = np.abs(fo - fn).max() / scale
            assert diff <= 1e-12, f"kernels disagree by {diff:.2e} of the mean contact force"
            ncont = KernelStats._make(call(numba_fast)[-1]).n_contacts
            batch = 200
            t = {"old": [], "new": []}
            for _ in range(a.repeats):
                for label, k in (("old", old), ("new", numba_fast)):
                    c0 = time.process_time()
                    for _ in range(batch):
                        call(k)
                    t[label].append((time.process_time() - c0) / batch / ncont * 1e9)
            mo, mn = statistics.median(t["old"]), statistics.median(t["new"])
            print(f"{n:>6} {name:<13} {mo:>9.2f} {mn:>9.2f} {mn / mo:>8.3f} {'yes' if same else 'no'}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
