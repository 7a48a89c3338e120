"""The Newton step by CHOLMOD (NEWTON_FACTOR = 'cholmod', the optional extra ``jamkit[cholmod]``:
scikit-sparse on the system's SuiteSparse) and by SuperLU: the same step to round-off, SuperLU whenever
CHOLMOD is absent or refuses the matrix, and relaxed results that meet the stopping rule either way."""

from __future__ import annotations

import importlib

import numpy as np
import pytest
import scipy.sparse as sp
from scipy.sparse.linalg import spsolve

import jamkit
from jamkit import constants as C
from jamkit import newton, scenarios
from jamkit.newton import _hessian, newton_direction
from jamkit.protocols import scale_container
from jamkit.relax import Fire
from jamkit.system import System

fire_module = importlib.import_module("jamkit.relax.fire")
needs_cholmod = pytest.mark.skipif(not newton.cholmod_available(),
                                   reason="the CHOLMOD path needs jamkit[cholmod] (scikit-sparse)")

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


def _counting(monkeypatch, name):
    """Count the calls of newton.<name> (still calling it)."""
    calls, real = [], getattr(newton, name)
    monkeypatch.setattr(newton, name, lambda *a: calls.append(1) or real(*a))
    return calls


@needs_cholmod
@pytest.mark.parametrize("case", PACKINGS, ids=lambda c: f"{c['boundary']}-seed{c['seed']}")
def test_cholmod_gives_superlus_step_to_round_off(monkeypatch, case):
    """The CHOLMOD path itself (SuperLU and the general solver refused) and the default SuperLU path give
    the same step: relative 1e-10 of its largest component, the bound test_newton_direction.py holds
    SuperLU to against the general solver, fixed before looking. Planted: no refinement of the shifted
    factor's step (NEWTON_REFINE_STEPS = 0: an error ~ sigma / lambda_min ~ 1e-6); failed here."""
    H, force = _hessian_and_force(case)
    lu = newton_direction(H, force)  # the default: SuperLU
    monkeypatch.setattr(C, "NEWTON_FACTOR", "cholmod")
    monkeypatch.setattr(newton, "_superlu_step", _refuse("SuperLU"))
    monkeypatch.setattr(newton, "spsolve", _refuse("the general solver"))
    chol = newton_direction(H, force)
    assert np.max(np.abs(chol - lu)) <= 1e-10 * np.max(np.abs(lu))


@needs_cholmod
def test_near_equilibrium_cholmods_step_is_taken_and_is_superlus_off_the_soft_modes():
    """A shrink relaxed by FIRE alone to max |F| / fbar <= 1e-5: the rotation in the wall is softer than
    CHOLMOD's shift, so the refined step fails the plain residual check (checked here: the case is the
    one meant). It must still be taken, checked off the soft modes, and off them be SuperLU's to relative
    1e-10 (the bound above); along them SuperLU's step holds a rigid rotation of round-off, not compared."""
    q, _ = jamkit.relax(_shrunk(300, 1, "circle"), Fire(newton=False), tol=1e-5)
    s = System(q)
    force, _ = s.forces()
    H, b = _hessian(s, q.law.kn, s.boundary.wall_law(q.law).kn), force.ravel()
    fac, sigma = newton._cholmod_factor(H)
    plain = fac.solve_A(b)
    for _ in range(C.NEWTON_REFINE_STEPS):
        plain = plain + fac.solve_A(b - H @ plain)
    assert not np.linalg.norm(H @ plain - b) <= C.NEWTON_SOLVE_RESIDUAL * np.linalg.norm(b)
    chol = newton._cholmod_step(H, b)
    assert chol is not None
    v = newton._soft_modes(fac, H, b - H @ plain, sigma)
    assert v.shape[1] >= 1
    lu = newton._superlu_step(H, b)

    def off(x):
        return x - v @ (v.T @ x)

    assert np.max(np.abs(off(chol - lu))) <= 1e-10 * np.max(np.abs(off(lu)))


