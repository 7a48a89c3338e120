"""FIRE's inner loop compiled: many steps per call to Python, the same arithmetic as the Python loop.

:func:`jamkit.relax.fire.fire` steps a relaxation in Python, one kick, mix, drift and force call at a
time; with the numba kernels most steps need nothing else, and the Python between the compiled calls
(the loop, the stopping rule, the guard, three dispatches) is 15-25 % of a step at N = 2000. This module
runs those ordinary steps inside one compiled loop and returns to Python only for what needs it:

========  ==========================================================================================
code      the loop stopped because ...
========  ==========================================================================================
STOP      the stopping rule holds after a kick (converged or force floor)
LIMIT     the step limit is reached
NEWTON    the Newton finish is due (step >= next_newton and residual <= NEWTON_SWITCH)
PENDING   the step wants to grow beyond dt_max while the sharp stability bound is pending
REBUILD   the disks moved half a skin since the last pair list (Python rebuilds it)
GUARD     the cheap blow-up test failed (energy above its limit, an overlap above its limit, or NaN)
========  ==========================================================================================

Python resumes at the point the loop left (``ENTRY_*``): the top of a step, after a kick whose Newton
attempt failed, after the pending bound was resolved, or after it rebuilt the pair list and computed the
forces (the loop then applies the guard's cheap test to them, as to its own). Every floating-point
operation is the one the Python loop performs, in the same order (no fast-math here), so the trajectory
is bit-identical to it:
``tests/test_fire_loop.py`` holds that, step count, positions, velocities and springs.

``ctl`` (float64, read and written): dt, alpha, dt_max, tol, floor, NEWTON_SWITCH, the guard's energy
limit and overlap limit, the rebuild threshold (skin / 2)^2, FIRE_F_INC, FIRE_F_DEC, FIRE_ALPHA0,
FIRE_F_ALPHA. ``ictl`` (int64, read and written): step, npos, max_steps, next_newton, pending (0/1),
entry, FIRE_N_MIN. ``carry`` (float64, written; read at ENTRY_AFTER_KICK): power, v2, f2 of the last
kick and its largest squared residual.
"""

from __future__ import annotations

import math

from numba import njit

from .numba_fast import compiled

_frictionless, _frictional = compiled["frictionless"], compiled["frictional"]
_kick, _mix_drift = compiled["kick"], compiled["mix_drift"]

__all__ = ["fire_segment", "STOP", "LIMIT", "NEWTON", "PENDING", "REBUILD", "GUARD",
           "ENTRY_TOP", "ENTRY_AFTER_KICK", "ENTRY_AFTER_RESOLVE", "ENTRY_AFTER_FORCES"]

STOP, LIMIT, NEWTON, PENDING, REBUILD, GUARD = 0, 1, 2, 3, 4, 5
ENTRY_TOP, ENTRY_AFTER_KICK, ENTRY_AFTER_RESOLVE, ENTRY_AFTER_FORCES = 0, 1, 2, 3

# ctl slots
DT, ALPHA, DT_MAX, TOL, FLOOR, SWITCH, E_LIMIT, U_LIMIT, REBUILD_D2, F_INC, F_DEC, ALPHA0, F_ALPHA = range(13)
# ictl slots
STEP, NPOS, MAX_STEPS, NEXT_NEWTON, IS_PENDING, ENTRY, N_MIN = range(7)


@njit(cache=True)
def fire_segment(pos, vel, dq, disp, inv_mass, radii, masses, pairs, params, springs, wall_springs,
                 frictional, use_vel, force, stats, ctl, ictl, carry):
    """Run FIRE steps until an event (module docstring); return (code, force, springs, wall_springs,
    stats) of the state the loop leaves, ``ctl``/``ictl``/``carry`` updated in place."""
    dt = ctl[DT]
    alpha = ctl[ALPHA]
    dt_max = ctl[DT_MAX]
    step = ictl[STEP]
    npos = ictl[NPOS]
    entry = ictl[ENTRY]
    energy, fsum, ncont, umax = stats
    code = STOP
    while True:
        if entry == ENTRY_AFTER_FORCES:  # Python rebuilt the list and computed the forces: judge them
            entry = ENTRY_TOP
            if not (energy <= ctl[E_LIMIT] and umax <= ctl[U_LIMIT]):
                code = GUARD
                break
            step += 1
        if entry == ENTRY_TOP:
            power, v2, f2, mt, mr = _kick(vel, force, inv_mass, dt)
            max_f2 = mt if mt > mr else mr  # Python's max(mt, mr): the first on a tie, the same value
            carry[0] = power
            carry[1] = v2
            carry[2] = f2
            carry[3] = max_f2
            fmax = math.sqrt(max_f2)
            fbar = fsum / ncont if ncont > 0 else 0.0
            ratio = fmax / fbar if fbar > 0 else math.inf
            if ratio <= ctl[TOL] or fmax <= ctl[FLOOR]:
                code = STOP
                break
            if step == ictl[MAX_STEPS]:
                code = LIMIT
                break
            if step >= ictl[NEXT_NEWTON] and ratio <= ctl[SWITCH]:
                code = NEWTON
                break
        else:
            power = carry[0]
            v2 = carry[1]
            f2 = carry[2]
        if entry == ENTRY_AFTER_RESOLVE:
            dt = min(dt, dt_max)
            alpha *= ctl[F_ALPHA]
        elif power > 0.0:
            npos += 1
            if npos > ictl[N_MIN]:
                dt *= ctl[F_INC]
                if dt > dt_max:
                    if ictl[IS_PENDING] != 0:  # Python asks the network for its sharp bound
                        code = PENDING
                        break
                    dt = min(dt, dt_max)
                alpha *= ctl[F_ALPHA]
        else:
            npos = 0
            alpha = ctl[ALPHA0]
            dt *= ctl[F_DEC]
            vel[:] = 0.0
            _, v2, f2, _, _ = _kick(vel, force, inv_mass, dt)
        entry = ENTRY_TOP
        c_f = alpha * math.sqrt(v2 / f2) if f2 > 0 else 0.0
        dmax2 = _mix_drift(pos, vel, force, 1.0 - alpha, c_f, dt, dq, disp)
        if dmax2 > ctl[REBUILD_D2]:
            code = REBUILD
            break
        if frictional:
            # dq is consumed here and rewritten by the next drift before it is read again, so it is not
            # zeroed per step; the caller zeroes it once when the loop hands the system back.
            force, springs, wall_springs, st = _frictional(pos, vel, dq, radii, masses, pairs, springs,
                                                           wall_springs, params)
        else:
            force, st = _frictionless(pos, vel, use_vel, radii, masses, pairs, params)
        energy, fsum, ncont, umax = st
        if not (energy <= ctl[E_LIMIT] and umax <= ctl[U_LIMIT]):
            code = GUARD
            break
        step += 1
    ctl[DT] = dt
    ctl[ALPHA] = alpha
    ictl[STEP] = step
    ictl[NPOS] = npos
    ictl[ENTRY] = entry
    return code, force, springs, wall_springs, (energy, fsum, ncont, umax)
