"""FIRE 2.0 (Guénolé et al. 2020) as ``Fire(variant="fire2")`` (issue 27, item 2).

Held here: the half step back moves positions, the rebuild displacement and the springs' increment by
-dt v / 2 with v the last drift's velocity; the springs follow the move back (they stay the integral of
the tangential motion); the delay keeps the first uphill steps from shrinking dt; the two segments stay
bit-equal; FIRE 2.0 meets the same stopping rule.
"""

from __future__ import annotations

import importlib

import numpy as np
import pytest

import jamkit
from jamkit import scenarios
from jamkit.errors import InputError
from jamkit.kernels import numba_fast, numpy_ref
from jamkit.protocols import scale_container
from jamkit.relax import Fire
from jamkit.system import System

fire_module = importlib.import_module("jamkit.relax.fire")


@pytest.mark.parametrize("dof", [2, 3])
def test_half_step_back_undoes_half_the_last_drift(dof):
    """From a velocity v_old and a kick v = v_old + dt F / m: positions and disp move by -dt v_old / 2 (to
    round-off), dq holds that move (all dof columns); the compiled twin gives the same bits."""
    rng = np.random.default_rng(1)
    n, dt = 50, 0.3
    v_old, force = rng.standard_normal((n, dof)), rng.standard_normal((n, dof))
    inv_mass = rng.uniform(0.5, 2.0, (n, dof))
    pos0, disp0 = rng.standard_normal((n, 2)), rng.standard_normal((n, 2))
    results = []
    for half_step_back in (numpy_ref.half_step_back, numba_fast.half_step_back):
        vel = v_old + dt * force * inv_mass  # after this step's kick
        pos, disp, dq = pos0.copy(), disp0.copy(), np.zeros((n, dof))
        assert half_step_back(pos, vel, dq, disp, force, inv_mass, dt)
        np.testing.assert_allclose(pos, pos0 - 0.5 * dt * v_old[:, :2], rtol=0, atol=1e-14)
        np.testing.assert_allclose(disp, disp0 - 0.5 * dt * v_old[:, :2], rtol=0, atol=1e-14)
        np.testing.assert_allclose(dq, -0.5 * dt * v_old, rtol=0, atol=1e-14)
        results.append((pos, disp, dq))
    for a, b in zip(*results):
        assert np.array_equal(a, b)
    vel = dt * force * inv_mass  # a kick from rest: nothing to step back
    pos = pos0.copy()
    assert not numba_fast.half_step_back(pos, vel, np.zeros((n, dof)), disp0.copy(), force, inv_mass, dt)
    assert np.array_equal(pos, pos0)


def test_springs_follow_the_half_step_back():
    """A drift d then the half step back -d/2 with the springs updated by each increment they read must
    leave the springs where one drift of d/2 would (to second order in d): the springs stay the integral
    of the contacts' tangential motion. d = 1e-4 d_S: the first-order change is ~1e-4 of the springs' scale,
    the second-order discrepancy ~1e-8; the bound is 1e-3 of the first-order change. Planted: a half step
    back that leaves dq alone (the springs then read the drift twice) fails it."""
    p = scenarios.dense(100, 0.86, seed=2, mu=0.5)
    s = System(p, "numpy")
    rng = np.random.default_rng(3)
    d = 1e-4 * rng.standard_normal((p.n, 3))
    zero, inv_mass = np.zeros_like(d), s.inv_mass

    def forces_after(pos, dq, springs, wall):
        return numpy_ref.frictional_forces(pos, zero, dq, s.radii, s.masses, s.pairs, springs, wall, s.params)

    _, s0, w0, _ = forces_after(s.pos.copy(), np.zeros_like(d), s.springs.copy(), s.wall_springs.copy())
    pos1 = s.pos + d[:, :2]
    _, s1, w1, _ = forces_after(pos1, d, s0.copy(), w0.copy())
    # the state after the drift: its velocity v_old = d / dt, and this step's kick on top of it
    dt, force = 0.5, rng.standard_normal(d.shape)
    vel = d / dt + dt * force * inv_mass
    dq, disp = np.zeros_like(d), np.zeros((p.n, 2))
    assert numpy_ref.half_step_back(pos1, vel, dq, disp, force, inv_mass, dt)
    _, s2, _, _ = forces_after(pos1, dq, s1.copy(), w1.copy())
    _, s_half, _, _ = forces_after(s.pos + 0.5 * d[:, :2], 0.5 * d, s0.copy(), w0.copy())
    first_order = np.abs(s1 - s0).max()
    assert first_order > 0
    assert np.abs(s2 - s_half).max() <= 1e-3 * first_order


