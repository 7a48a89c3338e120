"""Relaxation to static mechanical equilibrium: FIRE, damped dynamics, L-BFGS, one module each.

Modules: :mod:`.criterion` (stopping rule, force floor, blow-up guard), :mod:`.steplimit` (the time
step), :mod:`.fire`, :mod:`.damped`, :mod:`.lbfgs` (each returns a :class:`MethodOutcome`) and
:mod:`.outcome`; :func:`relax` dispatches on ``method`` (one of :data:`METHODS`) and reports.
:mod:`.floor` says how few force evaluations any first-order relaxation could take (a Krylov floor).

**Criterion.** With f̄ the mean elastic normal force over all contacts (disk-disk and disk-wall),

.. math:: \\max_\\alpha \\max(|F_\\alpha|, |\\tau_\\alpha| / r_\\alpha) \\le \\mathrm{tol}\\; \\bar f

(the torque term only when mu > 0), or the largest residual below the round-off floor
:func:`force_floor` = 16 eps L K_n (unjammed packings, where f̄ -> 0 and the ratio is undefined; see
jamkit.constants.FORCE_FLOOR_ROUNDOFF). Frictionless FIRE runs that are slow and close finish with
Newton's method on the elastic energy (:mod:`jamkit.newton`), so that tol is reached as P* -> 0. The damped
method also requires the dashpot-equivalent force sqrt(m K_n) |v| of every disk below tol f̄, because a
moving packing can pass through force balance. A step limit ends with :class:`ConvergenceError`, or
with a report flagged ``converged=False`` when ``on_limit="flag"``; never with a silent success.

**Stability.** The default time step is 0.9 of the current contact network's bound 2/omega_max
(:mod:`jamkit.stability`), capped at the measured FIRE optimum and re-evaluated at every pair-list
rebuild; a ``dt_max`` the user sets is checked against the bound and refused above it. During a run,
non-finite numbers, a 100-fold energy growth of a dissipative relaxation, or disks passing through each
other (the largest u/D closing 3/4 of its start's gap to 1) raise :class:`InstabilityError`: the guard
judges the run against its start, never the input, so any non-degenerate start relaxes.
"""

from __future__ import annotations

import math
import time

import numpy as np

from .. import constants as C
from ..errors import ConvergenceError, InputError
from ..packing import Packing
from .criterion import force_floor
from .damped import damped
from .fire import fire
from .lbfgs import lbfgs_relax
from .outcome import MethodOutcome, RelaxReport

__all__ = ["relax", "RelaxReport", "MethodOutcome", "METHODS", "force_floor"]

METHODS = ("fire", "damped", "lbfgs")


def relax(
    packing: Packing,
    method: str = "fire",
    tol: float = C.DEFAULT_TOL,
    kernel: str | None = None,
    *,
    max_steps: int = 200_000,
    dt_max: float | None = None,
    on_limit: str = "raise",
    damping: str = "local",
    damping_strength: float | None = None,
    check_dt: bool = True,
    newton: bool = True,
) -> tuple[Packing, RelaxReport]:
    """Relax ``packing`` to static equilibrium; return the static packing (at rest) and a report.

    Parameters
    ----------
    method : 'fire' (default; Bitzek et al. 2006, with spins when mu > 0), 'damped' (velocity-Verlet
        dynamics with the law's contact dashpots plus 'local' Cundall damping, 'viscous' global damping
        or 'none'), or 'lbfgs' (scipy L-BFGS-B on the elastic energy; frictionless only).
    tol : equilibrium tolerance, max residual over mean contact force (dimensionless).
    kernel : 'numba' (default when it imports) or 'numpy'.
    max_steps : step (or iteration) limit.
    dt_max : largest FIRE time step / damped time step, in units of t0 = sqrt(m_S/K_n); a positive
        finite number, refused (InstabilityError naming the bound) when at or above 2/omega_max. Default:
        0.9 of the network's own bound 2/omega_max, capped at FIRE 0.7 frictionless and 0.5 frictional
        (the measured optimum), damped 0.3 (see jamkit.constants).
    on_limit : 'raise' (ConvergenceError at the step limit) or 'flag' (return, converged=False).
    damping, damping_strength : for 'damped' only: 'local' (Cundall coefficient, default
        CUNDALL_DAMPING = 0.7), 'viscous' (rate in 1/t0, default VISCOUS_DAMPING_RATE = 0.5) or 'none'
        (contact dashpots only); see jamkit.constants.
    check_dt : with ``dt_max`` given, check it against 2/omega_max before the run (refused above it);
        with the default ``dt_max``, take the step from the current network's bound, re-evaluated at
        every pair-list rebuild (see :class:`~jamkit.relax.steplimit.StepLimit`). ``False``: the default cap, unchecked.
    newton : frictionless FIRE only: when FIRE has been slow (:func:`~.fire.newton_spacing` steps: 3000 up to
        2000 disks, growing as N^0.65 above) and is close
        (residual below NEWTON_SWITCH), finish with Newton's method on the elastic energy
        (:mod:`jamkit.newton`); needed near jamming, where FIRE needs ~10^5 steps.

    >>> import jamkit
    >>> p = jamkit.Packing([[4.55, 5.0], [5.45, 5.0]], [0.5, 0.5], boundary=jamkit.PeriodicBox(side=10.0))
    >>> q, rep = jamkit.relax(p, kernel="numpy")
    >>> rep.converged, round(float(q.positions[1, 0] - q.positions[0, 0]), 6)
    (True, 1.0)
    """
    if method not in METHODS:
        raise InputError(f"unknown relaxation method {method!r}; choose one of {', '.join(METHODS)}.")
    if not (isinstance(tol, (int, float)) and math.isfinite(tol) and tol > 0):
        raise InputError(f"tol must be a positive number, got {tol!r}.")
    if on_limit not in ("raise", "flag"):
        raise InputError("on_limit must be 'raise' or 'flag'.")
    if not isinstance(max_steps, (int, np.integer)) or max_steps < 1:
        raise InputError(f"max_steps must be a positive integer, got {max_steps!r}.")
    t_start = time.perf_counter()
    if method == "fire":
        out = fire(packing, tol, kernel, max_steps, dt_max, check_dt, newton)
    elif method == "damped":
        out = damped(packing, tol, kernel, max_steps, dt_max, damping, damping_strength, check_dt)
    else:
        out = lbfgs_relax(packing, tol, kernel, max_steps)
    res, stats = out.residual, out.stats
    converged = out.reason in ("converged", "force floor")
    report = RelaxReport(
        method=method, kernel=out.system.kernel.NAME, converged=converged, reason=out.reason,
        steps=int(out.steps), residual=float(res.ratio), max_force=float(res.max_force),
        mean_contact_force=float(res.mean_contact_force), n_contacts=int(stats.n_contacts),
        energy=float(stats.energy), wall_seconds=time.perf_counter() - t_start,
        n_rebuilds=out.system.n_rebuilds, newton_iterations=out.newton_iterations,
    )
    if not converged and on_limit == "raise":
        raise ConvergenceError(
            f"{method} relaxation stopped after {out.steps} steps without reaching equilibrium "
            f"(residual {res.ratio:.3g} > tol {tol:.3g}); raise max_steps or loosen tol."
        )
    return out.system.to_packing(at_rest=True), report
