"""Disks in and out of a packing (jamkit.surgery) and the Space's rows (jamkit.rows): springs follow
their disks, a moved disk is checked as a Packing checks it, and writing a body's position writes a row."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import jamkit
from jamkit.errors import InputError
from jamkit.surgery import checked_centre, kept_springs, renumbering, with_disks, without_disks

FRICTIONAL = jamkit.LinearContact(mu=0.5)


def _chain(n: int, pairs, box: float = 40.0) -> jamkit.Packing:
    """n disks on a line, 2 d_S apart (disk k at x = 2k + 1), springs on ``pairs`` with vector (id, 0)."""
    pairs = np.array(pairs, dtype=np.int64).reshape(-1, 2)
    return jamkit.Packing(np.column_stack((2.0 * np.arange(n) + 1.0, np.full(n, 1.0))), np.full(n, 0.5),
                          boundary=jamkit.PeriodicBox(side=box), law=FRICTIONAL,
                          spins=0.1 * np.arange(n), spring_pairs=pairs,
                          spring_vectors=np.column_stack((np.arange(len(pairs), dtype=float), np.zeros(len(pairs)))),
                          wall_springs=np.zeros((n, 2)))


def test_removing_a_disk_between_two_springs_ends_both_and_renumbers_the_rest():
    # Disk 1 sits between springs (0, 1) and (1, 2); spring (2, 3) survives as (1, 2).
    p = _chain(4, [[0, 1], [1, 2], [2, 3]])
    q = without_disks(p, np.array([True, False, True, True]))
    assert q.n == 3 and q.positions[:, 0].tolist() == [1.0, 5.0, 7.0]
    assert q.spring_pairs.tolist() == [[1, 2]] and q.spring_vectors.tolist() == [[2.0, 0.0]]
    assert q.spins.tolist() == [0.0, 0.2, pytest.approx(0.3)]
    assert renumbering(np.array([True, False, True, True])).tolist() == [0, -1, 1, 2]


def test_removing_every_disk_leaves_no_packing_and_a_wrong_mask_is_refused():
    p = _chain(2, [[0, 1]])
    assert without_disks(p, np.zeros(2, bool)) is None
    with pytest.raises(InputError, match="one flag per disk"):
        without_disks(p, np.ones(3, bool))


@st.composite
def _springs_and_mask(draw):
    n = draw(st.integers(2, 9))
    all_pairs = [(i, j) for i in range(n) for j in range(i + 1, n)]
    pairs = draw(st.lists(st.sampled_from(all_pairs), unique=True, max_size=len(all_pairs)))
    keep = draw(st.lists(st.booleans(), min_size=n, max_size=n).filter(any))
    return n, sorted(pairs), np.array(keep)


@settings(max_examples=60, deadline=None)
@given(_springs_and_mask())
def test_after_any_removal_each_spring_joins_the_same_two_disks_as_before(case):
    # The disks are told apart by their x positions and the springs by their vectors (id, 0), so the
    # check does not use the renumbering it tests: a spring is kept iff both its disks survive, and a
    # kept spring joins the disks it joined before.
    n, pairs, keep = case
    p = _chain(n, pairs)
    q = without_disks(p, keep)
    x_old, x_new = p.positions[:, 0], q.positions[:, 0]
    assert sorted(x_new.tolist()) == sorted(x_old[keep].tolist())
    expected = {k for k, (i, j) in enumerate(pairs) if keep[i] and keep[j]}
    assert {int(v) for v in q.spring_vectors[:, 0]} == expected
    for (a, b), (sid, _) in zip(q.spring_pairs.tolist(), q.spring_vectors.tolist()):
        i, j = pairs[int(sid)]
        assert (x_new[a], x_new[b]) == (x_old[i], x_old[j])
        assert a < b
    np.testing.assert_array_equal(np.sort(q.spins), np.sort(p.spins[keep]))


def test_kept_springs_of_an_empty_spring_list():
    pairs, vecs = kept_springs(np.zeros((0, 2), np.int64), np.zeros((0, 2)), np.array([True, False]))
    assert pairs.shape == (0, 2) and vecs.shape == (0, 2)


def test_appended_disks_come_last_with_zero_springs_and_velocities_only_when_some_exist():
    p = _chain(3, [[0, 1]])
    q = with_disks(p, np.array([[20.0, 1.0]]), np.array([0.7]), np.array([[0.5, 0.0]]), np.array([2.0]),
                   boundary=p.boundary, law=p.law, friction=True)
    assert q.n == 4 and q.radii.tolist() == [0.5, 0.5, 0.5, 0.7]
    assert q.velocities.tolist() == [[0, 0], [0, 0], [0, 0], [0.5, 0.0]]
    assert q.spins[-1] == 2.0 and q.spring_pairs.tolist() == [[0, 1]] and not q.wall_springs[-1].any()
    frictionless = jamkit.Packing([[0.0, 0.0]], [0.5], boundary=jamkit.PeriodicBox(side=9.0))
    r = with_disks(frictionless, np.array([[3.0, 0.0]]), np.array([0.5]), boundary=frictionless.boundary,
                   law=frictionless.law, friction=False)
    assert r.velocities is None and r.n == 2


@pytest.mark.parametrize("boundary", [jamkit.CircularWall(radius=3.0), jamkit.PeriodicBox(side=6.0),
                                      jamkit.boundaries.SegmentBox.rectangle(6.0, 6.0)])
@pytest.mark.parametrize("target", [(9.0, 0.5), (-7.5, 2.0), (1.0, 0.0), (1.0 + 1e-12, 0.0), (0.5, -0.5)])
def test_a_moved_disk_is_accepted_or_refused_as_a_packing_would_and_stored_as_it_stores_it(boundary, target):
    # The oracle is the Packing itself, built from scratch with the moved disk.
    pos, radii = np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, 1.5]]), np.array([0.5, 0.5, 0.7])
    if boundary.period is not None:
        pos = pos + 3.0
    start = jamkit.Packing(pos, radii, boundary=boundary).positions
    moved = start.copy()
    moved[2] = target
    try:
        expected = jamkit.Packing(moved, radii, boundary=boundary).positions
    except InputError as exc:
        with pytest.raises(InputError) as got:
            checked_centre(start, radii, boundary, 2, target)
        assert str(got.value) == str(exc)
        return
    np.testing.assert_array_equal(checked_centre(start, radii, boundary, 2, target), expected[2])


def test_writing_every_body_position_builds_the_packing_once_when_it_is_read(monkeypatch):
    # Defect caught: a position write that builds a new Packing (O(N) validation each, O(N^2) in all).
    from jamkit.scenarios import dense

    space = jamkit.Space(dense(60, 0.8, seed=2))
    before = space.packing
    built = []
    original = jamkit.Packing.__post_init__
    monkeypatch.setattr(jamkit.Packing, "__post_init__", lambda self: (built.append(1), original(self))[1])
    for body in space.bodies:
        x, y = body.position
        body.position = (x + 1e-3, y)
        assert body.position == (x + 1e-3, y)  # read back at once, from the row
    assert built == []
    after = space.packing
    assert len(built) == 1 and space.packing is after
    np.testing.assert_array_equal(after.positions, before.positions + [1e-3, 0.0])


def test_rows_of_velocity_angle_and_spin_write_one_disk_each():
    p = jamkit.Packing([[-1.0, 0.0], [1.0, 0.0]], [0.5, 0.5], boundary=jamkit.CircularWall(radius=3.0),
                       law=FRICTIONAL)
    space = jamkit.Space(p)
    a, b = space.bodies
    b.velocity, b.angle, b.angular_velocity = (0.25, -0.5), 1.5, 0.75
    q = space.packing
    assert q.velocities.tolist() == [[0.0, 0.0], [0.25, -0.5]] and q.spins.tolist() == [0.0, 0.75]
    assert space.angles.tolist() == [0.0, 1.5] and a.angle == 0.0 and b.angle == 1.5
    with pytest.raises(InputError, match="coincident"):
        b.position = (-1.0, 0.0)
    assert b.position == (1.0, 0.0) and space.packing is q  # a refused write changes nothing


def test_the_body_reaches_no_private_of_the_space():
    # Defect caught: Body reading or writing Space privates (space._row, space._angles, ...) again.
    import re
    from pathlib import Path

    text = (Path(jamkit.__file__).parent / "bodies.py").read_text()
    assert not re.findall(r"_space\._\w+", text)


def test_space_remove_ends_the_springs_of_the_removed_disk_and_keeps_its_last_state():
    p = _chain(4, [[0, 1], [1, 2], [2, 3]])
    space = jamkit.Space(p)
    gone = space.bodies[1]
    space.remove(gone)
    q = space.packing
    assert q.spring_pairs.tolist() == [[1, 2]] and q.spring_vectors[:, 0].tolist() == [2.0]
    assert gone.space is None and gone.position == (3.0, 1.0) and gone.angular_velocity == pytest.approx(0.1)
    assert [b.position.x for b in space.bodies] == [1.0, 5.0, 7.0]
