"""The jamming point: the run's own bracket, its cost, the extrapolation P* -> 0, the pressure-targeted
jamming packing, log-spaced steps above it with loud flags, and the stepwise loose start."""

from __future__ import annotations

import math
import warnings
from types import SimpleNamespace

import numpy as np
import pytest

from jamkit.cli import _params_from_args, build_parser
from jamkit.io import load_packing
from jamkit.measure import contacts, is_jammed, measure, rattlers
from jamkit.protocols import (
    JAMMING_MAX_HALVINGS,
    LOG_STEP_START,
    PressureDropWarning,
    compress,
    extrapolate_jamming,
    jam_at_pressure,
    refine_jamming,
)
from jamkit.protocols.jamming import _Trials
from jamkit.protocols.steps import step_flag as _flag
from jamkit.relax import relax
from jamkit.runs import RunParams, read_states, run_compression
from jamkit.scenarios import loose

# --- the run's own jamming point ---------------------------------------------------------------------

@pytest.fixture(scope="module")
def frictional_run(tmp_path_factory):
    """mu = 10, coarse steps: the regime where the old refinement walked past the run's first jammed
    state (issue 9: jammed states with Delta rho_V < 0)."""
    d = tmp_path_factory.mktemp("run") / "mu10"
    par = RunParams(n=100, mu=10.0, seed=2, rho_start=0.62, rho_end=0.82, d_rho=0.02, kernel="numba",
                    jamming_precision=1e-4)
    res = run_compression(d, par)
    return par, res, read_states(d)


def test_run_jamming_point_lies_in_the_runs_own_bracket(frictional_run):
    par, res, s = frictional_run
    jammed = s["p_star"] > 1e-8
    k = int(np.argmax(jammed))
    assert k > 0, "the run must start unjammed for this test"
    rho_vc = res.jamming["rho_vc"]
    assert s["rho_v"][k - 1] < rho_vc < s["rho_v"][k]
    # Every jammed state of the run sits above its jamming point.
    assert np.all(s["delta_rho_v"][jammed] > 0)
    assert np.all(s["delta_rho_v"][~jammed & (np.arange(s["rho_v"].size) < k)] < 0)


def test_run_jamming_search_does_not_rewalk(frictional_run):
    """Cost: bisection only, at most JAMMING_MAX_HALVINGS trials (fewer than ceil(log2(d_rho /
    precision)) = 8 here), not a walk in precision steps (the old refinement took up to 200 more)."""
    par, res, _ = frictional_run
    assert res.jamming["n_relaxations"] <= min(JAMMING_MAX_HALVINGS,
                                               math.ceil(math.log2(par.d_rho / par.jamming_precision)))


def test_an_unconverged_trial_moves_neither_end():
    """A trial that cannot reach equilibrium within its step limit is not a static state: the search
    stops there and reports the bracket it had, with the run's own jammed state as the packing."""
    states = []
    for st in compress(loose(60, seed=1), 1.0, 0.02, kernel="numba"):
        states.append(st)
        if is_jammed(st.measures["p_star"]):
            break
    lower, upper = states[-2], states[-1]
    jp = refine_jamming(lower.packing, upper.rho_v, upper.packing, precision=1e-4, kernel="numba", trial_steps=2)
    assert jp.n_relaxations == 1 and jp.n_unconverged == 1
    assert jp.bracket == (lower.rho_v, upper.rho_v) and jp.packing is upper.packing


def test_refine_rejects_a_bracket_that_is_not_one():
    p = loose(30, seed=1)
    with pytest.raises(ValueError, match="unjammed lower state"):
        refine_jamming(p, 0.45, p, precision=1e-3, kernel="numpy")


# --- extrapolation P*(rho_V) -> 0 ----------------------------------------------------------------------

def test_extrapolation_lands_in_the_bisected_bracket():
    """Frictionless, bisected to 1e-6: the jammed trials within a few 1e-6 of jamming share one contact
    network, on which P* is linear in rho_V for linear springs, so the line through the first three
    must reach zero inside the final bracket (to within one more bracket width for the curvature that
    contact changes add). A line through all jammed points (slope growing with rho_V) misses it."""
    states = []
    for st in compress(loose(120, seed=1), 1.0, 0.01, kernel="numba"):
        states.append(st)
        if is_jammed(st.measures["p_star"]):
            break
    jp = refine_jamming(states[-2].packing, states[-1].rho_v, states[-1].packing, precision=1e-6,
                        kernel="numba", max_halvings=None)
    lo, hi = jp.bracket
    assert jp.rho_vc_extrapolated is not None
    assert lo - (hi - lo) <= jp.rho_vc_extrapolated <= hi


def test_extrapolation_ignores_unjammed_states_and_needs_two_points():
    assert extrapolate_jamming([0.80, 0.81], [0.0, 1e-3]) is None
    assert extrapolate_jamming([0.80, 0.81, 0.82], [0.0, 0.0, 1e-3]) is None


