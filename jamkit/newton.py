"""Newton finish for frictionless relaxations: the last decades of residual where FIRE crawls.

Near jamming (P* -> 0) the softest modes of a packing have stiffness ~ P*, so FIRE, whose step is set
by the stiffest mode, needs ~ (omega_max / omega_min) steps per decade and takes 10^5 steps or more. The
elastic energy E = sum_c K_n u_c^2 / 2 (Eq. 1; walls included) is smooth while the contact set stays
the same, and its Hessian is sparse, so Newton's method converges quadratically from a state FIRE has
brought close. Per contact c between i and j (unit normal n from i to j, centre distance d, overlap u):

.. math:: K_c = K_n\\, n n^T - \\frac{K_n u}{d}\\,(I - n n^T),\\qquad
          H_{ii} \\mathrel{+}= K_c,\\; H_{jj} \\mathrel{+}= K_c,\\; H_{ij} = H_{ji} \\mathrel{-}= K_c,

and per wall contact (outward normal w, centre radius rho): :math:`K_n w w^T + (K_n u / \\rho)(I - w w^T)`.
The step solves (H + s I) dx = F by sparse LU, with a tiny shift s (NEWTON_SHIFT K_n) that leaves the
exact zero modes (translations of the box, rotation in the wall) unexcited, since F has no component
along them. Rattlers (fewer than 3 contacts, removed iteratively) are not part of the rigid network: they
take the gradient step dx = F / K_n, which removes a single-contact rattler's overlap exactly. A
backtracking line search on the energy (or on the largest force, whose round-off is smaller near the
minimum) keeps every accepted step downhill. Units: forces K_n d_S, lengths d_S.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from . import constants as C

if TYPE_CHECKING:  # scipy.sparse (0.2 s to import) is imported where a Hessian is built or solved
    import scipy.sparse as sp

#: scikit-sparse's cholmod (the optional extra jamkit[cholmod]) once :func:`_cholmod_module` has tried it, None
#: where it does not import; ... until then (it imports scipy.sparse: 0.2 s that ``import jamkit`` need not pay).
_cholmod = ...


def _cholmod_module():
    """scikit-sparse's cholmod module, or None where it is not installed (imported on first use)."""
    global _cholmod
    if _cholmod is ...:
        try:
            from sksparse import cholmod as found
        except ImportError:
            found = None
        _cholmod = found
    return _cholmod


__all__ = ["elastic_hessian", "newton_finish", "newton_direction", "cholmod_available", "NewtonOutcome"]


class NewtonOutcome(NamedTuple):
    """What a Newton finish ends with: ``reason`` (the criterion's stop reason, or None when the attempt
    failed and the system was restored), ``iterations`` taken, and the ``force`` (N, 2) and ``stats``
    (:class:`~jamkit.kernels.KernelStats`) of the state it leaves."""

    reason: str | None
    iterations: int
    force: np.ndarray
    stats: tuple


def _contact_terms(s):
    """Contacts (u > 0) of the system's pair list: (i, j, n (M, 2), u, d) and wall (k, w (K, 2), u, rho)."""
    i, j = s.pairs[:, 0], s.pairs[:, 1]
    dvec = s.boundary.displacement(s.pos[j] - s.pos[i])
    d = np.hypot(dvec[:, 0], dvec[:, 1])
    u = s.radii[i] + s.radii[j] - d
    c = u > 0
    pair = (i[c], j[c], dvec[c] / d[c, None], u[c], d[c])
    w = s.boundary.wall_contacts(s.pos, s.radii)
    return pair, (w.index, w.normal, w.overlap, w.centre_distance)


def _rattlers(n: int, i: np.ndarray, j: np.ndarray, kw: np.ndarray) -> np.ndarray:
    """Disks with fewer than 3 contacts among non-rattlers (walls count), by iterative removal."""
    wall = np.bincount(kw, minlength=n)
    alive = np.ones(n, bool)
    while True:
        keep = alive[i] & alive[j]
        count = wall + np.bincount(i[keep], minlength=n) + np.bincount(j[keep], minlength=n)
        new = alive & (count >= 3)
        if np.array_equal(new, alive):
            return ~alive
        alive = new


