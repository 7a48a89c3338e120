"""Derived against printed: a verdict per equation, with the reason for every disagreement.

Each printed right-hand side is brought into the derivation's variables (its ``substitutions``) and
compared:

* "=" parts: the difference must simplify to zero -> ``agrees``, else ``DISAGREES``;
* "~" parts with a small quantity: the printed form must equal the series of the *derived* exact form
  to the claimed order -> ``agrees to first order`` (or ``to leading order`` for order 0);
* "~" parts standing for modelling approximations: compared exactly with the derivation made under
  those approximations -> ``agrees``;
* rounded numbers: the printed prefactor must be within half a unit of its last digit ->
  ``agrees to printed digits``.

Definitions and assumptions get the verdicts ``definition`` / ``assumption`` (with their checks),
unless a printed form contradicts the recorded definition.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import sympy as sp

from . import derivations
from . import notation as n
from .core import Derivation
from .printed import Printed, parse, printed

AGREES = "agrees"
FIRST_ORDER = "agrees to first order"
LEADING_ORDER = "agrees to leading order"
DIGITS = "agrees to printed digits"
DEFINITION = "definition"
ASSUMPTION = "assumption"
DISAGREES = "DISAGREES"


@dataclass(frozen=True)
class Part:
    """The comparison of one printed right-hand side."""

    label: str
    text: str
    verdict: str
    detail: str


@dataclass(frozen=True)
class Comparison:
    number: str
    derivation: Derivation
    printed: Printed
    verdict: str
    parts: tuple[Part, ...]
    explanation: tuple[str, ...] = ()


def _bring(expr, subs):
    """Evaluate pending derivatives, then express in the derivation's variables."""
    expr = sp.sympify(expr).doit()
    return expr.subs(subs).doit() if subs else expr


def _difference(a, b):
    diff = n.expand_means(sp.sympify(a - b))
    return diff if isinstance(diff, sp.MatrixBase) else sp.simplify(diff)


def _compare_exact(d: Derivation, text: str, label: str) -> Part:
    form = _bring(parse(text), d.substitutions)
    derived = _bring(d.rhs, d.substitutions)
    if n.is_zero(form - derived):
        return Part(label, text, AGREES, "printed - derived simplifies to 0")
    return Part(label, text, DISAGREES, f"printed - derived = {_difference(form, derived)}")


def _compare_series(d: Derivation, approx, label: str, exact_texts) -> Part:
    small = sp.Symbol(approx.small, **_assumptions_of(approx.small))
    derived = _bring(d.rhs, d.substitutions)
    form = _bring(parse(approx.rhs), d.substitutions)
    truncated = sp.series(derived, small, 0, approx.order + 1).removeO()
    verdict = FIRST_ORDER if approx.order == 1 else (LEADING_ORDER if approx.order == 0 else
                                                      f"agrees to order {approx.order}")
    detail = f"derived = {truncated} + O({small}**{approx.order + 1}); neglected: {approx.why}"
    if not n.is_zero(form - truncated):
        return Part(label, approx.rhs, DISAGREES, f"printed - truncated derived = {_difference(form, truncated)}")
    # Does the "~" also follow from the printed "=" form? (It need not, if that one is wrong.)
    for text in exact_texts:
        own = _bring(parse(text), d.substitutions)
        own_series = sp.series(own, small, 0, approx.order + 1).removeO()
        if not n.is_zero(form - own_series):
            detail += f"; it does NOT follow from the printed exact form, whose expansion is {own_series} + ..."
    return Part(label, approx.rhs, verdict, detail)


def _compare_digits(d: Derivation, approx, label: str) -> Part:
    """Solve for each rounded printed number, then compare it with its printed value."""
    form = _bring(parse(approx.rhs), d.substitutions)
    derived = _bring(d.rhs, d.substitutions)
    details, verdict = [], DIGITS
    for name, value in approx.rounded:
        placeholder = sp.Symbol(name)
        # The form is linear in its rounded prefactor: derived = c * (form / c) must hold for one c.
        solved = sp.simplify(derived / (form / placeholder))
        if solved.free_symbols:
            return Part(label, approx.rhs, DISAGREES, f"no constant {name} makes the forms equal ({solved})")
        gap = abs(float(sp.Rational(value) - solved))
        details.append(f"same functional form; {name}: printed {value}, derived {float(solved):.6g}, "
                       f"|difference| = {gap:.2g} (tolerance {approx.digits:g})")
        if gap > approx.digits:
            verdict = DISAGREES
    return Part(label, approx.rhs.replace("c*", f"{approx.rounded[0][1]}*", 1), verdict, "; ".join(details))


