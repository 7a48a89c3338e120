"""Contact events (Box2D style) and the callback registry (pymunk style): exact small cases and a
property test over random sequences of small moves."""

from __future__ import annotations

import functools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import jamkit
from jamkit.errors import InputError
from jamkit.events import (
    EVENT_NAMES,
    ContactEvents,
    EventHandlers,
    contact_events,
    contact_set,
    diff_contacts,
    wall_contacts,
)
from jamkit.protocols import squeeze_to
from jamkit.scenarios import loose


def _pairs_set(a):
    return {tuple(map(int, row)) for row in np.asarray(a).reshape(-1, 2)}


@functools.lru_cache(maxsize=None)
def _scene(boundary: str) -> jamkit.Packing:
    # 30 disks squeezed affinely to rho_V = 0.8 (no relaxation): many overlaps, some wall contacts.
    return squeeze_to(loose(30, seed=4, boundary=boundary), 0.8)


# --- contact lists -------------------------------------------------------------------------------

def test_contact_set_sorted_pairs_and_periodic_image():
    box = jamkit.PeriodicBox(side=6.0)
    # Disks 0 and 2 touch across the x edge (minimum image), 1 and 3 overlap directly.
    p = jamkit.Packing([[0.2, 3.0], [3.0, 3.0], [5.9, 3.0], [3.0, 3.95]], [0.5] * 4, boundary=box)
    pairs = contact_set(p)
    assert pairs.dtype == np.int64 and pairs.shape == (2, 2)
    assert pairs.tolist() == [[0, 2], [1, 3]]
    assert wall_contacts(p).shape == (0,)


def test_wall_contacts_match_measure_contacts():
    p = _scene("circle")
    assert wall_contacts(p).tolist() == jamkit.contacts(p).wall_index.tolist()
    assert contact_set(p).tolist() == jamkit.contacts(p).pairs.tolist()
    assert wall_contacts(p).size > 0


def test_touching_exactly_is_not_a_contact():
    box = jamkit.PeriodicBox(side=6.0)
    p = jamkit.Packing([[1.0, 1.0], [2.0, 1.0]], [0.5, 0.5], boundary=box)  # u = 0
    assert contact_set(p).shape == (0, 2)


# --- events between two states -------------------------------------------------------------------

@settings(max_examples=60, deadline=None)
@given(st.integers(2, 12).flatmap(lambda n: st.tuples(
    st.just(n),
    st.sets(st.tuples(st.integers(0, n - 1), st.integers(0, n - 1)).filter(lambda t: t[0] < t[1])),
    st.sets(st.tuples(st.integers(0, n - 1), st.integers(0, n - 1)).filter(lambda t: t[0] < t[1])),
    st.sets(st.integers(0, n - 1)), st.sets(st.integers(0, n - 1)))))
def test_diff_contacts_is_the_set_difference(case):
    n, old, new, old_w, new_w = case
    arr = lambda s: np.array(sorted(s), np.int64).reshape(-1, 2)  # noqa: E731
    e = diff_contacts(arr(old), arr(new), np.array(sorted(old_w), np.int64), np.array(sorted(new_w), np.int64), n)
    assert e.began.tolist() == [list(t) for t in sorted(new - old)]
    assert e.ended.tolist() == [list(t) for t in sorted(old - new)]
    assert e.wall_began.tolist() == sorted(new_w - old_w)
    assert e.wall_ended.tolist() == sorted(old_w - new_w)
    assert e.n_began == len(new - old) + len(new_w - old_w)
    assert e.empty == (old == new and old_w == new_w)


def test_diff_contacts_rejects_bad_pairs():
    with pytest.raises(InputError, match="i < j"):
        diff_contacts(np.array([[1, 0]]), np.zeros((0, 2)), [], [], 3)
    with pytest.raises(InputError, match="below N"):
        diff_contacts(np.array([[0, 3]]), np.zeros((0, 2)), [], [], 3)


def test_contact_events_needs_the_same_disks():
    p = _scene("periodic")
    q = jamkit.Packing(p.positions[:-1], p.radii[:-1], boundary=p.boundary)
    with pytest.raises(InputError, match="same disks"):
        contact_events(p, q)


def test_contact_events_arrays_are_read_only_and_typed():
    e = ContactEvents(began=[[0, 1]], wall_ended=[2])
    assert e.began.dtype == np.int64 and not e.began.flags.writeable
    assert e.ended.shape == (0, 2) and e.wall_began.shape == (0,)
    with pytest.raises(InputError, match=r"\(k, 2\)"):
        ContactEvents(began=[0, 1, 2])


@settings(max_examples=25, deadline=None)
@given(boundary=st.sampled_from(["circle", "periodic"]), seed=st.integers(0, 2**16),
       n_moves=st.integers(1, 8), scale=st.floats(0.005, 0.15))
