"""The Newton finish's look-ahead (jamkit.relax.fire: newton_attempt_steps, fire_steps_left), and what an
attempt that does not finish costs FIRE's trajectory: nothing, at any N.

When a scheduled attempt falls due, FIRE first runs W = newton_attempt_steps(N) steps more; the attempt
is then made only if FIRE's fall over those steps says that it needs more than W further steps to reach
tol, and only if the ratio fell over the window at all. These tests hold the driver to that: the attempt
comes exactly W steps after the due point where FIRE is far from done, none comes where FIRE ends just
after the window, whose run is then FIRE alone's bit for bit (a skipped attempt touches nothing), and none
where the ratio rose over the window. The first scenes are a 0.5 % shrink of 300 disks in a box, with
every step count derived from FIRE alone's own count on it; the last is a decompression of a periodic
packing towards vanishing pressure.
"""

from __future__ import annotations

import importlib
import math

import numpy as np
import pytest

import jamkit
from jamkit import constants as C
from jamkit import newton, scenarios
from jamkit.protocols import scale_container
from jamkit.relax import Fire

fire_module = importlib.import_module("jamkit.relax.fire")


@pytest.fixture(scope="module")
def shrink():
    """A 0.5 % shrink of a static packing of 300 disks in a box, and FIRE alone's relaxation of it."""
    p = scale_container(scenarios.dense(300, 0.86, seed=3, boundary="box"), 0.995)
    q, rep = jamkit.relax(p, Fire(newton=False))
    return p, q, rep.steps


def _run(monkeypatch, p, due: int, window: int):
    """Relax ``p`` with attempts due from step ``due`` at any residual and a look-ahead of ``window``
    steps; returns the packing, the report, the steps at which a verdict was made and the attempts."""
    monkeypatch.setattr(C, "NEWTON_AFTER_STEPS", due)
    monkeypatch.setattr(C, "NEWTON_SWITCH", math.inf)
    monkeypatch.setattr(C, "NEWTON_ATTEMPT_STEPS", window)
    verdicts, attempts = [], []
    left, finish = fire_module.fire_steps_left, fire_module.newton_finish
    monkeypatch.setattr(fire_module, "fire_steps_left",
                        lambda first, now, tol: verdicts.append((first[0], now[0])) or left(first, now, tol))
    monkeypatch.setattr(fire_module, "newton_finish",
                        lambda s, criterion, *a: attempts.append(1) or finish(s, criterion, *a))
    q, rep = jamkit.relax(p)
    return q, rep, verdicts, attempts


def test_an_attempt_waits_the_window_where_fire_is_far_from_done(monkeypatch, shrink):
    """Due at a third of FIRE alone's steps with a window of a twentieth: at the window's close FIRE has
    more than half its steps to go (> 10 W) and its ratio has fallen, so the attempt is made, exactly W
    steps after the due point.
    Defects caught: no window (the attempt at the due point), a verdict that never allows an attempt."""
    p, _, alone = shrink
    due, window = alone // 3, alone // 20
    _, _, verdicts, attempts = _run(monkeypatch, p, due, window)
    assert verdicts[0] == (due, due + window)
    assert attempts, "FIRE was far from done: the attempt must be made"


def test_no_attempt_where_fire_ends_just_after_the_window(monkeypatch, shrink):
    """Due 1.25 W before FIRE alone ends (W = 100 steps): the window closes W / 4 before the end, so the
    look-ahead skips the attempt and the run is FIRE alone's, bit for bit, while without the look-ahead
    the attempt is made at the due point. Defects caught: a verdict that always attempts, and a skip that
    disturbs the state (re-entering the segment anywhere but after the kick)."""
    p, q_alone, alone = shrink
    window = 100
    due = alone - window - window // 4
    q, rep, verdicts, attempts = _run(monkeypatch, p, due, window)
    assert verdicts == [(due, due + window)] and not attempts
    assert rep.steps == alone and np.array_equal(q.positions, q_alone.positions)
    _, _, verdicts, attempts = _run(monkeypatch, p, due, 0)
    assert not verdicts and attempts, "without the look-ahead the due attempt is made"


@pytest.mark.parametrize("chunks", [False, True])
def test_a_failed_attempt_leaves_fire_alone_s_run_in_chunks_too(monkeypatch, shrink, chunks):
    """Attempts due every 60 steps from step 60 at any residual, no look-ahead, each made to fail (Newton's
    direction 1024x too long: the first step is cut below NEWTON_FIRST_STEP): every attempt hands FIRE back
    the state, and its run must stay FIRE alone's bit for bit, also where the segment sums its forces in
    two chunks of disks (THREADS_MIN_N lowered to this packing). Defect caught (it was in the driver until
    this test): FIRE carrying on with the forces the attempt recomputed at the restored state, which differ
    from the chunked segment's in the last bits (at N = 20000 that changed the next state)."""
    p, q_alone, alone = shrink
    if chunks:
        monkeypatch.setattr(C, "THREADS_MIN_N", p.n)
        q_alone, rep_alone = jamkit.relax(p, Fire(newton=False))
        alone = rep_alone.steps
    direction = newton.newton_direction
    monkeypatch.setattr(newton, "newton_direction", lambda H, force: 1024.0 * direction(H, force))
    q, rep, _, attempts = _run(monkeypatch, p, 60, 0)
    assert len(attempts) == alone // 60 and rep.newton_iterations == len(attempts)
    assert rep.steps == alone and np.array_equal(q.positions, q_alone.positions)


def test_no_attempt_where_the_ratio_rose_over_the_window(monkeypatch):
    """A periodic packing of 128 disks decompressed towards P* ~ 3e-8 (the pressure search of
    test_vanishing_pressure.py): as FIRE deflates it, the mean contact force falls faster than the largest
    residual force, so the force ratio rises over many windows (thousands of steps per relaxation). No
    attempt may follow a window over which the ratio rose; with the look-ahead as it is, some windows must
    have risen (else the scene tests nothing). Defect caught: a verdict that reads a rise as "far from done"
    (fire_steps_left's inf) and attempts."""
    from test_vanishing_pressure import at_pressure

    events = []
    left, finish = fire_module.fire_steps_left, fire_module.newton_finish
    monkeypatch.setattr(fire_module, "fire_steps_left",
                        lambda first, now, tol: events.append(now[1] >= first[1]) or left(first, now, tol))
    monkeypatch.setattr(fire_module, "newton_finish",
                        lambda s, criterion, *a: events.append("attempt") or finish(s, criterion, *a))
    at_pressure.__wrapped__(128, 5, 3e-8)  # past its cache: the relaxations must run here
    rose = [k for k, e in enumerate(events) if e is True]
    assert rose, "no window over which the ratio rose: the scene tests nothing"
    after_rise = [k for k in rose if k + 1 < len(events) and events[k + 1] == "attempt"]
    assert not after_rise, f"{len(after_rise)} of {len(rose)} windows over which the ratio rose led to an attempt"
