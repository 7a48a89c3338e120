"""The paper run's fixed costs (issue 27), this worktree against a git revision: ``import jamkit`` and the
cell list's pair-list build.

* *import*: CPU seconds (user + system) of ``python -c "import jamkit"`` in fresh interpreters, this tree
  and the revision's (``git archive`` into a temporary directory) alternating, median of ``--imports``;
* *build*: ``jamkit.cells.cell_pairs`` against the revision's ``cells.py`` (loaded from git, uncached),
  in one process, on the same arrays, alternating batches; CPU-time medians per build and the ratio.
  Scenes: ``protocols.squeeze_to(scenarios.loose(N, seed=0), rho_V)`` in a circular wall at the paper
  run's densities (0.80 to 1.60) and in a periodic box; the two builders must return the identical array.

    python benchmarks/fixed_costs.py --against e7d35a6 [--n 2000] [--repeats 7] [--imports 5]
"""

from __future__ import annotations

import os

for _name in ("OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "OMP_NUM_THREADS"):
    os.environ[_name] = "1"  # before numpy is imported: threaded BLAS on 2 shared cores is much slower

import argparse  # noqa: E402
import resource  # noqa: E402
import statistics  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import tarfile  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
import types  # noqa: E402
from io import BytesIO  # noqa: E402
from pathlib import Path  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
import _machine  # noqa: E402
import numpy as np  # noqa: E402

from jamkit import scenarios  # noqa: E402
from jamkit.cells import cell_pairs  # noqa: E402
from jamkit.constants import SKIN  # noqa: E402
from jamkit.protocols import squeeze_to  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
SCENES = (("circle", 0.80), ("circle", 1.00), ("circle", 1.20), ("circle", 1.60), ("periodic", 1.00))


def _old_cells(rev: str):
    """The revision's jamkit/cells.py as a module (numba's cache off: the file has no home on disk)."""
    src = subprocess.run(["git", "-C", str(ROOT), "show", f"{rev}:jamkit/cells.py"], check=True,
                         capture_output=True, text=True).stdout
    src = src.replace("from .boundary import Boundary", "from jamkit.boundary import Boundary")
    mod = types.ModuleType(f"cells_{rev}")
    exec(compile(src.replace("cache=True", "cache=False"), mod.__name__, "exec"), mod.__dict__)
    return mod


def _children_cpu() -> float:
    use = resource.getrusage(resource.RUSAGE_CHILDREN)
    return use.ru_utime + use.ru_stime


def import_seconds(tree: Path) -> float:
    """CPU seconds of one ``import jamkit`` in a fresh interpreter with ``tree`` first on the path."""
    env = dict(os.environ, PYTHONPATH=str(tree))
    before = _children_cpu()
    subprocess.run([sys.executable, "-c", "import jamkit"], cwd=tree, env=env, check=True)
    return _children_cpu() - before


def compare_imports(rev: str, repeats: int) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        archive = subprocess.run(["git", "-C", str(ROOT), "archive", rev, "jamkit"], check=True,
                                 capture_output=True).stdout
        tarfile.open(fileobj=BytesIO(archive)).extractall(tmp, filter="data")
        times = {"old": [], "new": []}
        for _ in range(repeats):
            times["old"].append(import_seconds(Path(tmp)))
            times["new"].append(import_seconds(ROOT))
    old, new = statistics.median(times["old"]), statistics.median(times["new"])
    print(f"import jamkit, CPU s (median of {repeats}): {rev} {old:.3f}, this tree {new:.3f}, new/old {new / old:.2f}")


def _cpu_per_call(call, batch: int) -> float:
    t = time.process_time()
    for _ in range(batch):
        call()
    return (time.process_time() - t) / batch


def compare_builds(rev: str, n: int, repeats: int) -> None:
    old = _old_cells(rev)
    print(f"{'N':>6} {'boundary':<9} {'rho_V':>5} {'pairs':>6} {'old us':>8} {'new us':>8} {'new/old':>8}")
    for boundary, rho in SCENES:
        p = squeeze_to(scenarios.loose(n, seed=0, boundary=boundary), rho)
        args = (p.positions, p.radii, p.boundary, SKIN)
        want = old.cell_pairs(*args)
        got = cell_pairs(*args)
        assert np.array_equal(want, got), "the two builders disagree"
        t = {"old": [], "new": []}
        for _ in range(repeats):  # alternating batches: a burst of load hits both
            t["old"].append(_cpu_per_call(lambda: old.cell_pairs(*args), 50))
            t["new"].append(_cpu_per_call(lambda: cell_pairs(*args), 50))
        o, w = statistics.median(t["old"]) * 1e6, statistics.median(t["new"]) * 1e6
        print(f"{n:>6} {boundary:<9} {rho:>5.2f} {got.shape[0]:>6} {o:>8.0f} {w:>8.0f} {w / o:>8.2f}")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--against", required=True, help="git revision to compare with")
    ap.add_argument("--n", type=int, default=2000)
    ap.add_argument("--repeats", type=int, default=7, help="batches of 50 builds per builder and scene")
    ap.add_argument("--imports", type=int, default=5, help="fresh interpreters per tree")
    a = ap.parse_args(argv)
    _machine.print_machine()
    compare_imports(a.against, a.imports)
    compare_builds(a.against, a.n, a.repeats)
    return 0


if __name__ == "__main__":
    sys.exit(main())
