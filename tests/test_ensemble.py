"""Ensembles: parallel runs on dask or a process pool give the same curves; averages at equal Delta rho_V;
no mean silently over fewer runs; a dead worker is retried once or reported; one ensemble per directory."""

import csv
import json
import os

import numpy as np
import pytest

from jamkit.cli import main
from jamkit.ensemble import average_runs, run_ensemble, run_ensemble_from
from jamkit.errors import InputError, RunDirectoryError
from jamkit.runs import RunParams, acquire_lock, read_states
from jamkit.runs.faults import KillAt, install


@pytest.fixture
def kill_at():
    """Install a KillAt hook for this process (the ensemble hands it to every worker); removed after."""
    yield lambda spec, token=None: install(KillAt.parse(spec, None if token is None else str(token)))
    install(None)

PAR = RunParams(n=60, rho_start=0.75, rho_end=0.92, d_rho=0.01, kernel="numba")
# N = 48 frictionless: seed 2 jams at rho_VC = 0.784, seed 1 at 0.790 (measured with rho_end = 0.86);
# a run ending at 0.787 brackets the first and not the second (margins 0.003, 30x the precision 1e-4).
SPLIT = RunParams(n=48, rho_start=0.72, rho_end=0.787, d_rho=0.02, kernel="numpy")


