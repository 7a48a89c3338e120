"""The Krylov floor with friction (jamkit.relax.floor): the sticking stiffness of a frictional packing and
the minimal residuals of a non-symmetric operator.

The stiffness is held to what was derived by hand, not to the kernel it differentiates:
- a chain of fresh contacts (zero springs) in a circle, disk-disk and disk-wall, against the normal
  law's Hessian K_n [n n^T - (u / d)(I - n n^T)] (the wall's with + u / |x|, its surface curving the other
  way) plus K_s b b^T, b the slip of the contact points per unit of each degree of freedom, written from
  the geometry of Eq. 2: the contact point of disk i sits at x_i + a_i n and moves by a_i dtheta_i t;
- with K_s = 0, the frictionless Hessian of jamkit.newton (analytic, assembled by other code) and nothing
  on the spins;
- a rigid translation of a stressed periodic packing, which no spring feels.

The residuals of ``symmetric=False`` are held to a least-squares solve over an orthonormal basis of the
Krylov space built by a QR factorisation, and to scipy's GMRES, which minimises the same residual.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as sla

from jamkit import CircularWall, LinearContact, Packing, scenarios
from jamkit import constants as C
from jamkit.errors import InputError
from jamkit.measure import contacts
from jamkit.newton import elastic_hessian
from jamkit.relax.floor import krylov_floor, linear_operator, minimal_residuals, sticking_stiffness
from jamkit.system import System


def _nonsymmetric(n: int, seed: int) -> np.ndarray:
    """A well-conditioned non-symmetric matrix: SPD plus a skew part (the field of values in Re > 0)."""
    rng = np.random.default_rng(seed)
    q, _ = np.linalg.qr(rng.standard_normal((n, n)))
    skew = rng.standard_normal((n, n))
    return (q * np.geomspace(1.0, 50.0, n)) @ q.T + 2.0 * (skew - skew.T)


def _krylov_least_squares(A: np.ndarray, b: np.ndarray, k: int) -> float:
    """min over y in span{b, A b, ..., A^(k-1) b} of ||b - A y||, by QR of the power basis."""
    if k == 0:
        return float(np.linalg.norm(b))
    powers = [b / np.linalg.norm(b)]
    for _ in range(k - 1):
        v = A @ powers[-1]
        powers.append(v / np.linalg.norm(v))
    Q, _ = np.linalg.qr(np.column_stack(powers))
    c, *_ = np.linalg.lstsq(A @ Q, b, rcond=None)
    return float(np.linalg.norm(b - A @ Q @ c))


def test_nonsymmetric_residuals_equal_the_least_squares_ones():
    A = _nonsymmetric(30, seed=1)
    b = np.random.default_rng(2).standard_normal(30)
    res = minimal_residuals(A, b, max_steps=8, symmetric=False)
    ref = np.array([_krylov_least_squares(A, b, k) for k in range(len(res))])
    assert len(res) == 9
    assert np.allclose(res, ref, rtol=1e-8, atol=0)
    # The symmetric recurrence on this matrix is a different (wrong) minimisation: the test can tell them apart.
    lanczos = minimal_residuals(A, b, max_steps=8)
    assert np.max(np.abs(lanczos - ref) / ref) > 1e-3


def test_nonsymmetric_residuals_are_scipys_gmres_residuals():
    A = _nonsymmetric(60, seed=3)
    b = np.random.default_rng(4).standard_normal(60)
    res = minimal_residuals(A, b, max_steps=25, symmetric=False)
    seen: list[float] = []
    sla.gmres(A, b, rtol=1e-14, restart=60, maxiter=1, callback=seen.append, callback_type="pr_norm")
    # pr_norm is the residual relative to ||b|| after each inner iteration (no preconditioner).
    gm = np.array(seen[: len(res) - 1]) * np.linalg.norm(b)
    assert np.allclose(res[1:], gm, rtol=1e-7, atol=0)


def _hand_stiffness(p: Packing) -> np.ndarray:
    """The sticking stiffness (3N, 3N) of ``p``'s contacts, all fresh (zero springs), from the geometry."""
    n = p.n
    law = p.law
    kn, ks = law.kn, law.ks
    wall = p.boundary.wall_law(law)
    K = np.zeros((3 * n, 3 * n))

    def add(dofs, stiff):
        K[np.ix_(dofs, dofs)] += stiff

    x, r = p.positions, p.radii
    for i in range(n):
        for j in range(i + 1, n):
            d = x[j] - x[i]
            dist = math.hypot(*d)
            u = r[i] + r[j] - dist
            if u <= 0:
                continue
            nrm = d / dist
            t = np.array([-nrm[1], nrm[0]])
            ai, aj = r[i] - u / 2, r[j] - u / 2
            # normal: u = D - |x_j - x_i|; the Hessian of K_n u^2 / 2 on (x_i, x_j)
            blk = kn * (np.outer(nrm, nrm) - (u / dist) * (np.eye(2) - np.outer(nrm, nrm)))
            tr = [3 * i, 3 * i + 1, 3 * j, 3 * j + 1]
            add(tr, np.block([[blk, -blk], [-blk, blk]]))
            # slip of j's contact point relative to i's along t, per dof (x_i, y_i, s_i, x_j, y_j, s_j),
            # s = r theta: (dx_j - dx_i) . t - a_i dtheta_i - a_j dtheta_j
            b = np.array([-t[0], -t[1], -ai / r[i], t[0], t[1], -aj / r[j]])
            add([3 * i, 3 * i + 1, 3 * i + 2, 3 * j, 3 * j + 1, 3 * j + 2], ks * np.outer(b, b))
        dist = math.hypot(*x[i])
        u = dist + r[i] - p.boundary.radius
        if u > 0:
            nrm = x[i] / dist  # outward, towards the wall
            t = np.array([-nrm[1], nrm[0]])
            a = r[i] - u / 2
            blk = wall.kn * (np.outer(nrm, nrm) + (u / dist) * (np.eye(2) - np.outer(nrm, nrm)))
            add([3 * i, 3 * i + 1], blk)
            b = np.array([t[0], t[1], a / r[i]])  # the contact point at x + a n moves by dx + a dtheta t
            add([3 * i, 3 * i + 1, 3 * i + 2], wall.ks * np.outer(b, b))
    return K


