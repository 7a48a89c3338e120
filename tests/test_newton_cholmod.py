"""The Newton step by CHOLMOD (optional extra ``jamkit[cholmod]``, the ``sksparse_minimal`` wheel) and by
SuperLU: the same step to round-off, the same stopping rule met, and SuperLU whenever CHOLMOD is absent
or its factorisation is not a Cholesky one (a Hessian that is not positive definite)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import scipy.sparse as sp
from scipy.sparse.linalg import spsolve

import jamkit
from jamkit import constants as C
from jamkit import newton, scenarios
from jamkit.newton import _hessian, newton_direction, newton_finish
from jamkit.protocols import scale_container
from jamkit.relax.criterion import force_floor, residual, stop_reason
from jamkit.system import System

pytest.importorskip("sksparse_minimal", reason="the CHOLMOD path needs jamkit[cholmod] (in jamkit[test])")

#: Shrunk static packings: circle wall (two seeds, stored and Morton disk order) and a periodic box.
PACKINGS = [
    dict(n=300, seed=1, boundary="circle", reorder=False),
    dict(n=300, seed=2, boundary="circle", reorder=True),
    dict(n=256, seed=3, boundary="periodic", reorder=False),
]


def _shrunk(n: int, seed: int, boundary: str):
    return scale_container(scenarios.dense(n, 0.86, seed, boundary=boundary), 0.999)


def _hessian_and_force(case):
    p = _shrunk(case["n"], case["seed"], case["boundary"])
    s = System(p.at_rest(), reorder=case["reorder"])
    force, _ = s.forces()
    return _hessian(s, p.law.kn, s.boundary.wall_law(p.law).kn), force


def _refuse(name):
    def refuse(*args):
        raise AssertionError(f"{name} was asked")
    return refuse


@pytest.mark.parametrize("case", PACKINGS, ids=lambda c: f"{c['boundary']}-seed{c['seed']}")
def test_cholmod_gives_superlus_step_to_round_off(monkeypatch, case):
    """The CHOLMOD path itself (SuperLU and the general solver refused) and the SuperLU path itself
    (CHOLMOD hidden) give the same step: relative 1e-10 of its largest component, the bound the
    SuperLU-vs-general test of test_newton_direction.py uses, fixed before looking (both solves reach
    residuals ~1e-15; the Hessians' condition numbers near 1e5 allow ~1e-11 between two exact solves)."""
    H, force = _hessian_and_force(case)
    with monkeypatch.context() as m:
        m.setattr(newton, "_superlu_step", _refuse("SuperLU"))
        m.setattr(newton, "spsolve", _refuse("the general solver"))
        chol = newton_direction(H, force)
    with monkeypatch.context() as m:
        m.setattr(newton, "_Cholmod", None)
        m.setattr(newton, "spsolve", _refuse("the general solver"))
        lu = newton_direction(H, force)
    assert np.max(np.abs(chol - lu)) <= 1e-10 * np.max(np.abs(lu))


@pytest.mark.parametrize("seed", [1, 3])
def test_near_equilibrium_cholmods_step_is_taken_and_is_superlus_off_the_soft_modes(seed):
    """A shrink relaxed by FIRE alone to max |F| / fbar <= 1e-5: the rotation in the wall is soft
    (curvature below CHOLMOD's shift), and the force's round-off component along it makes CHOLMOD's
    refined step fail the plain residual check (checked here, so that the case is the one meant). The
    step must still be taken (checked off the soft modes), and off them it must be SuperLU's to
    relative 1e-10 (the bound of the test above, fixed before looking); along them SuperLU's step
    holds a rigid rotation of round-off over ~1e-12, which is not compared."""
    p = _shrunk(300, seed, "circle")
    q, _ = jamkit.relax(p, tol=1e-5, newton=False)
    s = System(q)
    force, _ = s.forces()
    H, b = _hessian(s, q.law.kn, s.boundary.wall_law(q.law).kn), force.ravel()
    factor = newton._cholmod_factor(H)
    plain = factor.solve_A(b)
    for _ in range(C.NEWTON_REFINE_STEPS):
        plain = plain + factor.solve_A(b - H @ plain)
    assert not newton._solves(H, b, plain)
    chol = newton._cholmod_step(H, b)
    assert chol is not None
    sigma = C.NEWTON_CHOLMOD_SHIFT * H.diagonal().max()
    v = newton._soft_modes(factor, H, b - H @ plain, sigma)
    assert v.shape[1] >= 1
    lu = newton._superlu_step(H, b)
    off = lambda x: x - v @ (v.T @ x)  # noqa: E731
    assert np.max(np.abs(off(chol - lu))) <= 1e-10 * np.max(np.abs(off(lu)))


def test_without_cholmod_the_step_is_superlus(monkeypatch):
    """CHOLMOD absent (as after ``pip install jamkit`` without the extra): SuperLU is asked, once."""
    H, force = _hessian_and_force(PACKINGS[0])
    calls = []
    real = newton._superlu_step
    monkeypatch.setattr(newton, "_Cholmod", None)
    monkeypatch.setattr(newton, "_superlu_step", lambda *a: calls.append(1) or real(*a))
    dx = newton_direction(H, force)
    assert calls == [1]
    assert np.linalg.norm(H @ dx.ravel() - force.ravel()) <= 1e-8 * np.linalg.norm(force)


def test_a_hessian_that_is_not_positive_definite_goes_to_superlu(monkeypatch):
    """An indefinite H large enough for CHOLMOD's supernodal L L^T (the 2D grid Laplacian of 80 x 80
    nodes, eigenvalues in (0, 8), minus 0.05 I: some eigenvalues negative, none near zero). CHOLMOD
    refuses it; SuperLU must take the solve, and its step is the general solver's."""
    m = 80
    t = sp.diags([-np.ones(m - 1), 2 * np.ones(m), -np.ones(m - 1)], [-1, 0, 1])
    H = (sp.kron(t, sp.eye(m)) + sp.kron(sp.eye(m), t) - 0.05 * sp.eye(m * m)).tocsc()
    force = np.random.default_rng(0).standard_normal((m * m // 2, 2))
    assert newton._cholmod_step(H, force.ravel()) is None
    calls = []
    real = newton._superlu_step
    monkeypatch.setattr(newton, "_superlu_step", lambda *a: calls.append(1) or real(*a))
    monkeypatch.setattr(newton, "spsolve", _refuse("the general solver"))
    ref = spsolve(H, force.ravel()).reshape(-1, 2)
    dx = newton_direction(H, force)
    assert calls == [1]
    assert np.max(np.abs(dx - ref)) <= 1e-10 * np.max(np.abs(ref))


def test_a_wrong_step_from_cholmod_without_an_error_is_refused(monkeypatch):
    """CHOLMOD factors some indefinite matrices without an error and without pivoting (its L D L^T mode),
    where a tiny pivot gives a wrong step. Simulated by a factor whose solve returns a wrong vector: the
    residual check must refuse it, and the step that comes back is SuperLU's, H^-1 F exactly."""
    class WrongFactor:
        def __init__(self, a):
            pass

        def solve_A(self, b):
            return np.ones_like(b)

    H = sp.csc_matrix(np.diag([1.0, 2.0, 4.0, 8.0]))
    force = np.array([[3.0, 5.0], [2.0, 8.0]])
    monkeypatch.setattr(newton, "_Cholmod", WrongFactor)
    monkeypatch.setattr(newton, "spsolve", _refuse("the general solver"))
    assert np.allclose(newton_direction(H, force), [[3.0, 2.5], [0.5, 1.0]], rtol=0, atol=1e-12)


def test_jamkit_imports_and_solves_without_sksparse_minimal():
    """A fresh interpreter where ``import sksparse_minimal`` fails (as without the extra): jamkit.newton
    imports, has no CHOLMOD, and its step solves H dx = F by SuperLU."""
    code = (
        "import sys; sys.modules['sksparse_minimal'] = None\n"
        "import numpy as np, scipy.sparse as sp\n"
        "from jamkit import newton\n"
        "assert newton._Cholmod is None\n"
        "H = sp.csc_matrix(np.diag([1.0, 2.0, 3.0, 4.0])); F = np.ones((2, 2))\n"
        "assert np.allclose(newton.newton_direction(H, F).ravel(), [1, 1 / 2, 1 / 3, 1 / 4])\n"
    )
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120,
                         env=dict(os.environ, PYTHONPATH=str(Path(__file__).resolve().parents[1])))
    assert run.returncode == 0, run.stderr[-2000:]


@pytest.mark.parametrize("solver", ["cholmod", "superlu"])
def test_the_newton_finish_meets_the_stopping_rule_with_either_solver(monkeypatch, solver):
    """A 0.1 % shrink (N = 500, seed 2) relaxed by FIRE alone to max |F| / fbar <= 1e-4 (where the
    issue's measurements start Newton), then finished by Newton to 1e-6 with one solver: it stops on
    the rule ('converged'), and the packing it leaves meets max |F| / fbar <= 1e-6 as the NumPy kernel
    evaluates it. (Seed 1's finish from 1e-4 is given back after one step with either solver: its
    contact set still changes there, a matter of the trigger, not of the solve.)"""
    p = _shrunk(500, 2, "circle")
    q, rep = jamkit.relax(p, tol=1e-4, newton=False)
    assert rep.converged
    if solver == "superlu":
        monkeypatch.setattr(newton, "_Cholmod", None)
    else:
        monkeypatch.setattr(newton, "_superlu_step", _refuse("SuperLU"))
    s = System(q)
    floor = force_floor(q)
    out = newton_finish(s, lambda max_f2, st: stop_reason(residual(max_f2, st), 1e-6, floor))
    assert out.reason == "converged" and out.iterations >= 1
    force, stats = System(s.to_packing(at_rest=True), "numpy").forces()
    ratio = np.sqrt(np.max(np.sum(force**2, axis=1))) / (stats.normal_force_sum / stats.n_contacts)
    assert ratio <= 1e-6
