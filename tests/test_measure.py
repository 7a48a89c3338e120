"""Measurements: the wall and stress pressures at equilibrium, the branch form, the exact union area,
the rattler rule, contact statistics and the bulk modulus from a P*(rho_V) curve.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import net_force

import jamkit
from jamkit import scenarios
from jamkit.constants import CONTACT_OVERLAP, FORCE_FLOOR
from jamkit.measure import contact_statistics, overlap_fraction_eq6

EPS = np.finfo(float).eps


# --- P_a versus the exact stress pressure ---------------------------------------------------------

@pytest.mark.parametrize("mu", [0.0, 0.5])
@pytest.mark.parametrize("n,seed", [(150, 1), (300, 2)])
def test_wall_and_stress_pressures_agree_at_equilibrium(n, seed, mu):
    """The derived identity. Sum the virial sum_alpha F_alpha . x_alpha over disks: disk-disk terms give
    -sum_c f_c . x_c (Newton's third law), wall terms -sum_w f_w |x_w| with |x_w| = R + u_w - r (tangential
    forces are perpendicular to both the branch and the wall normal, so they drop out of every trace).
    Adding the wall lever terms f_w (r - u_w / 2) of the exact Eq. 10 (contact point at r - u_w/2, Eq. 2):

        P_stress = P_a (1 + <u_w>_F / (2R)) + sum_alpha F_alpha . x_alpha / (2 A*),

    with <u_w>_F = sum_w f_w u_w / sum_w f_w. The identity holds to round-off for any state (checked
    with the actual residual forces F_alpha); at equilibrium the residual term is bounded by
    N max|F| R / (2 A*) <= N max(tol f_bar, floor) / (2 pi R)."""
    tol = 1e-8
    start = scenarios.dense(n, rho_v=0.86, seed=seed, mu=mu, tol=1e-6)
    q, rep = jamkit.relax(start.replace(boundary=start.boundary.scaled(0.999)), tol=tol)
    c = jamkit.contacts(q)
    # Precondition: no force-bearing leftover below the measurement cut (the kernel would count it).
    assert c.u.min() > 1e3 * CONTACT_OVERLAP and c.wall_u.min() > 1e3 * CONTACT_OVERLAP
    m = jamkit.measure(q, c=c)
    R, area = q.boundary.radius, q.boundary.area
    F = net_force(q)[:, :2]
    residual = float(np.sum(F * q.positions)) / (2 * area)
    uw_f = float(np.sum(c.wall_fn * c.wall_u) / np.sum(c.wall_fn))
    predicted = m["p_wall"] * (1 + uw_f / (2 * R)) + residual
    scale = (float(np.sum(c.fn * c.D)) + float(np.sum(c.wall_fn * q.radii[c.wall_index]))) / (2 * area)
    n_terms = c.n_contacts + c.wall_index.size + q.n
    assert abs(m["p_stress"] - predicted) <= 4 * n_terms * EPS * scale
    # The residual term is bounded by the relaxation tolerance.
    fmax = max(tol * rep.mean_contact_force, FORCE_FLOOR * q.law.kn)
    assert abs(residual) <= q.n * fmax / (2 * math.pi * R)
    assert abs(m["p_stress"] - m["p_wall"] * (1 + uw_f / (2 * R))) <= q.n * fmax / (2 * math.pi * R)
    # P_a and P_stress differ by the wall-overlap correction, ~u_w/(2R) ~ 1e-3 here: not "equal".
    assert m["p_stress"] > m["p_wall"]
    _assert_reduced_pressure_is_independent_of_kn(q)


def _assert_reduced_pressure_is_independent_of_kn(q):
    """The same configuration under a stiffer law: the forces scale with K_n, so P_a, P_stress and P_b
    scale with K_n while P* does not (units of the README); only the rounding of the products differs
    (a few eps). Replaces an assertion of the definition P* = P_a / K_n."""
    stiff = q.replace(law=jamkit.LinearContact(kn=7.25 * q.law.kn, mu=q.law.mu))
    m, ms = jamkit.measure(q), jamkit.measure(stiff)
    assert ms["p_star"] == pytest.approx(m["p_star"], rel=8 * EPS)
    for key in ("p_wall", "p_stress", "p_stress_branch"):
        if m[key] is not None:  # p_wall is None in a periodic box
            assert ms[key] == pytest.approx(7.25 * m[key], rel=8 * EPS)


@pytest.mark.parametrize("mu", [0.0, 0.5])
def test_branch_pressure_is_exact_minus_wall_terms(mu):
    """Eq. 10's approximate form keeps disk-disk contacts only: P_stress - P_b is exactly the wall lever
    terms sum_w f_w (r_w - u_w / 2) / (2 A*) (to round-off of the sums)."""
    q = scenarios.dense(200, rho_v=0.9, seed=3, mu=mu)
    c = jamkit.contacts(q)
    m = jamkit.measure(q, c=c)
    wall = float(np.sum(c.wall_fn * (q.radii[c.wall_index] - 0.5 * c.wall_u))) / (2 * q.boundary.area)
    assert wall > 0
    assert m["p_stress"] - m["p_stress_branch"] == pytest.approx(wall, rel=1e-12)
    # Tensor form: the branch tensor is sum_c f_i (x) x_ij / A*, trace -sum f_n D... (Eq. 12)
    Tb = jamkit.stress_tensor(q, c, form="branch")
    assert -0.5 * np.trace(Tb) == pytest.approx(float(np.sum(c.fn * (c.D - c.u))) / (2 * q.boundary.area), rel=1e-12)
    with pytest.raises(jamkit.InputError):
        jamkit.stress_tensor(q, c, form="approximate")


def test_periodic_pressure_has_no_wall_and_both_forms_agree():
    q = scenarios.dense(150, rho_v=0.9, seed=1, boundary="periodic")
    m = jamkit.measure(q)
    assert m["p_wall"] is None and m["n_wall_contacts"] == 0
    assert m["p_stress"] == m["p_stress_branch"]
    _assert_reduced_pressure_is_independent_of_kn(q)


def test_measure_keys_and_basic_values():
    q = scenarios.dense(100, rho_v=0.88, seed=2)
    m = jamkit.measure(q, phi=True)
    assert tuple(m) == jamkit.MEASURE_KEYS
    radii = q.radii
    # Eq. 5 with N_B r_B^2 + N_S r_S^2 over R^2
    assert m["rho_v"] == pytest.approx(float(np.sum(radii**2)) / q.boundary.radius**2, rel=1e-14)
    assert m["rho_v"] == pytest.approx(0.88, rel=1e-14)
    assert 0 < m["phi"] < m["rho_v"]
    # Z and <U> against a brute-force count over all N (N - 1) / 2 pairs and all disks (the O(N^2) tier),
    # not against jamkit.contacts: a pair is a contact when u > CONTACT_OVERLAP.
    pos, r = q.positions, q.radii
    i, j = np.triu_indices(q.n, 1)
    u = r[i] + r[j] - np.hypot(*(pos[j] - pos[i]).T)
    touch = u > CONTACT_OVERLAP
    n_wall = int(np.sum(np.hypot(*pos.T) + r - q.boundary.radius > CONTACT_OVERLAP))
    assert n_wall > 0 and touch.sum() > q.n
    assert m["n_contacts"] == touch.sum() and m["n_wall_contacts"] == n_wall
    assert m["z"] == pytest.approx(2 * touch.sum() / q.n, rel=1e-15)
    assert m["z_with_wall"] == pytest.approx((2 * touch.sum() + n_wall) / q.n, rel=1e-15)
    assert m["u_mean"] == pytest.approx(float(np.mean(u[touch] / (r[i] + r[j])[touch])), rel=1e-13)
    assert jamkit.measure(q)["phi"] is None


# --- exact union area ----------------------------------------------------------------------------

def _lens(r1, r2, d):
    """Area of the intersection of two circles of radii r1, r2 whose centres are d apart (0 < d < r1 + r2)."""
    if d <= abs(r1 - r2):
        return math.pi * min(r1, r2) ** 2
    a1 = r1 * r1 * math.acos((d * d + r1 * r1 - r2 * r2) / (2 * d * r1))
    a2 = r2 * r2 * math.acos((d * d + r2 * r2 - r1 * r1) / (2 * d * r2))
    k = 0.5 * math.sqrt((-d + r1 + r2) * (d + r1 - r2) * (d - r1 + r2) * (d + r1 + r2))
    return a1 + a2 - k


@pytest.mark.parametrize("d", [0.15, 0.9, 1.19, 1.3])
def test_union_area_of_two_disks_is_the_lens_formula(d):
    """phi = (pi r1^2 + pi r2^2 - A_lens) / (pi R^2) (Eq. 6); d = 0.15 puts the small disk inside the big
    one (union = big disk), 1.3 > r1 + r2 separates them (phi = rho_V). Exact to round-off."""
    r1, r2, R = 0.5, 0.7, 5.0
    p = jamkit.Packing([[-0.3, 0.2], [-0.3 + d, 0.2]], [r1, r2], boundary=jamkit.CircularWall(R))
    lens = _lens(r1, r2, d) if d < r1 + r2 else 0.0
    exact = (math.pi * (r1**2 + r2**2) - lens) / (math.pi * R**2)
    assert jamkit.packing_fraction(p) == pytest.approx(exact, rel=1e-12)
    if d > r1 + r2:
        assert jamkit.packing_fraction(p) == pytest.approx(p.rho_v, rel=1e-12)


def test_union_area_is_clipped_by_the_container():
    """A disk sticking out of the container counts only inside it: disk-container lens."""
    r, R, d = 0.7, 5.0, 4.6
    p = jamkit.Packing([[d * math.cos(1.0), d * math.sin(1.0)]], [r], boundary=jamkit.CircularWall(R))
    assert jamkit.packing_fraction(p) == pytest.approx(_lens(R, r, d) / (math.pi * R**2), rel=1e-12)
    # Eq. 6 as printed has no disk-disk overlap to subtract here: it is rho_V, the whole disk.
    assert overlap_fraction_eq6(p) == pytest.approx(p.rho_v, rel=1e-12)
    m = jamkit.measure(p, phi=True)
    assert m["phi"] < m["phi_eq6"] == pytest.approx(p.rho_v, rel=1e-12)


def _slice_union_area(pos, radii, h):
    """Area of a union of disks by exact union lengths L(x) on vertical lines at midpoints x_k, summed
    with weight h. Error bound: the midpoint rule errs by at most h * osc(L) per cell, so by h * TV(L)
    in total; L is continuous and a signed sum of disk endpoint functions y_c +- sqrt(r^2 - (x - x_c)^2),
    each of total variation 2r, so TV(L) <= sum_c 4 r_c."""
    lo, hi = float(np.min(pos[:, 0] - radii)), float(np.max(pos[:, 0] + radii))
    n = int(math.ceil((hi - lo) / h))
    x = lo + (np.arange(n) + 0.5) * (hi - lo) / n
    h = (hi - lo) / n
    half = np.sqrt(np.maximum(radii[None, :] ** 2 - (x[:, None] - pos[None, :, 0]) ** 2, 0.0))
    inside = half > 0
    a = np.where(inside, pos[None, :, 1] - half, np.inf)
    b = np.where(inside, pos[None, :, 1] + half, np.inf)
    order = np.argsort(a, axis=1)
    a, b = np.take_along_axis(a, order, 1), np.take_along_axis(b, order, 1)
    total = np.zeros(n)
    end = np.full(n, -np.inf)
    for k in range(radii.size):  # sweep the sorted intervals, merging overlaps
        ak, bk = a[:, k], b[:, k]
        ok = np.isfinite(ak)
        start = np.maximum(ak, end)
        total += np.maximum(np.where(ok, bk, 0.0) - np.where(ok, start, 0.0), 0.0)
        end = np.where(ok, np.maximum(end, bk), end)
    return float(total.sum() * h), h * float(np.sum(4 * radii))


@pytest.mark.parametrize("boundary", [jamkit.CircularWall(4.0), jamkit.PeriodicBox(6.0)])
def test_union_area_of_three_disks_with_a_triple_overlap(boundary):
    """Three disks sharing a triple region, well inside the container (or box): the exact union (Green's
    theorem arcs in the wall, power cells in the box) against the slice estimate and its bound."""
    pos = np.array([[0.0, 0.0], [0.75, 0.1], [0.35, 0.65]]) + (2.5 if boundary.kind == "periodic" else 0.0)
    radii = np.array([0.5, 0.5, 0.7])
    p = jamkit.Packing(pos, radii, boundary=boundary)
    # Triple overlap present: the centroid lies in all three disks.
    assert np.all(np.hypot(*(pos - pos.mean(axis=0)).T) < radii)
    estimate, bound = _slice_union_area(pos, radii, 2e-5)
    assert bound < 1e-3 * estimate  # a sharp test: the pair-lens approximation errs by far more
    exact = jamkit.packing_fraction(p) * p.boundary.area
    assert abs(exact - estimate) <= bound
    # the pairwise approximation (sum of lenses) double-subtracts the triple region: it must differ
    pairwise = math.pi * np.sum(radii**2) - sum(
        _lens(radii[a], radii[b], float(np.hypot(*(pos[a] - pos[b])))) for a, b in ((0, 1), (0, 2), (1, 2)))
    assert exact - pairwise > 10 * bound


@pytest.mark.parametrize("offset", [(2.0, 2.0), (3.7, 0.1)])
def test_union_area_in_the_periodic_box(offset):
    """The periodic union area (power cells) on the two-disk lens, also with the pair straddling the box
    edge (minimum image), and a disjoint third disk: (pi sum r^2 - A_lens) / L^2."""
    r1, r2, d, L = 0.5, 0.7, 0.9, 4.0
    x0 = np.array(offset)
    pos = [x0, x0 + [d, 0.0], x0 + [0.0, 2.0]]
    p = jamkit.Packing(pos, [r1, r2, 0.5], boundary=jamkit.PeriodicBox(L))
    exact = (math.pi * (r1**2 + r2**2 + 0.25) - _lens(r1, r2, d)) / L**2
    assert jamkit.packing_fraction(p) == pytest.approx(exact, rel=1e-12)


# --- rattlers ------------------------------------------------------------------------------------

def _rattler_scene(mu):
    """Hand-built: disks 0 and 1 press on the wall near angle +-11 degrees and touch each other; disk 2
    touches both from inside; disk 3 touches only disk 2; disk 4 is free. Contacts (wall + disks):
    0: 3, 1: 3, 2: 3, 3: 1, 4: 0."""
    rw = 2.52
    th = math.radians(11)
    pos = [[rw * math.cos(th), rw * math.sin(th)], [rw * math.cos(th), -rw * math.sin(th)], [1.6, 0.0],
           [0.61, 0.0], [-1.5, 0.0]]
    return jamkit.Packing(pos, [0.5] * 5, boundary=jamkit.CircularWall(3.0), law=jamkit.LinearContact(mu=mu))


def test_rattler_rule_by_iterative_removal():
    """Frictionless (need d + 1 = 3): disk 3 (one contact) and 4 (none) go first; then disk 2 is left
    with 2, then 0 and 1 with wall + each other = 2: everything rattles. Frictional (need 2): only 3 and
    4 rattle; 2 keeps its two contacts with 0 and 1."""
    p = _rattler_scene(0.0)
    c = jamkit.contacts(p)
    assert sorted(map(tuple, c.pairs.tolist())) == [(0, 1), (0, 2), (1, 2), (2, 3)]
    assert sorted(c.wall_index.tolist()) == [0, 1]
    assert jamkit.rattlers(p).tolist() == [True] * 5
    m = jamkit.measure(p)
    assert m["n_rattlers"] == 5 and m["z_no_rattlers"] == 0.0 and m["z"] == 2 * 4 / 5
    pf = _rattler_scene(0.5)
    assert jamkit.rattlers(pf).tolist() == [False, False, False, True, True]
    mf = jamkit.measure(pf)
    # Non-rattler contacts: (0,1), (0,2), (1,2) among 3 disks -> z = 2 * 3 / 3
    assert mf["n_rattlers"] == 2 and mf["z_no_rattlers"] == 2.0


def test_jammed_packing_rattlers_have_few_contacts():
    q = scenarios.dense(200, rho_v=0.86, seed=6)
    c = jamkit.contacts(q)
    rat = jamkit.rattlers(q, c)
    keep = ~rat[c.pairs[:, 0]] & ~rat[c.pairs[:, 1]]
    count = np.bincount(c.pairs[keep].ravel(), minlength=q.n) + np.bincount(c.wall_index, minlength=q.n)
    assert np.all(count[~rat] >= 3)  # the rule's fixed point


# --- contact statistics ----------------------------------------------------------------------------

def test_contact_statistics_by_hand():
    """Three contacts with D = (1.0, 1.2, 1.4) and known overlaps; <U>, <U^2>, Pearson Cor(D, U),
    <D^2>/<r^2> computed by hand."""
    r = [0.5, 0.5, 0.7, 0.7, 0.5, 0.7]
    # three separated pairs in a big box: (0,1) D=1.0, (2,3) D=1.4, (4,5) D=1.2
    u = np.array([0.02, 0.07, 0.03])
    D = np.array([1.0, 1.4, 1.2])
    pos = [[1.0, 1.0], [1.0 + D[0] - u[0], 1.0], [1.0, 5.0], [1.0 + D[1] - u[1], 5.0],
           [1.0, 9.0], [1.0 + D[2] - u[2], 9.0]]
    p = jamkit.Packing(pos, r, boundary=jamkit.PeriodicBox(20.0))
    s = contact_statistics(p)
    U = u / D
    assert s["u_mean"] == pytest.approx(U.mean(), rel=1e-12)
    assert s["u2_mean"] == pytest.approx(np.mean(U**2), rel=1e-12)
    assert s["cor_du"] == pytest.approx(np.corrcoef(D, U)[0, 1], rel=1e-10)
    assert s["d2_over_r2"] == pytest.approx(np.mean(D**2) / np.mean(np.square(r)), rel=1e-14)
    assert s["d2u_over_r2"] == pytest.approx(np.mean(D**2 * (U - U**2)) / np.mean(np.square(r)), rel=1e-12)
    # monodisperse: no spread in D, the correlation is undefined
    q = jamkit.Packing([[1.0, 1.0], [1.9, 1.0]], [0.5, 0.5], boundary=jamkit.PeriodicBox(5.0))
    assert math.isnan(contact_statistics(q)["cor_du"])


# --- bulk modulus from a P*(rho_V) curve ---------------------------------------------------------

def test_bulk_modulus_on_the_affine_curve():
    """P*_AZ = C sqrt(rho_c) (sqrt(rho) - sqrt(rho_c)) (Eq. 27) has K* = rho dP*/drho = C sqrt(rho_c rho)/2
    (Eq. 28). Inside, second-order central differences on a uniform grid of spacing h err by
    h^2 |P'''(xi)| / 6; at the two ends of the jammed branch ``bulk_modulus`` uses first-order one-sided
    differences, erring by h |P''(xi)| / 2 (xi within one step; |P''|, |P'''| decrease with rho, so they
    are taken one step below). P'' = -(1/4) C sqrt(rho_c) rho^(-3/2), P''' = (3/8) C sqrt(rho_c)
    rho^(-5/2); K* = rho P' multiplies the error by rho. States below rho_c have P* = 0 and get K* = 0
    (the kink at jamming is not differenced across)."""
    C, rc, h = 3.0, 0.84, 0.005
    rho = np.round(np.arange(0.80, 1.20 + h / 2, h), 12)
    p = np.where(rho > rc, C * math.sqrt(rc) * (np.sqrt(rho) - math.sqrt(rc)), 0.0)
    k = jamkit.bulk_modulus(rho, p)
    jam = np.flatnonzero(p > 1e-8)
    exact = C * np.sqrt(rc * rho) / 2
    low = rho - h
    bound = rho * h * h * (3 / 8 * C * math.sqrt(rc) * low**-2.5) / 6
    for end in (jam[0], jam[-1]):
        bound[end] = rho[end] * h * (C * math.sqrt(rc) * low[end] ** -1.5 / 4) / 2
    assert np.all(k[p <= 1e-8] == 0.0)
    assert np.all(np.abs(k[jam] - exact[jam]) <= bound[jam] * (1 + 1e-9))
    # and the bounds are sharp enough to catch a wrong factor
    assert np.max(bound[jam] / exact[jam]) < 0.01


def test_bulk_modulus_on_quadratics_and_edge_cases():
    """For a quadratic P* = a t + b t^2 (t = rho - rho_c) on a non-uniform grid, numpy.gradient's interior
    second-order formula is exact; the first-order end differences err by exactly +b h (forward, first
    point) and -b h (backward, last point)."""
    rho = np.array([0.85, 0.86, 0.88, 0.91, 0.95, 1.0])
    a, b, rc = 0.4, 1.5, 0.84
    p = a * (rho - rc) + b * (rho - rc) ** 2
    k = jamkit.bulk_modulus(rho, p)
    slope = a + 2 * b * (rho - rc)
    slope[0] += b * (rho[1] - rho[0])
    slope[-1] -= b * (rho[-1] - rho[-2])
    assert k == pytest.approx(rho * slope, rel=1e-9)
    # two jammed points: one-sided, exact for a straight line
    k2 = jamkit.bulk_modulus(np.array([0.8, 0.9, 1.0]), np.array([0.0, 0.1, 0.3]))
    assert k2.tolist() == pytest.approx([0.0, 0.9 * 2.0, 1.0 * 2.0])
    # a lone jammed state: undefined
    k1 = jamkit.bulk_modulus(np.array([0.8, 0.9]), np.array([0.0, 0.1]))
    assert k1[0] == 0.0 and math.isnan(k1[1])
    with pytest.raises(jamkit.InputError):
        jamkit.bulk_modulus(np.array([0.8, 0.9]), np.array([0.1]))
