"""The record every derivation returns: what it states, from what, under which assumptions, how."""

from __future__ import annotations

from dataclasses import dataclass, field

import sympy as sp

#: Kinds of record. A *definition* introduces a quantity; an *identity* is a definition whose stated
#: equalities can be verified; an *assumption* is a modelling hypothesis that cannot be derived; a
#: *derivation* is built from earlier equations.
KINDS = ("definition", "identity", "assumption", "derivation")


@dataclass(frozen=True)
class Step:
    """One step of a derivation: what was done, and the expression it produced."""

    text: str
    expr: sp.Basic


@dataclass(frozen=True)
class Check:
    """A verification performed while building a record (e.g. a consequence of a definition)."""

    text: str
    passed: bool


@dataclass(frozen=True)
class Derivation:
    """An equation rebuilt from its premises with sympy.

    ``lhs = rhs`` is the derived relation (:attr:`expr`). ``premises`` names what was used (earlier
    equations, the contact law); ``assumptions`` names hypotheses that are not consequences of
    definitions (independence of D and U, product distribution of radii, ...). ``substitutions`` are
    premise definitions (e.g. A -> pi sum r^2) that bring a printed form into the derived variables.
    """

    number: str
    statement: str
    kind: str
    lhs: sp.Basic
    rhs: sp.Basic
    premises: tuple[str, ...] = ()
    assumptions: tuple[str, ...] = ()
    steps: tuple[Step, ...] = ()
    checks: tuple[Check, ...] = ()
    substitutions: dict = field(default_factory=dict)
    notes: tuple[str, ...] = ()

    def __post_init__(self):
        if self.kind not in KINDS:
            raise ValueError(f"kind must be one of {KINDS}, got {self.kind!r}")

    @property
    def expr(self) -> sp.Eq:
        """The derived relation as a sympy equation (unevaluated, so it is never reduced to True)."""
        return sp.Eq(self.lhs, self.rhs, evaluate=False)
