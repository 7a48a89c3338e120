"""CHOLMOD's Newton step for ``newton_factor.py`` (not part of jamkit: see benchmarks/README.md, issue 27).

The optional ``sksparse_minimal`` wheel (CHOLMOD and METIS bundled) factors the packing Hessian about
twice as fast as SuperLU here, but in a long pytest process that used it for jamkit's Newton finish the
process aborted ("free(): invalid size", "Fatal Python error: Aborted") in 5 of 5 multi-file runs, and in
none without it, and valgrind shows invalid writes inside the wheel's constructor on a plain SPD matrix;
so the step is measured here, in a benchmark's own short process, and jamkit's Newton finish keeps
SuperLU. What the step does:

- near equilibrium the rigid rotation in the wall has a curvature of about -1e-12 K_n (below the
  NEWTON_SHIFT in H), which a Cholesky refuses: factor H + sigma I, sigma = SHIFT max(diag H), and refine
  REFINE times to H's own step (each refinement gains ~sigma / lambda_min);
- check the residual |H dx - F| <= NEWTON_SOLVE_RESIDUAL |F| and, where that fails, off H's soft modes
  (curvature |mu| <= sigma, found by two steps of subspace iteration with the factor and Rayleigh-Ritz),
  removing the step's round-off component along them (a rigid motion that moves no contact);
- otherwise (CHOLMOD refuses H, or the check fails) the caller takes SuperLU's step.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from jamkit import constants as C
from jamkit import newton

try:
    from sksparse_minimal import SparseCholesky
except ImportError:  # the benchmark says so and compares nothing
    SparseCholesky = None

SHIFT = 1e-9  # sigma / max(diag H): ~6e-9 K_n, far below the soft modes (~P* K_n), above |curvature| of the rotation
REFINE = 4  # refinement steps (each one solve with the factor)
SOFT_MODES = 3  # at most a rotation and two translations in 2D


def factor(H):
    """CHOLMOD's factor of H + sigma I; raises ValueError where CHOLMOD refuses the matrix."""
    sigma = SHIFT * float(np.max(H.diagonal(), initial=0.0))
    a = sp.csc_matrix(H + sigma * sp.eye(H.shape[0], format="csc"))
    a.sort_indices()
    return SparseCholesky(sp.csc_matrix((a.data, a.indices.astype(np.int32), a.indptr.astype(np.int32)),
                                        shape=H.shape))


def _soft_modes(fac, H, r: np.ndarray, sigma: float) -> np.ndarray:
    block = np.column_stack([r, np.random.default_rng(0).standard_normal((r.size, SOFT_MODES - 1))])
    for _ in range(2):
        block = np.column_stack([fac.solve_A(np.ascontiguousarray(col)) for col in block.T])
        block, _ = np.linalg.qr(block)
    theta, w = np.linalg.eigh(block.T @ (H @ block))
    return block @ w[:, np.abs(theta) <= sigma]


def step(H, b: np.ndarray) -> np.ndarray | None:
    """dx with H dx = b (see the module docstring), or None: take SuperLU's."""
    try:
        fac = factor(H)
    except ValueError:  # "Matrix is not positive definite!"
        return None
    dx = fac.solve_A(b)
    bnorm = float(np.linalg.norm(b))
    for _ in range(REFINE):
        r = b - H @ dx
        if not np.linalg.norm(r) > 1e-14 * bnorm:
            break
        dx = dx + fac.solve_A(r)
    r = b - H @ dx
    if np.linalg.norm(r) <= C.NEWTON_SOLVE_RESIDUAL * bnorm:
        return dx
    if not np.all(np.isfinite(r)):
        return None
    v = _soft_modes(fac, H, r, SHIFT * float(np.max(H.diagonal(), initial=0.0)))
    if not v.shape[1]:
        return None
    dx = dx - v @ (v.T @ dx)
    r = b - H @ dx
    r = r - v @ (v.T @ r)
    return dx if np.linalg.norm(r) <= C.NEWTON_SOLVE_RESIDUAL * bnorm else None


def direction(H, force: np.ndarray) -> np.ndarray:
    """jamkit.newton.newton_direction with CHOLMOD's step first (the same signature)."""
    dx = step(H, force.ravel())
    return newton_direction_superlu(H, force) if dx is None else dx.reshape(-1, 2)


newton_direction_superlu = newton.newton_direction  # jamkit's own: SuperLU, then the general solver
