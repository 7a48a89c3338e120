"""Conservation laws and invariances of the contact law and its integration.

Newton's third law (zero net internal force and torque), energy conservation of undamped velocity Verlet
(bounded, scaling as dt^2), the restitution of a head-on collision against the dashpot's analytic value,
the Coulomb cap at every step of frictional runs, and invariance of the results under translating (periodic
box) and rotating (circular wall) the scene.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import DETERMINISTIC, assert_same_static_state, call_kernel, hessian, near_static_start, random_scene
from hypothesis import given, settings
from hypothesis import strategies as st

import jamkit
from jamkit import scenarios
from jamkit.dynamics import integrate, verlet_step
from jamkit.kernels import numba_fast, numpy_ref
from jamkit.neighbors import contact_pairs, verlet_pairs
from jamkit.stability import omega_max
from jamkit.system import System

EPS = np.finfo(float).eps
KERNELS = {"numpy": numpy_ref, "numba": numba_fast}


# --- Newton's third law -------------------------------------------------------------------------

@settings(max_examples=30, **DETERMINISTIC)
@given(seed=st.integers(0, 2**31 - 1), n=st.integers(2, 40), periodic=st.booleans(),
       frictional=st.booleans(), damped=st.booleans(), kernel=st.sampled_from(sorted(KERNELS)))
def test_internal_forces_and_torques_sum_to_zero(seed, n, periodic, frictional, damped, kernel):
    """Sum over disks of the internal (disk-disk) forces is zero; with the wall, internal = total - wall,
    where the wall forces are the kernel's output on an empty pair list. In the wall the internal forces
    also carry no angular momentum: sum_alpha (x_alpha x F_alpha + tau_alpha) = 0, because both disks of a
    contact feel +-f at the same contact point x_C = x_i + a_i n = x_j - a_j n (a = r - u/2, Eq. 2).

    Round-off: each disk's force sums <= z + 2 terms, the total N more; every contact force f_c enters
    twice, so |sum| <= 2 (z_max + N + 2) eps S with S = sum_c |f_c|, obtained from one-pair kernel calls
    (which also checks superposition: the kernel's force is the sum of its pair terms plus the wall's).
    """
    s = random_scene(seed, n, periodic, frictional, damped)
    k = KERNELS[kernel]
    total = call_kernel(k, s)["force"]
    wall = call_kernel(k, s, idx=[])["force"]
    internal = total - wall
    m = s["pairs"].shape[0]
    per_pair = [call_kernel(k, s, idx=[c])["force"] - wall for c in range(m)]
    S = sum(float(np.abs(f).sum()) for f in per_pair) + 1e-300
    z = np.bincount(s["pairs"].ravel(), minlength=n).max(initial=0)
    bound = 2 * (z + n + 2) * EPS * S
    assert np.abs(internal[:, :2].sum(axis=0)).max() <= bound
    assert np.abs(internal - sum(per_pair, np.zeros_like(total))).max() <= bound
    if not periodic:
        x = s["pos"]
        ang = x[:, 0] * internal[:, 1] - x[:, 1] * internal[:, 0]
        if frictional:
            ang = ang + internal[:, 2] * s["radii"]  # column 2 is tau / r
        R = s["packing"].boundary.radius + s["radii"].max()
        assert abs(ang.sum()) <= bound * R


# --- energy conservation without damping --------------------------------------------------------

@pytest.mark.parametrize("boundary,mu,seed", [("periodic", 0.0, 5), ("circle", 0.0, 1), ("circle", 10.0, 1)])
def test_energy_fluctuation_is_bounded_and_scales_as_dt_squared(boundary, mu, seed):
    """A static jammed packing (N = 64) set vibrating with random velocities (and spins).

    No contact may open or close, so that every force is a smooth function of the coordinates. With g the
    smallest |overlap| or gap of any potential contact and lambda_min the smallest non-zero Hessian
    eigenvalue, a vibration of energy E_vib moves the coordinates by |dx| <= sqrt(2 E_vib / lambda_min)
    (harmonic; tangential springs only add stiffness); E_vib = lambda_min g^2 / 8 keeps |dx| <= g / 2.

    Velocity Verlet conserves a shadow energy exactly; per normal mode the true energy then deviates by at
    most x / (1 - x) of the mode's energy, x = (omega dt)^2 / 4, so the total deviation stays below that
    with omega_max times E_vib (the packing starts at its static state, so E_vib is the initial kinetic
    energy): bounded, no drift. Over dt, dt/2, dt/4 the fluctuation scales as dt^2; the next order,
    (omega dt)^4, shifts the fitted exponent by ~ (omega_max dt)^2 / 12 <~ 0.02 at omega_max dt <= 0.44,
    so 2 +- 0.1 is expected. With mu = 10 the tangential springs start at zero and stay far below the cap
    (no sliding, hence no dissipation)."""
    p = scenarios.dense(64, rho_v=0.9, seed=seed, boundary=boundary, tol=1e-8)
    pairs = verlet_pairs(p.positions, p.radii, p.boundary, 0.3)
    d = p.boundary.displacement(p.positions[pairs[:, 1]] - p.positions[pairs[:, 0]])
    gaps = np.abs(p.radii[pairs].sum(axis=1) - np.hypot(*d.T))
    if boundary == "circle":
        gaps = np.append(gaps, np.abs(np.hypot(*p.positions.T) + p.radii - p.boundary.radius))
    ev = np.linalg.eigvalsh(hessian(p))
    lam = ev[ev > 1e-8 * ev[-1]].min()
    e_vib = lam * gaps.min() ** 2 / 8
    p = p.replace(law=jamkit.LinearContact(mu=mu))  # fresh (zero) springs when mu > 0
    g = np.random.default_rng(1)
    v = g.normal(size=(p.n, 2))
    w_spin = g.normal(size=p.n) if mu > 0 else np.zeros(p.n)
    ke = 0.5 * np.sum(p.masses[:, None] * v**2) + 0.5 * np.sum(p.inertia * w_spin**2)
    scale = math.sqrt(e_vib / ke)
    p = p.replace(velocities=v * scale, spins=w_spin * scale if mu > 0 else None)
    w = omega_max(p)
    t0 = p.time_unit
    contacts0 = contact_pairs(p.positions, p.radii, p.boundary)
    dts = np.array([0.2, 0.1, 0.05]) * t0
    flucts = []
    for dt in dts:
        q, E = integrate(p, dt, int(round(20 * t0 / dt)), record_energy=True)
        assert np.array_equal(contact_pairs(q.positions, q.radii, q.boundary), contacts0)
        x = (w * dt) ** 2 / 4
        assert np.abs(E - E[0]).max() <= x / (1 - x) * e_vib
        flucts.append(np.abs(E - E[0]).max())
    slope = np.polyfit(np.log(dts), np.log(flucts), 1)[0]
    assert abs(slope - 2.0) <= 0.1, f"energy error scales as dt^{slope:.3f}"


# --- restitution of a head-on collision ---------------------------------------------------------

def _collide(xi, h, wall, kernel):
    """Head-on collision with approach speed v_in; returns (e_numerical, omega0). Pair: two equal disks
    in a periodic box (reduced mass m/2, omega0^2 = 2 K_n / m); wall: one disk (the wall is immovable,
    omega0^2 = K_n / m). Contact starts at a gap of 1e-9 d_S, so at t ~ 1e-8 t0; h = omega0 dt."""
    law = jamkit.LinearContact(normal_damping=xi)
    r, v0 = 0.5, 0.05
    m = math.pi * r * r
    if wall:
        p = jamkit.Packing([[2.5 - 1e-9, 0.0]], [r], boundary=jamkit.CircularWall(3.0), law=law,
                           velocities=[[v0, 0.0]])
        w0 = math.sqrt(law.kn / m)
    else:
        p = jamkit.Packing([[2.0, 2.5], [3.0 + 1e-9, 2.5]], [r, r], boundary=jamkit.PeriodicBox(6.0), law=law,
                           velocities=[[v0, 0.0], [-v0, 0.0]])
        w0 = math.sqrt(2 * law.kn / m)
    dt = h / w0
    contact_time = math.pi / (w0 * math.sqrt(1 - xi * xi))
    q = integrate(p, dt, int(1.5 * contact_time / dt) + 5, kernel=kernel)
    assert jamkit.contacts(q.at_rest()).n_contacts == 0 and not len(jamkit.contacts(q.at_rest()).wall_index)
    if wall:
        return -q.velocities[0, 0] / v0
    return (q.velocities[1, 0] - q.velocities[0, 0]) / (2 * v0)


@pytest.mark.parametrize("wall", [False, True])
@pytest.mark.parametrize("xi", [0.0, 0.1, 0.3, 0.6])
def test_restitution_matches_the_dashpot(xi, wall):
    """The law does not clip f_n = K_n u - gamma v_n at zero, so during contact (u > 0) the overlap obeys
    the damped oscillator exactly and the contact ends at u = 0 after pi / omega_d: e = exp(-pi xi /
    sqrt(1 - xi^2)) (``restitution_from_damping_ratio``).

    Discretisation error, derived: (1) the dashpot force jumps from 0 to gamma v_in when the contact opens
    and from -gamma e v_in to 0 when it closes, at instants that fall inside a step; velocity Verlet then
    misplaces up to half a step of that force at each end, i.e. an error in e of at most
    (gamma dt / 2 m_eff)(1 + e) = xi h (1 + e), with h = omega0 dt, gamma = 2 xi sqrt(m_eff K_n); (2) the
    spring force is continuous, so the rest of the scheme (and the dashpot seeing the half-step velocity)
    errs at O(h^2), bounded by h^2 (the undamped case shows 0.12 h^2). Tolerance: xi h (1 + e) + h^2."""
    e_exact = jamkit.law.restitution_from_damping_ratio(xi)
    for h in (0.05, 0.02, 0.005):
        e = {k: _collide(xi, h, wall, k) for k in ("numba", "numpy")}
        assert e["numba"] == pytest.approx(e["numpy"], rel=1e-10)
        assert abs(e["numba"] - e_exact) <= xi * h * (1 + e_exact) + h * h, f"h = {h}: e = {e['numba']}"
    # and the damping ratio <-> restitution maps are inverse to each other
    if xi > 0:
        assert jamkit.law.damping_ratio_from_restitution(e_exact) == pytest.approx(xi, rel=1e-12)


# --- the Coulomb cap at every step ---------------------------------------------------------------

def _cap_with_roundoff(cap, mu_kn_d):
    """The cap mu K_n u as the test can recompute it: u = D - |x_ij| is a difference, so its absolute
    round-off is a few eps D (relative eps D / u, ~30 eps here), i.e. a slack of 4 eps mu K_n D, plus a few
    eps of the cap itself for the products and the rescaling to the cap."""
    return cap * (1 + 8 * EPS) + 4 * EPS * mu_kn_d


@pytest.mark.parametrize("kernel", ["numba", "numpy"])
@pytest.mark.parametrize("xi_t", [0.0, 0.4])
def test_coulomb_cap_in_an_oblique_collision(kernel, xi_t):
    """Two disks collide with impact parameter 0.6 d_S (and spins). With one contact, the net force on
    disk 0 *is* the contact force: split it along n, check |f_t| <= mu K_n u (Eq. 4, elastic normal
    force, dashpots included in f_t) at every step, that the cap is reached (the contact slides), and that
    the torques are tau_i = a_i (n x f_t) with lever arms a = r - u/2 (Eq. 2) on both disks. Round-off:
    a few eps of |f|."""
    mu = 0.2
    law = jamkit.LinearContact(mu=mu, normal_damping=0.1, tangential_damping=xi_t)
    r = np.array([0.5, 0.7])
    p = jamkit.Packing([[3.0, 4.0], [4.1, 4.6]], r, boundary=jamkit.PeriodicBox(9.0), law=law,
                       velocities=[[0.1, 0.0], [-0.1, 0.0]], spins=[0.05, -0.1])
    s = System(p, kernel)
    force, _ = s.forces()
    dt = 0.02 * p.time_unit
    max_ratio, steps_in_contact = 0.0, 0
    for _ in range(3000):
        force, stats = verlet_step(s, force, dt)
        d = s.boundary.displacement(s.pos[1] - s.pos[0])
        dist = math.hypot(*d)
        u = r.sum() - dist
        if u <= 0:
            assert np.all(force == 0.0)
            if steps_in_contact:
                break
            continue
        steps_in_contact += 1
        n = d / dist
        f0 = force[0, :2]
        assert np.allclose(force[1, :2], -f0, rtol=0, atol=4 * EPS * np.abs(f0).max())
        ft = f0 - np.dot(f0, n) * n
        cap = mu * law.kn * u
        ratio = math.hypot(*ft) / cap
        assert math.hypot(*ft) <= _cap_with_roundoff(cap, mu * law.kn * r.sum())
        max_ratio = max(max_ratio, ratio)
        cross = n[0] * ft[1] - n[1] * ft[0]
        for k in (0, 1):
            tau = force[k, 2] * r[k]
            assert tau == pytest.approx((r[k] - u / 2) * cross, rel=1e-12, abs=1e-12 * math.hypot(*f0))
    assert steps_in_contact > 20
    assert max_ratio >= 1 - 1e-9, "the contact never slid: the cap was not tested"


@pytest.mark.parametrize("kernel", ["numba", "numpy"])
def test_coulomb_cap_in_a_sheared_pair(kernel):
    """Two disks squeezed along a diameter of the wall (the exact two-disk case) are sheared by opposite
    tangential velocities and spun: every spring, disk-disk and disk-wall, must satisfy
    K_s |zeta| <= mu K_n u (no tangential dashpot, so f_t = K_s zeta) at every step, open contacts carry
    no spring, and sliding must happen on both kinds of contact."""
    r, R, mu = 0.5, 0.95, 0.3
    a = (r + R) / 3
    law = jamkit.LinearContact(mu=mu, normal_damping=0.05)
    p = jamkit.Packing([[-a, 0.0], [a, 0.0]], [r, r], boundary=jamkit.CircularWall(R), law=law,
                       velocities=[[0.0, 0.05], [0.0, -0.05]], spins=[0.2, 0.1])
    s = System(p, kernel)
    force, _ = s.forces()
    dt = 0.05 * p.time_unit
    slid = {"pair": False, "wall": False}
    for _ in range(1500):
        force, _ = verlet_step(s, force, dt)
        i, j = s.pairs[:, 0], s.pairs[:, 1]
        u = s.radii[i] + s.radii[j] - np.hypot(*(s.pos[j] - s.pos[i]).T)
        ft = law.ks * np.hypot(*s.springs.T)
        cap = mu * law.kn * np.maximum(u, 0.0)
        assert np.all(ft <= _cap_with_roundoff(cap, mu * law.kn * 2 * r))
        slid["pair"] |= bool(np.any((u > 0) & (ft >= cap * (1 - 1e-9))))
        uw = np.hypot(*s.pos.T) + s.radii - R
        ftw = law.ks * np.hypot(*s.wall_springs.T)
        capw = mu * law.kn * np.maximum(uw, 0.0)
        assert np.all(ftw <= _cap_with_roundoff(capw, mu * law.kn * 2 * r))
        slid["wall"] |= bool(np.any((uw > 0) & (ftw >= capw * (1 - 1e-9))))
    assert slid["pair"] and slid["wall"]


def test_coulomb_cap_in_a_relaxed_frictional_packing():
    """Every contact of a FIRE-relaxed frictional packing (disk-disk and disk-wall) is inside the cone."""
    q = scenarios.dense(150, rho_v=0.86, seed=4, mu=0.3)
    c = jamkit.contacts(q)
    assert np.all(np.hypot(*c.ft.T) <= _cap_with_roundoff(0.3 * c.fn, 0.3 * c.D))
    assert np.all(np.hypot(*c.wall_ft.T) <= _cap_with_roundoff(0.3 * c.wall_fn, 0.3 * 2 * q.radii[c.wall_index]))
    assert np.any(np.hypot(*c.ft.T) > 0)  # not vacuous: springs are loaded


# --- invariance under translation (periodic) and rotation (wall) ---------------------------------

def _rot(theta):
    c, s = math.cos(theta), math.sin(theta)
    return np.array([[c, -s], [s, c]])


@settings(max_examples=25, **DETERMINISTIC)
@given(seed=st.integers(0, 2**31 - 1), n=st.integers(2, 40), frictional=st.booleans(), damped=st.booleans(),
       shift=st.tuples(st.floats(-20, 20), st.floats(-20, 20)), theta=st.floats(-math.pi, math.pi),
       kernel=st.sampled_from(sorted(KERNELS)))
def test_kernel_forces_are_invariant(seed, n, frictional, damped, shift, theta, kernel):
    """Translating a periodic scene leaves every force, torque and spring unchanged; rotating a wall scene
    about the centre rotates forces and springs and leaves torques unchanged. Both to 1e-12 of the largest
    force (round-off of re-wrapped or rotated coordinates, amplified by 1/|x_ij| in the normals: the same
    margin as the kernel comparison)."""
    k = KERNELS[kernel]
    for periodic in (True, False):
        s = random_scene(seed, n, periodic, frictional, damped)
        a = call_kernel(k, s)
        t = dict(s)
        if periodic:
            L = s["packing"].boundary.side
            t["pos"] = np.mod(s["pos"] + np.array(shift), L)
            t["pos"][t["pos"] >= L] -= L
        else:
            Q = _rot(theta)
            t["pos"] = s["pos"] @ Q.T
            for key in ("vel", "dq"):
                t[key] = s[key].copy()
                t[key][:, :2] = s[key][:, :2] @ Q.T
            t["springs"] = s["springs"] @ Q.T
            t["wall_springs"] = s["wall_springs"] @ Q.T
        b = call_kernel(k, t)
        scale = np.abs(a["force"]).max()
        fa = a["force"].copy()
        if not periodic:
            fa[:, :2] = fa[:, :2] @ Q.T
        assert np.abs(fa - b["force"]).max() <= 1e-12 * scale
        if frictional:
            sa, wa = a["springs"], a["wall_springs"]
            if not periodic:
                sa, wa = sa @ Q.T, wa @ Q.T
            zs = max(np.abs(sa).max(initial=0), np.abs(wa).max(initial=0))
            assert np.abs(sa - b["springs"]).max(initial=0) <= 1e-12 * zs
            assert np.abs(wa - b["wall_springs"]).max(initial=0) <= 1e-12 * zs
        assert a["stats"][2] == b["stats"][2]
        assert b["stats"][0] == pytest.approx(a["stats"][0], rel=1e-12)


@pytest.mark.parametrize("boundary", ["periodic", "circle"])
def test_relaxed_packing_is_invariant(boundary):
    """Relax a near-static start and its translated (periodic) or rotated (wall) copy. In exact arithmetic
    the second result is the first transformed; in floating point both lie within delta_k =
    |F_k| / lambda_min of the same (transformed) minimum, so overlaps agree to 2 (delta_a + delta_b), P* to
    |grad P*| (delta_a + delta_b), Z and the contact network exactly."""
    p = near_static_start(100, 5, boundary)
    if boundary == "periodic":
        moved = p.replace(positions=p.positions + [1.2345, -3.21])  # Packing wraps into the box
    else:
        moved = p.replace(positions=p.positions @ _rot(0.7).T)
    qa, qb = jamkit.relax(p, tol=1e-9)[0], jamkit.relax(moved, tol=1e-9)[0]
    delta = assert_same_static_state(qa, qb)
    if boundary == "periodic":
        # Positions: the translation maps one onto the other up to delta (no free rotation here; the free
        # translation is removed by comparing against the mean shift).
        d = qa.boundary.displacement(qb.positions - qa.positions)
        assert np.abs(d - d.mean(axis=0)).max() <= delta
