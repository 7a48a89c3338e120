"""FIRE (Bitzek et al., PRL 97, 170201 (2006)) with spins when mu > 0, and a Newton finish when
frictionless: one driver over a kernel's step segment.

Semi-implicit Euler: the kick v += dt F/m, then the mixing v = (1 - alpha) v + alpha |v| F/|F| and the
drift x += dt v; uphill (P = F.v <= 0) the velocities are zeroed, dt halves and alpha restarts. The step
grows by FIRE_F_INC after FIRE_N_MIN downhill steps, up to the :class:`~.steplimit.StepLimit`.
Frictionless runs that have been slow (:func:`newton_spacing` steps) and are close (residual <=
NEWTON_SWITCH) finish with Newton's method on the elastic energy (:mod:`jamkit.newton`), so tol is
reached as P* -> 0, unless FIRE's own rate says that it will be done before an attempt could pay
(:func:`newton_attempt_steps`, :func:`fire_steps_left`).

The ordinary steps are a kernel's ``fire_segment`` (:func:`jamkit.kernels.numpy_ref.fire_segment` in
Python, :func:`jamkit.kernels.numba_fast.fire_segment` compiled, bit for bit the same over the same
force kernels); :func:`fire` is the one driver that handles what a segment hands back (the events of
:mod:`jamkit.kernels.layout`): the Newton attempts, the pending stability bound, rebuilds with their new
stable step, the blow-up guard, the step limit and stopping. The segment and the driver share the
control vectors through :class:`FireControl`, slot by name.
"""

from __future__ import annotations

import contextlib
import functools
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .. import constants as C
from ..kernels import KernelStats, numpy_ref
from ..kernels import layout as L
from ..kernels.threads import layer_guard, use_segment_threads
from ..newton import newton_finish
from ..packing import Packing
from ..system import System
from .criterion import Guard, force_floor, residual, stop_reason
from .outcome import MethodOutcome
from .steplimit import StepLimit, step_cap
from .variants import VARIANTS, FireVariant

__all__ = ["fire", "newton_spacing", "newton_attempt_steps", "fire_steps_left", "FireControl"]


#: Step with the kernel's own segment (compiled with numba). False steps every kernel with the Python
#: segment of numpy_ref over that kernel's force functions: the reference the compiled segment is held to
#: bit for bit (tests/test_fire_loop.py).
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


def newton_attempt_steps(n: int) -> int:
    """What a Newton attempt costs, in FIRE steps of a packing of ``n`` disks: NEWTON_ATTEMPT_STEPS up to
    NEWTON_SPACING_N disks, times (N / NEWTON_SPACING_N)^NEWTON_ATTEMPT_EXPONENT above (the factorisation
    grows faster than a FIRE step; see jamkit.constants). 0 when the look-ahead is off.

    >>> newton_attempt_steps(500), newton_attempt_steps(2000), newton_attempt_steps(20000)
    (450, 450, 1184)
    """
    return int(round(C.NEWTON_ATTEMPT_STEPS * max(1.0, n / C.NEWTON_SPACING_N) ** C.NEWTON_ATTEMPT_EXPONENT))


def fire_steps_left(first: tuple[int, float], now: tuple[int, float], tol: float) -> float:
    """FIRE's steps from ``now`` until the force ratio reaches ``tol``, extrapolated from its fall since
    ``first`` ((step, ratio) pairs): r(k) = r_now exp(-c (k - k_now)) with c = ln(r_first / r_now) /
    (k_now - k_first), so the steps left are ln(r_now / tol) / c; inf where the ratio did not fall.
    FIRE converges linearly on a settled contact set, so this is a rough guide, not a bound: over 60 due
    points of 0.5 % shrinks at N = 300 (circle and box, seeds 1-4; the window 50 or 100 steps) the
    estimate was a median 0.99 of the steps FIRE then took (10-90 %: 0.68-3.6, shortest 0.40), and inf in
    12 (the ratio rose over the window; FIRE then took 233-637 steps more).

    >>> round(fire_steps_left((3000, 1e-3), (3450, 1e-4), 1e-6))
    900
    >>> fire_steps_left((3000, 1e-3), (3450, 2e-3), 1e-6)
    inf
    """
    (k0, r0), (k1, r1) = first, now
    if r1 >= r0:
        return math.inf
    return math.log(r1 / tol) / (math.log(r0 / r1) / (k1 - k0))


