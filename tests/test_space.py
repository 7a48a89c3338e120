"""The teaching facade: collisions seen as paired events, relax fires 'static', compress_to against the
protocol contract (with a fake compress, and with the real one when it imports)."""

from __future__ import annotations

import types

import numpy as np
import pytest

import jamkit
from jamkit.errors import InputError
from jamkit.events import contact_events, contact_set, wall_contacts
from jamkit.measure import is_jammed
from jamkit.protocols import squeeze_to
from jamkit.scenarios import loose
from jamkit.space import Space


def _pairs(a):
    return {tuple(map(int, r)) for r in np.asarray(a).reshape(-1, 2)}


def _recorder(space: Space) -> list:
    log = []
    for name in jamkit.events.EVENT_NAMES:
        space.on(name, lambda ev, name=name: log.append((name, ev)))
    return log


def _head_on(boundary):
    # Two small disks 1.2 d_S apart (surface to surface), closing at 0.2 d_S per unit time.
    return jamkit.Packing([[-1.1, 0.0], [1.1, 0.0]], [0.5, 0.5], boundary=boundary,
                          velocities=[[0.1, 0.0], [-0.1, 0.0]])


@pytest.mark.parametrize("boundary", [jamkit.PeriodicBox(side=10.0), jamkit.CircularWall(radius=4.0)])
def test_head_on_collision_fires_one_began_then_one_ended(boundary):
    p = _head_on(boundary)
    if isinstance(boundary, jamkit.PeriodicBox):
        p = p.replace(positions=p.positions + 5.0)
    space = Space(p, kernel="numpy")
    log = _recorder(space)
    when = []
    for k in range(120):  # contact at t = 6, lasts half a period pi sqrt(m/2) ~ 2; ends by t = 9
        events = space.step(0.1)
        if not events.empty:
            when.append(k)
    names = [name for name, _ in log]
    assert names == ["contact_began", "contact_ended"]
    assert [ev.pairs.tolist() for _, ev in log] == [[[0, 1]], [[0, 1]]]
    assert when[0] < when[1] and 55 <= when[0] <= 61 and when[1] - when[0] in range(15, 25)
    assert space.time == pytest.approx(12.0)
    # Elastic collision: the disks swap velocities (to O(dt^2): the contact starts inside a step).
    v = space.packing.velocities
    assert v[0, 0] == pytest.approx(-0.1, rel=0.01) and v[1, 0] == pytest.approx(0.1, rel=0.01)


def test_wall_bounce_fires_wall_began_then_wall_ended():
    p = jamkit.Packing([[2.0, 0.0]], [0.5], boundary=jamkit.CircularWall(radius=3.0), velocities=[[0.2, 0.0]])
    space = Space(p, kernel="numpy")
    log = _recorder(space)
    for _ in range(60):
        space.step(0.1)
    assert [name for name, _ in log] == ["contact_began", "contact_ended"]
    assert [ev.wall.tolist() for _, ev in log] == [[0], [0]]
    assert all(ev.pairs.shape == (0, 2) for _, ev in log)


def test_many_steps_in_one_call_report_net_change_box2d_style():
    p = _head_on(jamkit.PeriodicBox(side=10.0))
    p = p.replace(positions=p.positions + 5.0)
    space = Space(p, kernel="numpy")
    log = _recorder(space)
    events = space.step(0.1, n_steps=120)  # the whole collision happens inside one call
    assert events.empty and log == []


def test_first_call_reports_contacts_present_as_began():
    p = squeeze_to(loose(20, seed=2, boundary="periodic"), 0.8)
    space = Space(p, kernel="numpy")
    log = _recorder(space)
    space.step(0.01)
    began = [ev for name, ev in log if name == "contact_began"]
    assert _pairs(began[0].pairs) == _pairs(contact_set(p))


def test_relax_fires_contact_events_then_static():
    p = squeeze_to(loose(30, seed=1), 0.86)
    space = Space(p, kernel="numpy")
    log = _recorder(space)
    report = space.relax(tol=1e-6)
    names = [name for name, _ in log]
    assert report.converged and names[-1] == "static" and names.count("static") == 1
    assert log[-1][1].report is report and log[-1][1].packing is space.packing
    assert names[0] == "contact_began"
    # Pairing: the handlers' open set is the contact list of the relaxed state.
    assert _pairs(space.handlers.open_pairs) == _pairs(contact_set(space.packing))
    assert set(space.handlers.open_wall.tolist()) == set(wall_contacts(space.packing).tolist())
    assert space.packing.velocities is None
    ended = space.close()
    assert _pairs(ended.ended) == _pairs(contact_set(space.packing)) and [n for n, _ in log][-1] == "contact_ended"


def test_relax_not_converged_with_flag_does_not_fire_static():
    space = Space(squeeze_to(loose(30, seed=1), 0.9), kernel="numpy")
    log = _recorder(space)
    report = space.relax(max_steps=3, on_limit="flag")
    assert not report.converged and "static" not in [n for n, _ in log]


