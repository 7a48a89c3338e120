"""The settled-contact trigger of the Newton finish (Fire(newton_trigger="settled"), issue 27 item 3).

The trigger: Newton is tried at the first kick at which the contact count (walls included) has been the
same for K kicks in a row and max |F| / fbar <= NEWTON_SETTLED_SWITCH; a failed attempt restores the
state, restarts the count from 0 and doubles K. These tests hold the segment to that rule written out
independently here, the compiled loop to the Python one, the fallback (a step that raises the energy
ends the attempt and FIRE carries on as if Newton were off) and the result to the stopping rule and to
FIRE's own to the tolerance the rule implies.
"""

from __future__ import annotations

import functools
import importlib

import numpy as np
import pytest

import jamkit
from jamkit import constants as C
from jamkit import newton, scenarios
from jamkit.errors import InputError
from jamkit.kernels import numpy_ref
from jamkit.kernels.stopping import residual
from jamkit.newton import elastic_hessian
from jamkit.protocols import scale_container
from jamkit.relax import Fire

fire_module = importlib.import_module("jamkit.relax.fire")
SETTLED = Fire(newton_trigger="settled")


@pytest.fixture(scope="module")
def shrunk():
    """A 0.1 % shrink of a static packing of 300 disks in a circle (mu = 0)."""
    return scale_container(scenarios.dense(300, 0.86, seed=3), 0.999)


@pytest.fixture(scope="module")
def strained():
    """A 0.5 % shrink of the same packing: its contacts change for longer, so that early attempts fail
    (with K = 3 and a switch of 1e-2: three fail, the fourth succeeds; measured)."""
    return scale_container(scenarios.dense(300, 0.86, seed=3), 0.995)


def attempts_of(monkeypatch) -> list:
    """Wrap the driver's newton_finish; the list fills with each attempt's success (True/False)."""
    log, real = [], fire_module.newton_finish

    def logged(s, criterion, *args, **kwargs):
        out = real(s, criterion, *args, **kwargs)
        log.append(out.reason is not None)
        return out

    monkeypatch.setattr(fire_module, "newton_finish", logged)
    return log


def test_an_unknown_trigger_is_refused_in_a_sentence():
    with pytest.raises(InputError, match="newton_trigger must be one of schedule, settled"):
        Fire(newton_trigger="sometimes")
    assert Fire().newton_trigger == "schedule"  # the default stays the schedule


class _KickRecorder:
    """The numba kernels for the Python segment, with every kick at new positions recorded as (contact
    count, force ratio) of the forces it kicks with (the uphill restart kicks again at the same positions:
    not a new state, not recorded)."""

    def __init__(self, system):
        self.s, self.ops, self.records, self._last = system, system.kernel, [], None
        self.mix_drift, self.frictionless_forces = self.ops.mix_drift, self.ops.frictionless_forces

    def kick(self, vel, force, inv_mass, dt):
        s = self.s
        if self._last is None or not np.array_equal(s.pos, self._last):
            self._last = s.pos.copy()
            _, stats = self.ops.frictionless_forces(s.pos, None, s.radii, s.masses, s.pairs, s.params)
            self.records.append((int(stats[2]), residual(float(np.max(np.sum(force**2, axis=1))), stats).ratio))
        return self.ops.kick(vel, force, inv_mass, dt)


def _expected_attempts(records, k, switch, successes) -> list[int]:
    """The kicks at which the rule of the module docstring tries Newton, given each attempt's outcome."""
    out, stable, last = [], 0, 0
    for t, (ncont, ratio) in enumerate(records):
        stable = stable + 1 if ncont == last else 0
        last = ncont
        if stable >= k and ratio <= switch:
            out.append(t)
            if len(out) > len(successes) or successes[len(out) - 1]:
                break
            stable, k = 0, 2 * k
    return out


def test_the_segment_tries_newton_exactly_where_the_rule_says(monkeypatch, strained):
    """With K = 3 and a switch of 1e-2 (early, so that attempts fail and K doubles), every attempt of the
    Python segment comes at the kick the rule picks from the recorded contact counts and ratios, and at
    no other; the last kick that ends the run by FIRE's own stopping rule is not a chance to try.
    Planted: the count never reset by a contact change (``else 0`` dropped), and the trigger never
    firing (``due = False``), each failed here."""
    k, switch = 3, 1e-2
    monkeypatch.setattr(C, "NEWTON_SETTLED_STEPS", k)
    monkeypatch.setattr(C, "NEWTON_SETTLED_SWITCH", switch)
    monkeypatch.setattr(fire_module, "COMPILED_LOOP", False)
    recorders, kicks_at_attempt = [], []

    def segment(s):
        recorders.append(_KickRecorder(s))
        return functools.partial(numpy_ref.fire_segment, ops=recorders[-1])

    monkeypatch.setattr(fire_module, "_segment", segment)
    log = attempts_of(monkeypatch)
    real = fire_module.newton_finish

    def at(s, criterion, *args, **kwargs):
        kicks_at_attempt.append(len(recorders[-1].records) - 1)
        return real(s, criterion, *args, **kwargs)

    monkeypatch.setattr(fire_module, "newton_finish", at)
    _, rep = jamkit.relax(strained, SETTLED, kernel="numba")
    assert rep.converged
    records = recorders[-1].records
    if not (log and log[-1]):  # FIRE stopped the run: its last kick met the rule and came before any try
        records = records[:-1]
    assert len(log) >= 2 and not log[0]  # the case exercises a failure, the reset and the doubled K
    assert kicks_at_attempt == _expected_attempts(records, k, switch, log)


