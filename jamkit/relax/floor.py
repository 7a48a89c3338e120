"""The fewest force evaluations a Krylov-space relaxation can take: a floor on the linearised shrink.

Near a static state x* the force is linear in the displacement, F(x) ~ -H (x - x*), H the Hessian of the
elastic energy (:mod:`jamkit.newton`, rattlers removed). A method that moves the disks only along
forces it has evaluated, scaled by the masses (gradient descent, heavy ball, Nesterov, conjugate
gradients, FIRE in a packing of one mass), has its k-th iterate in

.. math:: x_0 + \\mathcal{K}_k,\\qquad \\mathcal{K}_k = \\operatorname{span}\\{M^{-1}F_0,\\,
          (M^{-1}H)M^{-1}F_0,\\,\\dots,\\,(M^{-1}H)^{k-1}M^{-1}F_0\\}.

With y = M^{1/2} (x - x_0), A = M^{-1/2} H M^{-1/2} and b = M^{-1/2} F_0 the force is
F = M^{1/2} (b - A y), and the smallest ||b - A y|| over y in the Krylov space K_k(A, b) is the MINRES
residual r_k (Paige & Saunders 1975), computed here in exact arithmetic's stead by a Lanczos basis kept
orthogonal to working precision. The stopping rule max_i |F_i| <= tol fbar (fbar the mean contact
force) needs ||F||_2 <= tol fbar sqrt(N_live), and ||F||_2 >= sqrt(m_min) ||b - A y||, so on the linear
model no such method stops before the first k with

.. math:: r_k \\le \\mathrm{tol}\\,\\bar f\\,\\sqrt{N_\\mathrm{live} / m_\\mathrm{min}}.

That k is the floor. A spectrum spread over [lambda_min, lambda_max] puts it near the Chebyshev estimate
(sqrt(kappa) / 2) ln(2 r_0 / target), kappa = lambda_max / lambda_min: near jamming the soft modes
(lambda_min ~ P*) set how many steps any method of this class needs, whatever its parameters. Only a
method that solves with H (Newton, a preconditioner) leaves the Krylov space, at the price of a
factorisation. ``metric='identity'`` gives the floor of methods that move along F itself (A = H,
b = F_0, no masses). FIRE with two masses mixes both directions, so for a bidisperse packing its floor
lies between the two in spirit, not by theorem.

F_0 is the linear model's own force at the start, -H (x_0 - x*): the floor of the linearised problem,
whose contacts never open or close. It is frictionless only: with friction the force is not the
gradient of an energy. benchmarks/step_floor.py sets it against FIRE's measured steps.

What the bound covers, exactly: one fixed start x_0, the linearised problem, iterates in x_0 + K_k in
one of the two metrics, and the stopping rule max |F_i| / fbar <= tol. It does not cover memory across
shrinks (a predictor extrapolating earlier states, soft modes recycled from the previous shrink: a
different start or a larger space), other scalings (a preconditioner; FIRE with two masses), the
nonlinear shrink (contacts opening and closing), or methods that solve with H.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from ..constants import DEFAULT_TOL
from ..errors import InputError
from ..newton import elastic_hessian
from ..packing import Packing
from ..system import System

__all__ = ["KrylovFloor", "krylov_floor", "linear_operator", "minimal_residuals"]

METRICS = ("mass", "identity")
_FRICTIONAL = ("the Krylov floor is for frictionless packings (mu = 0): with friction the force is not the "
               "gradient of an energy.")


@dataclass(frozen=True)
class KrylovFloor:
    """``steps``: the floor (None when ``max_steps`` did not reach the target); ``residuals``: r_0, r_1,
    ... (the metric's units: force / sqrt(mass) for 'mass', force K_n d_S for 'identity'); ``target``:
    the residual the stopping rule needs; ``n_live``: disks in the rigid network (rattlers excluded);
    ``tol``: the stopping rule's tolerance."""

    steps: int | None
    residuals: np.ndarray
    target: float
    n_live: int
    metric: str
    tol: float

    @property
    def ratio_bound(self) -> np.ndarray:
        """tol r_k / target: after k force evaluations no method of the floor's class has a smaller
        max |F| / fbar on the linear model (the stopping rule's own ratio, dimensionless)."""
        return self.tol * self.residuals / self.target if self.target > 0 else np.zeros_like(self.residuals)


def minimal_residuals(A, b: np.ndarray, target: float = 0.0, max_steps: int | None = None) -> np.ndarray:
    """r_k = min over y in K_k(A, b) of ||b - A y||_2 for k = 0, 1, ...: r_0 = ||b||, up to the first
    r_k <= ``target``, an invariant subspace (r_k = 0), or ``max_steps``. ``A`` symmetric (dense, sparse
    or anything with ``@``).

    Lanczos builds an orthonormal basis V_k of K_k(A, b) with A V_k = V_{k+1} T_k (T_k tridiagonal,
    (k+1) x k); each new vector is orthogonalised twice against the whole basis, so the basis stays
    orthogonal to round-off (plain MINRES loses it and converges later than exact arithmetic would).
    Then r_k = min_c ||beta e_1 - T_k c|| = beta prod_{j<=k} |s_j|, s_j the sines of the Givens
    rotations that make T_k upper triangular. Cost O(k n) memory and O(k^2 n) work."""
    b = np.asarray(b, dtype=float).ravel()
    n = b.size
    beta = float(np.linalg.norm(b))
    res = [beta]
    if beta == 0.0 or beta <= target:
        return np.array(res)
    kmax = n if max_steps is None else min(int(max_steps), n)
    basis = np.empty((min(kmax, 256) + 1, n))
    basis[0] = b / beta
    rotations: list[tuple[float, float]] = []
    beta_prev = 0.0
    r = beta
    for k in range(kmax):
        w = np.asarray(A @ basis[k], dtype=float).ravel()
        alpha = float(basis[k] @ w)
        w -= alpha * basis[k]
        if k > 0:
            w -= beta_prev * basis[k - 1]
        for _ in range(2):  # full reorthogonalisation, twice is enough (Giraud et al. 2005)
            w -= basis[: k + 1].T @ (basis[: k + 1] @ w)
        beta_next = float(np.linalg.norm(w))
        # Column k of T: beta_prev (row k-1), alpha (row k), beta_next (row k+1); earlier rotations first.
        h0, h1, h2 = 0.0, beta_prev, alpha
        if k >= 2:
            c, s = rotations[k - 2]
            h0, h1 = c * h0 + s * h1, -s * h0 + c * h1
        if k >= 1:
            c, s = rotations[k - 1]
            h1, h2 = c * h1 + s * h2, -s * h1 + c * h2
        norm = math.hypot(h2, beta_next)
        c, s = (h2 / norm, beta_next / norm) if norm > 0 else (1.0, 0.0)
        rotations.append((c, s))
        r *= abs(s)
        res.append(r)
        if r <= target or beta_next <= 1e-14 * beta:
            break
        if k + 1 >= basis.shape[0]:
            basis = np.concatenate([basis, np.empty((basis.shape[0], n))])
        basis[k + 1] = w / beta_next
        beta_prev = beta_next
    return np.array(res)


def linear_operator(static: Packing, metric: str = "mass") -> tuple[sp.csr_matrix, np.ndarray]:
    """The operator A of the floor's linear model at the frictionless ``static`` state and the mask of
    its dofs (2N,): the Hessian on the rigid network (rattlers removed), mass-scaled M^-1/2 H M^-1/2
    for ``metric='mass'`` (units K_n / m), H itself for 'identity' (units K_n)."""
    if metric not in METRICS:
        raise InputError(f"unknown metric {metric!r}; choose one of {', '.join(METRICS)}.")
    if static.law.frictional:
        raise InputError(_FRICTIONAL)
    H, ratt = elastic_hessian(System(static, "numpy"))
    live = np.repeat(~ratt, 2)
    H = H.tocsr()[live][:, live]
    if metric == "mass":
        scale = sp.diags(1.0 / np.sqrt(np.repeat(static.masses, 2)[live]))
        H = scale @ H @ scale
    return H.tocsr(), live


def krylov_floor(start: Packing, static: Packing, tol: float = DEFAULT_TOL, *, metric: str = "mass",
                 max_steps: int | None = None) -> KrylovFloor:
    """The floor of force evaluations from ``start`` to ``static`` (its relaxed, frictionless static
    state) on the linear model of the module docstring, for the stopping rule max |F| / fbar <= ``tol``
    (fbar: ``static``'s mean contact force). ``metric``: 'mass' (methods scaled by M^-1) or 'identity'
    (checked by :func:`linear_operator`)."""
    if start.law.frictional:  # static's law: linear_operator
        raise InputError(_FRICTIONAL)
    if start.n != static.n or not np.array_equal(start.radii, static.radii):
        raise InputError("start and static must be the same disks (the same number and radii): pass a "
                         "packing and the static state it relaxed to.")
    if not (isinstance(tol, (int, float)) and math.isfinite(tol) and tol > 0):
        raise InputError(f"tol must be a positive finite number, got {tol!r}.")
    A, live = linear_operator(static, metric)
    dx = static.boundary.displacement(start.positions - static.positions).ravel()[live]
    _, stats = System(static, "numpy").forces()
    fbar = stats.normal_force_sum / stats.n_contacts if stats.n_contacts else 0.0
    n_live = int(live.sum()) // 2
    if metric == "mass":
        # b = M^-1/2 F_0 with F_0 = -H dx = -M^1/2 A M^1/2 dx: b = -A (M^1/2 dx).
        m = np.repeat(static.masses, 2)[live]
        b = -(A @ (np.sqrt(m) * dx))
        target = tol * fbar * math.sqrt(n_live / float(m.min())) if n_live else 0.0
    else:
        b = -(A @ dx)  # the linear model's force at the start
        target = tol * fbar * math.sqrt(n_live)
    res = minimal_residuals(A, b, target, max_steps)
    reached = res[-1] <= target
    return KrylovFloor(len(res) - 1 if reached else None, res, target, n_live, metric, float(tol))
