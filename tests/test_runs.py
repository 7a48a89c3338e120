"""Run directories: atomic states, resume after SIGKILL gives the same states.csv, error cases."""

import csv
import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from jamkit.errors import InputError, RunDirectoryError
from jamkit.runs import STATE_COLUMNS, RunParams, read_states, run_compression

ARGS = ["--n", "120", "--mu", "0.3", "--seed", "3", "--rho-start", "0.70", "--rho-end", "0.95",
        "--d-rho", "0.005", "--kernel", "numba", "--quiet"]


def _rows(d: Path):
    with open(d / "states.csv", newline="") as fh:
        return list(csv.DictReader(fh))


def _jamkit(*args, **kw):
    return subprocess.Popen([sys.executable, "-m", "jamkit.cli", *args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, **kw)


@pytest.mark.slow  # ~15 s; the fast suite's kill trials are in test_kill_resume.py (numpy kernel, N = 40)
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
    assert (killed / "states.csv").read_bytes() == (full / "states.csv").read_bytes()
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


# --- the run directory as a state machine -----------------------------------------------------------

# Five states, the third (index 2) the first jammed; a coarse jamming precision keeps the refinement cheap.
SMALL = RunParams(n=40, seed=2, rho_start=0.72, rho_end=0.86, d_rho=0.035, jamming_precision=1e-3, kernel="numpy")


@pytest.fixture(scope="module")
def small_run(tmp_path_factory):
    """One uninterrupted SMALL run shared by the tests that compare with it (they only read it)."""
    d = tmp_path_factory.mktemp("small") / "run"
    run_compression(d, SMALL)
    return d


def _cli(*args):
    """The CLI's exit status: main()'s return value, or argparse's exit for options refused while parsing."""
    from jamkit.cli import main
    try:
        return main(list(args))
    except SystemExit as exc:
        return exc.code


def test_timings_live_apart_from_the_deterministic_states(tmp_path, small_run):
    # Defect: a wall-clock column in states.csv (two identical runs then differ byte for byte).
    a, b = small_run, tmp_path / "b"
    run_compression(b, SMALL)
    assert "wall_seconds" not in STATE_COLUMNS
    assert (a / "states.csv").read_bytes() == (b / "states.csv").read_bytes()
    with open(a / "timings.csv", newline="") as fh:
        t = list(csv.DictReader(fh))
    assert [int(r["index"]) for r in t] == [int(r["index"]) for r in _rows(a)]
    assert all(float(r["wall_seconds"]) >= 0 and r["session"] == "0" for r in t)


def _corrupt(tmp_path):
    f = tmp_path / "corrupt.npz"
    f.write_bytes(b"PK\x03\x04 not really a zip file")
    return f


@pytest.mark.parametrize("args", [
    ["--from", "{tmp}/missing.npz"],
    ["--from", "{corrupt}"],
    ["--n", "20", "--tol", "inf"],
    ["--n", "20", "--rho-start", "5"],
    ["--n", "20", "--rho-end", "nan"],
])
def test_a_refused_start_leaves_nothing_behind(tmp_path, capsys, args):
    # Defect: run.json / packings/ written before every option was validated (then the debris blocks
    # both a fresh start and --resume).
    corrupt = _corrupt(tmp_path)
    out = tmp_path / "run"
    args = [a.format(tmp=tmp_path, corrupt=corrupt) for a in args]
    assert _cli("compress", *args, "--kernel", "numpy", "--quiet", "--out", str(out)) == 2
    err = capsys.readouterr().err
    assert err.startswith("jamkit: error: ") and err.count("\n") == 1
    assert not out.exists()


def test_a_start_that_fails_while_preparing_leaves_nothing_behind(tmp_path, monkeypatch):
    # Defect: a failure between creating the directory and the first committed state leaves a
    # half-made run directory ("running", no checkpoint) behind.
    from jamkit.errors import ConvergenceError
    from jamkit.runs import driver

    def fail(*_):
        raise ConvergenceError("the start did not relax.")
    monkeypatch.setattr(driver, "_start_packing", fail)
    with pytest.raises(ConvergenceError):
        run_compression(tmp_path / "run", SMALL)
    assert not (tmp_path / "run").exists()
    pre = tmp_path / "empty"
    pre.mkdir()
    with pytest.raises(ConvergenceError):
        run_compression(pre, SMALL)
    assert pre.is_dir() and not any(pre.iterdir())  # the user's own empty directory stays, empty


def test_a_failed_run_is_recorded_and_resumable(tmp_path, monkeypatch, small_run):
    from jamkit.errors import InstabilityError
    from jamkit.runs import driver as runs  # the driver runs the compression

    ref = small_run
    real = runs.compress

    def blow_up_after_three(*a, **k):
        for i, st in enumerate(real(*a, **k)):
            if i == 3:
                raise InstabilityError("numerical blow-up (planted).")
            yield st
    monkeypatch.setattr(runs, "compress", blow_up_after_three)
    d = tmp_path / "run"
    with pytest.raises(InstabilityError):
        run_compression(d, SMALL)
    meta = json.loads((d / "run.json").read_text())
    assert meta["status"] == "failed" and "planted" in meta["error"] and len(_rows(d)) == 3
    monkeypatch.setattr(runs, "compress", real)
    res = run_compression(d, None, resume=True)
    assert json.loads((d / "run.json").read_text())["status"] == "complete"
    assert (d / "states.csv").read_bytes() == (ref / "states.csv").read_bytes()
    assert res.jamming == json.loads((ref / "run.json").read_text())["jamming"]


def test_resume_of_a_complete_run_changes_nothing(tmp_path):
    d = tmp_path / "run"
    first = run_compression(d, SMALL)
    before = {p.name: p.read_bytes() for p in d.iterdir() if p.is_file()}
    again = run_compression(d, None, resume=True)
    auto = run_compression(d, SMALL, resume="auto")
    assert again.jamming == auto.jamming == first.jamming and len(again.rows) == len(first.rows)
    assert {p.name: p.read_bytes() for p in d.iterdir() if p.is_file()} == before
    with pytest.raises(RunDirectoryError, match="different parameters"):
        run_compression(d, RunParams(**{**SMALL.__dict__, "seed": 3}), resume="auto")


def test_demo_twice_reuses_its_run(tmp_path, capsys, monkeypatch):
    # Defect: the second `jamkit demo` refuses the non-empty --out and suggests --resume, which demo
    # does not accept.
    from jamkit import runs

    real = runs.RunParams
    # The demo's own range (41 states to rho_V = 1.1) shortened to five states for test time.
    class Short(real):  # still a RunParams dataclass, so the CLI can read its fields for --help
        def __init__(self, **kw):
            super().__init__(**{**kw, "rho_end": 0.9, "d_rho": 0.05})

    monkeypatch.setattr(runs, "RunParams", Short)
    out = tmp_path / "demo"
    args = ["demo", "--n", "24", "--kernel", "numpy", "--out", str(out)]
    assert _cli(*args) == 0
    states = (out / "states.csv").read_bytes()
    ck = (out / "checkpoint.npz").stat().st_mtime_ns
    assert _cli(*args) == 0
    assert (out / "states.csv").read_bytes() == states
    assert (out / "checkpoint.npz").stat().st_mtime_ns == ck  # reused, not recomputed
    assert "jamming point" in capsys.readouterr().out


# --- --from -------------------------------------------------------------------------------------------

def _packing_file(tmp_path, name, rho, mu=0.0, boundary="periodic", n=36):
    from jamkit.io import save_packing
    from jamkit.scenarios import dense, loose

    p = loose(n, 5, rho_v=rho, mu=mu, boundary=boundary) if rho <= 0.5 else \
        dense(n, rho, 5, mu=mu, boundary=boundary, kernel="numpy")
    f = tmp_path / name
    save_packing(p, f)
    return f, p


def test_from_records_the_start_packing_and_keeps_its_law(tmp_path):
    # Defects: run.json with the default n (500) and rho_start (0.7) for a --from start; the file's
    # friction silently replaced by the default mu = 0.
    f, p = _packing_file(tmp_path, "start.npz", 0.4, mu=0.3)
    out = tmp_path / "run"
    assert _cli("compress", "--from", str(f), "--rho-end", "0.5", "--d-rho", "0.05", "--kernel", "numpy",
                "--quiet", "--out", str(out)) == 0
    meta = json.loads((out / "run.json").read_text())
    par, start = meta["params"], meta["start"]
    assert (par["n"], par["boundary"], par["mu"]) == (36, "periodic", 0.3)
    assert par["rho_start"] == pytest.approx(p.rho_v, rel=1e-12)
    assert (start["n"], start["boundary"]["kind"], start["law"]["mu"]) == (36, "periodic", 0.3)
    assert not start["law_replaced"]
    assert start["boundary"]["size"] == pytest.approx(p.boundary.size)
    # Override the friction: the law is replaced for the run and run.json says so.
    out2 = tmp_path / "run2"
    assert _cli("compress", "--from", str(f), "--mu", "0", "--rho-end", "0.45", "--d-rho", "0.05",
                "--kernel", "numpy", "--quiet", "--out", str(out2)) == 0
    meta2 = json.loads((out2 / "run.json").read_text())
    assert meta2["params"]["mu"] == 0 and meta2["start"]["law"]["mu"] == 0.3 and meta2["start"]["law_replaced"]


def test_from_refuses_options_the_file_fixes(tmp_path, capsys):
    f, _ = _packing_file(tmp_path, "start.npz", 0.4)
    assert _cli("compress", "--from", str(f), "--n", "99", "--quiet", "--out", str(tmp_path / "r")) == 2
    assert "fixes n" in capsys.readouterr().err and not (tmp_path / "r").exists()


def test_from_a_loose_start_measures_delta_rho_from_its_jamming_point(tmp_path):
    # Defect: Delta rho_V measured from the start state: the unjammed states would get Delta rho_V >= 0.
    f, _ = _packing_file(tmp_path, "start.npz", 0.4, boundary="circle", n=40)
    out = tmp_path / "run"
    assert _cli("compress", "--from", str(f), "--rho-end", "0.88", "--d-rho", "0.03", "--kernel", "numpy",
                "--quiet", "--out", str(out)) == 0
    jam = json.loads((out / "run.json").read_text())["jamming"]
    s = read_states(out)
    assert jam["kind"] == "refined"
    jammed = s["p_star"] > 1e-8  # ZERO_PRESSURE
    assert jammed.any() and (~jammed).any()
    assert (s["delta_rho_v"][jammed] > 0).all() and (s["delta_rho_v"][~jammed] < 0).all()


def test_from_a_jammed_start_says_so(tmp_path, capsys):
    # Defects: "not reached in this range" for a start that is already jammed, and Delta rho_V measured
    # from the start state as if it were the jamming point.
    f, p = _packing_file(tmp_path, "jammed.npz", 0.90)
    out = tmp_path / "run"
    assert _cli("compress", "--from", str(f), "--rho-end", "0.96", "--d-rho", "0.02", "--kernel", "numpy",
                "--quiet", "--out", str(out)) == 0
    printed = capsys.readouterr().out
    assert "at or below the start" in printed and "not reached" not in printed
    jam = json.loads((out / "run.json").read_text())["jamming"]
    assert jam["kind"] == "at_or_below_start" and jam["rho_vc"] is None
    assert jam["rho_vc_upper_bound"] == pytest.approx(p.rho_v)
    s = read_states(out)
    assert s["p_star"][0] > 1e-8 and np.isnan(s["delta_rho_v"]).all()
    # K* = rho dP/drho on the jammed branch: a packing well above jamming stiffens as it is compressed.
    assert (s["k_star"] > 0).all()


@pytest.mark.parametrize("change", [{"mu": 0.3}, {"kn": 2.0}, {"mu": 0.0}])
def test_a_from_start_keeps_every_law_parameter_the_options_do_not_change(tmp_path, change):
    # Defect (issue 25): the start's law was rebuilt from kn, mu and ks_ratio, so the file's damping
    # coefficients were silently reset to 0.
    from jamkit import LinearContact
    from jamkit.io import load_packing, save_packing
    from jamkit.runs import params_from_packing
    from jamkit.scenarios import loose

    law = LinearContact(kn=1.0, mu=0.1, ks_ratio=0.4, normal_damping=0.3, tangential_damping=0.2)
    start = loose(30, 4, rho_v=0.5, mu=law.mu)
    start = start.replace(law=law)
    f = tmp_path / "start.npz"
    save_packing(start, f)
    par = params_from_packing(f, rho_end=0.54, d_rho=0.02, kernel="numpy", refine_jamming=False, **change)
    run_compression(tmp_path / "r", par)
    got = load_packing(tmp_path / "r" / "packings" / "state_00000.npz").law
    want = {**{k: getattr(law, k) for k in ("kn", "mu", "ks_ratio", "normal_damping", "tangential_damping")},
            **change}
    assert {k: getattr(got, k) for k in want} == want


def test_a_state_that_unjams_after_jamming_is_marked_and_warned_once(tmp_path, monkeypatch):
    # Defect (issue 25): a run whose P* fell to 0 after jammed states said nothing in states.csv and gave
    # no warning. The fall is planted: two jammed states' measured P* is set to 0 on their way to the run.
    import warnings

    import jamkit.runs.driver
    from jamkit.measure import is_jammed
    from jamkit.protocols import PressureDropWarning

    par = RunParams(n=48, seed=2, rho_start=0.72, rho_end=0.86, d_rho=0.02, kernel="numpy", refine_jamming=False)
    ref = run_compression(tmp_path / "ref", par).rows
    jammed = [r["index"] for r in ref if is_jammed(r["p_star"])]
    assert len(jammed) >= 4 and not any(r["unjammed"] for r in ref)
    victims = jammed[1:3]
    real = jamkit.runs.driver.compress

    def unjamming(*args, **kwargs):
        for st in real(*args, **kwargs):
            if st.index in victims:
                st.measures["p_star"] = 0.0
            yield st

    monkeypatch.setattr(jamkit.runs.driver, "compress", unjamming)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        run_compression(tmp_path / "r", par)
    told = [w for w in caught if issubclass(w.category, PressureDropWarning) and "unjammed" in str(w.message)]
    assert len(told) == 1 and f"state {victims[0]} " in str(told[0].message)
    with open(tmp_path / "r" / "states.csv", newline="") as fh:
        rows = {int(r["index"]): r["unjammed"] for r in csv.DictReader(fh)}
    assert [i for i, why in rows.items() if why] == victims
    assert f"after the jammed state {jammed[0]};" in rows[victims[0]]
    assert f"after the jammed state {jammed[0]};" in rows[victims[1]]  # the latest jammed state before it


# --- RunParams' table, the fault seam, states.csv's reader (issue 22) ----------------------------------

_WRONG_TYPE = {"n": 2.5, "size_ratio": "1.4", "big_fraction": 1.5, "mu": True, "seed": -1, "kn": math.inf,
               "boundary": "square", "protocol": "shear", "rho_start": 0.0, "rho_end": math.nan, "d_rho": -0.01,
               "adaptive": 1, "rescale_positions": "yes", "method": "sgd", "kernel": "cuda", "tol": 0.0,
               "save_every": 0, "refine_jamming": None, "jamming_precision": -1e-4, "from_packing": 3,
               "stepwise_start": 0, "log_steps": 1.5}


def test_every_run_parameter_has_a_rule_that_refuses_a_wrong_value():
    # Defect: a field left out of FIELD_RULES' checks (a hand-edited run.json's "adaptive": 1 taken as
    # true, a string size ratio passed on to the packing builder).
    from dataclasses import fields

    from jamkit.runs.params import FIELD_RULES

    assert set(_WRONG_TYPE) == {f.name for f in fields(RunParams)} == set(FIELD_RULES)
    for name, value in _WRONG_TYPE.items():
        with pytest.raises(InputError) as err:
            RunParams(**{name: value})
        said = str(err.value)
        assert said.endswith(f"got {value!r}.") and {"n": "N", "kn": "K_n"}.get(name, name) in said, said


class _Recorder:
    """A fault hook that records the points a run passes, in order."""

    def __init__(self):
        self.points = []

    def at(self, point):
        self.points.append(point)


def test_a_run_passes_its_fault_points_in_order(tmp_path):
    # Defect: a point the kill tests rely on not passed where they assume (e.g. 'refined' dropped, or
    # 'commit' before the checkpoint's rename), so a kill lands elsewhere than the test says.
    hook = _Recorder()
    res = run_compression(tmp_path / "r", SMALL, faults=hook)
    n = len(res.rows)
    assert [p for p in hook.points if p != "append"] == ["start", *["checkpoint", "commit"] * n, "refined"]
    # 'append' only inside a commit (after its checkpoint, before its end), and at least once: the first
    # commit writes states.csv whole, the next one appends.
    appends = [i for i, p in enumerate(hook.points) if p == "append"]
    assert appends and all(hook.points[i - 1] == "checkpoint" and hook.points[i + 1] == "commit" for i in appends)
    assert hook.points[4] == "append"


def test_kill_at_refuses_a_point_no_run_passes():
    from jamkit.runs import KillAt

    with pytest.raises(InputError, match="unknown kill point 'comit'"):
        KillAt.parse("comit:2")


def test_states_are_read_below_the_run_machinery():
    # Defect (issue 22): the reader of states.csv living in the run machinery, so that the plots and the
    # teaching Space, which read it, sit above the runs and the protocols.
    from test_imports import import_edges, module_files  # pytest's own module: its parse cache is shared

    graph = import_edges(module_files())
    seen, todo = set(), ["jamkit.records"]
    while todo:
        for b in graph[todo.pop()] - seen:
            seen.add(b)
            todo.append(b)
    assert not {m for m in seen if m.split(".")[1] in ("runs", "protocols", "relax", "plot", "space")}, seen
    import jamkit.records
    import jamkit.runs

    assert jamkit.runs.read_states is jamkit.records.read_states
