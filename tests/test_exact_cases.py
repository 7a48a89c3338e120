"""Exact analytic cases: small symmetric scenes whose equilibrium is solved by hand.

Tolerances. FIRE stops when max_alpha |F_alpha| <= max(tol * f_bar, FORCE_FLOOR * K_n). With tol = 1e-10
and f_bar ~ 0.03 K_n in these scenes, tol * f_bar ~ 3e-12 K_n d_S lies below the floor 1e-11 K_n d_S, so
the floor decides: the residual is |F| <~ 1e-11 K_n d_S per disk. A stable minimum with smallest
non-zero stiffness eigenvalue lambda_min (>= 0.1 K_n here) is then within
delta = |F|_2 / lambda_min <~ 1e-10 d_S (``conftest.distance_to_minimum`` computes it for the actual
relaxed state). Every comparison below uses the bound that delta implies for that quantity, and also
checks that this bound is below the 1e-8 relative accuracy the issue demands (i.e. the test would catch
an error of 1e-8 relative).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import distance_to_minimum, net_force

import jamkit
from jamkit.stability import check_time_step, omega_max

TOL = 1e-10  # FIRE tolerance of these tests (see the module docstring)
REQUIRED = 1e-8  # relative accuracy the analytic cases must reach
# Round-off of a measured sum of M <= 500 terms: M * eps ~ 1e-13 relative; added to every first-order bound
# (needed where symmetry makes the gradient vanish, e.g. the lattice pressure).
ROUND = 500 * np.finfo(float).eps


def _check(value, exact, bound, what):
    """|value - exact| <= bound, and bound itself at most REQUIRED relative (so the test is sharp)."""
    assert bound <= REQUIRED * abs(exact), f"{what}: derived bound {bound:.3g} too loose for 1e-8 relative"
    bound += ROUND * abs(exact)
    assert abs(value - exact) <= bound, f"{what}: {value!r} vs exact {exact!r} (bound {bound:.3g})"


def _bound(c, p, delta, pair_coef, wall_coef=None):
    """First-order bound |dQ| <= |grad Q|_2 delta for Q = sum_c pair_coef_c u_c + sum_w wall_coef_w u_w.

    ``delta`` bounds |dx|_2 (conftest.distance_to_minimum); du_c/dx_i = +n_c, du_c/dx_j = -n_c for a
    pair (u = D - |x_j - x_i|, Eq. 1) and du_w/dx_k = x_k / |x_k| for a wall contact."""
    g = np.zeros((p.n, 2))
    np.add.at(g, c.pairs[:, 0], pair_coef[:, None] * c.normal)
    np.add.at(g, c.pairs[:, 1], -pair_coef[:, None] * c.normal)
    if wall_coef is not None and c.wall_index.size:
        np.add.at(g, c.wall_index, wall_coef[:, None] * c.wall_normal)
    return float(np.linalg.norm(g)) * delta


def _fd_bound(func, p, delta, h=1e-7):
    """|d func| <= |grad func|_2 delta, the gradient over all 2N coordinates by central differences
    (for quantities whose gradient has no short closed form, e.g. stress-tensor components)."""
    x0 = np.array(p.positions).ravel()
    g = np.empty(x0.size)
    for k in range(x0.size):
        x = x0.copy()
        x[k] += h
        fp = func(p.replace(positions=x.reshape(-1, 2)))
        x[k] -= 2 * h
        g[k] = (fp - func(p.replace(positions=x.reshape(-1, 2)))) / (2 * h)
    return float(np.linalg.norm(g)) * delta


def _wall_kn(p):
    if isinstance(p.boundary, jamkit.CircularWall) and p.boundary.kn is not None:
        return p.boundary.kn
    return p.law.kn


def _p_stress_bound(c, p, delta):
    """p_stress = [sum_pairs K u (D - u) + sum_wall K_w u_w (r - u_w / 2)] / (2 A*) (Eqs. 10-11):
    dp/du = K (D - 2u) / (2 A*) per pair and K_w (r - u_w) / (2 A*) per wall contact."""
    a2 = 2 * p.boundary.area
    wall = _wall_kn(p) * (p.radii[c.wall_index] - c.wall_u) / a2
    return _bound(c, p, delta, p.law.kn * (c.D - 2 * c.u) / a2, wall)


def _p_wall_bound(c, p, delta):
    """p_wall = sum_w K_w u_w / (2 pi R) (Eq. 9)."""
    return _bound(c, p, delta, np.zeros(c.n_contacts),
                  np.full(c.wall_index.size, _wall_kn(p) / p.boundary.perimeter))


def _u_mean_bound(c, p, delta):
    """<U> = (1/N_c) sum_c u_c / D_c."""
    return _bound(c, p, delta, 1.0 / (c.D * c.n_contacts))


# --- two disks squeezed along a diameter of the circular wall --------------------------------------

@pytest.mark.parametrize("kernel", ["numba", "numpy"])
@pytest.mark.parametrize("kappa", [1.0, 2.5])
def test_two_disks_along_a_diameter(kernel, kappa):
    """Disks of radius r at (+-a, 0) in a wall of radius R < 2r, wall stiffness K_w = kappa K_n.

    Force balance on the right disk: K_n u_p = K_w u_w with u_p = 2r - 2a (Eq. 1) and u_w = a + r - R,
    so a = (2r + kappa (R - r)) / (2 + kappa). Then P_a = 2 K_w u_w / (2 pi R) (Eq. 9); the exact stress
    (Eq. 10 with wall terms, contact point at r - u_w/2 from the centre, Eq. 2) gives
    P_stress = [K_n u_p 2a + 2 K_w u_w (r - u_w/2)] / (2 pi R^2); the branch form keeps the pair term only.
    """
    r, R = 0.5, 0.95
    a = (2 * r + kappa * (R - r)) / (2 + kappa)
    up, uw = 2 * r - 2 * a, a + r - R
    assert up > 0 and uw > 0
    wall = jamkit.CircularWall(radius=R, kn=kappa if kappa != 1.0 else None)
    exact = jamkit.Packing([[-a, 0.0], [a, 0.0]], [r, r], boundary=wall)
    # The analytic state is an equilibrium: forces vanish to round-off (|f| ~ 0.03, eps ~ 1e-16).
    assert np.abs(net_force(exact, kernel)).max() < 1e-15
    # Relax from an asymmetric start on the x axis (y = 0 exactly, so no motion along the rotation mode).
    start = exact.replace(positions=[[-0.47, 0.0], [0.46, 0.0]])
    q, rep = jamkit.relax(start, tol=TOL, kernel=kernel)
    delta = distance_to_minimum(q)
    assert np.all(q.positions[:, 1] == 0.0)
    _check(q.positions[1, 0], a, delta, "x of right disk")
    _check(-q.positions[0, 0], a, delta, "x of left disk")
    m = jamkit.measure(q)
    c = jamkit.contacts(q)
    assert m["n_contacts"] == 1 and m["n_wall_contacts"] == 2 and m["z"] == 1.0
    _check(float(c.u[0]), up, 2 * delta, "pair overlap")
    for k in range(2):
        _check(float(c.wall_u[k]), uw, delta, "wall overlap")
    p_wall = 2 * kappa * uw / (2 * math.pi * R)
    p_stress = (up * 2 * a + 2 * kappa * uw * (r - uw / 2)) / (2 * math.pi * R**2)
    p_branch = up * 2 * a / (2 * math.pi * R**2)
    _check(m["p_wall"], p_wall, _p_wall_bound(c, q, delta), "P_a")
    _check(m["p_star"], p_wall, _p_wall_bound(c, q, delta), "P*")
    _check(m["p_stress"], p_stress, _p_stress_bound(c, q, delta), "P_stress")
    _check(m["p_stress_branch"], p_branch, _bound(c, q, delta, (c.D - 2 * c.u) / (2 * q.boundary.area)), "P_b")
    _check(m["u_mean"], up / (2 * r), _u_mean_bound(c, q, delta), "<U>")
    # Stress tensor of this collinear scene: only T_xx is non-zero.
    T = jamkit.stress_tensor(q)
    assert abs(T[0, 1]) < 1e-15 and abs(T[1, 1]) < 1e-15
    # With kappa = 1 the derived identity P_stress = P_a (1 + u_w / (2R)) holds exactly here.
    if kappa == 1.0:
        assert p_stress == pytest.approx(p_wall * (1 + uw / (2 * R)), rel=1e-14)


# --- three equal disks in a triangle inside the wall -----------------------------------------------

def _triangle(r, R, rho, phase=0.0):
    ang = phase + math.pi / 2 + 2 * math.pi / 3 * np.arange(3)
    return jamkit.Packing(rho * np.column_stack((np.cos(ang), np.sin(ang))), [r, r, r],
                          boundary=jamkit.CircularWall(radius=R))


@pytest.mark.parametrize("kernel", ["numba", "numpy"])
def test_three_disks_in_a_triangle(kernel):
    """Centres on a circle of radius rho at 120 degrees; pair distance sqrt(3) rho.

    Radial balance on one disk: the two pair forces K u_p each make 30 degrees with the radius, so
    K u_w = 2 cos(30) K u_p = sqrt(3) K u_p with u_p = 2r - sqrt(3) rho, u_w = rho + r - R:
    rho = (R + (2 sqrt(3) - 1) r) / 4. P_a = 3 K u_w / (2 pi R);
    P_stress = [3 K u_p sqrt(3) rho + 3 K u_w (r - u_w/2)] / (2 pi R^2).
    """
    r, R = 0.5, 1.05
    rho = (R + (2 * math.sqrt(3) - 1) * r) / 4
    up, uw = 2 * r - math.sqrt(3) * rho, rho + r - R
    assert up > 0 and uw > 0
    exact = _triangle(r, R, rho)
    assert np.abs(net_force(exact, kernel)).max() < 1e-15
    # Start rotated, dilated by 1 % and shifted: the relaxation must find the same shape.
    start = _triangle(r, R, 1.01 * rho, phase=0.3)
    start = start.replace(positions=start.positions + [0.004, -0.002])
    q, rep = jamkit.relax(start, tol=TOL, kernel=kernel)
    delta = distance_to_minimum(q)
    # The orientation is a zero mode (free rotation): compare rotation-invariant quantities.
    for k in range(3):
        _check(float(np.hypot(*q.positions[k])), rho, delta, "distance from centre")
    c = jamkit.contacts(q)
    m = jamkit.measure(q)
    assert m["n_contacts"] == 3 and m["n_wall_contacts"] == 3 and m["z"] == 2.0
    for k in range(3):
        _check(float(c.u[k]), up, 2 * delta, "pair overlap")
        _check(float(c.wall_u[k]), uw, delta, "wall overlap")
    p_wall = 3 * uw / (2 * math.pi * R)
    p_stress = (3 * up * math.sqrt(3) * rho + 3 * uw * (r - uw / 2)) / (2 * math.pi * R**2)
    _check(m["p_wall"], p_wall, _p_wall_bound(c, q, delta), "P_a")
    _check(m["p_stress"], p_stress, _p_stress_bound(c, q, delta), "P_stress")
    # Every disk has 2 disk contacts + 1 wall contact = 3 = d + 1: no rattlers (frictionless rule).
    assert m["n_rattlers"] == 0
    # Isotropy of the 3-fold symmetric state: T is proportional to the identity.
    T = jamkit.stress_tensor(q)
    tol_t = ROUND * p_stress
    assert abs(T[0, 0] - T[1, 1]) <= _fd_bound(lambda s: np.diff(np.diag(jamkit.stress_tensor(s)))[0], q, delta) + tol_t
    assert abs(T[0, 1]) <= _fd_bound(lambda s: jamkit.stress_tensor(s)[0, 1], q, delta) + tol_t


# --- a compressed lattice in the periodic box ----------------------------------------------------

def _lattice(nx=7, ny=8, a=0.95, r=0.5, shift=(0.2, 0.1)):
    """Centred rectangular lattice: rows of nx disks at spacing a, ny rows at spacing h = nx a / ny,
    odd rows offset by a/2. (A perfect hexagonal lattice does not fit a square box; with h/a = 7/8 the
    six neighbours sit at a and at d = sqrt(a^2/4 + h^2) = 1.0078 a, both inside 2r = 1.)"""
    side = nx * a
    h = side / ny
    pos = np.array([[(ix + 0.5 * (iy % 2)) * a, iy * h] for iy in range(ny) for ix in range(nx)]) + shift
    return jamkit.Packing(pos, np.full(nx * ny, r), boundary=jamkit.PeriodicBox(side=side)), a, h


@pytest.mark.parametrize("kernel", ["numba", "numpy"])
def test_periodic_lattice_virial_pressure(kernel):
    """Every site is a centre of inversion, so forces vanish exactly. Per disk: one row contact (overlap
    u_a = 2r - a, branch a) and two diagonal contacts (u_d = 2r - d, branch d). The virial (Eq. 10-12):
    P = N K (u_a a + 2 u_d d) / (2 L^2); the full tensor: T_xx = -N K (u_a a + 2 u_d a^2 / (4 d)) / L^2,
    T_yy = -N K 2 u_d h^2 / (d L^2), T_xy = 0."""
    p, a, h = _lattice()
    r, n, side = 0.5, p.n, p.boundary.side
    d = math.hypot(a / 2, h)
    ua, ud = 2 * r - a, 2 * r - d
    assert np.abs(net_force(p, kernel)).max() < 1e-14
    # Relax from a random perturbation of 2e-3 d_S (well inside the basin: overlaps ~0.04).
    disp = np.random.default_rng(3).uniform(-2e-3, 2e-3, size=(n, 2))
    q, rep = jamkit.relax(p.replace(positions=p.positions + disp), tol=TOL, kernel=kernel)
    delta = distance_to_minimum(q)
    # Positions modulo the free translation (zero mode): subtract the mean minimum-image displacement.
    dx = q.boundary.displacement(q.positions - p.positions)
    dx -= dx.mean(axis=0)
    assert np.abs(dx).max() <= delta
    assert delta <= REQUIRED * a
    m = jamkit.measure(q)
    c = jamkit.contacts(q)
    assert m["n_contacts"] == 3 * n and m["z"] == 6.0 and m["n_rattlers"] == 0 and m["p_wall"] is None
    is_row = np.isclose(np.hypot(*c.branch.T), a, atol=1e-6)
    assert is_row.sum() == n
    for uk, exact in ((c.u[is_row], ua), (c.u[~is_row], ud)):
        assert np.abs(uk - exact).max() <= 2 * delta
    P = n * (ua * a + 2 * ud * d) / (2 * side**2)
    bound = _p_stress_bound(c, q, delta)
    _check(m["p_stress"], P, bound, "P_stress")
    _check(m["p_star"], P, bound, "P*")
    # In a periodic box there are no wall terms: the branch and exact forms coincide.
    assert m["p_stress_branch"] == m["p_stress"]
    T = jamkit.stress_tensor(q)
    Txx = -n * (ua * a + 2 * ud * a * a / (4 * d)) / side**2
    Tyy = -n * 2 * ud * h * h / (d * side**2)
    _check(T[0, 0], Txx, _fd_bound(lambda s: jamkit.stress_tensor(s)[0, 0], q, delta), "T_xx")
    _check(T[1, 1], Tyy, _fd_bound(lambda s: jamkit.stress_tensor(s)[1, 1], q, delta), "T_yy")
    assert abs(T[0, 1]) <= _fd_bound(lambda s: jamkit.stress_tensor(s)[0, 1], q, delta) + ROUND * P


# --- the highest frequency and the time-step bound, exactly solvable ---------------------------------

def _m(r):
    return math.pi * r * r


@pytest.mark.parametrize("mu", [0.0, 0.5])
@pytest.mark.parametrize("radii", [(0.5, 0.5), (0.5, 0.7)])
def test_omega_max_of_one_disk_contact(mu, radii):
    """Two disks joined by one contact in a periodic box. Normal mode: relative coordinate with reduced
    mass m1 m2/(m1+m2), omega^2 = K_n (1/m1 + 1/m2) (= 2 K_n / m for equal masses). With friction the
    tangential spring K_s acts on s = t.(x2 - x1) - (r1 th1 + r2 th2), whose inverse mass is
    1/m1 + 1/m2 + r1^2/I1 + r2^2/I2 = 3 (1/m1 + 1/m2) (I = m r^2 / 2): omega_t^2 = 3 K_s (1/m1 + 1/m2),
    = 1.5 K_n (...) for K_s = K_n / 2, which is then the highest."""
    r1, r2 = radii
    inv = 1 / _m(r1) + 1 / _m(r2)
    law = jamkit.LinearContact(kn=1.0, mu=mu)
    p = jamkit.Packing([[2.0, 2.0], [2.0 + r1 + r2 - 0.02, 2.0]], [r1, r2], boundary=jamkit.PeriodicBox(8.0), law=law)
    w2 = inv * (1.5 if mu > 0 else 1.0)
    assert omega_max(p) ** 2 == pytest.approx(w2, rel=1e-12)
    # Gershgorin is an upper bound.
    assert omega_max(p, exact=False) >= omega_max(p) * (1 - 1e-12)
    bound = 2 / math.sqrt(w2)
    assert check_time_step(p, 0.999 * bound) == pytest.approx(bound, rel=1e-12)
    with pytest.raises(jamkit.InstabilityError, match="2/omega_max"):
        check_time_step(p, 1.001 * bound)


@pytest.mark.parametrize("mu", [0.0, 0.5])
def test_omega_max_of_a_disk_on_the_wall(mu):
    """One disk against the (immovable) wall: omega^2 = K_n / m; with friction the tangential spring acts
    on s = -(t.x + r th), inverse mass 1/m + r^2/I = 3/m: omega_t^2 = 3 K_s / m = 1.5 K_n / m."""
    r = 0.5
    law = jamkit.LinearContact(kn=2.0, mu=mu)
    p = jamkit.Packing([[0.0, 2.48]], [r], boundary=jamkit.CircularWall(3.0), law=law)
    w2 = 2.0 / _m(r) * (1.5 if mu > 0 else 1.0)
    assert omega_max(p) ** 2 == pytest.approx(w2, rel=1e-12)
    bound = 2 / math.sqrt(w2)
    check_time_step(p, 0.999 * bound)
    with pytest.raises(jamkit.InstabilityError):
        check_time_step(p, 1.001 * bound)


def test_time_unit():
    """t0 = sqrt(m_S / K_n) with m_S the smallest disk mass."""
    p = jamkit.Packing([[0.0, 0.0], [2.0, 0.0]], [0.5, 0.7], boundary=jamkit.CircularWall(5.0),
                       law=jamkit.LinearContact(kn=4.0))
    assert p.time_unit == pytest.approx(math.sqrt(math.pi * 0.25 / 4.0), rel=1e-15)
