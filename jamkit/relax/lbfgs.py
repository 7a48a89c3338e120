"""L-BFGS relaxation (scipy L-BFGS-B) on the elastic energy: frictionless packings only.

An independent check of FIRE: a quasi-Newton minimiser of E = sum_c K_n u_c^2 / 2 that shares only the
force kernel with it. scipy's own stopping rules are switched off (ftol = 0, gtol = 0); our criterion is
checked in the callback.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import InputError
from ..packing import Packing
from ..system import System
from .criterion import Residual, force_floor, residual, stop_reason
from .outcome import MethodOutcome

__all__ = ["lbfgs_relax"]


class _Stop(Exception):
    pass


def lbfgs_relax(p: Packing, tol: float, kernel, max_steps: int) -> MethodOutcome:
    """Minimise the elastic energy of frictionless ``p`` until :func:`~.criterion.stop_reason` holds
    (``max_steps`` counts L-BFGS iterations)."""
    if p.law.frictional:
        raise InputError("lbfgs relaxes frictionless packings only (friction is path dependent, not an "
                         "energy minimum); use method='fire' or 'damped' for mu > 0.")
    s = System.for_relaxation(p, kernel)
    floor = force_floor(p)
    state = {"reason": "max_steps", "residual": Residual(math.inf, math.inf, 0.0), "stats": None, "it": 0}
    anchor = s.pos.copy()

    def fun(x):
        s.pos[:] = x.reshape(-1, 2)
        s.disp[:] = s.pos - anchor
        d2 = float(np.max(np.sum(s.disp**2, axis=1)))
        if d2 > (0.5 * s.skin) ** 2:
            s.rebuild()
            anchor[:] = s.pos
        force, stats = s.forces()
        state["force"], state["stats"] = force, stats
        return stats.energy, -force.ravel()

    def check(x) -> None:
        """Our stopping rule at x (scipy's own rules are off); raises _Stop when it holds."""
        fun(x)
        force, stats = state["force"], state["stats"]
        state["residual"] = residual(float(np.max(np.sum(force**2, axis=1))), stats)
        why = stop_reason(state["residual"], tol, floor)
        if why:
            state["reason"] = why
            raise _Stop

    def callback(xk) -> None:
        state["it"] += 1
        check(xk)

    from scipy.optimize import minimize  # 0.1-0.2 s to import: only when L-BFGS runs

    try:
        check(s.pos.ravel().copy())  # already static?
        out = minimize(fun, s.pos.ravel().copy(), jac=True, method="L-BFGS-B", callback=callback,
                       options={"maxiter": max_steps, "ftol": 0.0, "gtol": 0.0, "maxcor": 20, "maxls": 40})
        check(out.x)  # the criterion at scipy's final point
        if state["it"] < max_steps:
            state["reason"] = f"stalled ({out.message})"
    except _Stop:
        pass
    return MethodOutcome(s, state["reason"], state["it"], state["residual"], state["stats"])
