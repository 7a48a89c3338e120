"""A/B timing of a FIRE step: this worktree's jamkit against the one of a git revision, interleaved.

Issue 22 rewrote FIRE as one driver over a kernel's step segment; this checks it did not get slower. The
scene: ``scenarios.dense(N, 0.86, seed=0, mu=mu)`` shrunk by 0.1 % (``scale_container(p, 0.999)``), saved
once, then relaxed by ``jamkit.relax(q, kernel="numba", tol=1e-14, max_steps=STEPS, on_limit="flag")``
(tol unreachable: every run takes exactly STEPS steps, rebuilds and stability bounds included; Newton
never comes before its 3000 steps). Each round runs the old tree and the new one in fresh interpreters (each
tree with its own numba cache, compiled from empty by its first run), alternating which goes first, each timing ``--repeats`` relaxations after an untimed one that compiles;
the script prints the CPU-time medians in ns per step, their ratio new / old, and checks both trees took
the same steps to the same final positions (the golden-run promise: bytes unchanged).

    python benchmarks/fire_ab.py --against a31aec0 [--n 2000] [--mu 0 0.5] [--rounds 5]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

WORKER = r"""
import hashlib, json, sys, time
import jamkit
q = jamkit.load_packing(sys.argv[1])
steps, repeats = int(sys.argv[2]), int(sys.argv[3])
jamkit.relax(q, kernel="numba", tol=1e-14, max_steps=steps, on_limit="flag")  # compile, warm
times = []
for _ in range(repeats):
    t = time.process_time()
    r, rep = jamkit.relax(q, kernel="numba", tol=1e-14, max_steps=steps, on_limit="flag")
    times.append(time.process_time() - t)
print(json.dumps({"times": times, "steps": rep.steps, "digest": hashlib.sha256(r.positions.tobytes()).hexdigest()}))
"""


def _tree(rev: str, into: Path) -> Path:
    """The jamkit sources of ``rev`` unpacked into ``into`` (git archive)."""
    archive = subprocess.run(["git", "-C", str(ROOT), "archive", rev, "jamkit"], check=True, capture_output=True)
    subprocess.run(["tar", "-x", "-C", str(into)], input=archive.stdout, check=True)
    return into


def _run(tree: Path, cache: Path, packing: Path, steps: int, repeats: int) -> dict:
    # Each tree compiles into a numba cache of its own, from empty, in its first run: the frictional
    # kernel's FMA contraction can fuse differently depending on what the process compiled before it
    # (measured: the same source gives other last bits with a warm in-tree cache), so both trees must
    # compile in the same context for their bytes to be comparable.
    env = dict(os.environ, PYTHONPATH=str(tree), OPENBLAS_NUM_THREADS="1", MKL_NUM_THREADS="1",
               OMP_NUM_THREADS="1", NUMBA_CACHE_DIR=str(cache))
    out = subprocess.run([sys.executable, "-c", WORKER, str(packing), str(steps), str(repeats)], env=env,
                         check=True, capture_output=True, text=True, cwd=str(tree))
    return json.loads(out.stdout.strip().splitlines()[-1])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--against", required=True, help="git revision of the old jamkit")
    ap.add_argument("--n", type=int, default=2000)
    ap.add_argument("--mu", type=float, nargs="+", default=[0.0, 0.5])
    ap.add_argument("--steps", type=int, default=1500)
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--repeats", type=int, default=3)
    a = ap.parse_args(argv)
    sys.path.insert(0, str(ROOT))
    import jamkit
    from jamkit import scenarios
    from jamkit.protocols import scale_container

    sys.path.insert(0, str(Path(__file__).resolve().parent))
    import _machine

    _machine.print_machine()
    print(f"\n{'N':>6} {'mu':>4} {'steps':>6} {'old ns/step':>12} {'new ns/step':>12} {'new/old':>8} same")
    bad = 0
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        (tmp / "old").mkdir()
        old = _tree(a.against, tmp / "old")
        for mu in a.mu:
            packing = tmp / f"start-{mu}.npz"
            jamkit.save_packing(scale_container(scenarios.dense(a.n, 0.86, seed=0, mu=mu), 0.999), packing)
            runs = {"old": [], "new": []}
            for k in range(a.rounds):
                for side in (("old", "new") if k % 2 == 0 else ("new", "old")):
                    tree = old if side == "old" else ROOT
                    runs[side].append(_run(tree, tmp / f"numba-{side}", packing, a.steps, a.repeats))
            med = {side: statistics.median(t for r in rs for t in r["times"]) for side, rs in runs.items()}
            steps = runs["new"][0]["steps"]
            same = all(r["steps"] == steps and r["digest"] == runs["new"][0]["digest"]
                       for rs in runs.values() for r in rs)
            bad += not same
            ns = {side: 1e9 * m / steps for side, m in med.items()}
            print(f"{a.n:>6} {mu:>4g} {steps:>6} {ns['old']:>12.0f} {ns['new']:>12.0f} "
                  f"{ns['new'] / ns['old']:>8.3f} {'yes' if same else 'NO'}")
    return 1 if bad else 0


if __name__ == "__main__":
    raise SystemExit(main())