def _same_run(a, b):
    (ra, qa), (rb, qb) = a, b
    for field in ("steps", "reason", "residual", "n_contacts", "energy", "n_rebuilds", "newton_iterations"):
        assert getattr(ra, field) == getattr(rb, field), field
    assert np.array_equal(qa.positions, qb.positions)


@pytest.mark.parametrize("case, k, switch", [("strained", 3, 1e-2),
                                             ("shrunk", C.NEWTON_SETTLED_STEPS, C.NEWTON_SETTLED_SWITCH)])
def test_the_compiled_loop_triggers_as_the_python_one(monkeypatch, request, case, k, switch):
    """The compiled segment's trigger and count are the Python one's bit for bit (steps, Newton
    iterations, positions), with failing attempts (K = 3, 1e-2) and with the defaults. Planted: the
    count not reset in numba_fast only; failed here."""
    packing = request.getfixturevalue(case)
    monkeypatch.setattr(C, "NEWTON_SETTLED_STEPS", k)
    monkeypatch.setattr(C, "NEWTON_SETTLED_SWITCH", switch)
    runs = []
    for compiled in (False, True):
        monkeypatch.setattr(fire_module, "COMPILED_LOOP", compiled)
        log = attempts_of(monkeypatch)
        runs.append(jamkit.relax(packing, SETTLED, kernel="numba")[::-1])
        assert log  # Newton was tried
    _same_run(*runs)


def test_a_step_that_raises_the_energy_hands_the_state_back_to_fire(monkeypatch, strained):
    """Planted: every Newton step 1000 times too long (its full step raises the elastic energy, checked
    at each attempt). Each attempt fails, the state comes back unchanged, and FIRE carries on: the run is
    FIRE alone's bit for bit, and, K doubling after each failure, attempts are at most
    1 + log2(steps / K)."""
    monkeypatch.setattr(C, "NEWTON_SETTLED_STEPS", 3)
    monkeypatch.setattr(C, "NEWTON_SETTLED_SWITCH", 1e-2)
    real_direction = newton.newton_direction
    raised = []

    def too_long(H, force):
        return 1e3 * real_direction(H, force)

    real_finish = fire_module.newton_finish

    def checked(s, criterion, *args, **kwargs):
        force, stats = s.forces()
        x0 = s.pos.copy()
        s.pos[:] = x0 + too_long(elastic_hessian(s)[0], force)
        raised.append(s.forces()[1].energy > stats.energy)
        s.pos[:] = x0
        return real_finish(s, criterion, *args, **kwargs)

    monkeypatch.setattr(newton, "newton_direction", too_long)
    monkeypatch.setattr(fire_module, "newton_finish", checked)
    log = attempts_of(monkeypatch)
    q, rep = jamkit.relax(strained, SETTLED)
    q0, rep0 = jamkit.relax(strained, Fire(newton=False))
    assert raised and all(raised) and not any(log)
    assert 1 <= len(log) <= 1 + np.log2(rep.steps / 3)
    assert rep.newton_iterations > 0 and rep.converged
    assert rep.steps == rep0.steps and np.array_equal(q.positions, q0.positions)


def _live_modes(p):
    """Eigenpairs of p's Hessian on the non-rattler dofs, without the zero modes (|lambda| <= 1e-8 K_n:
    the rotation in the wall): (lambda (M,), vectors (2 N_live, M), live dof mask (2 N))."""
    s = jamkit.system.System(p.at_rest())
    H, ratt = elastic_hessian(s)
    live = np.repeat(~ratt, 2)
    lam, vec = np.linalg.eigh(H.toarray()[np.ix_(live, live)])
    keep = np.abs(lam) > 1e-8 * p.law.kn
    return lam[keep], vec[:, keep], live


def test_settled_results_meet_the_rule_and_agree_with_fire_to_its_tolerance(monkeypatch, shrunk):
    """With the default K and switch the trigger fires (Newton iterations > 0, fewer FIRE steps) and the
    result meets the stopping rule: max |F| <= tol fbar. FIRE alone's result meets it too, so the two
    residual force vectors differ by at most 2 sqrt(N_live) tol fbar (2-norm), and to first order
    the positions (off the rattlers and the zero modes) by that over the smallest non-zero stiffness
    lambda_min of the Hessian; allowed: twice that (the overlap law's curvature), a bound fixed before
    looking. Planted: the trigger never firing in numba_fast (``due = False``); failed here."""
    log = attempts_of(monkeypatch)
    tol = C.DEFAULT_TOL
    q, rep = jamkit.relax(shrunk, SETTLED, tol)
    q0, rep0 = jamkit.relax(shrunk, Fire(newton=False), tol)
    assert log and log[-1] and rep.newton_iterations > 0 and rep.steps < rep0.steps
    assert rep.residual <= tol and rep0.residual <= tol
    assert rep.max_force <= tol * rep.mean_contact_force
    lam, vec, live = _live_modes(q0)
    assert lam.min() > 0  # a stable packing: the bound below means something
    n_live = int(live.sum()) // 2
    bound = 2.0 * 2.0 * np.sqrt(n_live) * tol * rep0.mean_contact_force / lam.min()
    dx = (q.positions - q0.positions).ravel()[live]
    assert np.linalg.norm(vec.T @ dx) <= bound
