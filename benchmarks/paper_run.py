"""The whole paper run, wall clock and CPU, this worktree against a git revision, interleaved (issue 27's goal:
<= 15 s at mu = 0).

The run: ``jamkit compress --n 2000 --rho-start 0.80 --rho-end 1.60 --d-rho 0.005`` (161 states, the
jamming point included), started as a user starts it, in a fresh interpreter, so imports, the start, the
compression, the bisection and the files all count. Each round runs the old tree and this one, alternating
which goes first; each tree has its own numba cache, warmed by one untimed run. Wall time is the child's
perf_counter span; CPU is its user + system time (``resource.RUSAGE_CHILDREN``), which counts every thread,
so CPU > wall means the second core worked. The phases are run.json's timings (start, compression, the
bisection's own seconds wherever it ran). The script checks both trees wrote the same states.csv and
packing digests (pass ``--allow-changed`` when the revision is known to change results, e.g. a frictional
kernel change at round-off).

    python benchmarks/paper_run.py --against e7d35a6 [--rounds 3] [--mu 0] [--n 2000]

Prints the machine, a table of medians, the ratios new / old, and writes benchmarks/out/paper_run.json and
paper_run.png.
"""

from __future__ import annotations

import os

os.environ.update({v: "1" for v in ("OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "OMP_NUM_THREADS")})

import argparse  # noqa: E402
import json  # noqa: E402
import resource  # noqa: E402
import statistics  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
import _machine  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def _tree(rev: str, into: Path) -> Path:
    """The jamkit sources of ``rev`` unpacked into ``into`` (git archive)."""
    archive = subprocess.run(["git", "-C", str(ROOT), "archive", rev, "jamkit"], check=True, capture_output=True)
    subprocess.run(["tar", "-x", "-C", str(into)], input=archive.stdout, check=True)
    return into


def _one(tree: Path, cache: Path, out: Path, args: list[str]) -> dict:
    """Run the paper run once with ``tree``'s jamkit into ``out``; its wall, CPU and phases (seconds)."""
    env = dict(os.environ, PYTHONPATH=str(tree), NUMBA_CACHE_DIR=str(cache))
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t = time.perf_counter()
    subprocess.run([sys.executable, "-m", "jamkit", "compress", *args, "--out", str(out), "--quiet"], env=env,
                   check=True, capture_output=True, cwd=str(tree))
    wall = time.perf_counter() - t
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    timings = json.loads((out / "run.json").read_text())["timings"]
    record = (out / "states.csv").read_bytes() + (out / "packings" / "SHA256SUMS").read_bytes()
    return {"wall": wall, "cpu": cpu, **{k: timings.get(f"{k}_seconds", 0.0) for k in ("start", "compression",
                                                                                         "jamming")},
            "record": hash(record)}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--against", required=True, help="git revision of the old jamkit")
    ap.add_argument("--n", type=int, default=2000)
    ap.add_argument("--mu", type=float, default=0.0)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--rho-end", type=float, default=1.60)
    ap.add_argument("--allow-changed", action="store_true", help="do not fail when the records differ")
    a = ap.parse_args(argv)
    args = ["--n", str(a.n), "--mu", str(a.mu), "--rho-start", "0.80", "--rho-end", str(a.rho_end),
            "--d-rho", "0.005"]
    _machine.print_machine()
    print("run: jamkit compress " + " ".join(args))
    runs: dict[str, list[dict]] = {"old": [], "new": []}
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        (tmp / "old").mkdir()
        trees = {"old": _tree(a.against, tmp / "old"), "new": ROOT}
        for side in ("old", "new"):  # compile each tree's kernels into its own cache, untimed
            _one(trees[side], tmp / f"numba-{side}", tmp / f"warm-{side}", args)
        for k in range(a.rounds):
            for side in (("old", "new") if k % 2 == 0 else ("new", "old")):
                runs[side].append(_one(trees[side], tmp / f"numba-{side}", tmp / f"run-{side}-{k}", args))
    cols = ("wall", "cpu", "start", "compression", "jamming")
    med = {side: {c: statistics.median(r[c] for r in rs) for c in cols} for side, rs in runs.items()}
    print(f"\nmedians over {a.rounds} interleaved rounds (seconds; jamming = the bisection's own time)")
    print(f"{'':>10}" + "".join(f"{c:>13}" for c in cols))
    for side in ("old", "new"):
        print(f"{side + (' ' + a.against if side == 'old' else ''):>10}" + "".join(f"{med[side][c]:>13.2f}" for c in cols))
    print(f"{'new/old':>10}" + "".join(f"{med['new'][c] / med['old'][c]:>13.3f}" if med['old'][c] else f"{'-':>13}"
                                      for c in cols))
    same = len({r["record"] for rs in runs.values() for r in rs}) == 1
    print(f"\nsame states.csv and packing digests in every run: {'yes' if same else 'NO'}")
    print(f"load at the end: {os.getloadavg()[0]:.2f}")
    _machine.OUT.mkdir(parents=True, exist_ok=True)
    (_machine.OUT / "paper_run.json").write_text(json.dumps({"against": a.against, "args": args, "runs": runs,
                                                             "medians": med, "same": same}, indent=1))
    _chart(med, a.against, f"N = {a.n}, mu = {a.mu:g}, rho_V 0.80 -> {a.rho_end:g}")
    return 0 if same or a.allow_changed else 1


def _chart(med: dict, against: str, what: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 3.2))
    names = [f"old ({against})", "new"]
    for i, side in enumerate(("old", "new")):
        m = med[side]
        ax.barh(i, m["wall"], color="0.75", label="wall" if i == 0 else None)
        ax.barh(i, m["compression"], height=0.4, color="C0", label="compression" if i == 0 else None)
        ax.barh(i, m["jamming"], left=m["compression"], height=0.4, color="C1",
                label="bisection (own time)" if i == 0 else None)
    ax.axvline(15, color="k", ls="--", lw=1, label="goal 15 s")
    ax.set_yticks([0, 1], names)
    ax.set_xlabel("seconds")
    ax.set_title(f"whole run, jamming point included ({what})", fontsize=9)
    ax.legend(fontsize=7, loc="lower right")
    fig.tight_layout()
    fig.savefig(_machine.OUT / "paper_run.png", dpi=120)
    plt.close(fig)


if __name__ == "__main__":
    raise SystemExit(main())
