"""Damped dynamics, the paper's DEM dynamic process: velocity Verlet with the law's contact dashpots plus
Cundall local damping, global viscous damping, or none.

Damping forces (per component, with the half-step velocity v):

* 'local' (Cundall):  F - c |F| sign(v), 0 <= c < 1 (dimensionless; default CUNDALL_DAMPING);
* 'viscous':          F - (rate / t0) m v (rate in 1/t0; default VISCOUS_DAMPING_RATE);
* 'none':             F (contact dashpots only).

Equilibrium needs the undamped contact force to balance (:mod:`.criterion`) and, because a moving
packing can pass through force balance, every touching disk's dashpot-equivalent force sqrt(m K_n) |v|
below tol f̄ (or the force floor).
"""

from __future__ import annotations

import numpy as np

from .. import constants as C
from ..dynamics import verlet_step
from ..errors import InputError
from ..packing import Packing
from ..system import System
from .criterion import Guard, force_floor, residual, stop_reason
from .outcome import MethodOutcome
from .steplimit import StepLimit

__all__ = ["DAMPINGS", "damped", "apply_damping"]

#: The damping kinds of the damped method.
DAMPINGS = ("local", "viscous", "none")


def damped(p: Packing, tol: float, kernel, max_steps: int, dt_max, damping: str, strength,
           check_dt: bool) -> MethodOutcome:
    """Relax ``p`` by damped velocity-Verlet dynamics (see :func:`jamkit.relax` for the parameters)."""
    if damping not in DAMPINGS:
        raise InputError(f"damping must be 'local', 'viscous' or 'none', got {damping!r}.")
    s = System.for_relaxation(p, kernel)
    t0 = p.time_unit
    limit = StepLimit(s, dt_max, C.DAMPED_DT, check_dt)
    dt = limit.resolve()  # velocity Verlet runs at its largest step throughout
    if strength is None:
        strength = C.CUNDALL_DAMPING if damping == "local" else C.VISCOUS_DAMPING_RATE
    if damping == "local" and not 0.0 <= strength < 1.0:
        raise InputError(f"Cundall local damping must be in [0, 1), got {strength!r}.")
    floor = force_floor(p)
    s.use_vel = True
    sqrt_mk = np.sqrt(p.law.kn / s.inv_mass)
    contact_force = [None]  # the kernel's force before the global/local damping: what must balance

    def damp(force, vel):
        contact_force[0] = force
        return apply_damping(force, vel, s.inv_mass, damping, strength, t0)

    force, stats = s.forces()
    force = damp(force, s.vel)
    # A stable damped run never gains energy beyond round-off; growth by half its start is a blow-up
    # (just below 2/omega_max velocity Verlet heats up without diverging fast).
    guard = Guard(stats, limit.bound, s.packing, factor=C.DAMPED_ENERGY_GROWTH)
    reason, step = "max_steps", 0
    res = None
    for step in range(max_steps + 1):
        f = contact_force[0]
        mt = float(np.max(f[:, 0] ** 2 + f[:, 1] ** 2))
        mr = float(np.max(f[:, 2] ** 2)) if s.dof == 3 else 0.0
        res = residual(max(mt, mr), stats)
        why = stop_reason(res, tol, floor)
        if why:
            # Only disks in contact must be at rest: a free rattler may drift or spin without force.
            touching = s.in_contact()
            vmax = float(np.max(np.abs(s.vel[touching]) * sqrt_mk[touching], initial=0.0))
            if vmax <= tol * res.mean_contact_force or vmax <= floor:
                reason = why
                break
        if step == max_steps:
            break
        # Velocity Verlet; dashpots and damping see the half-step velocity.
        force, stats = verlet_step(s, force, dt, damp)
        if limit.refresh():
            dt, guard.bound = limit.resolve(), limit.bound
        guard.check(stats, dt, step, s.kinetic_energy())
    return MethodOutcome(s, reason, step, res, stats)


def apply_damping(force: np.ndarray, vel: np.ndarray, inv_mass: np.ndarray, kind: str, strength: float,
                  t0: float) -> np.ndarray:
    """``force`` (N, dof) with the damping force of ``kind`` added (see the module docstring); ``vel`` the
    generalised velocity, ``inv_mass`` the (generalised) inverse masses, ``t0`` the time unit."""
    if kind == "local":
        # Cundall: oppose each velocity component with a fraction of the unbalanced force.
        return force - strength * np.abs(force) * np.sign(vel)
    if kind == "viscous":
        return force - (strength / t0) * vel / inv_mass
    return force