class _Recorder(fire_module.FireControl):
    """FireControl that keeps every instance and the first step it was built with."""

    made: list = []

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.dt0 = kwargs["dt"]
        _Recorder.made.append(self)


@pytest.mark.parametrize("variant,dt_ratio,alpha", [("fire", 0.5, 0.1), ("fire2", 1.0, 0.25)])
def test_the_delay_keeps_the_first_uphill_step_from_shrinking_dt(monkeypatch, variant, dt_ratio, alpha):
    """From rest the first step is 'uphill' (P = 0): FIRE halves dt, FIRE 2.0 within its 20-step delay
    keeps it; alpha is each variant's alpha0. Planted: the delay ignored fails the fire2 case."""
    monkeypatch.setattr(fire_module, "FireControl", _Recorder)
    _Recorder.made.clear()
    p = scale_container(scenarios.dense(100, 0.86, seed=1), 0.999)
    jamkit.relax(p, kernel="numba", max_steps=1, on_limit="flag", method=Fire(variant=variant))
    ctl = _Recorder.made[-1]
    assert ctl.step == 1 and ctl.npos == 0
    assert ctl.dt == dt_ratio * ctl.dt0 and ctl.alpha == alpha


@pytest.mark.parametrize("mu,shrink,scaling", [(0.0, 0.99, False), (0.0, 0.99, True), (0.5, 0.995, False),
                                               (0.5, 0.995, True)])
def test_compiled_and_python_segments_agree(monkeypatch, mu, shrink, scaling):
    """FIRE 2.0 through the Python and the compiled segment, bit for bit (with rebuilds at mu = 0, with
    springs at mu = 0.5, with and without mass scaling); half steps back were taken."""
    monkeypatch.setattr(fire_module, "FireControl", _Recorder)
    p = scale_container(scenarios.dense(300, 0.86, seed=4, mu=mu), shrink)
    out = []
    for compiled in (False, True):
        _Recorder.made.clear()
        monkeypatch.setattr(fire_module, "COMPILED_LOOP", compiled)
        q, rep = jamkit.relax(p, kernel="numba", method=Fire(variant="fire2", mass_scaling=scaling))
        out.append((q, rep, _Recorder.made[-1].n_back))
    (qa, ra, na), (qb, rb, nb) = out
    assert ra.steps == rb.steps and ra.residual == rb.residual and ra.n_rebuilds == rb.n_rebuilds and na == nb
    assert ra.converged and na > 0
    assert np.array_equal(qa.positions, qb.positions)
    if mu:
        assert np.array_equal(qa.spring_vectors, qb.spring_vectors)
        assert np.array_equal(qa.wall_springs, qb.wall_springs)


@pytest.mark.parametrize("mu", [0.0, 0.5])
def test_fire2_meets_the_stopping_rule(mu):
    p = scale_container(scenarios.dense(200, 0.86, seed=6, mu=mu), 0.999)
    _, rep = jamkit.relax(p, kernel="numba", tol=1e-7, method=Fire(variant="fire2"))
    assert rep.converged and rep.residual <= 1e-7


def test_variant_is_checked():
    with pytest.raises(InputError, match="FIRE variant must be one of fire, fire2"):
        Fire(variant="fire3")