def test_events_of_random_moves_are_set_differences_and_paired(boundary, seed, n_moves, scale):
    """Property: along a sequence of states, the events an EventHandlers dispatches between
    consecutive states are the set differences of their contact lists, and every ended contact is
    open (has begun and not ended) when it ends."""
    p0 = _scene(boundary)
    rng = np.random.default_rng(seed)
    states = [p0]
    for _ in range(n_moves):
        pos = states[-1].positions + scale * rng.standard_normal((p0.n, 2))
        if isinstance(p0.boundary, jamkit.CircularWall):
            # A packing's centres lie within its wall: a move that would carry one out stops at the wall.
            dist = np.hypot(pos[:, 0], pos[:, 1])
            out = dist > p0.boundary.radius
            pos[out] *= (p0.boundary.radius / dist[out])[:, None]
        states.append(states[-1].replace(positions=pos))

    h = EventHandlers()
    open_pairs: set = set()
    open_wall: set = set()
    log = []

    @h.on("contact_began")
    def began(ev):
        new = _pairs_set(ev.pairs)
        assert not (new & open_pairs) and not (set(ev.wall.tolist()) & open_wall)
        open_pairs.update(new)
        open_wall.update(ev.wall.tolist())
        log.append("began")

    @h.on("contact_ended")
    def ended(ev):
        gone = _pairs_set(ev.pairs)
        assert gone <= open_pairs and set(ev.wall.tolist()) <= open_wall
        open_pairs.difference_update(gone)
        open_wall.difference_update(ev.wall.tolist())
        log.append("ended")

    first = h.update(states[0])
    assert _pairs_set(first.began) == _pairs_set(contact_set(states[0])) and first.ended.size == 0
    for before, after in zip(states, states[1:]):
        e = h.update(after)
        a, b = _pairs_set(contact_set(before)), _pairs_set(contact_set(after))
        assert _pairs_set(e.began) == b - a and _pairs_set(e.ended) == a - b
        wa, wb = set(wall_contacts(before).tolist()), set(wall_contacts(after).tolist())
        assert set(e.wall_began.tolist()) == wb - wa and set(e.wall_ended.tolist()) == wa - wb
        ref = contact_events(before, after)
        assert np.array_equal(ref.began, e.began) and np.array_equal(ref.ended, e.ended)
        assert np.array_equal(ref.wall_began, e.wall_began) and np.array_equal(ref.wall_ended, e.wall_ended)
        # The registry's open set is the contact list of the state it saw last.
        assert open_pairs == b == _pairs_set(h.open_pairs)
        assert open_wall == wb == set(h.open_wall.tolist())
    h.flush(states[-1])
    assert not open_pairs and not open_wall
    assert h.open_pairs.shape == (0, 2)
    assert log.count("began") >= 1


# --- registry --------------------------------------------------------------------------------------

def test_unknown_event_lists_valid_names():
    h = EventHandlers()
    with pytest.raises(InputError) as info:
        h.on("collision", print)
    for name in EVENT_NAMES:
        assert repr(name) in str(info.value)
    with pytest.raises(InputError):
        h.handlers("begin")


def test_handler_must_be_callable_and_off_removes():
    h = EventHandlers()
    with pytest.raises(InputError, match="callable"):
        h.on("static", 42)
    f = h.on("static", lambda ev: None)
    assert h.handlers("static") == (f,)
    h.off("static", f)
    assert h.handlers("static") == ()
    with pytest.raises(InputError, match="not registered"):
        h.off("static", f)


def test_decorator_form_and_emit():
    h = EventHandlers()
    seen = []

    @h.on("jammed")
    def jammed(ev):
        seen.append((ev.name, ev.measures))

    assert jammed is not None and h.handlers("jammed") == (jammed,)
    p = _scene("periodic")
    h.emit("jammed", p, measures={"p_star": 1.0})
    assert seen == [("jammed", {"p_star": 1.0})]
    with pytest.raises(InputError, match="paired"):
        h.emit("contact_began", p)


def test_began_dispatched_before_ended_in_one_update():
    box = jamkit.PeriodicBox(side=8.0)
    a = jamkit.Packing([[0, 0], [0.9, 0], [3, 0]], [0.5] * 3, boundary=box)
    b = jamkit.Packing([[0, 0], [2.0, 0], [2.9, 0]], [0.5] * 3, boundary=box)
    h = EventHandlers()
    order = []
    h.on("contact_ended", lambda ev: order.append(("ended", ev.pairs.tolist())))
    h.on("contact_began", lambda ev: order.append(("began", ev.pairs.tolist())))
    h.update(a)
    h.update(b)
    assert order == [("began", [[0, 1]]), ("began", [[1, 2]]), ("ended", [[0, 1]])]


def test_no_callback_for_empty_events_and_size_changes_need_flush():
    p = _scene("circle")
    h = EventHandlers()
    calls = []
    h.on("contact_began", calls.append)
    h.on("contact_ended", calls.append)
    h.update(p)
    assert len(calls) == 1 and calls[0].count == len(contact_set(p)) + len(wall_contacts(p))
    h.update(p)
    assert len(calls) == 1
    q = jamkit.Packing(p.positions[:5], p.radii[:5], boundary=p.boundary)
    with pytest.raises(InputError, match="flush"):
        h.update(q)
    with pytest.raises(InputError, match="last packing"):
        h.flush()
    ended = h.flush(p)
    assert len(calls) == 2 and calls[1].name == "contact_ended" and ended.n_ended == calls[0].count
    h.update(q)  # a fresh start after flush
    assert len(calls) == 3
