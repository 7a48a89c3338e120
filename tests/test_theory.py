"""The sympy derivations of section 3: identities, the paper's numbers, verdicts, the report."""

import re
import subprocess
import sys
import time
from pathlib import Path

import pytest
import sympy as sp

from theory import compare, derivations, printed, three_d
from theory import notation as n
from theory.core import Derivation
from theory.notation import ContactMean as Cm
from theory.notation import ParticleMean as Pm

REPO = Path(__file__).resolve().parent.parent
NUMBERS = [str(k) for k in range(5, 32)]


def _g_to_symbol(expr):
    """Write <D^2>_c/<r^2>_p as the plain symbol G."""
    return expr.xreplace({Cm(n.D**2): n.d2_over_r2 * Pm(n.r**2)})


# ------------------------------------------------------------------------------ records ---


@pytest.mark.parametrize("number", NUMBERS)
def test_every_equation_has_a_record_whose_checks_pass(number):
    d = derivations.derivation(number)
    assert d.number == number
    assert d.statement and d.kind in ("definition", "identity", "assumption", "derivation")
    assert all(c.passed for c in d.checks), [c.text for c in d.checks if not c.passed]
    if d.kind == "derivation":
        assert d.premises, "a derivation must name its premises"


@pytest.mark.parametrize("number", NUMBERS)
def test_every_printed_form_parses(number):
    entry = printed.printed(number)
    for text in entry.exact + tuple(a.rhs for a in entry.approx):
        printed.parse(text)


def test_derivation_rejects_unknown_kind():
    with pytest.raises(ValueError, match="kind must be one of"):
        Derivation("0", "x", "guess", n.P, n.P)


def test_tidy_refuses_a_wrong_presentation():
    with pytest.raises(AssertionError):
        derivations._tidy(n.rho_v, 2 * n.rho_v)


# ---------------------------------------------------------------------- symbolic identities ---


def test_bulk_modulus_az_is_rho_times_slope_of_pressure_az():
    """rho_V d(P*_AZ)/d rho_V == K*_AZ (Eqs. 27, 28 with Eq. 15)."""
    p, k = derivations.eq27().rhs, derivations.eq28().rhs
    assert n.is_zero(n.rho_v * sp.diff(p, n.rho_v) - k)


def test_dsolve_reproduces_the_overlap_law_eq25():
    u_of, ode = derivations._affine_ode(2)
    solution = sp.dsolve(ode, u_of(n.rho_v), ics={u_of(n.rho_v0): n.u0})
    expected = n.D - (n.D - n.u0) * sp.sqrt(n.rho_v0 / n.rho_v)
    assert sp.simplify(solution.rhs - expected) == 0
    assert sp.simplify(derivations.eq25().rhs - expected) == 0
    assert sp.checkodesol(ode, solution)[0]


def test_eq26_is_eq25_started_at_jamming_with_zero_overlap():
    expected = (1 - sp.sqrt(n.rho_vc / n.rho_v)) * n.D
    assert sp.simplify(derivations.eq26().rhs - expected) == 0
    assert derivations.eq26().rhs.subs(n.rho_v, n.rho_vc) == 0


def test_eq24_is_the_differential_of_the_derived_stretch_ratio():
    rate = sp.limit((1 - derivations.eq22().rhs) / n.d_rho_v, n.d_rho_v, 0)
    assert rate == 1 / (2 * n.rho_v)


def test_eq16_follows_from_eq13_and_eq8_with_the_linear_law():
    # (D - u) f_n with f_n = K_n u, u = U D is K_n D^2 (U - U^2) pointwise.
    pointwise = ((n.D - n.u) * n.K_n * n.u).subs(n.u, n.U * n.D)
    assert sp.expand(pointwise - n.K_n * n.D**2 * (n.U - n.U**2)) == 0
    expected = n.Z * n.rho_v * Cm(n.D**2 * (n.U - n.U**2)) / (4 * sp.pi * Pm(n.r**2))
    assert n.is_zero(derivations.eq16().rhs - expected)


