"""The blow-up guard watches the overlaps, not only the energy.

A linear spring's energy stays bounded as two disks pass through each other (K_n u^2 / 2 <= K_n D^2 / 2
at full overlap), so an energy test alone cannot see it when the start already stores a comparable energy
(a dense packing far above jamming). Here one disk is put onto a neighbour's centre: the energy grows far less
than the 100-fold limit, the largest u/D beyond the start's limit, and the guard must name the overlap.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import jamkit
from jamkit import constants as C
from jamkit import scenarios
from jamkit.errors import InstabilityError
from jamkit.relax.criterion import Guard
from jamkit.system import System


def _stats(p):
    return System(p, "numpy").forces()[1]


def test_the_guard_stops_disks_passing_through_each_other_at_bounded_energy():
    # Relaxed loosely: a random start may hold a nearly coincident pair already (u/D ~ 0.97).
    p, _ = jamkit.relax(scenarios.overlapping(80, 3, rho_v=1.2, boundary="periodic"), tol=1e-2)
    start = _stats(p)
    guard = Guard(start, math.inf, p)
    guard.check(start, 0.1 * p.time_unit, 0)  # the start itself passes
    pos = np.array(p.positions, dtype=float)
    i = int(np.argmin(p.radii))
    d = p.boundary.displacement(pos - pos[i])
    d[i] = np.inf
    j = int(np.argmin(np.hypot(d[:, 0], d[:, 1])))  # i's nearest neighbour
    pos[i] = pos[j] + 0.01  # onto j's centre: u/D = 1 - 0.014 / (r_i + r_j) ~ 0.99
    moved = _stats(p.replace(positions=pos))
    u0 = start.max_overlap
    assert moved.max_overlap > u0 + C.MAX_REDUCED_OVERLAP * (1 - u0)  # the scene does what it claims
    assert moved.energy < 0.1 * C.ENERGY_BLOWUP_FACTOR * start.energy  # ... at an energy well below the limit
    with pytest.raises(InstabilityError, match="passed through each other"):
        guard.check(moved, 0.1 * p.time_unit, 7)
