"""The Krylov floor (jamkit.relax.floor): the smallest residual over a Krylov space, and the linear model
of a packing it is applied to.

The minimal residuals are held to an independent computation: over the eigenbasis of A,
||p(A) b||^2 = sum_i p(lambda_i)^2 (q_i . b)^2, minimised by least squares over polynomials of degree k
with p(0) = 1, written in a Chebyshev basis on the spectrum (well conditioned). Two theorems bound them:
a Krylov space reaches the exact solution at the degree of b's minimal polynomial, and no further than
the shifted Chebyshev polynomial, r_k <= 2 ((sqrt(kappa) - 1) / (sqrt(kappa) + 1))^k r_0. The packing's
linear model is held to a Hessian built by central differences of the kernel's forces (conftest.hessian,
independent of jamkit.newton): a start displaced along one mode of M^-1/2 H M^-1/2 is solved in one step
in the mass metric, and not in the identity metric, whose modes differ because the two disk sizes differ
in mass.

The stopping target is held from outside the floor's code: a start that already meets the stopping rule
has a floor of zero steps (known by hand), and scipy's MINRES and CG, run on the same linear model, meet
the stopping rule no earlier than the floor and never fall below its ratio bound.
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import hessian

from jamkit import scenarios
from jamkit.errors import InputError
from jamkit.measure import rattlers
from jamkit.relax.floor import krylov_floor, minimal_residuals


def _spd(n: int, kappa: float, seed: int):
    rng = np.random.default_rng(seed)
    q, _ = np.linalg.qr(rng.standard_normal((n, n)))
    lam = np.geomspace(1.0, kappa, n)
    return (q * lam) @ q.T, lam, q


def _reference_residual(lam, q, b, k):
    """min over p of degree <= k, p(0) = 1, of ||p(A) b||, by least squares in the eigenbasis."""
    w = q.T @ b
    if k == 0:
        return float(np.linalg.norm(w))
    a, c = lam.min(), lam.max()
    t = (2 * lam - (a + c)) / (c - a)
    t0 = -(a + c) / (c - a)
    cheb = np.polynomial.chebyshev.chebvander(t, k)[:, 1:]
    cheb0 = np.polynomial.chebyshev.chebvander(np.array([t0]), k)[:, 1:]
    M = w[:, None] * (cheb - cheb0)  # p(lambda) = 1 + sum_j c_j (T_j(t) - T_j(t0))
    coef, *_ = np.linalg.lstsq(M, -w, rcond=None)
    return float(np.linalg.norm(w + M @ coef))


def test_minimal_residuals_equal_the_least_squares_polynomial():
    A, lam, q = _spd(40, 100.0, seed=3)
    b = np.random.default_rng(4).standard_normal(40)
    res = minimal_residuals(A, b, max_steps=10)
    assert len(res) == 11
    for k in range(11):
        assert res[k] == pytest.approx(_reference_residual(lam, q, b, k), rel=1e-8), k


def test_a_krylov_space_ends_at_the_degree_of_the_minimal_polynomial():
    lam = np.repeat([1.0, 2.0, 5.0], 10)  # three distinct eigenvalues: degree 3
    b = np.random.default_rng(5).standard_normal(30)
    res = minimal_residuals(np.diag(lam), b)
    assert len(res) == 4  # stops at the invariant subspace
    assert res[2] > 1e-3 * res[0]
    assert res[3] <= 1e-12 * res[0]


def test_minimal_residuals_fall_and_stay_under_the_chebyshev_bound():
    kappa = 1e4
    lam = np.linspace(1.0, kappa, 3000)
    b = np.ones(3000)
    res = minimal_residuals(np.diag(lam), b, max_steps=400)
    rate = (np.sqrt(kappa) - 1) / (np.sqrt(kappa) + 1)
    k = np.arange(len(res))
    assert np.all(np.diff(res) <= 1e-12 * res[0])  # the space grows: the minimum never rises
    assert np.all(res <= 2 * rate**k * res[0] * (1 + 1e-9))


def test_the_target_stops_at_the_first_residual_below_it():
    A, _, _ = _spd(50, 1e3, seed=6)
    b = np.random.default_rng(7).standard_normal(50)
    full = minimal_residuals(A, b, max_steps=50)
    target = float(full[12]) * 1.0000001
    res = minimal_residuals(A, b, target=target)
    assert len(res) == 13 and res[-1] <= target < res[-2]


# --- the linear model of a packing ---------------------------------------------------------------


@pytest.fixture(scope="module")
def static():
    """A rattler-free periodic static packing (only the two translations are zero modes)."""
    q = scenarios.dense(40, 1.2, seed=2, boundary="periodic", tol=1e-10, kernel="numpy")
    assert not rattlers(q).any()
    return q


def _displaced(p, dx):
    return p.replace(positions=p.positions + dx.reshape(-1, 2))


def test_a_start_along_one_mode_is_one_step_from_the_floor_in_its_metric(static):
    H = hessian(static)
    m = np.repeat(static.masses, 2)
    assert m.max() > 1.5 * m.min()  # bidisperse: the two metrics have different modes
    lam, vec = np.linalg.eigh(H / np.sqrt(np.outer(m, m)))
    mode = vec[:, len(lam) // 2]  # a mode well above the two translations
    start = _displaced(static, 1e-4 * mode / np.sqrt(m))
    mass = krylov_floor(start, static, metric="mass", max_steps=5)
    ident = krylov_floor(start, static, metric="identity", max_steps=5)
    assert mass.residuals[1] <= 1e-6 * mass.residuals[0]
    assert ident.residuals[1] > 1e-3 * ident.residuals[0]
    lam_h, vec_h = np.linalg.eigh(H)
    start = _displaced(static, 1e-4 * vec_h[:, len(lam_h) // 2])
    ident = krylov_floor(start, static, metric="identity", max_steps=5)
    assert ident.residuals[1] <= 1e-6 * ident.residuals[0]


def test_the_floor_is_reached_within_max_steps_or_says_it_was_not(static):
    start = static.replace(positions=static.positions
                           + 1e-3 * np.random.default_rng(8).standard_normal(static.positions.shape))
    f = krylov_floor(start, static)
    assert f.steps is not None and f.n_live == static.n  # rattler-free: every disk is live
    short = krylov_floor(start, static, max_steps=2)
    assert short.steps is None and len(short.residuals) == 3


# --- the stopping target, held from outside the floor's code ------------------------------------------


def _mean_contact_force(p) -> float:
    """fbar = K_n <u> over touching pairs, by brute force over all pairs with the minimum image."""
    x, r, side = p.positions, p.radii, p.boundary.size
    i, j = np.triu_indices(p.n, 1)
    d = x[j] - x[i]
    d -= side * np.round(d / side)
    u = r[i] + r[j] - np.hypot(d[:, 0], d[:, 1])
    return float(p.law.kn * u[u > 0].mean())


def _max_force_ratio(force: np.ndarray, fbar: float) -> float:
    """The stopping rule's ratio max_i |F_i| / fbar of a force vector (2N,)."""
    return float(np.hypot(*force.reshape(-1, 2).T).max() / fbar)


