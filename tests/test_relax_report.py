"""The kernel statistics and the relaxation report say what their names say.

Both are held to an O(N^2) recount over all pairs and all disks (the brute tier), written here from the
definitions in the KernelStats docstring: contact c has overlap u_c = r_i + r_j - |x_j - x_i| > 0 (minimum
image) or u_c = |x| + r - R > 0 at the circular wall (D = 2 r there, r_i + r_j for a pair), elastic normal
force K_n u_c, energy K_n u_c^2 / 2. A field read under the wrong name (the stats were a positional
4-tuple read as stats[0..3]; the methods' outcomes a 6-tuple) shows up as a mismatch of orders of
magnitude: energy ~ K_n u^2 against force sums ~ K_n u, counts ~ 10^2, u/D ~ 10^-2.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import near_static_start

import jamkit
from jamkit import scenarios
from jamkit.boundary import CircularWall
from jamkit.kernels import KERNELS
from jamkit.system import System

EPS = float(np.finfo(float).eps)


def recount(p):
    """Brute-force contacts of a frictionless view of ``p``: (energy, sum K_n u, n, max u/D, net forces)."""
    pos, r, kn = np.asarray(p.positions, float), np.asarray(p.radii, float), p.law.kn
    n = len(r)
    i, j = np.triu_indices(n, 1)
    d = p.boundary.displacement(pos[j] - pos[i])
    dist = np.hypot(d[:, 0], d[:, 1])
    u = r[i] + r[j] - dist
    c = u > 0
    i, j, d, dist, u, size = i[c], j[c], d[c], dist[c], u[c], (r[i] + r[j])[c]
    force = np.zeros((n, 2))
    f = (kn * u / dist)[:, None] * d  # on j, away from i
    np.add.at(force, j, f)
    np.add.at(force, i, -f)
    energy, fsum, count, umax = 0.5 * kn * float(u @ u), kn * float(u.sum()), len(u), float(np.max(u / size))
    if isinstance(p.boundary, CircularWall):
        knw = kn if p.boundary.kn is None else p.boundary.kn
        rho = np.hypot(pos[:, 0], pos[:, 1])
        uw = rho + r - p.boundary.radius
        k = np.flatnonzero(uw > 0)
        force[k] -= (knw * uw[k] / rho[k])[:, None] * pos[k]
        energy += 0.5 * knw * float(uw[k] @ uw[k])
        fsum += knw * float(uw[k].sum())
        count += len(k)
        umax = max(umax, float(np.max(uw[k] / (2 * r[k]), initial=0.0)))
    return energy, fsum, count, umax, force


@pytest.mark.parametrize("kernel", KERNELS)
@pytest.mark.parametrize("boundary,mu", [("circle", 0.0), ("periodic", 0.0), ("circle", 0.5)])
def test_kernel_stats_fields_are_what_their_names_say(kernel, boundary, mu):
    """An unrelaxed random start (overlaps u ~ 0.1 d_S, none near 0, so the count is unambiguous). With
    friction the springs start at zero, so the energy is the normal springs' alone."""
    p = scenarios.overlapping(80, 3, rho_v=1.0, mu=mu, boundary=boundary)
    _, stats = System(p, kernel).forces()
    energy, fsum, count, umax, _ = recount(p)
    # Sums of ~200 terms in another order: relative round-off <~ 200 eps ~ 4e-14; 1e-12 leaves 25x.
    assert stats.energy == pytest.approx(energy, rel=1e-12)
    assert stats.normal_force_sum == pytest.approx(fsum, rel=1e-12)
    assert stats.n_contacts == count
    assert stats.max_overlap == pytest.approx(umax, rel=1e-12)


@pytest.mark.parametrize("method,tol", [("fire", 1e-6), ("damped", 1e-4), ("lbfgs", 1e-5)])
def test_relax_report_describes_the_returned_packing(method, tol):
    """Each method's outcome reaches the report under the right names: the report's energy, contact count,
    mean contact force and largest net force are those of the packing relax returns."""
    q, rep = jamkit.relax(near_static_start(60, 2, "circle"), method=method, tol=tol)
    energy, fsum, count, _, force = recount(q)
    u_scale = q.boundary.size
    # Contacts whose overlap is within round-off of 0 (|u| < 64 eps L) may count either way.
    pos, r = np.asarray(q.positions), np.asarray(q.radii)
    ii, jj = np.triu_indices(len(r), 1)
    gap = r[ii] + r[jj] - np.linalg.norm(q.boundary.displacement(pos[jj] - pos[ii]), axis=1)
    gap = np.concatenate([gap, np.hypot(pos[:, 0], pos[:, 1]) + r - q.boundary.radius])
    ambiguous = int(np.sum(np.abs(gap) < 64 * EPS * u_scale))
    assert abs(rep.n_contacts - count) <= ambiguous
    # The report is computed on the stepped arrays, the recount on the returned packing: the same
    # positions (up to a copy), summed in another order -> relative round-off ~ M eps; 1e-9 is generous.
    assert rep.energy == pytest.approx(energy, rel=1e-9)
    assert rep.mean_contact_force == pytest.approx(fsum / count, rel=1e-9)
    # The net force is a cancellation of ~6 contact forces, each carrying ~ K_n eps L of round-off.
    fmax = float(np.max(np.hypot(force[:, 0], force[:, 1])))
    roundoff = 64 * EPS * u_scale * q.law.kn
    assert rep.max_force == pytest.approx(fmax, abs=roundoff)
    assert rep.residual == pytest.approx(fmax / (fsum / count), rel=roundoff / fmax + 1e-9)
    assert rep.residual <= tol and math.isfinite(rep.energy) and rep.converged