def test_measure_contacts_and_properties_delegate_to_core():
    p = squeeze_to(loose(25, seed=3), 0.85)
    space = Space(p)
    got, want = space.measure(), jamkit.measure(p)
    assert got.keys() == want.keys()
    assert all(a == b or (a != a and b != b) for a, b in zip(got.values(), want.values()))  # NaN == NaN
    assert space.contacts.pairs.tolist() == jamkit.contacts(p).pairs.tolist()
    assert space.n == 25 and space.rho_v == pytest.approx(0.85)
    assert "Space(n=25" in repr(space)


def test_add_disks_builds_and_validates():
    space = Space(boundary=jamkit.CircularWall(radius=3.0), law=jamkit.LinearContact(mu=0.5), kernel="numpy")
    assert space.n == 0 and "n=0" in repr(space)
    with pytest.raises(InputError, match="add_disks"):
        _ = space.packing
    space.add_disks([[0.0, 0.0]], [0.5])
    space.add_disks([[0.95, 0.0], [-1.0, 0.0]], [0.5, 0.5], velocities=[[0.0, 0.1], [0.0, 0.0]])
    p = space.packing
    assert p.n == 3 and p.spins.shape == (3,) and p.wall_springs.shape == (3, 2)
    assert p.velocities.tolist() == [[0, 0], [0, 0.1], [0, 0]]
    with pytest.raises(InputError, match="positions but"):
        space.add_disks([[0.0, 0.0]], [0.5, 0.5])
    space.step(0.05)
    open_before = _pairs(space.handlers.open_pairs)
    assert open_before == _pairs(contact_set(space.packing)) and (0, 1) in open_before
    # Appending after a step keeps the indices, so the open contacts stay open (no end-and-begin-again).
    ended = []
    space.on("contact_ended", lambda ev: ended.append(ev))
    space.add_disks([[2.0, 0.0]], [0.5])
    assert space.n == 4 and _pairs(space.handlers.open_pairs) == open_before and not ended
    assert len(space.bodies) == 4 and space.bodies[3].position == (2.0, 0.0)
    plane = Space()  # no container: an unbounded plane, as pymunk's Space
    plane.add_disks([[0.0, 0.0]], [0.5])
    assert plane.n == 1 and plane.rho_v == 0.0
    with pytest.raises(InputError, match="not both"):
        Space(p, boundary=jamkit.PeriodicBox(side=5.0))
    with pytest.raises(InputError, match="kernel"):
        Space(kernel="cuda")
    with pytest.raises(InputError, match="n_steps"):
        space.step(0.1, n_steps=0)
    with pytest.raises(InputError, match="dt"):
        space.step(-0.1)


def test_step_rejects_unstable_time_step():
    space = Space(squeeze_to(loose(20, seed=2, boundary="periodic"), 0.9), kernel="numpy")
    with pytest.raises(jamkit.InstabilityError):
        space.step(5.0)


def test_set_packing_and_context_manager_end_open_contacts():
    p = squeeze_to(loose(20, seed=2, boundary="periodic"), 0.8)
    log = []
    with Space(p, kernel="numpy") as space:
        space.on("contact_ended", lambda ev: log.append(_pairs(ev.pairs)))
        space.step(0.01)
        before = space.packing
        q = jamkit.Packing([[0.0, 0.0]], [0.5], boundary=jamkit.PeriodicBox(side=4.0))
        space.set_packing(q)
        assert log[-1] == _pairs(contact_set(before)) and log[-1]
        assert space.n == 1 and space.handlers.open_pairs.shape == (0, 2)
        space.add_disks([[1.0, 0.0]], [0.5])  # allowed again after a new packing
        space.step(0.1)
    assert space.handlers.open_pairs.shape == (0, 2)


# --- compress_to against the protocol contract ------------------------------------------------------

class _FakeState(types.SimpleNamespace):
    pass


def _fake_protocols(calls: list):
    """A stand-in for jamkit.protocols following the contract: yields affinely squeezed states
    (start first), measured with jamkit.measure, with a converged-looking report on the start."""

    def compress(packing, rho_end, d_rho=0.005, *, protocol="nonaffine", adaptive=False, method="fire",
                 tol=1e-6, kernel=None):
        calls.append(dict(rho_end=rho_end, d_rho=d_rho, protocol=protocol, adaptive=adaptive, method=method,
                          tol=tol, kernel=kernel, n=packing.n))
        q, report = jamkit.relax(packing, kernel="numpy")
        yield _FakeState(rho_v=q.rho_v, packing=q, measures=jamkit.measure(q), relax_report=report)
        for rho in np.arange(0.6, rho_end + 1e-9, d_rho):
            s = squeeze_to(q, float(rho))
            yield _FakeState(rho_v=s.rho_v, packing=s, measures=jamkit.measure(s), relax_report=None)

    mod = types.ModuleType("jamkit.protocols")
    mod.compress = compress
    return mod


