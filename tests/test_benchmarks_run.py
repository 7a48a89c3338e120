"""Every benchmark script runs to its end at a small size and states the machine it ran on.

A benchmark is how a speed claim of the README or of benchmarks/README.md is re-measured, so one that
no longer runs (an import that moved, a cached file it assumes) takes its claim with it unnoticed: the
fast suite does not import benchmarks/. Each script is run here as a user would run it, in a
subprocess, at a size that takes seconds, with its output directory pointed at a temporary one
(``JAMKIT_BENCH_OUT``) so that the test never overwrites the results of a real run. Passing means
exit status 0 and the machine's description in the output (house rule: a benchmark states its
machine); it says nothing about speed, which benchmarks measure and tests do not.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

BENCH = Path(__file__).resolve().parents[1] / "benchmarks"

#: Arguments of each script for a run of seconds (None: the script has no smaller setting than its own).
SMOKE = {
    "bandwidth.py": ["--sizes", "300", "--mb", "64", "--repeats", "3"],
    "commit_cost.py": ["--states", "20"],
    "animate_frame.py": ["--sizes", "60", "--frames", "2", "--repeats", "1", "--formats", "html"],
    "compression.py": ["--quick", "--no-numpy"],
    "fire_constants.py": ["--n", "300", "--states", "1"],
    "fire_ab.py": ["--against", "HEAD", "--n", "300", "--steps", "100", "--rounds", "2", "--repeats", "1"],
    "fire_loop.py": ["--n", "300", "--states", "2", "--repeats", "1"],
    "fixed_costs.py": ["--against", "HEAD", "--n", "300", "--repeats", "1", "--imports", "1"],
    "jamming_point.py": ["--quick"],
    "kernel_ab.py": ["--against", "HEAD", "--n", "300", "--repeats", "2"],
    "kernels.py": ["--quick", "--sizes", "300"],
    "mass_scaling.py": ["--smoke"],
    "memory_per_disk.py": ["2000"],
    "newton_factor.py": ["--sizes", "300", "--states", "1", "--repeats", "1"],
    "newton_trigger.py": ["--smoke"],
    "pairlist.py": ["--repeats", "1"],
    "paper_run.py": ["--against", "HEAD", "--n", "200", "--rounds", "1", "--rho-end", "0.9"],
    "periodic_isostatic.py": ["--n", "64", "--seeds", "1"],
    "predictor.py": ["--n", "300", "--seeds", "1", "--links", "2"],
    "pymunk_io.py": [],
    "pymunk_side_by_side.py": ["--quick"],
    "random_starts.py": ["--seeds", "1"],
    "relax_steps.py": ["--shrink"],
    "reorder.py": ["--sizes", "500", "--steps", "20", "--repeats", "1"],
    "scale.py": ["--sizes", "300", "--states", "2", "--lammps-sizes", "none"],
    "space_step.py": [],
    "speed_vs_accuracy.py": ["--quick"],
    "step_floor.py": ["--sizes", "300", "--links", "1"],
    "step_split.py": ["--smoke"],
    "threads.py": ["--sizes", "2000", "--relax-sizes", "none", "--repeats", "2"],
}


#: Second runs of scripts whose options take another path through them.
MORE = [("step_floor.py", ["--mu", "0.5", "--sizes", "300", "--links", "1"])]  # the frictional floor
RUNS = [(name, SMOKE[name]) for name in sorted(SMOKE)] + MORE


def test_every_benchmark_has_a_smoke_size():
    """A new benchmark must be added to SMOKE (or this test names it)."""
    scripts = {p.name for p in BENCH.glob("*.py") if not p.name.startswith("_")}
    assert scripts == set(SMOKE), f"benchmarks without a smoke size: {sorted(scripts - set(SMOKE))}"


@pytest.mark.slow
@pytest.mark.parametrize(("script", "args"), RUNS, ids=[" ".join([name, *a]) if (name, a) in MORE else name
                                                       for name, a in RUNS])
def test_benchmark_runs_and_states_its_machine(script, args, tmp_path):
    env = dict(os.environ, JAMKIT_BENCH_OUT=str(tmp_path / "out"), MPLBACKEND="Agg")
    run = subprocess.run([sys.executable, str(BENCH / script), *args], cwd=BENCH.parent, env=env,
                         capture_output=True, text=True, timeout=600)
    tail = (run.stdout + run.stderr)[-3000:]
    assert run.returncode == 0, f"{script} exited with {run.returncode}:\n{tail}"
    assert "cpu     :" in run.stdout, f"{script} does not state the machine:\n{tail}"
