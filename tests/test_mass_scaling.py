"""FIRE's per-disk mass scaling (issue 27, item 2): ``Fire(mass_scaling=True)``.

What can go wrong and is held here: the stable step computed for the disks' own masses while the integrator
uses the scaled ones (a step above the true bound); masses not refreshed when the pair list is rebuilt;
a scaled relaxation that stops by a looser rule or reaches another static state; the compiled segment
parting from the Python one.
"""

from __future__ import annotations

import importlib
import math

import numpy as np
import pytest
import scipy.linalg

import jamkit
from jamkit import constants as C
from jamkit import scenarios
from jamkit.errors import InputError
from jamkit.newton import elastic_hessian
from jamkit.protocols import scale_container
from jamkit.relax import Fire
from jamkit.relax.steplimit import StepLimit
from jamkit.stability import stable_bound
from jamkit.system import System

fire_module = importlib.import_module("jamkit.relax.fire")


def _dense_omega2(s: System) -> float:
    """Largest eigenvalue of M^-1 K (1/time^2), M the System's inertia (dof columns m, m, m/2) and K the
    springs of every listed pair and every wall within the skin (normal K_n, tangential K_s on the contact
    point's relative motion, the rotational column r dtheta with lever arm r), assembled here contact by
    contact with plain loops and solved densely by scipy's eigh on M^-1/2 K M^-1/2."""
    p, dof, n = s.packing, s.dof, s.pos.shape[0]
    law = p.law
    K = np.zeros((n * dof, n * dof))

    def spring(entries, k):  # entries: [(dof index, coefficient)] of the relative displacement's row b
        for a, ca in entries:
            for b, cb in entries:
                K[a, b] += k * ca * cb

    for i, j in s.pairs:
        d = p.boundary.displacement(s.pos[j] - s.pos[i])
        nx, ny = d / np.hypot(*d)
        spring([(dof * i, -nx), (dof * i + 1, -ny), (dof * j, nx), (dof * j + 1, ny)], law.kn)
        if dof == 3:
            tx, ty = -ny, nx
            spring([(dof * i, -tx), (dof * i + 1, -ty), (dof * j, tx), (dof * j + 1, ty), (dof * i + 2, -1.0),
                    (dof * j + 2, -1.0)], law.ks)
    wall = p.boundary.wall_contacts(s.pos, p.radii, s.skin)
    knw = p.boundary.wall_law(law).kn
    for k, (wx, wy) in zip(wall.index, wall.normal):
        spring([(dof * k, wx), (dof * k + 1, wy)], knw)
        if dof == 3:
            spring([(dof * k, -wy), (dof * k + 1, wx), (dof * k + 2, 1.0)], law.ks_ratio * knw)
    m = np.repeat(s.inertia, dof)
    if dof == 3:
        m[2::3] = s.inertia / 2.0  # I / r^2 = m / 2 for a uniform disk
    w = 1.0 / np.sqrt(m)
    return float(scipy.linalg.eigh(K * w[:, None] * w[None, :], eigvals_only=True).max())


@pytest.mark.parametrize("mu", [0.0, 0.5])
def test_stable_step_is_the_scaled_networks(mu):
    """2 / omega_max of the scaled masses from jamkit.stability and from the step limit a scaled FIRE run
    uses equal the dense eigenvalue solve of M'^-1 K; the scaled masses are not the true ones up to a
    factor (else the test could not tell them apart). Small enough (<= 64 dof) for the exact
    eigenvalue path: equal to 1e-9. Planted: StepLimit without ``s.inertia`` fails the second assert."""
    p = scenarios.dense(20 if mu else 30, 0.86, seed=1, mu=mu)
    s = System(p, "numba", scaled_step=0.7 * p.time_unit)
    bound = 2.0 / math.sqrt(_dense_omega2(s))
    assert stable_bound(s.packing, s.pos, s.pairs, math.inf, s.skin, s.inertia) == pytest.approx(bound, rel=1e-9)
    limit = StepLimit(s, None, 100.0, True)  # a cap far above the bound: the bound binds
    assert limit.resolve() == pytest.approx(C.STABILITY_SAFETY * bound, rel=1e-9)
    ratio = s.inertia / s.masses  # not the true masses up to a factor (else the test could not tell them apart)
    assert ratio.max() > 1.5 * ratio.min()


def test_every_disk_gets_the_same_own_frequency_and_the_cap_is_stable(monkeypatch):
    """Per disk, k_i / m'_i (its own frequency squared: the trace of its (x, y) block of K over its mass,
    from the test's own count of listed springs) is the same for every disk; the scaled network's exact
    bound (dense eigh) clears the cap the masses were made for, 0.7 t0, by the safety factor; and a scaled
    run's step limit reaches that cap without the eigenvalue solve (the O(M) block bound certifies it).
    Planted: the normalisation without its margin fails the last assert (the eigenvalue solve is asked)."""
    p = scenarios.dense(40, 0.86, seed=2)
    cap = 0.7 * p.time_unit
    s = System(p, "numba", scaled_step=cap)
    own = _own_omega2(s)
    assert np.allclose(own, own.max(), rtol=1e-12)
    assert C.STABILITY_SAFETY * 2.0 / math.sqrt(_dense_omega2(s)) >= cap
    stability = importlib.import_module("jamkit.stability")

    def no_solve(*args, **kwargs):
        raise AssertionError("the eigenvalue solve was asked for")

    monkeypatch.setattr(stability, "_omega", no_solve)
    limit = StepLimit(s, None, 0.7, True)
    assert limit.resolve() == cap