def _start_with_force(static, H, force):
    """The start whose linear-model force -H (x0 - x*) is ``force`` (orthogonal to the translations)."""
    return _displaced(static, -np.linalg.pinv(H, rcond=1e-10) @ force)


def test_a_start_that_meets_the_stopping_rule_has_a_floor_of_zero_steps(static):
    """Known by hand: a start whose every disk already has max |F_i| <= tol fbar is relaxed after zero
    force evaluations, so no lower bound may exceed 0. Every disk gets the same |F| (pairs of disks with
    opposite forces: the total is zero, as a periodic packing's force must be), so the start sits on the
    stopping rule in every disk at once: a target taken from the heavy disks' mass (m.max() for m.min())
    asks r_0 = |F| sqrt(sum 1/m_i) to fall below |F| sqrt(N / m_max), which the small disks prevent."""
    H = hessian(static)
    fbar = _mean_contact_force(static)
    theta = np.random.default_rng(11).uniform(0, 2 * np.pi, static.n // 2)
    unit = np.column_stack([np.cos(theta), np.sin(theta)])
    force = (1e-3 * fbar * np.column_stack([unit, -unit]).reshape(-1, 2)).ravel()  # disks 2k, 2k+1 opposite
    start = _start_with_force(static, H, force)
    tol = _max_force_ratio(force, fbar)
    for metric in ("mass", "identity"):
        meets = krylov_floor(start, static, tol * (1 + 1e-6), metric=metric, max_steps=5)
        assert meets.steps == 0, (metric, meets.residuals[0], meets.target)


def _iterates(A, b, solver, k_max):
    """The iterates y_1, y_2, ... of scipy's ``solver`` on A y = b from y_0 = 0 (each y_k in K_k(A, b))."""
    ys = [np.zeros_like(b)]
    solver(A, b, rtol=1e-14, maxiter=k_max, callback=lambda y: ys.append(np.array(y, dtype=float)))
    return ys


@pytest.mark.parametrize("solver", ["minres", "cg"])
def test_no_krylov_method_beats_the_floor_under_the_stopping_rule(static, solver):
    """The floor's claim, checked on methods it covers but did not compute: scipy's MINRES and CG on the
    linear model built from the finite-difference Hessian, in the mass metric (A = M^-1/2 H M^-1/2,
    b = M^-1/2 F_0: their disks move along M^-1 times the forces) and the identity metric (A = H,
    b = F_0). After k force evaluations each has real forces F_k (M^1/2 (b - A y_k), or b - A y_k)
    whose stopping-rule ratio max_i |F_k,i| / fbar may not lie below ``ratio_bound[k]``, and none meets
    the rule before ``steps``."""
    import scipy.sparse.linalg as sla

    H = hessian(static)
    fbar = _mean_contact_force(static)
    force = -H @ (1e-3 * np.random.default_rng(12).standard_normal(2 * static.n))
    start = _start_with_force(static, H, force)
    tol = 1e-4
    sqrt_m = np.sqrt(np.repeat(static.masses, 2))
    for metric, A, b, back in (("mass", H / np.outer(sqrt_m, sqrt_m), force / sqrt_m, sqrt_m),
                               ("identity", H, force, np.ones_like(sqrt_m))):
        floor = krylov_floor(start, static, tol, metric=metric)
        ys = _iterates(A, b, getattr(sla, solver), len(floor.residuals) + 20)
        ratios = np.array([_max_force_ratio(back * (b - A @ y), fbar) for y in ys])
        k = min(len(ratios), len(floor.ratio_bound))
        assert np.all(floor.ratio_bound[:k] <= ratios[:k] * (1 + 1e-6)), metric
        met = np.flatnonzero(ratios <= tol)
        assert floor.steps is not None and met.size and met[0] >= floor.steps, (metric, met[:1], floor.steps)


def test_the_floor_refuses_what_it_cannot_model(static):
    with pytest.raises(InputError, match="same contact law"):
        krylov_floor(static.replace(law=static.law.__class__(mu=0.5)), static)
    with pytest.raises(InputError, match="same disks"):
        krylov_floor(scenarios.loose(20, seed=1), static)
    with pytest.raises(InputError, match="metric"):
        krylov_floor(static, static, metric="euclid")
    with pytest.raises(InputError, match="tol"):
        krylov_floor(static, static, tol=-1.0)