@pytest.mark.parametrize("scheduler", ["processes", "dask"])
def test_ensemble_matches_serial_runs(tmp_path, scheduler):
    summary = run_ensemble(tmp_path / scheduler, PAR, [1, 2], workers=2, scheduler=scheduler)
    assert summary["n_runs"] == summary["rho_vc_n"] == summary["curves_n"] == 2 and summary["rho_vc_mean"] > 0.7
    assert summary["scheduler"].startswith({"processes": "process pool", "dask": "dask LocalCluster"}[scheduler])
    with open(tmp_path / scheduler / "ensemble.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert rows and float(rows[-1]["n_runs"]) == 2
    # Determinism: the same seed gives the same states whichever process ran it.
    a = read_states(tmp_path / scheduler / "seed_0001")
    b = read_states(summary["runs"][0])
    np.testing.assert_array_equal(a["p_star"], b["p_star"])


def test_average_of_identical_runs_is_the_run(tmp_path):
    run_ensemble(tmp_path / "e", PAR, [3], workers=1, scheduler="processes")
    d = tmp_path / "e" / "seed_0003"
    avg = average_runs([d, d], grid_step=0.01)
    s = read_states(d)
    np.testing.assert_allclose(avg["p_star"], np.interp(avg["delta_rho_v"], s["delta_rho_v"], s["p_star"]))
    assert np.all(avg["p_star_sem"] == 0)


def test_bad_ensemble_input(tmp_path):
    with pytest.raises(InputError):
        run_ensemble(tmp_path, PAR, [], workers=1)
    with pytest.raises(InputError):
        run_ensemble(tmp_path, PAR, [1, 1], workers=1)


def test_a_run_without_jamming_point_is_named_and_not_averaged(tmp_path, capsys):
    # Defect: rho_VC averaged over the runs that have one while the summary says "ensemble of 2 runs".
    out = tmp_path / "e"
    assert main(["ensemble", "--n", "48", "--rho-start", "0.72", "--rho-end", "0.787", "--d-rho", "0.02",
                 "--kernel", "numpy", "--seeds", "2", "--first-seed", "1", "--workers", "2",
                 "--scheduler", "processes", "--out", str(out)]) == 0
    s = json.loads((out / "ensemble.json").read_text())
    assert s["n_runs"] == 2 and s["rho_vc_n"] == s["z_c_n"] == s["curves_n"] == 1
    assert [os.path.basename(x) for x in s["no_jamming_point"]] == ["seed_0001"]
    jam2 = json.loads((out / "seed_0002" / "run.json").read_text())["jamming"]
    assert s["rho_vc_mean"] == jam2["rho_vc"] and s["rho_vc_sem"] is None
    printed = capsys.readouterr().out
    assert "over 1 runs" in printed and "no jamming point in the range): seed_0001" in printed


def test_a_killed_worker_is_retried_once_and_resumes(tmp_path, kill_at):
    # Defect: a dead process-pool worker ends the ensemble in a BrokenProcessPool traceback.
    ref = run_ensemble(tmp_path / "ref", SPLIT, [2], workers=1, scheduler="processes")
    kill_at("commit:2", tmp_path / "killed-once")
    s = run_ensemble(tmp_path / "e", SPLIT, [2], workers=1, scheduler="processes")
    assert (tmp_path / "killed-once").exists()  # the hook did kill a worker
    assert [os.path.basename(x) for x in s["retried"]] == ["seed_0002"] and not s["failed"]
    assert s["rho_vc_mean"] == ref["rho_vc_mean"]
    assert (tmp_path / "e" / "seed_0002" / "states.csv").read_bytes() == \
        (tmp_path / "ref" / "seed_0002" / "states.csv").read_bytes()


def test_a_worker_that_dies_twice_is_reported_in_one_line(tmp_path, kill_at, capsys):
    kill_at("commit:1")  # every worker process dies at its first commit
    out = tmp_path / "e"
    rc = main(["ensemble", "--n", "20", "--rho-start", "0.5", "--rho-end", "0.6", "--d-rho", "0.05",
               "--kernel", "numpy", "--seeds", "1", "--workers", "1", "--scheduler", "processes", "--out", str(out)])
    err = capsys.readouterr().err
    report = [line for line in err.splitlines() if line.startswith("jamkit: error")]
    assert rc == 1 and len(report) == 1 and "Traceback" not in err
    assert "1 of 1 runs failed: seed_0000: its worker process died twice" in report[0]
    assert json.loads((out / "ensemble.json").read_text())["failed"]


def test_one_ensemble_per_directory(tmp_path):
    # Defect: two ensembles into one --out both run.
    d = tmp_path / "e"
    d.mkdir()
    fd = acquire_lock(d / "ensemble.lock", "held by the test")
    try:
        with pytest.raises(RunDirectoryError, match="another jamkit ensemble"):
            run_ensemble(d, SPLIT, [1], workers=1, scheduler="processes")
    finally:
        os.close(fd)
    assert not (d / "seed_0001").exists()


def test_ensemble_from_start_packings(tmp_path, capsys):
    # One run per start file; a start that is already jammed is named, not averaged as if at rho_VC.
    from jamkit.io import save_packing
    from jamkit.scenarios import dense, loose

    loose_f, jammed_f = tmp_path / "loose.npz", tmp_path / "jammed.npz"
    save_packing(loose(40, 1, rho_v=0.45), loose_f)
    save_packing(dense(40, 0.9, 1, kernel="numpy"), jammed_f)
    out = tmp_path / "e"
    assert main(["ensemble", "--from", str(loose_f), str(jammed_f), "--rho-end", "0.95", "--d-rho", "0.05",
                 "--kernel", "numpy", "--workers", "1", "--scheduler", "processes", "--out", str(out)]) == 0
    s = json.loads((out / "ensemble.json").read_text())
    assert s["starts"] == [str(loose_f), str(jammed_f)] and s["n_runs"] == 2 and s["rho_vc_n"] == 1
    assert [os.path.basename(x) for x in s["jammed_at_start"]] == ["start_0001"]
    meta = json.loads((out / "start_0000" / "run.json").read_text())
    assert meta["params"]["n"] == 40 and meta["start"]["file"] == str(loose_f.resolve())
    assert "start already jammed" in capsys.readouterr().out
    with pytest.raises(InputError):
        run_ensemble_from(tmp_path / "x", [])


def test_a_given_dask_client_or_scheduler_address_is_used_and_recorded(tmp_path):
    # Defect: the runs silently go to a fresh LocalCluster (or a process pool) instead of the user's dask.
    distributed = pytest.importorskip("dask.distributed")
    par = RunParams(n=20, rho_start=0.5, rho_end=0.6, d_rho=0.05, kernel="numpy")
    # A cheap in-process scheduler with one single-threaded worker stands in for a remote one.
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                                  dashboard_address=":0") as cluster, distributed.Client(cluster) as client:
        lines = []
        s = run_ensemble(tmp_path / "c", par, [1], client=client, announce=lines.append)
        assert s["scheduler"] == f"dask scheduler ({cluster.scheduler_address})" and s["dashboard"]
        assert lines and cluster.scheduler_address in lines[0] and s["dashboard"] in lines[0]
        assert client.status == "running"  # the user's client is left open
        assert "one" in cluster.scheduler.task_prefixes  # the run (jamkit.ensemble._one) went through it
        s2 = run_ensemble(tmp_path / "a", par, [1], scheduler=cluster.scheduler_address)
        assert s2["scheduler"] == f"dask scheduler ({cluster.scheduler_address})"
    saved = json.loads((tmp_path / "a" / "ensemble.json").read_text())
    assert saved["scheduler"] == s2["scheduler"]
    with pytest.raises(InputError, match="scheduler must be"):
        run_ensemble(tmp_path / "x", par, [1], scheduler="threads")


