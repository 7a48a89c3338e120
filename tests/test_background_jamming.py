"""The jamming bisection run on a second thread (jamkit.runs.background) gives the run the same bytes as
the bisection run in line, starts as soon as the bracket is known (also on a resume that finds it in the
checkpoint), and hands its errors to the run.

The defects these tests are for: a background bisection started from the wrong packings (the resumed
checkpoint's current state instead of its bracket), one never started (the in-line path silently taken),
and an exception lost on the thread (a run recorded complete with no jamming point).
"""

import json
import signal
import threading
import time

import pytest

from jamkit.errors import InstabilityError
from jamkit.runs import RunParams, driver, run_compression
from jamkit.runs.background import Background, use_background
from jamkit.runs.faults import Faults

# The golden run circle_mu0 (tests/golden/record.py): N = 40, jams between states 3 and 4 of 7.
PAR = RunParams(n=40, seed=1, rho_start=0.74, rho_end=0.88, d_rho=0.02)


def _record(out) -> tuple[bytes, str, str]:
    jamming = json.dumps(json.loads((out / "run.json").read_text())["jamming"], sort_keys=True)
    return (out / "states.csv").read_bytes(), (out / "packings" / "SHA256SUMS").read_text(), jamming


def _background(monkeypatch, on: bool) -> list:
    """Force the background path on or off; returns the list of Background objects the run creates."""
    made = []

    class Counted(Background):
        def __init__(self, fn, name="t"):
            made.append(self)
            super().__init__(fn, name)

    monkeypatch.setattr(driver, "use_background", lambda n, least: on)
    monkeypatch.setattr(driver, "Background", Counted)
    return made


@pytest.fixture(scope="module")
def inline_record(tmp_path_factory):
    mp = pytest.MonkeyPatch()
    try:
        _background(mp, False)
        out = tmp_path_factory.mktemp("inline") / "run"
        run_compression(out, PAR)
        return _record(out)
    finally:
        mp.undo()


def test_background_returns_value_and_raises_in_the_caller():
    assert Background(lambda: 6 * 7).result() == 42

    def boom():
        raise ValueError("planted")

    job = Background(boom)
    with pytest.raises(ValueError, match="planted"):
        job.result()
    assert job.done()


def test_use_background_needs_enough_disks():
    assert not use_background(10, 500)


def test_background_bisection_gives_the_inline_bytes(tmp_path, monkeypatch, inline_record):
    made = _background(monkeypatch, True)
    result = run_compression(tmp_path / "run", PAR)
    assert len(made) == 1, "the bisection did not run in the background"
    assert _record(tmp_path / "run") == inline_record
    assert result.jamming["kind"] == "refined"
    assert result.timings["jamming_seconds"] == made[0].seconds > 0


class _StopAt(Faults):
    """Raise at the k-th commit (an in-process stand-in for a kill: the directory keeps what it has)."""

    def __init__(self, k: int):
        self.k, self.seen = k, 0

    def at(self, point):
        if point == "commit":
            self.seen += 1
            if self.seen == self.k:
                raise KeyboardInterrupt


def test_resume_with_a_committed_bracket_bisects_it_in_the_background(tmp_path, monkeypatch, inline_record):
    out = tmp_path / "run"
    _background(monkeypatch, False)
    with pytest.raises(KeyboardInterrupt):
        run_compression(out, PAR, faults=_StopAt(6))  # states 0-5 committed, the bracket (3, 4) with them
    made = _background(monkeypatch, True)
    run_compression(out, resume=True)
    assert len(made) == 1
    assert _record(out) == inline_record


def test_an_error_in_the_background_bisection_fails_the_run(tmp_path, monkeypatch):
    _background(monkeypatch, True)

    def unstable(*args, **kwargs):
        raise InstabilityError("planted blow-up in the bisection")

    monkeypatch.setattr(driver, "refine_jamming", unstable)
    with pytest.raises(InstabilityError, match="planted"):
        run_compression(tmp_path / "run", PAR)
    meta = json.loads((tmp_path / "run" / "run.json").read_text())
    assert meta["status"] == "failed" and "planted" in meta["error"]
    assert not (tmp_path / "run" / "packings" / "jamming.npz").exists()


def test_chunked_segments_beside_a_background_bisection_give_the_same_bytes(tmp_path, monkeypatch):
    """With two chunks of disks in every relaxation (THREADS_MIN_N lowered to 0), the bisection on its
    thread and the compression in the caller's run chunked segments at the same time (each on one numba
    thread, jamkit.kernels.threads.beside): the run's bytes equal those of the same run in line."""
    from jamkit import constants as C

    monkeypatch.setattr(C, "THREADS_MIN_N", 0)
    _background(monkeypatch, False)
    run_compression(tmp_path / "inline", PAR)
    made = _background(monkeypatch, True)
    run_compression(tmp_path / "background", PAR)
    assert made, "the background path was not taken"
    assert _record(tmp_path / "background") == _record(tmp_path / "inline")


def test_ctrl_c_reaches_a_caller_waiting_for_its_background_job(python_sigint):
    """Ctrl-C during the wait for the bisection (Background.result) must stop the run at once, even when
    the kernel hands SIGINT to another thread (Python then only flags it for the main one, which must not
    sit in one long join). Planted: one join without a timeout; the interrupt then comes when the job ends,
    6 s later, and this fails."""
    stop = threading.Event()

    def job():
        stop.wait(6.0)

    def poke():
        time.sleep(0.5)
        signal.pthread_kill(threading.get_ident(), signal.SIGINT)  # into this thread, not the waiting one

    threading.Thread(target=poke, daemon=True).start()
    started = time.monotonic()
    try:
        with pytest.raises(KeyboardInterrupt):
            Background(job).result()
    finally:
        stop.set()
    assert time.monotonic() - started < 3.0
