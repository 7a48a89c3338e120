"""Soundness at vanishing pressure (issue 9 item 3): a frictionless periodic packing near jamming relaxes
to the *relative* tolerance, not to a force floor; its contact count is isostatic; Newton's finish
converges quadratically where FIRE crawls.

The packings are made here (small, fast) by decompressing a jammed periodic packing towards a target
P*: secant steps on P*(rho_V), each state relaxed with the defaults (see :func:`at_pressure`).
"""

from __future__ import annotations

import functools
import importlib
import math
import unittest.mock as mock

import numpy as np
import pytest
from conftest import net_force

import jamkit
from jamkit import constants as C
from jamkit import scenarios
from jamkit.protocols import scale_container, squeeze_to

measure_module = importlib.import_module("jamkit.measure")

#: z - z_iso = Z0 sqrt(delta phi) in 2D harmonic packings (O'Hern et al., PRE 68, 011306 (2003), Fig. 6:
#: z0 ~ 3.5 +- 0.3 from fits over delta phi = 1e-6 ... 1e-1).
Z0 = 3.5


@functools.lru_cache(maxsize=None)
def at_pressure(n: int, seed: int, target: float):
    """A static frictionless periodic packing with P* within a factor 1.5 of ``target``, and the slope
    dP*/d rho_V of the last secant (for delta phi = P* / slope). Starts from scenarios.dense at 0.86 and
    decompresses (affine squeeze + relax); an unjammed trial moves the lower end of the bracket."""
    p = scenarios.dense(n, 0.86, seed=seed, boundary="periodic")
    jammed = [(p.rho_v, jamkit.measure(p)["p_star"], p)]
    lo = 0.0
    for _ in range(20):
        r1, p1, q1 = jammed[-1]
        slope = (p1 - jammed[-2][1]) / (r1 - jammed[-2][0]) if len(jammed) > 1 else p1 / 0.02
        rho = r1 - (p1 - target) / slope
        if rho <= lo + 0.1 * (r1 - lo):
            rho = 0.5 * (lo + r1)
        q, rep = jamkit.relax(squeeze_to(q1, rho))
        p_star = jamkit.measure(q)["p_star"]
        if p_star > C.ZERO_PRESSURE:
            jammed.append((rho, p_star, q))
            if abs(math.log(p_star / target)) < math.log(1.5):
                return q, rep, slope
        else:
            lo = rho
    raise AssertionError("the pressure search did not reach its target")  # pragma: no cover


def _mean_contact_force(q) -> float:
    c = jamkit.contacts(q)
    return float(c.fn.mean())


def test_relaxation_reaches_the_relative_tolerance_at_p_1e_7():
    """At P* ~ 1e-7 the mean contact force is ~1.2e-7 K_n d_S, so tol f_bar ~ 1.2e-13: below the old
    absolute floor 1e-11, where the relaxation used to stop with a residual ~1e-4 f_bar (issue 9). Now
    the floor is round-off (16 eps L ~ 4.8e-14 here, L = 13.4) and the relaxation reaches tol itself.
    Checked from the packing, not the report: the reference kernel's net force over the mean contact
    force (all contacts above round-off: at this pressure no contact is near the cut) is <= tol, up to a
    force sum's relative round-off."""
    q, rep, _ = at_pressure(128, 1, 1e-7)
    assert rep.reason == "converged" and rep.residual <= C.DEFAULT_TOL
    fmax = float(np.max(np.hypot(*net_force(q).T)))
    assert fmax <= C.DEFAULT_TOL * _mean_contact_force(q) * (1 + 1e-9)


@pytest.mark.parametrize("seed, target", [(1, 1e-7), (2, 3e-8), (5, 3e-8), (6, 3e-8)])
def test_periodic_packings_near_jamming_are_isostatic(seed, target):
    """Frictionless periodic packings at P* ~ 1e-7 ... 3e-8 are isostatic: the non-rattler contact number
    N_c is at least 2 (N' - 1) + 1 (d(N' - 1) degrees of freedom with the box fixed, plus one for the
    pressure), i.e. Z >= 4 - 2 / N', and exceeds it by no more than the excess O'Hern et al. measure,
    N' z0 sqrt(delta phi) / 2 with delta phi = P* / (dP*/d rho_V), three times over (fluctuations of one
    small packing), rounded up. The old absolute contact cut of 1e-9 d_S (~0.03 of the mean overlap at
    P* = 3e-8) made seeds 2 and 5 hypostatic. Re-relaxing keeps exactly the same contacts."""
    q, _, slope = at_pressure(128, seed, target)
    m = jamkit.measure(q)
    n_live = q.n - m["n_rattlers"]
    n_c = round(m["z_no_rattlers"] * n_live / 2)
    n_iso = 2 * (n_live - 1) + 1
    excess = math.ceil(3 * n_live * Z0 * math.sqrt(m["p_star"] / slope) / 2)
    assert n_iso <= n_c <= n_iso + excess
    assert 4 - 2 / n_live <= m["z_no_rattlers"] <= 4 - 2 / n_live + 2 * excess / n_live
    q2, _ = jamkit.relax(q)
    assert np.array_equal(jamkit.contacts(q2).pairs, jamkit.contacts(q).pairs)