CHEAP = RunParams(n=20, rho_start=0.5, rho_end=0.6, d_rho=0.05, kernel="numpy")


def test_scheduler_from_the_environment_and_the_option_wins(tmp_path, monkeypatch):
    # Defects: $JAMKIT_SCHEDULER ignored; or it overrides an explicit scheduler.
    monkeypatch.setenv("JAMKIT_SCHEDULER", "processes")
    assert run_ensemble(tmp_path / "env", CHEAP, [1], workers=1)["scheduler"].startswith("process pool")
    monkeypatch.setenv("JAMKIT_SCHEDULER", "threads")
    with pytest.raises(InputError, match="environment variable JAMKIT_SCHEDULER must be"):
        run_ensemble(tmp_path / "bad", CHEAP, [1], workers=1)
    assert not (tmp_path / "bad").exists()  # refused before anything is written
    assert run_ensemble(tmp_path / "opt", CHEAP, [1], workers=1, scheduler="processes")["scheduler"].startswith(
        "process pool")
    assert main(["ensemble", "--n", "20", "--rho-start", "0.5", "--rho-end", "0.6", "--d-rho", "0.05", "--kernel",
                 "numpy", "--seeds", "1", "--workers", "1", "--scheduler", "processes", "--out",
                 str(tmp_path / "cli")]) == 0
    monkeypatch.setenv("JAMKIT_SCHEDULER", "processes")
    assert main(["ensemble", "--n", "20", "--rho-start", "0.5", "--rho-end", "0.6", "--d-rho", "0.05", "--kernel",
                 "numpy", "--seeds", "1", "--workers", "1", "--out", str(tmp_path / "cli-env")]) == 0
    assert json.loads((tmp_path / "cli-env" / "ensemble.json").read_text())["scheduler"].startswith("process pool")


def test_progress_bar_counts_finished_runs(tmp_path, capsys):
    # Defect: a bar that never advances (or none at all) over the seeds.
    run_ensemble(tmp_path / "p", CHEAP, [1, 2], workers=1, scheduler="processes", progress=True)
    err = capsys.readouterr().err
    assert "ensemble" in err and "2/2" in err
    run_ensemble(tmp_path / "q", CHEAP, [1, 2], workers=1, scheduler="processes")
    assert "2/2" not in capsys.readouterr().err  # progress=False (the default): quiet
    # The CLI shows no bar when stderr is not a terminal (here: captured), so logs stay clean.
    assert main(["ensemble", "--n", "20", "--rho-start", "0.5", "--rho-end", "0.6", "--d-rho", "0.05", "--kernel",
                 "numpy", "--seeds", "2", "--workers", "1", "--scheduler", "processes", "--out",
                 str(tmp_path / "cli")]) == 0
    assert "2/2" not in capsys.readouterr().err


# --- refusals leave nothing behind; nothing is written into a directory jamkit did not make (issue 25) ---

def _tree(d):
    return sorted(str(p.relative_to(d)) for p in d.rglob("*"))


@pytest.mark.parametrize(("address", "via"), [
    ("tcp://127.0.0.1:1", "option"), ("tcp://no-such-host.invalid:8786", "option"),
    ("tcp://127.0.0.1:99999", "option"), ("tcp://:8786", "option"), ("tcp://127.0.0.1:1", "environment")])