class _LookAhead:
    """Whether a due Newton attempt is worth making (see NEWTON_ATTEMPT_STEPS): the first time an attempt
    is due, FIRE runs ``steps`` more (the window opens); at the next due point the attempt is made only if
    the force ratio fell over the window and :func:`fire_steps_left` exceeds ``steps`` as well. A ratio
    that rose means that the contact set is still changing, where Newton's model does not hold: all 55
    attempts made after a rise in the fast and slow suites and the paper run failed (benchmarks/README.md).
    A skipped attempt, like a failed one, leaves FIRE's trajectory as it was: the state is not touched."""

    def __init__(self, steps: int):
        self.steps, self.first = steps, None

    def verdict(self, step: int, ratio: float, tol: float) -> bool | None:
        """None: the window opens here; True: attempt; False: FIRE finishes first, or does not converge yet."""
        if self.first is None:
            self.first = (step, ratio)
            return None
        first, self.first = self.first, None
        left = fire_steps_left(first, (step, ratio), tol)
        return math.isfinite(left) and left > self.steps


class _Slot:
    """One named slot of a :class:`FireControl` vector (``ctl``, ``ictl`` or ``carry``), read as ``kind``."""

    def __init__(self, vector: str, index: int, kind: type):
        self.vector, self.index, self.kind = vector, index, kind

    def __get__(self, obj, owner=None):
        return self if obj is None else self.kind(getattr(obj, self.vector)[self.index])

    def __set__(self, obj, value) -> None:
        getattr(obj, self.vector)[self.index] = value


class FireControl:
    """The control vectors a FIRE segment reads and writes (layout in :mod:`jamkit.kernels.layout`), by name.

    ``ctl`` (float64): ``dt``, ``alpha`` and ``dt_max`` (absolute time), ``tol``, ``floor`` (K_n d_S),
    ``switch`` (NEWTON_SWITCH), the guard's ``energy_limit`` (K_n d_S^2) and ``overlap_limit`` (u/D), the
    rebuild threshold ``rebuild_d2`` = (skin / 2)^2 (d_S^2) and FIRE's ``f_inc``, ``f_dec``, ``alpha0``,
    ``f_alpha``; ``ictl`` (int64): ``step``, ``npos``, ``max_steps``, ``next_newton``, ``pending`` (0/1),
    ``entry``, ``n_min``; ``carry`` (float64): the last kick's ``power``, ``v2``, ``f2`` and ``max_f2``.
    FIRE's constants and ``switch`` (unless given) are read from :mod:`jamkit.constants` when it is built.

    >>> c = FireControl(dt=0.05, dt_max=0.7, tol=1e-6, floor=0.0, energy_limit=1.0, overlap_limit=0.5,
    ...                 rebuild_d2=0.04, max_steps=10, next_newton=11, pending=False)
    >>> c.dt, c.alpha, c.entry == L.ENTRY_TOP, float(c.ctl[L.C_F_INC])
    (0.05, 0.1, True, 1.1)
    """

    dt = _Slot("ctl", L.C_DT, float)
    alpha = _Slot("ctl", L.C_ALPHA, float)
    dt_max = _Slot("ctl", L.C_DT_MAX, float)
    tol = _Slot("ctl", L.C_TOL, float)
    floor = _Slot("ctl", L.C_FLOOR, float)
    switch = _Slot("ctl", L.C_SWITCH, float)
    energy_limit = _Slot("ctl", L.C_E_LIMIT, float)
    overlap_limit = _Slot("ctl", L.C_U_LIMIT, float)
    rebuild_d2 = _Slot("ctl", L.C_REBUILD_D2, float)
    f_inc = _Slot("ctl", L.C_F_INC, float)
    f_dec = _Slot("ctl", L.C_F_DEC, float)
    alpha0 = _Slot("ctl", L.C_ALPHA0, float)
    f_alpha = _Slot("ctl", L.C_F_ALPHA, float)
    dt_min = _Slot("ctl", L.C_DT_MIN, float)
    step = _Slot("ictl", L.I_STEP, int)
    npos = _Slot("ictl", L.I_NPOS, int)
    max_steps = _Slot("ictl", L.I_MAX_STEPS, int)
    next_newton = _Slot("ictl", L.I_NEXT_NEWTON, int)
    pending = _Slot("ictl", L.I_PENDING, bool)
    entry = _Slot("ictl", L.I_ENTRY, int)
    n_min = _Slot("ictl", L.I_N_MIN, int)
    settle_k = _Slot("ictl", L.I_SETTLE_K, int)
    stable = _Slot("ictl", L.I_STABLE, int)
    settled_switch = _Slot("ctl", L.C_SETTLED_SWITCH, float)
    backstep = _Slot("ictl", L.I_BACKSTEP, bool)
    delay = _Slot("ictl", L.I_DELAY, int)
    n_back = _Slot("ictl", L.I_N_BACK, int)
    chunks = _Slot("ictl", L.I_CHUNKS, int)
    max_f2 = _Slot("carry", L.K_MAX_F2, float)

    def __init__(self, *, dt: float, dt_max: float, tol: float, floor: float, energy_limit: float,
                 overlap_limit: float, rebuild_d2: float, max_steps: int, next_newton: int, pending: bool,
                 switch: float | None = None, variant: FireVariant = VARIANTS["fire"]):
        self.ctl = np.zeros(L.C_SIZE)
        self.ictl = np.zeros(L.I_SIZE, dtype=np.int64)
        self.carry = np.zeros(L.K_SIZE)
        v = variant  # FIRE's constants and uphill rule (jamkit.relax.variants); dt_min relative to the first dt
        self.dt, self.alpha, self.dt_max, self.tol, self.floor, self.switch = (
            dt, v.alpha0, dt_max, tol, floor, C.NEWTON_SWITCH if switch is None else switch)
        self.energy_limit, self.overlap_limit, self.rebuild_d2 = energy_limit, overlap_limit, rebuild_d2
        self.f_inc, self.f_dec, self.alpha0, self.f_alpha = v.f_inc, v.f_dec, v.alpha0, v.f_alpha
        self.max_steps, self.next_newton, self.pending = max_steps, next_newton, pending
        self.entry, self.n_min = L.ENTRY_TOP, v.n_min
        self.dt_min, self.backstep, self.delay = v.dt_min_ratio * dt, v.backstep, v.delay