@pytest.mark.parametrize("target", [1e-5, None])
def test_newton_finish_converges_quadratically(monkeypatch, target):
    """From a state FIRE has brought to a residual of 1e-2 (P* ~ 1e-5, and P* ~ 1e-2, where the geometric
    term of the Hessian matters: u/d ~ 1e-2), Newton's method on the energy
    reaches tol = 1e-8 (tol f_bar ~ 1e-13, above the floor) in a handful of iterations: quadratic
    convergence squares the residual each iteration (1e-2 -> 1e-4 -> 1e-8), so 4 iterations leave room
    for a contact change. A Hessian that is off (e.g. without the -K_n u/d (I - n n) term, or without the
    coupling blocks) converges only linearly and needs far more; FIRE needs thousands of steps."""
    q = at_pressure(128, 1, target)[0] if target else scenarios.dense(128, 0.86, seed=1, boundary="periodic")
    start, _ = jamkit.relax(squeeze_to(q, q.rho_v * (1 + 1e-7)), tol=1e-2)
    monkeypatch.setattr(C, "NEWTON_AFTER_STEPS", 0)
    monkeypatch.setattr(C, "NEWTON_ATTEMPT_STEPS", 0)  # Newton at once (no look-ahead)
    monkeypatch.setattr(C, "NEWTON_SWITCH", 1.0)
    _, rep = jamkit.relax(start, tol=1e-8)
    assert rep.reason == "converged" and rep.residual <= 1e-8
    assert rep.steps == 0 and 1 <= rep.newton_iterations <= 4


def test_contact_cut_follows_the_force_scale():
    """The cut is CONTACT_FORCE_FRACTION of the mean overlap at vanishing pressure, the absolute 1e-9 d_S
    at ordinary pressure and for unjammed packings, whose leftovers must not count: here a pair left at
    u = 1e-11 d_S (where a relaxation stopped at the old absolute force floor 1e-11 K_n d_S), far above
    the round-off cut 160 eps L ~ 3.6e-13 d_S but without any force scale."""
    q, _, _ = at_pressure(128, 2, 3e-8)
    c = jamkit.contacts(q)
    cut = measure_module.contact_cut(q)
    assert cut < 1e-9 and cut == pytest.approx(C.CONTACT_FORCE_FRACTION * c.u.mean(), rel=1e-3)
    dense = scenarios.dense(60, 0.9, seed=1, boundary="periodic")
    assert measure_module.contact_cut(dense) == C.CONTACT_OVERLAP
    leftover = jamkit.Packing([[2.0, 2.0], [3.0 - 1e-11, 2.0], [6.0, 6.0]], [0.5, 0.5, 0.5],
                              boundary=jamkit.PeriodicBox(side=10.0))
    assert measure_module.contact_cut(leftover) == C.CONTACT_OVERLAP
    assert jamkit.measure(leftover)["z"] == 0.0


def test_a_newton_attempt_whose_first_step_is_cut_short_ends_at_once():
    """Newton's direction made 1024x too long (what a step into soft modes far from Newton's basin looks
    like): the line search must cut the first step below NEWTON_FIRST_STEP (the true step, accepted at
    1/4 on this 0.5 % shrink, needs 1/4096 of it), and the attempt must end after that one iteration
    with the state handed back untouched. Defect caught: an attempt that carries on (with the rule
    removed this one carries on for 6 iterations before it fails)."""
    from jamkit import newton
    from jamkit.relax.criterion import force_floor, residual, stop_reason
    from jamkit.system import System

    p = scale_container(scenarios.dense(200, 0.86, seed=3), 0.995)
    s = System(p.at_rest(), "numba")
    pos0 = s.pos.copy()
    floor = force_floor(p)
    direction = newton.newton_direction
    calls = []

    def too_long(H, force):
        calls.append(1)
        return 1024.0 * direction(H, force)

    def criterion(max_f2, stats):
        return stop_reason(residual(max_f2, stats), C.DEFAULT_TOL, floor)

    with mock.patch.object(newton, "newton_direction", too_long):
        out = newton.newton_finish(s, criterion)
    assert out.reason is None and out.iterations == 1 and len(calls) == 1
    assert np.array_equal(s.pos, pos0)


def test_a_stalled_newton_attempt_gives_up_early(monkeypatch):
    """Newton asked early (every 100 steps, any residual) on a 0.5 % shrink of a packing near jamming: the
    first attempt crawls (it took 11 iterations at a force ratio of ~0.9-1 each before the stall rule) and
    must end after NEWTON_STALL of them, hand the state back to FIRE, and the relaxation still converge
    (a later attempt finishing it). Defect caught: a stall count that never ends the attempt."""
    fire_module = importlib.import_module("jamkit.relax.fire")
    attempts = []
    finish = fire_module.newton_finish

    def recording(s, criterion, max_iter=C.NEWTON_MAX_ITER):
        out = finish(s, criterion, max_iter)
        attempts.append((out.reason, out.iterations))
        return out

    monkeypatch.setattr(fire_module, "newton_finish", recording)
    monkeypatch.setattr(C, "NEWTON_AFTER_STEPS", 100)
    monkeypatch.setattr(C, "NEWTON_SWITCH", 1.0)
    _, rep = jamkit.relax(scale_container(scenarios.dense(200, 0.86, seed=3), 0.995), kernel="numba")
    assert rep.converged
    failed = [its for reason, its in attempts if reason is None]
    assert failed and max(failed) <= C.NEWTON_STALL