def test_an_unreachable_scheduler_leaves_no_lock(tmp_path, monkeypatch, capsys, address, via):
    # Defect: the ensemble took OUT/ensemble.lock (and made OUT) before connecting, and left both behind.
    import jamkit.ensemble

    monkeypatch.setattr(jamkit.ensemble, "_CONNECT_TIMEOUT", "0.2s", raising=False)  # dask retries until then
    new, empty = tmp_path / "new" / "e", tmp_path / "empty"
    empty.mkdir()
    for out in (new, empty):
        argv = ["ensemble", "--n", "10", "--seeds", "1", "--out", str(out), "--quiet"]
        if via == "option":
            argv += ["--scheduler", address]
        else:
            monkeypatch.setenv("JAMKIT_SCHEDULER", address)
        assert main(argv) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and "cannot reach the dask scheduler" in err[0], err
    assert _tree(tmp_path) == ["empty"]  # OUT/ensemble.lock gone, and OUT's new parents too


def test_ensemble_refuses_an_unrelated_non_empty_directory(tmp_path, capsys):
    # Defect: ensemble wrote ensemble.* and seed_* into a directory it did not make (compress refuses it).
    d = tmp_path / "mine"
    d.mkdir()
    (d / "thesis.tex").write_text("keep")
    (d / "seed_0000").write_text("a file, not a run directory")
    before = _tree(d)
    assert main(["ensemble", "--n", "10", "--seeds", "1", "--out", str(d), "--scheduler", "processes",
                 "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "not a jamkit ensemble's (seed_0000, thesis.tex)" in err[0], err
    assert _tree(d) == before
    # A run directory of compress is not an ensemble either; the check runs before the lock is taken.
    run = tmp_path / "run"
    run.mkdir()
    (run / "run.json").write_text("{}")
    with pytest.raises(RunDirectoryError, match="not a jamkit ensemble's"):
        run_ensemble(run, SPLIT, [1], workers=1, scheduler="processes")
    assert _tree(run) == ["run.json"]


def test_an_ensemble_directory_is_still_accepted(tmp_path):
    # The rule must not refuse an ensemble's own directory: a killed one (lock and members, no summary)
    # resumes, and so does a finished one (plus its plot).
    d = tmp_path / "e"
    (d / "seed_0002").mkdir(parents=True)
    (d / "ensemble.lock").write_text("")
    s = run_ensemble(d, SPLIT, [2], workers=1, scheduler="processes")
    assert s["n_runs"] == 1 and not s["failed"]
    (d / "ensemble.png").write_bytes(b"")
    assert run_ensemble(d, SPLIT, [2], workers=1, scheduler="processes")["n_runs"] == 1


# --- retried lists exactly the runs that ran again (issue 25) ---------------------------------------

def test_retried_names_only_runs_that_ran_again_on_a_process_pool(tmp_path, kill_at):
    # Defect: when a worker died, every run still in the broken pool was reported "retried", also the
    # ones that had not started. One worker: seed 2 runs and dies at its second commit, seed 3 waits.
    kill_at("commit:2", tmp_path / "killed-once")
    s = run_ensemble(tmp_path / "e", SPLIT, [2, 3], workers=1, scheduler="processes")
    assert (tmp_path / "killed-once").exists() and not s["failed"]
    assert [os.path.basename(x) for x in s["retried"]] == ["seed_0002"]
    # A second call resumes nothing and retries nothing: the log counts the starts of this call only.
    install(None)
    assert run_ensemble(tmp_path / "e", SPLIT, [2, 3], workers=1, scheduler="processes")["retried"] == []


@pytest.mark.slow  # a LocalCluster, a killed worker and its nanny's restart: about 15 s
def test_retried_names_the_run_dask_rescheduled(tmp_path, kill_at):
    # Defect: under dask, ensemble.json said "retried": [] after dask rescheduled a run whose worker died.
    pytest.importorskip("distributed")
    kill_at("commit:2", tmp_path / "killed-once")
    s = run_ensemble(tmp_path / "e", SPLIT, [2], workers=1, scheduler="dask")
    assert (tmp_path / "killed-once").exists() and not s["failed"]
    assert [os.path.basename(x) for x in s["retried"]] == ["seed_0002"]
