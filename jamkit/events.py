"""Contact events between two states (Box2D style) and a callback registry (pymunk style).

**Representation.** Disk-disk contacts are an (K, 2) int64 array of index pairs ``i < j``, sorted by
the key ``i * N + j`` (:func:`contact_set`); disk-wall contacts of the circular container are a separate
sorted (K_w,) int64 array of disk indices (:func:`wall_contacts`; always empty in a periodic box). A
contact exists when the overlap is positive, u > 0 (Eq. 1): centre distance below r_i + r_j, or
|x_i| + r_i above the container radius R — the criterion of :func:`jamkit.measure.contacts`, so events
and measured contact numbers count the same contacts. Lengths are in small-disk diameters d_S.

**Events.** Between two states the contacts that *began* are those of the second state that the first
lacks, and those that *ended* the converse: set differences of the two contact lists
(:func:`contact_events`). Like Box2D's ``b2World_GetContactEvents``, they are read after a step and
describe the states before and after it, not what happened in between: a contact that opens and closes
within one step is not seen.

**Callbacks.** :class:`EventHandlers` holds callbacks for :data:`EVENT_NAMES` and the set of *open*
contacts, those whose ``contact_began`` it has dispatched. :meth:`EventHandlers.update` diffs a new
state against the open set, so every ``contact_ended`` follows a ``contact_began`` of the same contact
(pymunk's begin/separate pairing); :meth:`EventHandlers.flush` ends all open contacts.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from .constants import CONTACT_OVERLAP
from .errors import InputError
from .neighbors import contact_pairs
from .packing import Packing

__all__ = [
    "EVENT_NAMES", "ContactEvents", "Event", "EventHandlers", "contact_set", "wall_contacts",
    "contact_events", "diff_contacts",
]

#: The events a handler can be registered for.
EVENT_NAMES = ("contact_began", "contact_ended", "static", "jammed")

_EMPTY_PAIRS = np.zeros((0, 2), np.int64)
_EMPTY_INDEX = np.zeros(0, np.int64)


def _frozen(a: np.ndarray) -> np.ndarray:
    a = np.ascontiguousarray(a)
    a.setflags(write=False)
    return a


def contact_set(packing: Packing) -> np.ndarray:
    """Disk-disk contacts of ``packing``: (K, 2) int64 pairs i < j, sorted by i*N + j, with overlap
    u > CONTACT_OVERLAP (1e-9 d_S), the rule of :func:`jamkit.measure.contacts`.

    >>> import jamkit
    >>> p = jamkit.Packing([[0, 0], [0.9, 0], [3, 0]], [0.5, 0.5, 0.5], boundary=jamkit.PeriodicBox(side=8.0))
    >>> contact_set(p).tolist()
    [[0, 1]]
    """
    return contact_pairs(packing.positions, packing.radii, packing.boundary, CONTACT_OVERLAP)


def wall_contacts(packing: Packing) -> np.ndarray:
    """Disks touching the circular container, u = |x| + r - R > CONTACT_OVERLAP: sorted (K_w,) int64 indices.

    Empty for a periodic box (no wall).

    >>> import jamkit
    >>> p = jamkit.Packing([[0, 0], [1.6, 0]], [0.5, 0.5], boundary=jamkit.CircularWall(radius=2.0))
    >>> wall_contacts(p).tolist()
    [1]
    """
    w = packing.boundary.wall_contacts(packing.positions, packing.radii, skin=-CONTACT_OVERLAP)
    return w.index.astype(np.int64)


@dataclass(frozen=True)
class ContactEvents:
    """The contact changes between two states (read-only arrays).

    ``began``, ``ended`` : (k, 2) int64 disk pairs i < j, sorted by i*N + j.
    ``wall_began``, ``wall_ended`` : (k,) int64 sorted indices of disks whose wall contact began/ended.

    >>> e = ContactEvents.none()
    >>> e.empty, e.began.shape
    (True, (0, 2))
    """

    began: np.ndarray = field(default_factory=lambda: _EMPTY_PAIRS)
    ended: np.ndarray = field(default_factory=lambda: _EMPTY_PAIRS)
    wall_began: np.ndarray = field(default_factory=lambda: _EMPTY_INDEX)
    wall_ended: np.ndarray = field(default_factory=lambda: _EMPTY_INDEX)

    def __post_init__(self) -> None:
        for name, ndim in (("began", 2), ("ended", 2), ("wall_began", 1), ("wall_ended", 1)):
            a = np.asarray(getattr(self, name), dtype=np.int64)
            if ndim == 2:
                a = a.reshape(-1, 2) if a.size == 0 else a
                if a.ndim != 2 or a.shape[1] != 2:
                    raise InputError(f"ContactEvents.{name} must have shape (k, 2), got {a.shape}.")
            elif a.ndim != 1:
                raise InputError(f"ContactEvents.{name} must have shape (k,), got {a.shape}.")
            object.__setattr__(self, name, _frozen(a))

    @classmethod
    def none(cls) -> "ContactEvents":
        """No events."""
        return cls()

    @property
    def empty(self) -> bool:
        """True when nothing began or ended."""
        return not (len(self.began) or len(self.ended) or len(self.wall_began) or len(self.wall_ended))

    @property
    def n_began(self) -> int:
        """Number of contacts that began, disk-disk plus disk-wall."""
        return int(len(self.began) + len(self.wall_began))

    @property
    def n_ended(self) -> int:
        """Number of contacts that ended, disk-disk plus disk-wall."""
        return int(len(self.ended) + len(self.wall_ended))


def _keys(pairs: np.ndarray, n: int) -> np.ndarray:
    return pairs[:, 0].astype(np.int64) * n + pairs[:, 1]


def _unkey(keys: np.ndarray, n: int) -> np.ndarray:
    return np.column_stack((keys // n, keys % n)).astype(np.int64).reshape(-1, 2)


def diff_contacts(old_pairs: np.ndarray, new_pairs: np.ndarray, old_wall: np.ndarray, new_wall: np.ndarray,
                  n: int) -> ContactEvents:
    """Events between two contact lists of the same ``n`` disks: began = new \\ old, ended = old \\ new.

    Pairs (K, 2) with i < j are encoded as the integers i*N + j and compared with ``np.setdiff1d``;
    wall lists are disk indices. The outputs are sorted.

    >>> e = diff_contacts(np.array([[0, 1], [1, 2]]), np.array([[1, 2], [0, 3]]), np.array([4]), np.array([]), 5)
    >>> e.began.tolist(), e.ended.tolist(), e.wall_began.tolist(), e.wall_ended.tolist()
    ([[0, 3]], [[0, 1]], [], [4])
    """
    n = int(n)
    old_pairs = np.asarray(old_pairs, np.int64).reshape(-1, 2)
    new_pairs = np.asarray(new_pairs, np.int64).reshape(-1, 2)
    for name, pairs in (("old_pairs", old_pairs), ("new_pairs", new_pairs)):
        if pairs.size and (pairs.min() < 0 or pairs.max() >= n or np.any(pairs[:, 0] >= pairs[:, 1])):
            raise InputError(f"{name} must hold disk index pairs i < j below N = {n}.")
    ok, nk = _keys(old_pairs, n), _keys(new_pairs, n)
    old_wall = np.asarray(old_wall, np.int64).ravel()
    new_wall = np.asarray(new_wall, np.int64).ravel()
    return ContactEvents(
        began=_unkey(np.setdiff1d(nk, ok), n),
        ended=_unkey(np.setdiff1d(ok, nk), n),
        wall_began=np.setdiff1d(new_wall, old_wall),
        wall_ended=np.setdiff1d(old_wall, new_wall),
    )


def contact_events(before: Packing, after: Packing) -> ContactEvents:
    """Contacts that began and ended between two states of the same disks (Box2D-style events).

    ``began`` = contacts of ``after`` missing from ``before``; ``ended`` = the converse; likewise for
    the wall. Both packings must hold the same number of disks (disk k is the same disk in both).

    >>> import jamkit
    >>> box = jamkit.PeriodicBox(side=8.0)
    >>> a = jamkit.Packing([[0, 0], [1.2, 0], [2.1, 0]], [0.5, 0.5, 0.5], boundary=box)
    >>> b = jamkit.Packing([[0, 0], [0.9, 0], [2.1, 0]], [0.5, 0.5, 0.5], boundary=box)
    >>> e = contact_events(a, b)
    >>> e.began.tolist(), e.ended.tolist()
    ([[0, 1]], [[1, 2]])
    """
    if before.n != after.n:
        raise InputError(f"contact events need two states of the same disks; got N = {before.n} and "
                         f"N = {after.n}.")
    return diff_contacts(contact_set(before), contact_set(after), wall_contacts(before), wall_contacts(after),
                         before.n)


@dataclass(frozen=True, eq=False)
class Event:
    """What a handler receives: one argument, the same type for every event.

    ``name`` : one of :data:`EVENT_NAMES`.
    ``packing`` : the state the event belongs to (after the step, relaxation or compression state).
    ``pairs`` (k, 2), ``wall`` (k,) : for contact events, the disk pairs and the disks at the wall whose
        contact began or ended (both sorted; one of them may be empty); empty for other events.
    ``report`` : the :class:`~jamkit.relax.RelaxReport` for 'static' (and 'jammed' when known), else None.
    ``measures`` : the dict of :func:`jamkit.measure.measure` for 'jammed', else None.
    """

    name: str
    packing: Packing
    pairs: np.ndarray = field(default_factory=lambda: _EMPTY_PAIRS)
    wall: np.ndarray = field(default_factory=lambda: _EMPTY_INDEX)
    report: object | None = None
    measures: dict | None = None

    @property
    def count(self) -> int:
        """Number of contacts in this event (disk-disk plus wall)."""
        return int(len(self.pairs) + len(self.wall))


def _check_name(name: str) -> str:
    if name not in EVENT_NAMES:
        raise InputError(f"unknown event {name!r}; valid events are {', '.join(map(repr, EVENT_NAMES))}.")
    return name


class EventHandlers:
    """Callback registry with begin/end pairing (pymunk's begin/separate, on Box2D-style arrays).

    Register with :meth:`on` (also usable as a decorator). Contact callbacks are called once per
    :meth:`update` with the whole array of contacts that began (or ended), never once per contact,
    and only when that array is non-empty; ``contact_began`` callbacks run before ``contact_ended``
    ones. Every handler receives one :class:`Event`.

    The registry remembers the open contacts (the ones whose began it has dispatched), starting from
    none: the first :meth:`update` reports every contact of its packing as began, and from then on
    the events of an update are the set difference between the previous and the new contact lists.
    A contact therefore ends only after it began; :meth:`flush` ends the open ones (call it when the
    packing is replaced or the simulation is over). The pairing is the registry's: a contact handler
    registered while contacts are open will hear those contacts end without having heard them begin,
    so register handlers before the first update.

    >>> import jamkit
    >>> h = EventHandlers()
    >>> log = []
    >>> _ = h.on("contact_began", lambda ev: log.append(("began", ev.pairs.tolist())))
    >>> _ = h.on("contact_ended", lambda ev: log.append(("ended", ev.pairs.tolist())))
    >>> p = jamkit.Packing([[0, 0], [0.9, 0]], [0.5, 0.5], boundary=jamkit.PeriodicBox(side=8.0))
    >>> _ = h.update(p)
    >>> _ = h.flush(p)
    >>> log
    [('began', [[0, 1]]), ('ended', [[0, 1]])]
    """

    def __init__(self) -> None:
        self._handlers: dict[str, list[Callable[[Event], object]]] = {name: [] for name in EVENT_NAMES}
        self._open_pairs = _EMPTY_PAIRS
        self._open_wall = _EMPTY_INDEX
        self._n: int | None = None

    # --- registration ---------------------------------------------------------------------------
    def on(self, name: str, fn: Callable[[Event], object] | None = None):
        """Register ``fn(event)`` for event ``name`` (one of :data:`EVENT_NAMES`); returns ``fn``.

        Without ``fn``, returns a decorator. Unknown names raise :class:`~jamkit.errors.InputError`
        listing the valid ones.

        >>> h = EventHandlers()
        >>> @h.on("static")
        ... def done(event):
        ...     pass
        >>> h.handlers("static") == (done,)
        True
        """
        _check_name(name)
        if fn is None:
            return lambda f: self.on(name, f)
        if not callable(fn):
            raise InputError(f"the handler for {name!r} must be callable (a function taking one Event), "
                             f"got {type(fn).__name__}.")
        self._handlers[name].append(fn)
        return fn

    def off(self, name: str, fn: Callable[[Event], object]) -> None:
        """Remove a handler registered with :meth:`on`.

        >>> h = EventHandlers(); f = h.on("jammed", print); h.off("jammed", f); h.handlers("jammed")
        ()
        """
        _check_name(name)
        try:
            self._handlers[name].remove(fn)
        except ValueError:
            raise InputError(f"{fn!r} is not registered for {name!r}.") from None

    def handlers(self, name: str) -> tuple:
        """The callbacks registered for ``name``, in registration order.

        >>> EventHandlers().handlers("contact_began")
        ()
        """
        return tuple(self._handlers[_check_name(name)])

    # --- dispatch -------------------------------------------------------------------------------
    def emit(self, name: str, packing: Packing, *, report=None, measures: dict | None = None) -> None:
        """Call the handlers of a non-contact event ('static' or 'jammed').

        Contact events are dispatched only by :meth:`update` and :meth:`flush`, which keep the pairing.

        >>> import jamkit
        >>> h = EventHandlers(); seen = []
        >>> _ = h.on("static", lambda ev: seen.append(ev.name))
        >>> h.emit("static", jamkit.Packing([[0, 0]], [0.5], boundary=jamkit.PeriodicBox(side=4.0)))
        >>> seen
        ['static']
        """
        _check_name(name)
        if name in ("contact_began", "contact_ended"):
            raise InputError("contact events are dispatched by EventHandlers.update / flush, which keep "
                             "began and ended paired; emit only 'static' or 'jammed'.")
        self._call(Event(name, packing, report=report, measures=measures))

    def update(self, packing: Packing) -> ContactEvents:
        """Diff the contacts of ``packing`` against the open ones, dispatch, and make them the open set.

        Returns the :class:`ContactEvents` dispatched. The disks must be those of the previous update
        (same N) unless :meth:`renumber` followed them, or :meth:`flush` / :meth:`reset` forgot them.

        >>> import jamkit
        >>> h = EventHandlers()
        >>> p = jamkit.Packing([[0, 0], [0.9, 0]], [0.5, 0.5], boundary=jamkit.PeriodicBox(side=8.0))
        >>> h.update(p).began.tolist(), h.update(p).empty
        ([[0, 1]], True)
        """
        if self._n is not None and packing.n != self._n:
            raise InputError(f"this registry tracks the contacts of {self._n} disks but got a packing of "
                             f"{packing.n}; call renumber() (to follow added or removed disks) or flush() first.")
        pairs, wall = contact_set(packing), wall_contacts(packing)
        events = diff_contacts(self._open_pairs, pairs, self._open_wall, wall, packing.n)
        self._n = packing.n
        self._open_pairs, self._open_wall = _frozen(pairs), _frozen(wall)
        self._dispatch(events, packing)
        return events

    def flush(self, packing: Packing | None = None) -> ContactEvents:
        """End every open contact (dispatching ``contact_ended``) and forget the disks.

        ``packing`` is the state handed to the handlers (the last one seen; may be None only when no
        contact is open).

        >>> EventHandlers().flush().empty
        True
        """
        events = ContactEvents(ended=self._open_pairs, wall_ended=self._open_wall)
        if not events.empty:
            if packing is None:
                raise InputError("flush() needs the last packing to hand to the contact_ended handlers.")
            self._dispatch(events, packing)
        self.reset()
        return events

    def renumber(self, new_index, n_new: int, packing: Packing | None = None) -> ContactEvents:
        """Follow disks that were added or removed: ``new_index[k]`` is old disk k's new index (-1 when
        removed), ``n_new`` the new number of disks.

        Open contacts of removed disks end first (``contact_ended`` with ``packing``, the state before
        the removal, as pymunk calls ``separate`` when a shape is removed); the others are renumbered
        and stay open, so that appending disks or removing some does not make the remaining contacts
        end and begin again. Returns the events dispatched.

        >>> import jamkit
        >>> h = EventHandlers()
        >>> p = jamkit.Packing([[0, 0], [0.9, 0], [1.8, 0]], [0.5] * 3, boundary=jamkit.PeriodicBox(side=8.0))
        >>> _ = h.update(p)
        >>> h.renumber([-1, 0, 1], 2, p).ended.tolist(), h.open_pairs.tolist()
        ([[0, 1]], [[0, 1]])
        """
        m = np.asarray(new_index, np.int64).ravel()
        if self._n is None:
            return ContactEvents.none()
        if m.shape[0] != self._n:
            raise InputError(f"renumber needs one new index per tracked disk ({self._n}), got {m.shape[0]}.")
        pairs, wall = self._open_pairs, self._open_wall
        gone = (m[pairs[:, 0]] < 0) | (m[pairs[:, 1]] < 0) if pairs.size else np.zeros(0, bool)
        wall_gone = m[wall] < 0 if wall.size else np.zeros(0, bool)
        events = ContactEvents(ended=pairs[gone], wall_ended=wall[wall_gone])
        if not events.empty:
            if packing is None:
                raise InputError("renumber() needs the state before the removal for the contact_ended handlers.")
            self._dispatch(events, packing)
        kept = m[pairs[~gone]].reshape(-1, 2)
        kept = np.sort(kept, axis=1)
        kept = kept[np.argsort(_keys(kept, max(int(n_new), 1)), kind="stable")]
        self._open_pairs = _frozen(kept)
        self._open_wall = _frozen(np.sort(m[wall[~wall_gone]]))
        self._n = int(n_new) if int(n_new) > 0 else None
        return events

    def reset(self) -> None:
        """Forget the open contacts without dispatching anything.

        >>> h = EventHandlers(); h.reset(); h.open_pairs.shape
        (0, 2)
        """
        self._open_pairs, self._open_wall, self._n = _EMPTY_PAIRS, _EMPTY_INDEX, None

    @property
    def open_pairs(self) -> np.ndarray:
        """(K, 2) disk pairs whose contact began and has not ended (read-only)."""
        return self._open_pairs

    @property
    def open_wall(self) -> np.ndarray:
        """(K_w,) disks whose wall contact began and has not ended (read-only)."""
        return self._open_wall

    def _dispatch(self, events: ContactEvents, packing: Packing) -> None:
        if len(events.began) or len(events.wall_began):
            self._call(Event("contact_began", packing, events.began, events.wall_began))
        if len(events.ended) or len(events.wall_ended):
            self._call(Event("contact_ended", packing, events.ended, events.wall_ended))

    def _call(self, event: Event) -> None:
        for fn in tuple(self._handlers[event.name]):
            fn(event)