# --- pressure-targeted jamming packing -------------------------------------------------------------

@pytest.fixture(scope="module")
def targeted():
    return jam_at_pressure(loose(64, seed=3, boundary="periodic"), 1e-5, d_rho=0.01, kernel="numba")


def test_pressure_targeted_packing_is_jammed_and_at_least_isostatic(targeted):
    """A jammed (rigid) frictionless periodic packing of N' non-rattlers needs N_c >= 2 (N' - 1) + 1
    contacts (2 N' coordinates minus 2 global translations, plus one for the box); its pressure must be
    in the window and stay there when re-relaxed ten times tighter (a static state, not a snapshot)."""
    p = targeted.packing
    assert targeted.kind == "pressure-targeted"
    c = contacts(p)
    rat = rattlers(p, c)
    n_prime = p.n - int(rat.sum())
    keep = ~rat[c.pairs[:, 0]] & ~rat[c.pairs[:, 1]]
    assert int(keep.sum()) >= 2 * (n_prime - 1) + 1
    q, rep = relax(p, tol=1e-7, kernel="numba")
    assert 0.5e-5 <= measure(q)["p_star"] <= 2e-5


def test_pressure_targeted_packing_sits_just_above_its_extrapolated_jamming(targeted):
    """P* = a (rho_V - rho_VC) with a ~ 0.3-0.5 for these disks (K_U ~ 0.35): at P* ~ 1e-5 the packing is
    ~ 3e-5 above rho_VC; the bound 1e-3 allows a slope 30x smaller and must still hold."""
    gap = targeted.rho_packing - targeted.rho_vc_extrapolated
    assert 0 < gap < 1e-3


def test_pressure_target_below_the_zero_threshold_is_refused():
    with pytest.raises(ValueError, match="zero-pressure threshold"):
        jam_at_pressure(loose(20, seed=1, boundary="periodic"), 1e-8, kernel="numpy")


# --- log-spaced steps ---------------------------------------------------------------------------------

def test_log_steps_give_p_linear_in_delta_rho(targeted):
    """Above a jamming packing P* grows linearly with Delta rho_V (linear springs, O'Hern et al. 2003):
    the log-log slope over 1e-6 .. 1e-3 (from the extrapolated rho_VC) is 1. At N = 64 each contact
    added changes the stiffness a by ~1/N_c ~ 1 %; even a 25 % change over three decades moves the
    slope by log10(1.25) / 3 = 0.03, so |slope - 1| < 0.1 has a 3x margin."""
    rho_j = targeted.rho_vc_extrapolated
    states = list(compress(targeted.packing, rho_j + 1e-3, log_steps=2, rho_jamming=rho_j, kernel="numba"))
    d = np.array([s.rho_v for s in states[1:]]) - rho_j
    ps = np.array([s.measures["p_star"] for s in states[1:]])
    assert d[0] == pytest.approx(LOG_STEP_START, rel=1e-6) or d[0] > LOG_STEP_START
    assert all(s.flag == "" for s in states)
    slope = np.polyfit(np.log10(d), np.log10(ps), 1)[0]
    assert abs(slope - 1) < 0.1


def test_a_log_steps_run_starts_at_the_target_pressure(tmp_path):
    """RunParams(log_steps=K): the recorded start is a pressure-targeted jamming packing (P* within a
    factor 2 of 1e-7), and every later state is jammed, at Delta rho_V = 1e-6 * 10^(k/K) above it."""
    res = run_compression(tmp_path / "log", RunParams(n=64, seed=1, boundary="periodic", rho_start=0.80,
                                                      rho_end=0.86, d_rho=0.01, log_steps=2, kernel="numba"))
    rho = np.array([r["rho_v"] for r in res.rows])
    ps = np.array([r["p_star"] for r in res.rows])
    assert 0.5e-7 <= ps[0] <= 2e-7
    assert all(is_jammed(p) for p in ps)
    np.testing.assert_allclose(rho[1:4] - rho[0], [1e-6, 10 ** -5.5, 1e-5], rtol=1e-6)
    # The run's jamming point is that start, and the excess density is measured from it.
    assert res.jamming["kind"] == "pressure-targeted" and res.jamming["rho_vc"] == rho[0]
    np.testing.assert_allclose([r["delta_rho_v"] for r in res.rows], rho - rho[0], rtol=0, atol=1e-15)


def test_an_unconverged_step_is_flagged_loudly(monkeypatch):
    """A relaxation that hits its step limit (twice) may lower the pressure: it must not pass silently."""
    import jamkit.protocols.kinds as protocols  # the non-affine step relaxes here

    real = protocols.relax

    def starved(p, **kw):
        kw["max_steps"] = 3
        return real(p, **kw)

    # Periodic: shrinking a box rescales positions, so starved relaxations never leave disks behind a wall.
    start = loose(40, seed=1, boundary="periodic")
    monkeypatch.setattr(protocols, "relax", starved)
    with pytest.warns(PressureDropWarning, match="did not converge"):
        states = list(compress(start, 0.5, 0.05, kernel="numpy", relax_start=False))
    assert any("relaxation did not converge" in s.flag for s in states[1:])


