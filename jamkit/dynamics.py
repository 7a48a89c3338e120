"""Velocity-Verlet dynamics of a packing: the DEM time stepping behind ``Space.step`` and energy tests.

Without dashpots the scheme is symplectic: the total energy E = sum m v^2/2 + I omega^2/2 + U_elastic
shows bounded fluctuations of order (omega dt)^2 (no drift) while contacts stay linear springs.
Frictional contacts dissipate when they slide, so energy is conserved only while all of them stick.
"""

from __future__ import annotations

import numpy as np

from .kernels import KernelStats
from .packing import Packing
from .stability import check_time_step
from .system import System

__all__ = ["integrate", "verlet_step"]


def verlet_step(s: System, force: np.ndarray, dt: float, damp=None) -> tuple[np.ndarray, KernelStats]:
    """One velocity-Verlet step of ``s`` in place; ``damp(force, vel)`` adds a velocity-dependent damping
    force evaluated with the half-step velocity. Returns the new (damped) force and the
    :class:`~jamkit.kernels.KernelStats`."""
    s.vel += 0.5 * dt * force * s.inv_mass
    np.multiply(s.vel, dt, out=s.dq)
    s.pos += s.dq[:, :2]
    s.disp += s.dq[:, :2]
    s.maybe_rebuild(float(np.max(np.sum(s.disp**2, axis=1))))
    force, stats = s.forces()
    if damp is not None:
        force = damp(force, s.vel)
    s.vel += 0.5 * dt * force * s.inv_mass
    return force, stats


def integrate(p: Packing, dt: float, n_steps: int, kernel: str | None = None, *,
              record_energy: bool = False, check_dt: bool = True):
    """Advance ``p`` by ``n_steps`` velocity-Verlet steps of ``dt`` (absolute time; ``p.time_unit`` is
    t0 = sqrt(m_S/K_n), and stability needs dt < 2/omega_max, about 0.9 t0 in a dense packing).

    Dashpots act when the law has them (they see the half-step velocity). Returns the new packing, and
    with ``record_energy`` also the total energy after every step (array of n_steps + 1).

    >>> import jamkit
    >>> p = jamkit.Packing([[0.0, 0.0]], [0.5], boundary=jamkit.PeriodicBox(side=5.0), velocities=[[0.1, 0.0]])
    >>> q = integrate(p, 0.5, 10, kernel="numpy")
    >>> round(float(q.positions[0, 0]), 12)
    0.5
    """
    if check_dt:
        check_time_step(p, dt)
    s = System(p, kernel)
    force, stats = s.forces()
    energies = [stats.energy + s.kinetic_energy()] if record_energy else None
    for _ in range(int(n_steps)):
        force, stats = verlet_step(s, force, dt)
        if record_energy:
            energies.append(stats.energy + s.kinetic_energy())
    q = s.to_packing(at_rest=False)
    return (q, np.array(energies)) if record_energy else q

