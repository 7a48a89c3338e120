"""The compiled FIRE segment (kernels.numba_fast.fire_segment) repeats the Python one (kernels.numpy_ref) bit for bit.

Both segments hand the one driver (relax.fire.fire) their events: rebuilds, the Newton finish, a pending
stability bound, the step limit and the blow-up guard, and resume mid-step after the Newton finish and the
bound. Each case below drives the same start through both segments (``COMPILED_LOOP`` False and True, numba
force kernels in both) and
requires the same step count, report and final arrays exactly (``array_equal``, not a tolerance: the two
loops perform the same floating-point operations in the same order). A resumption that skips or repeats
one multiplication of alpha or dt, or one zeroing of the velocities, changes the trajectory and fails.
"""

from __future__ import annotations

import importlib
import math

import numpy as np
import pytest

import jamkit
from jamkit import constants as C
from jamkit import scenarios
from jamkit.errors import InstabilityError
from jamkit.law import LinearContact
from jamkit.protocols import scale_container

fire_module = importlib.import_module("jamkit.relax.fire")
steplimit_module = importlib.import_module("jamkit.relax.steplimit")


def both(monkeypatch, packing, **kwargs):
    """(report, packing) of relax(packing, kernel='numba', **kwargs) with the Python loop, then the compiled one."""
    out = []
    for compiled in (False, True):
        monkeypatch.setattr(fire_module, "COMPILED_LOOP", compiled)
        q, rep = jamkit.relax(packing, kernel="numba", **kwargs)
        out.append((rep, q))
    return out


def assert_same(a, b):
    (ra, qa), (rb, qb) = a, b
    for field in ("steps", "reason", "converged", "residual", "max_force", "mean_contact_force", "n_contacts",
                  "energy", "n_rebuilds", "newton_iterations"):
        assert getattr(ra, field) == getattr(rb, field), field
    assert np.array_equal(qa.positions, qb.positions)
    if qa.law.frictional:
        assert np.array_equal(qa.spring_pairs, qb.spring_pairs)
        assert np.array_equal(qa.spring_vectors, qb.spring_vectors)
        assert np.array_equal(qa.wall_springs, qb.wall_springs)


@pytest.fixture(scope="module")
def circle():
    return scenarios.dense(300, 0.86, seed=3)


@pytest.mark.parametrize("shrink", [0.999, 0.99])
def test_frictionless_circle_with_rebuilds(monkeypatch, circle, shrink):
    a, b = both(monkeypatch, scale_container(circle, shrink))
    assert_same(a, b)
    assert a[0].converged and (shrink == 0.999 or a[0].n_rebuilds > 0)  # the 1 % shrink rebuilds


@pytest.mark.parametrize("boundary", ["circle", "periodic"])
def test_overlapping_start_rebuilds_often(monkeypatch, boundary):
    """Random overlapping centres: the pair list is rebuilt every few steps (80-120 times here), each
    rebuild a return to Python, a new stable step and forces the loop judges with the guard's test."""
    a, b = both(monkeypatch, scenarios.overlapping(200, 2, rho_v=1.2, boundary=boundary))
    assert_same(a, b)
    assert a[0].n_rebuilds >= 20


def test_frictional_springs_and_torques(monkeypatch):
    p = scenarios.dense(300, 0.86, seed=4, mu=0.5)
    a, b = both(monkeypatch, scale_container(p, 0.995))
    assert_same(a, b)
    assert a[0].converged and len(a[1].spring_pairs) > 0


def test_periodic_box(monkeypatch):
    p = scenarios.dense(256, 0.9, seed=1, boundary="periodic")
    a, b = both(monkeypatch, scale_container(p, 0.995))
    assert_same(a, b)


def test_dashpots_enter_the_forces(monkeypatch, circle):
    """A law with contact dashpots: the frictionless kernel then reads the velocities (``use_vel``)."""
    p = circle.replace(law=LinearContact(normal_damping=0.3))
    assert p.law.damped
    assert_same(*both(monkeypatch, scale_container(p, 0.995)))


