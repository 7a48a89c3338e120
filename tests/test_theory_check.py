"""jamkit.theory_check on synthetic state sets: identities to round-off, approximations sensible."""

import math
import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from jamkit import bulk_modulus, formulas, theory_check
from jamkit.theory_check import REQUIRED_KEYS, compare_states, fit_k_u, format_table, relative_difference

RHO_VC = 0.831
K_U = 0.345


def synthetic_states(seed=0, n_disks=400, deltas=(-0.02, 0.0, 0.01, 0.03, 0.06, 0.1, 0.15, 0.2),
                     wall_excess=0.01, periodic=False, with_contacts=False):
    """A fake compression run whose per-contact data obey the definitions exactly.

    Bidisperse disks (lambda = 1.4, k_B = 0.5); for each state random disk-disk contacts with reduced
    overlaps U around K_U Delta rho_V; the branch pressure is computed from its definition
    (1/2A*) sum u (D - u), the container area from rho_V. The wall pressure is the branch pressure
    plus a small boundary excess, as a real container would give. ``k_star`` is what the solver's
    :func:`jamkit.bulk_modulus` makes of the P* column. With ``with_contacts`` also returns, per state,
    the per-contact arrays (D, U) the columns were computed from.
    """
    rng = np.random.default_rng(seed)
    radii = np.where(np.arange(n_disks) % 2 == 0, 0.7, 0.5)
    area = np.pi * np.sum(radii**2)
    cols = {k: [] for k in REQUIRED_KEYS}
    per_contact = []
    for delta in deltas:
        rho = RHO_VC + delta
        a_star = area / rho
        if delta <= 0:
            z, d, u_red = 0.0, np.empty(0), np.empty(0)
        else:
            n_c = int(rng.integers(n_disks, 2 * n_disks))
            i, j = rng.integers(0, n_disks, size=(2, n_c))
            d = radii[i] + radii[j]
            u_red = K_U * delta * rng.uniform(0.5, 1.5, size=n_c)
            z = 2 * n_c / n_disks
        u = u_red * d
        per_contact.append((d, u_red))
        p_branch = np.sum(u * (d - u)) / (2 * a_star)
        p_wall = np.nan if periodic else p_branch * (1 + wall_excess)
        p_stress = p_branch * (1 + wall_excess)
        mean = (lambda a: float(np.mean(a))) if d.size else (lambda a: math.nan)
        row = dict(rho_v=rho, delta_rho_v=delta, z=z, p_wall=p_wall, p_stress=p_stress,
                   p_stress_branch=p_branch, p_star=p_stress if periodic else p_wall,
                   u_mean=mean(u_red), u2_mean=mean(u_red**2),
                   d2_over_r2=mean(d**2) / np.mean(radii**2),
                   d2u_over_r2=mean(d**2 * (u_red - u_red**2)) / np.mean(radii**2), k_star=0.0)
        for k, v in row.items():
            cols[k].append(v)
    out = {k: np.array(v, dtype=float) for k, v in cols.items()}
    if np.all(np.diff(out["rho_v"]) > 0):  # measured K* as the solver computes it (Eq. 30)
        out["k_star"] = bulk_modulus(out["rho_v"], out["p_star"])
    return (out, per_contact) if with_contacts else out


def _compare(states, **kw):
    kw = {"size_ratio": 1.4, "big_fraction": 0.5, "rho_vc": RHO_VC, **kw}
    return compare_states(states, **kw)


def _jammed(rows):
    return [r for r in rows if r["delta_rho_v"] > 0]


# ------------------------------------------------------------------------ identities ---


@settings(max_examples=15, deadline=None, database=None)
@given(st.integers(min_value=0, max_value=10_000), st.integers(min_value=20, max_value=300))
def test_eq16_equals_branch_pressure_to_round_off(seed, n_disks):
    rows = _compare(synthetic_states(seed=seed, n_disks=n_disks))
    for row in _jammed(rows):
        # Same sum, regrouped: a few ulps of relative error at most.
        assert abs(row["rel_eq16_vs_branch"]) < 1e-12


def test_unjammed_states_predict_no_pressure_and_raise_no_warnings():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        rows = _compare(synthetic_states(periodic=True))
    for row in rows:
        if row["delta_rho_v"] < 0:
            assert math.isnan(row["p_eq29"]) and math.isnan(row["k_eq30_eq29"])
        if row["delta_rho_v"] == 0:
            assert row["p_eq29"] == 0.0
        assert math.isnan(row["rel_p_wall_vs_branch"])  # periodic: no wall pressure


