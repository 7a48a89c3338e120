"""Theory behind jamkit: the paper's section 3 (Eqs. 5-31) derived with sympy, checked against print.

* :mod:`theory.derivations` - 2D derivations, one function per equation (``eq05`` ... ``eq31``);
* :mod:`theory.printed` - the paper's printed forms, as data;
* :mod:`theory.compare` - derived vs printed, a verdict per equation;
* :mod:`theory.three_d` - our 3D extension (not in the paper);
* :mod:`theory.codegen` - writes ``jamkit/formulas.py`` from the derived expressions;
* :mod:`theory.report` - ``python -m theory report``.

jamkit itself never imports this package (or sympy).
"""

from .core import Check, Derivation, Step
from .derivations import all_derivations, derivation

__all__ = ["Check", "Derivation", "Step", "all_derivations", "derivation"]