def _own_omega2(s: System) -> np.ndarray:
    """Trace of each disk's (x, y) block of K over its mass: sum over its listed springs of k |b_i|^2 / m."""
    p = s.packing
    k = np.zeros(s.pos.shape[0])
    for i, j in s.pairs:
        k[i] += p.law.kn
        k[j] += p.law.kn
    wall = p.boundary.wall_contacts(s.pos, p.radii, s.skin)
    np.add.at(k, wall.index, p.boundary.wall_law(p.law).kn)
    k = np.maximum(k, p.law.kn)  # the floor of a disk with no listed contact
    return k / s.inertia


def test_masses_follow_the_pair_list_at_rebuilds():
    """After the disks move and the list is rebuilt, the inertia is the one a System built there has."""
    p = scenarios.dense(200, 0.86, seed=3)
    s = System(p, "numba", scaled_step=0.7 * p.time_unit)
    before = s.inv_mass.copy()
    rng = np.random.default_rng(0)
    s.pos[:] += 0.2 * rng.standard_normal(s.pos.shape)
    s.rebuild()
    fresh = System(p.replace(positions=s.pos.copy()), "numba", scaled_step=0.7 * p.time_unit)
    assert np.array_equal(fresh.pairs, s.pairs)
    assert np.array_equal(s.inv_mass, fresh.inv_mass)
    assert not np.array_equal(before, s.inv_mass)


def _rattler_free_overlaps(q, mask):
    s = System(q, "numpy")
    i, j = s.pairs[:, 0], s.pairs[:, 1]
    keep = ~mask[i] & ~mask[j]
    d = s.boundary.displacement(s.pos[j[keep]] - s.pos[i[keep]])
    return s.radii[i[keep]] + s.radii[j[keep]] - np.hypot(d[:, 0], d[:, 1])


def test_scaled_relaxation_reaches_the_same_minimum():
    """A compressed, well-jammed frictionless packing (rho_V = 0.92, far above jamming: the minimum is
    unique up to the circle's rigid rotation) shrunk by 0.1 %: relaxed with and without scaling, both
    meet the stopping rule (residual <= tol), and every non-rattler contact's overlap agrees within what
    the rule allows: |dx| <= |f| / lambda_2 per state (f the residual force vector, lambda_2 the Hessian's
    smallest eigenvalue above the rotation mode), so |du| <= 2 (|f_a| + |f_b|) / lambda_2.
    Planted: the scaled run stopping at 1000 tol fails both asserts."""
    tol = 1e-8
    start = scale_container(scenarios.dense(120, 0.92, seed=5), 0.999)
    runs = [jamkit.relax(start, kernel="numba", tol=tol, method=Fire(mass_scaling=ms)) for ms in (False, True)]
    for _, rep in runs:
        assert rep.converged and rep.residual <= tol
    (qa, _), (qb, _) = runs
    sa = System(qa, "numpy")
    H, rattlers = elastic_hessian(sa)
    live = np.repeat(~rattlers, 2)
    lam = np.sort(np.linalg.eigvalsh(H.toarray()[np.ix_(live, live)]))
    lam2 = lam[1]  # lam[0]: the rigid rotation in the circle, a zero mode of frictionless disks
    fnorm = [float(np.linalg.norm(System(q, "numpy").forces()[0][~rattlers])) for q in (qa, qb)]
    du = np.abs(_rattler_free_overlaps(qa, rattlers) - _rattler_free_overlaps(qb, rattlers))
    assert du.max() <= 2.0 * sum(fnorm) / lam2


@pytest.mark.parametrize("mu,shrink", [(0.0, 0.99), (0.5, 0.995)])
def test_compiled_and_python_segments_agree_with_scaling(monkeypatch, mu, shrink):
    """The Python and the compiled segment, bit for bit, with scaled masses and rebuilds (which refresh
    them): steps, positions, springs (tests/test_fire_loop.py's comparison)."""
    p = scale_container(scenarios.dense(300, 0.86, seed=4, mu=mu), shrink)
    out = []
    for compiled in (False, True):
        monkeypatch.setattr(fire_module, "COMPILED_LOOP", compiled)
        out.append(jamkit.relax(p, kernel="numba", method=Fire(mass_scaling=True)))
    (qa, ra), (qb, rb) = out
    assert ra.steps == rb.steps and ra.residual == rb.residual and ra.n_rebuilds == rb.n_rebuilds
    assert ra.converged and (mu > 0 or ra.n_rebuilds > 0)
    assert np.array_equal(qa.positions, qb.positions)
    if mu:
        assert np.array_equal(qa.spring_vectors, qb.spring_vectors)


def test_options_are_checked():
    with pytest.raises(InputError, match="mass_scaling must be true or false"):
        Fire(mass_scaling="yes")
    assert Fire().mass_scaling is False