def test_newton_attempts_resume_after_the_kick(monkeypatch, circle):
    """Newton tried early and often (every 40 steps below residual 0.5): failed attempts hand FIRE back the
    state after the kick, successful ones end the run; both loops must agree on every one."""
    monkeypatch.setattr(C, "NEWTON_AFTER_STEPS", 40)
    monkeypatch.setattr(C, "NEWTON_ATTEMPT_STEPS", 0)  # every due attempt made (no look-ahead)
    monkeypatch.setattr(C, "NEWTON_SWITCH", 0.5)
    a, b = both(monkeypatch, scale_container(circle, 0.995))
    assert_same(a, b)
    assert a[0].newton_iterations > 0


@pytest.mark.parametrize("compiled", [False, True])
def test_newton_waits_longer_in_a_larger_packing(monkeypatch, circle, compiled):
    """"FIRE has been slow" is judged for the packing's size: with NEWTON_AFTER_STEPS = 40 below
    NEWTON_SPACING_N = 100 disks, the 300 disks here wait newton_spacing(300) = 40 x 3^0.65 = 82 steps
    for their first attempt (any residual qualifies: NEWTON_SWITCH = inf) and as long again for the next,
    in either loop. A loop that spaced attempts by NEWTON_AFTER_STEPS alone would try at step 40, or
    again 40 steps after a failed attempt."""
    monkeypatch.setattr(C, "NEWTON_AFTER_STEPS", 40)
    monkeypatch.setattr(C, "NEWTON_ATTEMPT_STEPS", 0)  # every due attempt made (no look-ahead)
    monkeypatch.setattr(C, "NEWTON_SPACING_N", 100)
    monkeypatch.setattr(C, "NEWTON_SWITCH", math.inf)
    monkeypatch.setattr(fire_module, "COMPILED_LOOP", compiled)
    spacing = fire_module.newton_spacing(circle.n)
    assert spacing == round(40 * 3**0.65) == 82
    attempts = []
    real = fire_module.newton_finish

    def counted(s, criterion, *args, **kwargs):
        attempts.append(1)
        return real(s, criterion, *args, **kwargs)

    monkeypatch.setattr(fire_module, "newton_finish", counted)
    p = scale_container(circle, 0.99)  # a relaxation of well over 200 steps
    _, rep = jamkit.relax(p, kernel="numba", max_steps=spacing, on_limit="flag")
    assert rep.steps == spacing and not attempts  # the attempt would come at step `spacing`, not before
    _, rep = jamkit.relax(p, kernel="numba", max_steps=2 * spacing, on_limit="flag")
    assert rep.steps == 2 * spacing and not rep.converged  # the attempt failed and FIRE carried on ...
    assert len(attempts) == 1  # ... and the next one waits another `spacing` steps


def test_pending_bound_resumes_after_the_resolve(monkeypatch):
    """A network stiff enough that the cheap bound binds below the cap: FIRE's growing step asks for the
    sharp bound mid-step (the PENDING event) at least once, counted on the StepLimit."""
    calls = []
    resolve = steplimit_module.StepLimit.resolve

    def counting(self):
        calls.append(self.pending)
        return resolve(self)

    monkeypatch.setattr(steplimit_module.StepLimit, "resolve", counting)
    p = scenarios.dense(200, 1.4, seed=2)
    a, b = both(monkeypatch, scale_container(p, 0.995))
    assert_same(a, b)
    assert sum(calls) >= 2  # a pending resolve in each loop


def test_step_limit(monkeypatch, circle):
    a, b = both(monkeypatch, scale_container(circle, 0.99), max_steps=37, on_limit="flag")
    assert_same(a, b)
    assert a[0].steps == 37 and not a[0].converged


def test_blow_up_is_named_at_the_same_step(monkeypatch, circle):
    """The guard's cheap test fails inside the compiled loop and its full check raises, at the step the
    Python loop raises and with the same sentence. FIRE keeps itself stable even at dt_max far above the
    bound (its uphill test halves the step), so the guard is tightened instead: the energy may not exceed
    half of the start's, which the first steps of a relaxation break."""
    criterion = importlib.import_module("jamkit.relax.criterion")

    class Tight(criterion.Guard):
        def __init__(self, stats0, bound, packing):
            super().__init__(stats0, bound, packing, factor=0.5)

    monkeypatch.setattr(fire_module, "Guard", Tight)
    messages = []
    for compiled in (False, True):
        monkeypatch.setattr(fire_module, "COMPILED_LOOP", compiled)
        with pytest.raises(InstabilityError, match="numerical blow-up at step") as err:
            jamkit.relax(scale_container(circle, 0.99), kernel="numba")
        messages.append(str(err.value))
    assert messages[0] == messages[1]