@dataclass
class _FireRun:
    """What the driver starts from: the step limit, the guard, the Newton spacing (steps between attempts;
    None without Newton), the stopping rule as a function of (max |F|^2, stats) (the one
    :func:`jamkit.newton.newton_finish` stops by), the control vectors, and the first state's forces and
    stats."""

    limit: StepLimit
    guard: Guard
    spacing: int | None
    criterion: Callable
    control: FireControl
    force: np.ndarray
    stats: KernelStats


def _default_cap(p: Packing) -> float:
    """FIRE's default step cap (units of t0): FIRE_DT_MAX, FIRE_DT_MAX_FRICTIONAL with friction."""
    return C.FIRE_DT_MAX_FRICTIONAL if p.law.frictional else C.FIRE_DT_MAX


def _scaled_step(p: Packing, dt_max) -> float:
    """The step FIRE's scaled masses are made stable for (absolute time): the run's largest step, the
    user's ``dt_max`` or the default cap, as :class:`~.steplimit.StepLimit` takes it."""
    return step_cap(dt_max, _default_cap(p), p.time_unit)


def _start(p: Packing, s: System, tol: float, max_steps: int, dt_max, check_dt: bool, newton: bool,
           variant: FireVariant = VARIANTS["fire"]) -> _FireRun:
    """The start of a FIRE run of ``p`` on ``s`` (see :class:`_FireRun`) with the ``variant``'s constants;
    the step limit is the one of ``s``'s inertia (its scaled masses with mass scaling)."""
    limit = StepLimit(s, dt_max, _default_cap(p), check_dt)
    if C.FIRE_DT0 * p.time_unit > limit.value:
        limit.resolve()  # a network so stiff that even the first step needs the sharp bound
    floor = force_floor(p)
    force, stats = s.forces()
    spacing = newton_spacing(p.n) if (newton and not p.law.frictional) else None
    guard = Guard(stats, limit.bound, s.packing)

    def criterion(max_f2: float, st) -> str | None:
        return stop_reason(residual(max_f2, st), tol, floor)

    ctl = FireControl(dt=min(C.FIRE_DT0 * p.time_unit, limit.value), dt_max=limit.value, tol=tol, floor=floor,
                      energy_limit=guard.limit, overlap_limit=guard.u_limit, rebuild_d2=(0.5 * s.skin) ** 2,
                      max_steps=max_steps, next_newton=max_steps + 1 if spacing is None else spacing,
                      pending=limit.pending, variant=variant)
    ctl.chunks = 2 if p.n >= C.THREADS_MIN_N else 1
    return _FireRun(limit, guard, spacing, criterion, ctl, force, stats)


def _segment(s: System):
    """The step segment of ``s``'s kernel, or with COMPILED_LOOP off the Python one over its kernels."""
    if COMPILED_LOOP:
        return s.kernel.fire_segment
    return functools.partial(numpy_ref.fire_segment, ops=s.kernel)