@pytest.fixture(scope="module")
def chain():
    """Disks 0-1 and 1-2 touching, 2 pressed on the wall, 0 and 2 apart: 0 and 2 share a neighbour, so
    moving both at once (a colouring that only separates neighbours) would mix their columns. Overlaps
    0.02-0.025 d_S, none of the pairs head-on (every normal has both components)."""
    x1 = np.array([0.44, 0.1])
    x0 = x1 + 0.93 * np.array([math.cos(2.8), math.sin(2.8)])
    pos = [x0, x1, [1.44, 0.0]]
    return Packing(pos, [0.5, 0.45, 0.58], boundary=CircularWall(radius=2.0), law=LinearContact(mu=0.5))


def test_fresh_contacts_stiffness_is_the_hand_derivation(chain):
    assert chain.spring_vectors.size == 0  # fresh: no spring yet
    K = sticking_stiffness(chain).toarray()
    hand = _hand_stiffness(chain)
    assert np.all([np.any(hand[3 * k:3 * k + 3]) for k in range(chain.n)])  # every disk touches
    assert hand[0:3, 6:9].max() == 0.0  # 0 and 2 do not
    assert np.max(np.abs(K - hand)) <= 1e-6 * np.max(np.abs(hand))


def test_without_tangential_stiffness_it_is_the_frictionless_hessian():
    """On the disks jamkit.newton keeps (its rattlers' rows are K_n I there, and every row carries its
    K_n NEWTON_SHIFT): the same blocks, the walls' included, and nothing on the spins."""
    p = scenarios.dense(60, 0.9, seed=4, mu=0.5)
    assert np.any(p.spring_vectors != 0.0)  # stressed springs: K_s = 0 must silence them
    K = sticking_stiffness(p.replace(law=LinearContact(mu=0.5, ks_ratio=0.0))).toarray()
    H, ratt = elastic_hessian(System(p.replace(law=LinearContact()), "numpy"))
    keep = np.repeat(~ratt, 2)
    H = H.toarray()[np.ix_(keep, keep)] - p.law.kn * C.NEWTON_SHIFT * np.eye(int(keep.sum()))
    trans = np.flatnonzero((np.arange(3 * p.n) % 3 != 2) & np.repeat(~ratt, 3))
    spin = np.arange(2, 3 * p.n, 3)
    assert keep.sum() >= p.n and np.max(np.abs(H)) > 0.5
    assert np.max(np.abs(K[np.ix_(trans, trans)] - H)) <= 1e-6 * np.max(np.abs(H))
    assert np.max(np.abs(K[spin])) <= 1e-6 and np.max(np.abs(K[:, spin])) <= 1e-6