def test_eq12_tangential_force_drops_out_of_the_trace():
    assert any("tr(f x)" in str(s.expr.lhs) and s.expr.rhs == -n.f_n * n.x
               for s in derivations.eq12().steps if isinstance(s.expr, sp.Equality))


def test_eq20_general_formula_and_the_paper_value():
    g = derivations.eq20().rhs
    # k_B + k_S = 1 form of the printed formula, for general lambda and k_B.
    k_s = 1 - n.k_B
    printed_form = (4 * n.lam**2 * n.k_B**2 + 2 * (n.lam + 1)**2 * n.k_B * k_s + 4 * k_s**2) / (n.lam**2 * n.k_B + k_s)
    assert sp.simplify(g - printed_form) == 0
    value = g.subs({n.lam: sp.Rational(7, 5), n.k_B: sp.Rational(1, 2)})
    assert value == sp.Rational(146, 37)
    assert f"{float(value):.4f}" == "3.9459"
    assert round(float(value), 2) == 3.95  # the digits the paper quotes


def test_eq20_monodisperse_limit_is_four():
    assert sp.simplify(derivations.eq20().rhs.subs(n.lam, 1)) == 4


def test_eq31_prefactor_is_0108():
    assert round(float(sp.Rational("3.95") * sp.Rational("0.345") / (4 * sp.pi)), 3) == 0.108
    exact = derivations.paper_d2_over_r2() * derivations.K_U_PAPER / (4 * sp.pi)
    assert round(float(exact), 3) == 0.108
    assert abs(float(exact) - 0.1083330) < 1e-6


def test_eq29_is_eq21_with_linear_mean_overlap():
    p29 = _g_to_symbol(derivations.eq29().rhs)
    expected = (n.d2_over_r2 * n.K_U * (1 - n.K_U * n.delta_rho_v) * (n.rho_vc + n.delta_rho_v)
                * n.Z * n.delta_rho_v / (4 * sp.pi))
    assert sp.simplify(p29 - expected) == 0


def test_eq30_from_eq15_on_the_generic_pressure():
    rhs = derivations.eq30().rhs
    expected = (n.rho_vc + n.delta_rho_v) * sp.Derivative(derivations.P_star_of(n.delta_rho_v), n.delta_rho_v)
    assert sp.simplify(rhs - expected) == 0


def test_independence_split_refuses_mixed_factors():
    with pytest.raises(ValueError, match="mixes"):
        n.split_independent(Cm(sp.exp(n.D * n.U)), {n.D}, {n.U})


# -------------------------------------------------------------------------- Eq. 22 in detail ---


def test_eq22_derived_stretch_ratio_from_rho_v_definition():
    assert sp.simplify(derivations.eq22().rhs - sp.sqrt(n.rho_v / (n.rho_v + n.d_rho_v))) == 0


def test_eq22_printed_exact_form_is_not_the_stretch_ratio():
    as_printed = printed.parse(printed.printed(22).exact[0])
    assert sp.limit(as_printed, n.d_rho_v, 0) == 0  # no step should mean no change, i.e. 1
    derived = derivations.eq22().rhs
    first_order = sp.series(derived, n.d_rho_v, 0, 2).removeO()
    assert sp.simplify(first_order - (1 - n.d_rho_v / (2 * n.rho_v))) == 0


# --------------------------------------------------------------------------------- verdicts ---

EXPECTED_VERDICTS = {
    **{k: compare.AGREES for k in NUMBERS},
    "6": compare.DEFINITION, "9": compare.DEFINITION, "11": compare.DEFINITION, "17": compare.DEFINITION,
    "18": compare.ASSUMPTION,
    "22": compare.DISAGREES,
    "31": compare.DIGITS,
}


