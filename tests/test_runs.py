"""Run directories: atomic states, resume after SIGKILL gives the same states.csv, error cases."""

import csv
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from jamkit.errors import InputError, RunDirectoryError
from jamkit.runs import STATE_COLUMNS, RunParams, read_states, run_compression

ARGS = ["--n", "120", "--mu", "0.3", "--seed", "3", "--rho-start", "0.70", "--rho-end", "0.95",
        "--d-rho", "0.005", "--kernel", "numba", "--quiet"]


def _rows(d: Path):
    with open(d / "states.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    for r in rows:
        r.pop("wall_seconds")  # measures time, the only column that may differ
    return rows


def _jamkit(*args, **kw):
    return subprocess.Popen([sys.executable, "-m", "jamkit.cli", *args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, **kw)


def test_sigkill_then_resume_equals_uninterrupted_run(tmp_path):
    full, killed = tmp_path / "full", tmp_path / "killed"
    proc = _jamkit("compress", *ARGS, "--out", str(full))
    assert proc.wait(timeout=300) == 0, proc.stderr.read()
    n_full = len(_rows(full))
    proc = _jamkit("compress", *ARGS, "--out", str(killed))
    # Kill once a third of the states are on disk, at whatever moment of a relaxation that is.
    deadline = time.time() + 300
    while time.time() < deadline:
        if (killed / "states.csv").exists() and len(_rows(killed)) >= n_full // 3:
            break
        time.sleep(0.01)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    assert len(_rows(killed)) < n_full, "the run finished before it could be killed; make it longer"
    proc = _jamkit("compress", "--resume", "--out", str(killed), "--quiet")
    assert proc.wait(timeout=300) == 0, proc.stderr.read()
    assert _rows(killed) == _rows(full)
    a, b = (json.loads((d / "run.json").read_text()) for d in (full, killed))
    assert a["jamming"] == b["jamming"] and a["params"] == b["params"] and b["status"] == "complete"


def test_states_csv_columns_and_k_star(tmp_path):
    res = run_compression(tmp_path / "r", RunParams(n=80, seed=1, rho_start=0.7, rho_end=0.9, d_rho=0.01))
    s = read_states(tmp_path / "r")
    assert tuple(s.keys()) == STATE_COLUMNS
    assert len(s["rho_v"]) == len(res.rows) == 21
    jam = res.jamming
    assert jam is not None and 0.7 < jam["rho_vc"] < 0.9
    assert s["delta_rho_v"][0] == pytest.approx(0.7 - jam["rho_vc"])
    assert (s["k_star"][s["p_star"] > 1e-8] > 0).all()
    assert (tmp_path / "r" / "packings" / "jamming.npz").is_file()


def test_refuses_non_empty_out_and_bad_resume(tmp_path):
    d = tmp_path / "x"
    d.mkdir()
    (d / "junk.txt").write_text("keep me")
    with pytest.raises(RunDirectoryError, match="not empty"):
        run_compression(d, RunParams(n=10))
    with pytest.raises(RunDirectoryError, match="not a jamkit run directory"):
        run_compression(d, None, resume=True)
    assert (d / "junk.txt").read_text() == "keep me"


@pytest.mark.parametrize("bad", [dict(n=0), dict(n=-3), dict(mu=-0.1), dict(kn=0.0),
                                 dict(rho_start=0.9, rho_end=0.8), dict(protocol="shear"), dict(method="sgd")])
def test_bad_parameters(bad):
    with pytest.raises(InputError):
        RunParams(**bad)