def _hessian(s, kn: float, knw: float):
    """Sparse (2N, 2N) Hessian of the elastic energy with rattler rows replaced by K_n I; and the mask."""
    n = s.pos.shape[0]
    (i, j, nv, u, d), (kw, w, uw, rho) = _contact_terms(s)
    ratt = _rattlers(n, i, j, kw)
    live = ~(ratt[i] | ratt[j])
    rows, cols, vals = [], [], []

    def block(a, b, m):  # add the (M, 2, 2) blocks m at disk rows a, disk cols b
        for p in range(2):
            for q in range(2):
                rows.append(2 * a + p)
                cols.append(2 * b + q)
                vals.append(m[:, p, q])

    eye = np.eye(2)[None]
    nn = nv[:, :, None] * nv[:, None, :]
    kc = kn * nn - (kn * u / d)[:, None, None] * (eye - nn)
    block(i, i, kc * ~ratt[i][:, None, None])  # a rattler's contact still stiffens its live neighbour
    block(j, j, kc * ~ratt[j][:, None, None])
    block(i[live], j[live], -kc[live])
    block(j[live], i[live], -kc[live])
    if kw.size:
        ww = w[:, :, None] * w[:, None, :]
        block(kw, kw, (knw * ww + (knw * uw / rho)[:, None, None] * (eye - ww)) * ~ratt[kw][:, None, None])
    r = np.flatnonzero(ratt)
    diag = np.full(2 * n, kn * C.NEWTON_SHIFT)
    diag[2 * r] = diag[2 * r + 1] = kn
    rows.append(np.arange(2 * n))
    cols.append(np.arange(2 * n))
    vals.append(diag)
    import scipy.sparse as sp

    H = sp.csc_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(2 * n, 2 * n))
    return H


def elastic_hessian(s) -> tuple[sp.csc_matrix, np.ndarray]:
    """The Hessian of the elastic energy of the frictionless System ``s`` at its positions (sparse CSC
    (2N, 2N), the blocks K_c of the module docstring; rattler rows and columns replaced by K_n I) and the
    rattler mask (N,): disks with fewer than 3 contacts among non-rattlers, walls counted, removed
    iteratively. Units K_n (force per length)."""
    (i, j, _, _, _), (kw, _, _, _) = _contact_terms(s)
    law = s.packing.law
    return _hessian(s, law.kn, s.boundary.wall_law(law).kn), _rattlers(s.pos.shape[0], i, j, kw)


