"""run.json explains its jamming point: the bracket, its width and why the bisection stopped; whether a
trial below the run's first jammed state jammed (with friction: if none did, the refinement says it is
uninformative); Z_C read three ways, each named; rho_vc_extrapolated whenever two jammed states exist,
checked against the bracket. Each field is held to what the run directory's own files say
(states.csv, packings/jamming.npz), not to the code that wrote it."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from jamkit.io import load_packing
from jamkit.measure import is_jammed, measure
from jamkit.protocols import (
    JAMMING_MAX_HALVINGS,
    STOP_REASONS,
    JammingPoint,
    Refinement,
    compress,
    extrapolate_contact_number,
    refine_jamming,
)
from jamkit.runs import RunParams, read_states, run_compression
from jamkit.scenarios import loose


@pytest.fixture(scope="module")
def bracket():
    """The last unjammed and first jammed state of a small frictionless compression."""
    states = []
    for st in compress(loose(60, seed=1), 1.0, 0.02, kernel="numba"):
        states.append(st)
        if is_jammed(st.measures["p_star"]):
            break
    return states[-2], states[-1]


def test_the_bisection_says_why_it_stopped(bracket):
    lower, upper = bracket
    width = upper.rho_v - lower.rho_v
    args = (lower.packing, upper.rho_v, upper.packing)
    # One halving makes the bracket w/2 <= 0.6 w: it stops on its width after one trial.
    wide = refine_jamming(*args, precision=0.6 * width, kernel="numba", max_halvings=None)
    assert (wide.stopped, wide.n_relaxations) == ("converged_width", 1)
    # A budget of one trial, far from a precision of 1e-9: the budget stops it.
    budget = refine_jamming(*args, precision=1e-9, kernel="numba", max_halvings=1)
    assert (budget.stopped, budget.n_relaxations) == ("step_budget", 1)
    # Two FIRE steps cannot relax a trial: it stops at the first, which moves neither end.
    stuck = refine_jamming(*args, precision=1e-4, kernel="numba", trial_steps=2)
    assert (stuck.stopped, stuck.n_unconverged, stuck.bracket) == ("trial_not_converged", 1, (lower.rho_v, upper.rho_v))
    assert stuck.jammed_trials == 0 and wide.as_dict()["bracket_width"] == pytest.approx(width / 2, rel=1e-12)


def test_contact_number_is_extrapolated_along_the_square_root_law():
    p = np.array([1e-5, 4e-5, 1e-4, 0.05])
    z = 3.5 + 2.0 * np.sqrt(p)
    z[-1] = 9.0  # far above jamming: not among the three of lowest P*
    assert extrapolate_contact_number(p, z) == pytest.approx(3.5, abs=1e-9)
    assert extrapolate_contact_number([0.0, 1e-4, 1e-4], [1.0, 3.6, 3.6]) is None  # one pressure only
    assert extrapolate_contact_number([0.0, 1e-4, 4e-4], [1.0, 3.52, 3.54]) == pytest.approx(3.5, abs=1e-9)


@pytest.fixture(scope="module", params=[0.0, 10.0], ids=["mu0", "mu10"])
def run(request, tmp_path_factory):
    d = tmp_path_factory.mktemp("run") / f"mu{request.param:g}"
    par = RunParams(n=60, mu=request.param, seed=2, rho_start=0.62, rho_end=0.86, d_rho=0.02, kernel="numba",
                    jamming_precision=1e-4)
    run_compression(d, par)
    return par, d


def test_run_json_explains_its_jamming_point(run):
    par, d = run
    jp = json.loads((d / "run.json").read_text())["jamming"]
    s = read_states(d)
    jammed = np.flatnonzero(s["p_star"] > 1e-8)
    first = int(jammed[0])
    lo, hi = jp["bracket"]
    assert jp["bracket_width"] == pytest.approx(hi - lo, rel=1e-12)
    # Why it stopped, held to the numbers it reports.
    assert jp["stopped"] in STOP_REASONS and jp["stopped_because"]
    if jp["stopped"] == "converged_width":
        assert hi - lo <= par.jamming_precision
    elif jp["stopped"] == "step_budget":
        assert jp["n_relaxations"] == JAMMING_MAX_HALVINGS and hi - lo > par.jamming_precision
    else:
        assert jp["n_unconverged"] >= 1
    # A trial below the first jammed state jammed exactly when the bracket's top came down from it.
    assert jp["trial_below_first_jammed_jammed"] == (hi < s["rho_v"][first] - 1e-12)
    if par.mu > 0 and not jp["trial_below_first_jammed_jammed"]:
        assert any("uninformative" in n for n in jp["jamming_notes"])
    # Z_C three ways: the first jammed row of states.csv, the stored refined packing, P* -> 0.
    z = jp["z_c_readings"]
    assert z["first_jammed_state"] == s["z"][first]
    assert z["refined_packing"] == measure(load_packing(d / "packings" / "jamming.npz"))["z"] == jp["z_c"]
    assert math.isfinite(z["extrapolated_p_star_to_0"])
    assert "3.79" in jp["z_c_note"] and "extrapolated_p_star_to_0" in jp["z_c_note"]
    # Two jammed states exist (the run has more): the extrapolation is there, and checked.
    assert jammed.size >= 2 and jp["rho_vc_extrapolated"] is not None
    inside = lo <= jp["rho_vc_extrapolated"] <= hi
    assert jp["rho_vc_extrapolated_in_bracket"] == inside
    if not inside:
        assert any("outside the bracket" in n for n in jp["jamming_notes"])


def test_a_refinement_where_no_trial_jammed_says_it_is_uninformative(bracket):
    """With friction the trials can stay unjammed up to the run's first jammed state (measured in 5 of 8
    frictional runs, issue 26): then the point is that state's onset, and run.json says so."""
    lower, upper = bracket
    m = upper.measures
    jp = JammingPoint(0.5 * (lower.rho_v + upper.rho_v), m["z"], m["z_no_rattlers"], m["p_star"],
                      (lower.rho_v, upper.rho_v), upper.packing, 4, 0, "bracketed", None, upper.rho_v,
                      "step_budget", 0, ((upper.rho_v, m["p_star"]),))
    rows = [dict(rho_v=lower.rho_v, p_star=0.0, z=0.0), dict(rho_v=upper.rho_v, p_star=m["p_star"], z=m["z"])]
    rec = Refinement.of(jp, rows, 1, mu=1.0).as_record()
    assert rec["trial_below_first_jammed_jammed"] is False
    assert any("uninformative" in n and "path-dependent onset" in n for n in rec["jamming_notes"])
    assert rec["rho_vc_extrapolated"] is None and any("null" in n for n in rec["jamming_notes"])
    frictionless = Refinement.of(jp, rows, 1, mu=0.0).as_record()
    assert not any("uninformative" in n for n in frictionless.get("jamming_notes", []))
    # Two jammed states (the run's next one added): the extrapolation is computed, whatever the trials did.
    rows.append(dict(rho_v=upper.rho_v + 0.02, p_star=3 * m["p_star"], z=m["z"] + 0.1))
    two = Refinement.of(jp, rows, 1, mu=1.0).as_record()
    assert two["rho_vc_extrapolated"] == pytest.approx(upper.rho_v - 0.01, rel=1e-9)  # P* linear: 1x, 3x
