"""Kill-and-resume harness: a small run killed by SIGKILL at every state boundary, inside a commit, after
its last state, after the jamming refinement and at random instants, then resumed, must end with the
same states.csv bytes and the same jamming point as a run never killed.

Trials (fast suite: 4, plus a checkpoint of the earlier format; ``-m slow``: 30 more): frictionless at
every state boundary, inside commits, after the refinement and at timer instants; mu = 0.5; adaptive
steps (killed inside a fine walk); 'affine-fixed'.

Kill points are made deterministic by the run's fault seam (:class:`jamkit.runs.faults.KillAt`
``point:k``, installed in the CLI process the test starts): 'start' (run.json written, no state yet),
'checkpoint' (k-th checkpoint renamed, states.csv not yet updated), 'append' (inside the k-th append
to states.csv: the file cut to its unchanged rows, the new ones not yet written), 'commit' (k-th state fully
written), 'refined' (jamming point computed, run.json not yet complete). Timer kills land wherever the
run happens to be.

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
# Adaptive steps: a coarse step overshoots into jamming at state 1 and is redone in steps of d_rho / 10
# (states 2..); the fine walk's target lives inside the compression, not in the checkpoint.
ADAPTIVE = RunParams(n=40, seed=2, rho_start=0.72, rho_end=0.84, d_rho=0.01, adaptive=True, kernel="numpy")
# Affine compression counting only the start's contacts: the contact set lives inside the compression.
AFFINE_FIXED = RunParams(n=40, seed=2, protocol="affine-fixed", rho_end=0.9, d_rho=0.01, kernel="numpy")


def _cli_args(par: RunParams) -> list[str]:
    return ["--n", str(par.n), "--mu", str(par.mu), "--seed", str(par.seed), "--rho-start", str(par.rho_start),
            "--rho-end", str(par.rho_end), "--d-rho", str(par.d_rho), "--kernel", par.kernel, "--quiet",
            "--protocol", par.protocol] + (["--adaptive"] if par.adaptive else [])


def _env():
    env = dict(os.environ)
    env["PYTHONPATH"] = str(Path(__file__).resolve().parents[1]) + os.pathsep + env.get("PYTHONPATH", "")
    return env


#: `jamkit compress ...` with the fault seam armed first: argv[1] is the KillAt spec ('' = no kill).
_CLI_WITH_HOOK = (
    "import sys\n"
    "from jamkit.runs.faults import KillAt, install\n"
    "if sys.argv[1]:\n"
    "    install(KillAt.parse(sys.argv[1]))\n"
    "from jamkit.cli import main\n"
    "sys.exit(main(sys.argv[2:]))\n"
)


def _start(par: RunParams, out: Path, kill: str = "") -> subprocess.Popen:
    cmd = [sys.executable, "-c", _CLI_WITH_HOOK, kill, "compress", *_cli_args(par), "--out", str(out)]
    return subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, env=_env())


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


@pytest.fixture(scope="module")
def adaptive(tmp_path_factory):
    return _reference(tmp_path_factory, ADAPTIVE)


@pytest.fixture(scope="module")
def affine_fixed(tmp_path_factory):
    return _reference(tmp_path_factory, AFFINE_FIXED)


def _trial_killed(tmp_path: Path, par: RunParams, kill: str) -> Path:
    """Start the run and let the hook kill it at ``kill`` ('point:k'); return its directory."""
    d = tmp_path / f"killed_{kill}".replace(":", "_")
    proc = _start(par, d, kill)
    rc = proc.wait(timeout=120)
    assert rc == -signal.SIGKILL, f"the hook {kill} did not fire (exit {rc}): {proc.stderr.read()}"
    return d


def _trial(tmp_path: Path, par: RunParams, kill: str | float) -> Path:
    """Start the run, kill it (at a hook point 'point:k' or after ``kill`` seconds), resume it."""
    d = tmp_path / f"killed_{kill}".replace(":", "_")
    if isinstance(kill, str):
        _trial_killed(tmp_path, par, kill)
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


def _assert_same(d: Path, ref, jamming_file: bool = True) -> None:
    states, jamming, status, has_jp = _outcome(d)
    ref_states, ref_jamming, _, _ = ref
    assert status == "complete" and has_jp == jamming_file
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
    "append:3",       # inside commit 4's append: states.csv cut to its unchanged rows, state 3 not written
])
def test_kill_and_resume_is_byte_identical(tmp_path, frictionless, kill):
    _assert_same(_trial(tmp_path, FRICTIONLESS, kill), frictionless)


@pytest.mark.slow  # ~45 states: 5-10 s
def test_kill_inside_an_adaptive_fine_walk(tmp_path, adaptive):
    # Defect: resuming from the checkpoint state restarts the adaptive schedule (a coarse step where the
    # uninterrupted run was walking finely), so the states after the kill differ.
    states = adaptive[0].decode().splitlines()
    assert [r.split(",")[3] for r in states[2:4]] == ["0.04", "0.001"]  # d_rho: coarse, then the fine walk
    _assert_same(_trial(tmp_path, ADAPTIVE, "commit:8"), adaptive)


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
                                  "checkpoint:1", "checkpoint:5", "append:1", "append:5", *_TIMER_KILLS])
def test_kill_anywhere_frictionless(tmp_path, frictionless, kill):
    _assert_same(_trial(tmp_path, FRICTIONLESS, kill), frictionless)


@pytest.mark.slow
@pytest.mark.parametrize("kill", ["commit:1", "checkpoint:2", "commit:5", "checkpoint:8", "refined:1", 2.0, 3.5])
def test_kill_anywhere_frictional(tmp_path, frictional, kill):
    assert frictional[1]["bracket_states"] == [0, 1]  # where the trials assume it
    _assert_same(_trial(tmp_path, FRICTIONAL, kill), frictional)


@pytest.mark.slow
@pytest.mark.parametrize("kill", ["commit:3", "commit:20", "checkpoint:30", 2.5])
def test_kill_anywhere_adaptive(tmp_path, adaptive, kill):
    _assert_same(_trial(tmp_path, ADAPTIVE, kill), adaptive)


@pytest.mark.slow
@pytest.mark.parametrize("kill", ["commit:3", "commit:10"])
def test_kill_anywhere_affine_fixed(tmp_path, affine_fixed, kill):
    _assert_same(_trial(tmp_path, AFFINE_FIXED, kill), affine_fixed, jamming_file=False)


def test_a_replay_that_does_not_reproduce_the_record_is_refused(tmp_path, monkeypatch):
    # Defect: a replayed path that differs from the recorded states (another version, another machine)
    # is silently spliced onto them.
    import jamkit.runs.driver as runs
    from jamkit.errors import RunDirectoryError

    par = RunParams(n=20, seed=1, rho_start=0.5, rho_end=0.6, d_rho=0.01, adaptive=True, kernel="numpy")
    d = tmp_path / "r"
    real = runs.compress

    def killed_after_three(*a, **k):
        for i, st in enumerate(real(*a, **k)):
            if i == 3:
                raise KeyboardInterrupt  # stands in for the kill: the states so far are committed
            yield st
    monkeypatch.setattr(runs, "compress", killed_after_three)
    with pytest.raises(KeyboardInterrupt):
        run_compression(d, par)
    monkeypatch.setattr(runs, "compress", real)
    monkeypatch.setattr(runs, "_start_packing", lambda proto, par, start: _start_elsewhere(par, start, rho=0.501))
    with pytest.raises(RunDirectoryError, match="did not reproduce its recorded state"):
        run_compression(d, None, resume=True)


def _start_elsewhere(par, start, rho):
    """The run's start packing, prepared at another density: a replay that cannot match the record."""
    from jamkit.protocols import squeeze_to
    from jamkit.relax import relax
    from jamkit.scenarios import loose

    q, _ = relax(squeeze_to(loose(par.n, par.seed, rho_v=0.4), rho), kernel=par.kernel)
    return q, 0.0


def test_a_checkpoint_written_before_timings_csv_resumes(tmp_path, frictionless):
    # Checkpoints of earlier jamkit versions carry the timings as a row column and the jamming bracket
    # in packings/ only; a run killed under such a version must still finish with the same states.
    import numpy as np

    from jamkit.io import save_packing
    from jamkit.runs import RunDirectory

    d = _trial_killed(tmp_path, FRICTIONLESS, "commit:6")  # past the first jammed state (index 4)
    ck = RunDirectory(d, {}).checkpoint()
    rows = [{**r, "wall_seconds": t["wall_seconds"]} for r, t in zip(ck.rows, ck.timings)]
    extra = {"elapsed": ck.elapsed, "bracket": list(ck.bracket)}
    save_packing(ck.packing, d / "checkpoint.npz", compress=False, run_rows=np.array(json.dumps(rows)),
                 run_extra=np.array(json.dumps(extra)))
    run_compression(d, None, resume=True)
    _assert_same(d, frictionless)