def _scrambled_dofs(n_dof: int) -> np.ndarray:
    """A fixed pseudo-random relabelling of the disks, as an index array over the dofs (each disk's x
    and y stay adjacent): dofs[k] is the original dof at position k. Why: SuperLU's minimum-degree
    ordering takes far longer on disks numbered in space order (a lattice, a Morton-ordered System) than
    on randomly numbered ones, for the same fill: 25 s against 1.8 s to factor the Hessian of N = 10^5
    disks (benchmarks/reorder.py). Relabelled, it takes 1.7-2.4 s whatever order the disks came in."""
    perm = np.random.default_rng(0).permutation(n_dof // 2)
    return np.column_stack([2 * perm, 2 * perm + 1]).ravel()


def spsolve(H, b: np.ndarray) -> np.ndarray:
    """scipy's general sparse solve of H x = b (imported on first use, as scipy.sparse is)."""
    from scipy.sparse.linalg import spsolve as solve

    return solve(H, b)


def _symmetric_lu(H):
    """SuperLU of the symmetric (2N, 2N) CSC matrix ``H`` in symmetric mode: minimum degree on H + H^T,
    pivots on the diagonal (no stability threshold; :func:`newton_direction` checks the residual)."""
    from scipy.sparse.linalg import splu

    return splu(H, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0, options={"SymmetricMode": True})


def cholmod_available() -> bool:
    """True when CHOLMOD (scikit-sparse, ``pip install jamkit[cholmod]``) imports."""
    return _cholmod_module() is not None


def _cholmod_factor(H):
    """CHOLMOD's factor of H + sigma I, sigma = NEWTON_CHOLMOD_SHIFT max(diag H) (units K_n); raises
    CholmodError where CHOLMOD refuses the matrix (not positive definite even so)."""
    import scipy.sparse as sp

    sigma = C.NEWTON_CHOLMOD_SHIFT * float(np.max(H.diagonal(), initial=0.0))
    return _cholmod_module().cholesky(sp.csc_matrix(H), beta=sigma), sigma


def _soft_modes(fac, H, r: np.ndarray, sigma: float) -> np.ndarray:
    """Orthonormal columns (2N, m <= 3) spanning H's modes of curvature |mu| <= sigma (the rotation in the
    wall, the box's translations) seen from the residual ``r``: two steps of subspace iteration with the
    factor, then Rayleigh-Ritz."""
    block = np.column_stack([r, np.random.default_rng(0).standard_normal((r.size, 2))])
    for _ in range(2):
        block, _ = np.linalg.qr(fac.solve_A(block))
    theta, w = np.linalg.eigh(block.T @ (H @ block))
    return block @ w[:, np.abs(theta) <= sigma]


def _cholmod_step(H, b: np.ndarray) -> np.ndarray | None:
    """dx (2N,) with H dx = b by CHOLMOD, or None where SuperLU must take the step.

    Near equilibrium H is not positive definite: the rigid rotation in the wall has a curvature of about
    -3.5e-12 K_n (N = 2000, max |F| / fbar = 1e-4; benchmarks/README.md), below the NEWTON_SHIFT in H,
    and a plain Cholesky is refused. So factor H + sigma I, refine NEWTON_REFINE_STEPS times to H's own
    step (each refinement gains ~sigma / lambda_min), and accept where |H dx - b| <=
    NEWTON_SOLVE_RESIDUAL |b|, or that off H's soft modes (curvature |mu| <= sigma), the step's round-off
    component along them removed (a rigid motion: it moves no contact). None where CHOLMOD refuses H or
    the check fails."""
    try:
        fac, sigma = _cholmod_factor(H)
    except _cholmod_module().CholmodError:
        return None
    dx = fac.solve_A(b)
    bnorm = float(np.linalg.norm(b))
    for _ in range(C.NEWTON_REFINE_STEPS):
        r = b - H @ dx
        if not np.linalg.norm(r) > 1e-14 * bnorm:
            break
        dx = dx + fac.solve_A(r)
    r = b - H @ dx
    if np.linalg.norm(r) <= C.NEWTON_SOLVE_RESIDUAL * bnorm:
        return dx
    if not np.all(np.isfinite(r)):
        return None
    v = _soft_modes(fac, H, r, sigma)
    dx = dx - v @ (v.T @ dx)
    r = b - H @ dx
    r = r - v @ (v.T @ r)
    return dx if v.shape[1] and np.linalg.norm(r) <= C.NEWTON_SOLVE_RESIDUAL * bnorm else None


def _superlu_step(H, b: np.ndarray) -> np.ndarray:
    """dx (2N,) with H dx = b by SuperLU in symmetric mode on the relabelled H (:func:`_scrambled_dofs`),
    or by the general solver (partial pivoting) where that fails or misses NEWTON_SOLVE_RESIDUAL |b|."""
    d = _scrambled_dofs(b.size)
    try:
        dx = np.empty_like(b)
        dx[d] = _symmetric_lu(H[d][:, d].tocsc()).solve(b[d])
    except RuntimeError:  # "Factor is exactly singular"
        dx = None
    if dx is None or not np.linalg.norm(H @ dx - b) <= C.NEWTON_SOLVE_RESIDUAL * np.linalg.norm(b):
        dx = spsolve(H, b)  # (the comparison is False for a non-finite step too)
    return dx


def newton_direction(H, force: np.ndarray) -> np.ndarray:
    """The Newton step dx (N, 2) solving H dx = F for the symmetric Hessian ``H`` (2N, 2N, CSC).

    With NEWTON_FACTOR = 'cholmod' and CHOLMOD installed (:func:`cholmod_available`), CHOLMOD's step
    (:func:`_cholmod_step`) where it is accepted; otherwise, and by default (NEWTON_FACTOR = 'superlu'):
    SuperLU in symmetric mode (minimum degree on H + H^T, pivots taken on the diagonal) factors the
    Hessian 1.6-1.9x faster than its general COLAMD path at N = 2000-20000, to the same residual
    (~1e-15); it factors P H P^T, the disks relabelled by :func:`_scrambled_dofs`, which the minimum
    degree orders fast whatever the disks' order. Diagonal pivots have no stability threshold: a tiny
    pivot of an indefinite H can grow the error without bound, so the step is checked by its residual
    (one product with H) and where that exceeds NEWTON_SOLVE_RESIDUAL |F|, or the factorisation fails,
    the general solver (partial pivoting) gives the step instead."""
    b = force.ravel()
    dx = _cholmod_step(H, b) if (C.NEWTON_FACTOR == "cholmod" and _cholmod_module() is not None) else None
    return (_superlu_step(H, b) if dx is None else dx).reshape(-1, 2)


def newton_finish(s, criterion, max_iter: int = C.NEWTON_MAX_ITER):
    """Newton iterations on the frictionless system ``s`` (velocities zeroed) until
    ``criterion(max |F|^2, stats)`` returns a reason or the attempt fails.

    ``criterion`` is the relaxation's own stopping rule, so the finish stops exactly where FIRE would. A
    step is accepted when it lowers the largest force (backtracking from the full Newton step). An
    attempt fails when no backtracked step helps, a step is not downhill, the first step had to be
    backtracked below NEWTON_FIRST_STEP, NEWTON_STALL accepted steps in a row fail to halve the largest
    force, or ``max_iter`` iterations pass
    (the contact set is still changing: Newton's model of the energy is not yet valid); ``s`` is then
    restored to where the attempt began, so that a failed attempt costs FIRE nothing.
    Returns a :class:`NewtonOutcome`."""
    kn = s.packing.law.kn
    knw = s.boundary.wall_law(s.packing.law).kn
    start = (s.pos.copy(), s.vel.copy(), s.disp.copy(), s.list_state())
    s.vel[:] = 0.0
    force, stats = s.forces()
    it, stalled = 0, 0
    for it in range(1, max_iter + 1):
        dx = newton_direction(_hessian(s, kn, knw), force)
        if not (np.all(np.isfinite(dx)) and float(np.vdot(force, dx)) > 0):
            break  # not a descent direction
        f0 = float(np.max(np.sum(force**2, axis=1)))
        x0 = s.pos.copy()
        alpha, accepted = 1.0, False
        for _ in range(C.NEWTON_BACKTRACKS):
            s.pos[:] = x0 + alpha * dx
            new_force, _ = s.forces()
            if float(np.max(np.sum(new_force**2, axis=1))) < f0:
                accepted = True
                break
            alpha *= 0.5
        if not accepted or (it == 1 and alpha < C.NEWTON_FIRST_STEP):
            break  # no step helps, or the first already lies far outside Newton's model
        s.disp += alpha * dx
        s.maybe_rebuild(float(np.max(np.sum(s.disp**2, axis=1))))
        force, stats = s.forces()
        max_f2 = float(np.max(np.sum(force**2, axis=1)))
        why = criterion(max_f2, stats)
        if why:
            return NewtonOutcome(why, it, force, stats)
        # Newton's model holds where the largest force falls fast; NEWTON_STALL iterations in a row that
        # do not halve it mean the contact set is still changing under the steps: give the state back.
        stalled = stalled + 1 if max_f2 > 0.25 * f0 else 0
        if stalled >= C.NEWTON_STALL:
            break
    pos, vel, disp, listed = start
    s.pos[:], s.vel[:], s.disp[:] = pos, vel, disp
    s.restore_list(listed)
    force, stats = s.forces()
    return NewtonOutcome(None, it, force, stats)