def test_without_cholmod_the_step_is_superlus(monkeypatch):
    """NEWTON_FACTOR = 'cholmod' but CHOLMOD absent (simulated: as after ``pip install jamkit`` without the
    extra): SuperLU is asked, once, and its step solves H dx = F. Planted: the absence not checked
    (``and _cholmod is not None`` dropped: an AttributeError); failed here."""
    H, force = _hessian_and_force(PACKINGS[0])
    monkeypatch.setattr(C, "NEWTON_FACTOR", "cholmod")
    monkeypatch.setattr(newton, "_cholmod", None)
    calls = _counting(monkeypatch, "_superlu_step")
    dx = newton_direction(H, force)
    assert calls == [1] and not newton.cholmod_available()
    assert np.linalg.norm(H @ dx.ravel() - force.ravel()) <= 1e-8 * np.linalg.norm(force)


@needs_cholmod
def test_a_hessian_that_cholmod_refuses_goes_to_superlu(monkeypatch):
    """An indefinite H (the 2D grid Laplacian of 80 x 80 nodes, eigenvalues in (0, 8), minus 0.05 I: some
    eigenvalues negative, none near zero). CHOLMOD refuses it even shifted; SuperLU takes the solve, and
    its step is the general solver's. Planted: CHOLMOD's refusal not caught; failed here."""
    m = 80
    t = sp.diags([-np.ones(m - 1), 2 * np.ones(m), -np.ones(m - 1)], [-1, 0, 1])
    H = (sp.kron(t, sp.eye(m)) + sp.kron(sp.eye(m), t) - 0.05 * sp.eye(m * m)).tocsc()
    force = np.random.default_rng(0).standard_normal((m * m // 2, 2))
    assert newton._cholmod_step(H, force.ravel()) is None
    monkeypatch.setattr(C, "NEWTON_FACTOR", "cholmod")
    calls = _counting(monkeypatch, "_superlu_step")
    ref = spsolve(H, force.ravel()).reshape(-1, 2)
    dx = newton_direction(H, force)
    assert calls == [1]
    assert np.max(np.abs(dx - ref)) <= 1e-10 * np.max(np.abs(ref))


@pytest.mark.parametrize("factor", ["superlu", "cholmod"])
@pytest.mark.parametrize("trigger", ["schedule", "settled"])
def test_relaxed_results_meet_the_stopping_rule_with_either_factor(monkeypatch, factor, trigger):
    """A 0.5 % shrink finished by Newton (the schedule's first attempt brought to step 40 below a ratio of
    0.5; the settled trigger as it is) meets the stopping rule max |F| <= tol fbar with either factor,
    and CHOLMOD's own step is taken where it is asked for (in some iterations: in those of a failing
    attempt, where the contact set still changes, its check may refuse it and SuperLU steps in) and
    never asked otherwise."""
    if factor == "cholmod" and not newton.cholmod_available():
        pytest.skip("the CHOLMOD path needs jamkit[cholmod] (scikit-sparse)")
    monkeypatch.setattr(C, "NEWTON_AFTER_STEPS", 40)
    monkeypatch.setattr(C, "NEWTON_ATTEMPT_STEPS", 0)  # every due attempt made (no look-ahead)
    monkeypatch.setattr(C, "NEWTON_SWITCH", 0.5)
    monkeypatch.setattr(C, "NEWTON_FACTOR", factor)
    taken, real = [], newton._cholmod_step
    monkeypatch.setattr(newton, "_cholmod_step", lambda *a: taken.append((dx := real(*a)) is not None) or dx)
    p = scale_container(scenarios.dense(300, 0.86, seed=3), 0.995)
    _, rep = jamkit.relax(p, Fire(newton_trigger=trigger))
    assert rep.converged and rep.newton_iterations > 0
    assert rep.max_force <= C.DEFAULT_TOL * rep.mean_contact_force
    assert any(taken) if factor == "cholmod" else not taken
