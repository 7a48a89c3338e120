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
whose contacts never open or close. benchmarks/step_floor.py sets it against FIRE's measured steps.

**With friction** the force is not the gradient of an energy, and the state carries the tangential
springs, not the disks' angles, so there is no x_0 - x* to multiply. The linear model is then the
sticking stiffness K = -dF/dq of the static state (:func:`sticking_stiffness`: every contact keeps its
spring and none slides, q the disks' x, y and turned arc s = r theta, F the generalised forces F_x, F_y,
tau / r), and F_0 the kernel's force at the start, springs as carried. The rotation of a stressed spring
onto the turned tangent makes K slightly non-symmetric (~1 % in the norm at N = 2000, mu = 0.5), so the
minimal residuals are GMRES's (an Arnoldi basis, every column of the Hessenberg matrix), not MINRES's. The
stopping rule bounds a disk's force and its torque / r separately, so ||F||_2 <= tol fbar sqrt(2 N_live),
and m_min is the smallest of the masses and the rotational inertias / r^2 (m / 2).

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
from ..kernels.layout import P_MU, P_MUW
from ..measure import rattlers
from ..newton import elastic_hessian
from ..packing import Packing
from ..system import System

__all__ = ["KrylovFloor", "krylov_floor", "linear_operator", "minimal_residuals", "sticking_stiffness"]

METRICS = ("mass", "identity")

#: Central-difference step of :func:`sticking_stiffness`, units of d_S. The linear law's energy is
#: quadratic in the overlap and the slip, so the truncation error comes from the geometry alone,
#: O(h^2 K / d_S) ~ 1e-16 K; round-off is ~ eps f / h ~ 2e-9 K at forces f <= 0.1 K_n d_S. Small because
#: a pair whose gap or overlap is below h opens or closes within the difference and enters K at half its
#: stiffness: at 1e-6 one pair of a static N = 2000 packing did (K off by 0.36 K_n there). At 1e-8 only a
#: pair within 1e-8 d_S of touching would, ten times the overlap below which the measures count no
#: contact (CONTACT_OVERLAP).
STIFFNESS_STEP = 1e-8

#: The friction coefficient that makes every contact stick: the Coulomb cap mu K_n u stays finite (no
#: inf * 0 where u = 0) and above any spring force.
_NO_SLIP = 1e150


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


def minimal_residuals(A, b: np.ndarray, target: float = 0.0, max_steps: int | None = None,
                      symmetric: bool = True) -> np.ndarray:
    """r_k = min over y in K_k(A, b) of ||b - A y||_2 for k = 0, 1, ...: r_0 = ||b||, up to the first
    r_k <= ``target``, an invariant subspace (r_k = 0), or ``max_steps``. ``A`` dense, sparse or
    anything with ``@``; symmetric unless ``symmetric=False``.

    Lanczos builds an orthonormal basis V_k of K_k(A, b) with A V_k = V_{k+1} T_k (T_k tridiagonal,
    (k+1) x k); each new vector is orthogonalised twice against the whole basis, so the basis stays
    orthogonal to round-off (plain MINRES loses it and converges later than exact arithmetic would).
    Then r_k = min_c ||beta e_1 - T_k c|| = beta prod_{j<=k} |s_j|, s_j the sines of the Givens
    rotations that make T_k upper triangular. With ``symmetric=False`` the same basis is Arnoldi's and
    T_k the full upper Hessenberg matrix of the projections (GMRES's residuals, Saad & Schultz 1986).
    Cost O(k n) memory and O(k^2 n) work."""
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
        if symmetric:
            alpha = float(basis[k] @ w)
            w -= alpha * basis[k]
            if k > 0:
                w -= beta_prev * basis[k - 1]
            for _ in range(2):  # full reorthogonalisation, twice is enough (Giraud et al. 2005)
                w -= basis[: k + 1].T @ (basis[: k + 1] @ w)
        else:  # Arnoldi: column k of the Hessenberg matrix, every row, by Gram-Schmidt twice (as above)
            column = np.zeros(k + 1)
            for _ in range(2):
                proj = basis[: k + 1] @ w
                w -= basis[: k + 1].T @ proj
                column += proj
        beta_next = float(np.linalg.norm(w))
        if symmetric:
            # Column k of T: beta_prev (row k-1), alpha (row k), beta_next (row k+1); earlier rotations first.
            h0, h1, h2 = 0.0, beta_prev, alpha
            if k >= 2:
                c, s = rotations[k - 2]
                h0, h1 = c * h0 + s * h1, -s * h0 + c * h1
            if k >= 1:
                c, s = rotations[k - 1]
                h1, h2 = c * h1 + s * h2, -s * h1 + c * h2
        else:  # every earlier rotation acts on the full column
            for j, (c, s) in enumerate(rotations):
                column[j], column[j + 1] = c * column[j] + s * column[j + 1], -s * column[j] + c * column[j + 1]
            h2 = column[k]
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


