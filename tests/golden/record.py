"""Record the golden run records that tests/test_golden_runs.py compares against.

The records were written once, on commit 64eb56f (before the architecture's second step), so that a
refactor that changes any state's bytes fails the test. Run this only when a change of results is
intended and explained in the CHANGELOG: ``python -m tests.golden.record``. The frictional runs
(circle_mu05, numpy_kernel) were re-recorded after commit 2415c97 (the tangential update along the
tangent, issue 27: round-off), circle_mu05 again after the frictional pair loop's three passes (issue 27,
round-off: the disk-disk law as a SIMD loop); the other ten are 64eb56f's records, byte for byte.
"""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).parent

# name -> CLI options of `jamkit compress` (small, each covering one strategy or boundary)
RUNS = {
    "circle_mu0": "--n 40 --rho-start 0.74 --rho-end 0.88 --d-rho 0.02 --seed 1",
    "circle_mu05": "--n 40 --mu 0.5 --rho-start 0.74 --rho-end 0.86 --d-rho 0.02 --seed 2",
    "periodic": "--n 48 --boundary periodic --rho-start 0.78 --rho-end 0.90 --d-rho 0.02 --seed 3",
    "box": "--n 40 --boundary box --rho-start 0.76 --rho-end 0.88 --d-rho 0.02 --seed 4",
    "affine": "--n 40 --protocol affine --rho-start 0.74 --rho-end 0.88 --d-rho 0.02 --seed 5",
    "affine_fixed": "--n 40 --protocol affine-fixed --rho-start 0.74 --rho-end 0.88 --d-rho 0.02 --seed 5",
    "log_steps": "--n 48 --boundary periodic --log-steps 2 --rho-end 0.9 --seed 6",
    "damped": "--n 30 --method damped --rho-start 0.80 --rho-end 0.86 --d-rho 0.02 --seed 7",
    "lbfgs": "--n 30 --method lbfgs --rho-start 0.80 --rho-end 0.86 --d-rho 0.02 --seed 8",
    "numpy_kernel": "--n 30 --kernel numpy --mu 0.3 --rho-start 0.80 --rho-end 0.86 --d-rho 0.02 --seed 9",
    "adaptive_rescale": "--n 40 --adaptive --rescale-positions --rho-start 0.74 --rho-end 0.9 --d-rho 0.02 --seed 10",
    "stepwise": "--n 30 --stepwise-start --rho-start 0.6 --rho-end 0.84 --d-rho 0.04 --seed 11",
}

RECORDED = ("states.csv", "packings/SHA256SUMS")


def jamming_record(out: Path) -> str:
    """The run record's jamming point, as sorted JSON (run.json also holds timings, which vary)."""
    return json.dumps(json.loads((out / "run.json").read_text())["jamming"], indent=1, sort_keys=True)


def run(name: str, out: Path) -> None:
    """Run one golden configuration into ``out`` (a new directory)."""
    cmd = [sys.executable, "-m", "jamkit", "compress", *RUNS[name].split(), "--out", str(out), "--quiet"]
    subprocess.run(cmd, check=True, capture_output=True)


def main() -> None:
    for name in RUNS:
        with tempfile.TemporaryDirectory() as tmp:
            out = Path(tmp) / "run"
            run(name, out)
            dest = HERE / name
            dest.mkdir(exist_ok=True)
            for rel in RECORDED:
                shutil.copyfile(out / rel, dest / Path(rel).name)
            (dest / "jamming.json").write_text(jamming_record(out) + "\n")
        print("recorded", name)


if __name__ == "__main__":
    main()
