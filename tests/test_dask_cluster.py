"""An ensemble on a real dask cluster: a `dask scheduler` and two `dask worker` processes on 127.0.0.1
(subprocesses of the venv's dask CLI, free ports, one thread each), one worker SIGKILLed mid-run.

Defects this catches: the address is not used (runs go to a LocalCluster or a process pool); a worker's
death loses its run (reported failed, or left unfinished); the rescheduled run restarts from scratch or
resumes into different states (resume is byte-identical: states.csv must equal a run without the kill).
"""

import csv
import os
import signal
import socket
import subprocess
import sys
import threading
import time
from dataclasses import replace
from pathlib import Path

import pytest

from jamkit.ensemble import run_ensemble
from jamkit.runs import RunParams, run_compression

distributed = pytest.importorskip("dask.distributed")
DASK = Path(sys.executable).with_name("dask")
pytestmark = [pytest.mark.slow,  # ~15-25 s: three interpreters start, dask and jamkit import in each
              pytest.mark.skipif(not DASK.exists(), reason="the dask command-line tool is not installed")]

REPO = Path(__file__).resolve().parents[1]
# N = 36, numpy kernel: ~0.1 s per state and ~18 states a run, so a run lasts ~2 s: long enough for
# the test to see both workers with committed states and kill one before its run ends.
PAR = RunParams(n=36, rho_start=0.72, rho_end=0.90, d_rho=0.01, kernel="numpy")
SEEDS = [1, 2, 3, 4]
STARTUP = 90.0  # s; generous: 2 cores are shared with other jobs, and each process imports numba


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _committed(run: Path) -> int:
    """States committed so far (rows of states.csv; 0 before the first)."""
    try:
        return max(0, len((run / "states.csv").read_text().splitlines()) - 1)
    except OSError:
        return 0


def _complete(run: Path) -> bool:
    try:
        return '"complete"' in (run / "run.json").read_text()
    except OSError:
        return False


@pytest.fixture
def cluster(tmp_path):
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(REPO), os.environ.get("PYTHONPATH", "")]),
           "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
    address = f"tcp://127.0.0.1:{_free_port()}"
    logs = tmp_path / "logs"
    logs.mkdir()
    procs = []

    def start(name, *args):
        log = open(logs / f"{name}.log", "w")
        procs.append(subprocess.Popen([str(DASK), *args], env=env, stdout=log, stderr=subprocess.STDOUT,
                                      cwd=tmp_path))
        log.close()
        return procs[-1]

    start("scheduler", "scheduler", "--host", "127.0.0.1", "--port", address.rsplit(":", 1)[1],
          "--dashboard-address", f"127.0.0.1:{_free_port()}")
    # --no-nanny: the worker is the process itself, so SIGKILL kills the worker (no nanny restarts it).
    workers = {f"w{i}": start(f"w{i}", "worker", address, "--name", f"w{i}", "--nthreads", "1", "--no-nanny",
                              "--host", "127.0.0.1", "--no-dashboard") for i in range(2)}
    try:
        client = distributed.Client(address, timeout=f"{STARTUP}s")
        client.wait_for_workers(2, timeout=STARTUP)
        yield address, client, workers
        client.close()
    finally:
        for p in procs:  # only the processes this fixture started, by their handles
            if p.poll() is None:
                p.kill()
            p.wait(timeout=30)


def test_ensemble_on_a_real_cluster_survives_a_killed_worker(tmp_path, cluster):
    address, client, workers = cluster
    out = tmp_path / "e"
    runs = [out / f"seed_{s:04d}" for s in SEEDS]
    box = {}

    def ensemble():
        try:
            box["s"] = run_ensemble(out, PAR, SEEDS, scheduler=address)
        except BaseException as exc:  # re-raised in the test's thread below
            box["error"] = exc

    thread = threading.Thread(target=ensemble)
    thread.start()
    # Kill w0 once two runs (one per worker) have committed states and neither has finished: w0 is then
    # mid-run with states on disk.
    deadline = time.monotonic() + STARTUP
    by_name = {}
    while time.monotonic() < deadline and thread.is_alive():
        by_name = {w["name"]: a for a, w in client.scheduler_info()["workers"].items()}
        mid = [r for r in runs if _committed(r) >= 1 and not _complete(r)]
        if len(mid) >= 2 and client.processing().get(by_name.get("w0")):
            workers["w0"].send_signal(signal.SIGKILL)
            break
        time.sleep(0.01)
    else:
        pytest.fail("the ensemble never had both workers mid-run; runs too short for this machine?")
    workers["w0"].wait(timeout=30)
    thread.join(timeout=STARTUP * 2)
    assert not thread.is_alive(), "the ensemble did not finish after a worker died"
    if "error" in box:
        raise box["error"]
    s = box["s"]
    assert s["scheduler"] == f"dask scheduler ({address})" and not s["failed"]
    assert all(_complete(r) for r in runs)
    # The killed run was resumed (a second session made some of its states), not restarted or lost.
    sessions = {r.name: {int(row["session"]) for row in csv.DictReader(open(r / "timings.csv"))} for r in runs}
    assert any(max(v) >= 1 for v in sessions.values()), sessions
    # Every run is identical, byte for byte, to the same seed run without a kill.
    for seed, r in zip(SEEDS, runs):
        ref = run_compression(tmp_path / "ref" / r.name, replace(PAR, seed=seed))
        assert (r / "states.csv").read_bytes() == (ref.directory / "states.csv").read_bytes(), r.name
