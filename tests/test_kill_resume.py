"""Kill-and-resume harness: a small run killed by SIGKILL at every state boundary, inside a commit, after
its last state, after the jamming refinement and at random instants, then resumed, must end with the
same states.csv bytes and the same jamming point as a run never killed.

Kill points are made deterministic by the test hook in jamkit.runs (``JAMKIT_TEST_KILL_AT=point:k``):
'start' (run.json written, no state yet), 'checkpoint' (k-th checkpoint renamed, states.csv not yet
rewritten), 'commit' (k-th state fully written), 'refined' (jamming point computed, run.json not yet
complete). Timer kills land wherever the run happens to be.

The defect each trial is for: a resume that loses the jamming bracket (run.json "jamming": null, Δρ_V
from the wrong point), cannot finish a run killed after its last state, or recomputes a state
differently from the uninterrupted run (any byte of states.csv differs).
"""

import json
import os
import random
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from jamkit.runs import RunParams, run_compression

# N = 40, rho_V 0.72 -> 0.84 in 7 states; it jams between state 3 (last unjammed) and state 4, and its
# last state lands at rho_V = 0.8400000000000003 >= rho_end (the case a resume could not finish).
FRICTIONLESS = RunParams(n=40, seed=2, rho_start=0.72, rho_end=0.84, d_rho=0.02, kernel="numpy")
# The same at mu = 0.5 (spins and tangential springs in every checkpoint): jams between states 0 and 1.
FRICTIONAL = RunParams(n=48, mu=0.5, seed=1, rho_start=0.72, rho_end=0.86, d_rho=0.02, kernel="numpy")
N_STATES = 7


def _cli_args(par: RunParams) -> list[str]:
    return ["--n", str(par.n), "--mu", str(par.mu), "--seed", str(par.seed), "--rho-start", str(par.rho_start),
            "--rho-end", str(par.rho_end), "--d-rho", str(par.d_rho), "--kernel", par.kernel, "--quiet"]


def _env(**extra):
    env = {k: v for k, v in os.environ.items() if not k.startswith("JAMKIT_TEST_")}
    env["PYTHONPATH"] = str(Path(__file__).resolve().parents[1]) + os.pathsep + env.get("PYTHONPATH", "")
    env.update(extra)
    return env


def _start(par: RunParams, out: Path, **env) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "jamkit.cli", "compress", *_cli_args(par), "--out", str(out)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, env=_env(**env))


def _outcome(d: Path):
    meta = json.loads((d / "run.json").read_text())
    return (d / "states.csv").read_bytes(), meta["jamming"], meta["status"], (d / "packings" / "jamming.npz").is_file()


def _reference(tmp_path_factory, par: RunParams):
    """An uninterrupted run (in-process: the CLI's code path without its import cost)."""
    d = tmp_path_factory.mktemp("reference") / "run"
    run_compression(d, par)
    return _outcome(d)


@pytest.fixture(scope="module")
def frictionless(tmp_path_factory):
    return _reference(tmp_path_factory, FRICTIONLESS)


@pytest.fixture(scope="module")
def frictional(tmp_path_factory):
    return _reference(tmp_path_factory, FRICTIONAL)


def _trial(tmp_path: Path, par: RunParams, kill: str | float) -> Path:
    """Start the run, kill it (at a hook point 'point:k' or after ``kill`` seconds), resume it."""
    d = tmp_path / f"killed_{kill}".replace(":", "_")
    if isinstance(kill, str):
        proc = _start(par, d, JAMKIT_TEST_KILL_AT=kill)
        rc = proc.wait(timeout=120)
        assert rc == -signal.SIGKILL, f"the hook {kill} did not fire (exit {rc}): {proc.stderr.read()}"
    else:
        proc = _start(par, d)
        try:
            proc.wait(timeout=kill)
        except subprocess.TimeoutExpired:
            proc.send_signal(signal.SIGKILL)
            proc.wait()
    if (d / "run.json").is_file():
        run_compression(d, None, resume=True)
    else:  # killed before run.json existed: nothing was started, so start again
        run_compression(d, par)
    return d


def _assert_same(d: Path, ref) -> None:
    states, jamming, status, has_jp = _outcome(d)
    ref_states, ref_jamming, _, _ = ref
    assert status == "complete" and has_jp
    assert jamming == ref_jamming
    assert states == ref_states, "states.csv differs from the uninterrupted run's"


def test_reference_run_brackets_jamming_where_the_trials_expect(frictionless):
    # The kill points are placed relative to the jamming bracket; check it is where they assume.
    states, jamming, status, has_jp = frictionless
    assert status == "complete" and has_jp and jamming["kind"] == "refined"
    assert jamming["bracket_states"] == [3, 4]
    last = states.decode().splitlines()[-1].split(",")
    assert last[0] == str(N_STATES - 1) and float(last[1]) >= FRICTIONLESS.rho_end


@pytest.mark.parametrize("kill", [
    "commit:4",       # states.csv holds the last unjammed state (the case that lost the jamming point)
    "checkpoint:7",   # the last state committed, states.csv and run.json not yet updated
    "refined:1",      # the jamming point computed, run.json still 'running'
])
def test_kill_and_resume_is_byte_identical(tmp_path, frictionless, kill):
    _assert_same(_trial(tmp_path, FRICTIONLESS, kill), frictionless)


def test_second_writer_is_refused_while_a_run_holds_the_lock(tmp_path):
    from jamkit.errors import RunDirectoryError
    from jamkit.runs import RunDirectory

    d = tmp_path / "r"
    with RunDirectory.create(d, FRICTIONLESS):
        with pytest.raises(RunDirectoryError, match="another jamkit process"):
            run_compression(d, None, resume=True)
        with pytest.raises(RunDirectoryError, match="another jamkit process"):
            RunDirectory.open(d)


_RNG = random.Random(20261215)
_TIMER_KILLS = sorted(round(_RNG.uniform(0.6, 2.2), 3) for _ in range(6))  # subprocess start ~0.7 s, run ~2 s


@pytest.mark.slow
@pytest.mark.parametrize("kill", ["start:1", *[f"commit:{k}" for k in range(1, N_STATES + 1)],
                                  "checkpoint:1", "checkpoint:5", *_TIMER_KILLS])
def test_kill_anywhere_frictionless(tmp_path, frictionless, kill):
    _assert_same(_trial(tmp_path, FRICTIONLESS, kill), frictionless)


@pytest.mark.slow
@pytest.mark.parametrize("kill", ["commit:1", "checkpoint:2", "commit:5", "checkpoint:8", "refined:1", 2.0, 3.5])
def test_kill_anywhere_frictional(tmp_path, frictional, kill):
    assert frictional[1]["bracket_states"] == [0, 1]  # where the trials assume it
    _assert_same(_trial(tmp_path, FRICTIONAL, kill), frictional)
