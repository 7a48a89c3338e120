"""The Newton step's linear solve (jamkit.newton.newton_direction): the symmetric-mode factorisation
gives the step of a general solver, and falls back to it where diagonal pivoting breaks down."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp
from scipy.sparse.linalg import spsolve

from jamkit import newton, scenarios
from jamkit.newton import _hessian, newton_direction
from jamkit.protocols import scale_container
from jamkit.system import System


@pytest.mark.parametrize("reorder", [False, True])
def test_the_step_on_a_packing_hessian_is_the_general_solvers(monkeypatch, reorder):
    """On the Hessian of a shrunk static packing (wall contacts, rattler rows), its disks in stored or
    in Morton order, the symmetric-mode path itself (the general solver is not called) gives the step
    of SciPy's general solver to the round-off of the solve: relative 1e-10, many orders above the
    ~1e-15 residuals of both and far below any step that matters to the backtracking."""
    p = scale_container(scenarios.dense(300, 0.86, 1), 0.999)
    s = System(p.at_rest(), reorder=reorder)
    force, _ = s.forces()
    H = _hessian(s, p.law.kn, s.boundary.wall_law(p.law).kn)
    ref = spsolve(H.tocsc(), force.ravel()).reshape(-1, 2)

    def no_fallback(*args):
        raise AssertionError("the symmetric-mode step was refused; the general solver was asked")

    monkeypatch.setattr(newton, "spsolve", no_fallback)
    ours = newton_direction(H, force)
    assert np.max(np.abs(ours - ref)) <= 1e-10 * np.max(np.abs(ref))


def test_a_tiny_diagonal_pivot_falls_back_to_partial_pivoting():
    """H = [[e, 1], [1, e]] with e = 1e-20 (indefinite): pivoting on the diagonal divides by e and loses
    the answer to cancellation (residual of order one, measured), the exact step is
    dx = (F_2 - e F_1, F_1 - e F_2) / (1 - e^2), and the residual check must hand it to the general
    solver, which pivots off the diagonal."""
    e = 1e-20
    H = sp.csc_matrix(np.array([[e, 1.0, 0.0, 0.0], [1.0, e, 0.0, 0.0], [0.0, 0.0, 2.0, 0.0],
                                [0.0, 0.0, 0.0, 4.0]]))
    force = np.array([[3.0, 5.0], [2.0, 8.0]])
    assert np.allclose(newton_direction(H, force), [[5.0, 3.0], [1.0, 2.0]], rtol=0, atol=1e-12)
