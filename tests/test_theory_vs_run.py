"""Theory against a real frictionless compression run (issue 4, point 4).

Eq. 16 with z = 2 N_C / N (rattlers included) is an algebraic rewriting of the branch-vector pressure
of Eq. 10 over disk-disk contacts, so the two agree to round-off: each is a sum of ~N_C positive terms
of similar size, so the relative round-off is ~ sqrt(N_C) eps < 1e-13; we allow 1e-12. Eqs. 21 and 29
add assumptions (independence of D and U; linear <U>) and are only shown, with a sanity band.
"""

import json
import math

import pytest

from jamkit.runs import RunParams, read_states, run_compression
from jamkit.theory_check import check_run, compare_states


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    d = tmp_path_factory.mktemp("run") / "r"
    run_compression(d, RunParams(n=150, seed=2, rho_start=0.75, rho_end=1.0, d_rho=0.01, kernel="numba"))
    return d


def test_eq16_equals_branch_pressure_to_round_off(run):
    meta = json.loads((run / "run.json").read_text())
    rows = compare_states(read_states(run), size_ratio=1.4, big_fraction=0.5, rho_vc=meta["jamming"]["rho_vc"])
    jammed = [r for r in rows if r["delta_rho_v"] > 0 and r["p_stress_branch"] > 0]
    assert len(jammed) >= 10
    for r in jammed:
        assert abs(r["rel_eq16_vs_branch"]) < 1e-12
        # Approximate forms: finite and within 50 % (they are shown state by state by theory-check).
        assert math.isfinite(r["rel_eq21_vs_p_star"]) and abs(r["rel_eq21_vs_p_star"]) < 0.5
        assert math.isfinite(r["rel_eq29_vs_p_star"]) and abs(r["rel_eq29_vs_p_star"]) < 0.5


def test_theory_check_command_output(run):
    text = check_run(run)
    assert "rel_eq16_vs_branch" in text and len(text.splitlines()) > 10
    data = json.loads(check_run(run, as_json=True))
    assert isinstance(data, list) and "p_eq29" in data[-1]