def test_k_u_fit_on_exact_linear_data():
    delta = np.array([-0.1, 0.0, 0.01, 0.05, 0.2, 0.4])
    u = np.where(delta > 0, 0.345 * delta, np.nan)
    assert fit_k_u(delta, u) == pytest.approx(0.345, rel=1e-15)
    states = synthetic_states()
    states["u_mean"] = np.where(states["delta_rho_v"] > 0, 0.3 * states["delta_rho_v"], np.nan)
    rows = _compare(states)
    assert rows[0]["k_u"] == pytest.approx(0.3, rel=1e-15)
    assert _compare(states, k_u=0.2)[0]["k_u"] == 0.2


def test_k_star_stencil_on_the_eq29_curve_is_exact_for_a_cubic():
    """With constant Z, Eq. 29 is the cubic P(x) = c x (1 - K_U x)(rho_C + x), x = Delta rho_V. On a
    uniform grid of step h the stencil's errors are then known exactly (P1, P2, P3 the derivatives):
    central differences give P1 + P3 h^2 / 6 inside, the first-order ends give P1 + P2 h / 2 + P3 h^2 / 6
    at x_0 and P1 - P2 h / 2 + P3 h^2 / 6 at x_N. Eq. 30 multiplies by rho_C + x. Theory-check's K* on
    the Eq. 29 curve and the runs' K* (:func:`jamkit.bulk_modulus` on P*(rho_V)) must both equal this to
    round-off; a second-order end or any other stencil in either place is off by O(P2 h), ~1e-2 relative
    at the ends here. (Replaces a test that compared theory-check's finite difference with a copy of it.)"""
    h = 0.005
    delta = 0.01 + h * np.arange(40)
    states = synthetic_states(deltas=tuple(delta))
    z = 4.0
    states["z"] = np.full_like(delta, z)
    g = formulas.d2_over_r2(1.4, 0.5)
    c = g * K_U * z / (4 * np.pi)
    # P = c (rho_C x + (1 - K_U rho_C) x^2 - K_U x^3)
    d1 = c * (RHO_VC + 2 * (1 - K_U * RHO_VC) * delta - 3 * K_U * delta**2)
    d2 = c * (2 * (1 - K_U * RHO_VC) - 6 * K_U * delta)
    d3 = -6 * K_U * c
    slope = d1 + d3 * h**2 / 6
    slope[0] = d1[0] + d2[0] * h / 2 + d3 * h**2 / 6
    slope[-1] = d1[-1] - d2[-1] * h / 2 + d3 * h**2 / 6
    expected = (RHO_VC + delta) * slope
    got = np.array([r["k_eq30_eq29"] for r in _compare(states, k_u=K_U)])
    np.testing.assert_allclose(got, expected, rtol=1e-11)
    p29 = formulas.p_star_eq29(z, RHO_VC, delta, K_U, g)
    np.testing.assert_allclose(bulk_modulus(RHO_VC + delta, p29), expected, rtol=1e-11)
    assert abs(slope[0] / d1[0] - 1) > 1e-3  # not vacuous: the end error is resolved


# ------------------------------------------------------------------- approximations ---


def test_approximation_errors_follow_from_the_per_contact_terms():
    """The error of each approximate form is a known function of the contacts, so assert that instead
    of a band. Eq. 21 sets <D^2 (U - U^2)> = <D^2><U - U^2>: relative to the exact Eq. 16 its error is
    -Cov(D^2, U - U^2) / <D^2 (U - U^2)>. Eq. 29 (with Eq. 20's <D^2>/<r^2>, as p_eq21_eq20) further sets
    <U> - <U^2> = K_U x (1 - K_U x): their ratio is K_U x (1 - K_U x) / (<U> - <U^2>). Both are computed
    here from the raw contacts. Round-off: sums of <= 800 terms, ~1e-13 relative; we allow 1e-11.
    (Replaces bands of 5 % and 30 % and an assertion of the wall excess the generator injects.)"""
    states, per_contact = synthetic_states(with_contacts=True)
    rows = _compare(states, k_u=K_U)
    n_checked = 0
    for row, (d, u) in zip(rows, per_contact):
        if row["delta_rho_v"] <= 0:
            continue
        for key in ("p_eq21", "p_eq21_eq20", "p_eq29", "k_eq30_eq29"):
            assert math.isfinite(row[key]) and row[key] > 0, key
        w = u - u**2
        d2 = d**2
        cov = float(np.mean(d2 * w) - np.mean(d2) * np.mean(w))
        assert row["rel_eq21_vs_branch"] == pytest.approx(-cov / float(np.mean(d2 * w)), rel=1e-11, abs=1e-14)
        x = row["delta_rho_v"]
        assert row["p_eq29"] / row["p_eq21_eq20"] == pytest.approx(
            K_U * x * (1 - K_U * x) / float(np.mean(u) - np.mean(u**2)), rel=1e-11)
        assert row["d2_over_r2_eq20"] == pytest.approx(146 / 37, rel=1e-15)  # Eq. 20 at lambda = 1.4
        n_checked += 1
    assert n_checked >= 5


