"""Relaxation to static mechanical equilibrium: FIRE, damped dynamics, L-BFGS; loop and stopping rule.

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
from dataclasses import asdict, dataclass

import numpy as np

from . import constants as C
from .dynamics import verlet_step
from .errors import ConvergenceError, InputError, InstabilityError
from .newton import newton_finish
from .packing import Packing
from .stability import block_gershgorin_omega, check_time_step, omega_max, stable_bound
from .system import System

__all__ = ["relax", "RelaxReport", "METHODS"]

METHODS = ("fire", "damped", "lbfgs")


@dataclass(frozen=True)
class RelaxReport:
    """What a relaxation did. ``residual`` is max force (or torque/r) over the mean contact force."""

    method: str
    kernel: str
    converged: bool
    reason: str
    steps: int
    residual: float
    max_force: float
    mean_contact_force: float
    n_contacts: int
    energy: float
    wall_seconds: float
    n_rebuilds: int
    newton_iterations: int = 0

    def as_dict(self) -> dict:
        return asdict(self)


def force_floor(p: Packing) -> float:
    """The force floor of ``p`` (units K_n d_S, times K_n): round-off of its positions, see
    :data:`jamkit.constants.FORCE_FLOOR_ROUNDOFF`."""
    return min(C.FORCE_FLOOR, C.FORCE_FLOOR_ROUNDOFF * _EPS * p.boundary.size) * p.law.kn


_EPS = float(np.finfo(float).eps)


def _residual(max_f2: float, stats: tuple) -> tuple[float, float, float]:
    fmax = math.sqrt(max_f2)
    ncont = stats[2]
    fbar = stats[1] / ncont if ncont > 0 else 0.0
    return (fmax / fbar if fbar > 0 else math.inf), fmax, fbar


def _converged(res: float, fmax: float, tol: float, floor: float) -> str | None:
    if res <= tol:
        return "converged"
    if fmax <= floor:
        return "force floor"
    return None


class _Guard:
    """Detects blow-up of a dissipative run and names the time step and the stable bound.

    It judges the run against its own start, never the input: the energy may not grow ``factor``-fold
    and the largest reduced overlap may not close more than MAX_REDUCED_OVERLAP of its start's gap to
    full overlap (see jamkit.constants)."""

    def __init__(self, stats0: tuple, bound: float, packing: Packing, factor: float = C.ENERGY_BLOWUP_FACTOR):
        self.limit = factor * max(stats0[0], 1e-300)
        self.factor = factor
        u0 = min(max(stats0[3], 0.0), 1.0) if math.isfinite(stats0[3]) else 0.0
        self.u_limit = u0 + C.MAX_REDUCED_OVERLAP * (1.0 - u0)
        self.bound, self.packing, self.t0 = bound, packing, packing.time_unit

    def check(self, stats: tuple, dt: float, step: int, kinetic: float = 0.0) -> None:
        energy = stats[0] + kinetic
        if energy <= self.limit and stats[3] <= self.u_limit:
            return  # the common case, cheaply (NaN fails both comparisons and falls through)
        why = None
        if not all(math.isfinite(x) for x in stats) or not math.isfinite(kinetic):
            why = "forces or energy became non-finite"
        elif stats[3] > self.u_limit:
            why = (f"disks passed through each other (largest u/D grew to {stats[3]:.3g}, limit "
                   f"{self.u_limit:.3g} from the start's overlaps)")
        elif energy > self.limit and energy > 1e-12:
            why = f"the energy of a dissipative relaxation grew more than {self.factor:g}-fold"
        if why:
            if not math.isfinite(self.bound):  # not checked before the run: compute it now, for the message
                om = omega_max(self.packing)
                self.bound = 2.0 / om if om > 0 else math.inf
            raise InstabilityError(
                f"numerical blow-up at step {step}: {why}; time step dt = {dt / self.t0:.4g} t0, stable bound "
                f"2/omega_max = {self.bound / self.t0:.4g} t0. Lower the time step (dt_max) or the compression step."
            )


def _checked_dt(dt_max) -> float | None:
    """The user's dt_max (units of t0) as a float, or None for the default; InputError if not a step."""
    if dt_max is None:
        return None
    if isinstance(dt_max, bool) or not isinstance(dt_max, (int, float, np.integer, np.floating)):
        raise InputError(f"dt_max must be a positive number of time units t0, got {dt_max!r}.")
    if not (math.isfinite(dt_max) and dt_max > 0):
        raise InputError(f"dt_max must be a positive finite number of time units t0, got {dt_max!r}.")
    return float(dt_max)


