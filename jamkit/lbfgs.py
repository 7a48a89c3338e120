"""L-BFGS relaxation (scipy L-BFGS-B) on the elastic energy: frictionless packings only.

An independent check of FIRE: a quasi-Newton minimiser of E = sum_c K_n u_c^2 / 2 that shares only the
force kernel with it. scipy's own stopping rules are switched off (ftol = 0, gtol = 0); our criterion is
checked in the callback.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.optimize import minimize

from . import constants as C
from .errors import InputError
from .packing import Packing
from .system import System


class _Stop(Exception):
    pass


def lbfgs_relax(p: Packing, tol: float, kernel, max_steps: int):
    if p.law.frictional:
        raise InputError("lbfgs relaxes frictionless packings only (friction is path dependent, not an "
                         "energy minimum); use method='fire' or 'damped' for mu > 0.")
    s = System(p.at_rest(), kernel)
    floor = C.FORCE_FLOOR * p.law.kn
    state = {"reason": "max_steps", "res": math.inf, "fmax": math.inf, "fbar": 0.0, "stats": None, "it": 0}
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
        return stats[0], -force.ravel()

    def callback(xk):
        state["it"] += 1
        fun(xk)
        force, stats = state["force"], state["stats"]
        fmax = float(np.sqrt(np.max(np.sum(force**2, axis=1))))
        fbar = stats[1] / stats[2] if stats[2] > 0 else 0.0
        res = fmax / fbar if fbar > 0 else math.inf
        state.update(res=res, fmax=fmax, fbar=fbar)
        if res <= tol or fmax <= floor:
            state["reason"] = "converged" if res <= tol else "force floor"
            raise _Stop

    try:
        callback(s.pos.ravel().copy())  # already static?
        state["it"] = 0
        out = minimize(fun, s.pos.ravel().copy(), jac=True, method="L-BFGS-B", callback=callback,
                       options={"maxiter": max_steps, "ftol": 0.0, "gtol": 0.0, "maxcor": 20, "maxls": 40})
        state["it"] -= 1
        callback(out.x)  # evaluate the criterion at scipy's final point
        if state["it"] < max_steps:
            state["reason"] = f"stalled ({out.message})"
    except _Stop:
        pass
    return s, (state["reason"], state["it"], state["res"], state["fmax"], state["fbar"], state["stats"])