def _compare_under_assumptions(d: Derivation, approx, label: str) -> Part:
    part = _compare_exact(d, approx.rhs, label)
    if part.verdict == AGREES:
        return Part(label, approx.rhs, AGREES, f"exact under the stated approximations ({approx.why})")
    return part


def _assumptions_of(name):
    for obj in vars(n).values():
        if isinstance(obj, sp.Symbol) and obj.name == name:
            return obj.assumptions0
    raise KeyError(f"unknown small quantity {name!r}")


def compare(number) -> Comparison:
    """Compare the derivation of one equation with its printed form."""
    d = derivations.derivation(number)
    p = printed(number)
    parts = []
    for k, text in enumerate(p.exact, start=1):
        parts.append(_compare_exact(d, text, f"= form {k}" if len(p.exact) > 1 else "= form"))
    for approx in p.approx:
        if approx.rounded:
            parts.append(_compare_digits(d, approx, "~ form"))
        elif approx.small is not None:
            parts.append(_compare_series(d, approx, "~ form", p.exact))
        else:
            parts.append(_compare_under_assumptions(d, approx, "~ form"))
    parts = tuple(parts)
    verdicts = [part.verdict for part in parts]
    if DISAGREES in verdicts:
        verdict = DISAGREES
    elif d.kind in (DEFINITION, ASSUMPTION):
        verdict = d.kind
    elif not p.exact:
        verdict = verdicts[0]
    else:
        verdict = AGREES
    explanation = EXPLAIN[p.number]() if verdict == DISAGREES and p.number in EXPLAIN else ()
    if verdict == DISAGREES and not explanation:
        explanation = tuple(f"{part.label}: {part.detail}" for part in parts if part.verdict == DISAGREES)
    return Comparison(p.number, d, p, verdict, parts, explanation)


# ------------------------------------------------------------------- explanations, in words ---


def _explain_eq22():
    rho, drho = n.rho_v, n.d_rho_v
    derived = derivations.derivation(22).rhs
    as_printed = parse(printed(22).exact[0])
    at = {rho: sp.Rational("0.831"), drho: sp.Rational("0.001")}
    printed_series = sp.series(as_printed, drho, 0, 2).removeO()
    limit_printed = sp.limit(as_printed, drho, 0)
    candidate = sp.sqrt(1 - drho / (rho + drho))
    candidate_ok = n.is_zero(candidate - derived)
    step_printed = sp.limit(1 - as_printed, drho, 0)  # du/(D-u) of Eq. 23 for a vanishing step
    return (
        f"From rho_V = A/(pi R^2), R is proportional to rho_V^(-1/2), so the stretch ratio is "
        f"R_new/R = {derived}. The printed exact form sqrt(1 - rho_V/(rho_V + d rho_V)) = "
        f"sqrt(d rho_V/(rho_V + d rho_V)) is a different function.",
        f"It tends to {limit_printed} (not 1) as d rho_V -> 0: a vanishingly small step would shrink "
        f"the container to a point. Its expansion starts {printed_series}, a square root, not "
        f"1 - d rho_V/(2 rho_V). At rho_V = 0.831, d rho_V = 0.001: derived "
        f"{float(derived.subs(at)):.6f}, printed {float(as_printed.subs(at)):.6f}.",
        f"The printed '~ 1 - d rho_V/(2 rho_V)' is the first-order expansion of the derived form, not "
        f"of the printed one. sqrt(1 - d rho_V/(rho_V + d rho_V)) "
        f"{'equals' if candidate_ok else 'does not equal'} the derived form identically, so the likely "
        f"misprint is rho_V for d rho_V in the numerator.",
        f"The paper's later steps use the correct ratio: Eq. 24 follows from the first-order form, while "
        f"with the printed exact form Eq. 23 would give du/(D - u) -> {step_printed} for a vanishing "
        f"step. Eqs. 24-28 are unaffected; a solver must use stretch_ratio = sqrt(rho_V/(rho_V + d rho_V)) "
        f"(jamkit.formulas.stretch_ratio), not the printed expression.",
    )