def test_verdicts_of_all_equations():
    got = {c.number: c.verdict for c in compare.compare_all()}
    assert got == EXPECTED_VERDICTS


def test_every_disagreement_is_explained_in_words():
    for c in compare.compare_all():
        if c.verdict == compare.DISAGREES:
            assert c.explanation and all(len(text) > 40 for text in c.explanation)


def test_eq22_approx_part_agrees_to_first_order_with_the_derivation():
    parts = {p.label: p for p in compare.compare(22).parts}
    assert parts["= form"].verdict == compare.DISAGREES
    assert parts["~ form"].verdict == compare.FIRST_ORDER
    assert "NOT follow from the printed exact form" in parts["~ form"].detail


def test_text_checks():
    checks = {t.where: t for t in compare.text_checks()}
    assert checks["section 4.1, Fig. 4"].verdict == compare.AGREES
    assert checks["section 4.1, Fig. 8"].verdict == "consistent"
    assert checks["section 4.2, Eq. 31"].verdict == compare.DIGITS


# ------------------------------------------------------------------------------------- 3D ---


def test_general_dimension_reproduces_the_paper_at_d2():
    for what, general, paper in three_d.two_dimensional_limits():
        assert n.is_zero(general - paper), what


def test_sphere_bulk_modulus_is_rho_times_slope():
    p, k = three_d.sphere_eq27().rhs, three_d.sphere_eq28().rhs
    assert n.is_zero(n.rho_v * sp.diff(p, n.rho_v) - k)


def test_sphere_forms():
    third = sp.Rational(1, 3)
    assert sp.simplify(three_d.sphere_eq22().rhs - (n.rho_v / (n.rho_v + n.d_rho_v)) ** third) == 0
    expected = n.D - (n.D - n.u0) * (n.rho_v0 / n.rho_v) ** third
    assert sp.simplify(three_d.sphere_eq25().rhs - expected) == 0
    expected16 = n.Z * n.rho_v * Pm(n.r) * Cm(n.D**2 * (n.U - n.U**2)) / (8 * sp.pi * Pm(n.r**3))
    assert n.is_zero(three_d.sphere_eq16().rhs - expected16)
    assert sp.simplify(three_d.sphere_eq20().rhs.subs(n.lam, 1)) == 4
    assert all(c.passed for d in three_d.all_sphere_derivations().values() for c in d.checks)


def test_sphere_pressure_is_trace_over_three():
    assert three_d._trace_3d() == -n.f_n * n.x
    assert n.is_zero(three_d.sphere_eq13().rhs - n.rho_nc * Cm((n.D - n.u) * n.f_n) / 3)


# --------------------------------------------------------------------------------- report ---


def _check_report(text: str) -> None:
    verdicts = dict(re.findall(r"^Eq\. (\d+): (.+)$", text, flags=re.M))
    assert sorted(verdicts, key=int) == NUMBERS
    assert verdicts == EXPECTED_VERDICTS
    assert "why (1):" in text  # the Eq. 22 disagreement, explained
    assert "OURS, NOT THE PAPER'S" in text


def test_report_lists_every_equation_with_a_verdict(capsys):
    """``python -m theory report``'s main in this process (the derivations it shares with codegen are
    cached); the same report from a fresh interpreter, with its time bound, is the slow test below."""
    from theory.__main__ import main as theory_main

    capsys.readouterr()
    assert theory_main(["report"]) == 0
    _check_report(capsys.readouterr().out)


@pytest.mark.slow  # a fresh interpreter derives everything again: about 5 s idle
def test_report_runs_and_lists_every_equation_with_a_verdict():
    start = time.perf_counter()
    result = subprocess.run([sys.executable, "-m", "theory", "report"], cwd=REPO, capture_output=True,
                            text=True, timeout=120)
    elapsed = time.perf_counter() - start
    assert result.returncode == 0, result.stderr
    assert elapsed < 60
    _check_report(result.stdout)
