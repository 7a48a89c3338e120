"""FIRE (Bitzek et al., PRL 97, 170201 (2006)) with spins when mu > 0, and a Newton finish when
frictionless.

Semi-implicit Euler: the kick v += dt F/m, then the mixing v = (1 - alpha) v + alpha |v| F/|F| and the
drift x += dt v; uphill (P = F.v <= 0) the velocities are zeroed, dt halves and alpha restarts. The step
grows by FIRE_F_INC after FIRE_N_MIN downhill steps, up to the :class:`~.steplimit.StepLimit`.
Frictionless runs that have been slow (NEWTON_AFTER_STEPS) and are close (residual <= NEWTON_SWITCH)
finish with Newton's method on the elastic energy (:mod:`jamkit.newton`), so tol is reached as P* -> 0.
"""

from __future__ import annotations

import math

import numpy as np

from .. import constants as C
from ..newton import newton_finish
from ..packing import Packing
from ..system import System
from .criterion import Guard, force_floor, residual, stop_reason
from .outcome import MethodOutcome
from .steplimit import StepLimit

__all__ = ["fire"]


def fire(p: Packing, tol: float, kernel, max_steps: int, dt_max, check_dt: bool, newton: bool) -> MethodOutcome:
    """Relax ``p`` with FIRE until :func:`~.criterion.stop_reason` holds or ``max_steps`` pass (see
    :func:`jamkit.relax` for the parameters; ``dt_max`` in units of t0)."""
    s = System(p.at_rest(), kernel)
    n_newton = 0

    def criterion(max_f2: float, st) -> str | None:
        return stop_reason(residual(max_f2, st), tol, floor)

    t0 = p.time_unit
    limit = StepLimit(p, s, dt_max, C.FIRE_DT_MAX_FRICTIONAL if p.law.frictional else C.FIRE_DT_MAX, check_dt)
    if C.FIRE_DT0 * t0 > limit.value:
        limit.resolve()  # a network so stiff that even the first step needs the sharp bound
    dt_max = limit.value
    floor = force_floor(p)
    k = s.kernel
    dt, alpha, npos = min(C.FIRE_DT0 * t0, dt_max), C.FIRE_ALPHA0, 0
    force, stats = s.forces()
    guard = Guard(stats, limit.bound, p)
    reason, step = "max_steps", 0
    res = None
    next_newton = C.NEWTON_AFTER_STEPS if (newton and not p.law.frictional) else max_steps + 1
    for step in range(max_steps + 1):
        power, v2, f2, mt, mr = k.kick(s.vel, force, s.inv_mass, dt)
        res = residual(max(mt, mr), stats)
        why = stop_reason(res, tol, floor)
        if why:
            reason = why
            break
        if step == max_steps:
            break
        if step >= next_newton and res.ratio <= C.NEWTON_SWITCH:
            # FIRE has been slow and is close: finish with Newton on the energy (jamkit.newton).
            finish = newton_finish(s, criterion)
            force, stats = finish.force, finish.stats
            n_newton += finish.iterations
            next_newton = step + C.NEWTON_AFTER_STEPS
            if finish.reason:
                res = residual(float(np.max(np.sum(force**2, axis=1))), stats)
                reason = finish.reason
                break
            # A failed attempt restored the state (velocities too): FIRE carries on as if never asked.
        if power > 0.0:
            npos += 1
            if npos > C.FIRE_N_MIN:
                dt *= C.FIRE_F_INC
                if dt > dt_max:
                    if limit.pending:  # the cheap bound binds: ask the network for its own
                        dt_max, guard.bound = limit.resolve(), limit.bound
                    dt = min(dt, dt_max)
                alpha *= C.FIRE_F_ALPHA
        else:
            # Uphill: stop, shrink the step, restart the mixing; then take the MD step from rest.
            npos, alpha = 0, C.FIRE_ALPHA0
            dt *= C.FIRE_F_DEC
            s.vel[:] = 0.0
            _, v2, f2, _, _ = k.kick(s.vel, force, s.inv_mass, dt)
        c_f = alpha * math.sqrt(v2 / f2) if f2 > 0 else 0.0
        dmax2 = k.mix_drift(s.pos, s.vel, force, 1.0 - alpha, c_f, dt, s.dq, s.disp)
        s.maybe_rebuild(dmax2)
        if limit.refresh():  # a new pair list: a new network, a new stable step
            if dt > limit.value:
                limit.resolve()  # the cheap bound would bind right now
            dt_max, guard.bound = limit.value, limit.bound
            dt = min(dt, dt_max)
        force, stats = s.forces()
        guard.check(stats, dt, step)
    return MethodOutcome(s, reason, step, res, stats, n_newton)