class _StepLimit:
    """The largest time step of a run (absolute time).

    A ``dt_max`` the user set is checked once against 2/omega_max (``check_dt``) and refused above it.
    The default is ``min(cap, STABILITY_SAFETY * B)`` with B a lower bound of 2/omega_max of the current
    pair list, re-evaluated after every rebuild. B starts as the block-Gershgorin bound (O(M), valid for
    any normals, ~0.55-0.7 of the true bound); the eigenvalue solve that sharpens it is deferred until the
    integrator actually wants a larger step (``pending``). Deferring never changes the trajectory: a
    step below the cheap value is below the sharp one too, so the run is the one an eager solve at every
    rebuild would give, and the same as with the cap unchecked wherever the cap is stable. With
    ``check_dt=False`` the default is the cap, unchecked (callers that re-check at their own pace)."""

    def __init__(self, p: Packing, s: System, dt_max, cap: float, check_dt: bool):
        self.p, self.s, t0 = p, s, p.time_unit
        user = _checked_dt(dt_max)
        self.adaptive = user is None and check_dt
        self.cap = (cap if user is None else user) * t0
        self.value, self.bound, self.pending = self.cap, math.nan, False
        if user is not None and check_dt:
            self.bound = check_time_step(p, self.value)
        elif self.adaptive:
            self._cheap()
        self.seen = s.n_rebuilds

    def _cheap(self) -> None:
        s = self.s
        om = block_gershgorin_omega(self.p, s.pos, s.pairs, s.skin)
        cheap = 2.0 / om if om > 0 else math.inf
        self.value = min(self.cap, C.STABILITY_SAFETY * cheap)
        self.pending = self.value < self.cap  # the network's own bound may allow more
        self.bound = math.nan  # the exact bound is not known (the guard computes it for its message)

    def resolve(self) -> float:
        """Sharpen the bound with the eigenvalue solve (once per pair list); return the current value."""
        if self.pending:
            s = self.s
            self.bound = stable_bound(self.p, s.pos, s.pairs, self.cap / C.STABILITY_SAFETY, s.skin)
            self.value = min(self.cap, C.STABILITY_SAFETY * self.bound)
            self.pending = False
        return self.value

    def refresh(self) -> bool:
        """Re-evaluate after a rebuild; True when the value was re-evaluated."""
        if not self.adaptive or self.s.n_rebuilds == self.seen:
            return False
        self.seen = self.s.n_rebuilds
        self._cheap()
        return True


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
    damping, damping_strength : for 'damped' only: 'local' (Cundall coefficient, default 0.7),
        'viscous' (rate in 1/t0, default 0.5) or 'none' (contact dashpots only).
    check_dt : with ``dt_max`` given, check it against 2/omega_max before the run (refused above it);
        with the default ``dt_max``, take the step from the current network's bound, re-evaluated at
        every pair-list rebuild (see :class:`_StepLimit`). ``False``: the default cap, unchecked.
    newton : frictionless FIRE only: when FIRE has been slow (NEWTON_AFTER_STEPS steps) and is close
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
    n_newton = 0
    if method == "fire":
        system, out, n_newton = _fire(packing, tol, kernel, max_steps, dt_max, check_dt, newton)
    elif method == "damped":
        system, out = _damped(packing, tol, kernel, max_steps, dt_max, damping, damping_strength, check_dt)
    else:
        from .lbfgs import lbfgs_relax

        system, out = lbfgs_relax(packing, tol, kernel, max_steps)
    reason, steps, res, fmax, fbar, stats = out
    converged = reason in ("converged", "force floor")
    report = RelaxReport(
        method=method, kernel=system.kernel.NAME, converged=converged, reason=reason, steps=int(steps),
        residual=float(res), max_force=float(fmax), mean_contact_force=float(fbar), n_contacts=int(stats[2]),
        energy=float(stats[0]), wall_seconds=time.perf_counter() - t_start, n_rebuilds=system.n_rebuilds,
        newton_iterations=n_newton,
    )
    if not converged and on_limit == "raise":
        raise ConvergenceError(
            f"{method} relaxation stopped after {steps} steps without reaching equilibrium "
            f"(residual {res:.3g} > tol {tol:.3g}); raise max_steps or loosen tol."
        )
    return system.to_packing(at_rest=True), report


