"""The teaching Space's soft contacts: the restitution of the never-pulling dashpot against an
independent ODE solution, the compiled kernel against the NumPy reference (forces, and trajectories
through candidate-list rebuilds and moving kinematic shapes), and the rule's refusals."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from jamkit.errors import InputError
from jamkit.soft import engine
from jamkit.soft.kernel import forces
from jamkit.soft.reference import reference_forces
from jamkit.soft.rule import SoftContact, damping_ratio_for_elasticity, elasticity_of_damping_ratio


@pytest.mark.parametrize("zeta", [0.05, 0.3, 0.7, 1.0, 1.7, 3.5])
def test_restitution_closed_forms_equal_the_integrated_collision(zeta):
    """u'' + 2 zeta u' + u = 0 from u = 0, u' = 1 until the force u + 2 zeta u' first vanishes: e = -u'."""
    def rhs(t, y):
        return [y[1], -2 * zeta * y[1] - y[0]]

    def force_zero(t, y):
        return y[0] + 2 * zeta * y[1]
    force_zero.terminal, force_zero.direction = True, -1
    sol = solve_ivp(rhs, [1e-12, 100], [1e-12, 1.0], events=force_zero, rtol=1e-12, atol=1e-14)
    assert elasticity_of_damping_ratio(zeta) == pytest.approx(-sol.y_events[0][0][1], rel=1e-8)


def test_damping_ratio_for_elasticity_inverts_and_refuses():
    for e in (0.05, 0.3, 0.9, 0.999):
        assert elasticity_of_damping_ratio(damping_ratio_for_elasticity(e)) == pytest.approx(e, rel=1e-9)
    assert damping_ratio_for_elasticity(1.0) == 0.0
    with pytest.raises(InputError, match="elasticity"):
        damping_ratio_for_elasticity(1.2)
    with pytest.raises(InputError, match="max_overlap"):
        SoftContact(max_overlap=0.0)
    with pytest.raises(InputError, match="steps_per_contact"):
        SoftContact(steps_per_contact=4)


def _scene(seed=0, n=12, period=0.0, wall=np.inf):
    rng = np.random.default_rng(seed)
    r = rng.uniform(0.4, 0.7, n)
    x = rng.uniform(-2.5, 2.5, (n, 2)) if period == 0 else rng.uniform(0, period, (n, 2))
    m = np.pi * r**2 * rng.uniform(0.5, 2.0, n)
    return engine.Scene(
        x=x, v=rng.normal(0, 1.0, (n, 2)), w=rng.normal(0, 1.0, n), th=np.zeros(n), r=r, inv_m=1 / m,
        inv_i=2 / (m * r**2), e=rng.uniform(0.2, 1.0, n), mu=rng.uniform(0.0, 0.8, n), sensor=np.zeros(n, bool),
        la=np.array([[-3.0, 0.0], [0.0, 0.0]]), lb=np.array([[3.0, 0.0], [0.0, 0.0]]), rad=np.array([0.3, 0.6]),
        se=np.array([0.9, 0.5]), smu=np.array([0.5, 1.0]), ssensor=np.zeros(2, bool),
        sc=np.array([[0.0, -2.0], [1.0, 1.0]]), sphi=np.array([0.2, 0.0]), sv=np.array([[0.0, 0.5], [0.3, 0.0]]),
        sw=np.array([0.4, 0.0]), wall=(wall, 0.7, 0.3), period=period)


@pytest.mark.parametrize("period, wall", [(0.0, np.inf), (0.0, 3.2), (6.0, np.inf)])
def test_kernel_forces_equal_the_reference(period, wall):
    """Every candidate pair in the kernel's lists (all pairs here) against the reference over all pairs,
    at a time t > 0 of the segment (the kinematic shapes moved and turned)."""
    sc = _scene(1, period=period, wall=wall)
    n = sc.x.shape[0]
    pairs, pz, pmu, pon, spairs, sz, smu, son = engine._candidates(sc, 100.0, frozenset())
    assert pairs.shape[0] == n * (n - 1) // 2
    wall_args, won = engine._wall_args(sc, frozenset())
    F, T = np.zeros((n, 2)), np.zeros(n)
    bufs = [np.zeros(pairs.shape[0]), np.zeros((pairs.shape[0], 2)), np.zeros((pairs.shape[0], 2)),
            np.zeros(spairs.shape[0]), np.zeros((spairs.shape[0], 2)), np.zeros((spairs.shape[0], 2)),
            np.zeros(n), np.zeros((n, 2)), np.zeros((n, 2))]
    omega, t = 7.0, 0.3
    forces(t, sc.x, sc.v, sc.w, sc.r, sc.inv_m, pairs, pz, pmu, pon, sc.la, sc.lb, sc.rad, sc.sc, sc.sphi, sc.sv,
           sc.sw, spairs, sz, smu, son, wall_args, won, period, omega, np.zeros(pairs.shape[0]),
           np.zeros(spairs.shape[0]), np.zeros(n), np.array([2.0, 0.01]), F, T, *bufs)
    mats = engine._materials(sc, frozenset())
    Fr, Tr, pt, st, wt = reference_forces(t, sc.x, sc.v, sc.w, sc.r, sc.inv_m, *mats[:3], sc.la, sc.lb, sc.rad, sc.sc,
                                          sc.sphi, sc.sv, sc.sw, *mats[3:6], mats[6], period, omega)
    assert pt.index.shape[0] + st.index.shape[0] + wt.index.shape[0] > 5  # the scene has contacts of each kind
    assert st.index.shape[0] > 0 and (wt.index.shape[0] > 0 or not np.isfinite(wall))
    scale = np.abs(Fr).max()
    np.testing.assert_allclose(F, Fr, rtol=0, atol=1e-12 * scale)
    np.testing.assert_allclose(T, Tr, rtol=0, atol=1e-12 * scale * sc.r.max())


def test_kernel_trajectory_equals_the_reference_through_rebuilds():
    """300 substeps with gravity and damping, fast disks (the candidate lists are rebuilt several times)
    and moving kinematic shapes: the compiled path ends where the reference does, and records the same
    contacts."""
    a, b = _scene(2), _scene(2)
    a.v *= 6.0
    b.v *= 6.0
    a.v_push = b.v_push = 3.0  # the random start's overlaps were placed: they separate at 3 at most
    ra = engine.advance(a, 300, 2e-3, 9.0, (0.0, -3.0), 0.999, kernel="numba", skin=0.05)
    rb = engine.advance(b, 300, 2e-3, 9.0, (0.0, -3.0), 0.999, kernel="numpy")
    for name in ("x", "v", "w", "th", "sc", "sphi"):
        np.testing.assert_allclose(getattr(a, name), getattr(b, name), rtol=1e-9, atol=1e-9)
    assert set(ra.touched) == set(rb.touched) and ra.touching == rb.touching
    for key in ra.touched:
        np.testing.assert_allclose(ra.touched[key][0], rb.touched[key][0], rtol=1e-7, atol=1e-9)