def _distance2_colours(n: int, pairs: np.ndarray) -> tuple[np.ndarray, sp.csr_matrix]:
    """A greedy colouring of the disks in which no two of one colour are listed together or share a listed
    neighbour (distance <= 2 in the graph of ``pairs``), and that graph with its loops (N, N). So a
    disk's force responds to at most one disk of each colour: its own or a neighbour's."""
    one = np.ones(pairs.shape[0])
    adj = sp.coo_matrix((one, (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    adj = (adj + adj.T + sp.identity(n)).tocsr()
    reach = (adj @ adj).tocsr()
    colour = np.full(n, -1, dtype=np.int64)
    for d in range(n):
        taken = colour[reach.indices[reach.indptr[d]:reach.indptr[d + 1]]]
        free = np.ones(taken.size + 1, bool)
        free[taken[(taken >= 0) & (taken <= taken.size)]] = False
        colour[d] = int(np.argmax(free))
    return colour, adj


def sticking_stiffness(static: Packing, h: float = STIFFNESS_STEP) -> sp.csr_matrix:
    """The stiffness K = -dF/dq (3N, 3N; units K_n) of the frictional packing ``static`` with every
    contact sticking: q holds each disk's x, y and the arc s = r theta it turns (the kernels' degrees of
    freedom), F the generalised forces F_x, F_y and tau / r of the force kernel, which advances each
    tangential spring by its contact's slip (Eqs. 2-3, lever arms r - u/2) with the Coulomb cap (Eq. 4)
    lifted, so that no contact slides. Disk-disk and disk-wall springs start from the ones ``static``
    carries.

    By central differences of the kernel (step ``h``, d_S; :data:`STIFFNESS_STEP`), every disk of one
    colour of a distance-2 colouring of the pair list (:func:`_distance2_colours`) moved at once: a
    force then answers to one moved disk only, so 2 x 3 x (colours) force calls give every column (12
    colours at N = 2000: 72 calls, not 2 x 3N = 12000). The velocities are zero (no dashpot acts)."""
    if not static.law.frictional:
        raise InputError("the sticking stiffness is for frictional packings (mu > 0); a frictionless one has "
                         "its Hessian (jamkit.newton.elastic_hessian).")
    if isinstance(h, bool) or not isinstance(h, (int, float)) or not (math.isfinite(h) and h > 0):
        raise InputError(f"h must be a positive finite step in units of d_S, got {h!r}.")
    s = System(static)
    n = static.n
    params = s.params.copy()
    params[P_MU] = params[P_MUW] = _NO_SLIP
    vel = np.zeros((n, 3))

    def force(dq: np.ndarray) -> np.ndarray:
        out = s.kernel.frictional_forces(s.pos + dq[:, :2], vel, dq, s.radii, s.masses, s.pairs, s.springs,
                                         s.wall_springs, params, s.near_wall)
        return out[0]

    colour, adj = _distance2_colours(n, s.pairs)
    row_disk = np.repeat(np.arange(n), np.diff(adj.indptr))  # (disk, neighbour or itself) entries of adj
    rows, cols, vals = [], [], []
    for c in range(int(colour.max()) + 1):
        sel = colour[adj.indices] == c
        owner = np.full(n, -1, dtype=np.int64)
        owner[row_disk[sel]] = adj.indices[sel]  # the one disk of colour c each disk answers to
        moved = colour == c
        hit = np.flatnonzero(owner >= 0)
        for k in range(3):
            dq = np.zeros((n, 3))
            dq[moved, k] = h
            col = -(force(dq) - force(-dq)) / (2.0 * h)
            for r in range(3):
                rows.append(3 * hit + r)
                cols.append(3 * owner[hit] + k)
                vals.append(col[hit, r])
    K = sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(3 * n, 3 * n))
    K.eliminate_zeros()
    return K


def _dof_masses(static: Packing) -> np.ndarray:
    """The inertia of each degree of freedom (dof N,): m, m per disk, and m / 2 for the arc s = r theta
    with friction (I / r^2 of a uniform disk), the masses FIRE's kick divides by."""
    m = static.masses
    if not static.law.frictional:
        return np.repeat(m, 2)
    return np.column_stack([m, m, 0.5 * m]).ravel()


def linear_operator(static: Packing, metric: str = "mass") -> tuple[sp.csr_matrix, np.ndarray]:
    """The operator A of the floor's linear model at the ``static`` state and the mask of its dofs (2N
    frictionless, 3N frictional): the Hessian (frictionless) or the sticking stiffness
    (:func:`sticking_stiffness`) on the rigid network (rattlers removed), mass-scaled M^-1/2 H M^-1/2
    for ``metric='mass'`` (units K_n / m), H itself for 'identity' (units K_n)."""
    if metric not in METRICS:
        raise InputError(f"unknown metric {metric!r}; choose one of {', '.join(METRICS)}.")
    if static.law.frictional:
        H, ratt, dof = sticking_stiffness(static), rattlers(static), 3
    else:
        (H, ratt), dof = elastic_hessian(System(static, "numpy")), 2
    live = np.repeat(~ratt, dof)
    H = H.tocsr()[live][:, live]
    if metric == "mass":
        scale = sp.diags(1.0 / np.sqrt(_dof_masses(static)[live]))
        H = scale @ H @ scale
    return H.tocsr(), live


def krylov_floor(start: Packing, static: Packing, tol: float = DEFAULT_TOL, *, metric: str = "mass",
                 max_steps: int | None = None) -> KrylovFloor:
    """The floor of force evaluations from ``start`` to ``static`` (the static state it relaxed to) on the
    linear model of the module docstring, for the stopping rule max |F| / fbar <= ``tol`` (fbar:
    ``static``'s mean contact force). ``metric``: 'mass' (methods scaled by M^-1) or 'identity' (checked
    by :func:`linear_operator`). Frictional: F_0 is the kernel's force at ``start``."""
    if start.n != static.n or not np.array_equal(start.radii, static.radii):
        raise InputError("start and static must be the same disks (the same number and radii): pass a "
                         "packing and the static state it relaxed to.")
    if start.law != static.law:
        raise InputError("start and static must have the same contact law: pass a packing and the static "
                         "state it relaxed to.")
    if not (isinstance(tol, (int, float)) and math.isfinite(tol) and tol > 0):
        raise InputError(f"tol must be a positive finite number, got {tol!r}.")
    frictional = static.law.frictional
    A, live = linear_operator(static, metric)
    _, stats = System(static, "numpy").forces()
    fbar = stats.normal_force_sum / stats.n_contacts if stats.n_contacts else 0.0
    dof = 3 if frictional else 2
    n_live = int(live.sum()) // dof
    per_disk = 2 if frictional else 1  # the rule bounds |F| (and |tau| / r) of each live disk by tol fbar
    m = _dof_masses(static)[live]
    if frictional:
        f0 = System(start, "numpy").forces()[0].ravel()[live]
        b = f0 / np.sqrt(m) if metric == "mass" else f0
    else:
        dx = static.boundary.displacement(start.positions - static.positions).ravel()[live]
        # b = M^-1/2 F_0 with F_0 = -H dx = -M^1/2 A M^1/2 dx: b = -A (M^1/2 dx); identity: F_0 = -H dx.
        b = -(A @ (np.sqrt(m) * dx)) if metric == "mass" else -(A @ dx)
    if metric == "mass":
        target = tol * fbar * math.sqrt(per_disk * n_live / float(m.min())) if n_live else 0.0
    else:
        target = tol * fbar * math.sqrt(per_disk * n_live)
    res = minimal_residuals(A, b, target, max_steps, symmetric=not frictional)
    reached = res[-1] <= target
    return KrylovFloor(len(res) - 1 if reached else None, res, target, n_live, metric, float(tol))