def _fire(p: Packing, tol: float, kernel, max_steps: int, dt_max, check_dt: bool, newton: bool):
    s = System(p.at_rest(), kernel)
    n_newton = 0

    def criterion(max_f2: float, st: tuple):
        r, fm, _ = _residual(max_f2, st)
        return _converged(r, fm, tol, floor)

    t0 = p.time_unit
    limit = _StepLimit(p, s, dt_max, C.FIRE_DT_MAX_FRICTIONAL if p.law.frictional else C.FIRE_DT_MAX, check_dt)
    if C.FIRE_DT0 * t0 > limit.value:
        limit.resolve()  # a network so stiff that even the first step needs the sharp bound
    dt_max = limit.value
    floor = force_floor(p)
    k = s.kernel
    dt, alpha, npos = min(C.FIRE_DT0 * t0, dt_max), C.FIRE_ALPHA0, 0
    force, stats = s.forces()
    guard = _Guard(stats, limit.bound, p)
    reason, step = "max_steps", 0
    res = fmax = fbar = math.inf
    next_newton = C.NEWTON_AFTER_STEPS if (newton and not p.law.frictional) else max_steps + 1
    for step in range(max_steps + 1):
        power, v2, f2, mt, mr = k.kick(s.vel, force, s.inv_mass, dt)
        res, fmax, fbar = _residual(max(mt, mr), stats)
        why = _converged(res, fmax, tol, floor)
        if why:
            reason = why
            break
        if step == max_steps:
            break
        if step >= next_newton and res <= C.NEWTON_SWITCH:
            # FIRE has been slow and is close: finish with Newton on the energy (jamkit.newton).
            why, its, force, stats = newton_finish(s, criterion)
            n_newton += its
            next_newton = step + C.NEWTON_AFTER_STEPS
            if why:
                res, fmax, fbar = _residual(float(np.max(np.sum(force**2, axis=1))), stats)
                reason = why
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
    return s, (reason, step, res, fmax, fbar, stats), n_newton


def _damped(p: Packing, tol: float, kernel, max_steps: int, dt_max, damping: str, strength, check_dt: bool):
    if damping not in ("local", "viscous", "none"):
        raise InputError(f"damping must be 'local', 'viscous' or 'none', got {damping!r}.")
    s = System(p.at_rest(), kernel)
    t0 = p.time_unit
    limit = _StepLimit(p, s, dt_max, C.DAMPED_DT, check_dt)
    dt = limit.resolve()  # velocity Verlet runs at its largest step throughout
    if strength is None:
        strength = 0.7 if damping == "local" else 0.5
    if damping == "local" and not 0.0 <= strength < 1.0:
        raise InputError(f"Cundall local damping must be in [0, 1), got {strength!r}.")
    floor = force_floor(p)
    s.use_vel = True
    sqrt_mk = np.sqrt(p.law.kn / s.inv_mass)
    contact_force = [None]  # the kernel's force before the global/local damping: what must balance

    def damp(force, vel):
        contact_force[0] = force
        return _apply_damping(force, vel, s.inv_mass, damping, strength, t0)

    force, stats = s.forces()
    force = damp(force, s.vel)
    # A stable damped run never gains energy beyond round-off; growth by half its start is a blow-up
    # (just below 2/omega_max velocity Verlet heats up without diverging fast).
    guard = _Guard(stats, limit.bound, p, factor=C.DAMPED_ENERGY_GROWTH)
    reason, step = "max_steps", 0
    res = fmax = fbar = math.inf
    for step in range(max_steps + 1):
        f = contact_force[0]
        mt = float(np.max(f[:, 0] ** 2 + f[:, 1] ** 2))
        mr = float(np.max(f[:, 2] ** 2)) if s.dof == 3 else 0.0
        res, fmax, fbar = _residual(max(mt, mr), stats)
        why = _converged(res, fmax, tol, floor)
        if why:
            # Only disks in contact must be at rest: a free rattler may drift or spin without force.
            touching = s.in_contact()
            vmax = float(np.max(np.abs(s.vel[touching]) * sqrt_mk[touching], initial=0.0))
            if vmax <= tol * fbar or vmax <= floor:
                reason = why
                break
        if step == max_steps:
            break
        # Velocity Verlet; dashpots and damping see the half-step velocity.
        force, stats = verlet_step(s, force, dt, damp)
        if limit.refresh():
            dt, guard.bound = limit.resolve(), limit.bound
        guard.check(stats, dt, step, s.kinetic_energy())
    return s, (reason, step, res, fmax, fbar, stats)


def _apply_damping(force, vel, inv_mass, kind, strength, t0):
    if kind == "local":
        # Cundall: oppose each velocity component with a fraction of the unbalanced force.
        return force - strength * np.abs(force) * np.sign(vel)
    if kind == "viscous":
        return force - (strength / t0) * vel / inv_mass
    return force
