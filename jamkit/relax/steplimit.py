"""The time-step limit of a relaxation: the user's ``dt_max`` checked, or the network's own stable step.

The default step is min(cap, STABILITY_SAFETY B), B a lower bound of 2/omega_max of the current pair
list (:mod:`jamkit.stability`), re-evaluated at every pair-list rebuild; a ``dt_max`` the user sets is
checked once against 2/omega_max and refused above it.
"""

from __future__ import annotations

import math

import numpy as np

from .. import constants as C
from ..errors import InputError
from ..stability import block_gershgorin_omega, check_time_step, stable_bound
from ..system import System

__all__ = ["StepLimit", "checked_dt", "step_cap"]


def checked_dt(dt_max) -> float | None:
    """The user's dt_max (units of t0) as a float, or None for the default; InputError if not a step."""
    if dt_max is None:
        return None
    if isinstance(dt_max, bool) or not isinstance(dt_max, (int, float, np.integer, np.floating)):
        raise InputError(f"dt_max must be a positive number of time units t0, got {dt_max!r}.")
    if not (math.isfinite(dt_max) and dt_max > 0):
        raise InputError(f"dt_max must be a positive finite number of time units t0, got {dt_max!r}.")
    return float(dt_max)


def step_cap(dt_max, cap: float, t0: float) -> float:
    """A run's largest step (absolute time): the user's ``dt_max`` (units of t0, checked by
    :func:`checked_dt`), or the method's default ``cap`` (units of t0) when it is None; ``t0`` the time unit."""
    user = checked_dt(dt_max)
    return (cap if user is None else user) * t0


class StepLimit:
    """The largest time step of a run (absolute time).

    A ``dt_max`` the user set is checked once against 2/omega_max (``check_dt``) and refused above it.
    The default is ``min(cap, STABILITY_SAFETY * B)`` with B a lower bound of 2/omega_max of the current
    pair list, re-evaluated after every rebuild. B starts as the block-Gershgorin bound (O(M), valid for
    any normals, ~0.55-0.7 of the true bound); the eigenvalue solve that sharpens it is deferred until the
    integrator actually wants a larger step (``pending``). Deferring never changes the trajectory: a
    step below the cheap value is below the sharp one too, so the run is the one an eager solve at every
    rebuild would give, and the same as with the cap unchecked wherever the cap is stable. With
    ``check_dt=False`` the default is the cap, unchecked (callers that re-check at their own pace). Every
    bound is computed for the inertia the integrator uses, ``s.inertia`` (FIRE's scaled masses with mass
    scaling, refreshed with the pair list)."""

    def __init__(self, s: System, dt_max, cap: float, check_dt: bool):
        p = s.packing
        self.s, t0 = s, p.time_unit
        user = checked_dt(dt_max)
        self.adaptive = user is None and check_dt
        self.cap = step_cap(user, cap, t0)
        self.value, self.bound, self.pending = self.cap, math.nan, False
        if user is not None and check_dt:
            self.bound = check_time_step(p, self.value, masses=s.inertia)
        elif self.adaptive:
            self._cheap()
        self.seen = s.n_rebuilds

    def _cheap(self) -> None:
        s = self.s
        # s.packing, not the caller's: its radii and masses are in the order of s.pos and s.pairs.
        om = block_gershgorin_omega(s.packing, s.pos, s.pairs, s.skin, s.inertia, s.listed_wall())
        cheap = 2.0 / om if om > 0 else math.inf
        self.value = min(self.cap, C.STABILITY_SAFETY * cheap)
        self.pending = self.value < self.cap  # the network's own bound may allow more
        self.bound = math.nan  # the exact bound is not known (the guard computes it for its message)

    def resolve(self) -> float:
        """Sharpen the bound with the eigenvalue solve (once per pair list); return the current value."""
        if self.pending:
            s = self.s
            # The rebuild's wall contacts when no disk has moved since (105 of 110 solves at N = 2000).
            self.bound = stable_bound(s.packing, s.pos, s.pairs, self.cap / C.STABILITY_SAFETY, s.skin, s.inertia,
                                      s.listed_wall())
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
