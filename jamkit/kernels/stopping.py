"""The stopping rule of every relaxation, on the Python side: the residual of a state and its verdict.

With f̄ = sum_c K_n u_c / n_contacts the mean elastic normal force (0 without contacts) and
F_max = max_alpha max(|F_alpha|, |tau_alpha| / r_alpha) the largest residual force (units K_n d_S),

.. math:: \\mathrm{ratio} = F_{max} / \\bar f \\;(\\infty \\text{ when } \\bar f = 0),\\qquad
          \\text{stop when ratio} \\le \\mathrm{tol} \\text{ or } F_{max} \\le \\text{floor}.

The compiled side writes the same arithmetic once, as the inlined helper
:func:`jamkit.kernels.numba_fast.stop_test` (its own file: numba's cache is keyed by the source file, see
there); tests/test_fire_loop.py holds the two equal on the edge cases. Here (in the kernels, not in
:mod:`jamkit.relax`) so that the Python FIRE segment of :mod:`jamkit.kernels.numpy_ref` reads it too.
"""

from __future__ import annotations

import math
from typing import NamedTuple

__all__ = ["Residual", "residual", "stop_reason"]

_tuple_new = tuple.__new__  # builds a NamedTuple without its generated __new__'s Python frame (per step)


class Residual(NamedTuple):
    """How far a state is from equilibrium (forces in units of K_n d_S).

    >>> Residual(1e-7, 1e-9, 1e-2).ratio
    1e-07
    """

    ratio: float  #: max_alpha max(|F_alpha|, |tau_alpha|/r_alpha) / f̄ (dimensionless; inf when f̄ = 0)
    max_force: float  #: max_alpha max(|F_alpha|, |tau_alpha|/r_alpha)
    mean_contact_force: float  #: f̄ = sum_c K_n u_c / n_contacts (0 without contacts)


def residual(max_f2: float, stats) -> Residual:
    """The :class:`Residual` of a state from its largest squared residual force ``max_f2`` (units
    (K_n d_S)^2) and its kernel stats (a :class:`~jamkit.kernels.KernelStats` or the kernels' plain
    4-tuple: energy, sum of normal forces, number of contacts, max u/D).

    >>> residual(4e-6, (0.0, 2.0, 4.0, 0.0))
    Residual(ratio=0.004, max_force=0.002, mean_contact_force=0.5)
    """
    fmax = math.sqrt(max_f2)
    ncont = stats[2]
    fbar = stats[1] / ncont if ncont > 0 else 0.0
    return _tuple_new(Residual, ((fmax / fbar if fbar > 0 else math.inf), fmax, fbar))


def stop_reason(r: Residual, tol: float, floor: float) -> str | None:
    """'converged' (ratio <= tol), 'force floor' (max force <= floor, units K_n d_S), or None: not in
    equilibrium yet.

    >>> stop_reason(Residual(1e-7, 1e-9, 1e-2), 1e-6, 0.0), stop_reason(Residual(1.0, 1e-9, 1e-9), 1e-6, 1e-8)
    ('converged', 'force floor')
    """
    if r.ratio <= tol:
        return "converged"
    if r.max_force <= floor:
        return "force floor"
    return None