def test_a_spring_at_its_coulomb_cap_still_sticks():
    """The linear model has every contact stick: a spring put at mu K_n u (where one side of the difference
    would slide under the real law) gives the stiffness of a packing whose mu is far above every spring."""
    p = scenarios.dense(60, 0.9, seed=4, mu=0.5)
    c = contacts(p)
    vec = np.array(p.spring_vectors)
    k = int(np.argmax(np.hypot(*vec.T)))
    i, j = p.spring_pairs[k]
    u = c.u[np.flatnonzero((c.pairs[:, 0] == i) & (c.pairs[:, 1] == j))[0]]
    vec[k] *= p.law.mu * p.law.kn * u / (p.law.ks * np.hypot(*vec[k]))
    capped = p.replace(spring_vectors=vec)
    K = sticking_stiffness(capped)
    far = sticking_stiffness(capped.replace(law=LinearContact(mu=50.0)))
    assert abs(K - far).max() <= 1e-9 * abs(far).max()


def test_a_rigid_translation_loads_no_spring():
    p = scenarios.dense(50, 1.0, seed=6, mu=0.5, boundary="periodic")
    assert np.any(p.spring_vectors != 0.0)
    K = sticking_stiffness(p)
    shift = np.zeros((p.n, 3))
    shift[:, 0], shift[:, 1] = 0.6, -0.8
    assert np.max(np.abs(K @ shift.ravel())) <= 1e-6 * abs(K).max()
    # ... while turning every disk by the same angle loads the springs (the test sees the spins).
    turn = np.zeros((p.n, 3))
    turn[:, 2] = p.radii
    assert np.max(np.abs(K @ turn.ravel())) > 1e-2 * abs(K).max()


def test_the_frictional_floor_is_gmres_on_the_sticking_stiffness():
    static = scenarios.dense(40, 1.0, seed=7, mu=0.5, boundary="periodic", tol=1e-10)
    start = static.replace(positions=static.positions + 1e-3 * np.random.default_rng(8).standard_normal((static.n, 2)))
    floor = krylov_floor(start, static, tol=1e-4, metric="identity")
    A, live = linear_operator(static, metric="identity")
    assert A.shape[0] == 3 * floor.n_live and live.sum() == A.shape[0]
    assert sp.linalg.norm(A - A.T) > 1e-4 * sp.linalg.norm(A)  # stressed springs: not symmetric
    f0 = System(start, "numpy").forces()[0].ravel()[live]
    seen: list[float] = []
    sla.gmres(A, f0, rtol=1e-14, restart=A.shape[0], maxiter=1, callback=seen.append, callback_type="pr_norm")
    gm = np.array(seen) * np.linalg.norm(f0)
    k = len(floor.residuals) - 1
    assert floor.steps is not None and floor.steps == k
    assert np.allclose(floor.residuals[1:], gm[:k], rtol=1e-6, atol=0)
    # the target: ||F||_2 <= tol fbar sqrt(2 N_live) (force and torque / r of each disk), identity metric
    _, stats = System(static, "numpy").forces()
    fbar = stats.normal_force_sum / stats.n_contacts
    assert floor.target == pytest.approx(1e-4 * fbar * math.sqrt(2 * floor.n_live), rel=1e-12)


def test_what_the_frictional_floor_refuses():
    rough = scenarios.loose(20, seed=1, mu=0.5)
    with pytest.raises(InputError, match="same contact law"):
        krylov_floor(rough.replace(law=LinearContact(mu=1.0)), rough)
    with pytest.raises(InputError, match="frictional packings"):
        sticking_stiffness(scenarios.loose(20, seed=1))
    for h in (0.0, -1e-8, float("nan"), "1e-8", True):
        with pytest.raises(InputError, match="positive finite step"):
            sticking_stiffness(rough, h=h)