def test_the_compiled_loop_is_the_default_for_numba(monkeypatch, circle):
    """Without the flag the numba path runs the compiled loop (a planted exception in it must surface)."""
    loop = importlib.import_module("jamkit.kernels.numba_fast")

    def broken(*args):
        raise RuntimeError("compiled loop called")

    monkeypatch.setattr(loop, "fire_segment", broken)
    with pytest.raises(RuntimeError, match="compiled loop called"):
        jamkit.relax(scale_container(circle, 0.999), kernel="numba")
    _, rep = jamkit.relax(scale_container(circle, 0.999), kernel="numpy")  # the NumPy kernel: Python loop
    assert rep.converged and math.isfinite(rep.residual)


@pytest.mark.parametrize("energy, expected", [(1.0, "GUARD"), (0.5, "next step")])
@pytest.mark.parametrize("kernel", ["numba", "numpy"])
def test_forces_computed_after_a_rebuild_are_judged_by_the_guard(energy, expected, kernel):
    """The forces the driver computes after a rebuild enter a segment at ENTRY_AFTER_FORCES, where the
    guard's cheap test judges them before the step counts: an energy above the limit (0.8 here) returns
    GUARD at the same step; below it, the segment takes the next step (and stops there at once:
    max_steps = 1, tol and floor unreachable). Both kernels' segments, through the named control."""
    from jamkit.kernels import get_kernel
    from jamkit.kernels import layout as L
    from jamkit.system import System

    seg = get_kernel(kernel)
    p = scenarios.dense(50, 0.86, seed=1)
    s = System(p, kernel)
    force, stats = s.forces()
    ctl = fire_module.FireControl(dt=0.05, dt_max=0.7, tol=1e-300, floor=0.0, energy_limit=0.8, overlap_limit=1.0,
                                  rebuild_d2=1.0, max_steps=1, next_newton=10**9, pending=False)
    ctl.entry = L.ENTRY_AFTER_FORCES
    empty = np.zeros((0, 2))
    code, *_ = seg.fire_segment(s.pos, s.vel, s.dq, s.disp, s.inv_mass, s.radii, s.masses, s.pairs,
                                s.near_wall, s.params, empty, empty, False, False, force,
                                (energy, *tuple(stats)[1:]), ctl.ctl, ctl.ictl, ctl.carry)
    if expected == "GUARD":
        assert code == L.GUARD and ctl.step == 0
    else:
        assert code == L.LIMIT and ctl.step == 1


def _rule_cases():
    """(max_f2, fsum, ncont, tol, floor) at the stopping rule's edges: ratio at tol exactly, no contacts,
    zero mean force, the floor just met, neither, NaN."""
    return [(4e-6, 2.0, 4.0, 4e-3, 0.0), (4e-6, 2.0, 4.0, 3.9e-3, 0.0), (1e-18, 0.0, 0.0, 1e-6, 1e-9),
            (1e-18, 0.0, 3.0, 1e-6, 1e-10), (1e-18, 1.0, 0.0, 1e-6, 1e-9), (0.25, 1.0, 2.0, 1e-6, 0.5),
            (0.25, 1.0, 2.0, 1e-6, 0.49), (math.nan, 1.0, 2.0, 1e-6, 0.0), (0.0, 0.0, 0.0, 1e-6, 0.0)]


@pytest.mark.parametrize("case", _rule_cases())
def test_the_compiled_stopping_rule_is_the_python_one(case):
    """numba_fast.stop_test (the compiled segment's rule) against kernels.stopping (every method's rule):
    the same ratio and the same verdict at each edge. Defect caught: ``ratio < tol`` in one of them, a
    mean force over all disks instead of the contacts, or the floor test dropped on one side."""
    from jamkit.kernels import numba_fast
    from jamkit.kernels.stopping import residual, stop_reason

    max_f2, fsum, ncont, tol, floor = case
    ratio, stop = numba_fast.stop_test(max_f2, fsum, ncont, tol, floor)
    r = residual(max_f2, (0.0, fsum, ncont, 0.0))
    assert (ratio == r.ratio) or (math.isnan(ratio) and math.isnan(r.ratio))
    assert bool(stop) == (stop_reason(r, tol, floor) is not None)
