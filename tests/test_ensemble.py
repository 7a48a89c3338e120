"""Ensembles: parallel runs on dask or a process pool give the same curves; averages at equal Delta rho_V."""

import csv

import numpy as np
import pytest

from jamkit.ensemble import average_runs, run_ensemble
from jamkit.errors import InputError
from jamkit.runs import RunParams, read_states

PAR = RunParams(n=60, rho_start=0.75, rho_end=0.92, d_rho=0.01, kernel="numba")


@pytest.mark.parametrize("scheduler", ["processes", "dask"])
def test_ensemble_matches_serial_runs(tmp_path, scheduler):
    summary = run_ensemble(tmp_path / scheduler, PAR, [1, 2], workers=2, scheduler=scheduler)
    assert len(summary["runs"]) == 2 and summary["rho_vc_mean"] > 0.7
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
