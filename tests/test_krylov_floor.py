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


def test_the_floor_is_reached_and_counts_its_steps(static):
    start = static.replace(positions=static.positions
                           + 1e-3 * np.random.default_rng(8).standard_normal(static.positions.shape))
    f = krylov_floor(start, static)
    assert f.steps is not None and f.steps == len(f.residuals) - 1
    assert f.residuals[-1] <= f.target < f.residuals[-2]
    assert f.ratio_bound[-1] <= f.tol < f.ratio_bound[-2]  # the same step, in the stopping rule's ratio
    assert f.n_live == static.n
    short = krylov_floor(start, static, max_steps=2)
    assert short.steps is None and len(short.residuals) == 3


def test_the_floor_refuses_what_it_cannot_model(static):
    with pytest.raises(InputError, match="frictionless"):
        rough = scenarios.loose(20, seed=1, mu=0.5)
        krylov_floor(rough, rough)
    with pytest.raises(InputError, match="same disks"):
        krylov_floor(scenarios.loose(20, seed=1), static)
    with pytest.raises(InputError, match="metric"):
        krylov_floor(static, static, metric="euclid")
    with pytest.raises(InputError, match="tol"):
        krylov_floor(static, static, tol=-1.0)
