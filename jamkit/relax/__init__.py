"""Relaxation to static mechanical equilibrium: FIRE, damped dynamics, L-BFGS, one module each.

Modules: :mod:`.criterion` (stopping rule, force floor, blow-up guard), :mod:`.steplimit` (the time
step), :mod:`.fire`, :mod:`.damped`, :mod:`.lbfgs` (each returns a :class:`MethodOutcome`),
:mod:`.methods` (the methods as objects, :class:`Fire`, :class:`Damped`, :class:`LBFGS`, and their registry
:data:`METHODS`) and :mod:`.outcome`; :func:`relax` runs the method object it is given and reports.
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
from dataclasses import fields

import numpy as np

from .. import constants as C
from ..errors import ConvergenceError, InputError
from ..packing import Packing
from .criterion import force_floor
from .methods import LBFGS, METHODS, Damped, Fire, RelaxMethod, method_from_name, with_options
from .outcome import MethodOutcome, RelaxReport

__all__ = ["relax", "RelaxReport", "MethodOutcome", "METHODS", "force_floor", "Fire", "Damped", "LBFGS",
           "RelaxMethod", "method_from_name"]

#: The old keyword options of :func:`relax` and the values that meant "not set" (the old defaults).
_OLD_DEFAULTS = {"dt_max": None, "damping": "local", "strength": None, "check_dt": True, "newton": True}


def _method(method, options: dict) -> RelaxMethod:
    """The method object of a :func:`relax` call: ``method`` (an object or a name of METHODS) with the old
    keyword options that differ from their old defaults. ``check_dt`` is dropped for a method without a
    time step (L-BFGS): the protocols pass it to every method, meaning "check the step, if there is one"."""
    given = {k: v for k, v in options.items() if not (v is _OLD_DEFAULTS[k] or v == _OLD_DEFAULTS[k])}
    if isinstance(method, RelaxMethod):
        cls = type(method)
    elif isinstance(method, str) and method in METHODS:
        cls = METHODS[method]
    else:
        raise InputError(f"unknown relaxation method {method!r}; choose one of {', '.join(METHODS)} or pass a "
                         "method object (Fire(), Damped(), LBFGS()).")
    if "check_dt" not in {f.name for f in fields(cls)}:
        given.pop("check_dt", None)
    if isinstance(method, RelaxMethod):
        return with_options(method, **given)
    return method_from_name(method, **given)


def relax(
    packing: Packing,
    method: RelaxMethod | str = C.DEFAULT_METHOD,
    tol: float = C.DEFAULT_TOL,
    kernel: str | None = None,
    *,
    max_steps: int = 200_000,
    on_limit: str = "raise",
    dt_max: float | None = None,
    damping: str = "local",
    damping_strength: float | None = None,
    check_dt: bool = True,
    newton: bool = True,
) -> tuple[Packing, RelaxReport]:
    """Relax ``packing`` to static equilibrium; return the static packing (at rest) and a report.

    Parameters
    ----------
    method : a method object, :class:`Fire` (Bitzek et al. 2006, with spins when mu > 0; the default, by
        its name DEFAULT_METHOD = 'fire', which builds ``Fire()``),
        :class:`Damped` (velocity-Verlet dynamics with the law's contact dashpots plus 'local' Cundall
        damping, 'viscous' global damping or 'none') or :class:`LBFGS` (scipy L-BFGS-B on the elastic
        energy; frictionless only), each with its own options; or its name (a key of :data:`METHODS`).
    tol : equilibrium tolerance, max residual over mean contact force (dimensionless).
    kernel : 'numba' (default when it imports) or 'numpy'.
    max_steps : step (or iteration) limit.
    on_limit : 'raise' (ConvergenceError at the step limit) or 'flag' (return, converged=False).
    dt_max, damping, damping_strength, check_dt, newton : the methods' options by their old keywords
        (``damping_strength`` is :class:`Damped`'s ``strength``), for callers that name the method by a
        string; set to anything but their defaults they go into the method (refused, in a sentence, by a
        method that does not have them; ``check_dt`` is ignored by L-BFGS, which has no time step).

    >>> import jamkit
    >>> p = jamkit.Packing([[4.55, 5.0], [5.45, 5.0]], [0.5, 0.5], boundary=jamkit.PeriodicBox(side=10.0))
    >>> q, rep = jamkit.relax(p, Fire(newton=False), kernel="numpy")
    >>> rep.converged, rep.method, round(float(q.positions[1, 0] - q.positions[0, 0]), 6)
    (True, 'fire', 1.0)
    """
    m = _method(method, dict(dt_max=dt_max, damping=damping, strength=damping_strength, check_dt=check_dt,
                             newton=newton))
    if not (isinstance(tol, (int, float)) and math.isfinite(tol) and tol > 0):
        raise InputError(f"tol must be a positive number, got {tol!r}.")
    if on_limit not in ("raise", "flag"):
        raise InputError("on_limit must be 'raise' or 'flag'.")
    if not isinstance(max_steps, (int, np.integer)) or max_steps < 1:
        raise InputError(f"max_steps must be a positive integer, got {max_steps!r}.")
    t_start = time.perf_counter()
    out = m.run(packing, tol, kernel, max_steps)
    res, stats = out.residual, out.stats
    converged = out.reason in ("converged", "force floor")
    report = RelaxReport(
        method=m.name, kernel=out.system.kernel.NAME, converged=converged, reason=out.reason,
        steps=int(out.steps), residual=float(res.ratio), max_force=float(res.max_force),
        mean_contact_force=float(res.mean_contact_force), n_contacts=int(stats.n_contacts),
        energy=float(stats.energy), wall_seconds=time.perf_counter() - t_start,
        n_rebuilds=out.system.n_rebuilds, newton_iterations=out.newton_iterations,
    )
    if not converged and on_limit == "raise":
        raise ConvergenceError(
            f"{m.name} relaxation stopped after {out.steps} steps without reaching equilibrium "
            f"(residual {res.ratio:.3g} > tol {tol:.3g}); raise max_steps or loosen tol."
        )
    return out.system.to_packing(at_rest=True), report