EXPLAIN = {"22": _explain_eq22}


@lru_cache(maxsize=None)
def compare_all() -> tuple[Comparison, ...]:
    """Comparisons for Eqs. 5-31, in order."""
    return tuple(compare(k) for k in range(5, 32))


# ------------------------------------------------------------ statements in the text (section 4) ---


@dataclass(frozen=True)
class TextCheck:
    where: str
    claim: str
    verdict: str
    detail: str


def text_checks() -> tuple[TextCheck, ...]:
    """Numbers and formulas stated in the prose of sections 3-4, checked against the derivations."""
    checks = []
    # Fig. 4 text: <U> for affine compression without new contacts.
    U_A = derivations.affine_reduced_overlap()
    stated = 1 - (n.rho_vc / (n.rho_vc + n.delta_rho_v)) ** sp.Rational(1, 2)
    stated = stated.subs(n.delta_rho_v, n.rho_v - n.rho_vc)  # compare on rho_V > 0
    checks.append(TextCheck("section 4.1, Fig. 4", "<U> = 1 - (rho_VC/(rho_VC + Delta rho_V))^(1/2)",
                            AGREES if n.is_zero(U_A - stated) else DISAGREES, f"Eq. 26 / D gives U = {U_A}"))
    # K*_C ~ 0.3 from Eqs. 29-30 with the paper's fit Z = Z_C (1 + sqrt(Delta rho_V)), Z_C = 3.79.
    z_c = sp.Rational("3.79")
    g = derivations.paper_d2_over_r2()
    p29 = derivations.derivation(29).rhs.subs(n.ContactMean(n.D**2), g * n.ParticleMean(n.r**2))
    p29 = p29.subs({n.K_U: derivations.K_U_PAPER, n.rho_vc: derivations.RHO_VC_PAPER,
                    n.Z: z_c * (1 + sp.sqrt(n.delta_rho_v))})
    k30 = (derivations.RHO_VC_PAPER + n.delta_rho_v) * sp.diff(p29, n.delta_rho_v)
    k_c = sp.limit(k30, n.delta_rho_v, 0, "+")
    k_az_c = derivations.derivation(28).rhs.subs(n.ContactMean(n.D**2), g * n.ParticleMean(n.r**2)).subs(
        {n.Z_C: z_c, n.rho_v: derivations.RHO_VC_PAPER, n.rho_vc: derivations.RHO_VC_PAPER})
    checks.append(TextCheck(
        "section 4.1, Fig. 8", "K*_C ~ 0.3 at the jamming point",
        "consistent" if abs(float(k_c) - 0.3) < 0.05 else DISAGREES,
        f"Eqs. 29-30 with Z = Z_C(1 + sqrt(Delta rho_V)), Z_C = 3.79, K_U = 0.345, rho_VC = 0.831 give "
        f"K*_C = rho_VC^2 (1/4pi)(<D^2>/<r^2>) K_U Z_C = {float(k_c):.3f} (the sqrt term contributes "
        f"Delta rho_V dZ/d Delta rho_V -> 0); for comparison Eq. 28 at rho_V = rho_VC gives "
        f"K*_AZ = {float(k_az_c):.3f}"))
    # Eq. 31 prefactor from the rounded 3.95.
    pref = sp.Rational("3.95") * derivations.K_U_PAPER / (4 * sp.pi)
    checks.append(TextCheck("section 4.2, Eq. 31", "0.108 = (1/4pi) * 3.95 * 0.345",
                            DIGITS if round(float(pref), 3) == 0.108 else DISAGREES,
                            f"(1/4pi) * 3.95 * 0.345 = {float(pref):.5f}; with the exact 146/37: "
                            f"{float(g * derivations.K_U_PAPER / (4 * sp.pi)):.5f}"))
    return tuple(checks)