def fire(p: Packing, tol: float, kernel, max_steps: int, dt_max, check_dt: bool, newton: bool,
         trigger: str = "schedule", mass_scaling: bool = False, variant: str = "fire") -> MethodOutcome:
    """Relax ``p`` with FIRE until :func:`~.criterion.stop_reason` holds or ``max_steps`` pass: the one
    driver over the kernel's step segment (the module docstring). ``tol`` (dimensionless) as in
    :func:`jamkit.relax`, ``dt_max`` in units of t0 (None: the network's stable step), ``check_dt``
    as in :class:`~.steplimit.StepLimit`, ``newton`` enables the frictionless Newton finish and
    ``trigger`` (one of NEWTON_TRIGGERS) says when it is tried: "schedule", every :func:`newton_spacing`
    steps below NEWTON_SWITCH, once :func:`newton_attempt_steps` more steps show that FIRE is not about
    to finish by itself; "settled", once the contact count has not changed for NEWTON_SETTLED_STEPS
    kicks and the force ratio is <= NEWTON_SETTLED_SWITCH (after a failed attempt: twice as many kicks).
    ``mass_scaling`` gives FIRE per-disk masses (:func:`jamkit.system.scaled_masses`), ``variant`` is a key
    of :data:`~.variants.VARIANTS` ('fire' or 'fire2')."""
    s = System.for_relaxation(p, kernel, _scaled_step(p, dt_max) if mass_scaling else None)
    run = _start(p, s, tol, max_steps, dt_max, check_dt, newton, VARIANTS[variant])
    if trigger == "settled" and run.spacing is not None:
        run.control.settle_k, run.control.settled_switch = C.NEWTON_SETTLED_STEPS, C.NEWTON_SETTLED_SWITCH
    limit, guard, ctl, force, stats = run.limit, run.guard, run.control, run.force, run.stats
    segment = _segment(s)
    springs = np.ascontiguousarray(s.springs) if s.frictional else np.zeros((0, 2))
    wall_springs = np.ascontiguousarray(s.wall_springs) if s.frictional else np.zeros((0, 2))
    n_newton, reason = 0, "max_steps"
    ahead = newton_attempt_steps(p.n) if (trigger == "schedule" and run.spacing is not None) else 0
    look = _LookAhead(ahead) if ahead > 0 else None
    while True:
        if ctl.chunks > 1:  # the chunks' threads: all, or one while another relaxation runs beside this one
            use_segment_threads()
        with layer_guard() if ctl.chunks > 1 else contextlib.nullcontext():
            code, force, springs, wall_springs, st = segment(
                s.pos, s.vel, s.dq, s.disp, s.inv_mass, s.radii, s.masses, s.pairs, s.near_wall, s.params,
                springs, wall_springs, s.frictional, s.use_vel, force, tuple(stats), ctl.ctl, ctl.ictl, ctl.carry)
        stats = KernelStats._make(st)
        if s.frictional:
            s.springs, s.wall_springs = springs, wall_springs
        step = ctl.step
        if code == L.STOP or code == L.LIMIT:
            res = residual(ctl.max_f2, stats)
            if code == L.STOP:
                reason = stop_reason(res, tol, ctl.floor)
            break
        if code == L.NEWTON and look is not None:  # due: but would an attempt pay, even if it succeeded?
            worth = look.verdict(step, residual(ctl.max_f2, stats).ratio, tol)
            if not worth:  # FIRE goes on from the state it stopped in: the window opens, or FIRE is nearly done
                ctl.next_newton = step + (look.steps if worth is None else run.spacing)
                ctl.entry = L.ENTRY_AFTER_KICK
                continue
        if code == L.NEWTON:  # FIRE has been slow and is close: finish with Newton on the energy
            finish = newton_finish(s, run.criterion)
            n_newton += finish.iterations
            ctl.next_newton = step + run.spacing
            if finish.reason:
                force, stats = finish.force, finish.stats
                res = residual(float(np.max(np.sum(force**2, axis=1))), stats)
                reason = finish.reason
                break
            # The attempt restored the state (velocities too): carry on with the segment's own forces. The
            # ones the attempt recomputed there differ in the last bits where the segment sums in chunks.
            ctl.entry = L.ENTRY_AFTER_KICK
            ctl.stable, ctl.settle_k = 0, 2 * ctl.settle_k  # settled trigger: twice the quiet kicks (0 stays off)
        elif code == L.PENDING:  # the cheap bound binds: ask the network for its own
            ctl.dt_max, guard.bound = limit.resolve(), limit.bound
            ctl.pending = limit.pending
            ctl.entry = L.ENTRY_AFTER_RESOLVE
        elif code == L.REBUILD:
            s.rebuild()
            if limit.refresh():  # a new pair list: a new network, a new stable step
                if ctl.dt > limit.value:
                    limit.resolve()  # the cheap bound would bind right now
                ctl.dt_max, guard.bound = limit.value, limit.bound
                ctl.dt = min(ctl.dt, limit.value)
                ctl.pending = limit.pending
            force, stats = s.forces()
            if s.frictional:
                springs, wall_springs = s.springs, s.wall_springs
            ctl.entry = L.ENTRY_AFTER_FORCES  # the segment judges these forces with the guard's test
        else:  # GUARD: the cheap test failed; the full check raises, or finds it harmless
            guard.check(stats, ctl.dt, step)
            ctl.step = step + 1
            ctl.entry = L.ENTRY_TOP
    s.dq[:] = 0.0  # the springs have absorbed the last drift (System.forces' contract; the segment skips it)
    return MethodOutcome(s, reason, step, res, stats, n_newton)
