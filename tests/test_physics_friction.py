"""Frictional contact mechanics against analytic expectations, for both kernels (issue 14, item 1).

Each test drives a kernel with prescribed increments (quasi-static kinematics) or runs the dynamics, and
compares with a number worked out by hand from the contact law of the paper (Eqs. 1-4):
- the torque tau = (r - u/2) f_t on both disks at a given overlap and spring (Eq. 2 lever arm), and on a
  disk touching the wall;
- a disk rolling without slipping along the inside of the wall loads no spring; the same path slid
  without spin loads the spring by the path length until the Coulomb cap, and then holds it there;
- the Coulomb cap |f_t| = mu K_n u in steady sliding, for a pair and for the wall, with a dashpot;
- energy bookkeeping: the work done by the driver equals the elastic energy stored plus the dashpot work
  plus the Coulomb slip work, each computed from the law's parameters and the prescribed motion;
- the moment of inertia I = m r^2 / 2 from the spin-up of a disk under a known torque.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import jamkit
from jamkit import scenarios
from jamkit.dynamics import integrate
from jamkit.kernels import KernelStats, get_kernel, kernel_params

KERNELS = ["numba", "numpy"]
EPS = np.finfo(float).eps
NO_PAIRS = np.zeros((0, 2), dtype=np.int64)


def _call(kernel, p, pos, dq, pairs, springs, wall, vel=None):
    k = get_kernel(kernel)
    vel = np.zeros((p.n, 3)) if vel is None else vel
    return k.frictional_forces(np.ascontiguousarray(pos, dtype=float), np.ascontiguousarray(vel, dtype=float),
                               np.ascontiguousarray(dq, dtype=float), p.radii, p.masses, pairs,
                               np.ascontiguousarray(springs, dtype=float), np.ascontiguousarray(wall, dtype=float),
                               kernel_params(p))


# --- torque and lever arm --------------------------------------------------------------------------

@pytest.mark.parametrize("kernel", KERNELS)
def test_torque_is_lever_arm_times_tangential_force(kernel):
    """Disks r = 0.5 (i) and 0.7 (j) along x at overlap u = 0.1, spring zeta = (0, 0.03), K_s = 0.5,
    mu large (sticking). The tangential force on i is K_s zeta = (0, 0.015) at the contact point
    x_i + a_i n; on j it is opposite, at x_j - a_j n. Both torques are (a n) x f = +0.015 a:
    tau_i = 0.45 * 0.015 and tau_j = 0.65 * 0.015 (a = r - u/2, not r)."""
    r = np.array([0.5, 0.7])
    u = 0.1
    p = jamkit.Packing([[0.0, 0.0], [r.sum() - u, 0.0]], r, boundary=jamkit.CircularWall(40.0),
                       law=jamkit.LinearContact(mu=5.0))
    f, _, _, _ = _call(kernel, p, p.positions, np.zeros((2, 3)), np.array([[0, 1]]), [[0.0, 0.03]], np.zeros((2, 2)))
    ft = 0.5 * 0.03
    expected_tau = np.array([(0.5 - u / 2) * ft, (0.7 - u / 2) * ft])
    assert f[:, 2] * r == pytest.approx(expected_tau, rel=1e-14)
    assert f[0, :2] == pytest.approx([-u, ft], rel=1e-14)  # normal K_n u pushes i away from j
    assert f[1, :2] == pytest.approx([u, -ft], rel=1e-14)


@pytest.mark.parametrize("kernel", KERNELS)
def test_torque_from_a_wall_spring(kernel):
    """A disk r = 0.7 at (R - r + u) x_hat touches the wall (outward normal x_hat) with u = 0.06 and wall
    spring (0, -0.02): force on the disk (-K_n u, -K_s 0.02), torque (a x_hat) x f = -0.01 a with
    a = 0.7 - 0.03."""
    R, r, u = 5.0, 0.7, 0.06
    p = jamkit.Packing([[R - r + u, 0.0]], [r], boundary=jamkit.CircularWall(R), law=jamkit.LinearContact(mu=5.0))
    f, _, w, _ = _call(kernel, p, p.positions, np.zeros((1, 3)), NO_PAIRS, np.zeros((0, 2)), [[0.0, -0.02]])
    assert f[0, :2] == pytest.approx([-u, -0.01], rel=1e-13)
    assert f[0, 2] * r == pytest.approx(-0.01 * (r - u / 2), rel=1e-13)
    assert w[0] == pytest.approx([0.0, -0.02], rel=1e-15)


# --- rolling and sliding along the wall --------------------------------------------------------------

def _wall_path(kernel, spin: bool, steps: int = 1000, arc: float = 0.8, mu: float = 0.3, xi_t: float = 0.0,
               dt: float = 1.0):
    """Move one disk (r = 0.5, overlap u = 0.05) counter-clockwise along the inside of a wall R = 4 through
    ``arc`` radians in ``steps`` increments, at constant overlap. With ``spin`` the disk turns so that its
    contact point (lever a = r - u/2) does not move: a dtheta = -(tangential chord). Returns per-step
    wall springs, forces and the chord length per step. ``dt`` sets the driving speed (dq / dt) that the
    dashpot sees."""
    R, r, u = 4.0, 0.5, 0.05
    rc = R - r + u
    law = jamkit.LinearContact(mu=mu, tangential_damping=xi_t)
    p = jamkit.Packing([[rc, 0.0]], [r], boundary=jamkit.CircularWall(R), law=law)
    dphi = arc / steps
    a = r - u / 2
    pos, wall = np.array([[rc, 0.0]]), np.zeros((1, 2))
    out = []
    for k in range(1, steps + 1):
        new = rc * np.array([[math.cos(k * dphi), math.sin(k * dphi)]])
        d = new[0] - pos[0]
        t_new = np.array([-new[0, 1], new[0, 0]]) / rc
        rot = -float(np.dot(d, t_new)) if spin else 0.0  # a dtheta, the contact point's turn
        dq = np.array([[d[0], d[1], rot / a * r]])
        vel = dq / dt  # the driving speed, for the dashpot
        f, _, wall, _ = _call(kernel, p, new, dq, NO_PAIRS, np.zeros((0, 2)), wall, vel=vel)
        out.append((new[0].copy(), wall[0].copy(), f[0].copy()))
        pos = new
    return p, out, rc * math.sin(dphi), u, a


@pytest.mark.parametrize("kernel", KERNELS)
def test_disk_rolling_without_slipping_along_the_wall_loads_no_spring(kernel):
    """Rolling: the contact point never moves relative to the wall, so the wall spring stays zero (to
    round-off: each step's chord and turn cancel to a few eps of the chord, 1000 steps) and the disk
    feels only the normal force."""
    p, out, chord, u, _ = _wall_path(kernel, spin=True)
    zmax = max(float(np.hypot(*w)) for _, w, _ in out)
    assert zmax <= 1000 * 8 * EPS * chord
    for x, _, f in out:
        assert np.hypot(*(f[:2] + u * x / np.hypot(*x))) <= 1e-12 and abs(f[2]) <= 1e-12


@pytest.mark.parametrize("kernel", KERNELS)
def test_disk_sliding_along_the_wall_reaches_and_holds_the_coulomb_cap(kernel):
    """Sliding (no spin): the spring grows by the tangential chord rc sin(dphi) each step, stays tangential
    and points backwards (force opposes the motion), until K_s |zeta| = mu K_n u; from then on
    |f_t| = mu K_n u exactly (steady sliding, Eq. 4). mu = 0.3, u = 0.05: cap 0.015, reached after
    zeta = 0.03 of path, i.e. ~41 % of the 0.8 rad (2.76 d_S) arc."""
    p, out, chord, u, _ = _wall_path(kernel, spin=False)
    cap = 0.3 * u
    reached = None
    for k, (x, w, f) in enumerate(out, start=1):
        n = x / np.hypot(*x)
        t = np.array([-n[1], n[0]])
        assert abs(np.dot(w, n)) <= 1e-12  # tangential
        expected = min(k * chord, cap / p.law.ks)
        assert -np.dot(w, t) == pytest.approx(expected, rel=1e-9, abs=1e-14)
        ft = f[:2] - np.dot(f[:2], n) * n
        assert np.dot(ft, t) < 0  # opposes the motion
        if k * chord > cap / p.law.ks * (1 + 1e-6):
            reached = k if reached is None else reached
            assert np.hypot(*ft) == pytest.approx(cap, rel=1e-12)
    assert reached is not None and reached < len(out) / 2


@pytest.mark.parametrize("kernel", KERNELS)
def test_coulomb_cap_in_steady_sliding_with_a_dashpot(kernel):
    """The cap bounds the whole tangential force, dashpot included: with a tangential dashpot the force
    in steady sliding is still |f_t| = mu K_n u, while K_s |zeta| = mu K_n u - gamma_t v_t (the spring
    gives way to the dashpot's share). gamma_t = 2 xi sqrt(m K_s) for a wall contact."""
    xi = 0.3
    p, out, chord, u, _ = _wall_path(kernel, spin=False, xi_t=xi)
    cap = 0.3 * u
    m = p.masses[0]
    v_t = chord / 1.0  # the driving speed's tangential part (chord / dt), slow: gamma v_t << cap
    gamma = 2 * xi * math.sqrt(m * p.law.ks)
    x, w, f = out[-1]
    n = x / np.hypot(*x)
    ft = f[:2] - np.dot(f[:2], n) * n
    assert np.hypot(*ft) == pytest.approx(cap, rel=1e-12)
    # The tangential velocity used by the kernel is the chord over dt projected on the tangent: equal to
    # v_t up to the chord's normal part (second order in dphi, ~1e-7 relative here).
    t = np.array([-n[1], n[0]])
    assert 0 < gamma * v_t < 0.2 * cap
    assert -p.law.ks * np.dot(w, t) == pytest.approx(cap - gamma * v_t, rel=1e-5)


# --- energy bookkeeping ------------------------------------------------------------------------------

@pytest.mark.parametrize("kernel", KERNELS)
@pytest.mark.parametrize("xi_t", [0.0, 0.2])
def test_driver_work_is_stored_energy_plus_dashpot_and_slip_work(kernel, xi_t):
    """Disk j orbits a fixed disk i at constant centre distance (constant overlap u) and angular speed
    Omega, without spin: the contact slides with tangential speed v = |x_ij| Omega. Before the cap the
    tangential force is K_s v t + gamma v; the contact slides once that reaches mu K_n u, at
    t_c = (mu K_n u - gamma v) / (K_s v). The work the driver does against the contact force is then
      W = K_s (v t_c)^2 / 2              (spring energy stored, constant once sliding)
        + gamma v^2 t_c                  (dashpot work while sticking)
        + mu K_n u v (T - t_c)           (Coulomb slip work while sliding).
    The normal force does no work on a circular orbit. The driver work is integrated with the trapezoid
    rule on the kernel's forces, exact for the linear spring and for the chord (symmetric about the mean
    normal); the step across t_c costs at most one step of power, mu K_n u v dt."""
    r = np.array([0.5, 0.7])
    u, mu, omega = 0.05, 0.4, 0.05
    law = jamkit.LinearContact(mu=mu, tangential_damping=xi_t)
    dist = r.sum() - u
    p = jamkit.Packing([[0.0, 0.0], [dist, 0.0]], r, boundary=jamkit.CircularWall(40.0), law=law)
    meff = p.masses[0] * p.masses[1] / p.masses.sum()
    gamma = 2 * xi_t * math.sqrt(meff * law.ks)
    v = dist * omega
    steps, T = 2000, 1.0
    dt = T / steps
    pairs = np.array([[0, 1]])
    pos = np.array(p.positions)
    springs, wall = np.zeros((1, 2)), np.zeros((2, 2))
    f_old = np.zeros(2)
    work = 0.0
    for k in range(1, steps + 1):
        phi = omega * k * dt
        new = np.array([[0.0, 0.0], [dist * math.cos(phi), dist * math.sin(phi)]])
        dq = np.zeros((2, 3))
        dq[1, :2] = new[1] - pos[1]
        vel = np.zeros((2, 3))
        vel[1, :2] = v * np.array([-math.sin(phi), math.cos(phi)])
        f, springs, wall, stats = _call(kernel, p, new, dq, pairs, springs, wall, vel=vel)
        work -= 0.5 * float(np.dot(f_old + f[1, :2], dq[1, :2]))  # driver force = -contact force on j
        f_old = f[1, :2]
        pos = new
    t_c = (mu * law.kn * u - gamma * v) / (law.ks * v)
    assert 0.1 * T < t_c < 0.9 * T  # both regimes are exercised
    expected = 0.5 * law.ks * (v * t_c) ** 2 + gamma * v**2 * t_c + mu * law.kn * u * v * (T - t_c)
    assert abs(work - expected) <= mu * law.kn * u * v * dt + 1e-9 * expected
    # The stored energy the kernel reports is the normal plus the spring energy at the cap.
    energy = KernelStats._make(stats).energy
    assert energy == pytest.approx(0.5 * law.kn * u**2 + 0.5 * law.ks * (v * t_c) ** 2, rel=1e-9)


@pytest.mark.parametrize("kernel", KERNELS)
def test_driver_work_on_a_normal_approach_is_spring_energy_plus_normal_dashpot_work(kernel):
    """Disk j approaches disk i head-on at constant speed v from touching to overlap u_T = v T: the
    driver's work is K_n u_T^2 / 2 (stored) + gamma_n v^2 T (normal dashpot, gamma_n = 2 xi sqrt(m* K_n)).
    The spring force is linear in time and the dashpot force constant once the contact is open, so the
    trapezoid rule on the kernel's forces is exact to round-off except across the onset (below)."""
    r = np.array([0.5, 0.7])
    xi, v, steps, T = 0.3, 0.02, 500, 1.0
    law = jamkit.LinearContact(mu=0.5, normal_damping=xi)
    p = jamkit.Packing([[0.0, 0.0], [r.sum(), 0.0]], r, boundary=jamkit.CircularWall(40.0), law=law)
    meff = p.masses[0] * p.masses[1] / p.masses.sum()
    gamma = 2 * xi * math.sqrt(meff * law.kn)
    dt = T / steps
    pos, springs, wall = np.array(p.positions), np.zeros((1, 2)), np.zeros((2, 2))
    vel = np.zeros((2, 3))
    vel[1, 0] = -v
    f_old, work = np.zeros(2), 0.0
    for k in range(1, steps + 1):
        new = pos.copy()
        new[1, 0] = r.sum() - v * k * dt
        dq = np.zeros((2, 3))
        dq[1, :2] = new[1] - pos[1]
        f, springs, wall, _ = _call(kernel, p, new, dq, np.array([[0, 1]]), springs, wall, vel=vel)
        # The first step starts at the touching state, where the contact force is 0 (the dashpot acts
        # only on overlapping pairs).
        work -= 0.5 * float(np.dot(f_old + f[1, :2], dq[1, :2]))
        f_old = f[1, :2]
        pos = new
    u_t = v * T
    expected = 0.5 * law.kn * u_t**2 + gamma * v**2 * T
    # The first interval: the dashpot force jumps from 0 to gamma v at onset, so the trapezoid misses
    # gamma v^2 dt / 2 there; that is the only discretisation error.
    assert work == pytest.approx(expected - 0.5 * gamma * v**2 * dt, rel=1e-10)


# --- moment of inertia -------------------------------------------------------------------------------

@pytest.mark.parametrize("kernel", KERNELS)
def test_spin_up_gives_the_moment_of_inertia_of_a_uniform_disk(kernel):
    """A disk (r = 0.7, m = pi r^2) touching the wall at overlap u with a loaded wall spring feels the
    torque tau = a K_s zeta (a = r - u/2). Released at rest, after a short time t its spin is
    omega = tau t / I with I = m r^2 / 2, and its tangential speed is K_s zeta t / m: the ratio
    (omega r) / v_t = a m r / I = 2 a / r. The forces change during t by O((omega_0 t)^2) relative
    (omega_0^2 ~ K / m); with t = 1e-3 t0 that is ~1e-6, so rel = 1e-4 is ample."""
    R, r, u = 5.0, 0.7, 0.04
    law = jamkit.LinearContact(mu=5.0)
    p = jamkit.Packing([[R - r + u, 0.0]], [r], boundary=jamkit.CircularWall(R), law=law,
                       wall_springs=[[0.0, 0.03]])
    t0 = p.time_unit
    steps, dt = 10, 1e-4 * t0
    q = integrate(p, dt, steps, kernel=kernel)
    t = steps * dt
    a = r - u / 2
    m = p.masses[0]
    inertia = m * r**2 / 2
    tau = a * law.ks * 0.03
    assert q.spins[0] == pytest.approx(tau * t / inertia, rel=1e-4)
    assert q.velocities[0, 1] == pytest.approx(law.ks * 0.03 * t / m, rel=1e-4)


def test_packing_inertia_is_the_second_moment_of_a_uniform_disk():
    """I = integral of |x|^2 dm over a disk of areal density 1, by the midpoint rule in the radius
    (2 pi int_0^r s^3 ds; the midpoint rule errs by r^4 pi / (4 n^2) relative ~ 1/(2 n^2)): the
    independent number that Packing.inertia, the pymunk backend's bodies and the integrators' rotational
    inverse mass 2/m (in translational units) must all agree with."""
    r = np.array([0.5, 0.7])
    p = jamkit.Packing([[0.0, 0.0], [2.0, 0.0]], r, boundary=jamkit.CircularWall(10.0),
                       law=jamkit.LinearContact(mu=0.5))
    n = 2000
    for k, rk in enumerate(r):
        s = (np.arange(n) + 0.5) * rk / n
        second_moment = float(np.sum(2 * np.pi * s**3) * rk / n)
        assert p.inertia[k] == pytest.approx(second_moment, rel=1e-6)
    from jamkit.system import System
    inv = System(p, "numpy").inv_mass  # rotational column: d(omega r)/dt = (tau / r) r^2 / I
    np.testing.assert_allclose(inv[:, 2], r**2 / p.inertia, rtol=1e-14)


# --- the stress tensor, tangential forces included ------------------------------------------------------

@pytest.mark.parametrize("mu", [0.5, 10.0])
def test_stress_tensor_equals_the_boundary_traction_tensor(mu):
    """Eq. 10 in full, not only its trace (the trace never sees tangential forces: they are
    perpendicular to the branch and to the wall normal). For any state,
    sum_alpha F_alpha (x) x_alpha = -sum_c f_i (x) x_ij + sum_w f_w (x) x_alpha (Newton's third law),
    so the exact form T A* = sum_c f_i (x) x_ij + sum_w f_w (x) (r - u_w/2) n_w is also
    T A* = sum_w f_w (x) x_C,w - sum_alpha F_alpha (x) x_alpha, with x_C,w = x_alpha + (r - u_w/2) n_w the
    wall contact points: the wall tractions alone, plus the residual forces. Here F_alpha is summed from
    the same contact forces, so the identity holds to round-off (a few eps of sum |f| |x|) in every
    component; a wrong sign or lever of the tangential part breaks the deviatoric components."""
    q = scenarios.dense(80, rho_v=0.9, seed=2, mu=mu)
    c = jamkit.contacts(q)
    assert np.hypot(*c.ft.T).max() > 1e-3 * c.fn.max()  # not vacuous: tangential forces are loaded
    f_i = -c.fn[:, None] * c.normal + c.ft
    f_w = -c.wall_fn[:, None] * c.wall_normal + c.wall_ft
    F = np.zeros((q.n, 2))
    np.add.at(F, c.pairs[:, 0], f_i)
    np.add.at(F, c.pairs[:, 1], -f_i)
    np.add.at(F, c.wall_index, f_w)
    x = q.positions
    x_c = x[c.wall_index] + (q.radii[c.wall_index] - 0.5 * c.wall_u)[:, None] * c.wall_normal
    expected = (np.einsum("ka,kb->ab", f_w, x_c) - np.einsum("ka,kb->ab", F, x)) / q.boundary.area
    T = jamkit.stress_tensor(q, c)
    scale = (np.abs(f_i).sum() * np.abs(c.branch).max() + np.abs(f_w).sum() * q.boundary.radius) / q.boundary.area
    n_terms = c.n_contacts + c.wall_index.size + q.n  # worst-case summation error: n_terms eps sum |terms|
    assert np.abs(T - expected).max() <= n_terms * EPS * scale
    deviatoric = T - 0.5 * np.trace(T) * np.eye(2)
    assert np.abs(deviatoric).max() > 1e6 * EPS * scale  # the check sees more than the trace