def test_compress_to_follows_the_contract(monkeypatch):
    calls = []
    monkeypatch.setattr(jamkit.space, "compress", _fake_protocols(calls).compress)
    space = Space(loose(30, seed=5), kernel="numpy")
    log = _recorder(space)
    states = space.compress_to(0.9, 0.1, protocol="affine", adaptive=True, method="damped", tol=1e-5)
    assert calls == [dict(rho_end=0.9, d_rho=0.1, protocol="affine", adaptive=True, method="damped", tol=1e-5,
                          kernel="numpy", n=30)]
    assert [round(s.rho_v, 6) for s in states] == [0.4, 0.6, 0.7, 0.8, 0.9]
    assert space.packing is states[-1].packing
    names = [n for n, _ in log]
    assert names.count("static") == 1  # only the start came out of a (converged) relaxation
    jammed = [ev for n, ev in log if n == "jammed"]
    first = next(s for s in states if is_jammed(s.measures["p_star"]))
    assert len(jammed) == 1 and jammed[0].packing is first.packing and jammed[0].measures is first.measures
    # Contact events of each state are the set differences between consecutive states.
    began = [ev for n, ev in log if n in ("contact_began", "contact_ended")]
    assert began
    assert _pairs(space.handlers.open_pairs) == _pairs(contact_set(states[-1].packing))
    # 'jammed' fires once per Space, even over several compressions.
    space.compress_to(0.95, 0.1)
    assert [n for n, _ in log].count("jammed") == 1


def test_compress_to_events_match_consecutive_states(monkeypatch):
    monkeypatch.setattr(jamkit.space, "compress", _fake_protocols([]).compress)
    space = Space(loose(30, seed=6), kernel="numpy")
    per_state = []
    space.on("contact_began", lambda ev: per_state.append(("b", ev.packing, _pairs(ev.pairs))))
    space.on("contact_ended", lambda ev: per_state.append(("e", ev.packing, _pairs(ev.pairs))))
    states = space.compress_to(0.9, 0.1)
    for before, after in zip(states, states[1:]):
        ref = contact_events(before.packing, after.packing)
        got_b = set().union(*[s for k, p, s in per_state if k == "b" and p is after.packing])
        got_e = set().union(*[s for k, p, s in per_state if k == "e" and p is after.packing])
        assert got_b == _pairs(ref.began) and got_e == _pairs(ref.ended)


def test_compress_to_with_the_real_protocol():
    """The real protocol (an import error in jamkit.protocols fails this test)."""
    space = Space(loose(20, seed=1), kernel="numpy")
    log = _recorder(space)
    states = space.compress_to(0.45, 0.025)
    assert [round(s.rho_v, 3) for s in states] == [0.4, 0.425, 0.45]
    assert space.packing is states[-1].packing
    assert [n for n, _ in log].count("static") == len(states)
    assert _pairs(space.handlers.open_pairs) == _pairs(contact_set(space.packing))


def test_the_teaching_facade_imports_no_run_machinery_and_no_space_below_it():
    """Issue 22: the Space sits below the run machinery. Its module-level imports, followed through every
    module they reach, never load jamkit.runs, jamkit.io or jamkit.plot; and the modules the Space is
    built from (bodies, rows, collisions, membership, the soft step, drawing) never import jamkit.space,
    not even for annotations. Defect caught: ``from .plot import draw_on_axes`` at the top of space.py,
    or ``if TYPE_CHECKING: from .space import Space`` in bodies.py."""
    import ast
    from pathlib import Path

    root = Path(jamkit.__file__).parent

    def module_level(name: str) -> set:
        path = root.joinpath(*name.split(".")[1:])
        path = path / "__init__.py" if path.is_dir() else path.with_suffix(".py")
        package = name if path.name == "__init__.py" else name.rpartition(".")[0]
        found = set()
        for node in ast.parse(path.read_text()).body:  # top-level statements only
            if isinstance(node, ast.ImportFrom) and node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                mod = ".".join(base + ([node.module] if node.module else []))
                for alias in node.names:
                    sub = f"{mod}.{alias.name}"
                    exists = root.joinpath(*sub.split(".")[1:]).with_suffix(".py").exists()
                    found.add(sub if exists else mod)
        return found

    reached, todo = set(), ["jamkit.space"]
    while todo:
        name = todo.pop()
        if name not in reached:
            reached.add(name)
            todo.extend(module_level(name) - {"jamkit"})
    assert {"jamkit.relax", "jamkit.soft.engine", "jamkit.rows"} <= reached  # the walk follows imports
    assert not reached & {"jamkit.runs", "jamkit.io", "jamkit.plot"}, sorted(reached)
    parts = ["bodies", "rows", "collisions", "membership", "soft/stepping", "debug_draw", "events"]
    for part in parts:
        text = (root / f"{part}.py").read_text()
        assert "from .space import" not in text and "from ..space import" not in text, part
