"""Theory against a real frictionless compression run (issue 4, point 4; issue 14, item 3).

Eq. 16 with z = 2 N_C / N (rattlers included) is an algebraic rewriting of the branch-vector pressure
of Eq. 10 over disk-disk contacts, so the two agree to round-off: each is a sum of ~N_C positive terms
of similar size, so the relative round-off is ~ sqrt(N_C) eps < 1e-13; we allow 1e-12.

Eqs. 21 and 29 add assumptions, and their errors are not given a band: each is a product of factors
that the saved packings determine exactly, and the test asserts that decomposition to round-off:
  1 + rel_eq21_vs_branch = <D^2><U - U^2> / <D^2 (U - U^2)>            (D and U independent)
  1 + rel_eq29_vs_p_star = (P_b / P*) (1 + rel_eq21_vs_branch) (g_20 / g) K_U x (1 - K_U x) / <U - U^2>
with P_b the branch pressure summed over the contacts, g = <D^2>/<r^2> measured, g_20 Eq. 20's value and
x = Delta rho_V. A wrong column fed to theory-check (z without rattlers, p_stress for p_wall, a <U^2>
over a different set of contacts) breaks the identity; a loose band would not notice.
"""

import json
import math

import numpy as np
import pytest

from jamkit import contacts, formulas, load_packing
from jamkit.runs import RunParams, read_states, run_compression
from jamkit.theory_check import check_run, compare_states


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    d = tmp_path_factory.mktemp("run") / "r"
    run_compression(d, RunParams(n=150, seed=2, rho_start=0.75, rho_end=1.0, d_rho=0.01, kernel="numba",
                                 save_every=1))
    return d


@pytest.fixture(scope="module")
def rows(run):
    meta = json.loads((run / "run.json").read_text())
    return compare_states(read_states(run), size_ratio=1.4, big_fraction=0.5, rho_vc=meta["jamming"]["rho_vc"])


def test_eq16_equals_branch_pressure_to_round_off(rows):
    jammed = [r for r in rows if r["delta_rho_v"] > 0 and r["p_stress_branch"] > 0]
    assert len(jammed) >= 10
    for r in jammed:
        assert abs(r["rel_eq16_vs_branch"]) < 1e-12


def test_eq21_and_eq29_errors_decompose_into_per_contact_factors(run, rows):
    g20 = float(formulas.d2_over_r2(1.4, 0.5))
    checked = 0
    for index, r in zip(read_states(run)["index"], rows):
        path = run / "packings" / f"state_{int(index):05d}.npz"
        if r["delta_rho_v"] <= 0 or r["p_stress_branch"] <= 0 or not path.is_file():
            continue
        q = load_packing(path)
        c = contacts(q)
        D, U = c.D, c.u / c.D
        w = U - U**2
        eq21 = float(np.mean(D**2) * np.mean(w) / np.mean(D**2 * w))
        assert 1 + r["rel_eq21_vs_branch"] == pytest.approx(eq21, rel=1e-11)
        p_branch = float(np.sum(q.law.kn * c.u * (c.D - c.u))) / (2 * q.boundary.area) / q.law.kn
        g = float(np.mean(D**2) / np.mean(q.radii**2))
        x, k_u = r["delta_rho_v"], r["k_u"]
        eq29 = (p_branch / r["p_star"]) * eq21 * (g20 / g) * k_u * x * (1 - k_u * x) / float(np.mean(w))
        assert 1 + r["rel_eq29_vs_p_star"] == pytest.approx(eq29, rel=1e-10)
        checked += 1
    assert checked >= 10


def test_theory_check_command_output(run):
    text = check_run(run)
    assert "rel_eq16_vs_branch" in text and len(text.splitlines()) > 10
    data = json.loads(check_run(run, as_json=True))
    assert isinstance(data, list) and "p_eq29" in data[-1]
    jammed = [row for row in data if row["delta_rho_v"] and row["delta_rho_v"] > 0]
    assert jammed and all(math.isfinite(row["rel_eq21_vs_p_star"]) for row in jammed)
