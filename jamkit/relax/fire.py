"""FIRE (Bitzek et al., PRL 97, 170201 (2006)) with spins when mu > 0, and a Newton finish when
frictionless.

Semi-implicit Euler: the kick v += dt F/m, then the mixing v = (1 - alpha) v + alpha |v| F/|F| and the
drift x += dt v; uphill (P = F.v <= 0) the velocities are zeroed, dt halves and alpha restarts. The step
grows by FIRE_F_INC after FIRE_N_MIN downhill steps, up to the :class:`~.steplimit.StepLimit`.
Frictionless runs that have been slow (:func:`newton_spacing` steps) and are close (residual <=
NEWTON_SWITCH) finish with Newton's method on the elastic energy (:mod:`jamkit.newton`), so tol is
reached as P* -> 0.

Two loops run this algorithm: :func:`fire` below in Python (every kernel; the reference), and with the
numba kernels the compiled :func:`jamkit.kernels.numba_fast.fire_segment`, which returns to
:func:`_fire_compiled` only for rebuilds, the Newton finish, the stability bound, the step limit and the
guard (10 % cheaper per state at N = 2000, benchmarks/fire_loop.py). Both give the same trajectory bit
for bit (tests/test_fire_loop.py).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import NamedTuple

import numpy as np

from .. import constants as C
from ..kernels import KernelStats
from ..newton import newton_finish
from ..packing import Packing
from ..system import System
from .criterion import Guard, force_floor, residual, stop_reason
from .outcome import MethodOutcome
from .steplimit import StepLimit

__all__ = ["fire", "newton_spacing"]


#: Step with the compiled inner loop (:func:`jamkit.kernels.numba_fast.fire_segment`) when the kernel is numba. False
#: steps every kernel in the Python loop below, the reference the compiled loop is held to bit for bit.
COMPILED_LOOP = True


def newton_spacing(n: int) -> int:
    """FIRE steps before the first Newton attempt and between attempts, for ``n`` disks:
    NEWTON_AFTER_STEPS up to NEWTON_SPACING_N disks, times (N / NEWTON_SPACING_N)^RELAX_STEPS_EXPONENT
    above, the growth of an ordinary relaxation's steps with N (see jamkit.constants): "FIRE has been
    slow" means slow for a packing of this size. N = 5000: 5442 steps; 20000: 13 401; 10^5: 38 146.

    >>> newton_spacing(500), newton_spacing(2000), newton_spacing(20000)
    (3000, 3000, 13401)
    """
    return int(round(C.NEWTON_AFTER_STEPS * max(1.0, n / C.NEWTON_SPACING_N) ** C.RELAX_STEPS_EXPONENT))


class _Start(NamedTuple):
    """What both loops start from: the step limit, the force floor, the first forces and their stats, the
    guard, the step of the first Newton attempt, and the stopping rule as a function of (max |F|^2, stats)."""

    limit: StepLimit
    floor: float
    force: np.ndarray
    stats: KernelStats
    guard: Guard
    next_newton: int
    criterion: Callable


def _start(p: Packing, s: System, tol: float, max_steps: int, dt_max, check_dt: bool, newton: bool) -> _Start:
    limit = StepLimit(s, dt_max, C.FIRE_DT_MAX_FRICTIONAL if p.law.frictional else C.FIRE_DT_MAX, check_dt)
    if C.FIRE_DT0 * p.time_unit > limit.value:
        limit.resolve()  # a network so stiff that even the first step needs the sharp bound
    floor = force_floor(p)
    force, stats = s.forces()
    next_newton = newton_spacing(p.n) if (newton and not p.law.frictional) else max_steps + 1

    def criterion(max_f2: float, st) -> str | None:
        return stop_reason(residual(max_f2, st), tol, floor)

    return _Start(limit, floor, force, stats, Guard(stats, limit.bound, s.packing), next_newton, criterion)


def fire(p: Packing, tol: float, kernel, max_steps: int, dt_max, check_dt: bool, newton: bool) -> MethodOutcome:
    """Relax ``p`` with FIRE until :func:`~.criterion.stop_reason` holds or ``max_steps`` pass (see
    :func:`jamkit.relax` for the parameters; ``dt_max`` in units of t0)."""
    s = System.for_relaxation(p, kernel)
    start = _start(p, s, tol, max_steps, dt_max, check_dt, newton)
    if COMPILED_LOOP and s.kernel.NAME == "numba":
        return _fire_compiled(p, s, tol, max_steps, start)
    limit, floor, force, stats, guard, next_newton, criterion = start
    n_newton = 0
    dt_max = limit.value
    k = s.kernel
    dt, alpha, npos = min(C.FIRE_DT0 * p.time_unit, dt_max), C.FIRE_ALPHA0, 0
    reason, step = "max_steps", 0
    res = None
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
            next_newton = step + newton_spacing(p.n)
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


def _fire_compiled(p: Packing, s: System, tol: float, max_steps: int, start: _Start) -> MethodOutcome:
    """:func:`fire` with its ordinary steps run by :func:`jamkit.kernels.numba_fast.fire_segment`; Python
    handles what the loop hands back (the notes above it), exactly where the Python loop would."""
    from ..kernels import numba_fast as L  # the compiled loop and its event codes

    limit, floor, force, stats, guard, next_newton, criterion = start
    ctl = np.array([min(C.FIRE_DT0 * p.time_unit, limit.value), C.FIRE_ALPHA0, limit.value, tol, floor, C.NEWTON_SWITCH,
                    guard.limit, guard.u_limit, (0.5 * s.skin) ** 2, C.FIRE_F_INC, C.FIRE_F_DEC, C.FIRE_ALPHA0,
                    C.FIRE_F_ALPHA])
    ictl = np.array([0, 0, max_steps, next_newton, int(limit.pending), L.ENTRY_TOP, C.FIRE_N_MIN], dtype=np.int64)
    carry = np.zeros(4)
    springs = np.ascontiguousarray(s.springs) if s.frictional else np.zeros((0, 2))
    wall_springs = np.ascontiguousarray(s.wall_springs) if s.frictional else np.zeros((0, 2))
    n_newton, reason = 0, "max_steps"
    while True:
        code, force, springs, wall_springs, st = L.fire_segment(
            s.pos, s.vel, s.dq, s.disp, s.inv_mass, s.radii, s.masses, s.pairs, s.params, springs,
            wall_springs, s.frictional, s.use_vel, force, tuple(stats), ctl, ictl, carry)
        stats = KernelStats._make(st)
        if s.frictional:
            s.springs, s.wall_springs = springs, wall_springs
        step = int(ictl[L.STEP])
        if code == L.STOP or code == L.LIMIT:
            res = residual(float(carry[3]), stats)
            if code == L.STOP:
                reason = stop_reason(res, tol, floor)
            break
        if code == L.NEWTON:
            finish = newton_finish(s, criterion)
            force, stats = finish.force, finish.stats
            n_newton += finish.iterations
            ictl[L.NEXT_NEWTON] = step + newton_spacing(p.n)
            if finish.reason:
                res = residual(float(np.max(np.sum(force**2, axis=1))), stats)
                reason = finish.reason
                break
            ictl[L.ENTRY] = L.ENTRY_AFTER_KICK  # the attempt restored the state: carry on from the kick
        elif code == L.PENDING:
            ctl[L.DT_MAX], guard.bound = limit.resolve(), limit.bound
            ictl[L.IS_PENDING] = int(limit.pending)
            ictl[L.ENTRY] = L.ENTRY_AFTER_RESOLVE
        elif code == L.REBUILD:
            s.rebuild()
            if limit.refresh():  # a new pair list: a new network, a new stable step
                if ctl[L.DT] > limit.value:
                    limit.resolve()
                ctl[L.DT_MAX], guard.bound = limit.value, limit.bound
                ctl[L.DT] = min(ctl[L.DT], limit.value)
                ictl[L.IS_PENDING] = int(limit.pending)
            force, stats = s.forces()
            if s.frictional:
                springs, wall_springs = s.springs, s.wall_springs
            ictl[L.ENTRY] = L.ENTRY_AFTER_FORCES  # the loop judges these forces with the guard's test
        else:  # GUARD: the cheap test failed; the full check raises, or finds it harmless
            guard.check(stats, float(ctl[L.DT]), step)
            ictl[L.STEP] = step + 1
            ictl[L.ENTRY] = L.ENTRY_TOP
    s.dq[:] = 0.0  # the springs have absorbed the last drift (System.forces' contract; the loop skips it)
    return MethodOutcome(s, reason, step, res, stats, n_newton)