def test_a_pressure_drop_is_flagged_and_announced_after_a_failed_relaxation():
    failed = SimpleNamespace(converged=False, residual=3e-3, steps=400_000)
    with pytest.warns(PressureDropWarning, match="did not converge and pressure fell"):
        assert _flag(failed, {"p_star": 1e-3}, {"p_star": 5e-4}, 7) == "relaxation did not converge; pressure fell"
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        # After a converged relaxation a fall is a rearrangement: flagged, not announced.
        assert _flag(None, {"p_star": 1e-3}, {"p_star": 5e-4}, 7) == "pressure fell"
        assert _flag(None, {"p_star": 0.0}, {"p_star": 0.0}, 7) == ""   # unjammed: nothing to fall
        assert _flag(None, {"p_star": 1e-4}, {"p_star": 2e-4}, 7) == ""


def test_log_steps_refuse_an_end_below_the_first_step():
    p = loose(20, seed=1)
    with pytest.raises(ValueError, match="first log step"):
        next(compress(p, p.rho_v + 1e-7, log_steps=3, kernel="numpy"))


# --- stepwise loose start --------------------------------------------------------------------------

def test_stepwise_start_is_the_paper_path(tmp_path):
    """The stepwise start at rho_start is the packing a recorded compression from the loose rho_V = 0.4
    start reaches at rho_start (same steps, same path: equal to round-off); the affine squeeze of the
    default start is not."""
    kw = dict(n=60, mu=0.5, seed=4, d_rho=0.02, kernel="numba")
    full = run_compression(tmp_path / "full", RunParams(rho_start=0.4, rho_end=0.62, **kw))
    step = run_compression(tmp_path / "step", RunParams(rho_start=0.6, rho_end=0.62, stepwise_start=True, **kw))
    squeezed = run_compression(tmp_path / "sq", RunParams(rho_start=0.6, rho_end=0.62, **kw))
    i = [r["index"] for r in full.rows if abs(r["rho_v"] - 0.6) < 1e-9]
    assert len(i) == 1
    ref = load_packing(full.directory / "packings" / f"state_{i[0]:05d}.npz")
    got = load_packing(step.directory / "packings" / "state_00000.npz")
    other = load_packing(squeezed.directory / "packings" / "state_00000.npz")
    # Both paths apply the same stretch ratios to the same floats: only the start's re-relaxation
    # (which stops at once) separates them, so 1e-12 d_S is round-off with room to spare.
    np.testing.assert_allclose(got.positions, ref.positions, rtol=0, atol=1e-12)
    assert np.abs(other.positions - ref.positions).max() > 1e-3


def test_cli_passes_the_new_run_options():
    a = build_parser().parse_args(["compress", "--n", "10", "--stepwise-start", "--log-steps", "4", "--out", "x"])
    given = _params_from_args(a)
    assert given["stepwise_start"] is True and given["log_steps"] == 4
    assert "stepwise_start" not in _params_from_args(build_parser().parse_args(["compress", "--out", "x"]))


def test_refinement_starts_from_the_stored_lower_state_springs_included(tmp_path):
    """The run stores its bracket as packing files; refining from the stored lower state must be the
    same as refining from the state in memory, tangential springs included. Dropping the springs (the
    defect this guards against) changes the first trial, so the comparison can fail."""
    from jamkit.io import save_packing

    states = []
    for st in compress(loose(80, seed=3, mu=0.5), 1.0, 0.02, kernel="numba"):
        states.append(st)
        if is_jammed(st.measures["p_star"]):
            break
    lower, upper = states[-2].packing, states[-1]
    assert lower.spring_pairs is not None and len(lower.spring_pairs) > 0
    save_packing(lower, tmp_path / "lower.npz")
    stored = load_packing(tmp_path / "lower.npz")
    a = refine_jamming(lower, upper.rho_v, upper.packing, precision=1e-4, kernel="numba", max_halvings=1)
    b = refine_jamming(stored, upper.rho_v, upper.packing, precision=1e-4, kernel="numba", max_halvings=1)
    assert (a.bracket, a.p_star, a.n_relaxations) == (b.bracket, b.p_star, 1)
    # The first trial itself, from memory, from the file, and from the file without springs.
    trial = _Trials("fire", 1e-6, "numba", False)
    mid = 0.5 * (lower.rho_v + upper.rho_v)
    qa, qb = trial(lower, mid)[0], trial(stored, mid)[0]
    qc = trial(stored.replace(spring_pairs=None, spring_vectors=None, wall_springs=None), mid)[0]
    assert np.array_equal(qa.positions, qb.positions)
    assert not np.array_equal(qa.positions, qc.positions)
