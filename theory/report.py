"""``python -m theory report``: every equation 5-31, derived against printed, with a verdict.

For each equation: number, what it states, kind, premises, assumptions, the derived relation, the
printed LaTeX, the verdict and the comparison of each printed part; every disagreement is explained in
words. Then the checks of statements in the prose, and our 3D extension (clearly marked).
"""

from __future__ import annotations

import textwrap

import sympy as sp

from . import compare as cmp
from . import notation as n
from . import three_d

WIDTH = 100


def _wrap(text, indent):
    return textwrap.fill(text, WIDTH, initial_indent=indent, subsequent_indent=indent + "  ",
                         break_long_words=False, break_on_hyphens=False)


def _relation(lhs, rhs):
    if isinstance(rhs, sp.MatrixBase):
        return f"{sp.sstr(lhs)} = {sp.sstr(sp.ImmutableMatrix(rhs).tolist())}"
    return f"{sp.sstr(lhs)} = {sp.sstr(rhs)}"


def _derivation_lines(d, steps):
    out = [_wrap(f"states: {d.statement}", "  "), f"  kind: {d.kind}"]
    if d.premises:
        out.append(_wrap("premises: " + "; ".join(d.premises), "  "))
    out.append(_wrap("assumptions: " + ("; ".join(d.assumptions) if d.assumptions else "none"), "  "))
    out.append(_wrap("derived: " + _relation(d.lhs, d.rhs), "  "))
    if steps:
        for k, s in enumerate(d.steps, start=1):
            expr = s.expr
            shown = _relation(expr.lhs, expr.rhs) if isinstance(expr, sp.Equality) else sp.sstr(expr)
            out.append(_wrap(f"step {k}: {s.text}: {shown}", "    "))
    for c in d.checks:
        out.append(_wrap(f"check [{'ok' if c.passed else 'FAILED'}]: {c.text}", "  "))
    for note in d.notes:
        out.append(_wrap(f"note: {note}", "  "))
    return out


def _summary(comparisons):
    lines = ["SUMMARY", "-------"]
    for c in comparisons:
        head = f"  Eq. {c.number:>2}  {c.verdict:<25} "
        lines.append(textwrap.fill(c.derivation.statement, WIDTH, initial_indent=head,
                                   subsequent_indent=" " * len(head), break_long_words=False))
    disagreements = [c for c in comparisons if c.verdict == cmp.DISAGREES]
    lines.append("")
    lines.append(f"  disagreements: {', '.join('Eq. ' + c.number for c in disagreements) or 'none'}")
    for c in disagreements:
        lines.append(_wrap(f"Eq. {c.number}: {c.explanation[0]}", "    "))
    return lines


def render(steps: bool = True) -> str:
    comparisons = cmp.compare_all()
    lines = ["jamkit theory report: section 3 of the paper (Eqs. 5-31), derived with sympy vs printed",
             "=" * WIDTH, ""]
    lines += _summary(comparisons)
    lines += ["", "EQUATIONS", "---------"]
    for c in comparisons:
        lines.append("")
        lines.append(f"Eq. {c.number}: {c.verdict}")
        lines += _derivation_lines(c.derivation, steps)
        lines.append(_wrap(f"printed: {c.printed.latex}", "  "))
        for part in c.parts:
            lines.append(_wrap(f"{part.label} [{part.verdict}]: {part.text} -- {part.detail}", "    "))
        for k, text in enumerate(c.explanation, start=1):
            lines.append(_wrap(f"why ({k}): {text}", "  "))
    lines += ["", "STATEMENTS IN THE TEXT", "----------------------"]
    for t in cmp.text_checks():
        lines.append(_wrap(f"{t.where}: '{t.claim}' -- {t.verdict}. {t.detail}", "  "))
    lines += ["", "3D EXTENSION -- OURS, NOT THE PAPER'S", "-------------------------------------"]
    lines.append(_wrap("Reduced pressure for spheres: P* = P <r>/K_n (and K* = K <r>/K_n), <r> the number-mean "
                       "radius; at d = 2 the same rule P <r>^(d-2)/K_n is the paper's P/K_n. See "
                       "theory/three_d.py for the reasons.", "  "))
    for what, general, paper in three_d.two_dimensional_limits():
        ok = n.is_zero(general - paper)
        lines.append(_wrap(f"general-d derivation at d = 2 reproduces the paper's {what}: "
                           f"{'yes' if ok else 'NO'}", "  "))
    for d in three_d.all_sphere_derivations().values():
        lines.append("")
        lines.append(f"{d.number}:")
        lines += _derivation_lines(d, steps)
    lines.append("")
    return "\n".join(lines)
