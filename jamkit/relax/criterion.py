"""The equilibrium criterion shared by every relaxation method, and the guard against blow-up.

**Criterion.** With f̄ the mean elastic normal force over all contacts (disk-disk and disk-wall),

.. math:: \\max_\\alpha \\max(|F_\\alpha|, |\\tau_\\alpha| / r_\\alpha) \\le \\mathrm{tol}\\; \\bar f

(the torque term only when mu > 0), or the largest residual below the round-off floor
:func:`force_floor` = 16 eps L K_n (unjammed packings, where f̄ -> 0 and the ratio is undefined; see
jamkit.constants.FORCE_FLOOR_ROUNDOFF). :class:`Residual`, :func:`residual` and :func:`stop_reason` are
written in :mod:`jamkit.kernels.stopping` (the Python FIRE segment reads them there) and re-exported here.

**Guard.** Non-finite numbers, an energy growth of a dissipative relaxation beyond a factor, or disks
passing through each other (the largest u/D closing MAX_REDUCED_OVERLAP of its start's gap to 1) raise
:class:`~jamkit.errors.InstabilityError` naming the time step and the stable bound 2/omega_max.
"""

from __future__ import annotations

import math

import numpy as np

from .. import constants as C
from ..errors import InstabilityError
from ..kernels import KernelStats
from ..kernels.stopping import Residual, residual, stop_reason
from ..packing import Packing
from ..stability import omega_max

__all__ = ["Residual", "force_floor", "residual", "stop_reason", "Guard"]

_EPS = float(np.finfo(float).eps)


def force_floor(p: Packing) -> float:
    """The force floor of ``p`` (units K_n d_S, times K_n): round-off of its positions,
    min(FORCE_FLOOR, FORCE_FLOOR_ROUNDOFF eps L) K_n, see :data:`jamkit.constants.FORCE_FLOOR_ROUNDOFF`."""
    return min(C.FORCE_FLOOR, C.FORCE_FLOOR_ROUNDOFF * _EPS * p.boundary.size) * p.law.kn


class Guard:
    """Detects blow-up of a dissipative run and names the time step and the stable bound.

    It judges the run against its own start, never the input: the energy may not grow ``factor``-fold
    and the largest reduced overlap may not close more than MAX_REDUCED_OVERLAP of its start's gap to
    full overlap (see jamkit.constants). ``bound`` (absolute time) is the stable step 2/omega_max when
    known, else NaN (then computed for the message)."""

    def __init__(self, stats0: KernelStats, bound: float, packing: Packing,
                 factor: float = C.ENERGY_BLOWUP_FACTOR):
        self.limit = factor * max(stats0.energy, 1e-300)
        self.factor = factor
        u0 = min(max(stats0.max_overlap, 0.0), 1.0) if math.isfinite(stats0.max_overlap) else 0.0
        self.u_limit = u0 + C.MAX_REDUCED_OVERLAP * (1.0 - u0)
        self.bound, self.packing, self.t0 = bound, packing, packing.time_unit

    def check(self, stats: KernelStats, dt: float, step: int, kinetic: float = 0.0) -> None:
        """Raise :class:`~jamkit.errors.InstabilityError` when ``stats`` (plus the ``kinetic`` energy,
        units K_n d_S^2) show a blow-up at ``step`` with time step ``dt`` (absolute time); else return."""
        energy = stats.energy + kinetic
        if energy <= self.limit and stats.max_overlap <= self.u_limit:
            return  # the common case, cheaply (NaN fails both comparisons and falls through)
        why = None
        if not all(math.isfinite(x) for x in stats) or not math.isfinite(kinetic):
            why = "forces or energy became non-finite"
        elif stats.max_overlap > self.u_limit:
            why = (f"disks passed through each other (largest u/D grew to {stats.max_overlap:.3g}, limit "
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