def test_relative_difference_conventions():
    got = relative_difference([0.0, 1.0, 2.0, np.nan, -1.0], [0.0, 0.0, 1.0, 1.0, 0.0])
    assert got[0] == 0.0 and got[1] == np.inf and got[2] == 1.0 and np.isnan(got[3]) and got[4] == -np.inf


def test_format_table():
    rows = _compare(synthetic_states())
    text = format_table(rows)
    lines = text.splitlines()
    assert "rel_eq16_vs_branch" in lines[0]
    assert len(lines) == 2 + len(rows) + 1
    assert "nan" in text and "K_U =" in lines[-1]
    assert format_table(rows, columns=("rho_v",)).splitlines()[0].strip() == "rho_v"
    with pytest.raises(ValueError, match="lack the columns"):
        format_table(rows, columns=("no_such_column",))


# --------------------------------------------------------------------- bad inputs ---


def test_missing_keys():
    states = synthetic_states()
    del states["z"], states["k_star"]
    with pytest.raises(ValueError, match=r"missing the columns \['z', 'k_star'\]"):
        _compare(states)


def test_mismatched_lengths():
    states = synthetic_states()
    states["z"] = states["z"][:-1]
    with pytest.raises(ValueError, match="same length"):
        _compare(states)


def test_not_one_dimensional_and_not_numeric():
    states = synthetic_states()
    states["z"] = np.ones((2, 4))
    with pytest.raises(ValueError, match="must be 1-D"):
        _compare(states)
    states = synthetic_states()
    states["z"] = ["a"] * len(states["rho_v"])
    with pytest.raises(ValueError, match="numeric"):
        _compare(states)


def test_not_a_mapping_and_empty():
    with pytest.raises(ValueError, match="mapping"):
        _compare([1, 2, 3])
    with pytest.raises(ValueError, match="no rows"):
        _compare({k: np.array([]) for k in REQUIRED_KEYS})


def test_bad_scalars():
    states = synthetic_states()
    with pytest.raises(ValueError, match="big_fraction"):
        _compare(states, big_fraction=1.5)
    with pytest.raises(ValueError, match="size_ratio"):
        _compare(states, size_ratio=-1.0)
    with pytest.raises(ValueError, match="rho_vc"):
        _compare(states, rho_vc=float("nan"))
    with pytest.raises(ValueError, match="k_u"):
        _compare(states, k_u="x")


def test_inconsistent_delta_rho_v():
    with pytest.raises(ValueError, match="pass the rho_vc"):
        _compare(synthetic_states(), rho_vc=0.8)


def test_no_jammed_state_to_fit_k_u():
    states = synthetic_states(deltas=(-0.05, -0.01))
    with pytest.raises(ValueError, match="pass k_u explicitly"):
        _compare(states)
    assert len(_compare(states, k_u=K_U)) == 2  # fine with an explicit K_U


def test_repeated_delta_rho_v():
    states = synthetic_states(deltas=(0.01, 0.02, 0.02, 0.05))
    with pytest.raises(ValueError, match="repeated values"):
        _compare(states)


def test_module_is_numpy_only():
    import ast
    import inspect

    tree = ast.parse(inspect.getsource(theory_check))
    modules = {a.name for node in ast.walk(tree) if isinstance(node, ast.Import) for a in node.names}
    modules |= {node.module or "." for node in ast.walk(tree) if isinstance(node, ast.ImportFrom)}
    assert "sympy" not in modules and "theory" not in modules
