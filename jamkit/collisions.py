"""The Space's pymunk-style collision callbacks: handlers, arbiters, dispatch, and changes deferred.

:class:`Collisions` is the part of :class:`jamkit.Space` that runs ``on_collision`` handlers
(``begin``, ``pre_solve``, ``post_solve``, ``separate``, with collision types as in pymunk), builds the
:class:`~jamkit.bodies.Arbiter` each receives (from the packing's contacts with the paper's law, from the
soft contacts' step record otherwise), keeps begin and separate paired, and holds every change a
callback makes to the Space (``add``, ``remove``, ``add_post_step_callback``) until the callbacks of the
step have returned. :class:`CollisionHandler` is pymunk 6's handler object over the same registry.
"""

from __future__ import annotations

import math
from typing import Callable

import numpy as np

from .arbiter import Arbiter, ContactPoint
from .bodies import Body, Circle, Vec2
from .errors import InputError
from .events import Event
from .measure import Contacts, contacts
from .packing import Packing
from .soft import engine as soft_engine
from .soft.reference import capsule_offsets

__all__ = ["Collisions", "CollisionHandler"]


class Collisions:
    """Collision callbacks of a :class:`jamkit.Space` (a mixin: the Space holds the state)."""

    __slots__ = ()

    def add_post_step_callback(self, callback_function, key, *args, **kwargs) -> bool:
        """Call ``callback_function(space, key, *args, **kwargs)`` once, after the current (or next)
        step's collision callbacks have returned (pymunk's post-step callbacks; the place to remove a
        body a collision callback found). One callback per ``key``: returns False (and adds nothing)
        when ``key`` is already waiting, True otherwise.

        >>> from jamkit import Space
        >>> s = Space(); s.add_post_step_callback(print, "k"), s.add_post_step_callback(print, "k")
        (True, False)
        """
        if not callable(callback_function):
            raise InputError(f"callback_function must be callable, got {type(callback_function).__name__}.")
        if key in self._post_step:
            return False
        self._post_step[key] = (callback_function, args, kwargs)
        return True

    def _run_deferred(self) -> None:
        """Apply the changes made from callbacks, then the post-step callbacks (each once, in order)."""
        while self._deferred or self._post_step:
            todo, self._deferred = self._deferred, []
            for fn, objects in todo:
                fn(*objects)
            if self._post_step:
                key = next(iter(self._post_step))
                fn, args, kwargs = self._post_step.pop(key)
                fn(self, key, *args, **kwargs)

    def _callbacks(self):
        """A context in which collision callbacks run: changes to the Space wait until it ends."""
        space = self

        class _Lock:
            def __enter__(self_):
                self_.outer = space._locked
                space._locked = True

            def __exit__(self_, *exc):
                space._locked = self_.outer
                if not self_.outer and exc[0] is None:
                    space._run_deferred()
        return _Lock()


    # --- callbacks ------------------------------------------------------------------------------
    def on(self, name: str, fn: Callable[[Event], object] | None = None):
        """Register ``fn(event)`` for ``name`` (see :meth:`jamkit.events.EventHandlers.on`); returns fn.

        >>> from jamkit import Space
        >>> Space().on("teleport", print)
        Traceback (most recent call last):
        ...
        jamkit.errors.InputError: unknown event 'teleport'; valid events are 'contact_began', 'contact_ended', ...
        """
        if name in ("begin", "pre_solve", "post_solve", "separate"):
            raise InputError(f"unknown event {name!r}: pymunk's collision callbacks are registered with "
                             f"space.on_collision({name}=f), f(arbiter, space, data); space.on takes "
                             f"'contact_began', 'contact_ended', 'static' or 'jammed'.")
        return self.handlers.on(name, fn)

    def on_collision(self, collision_type_a: int | None = None, collision_type_b: int | None = None,
                     begin=None, pre_solve=None, post_solve=None, separate=None, data=None) -> None:
        """pymunk 7's ``space.on_collision``: callbacks ``f(arbiter, space, data)`` per contact.

        ``begin`` runs when two shapes start touching (overlap u > 0), ``separate`` when they stop (and
        when a shape is removed or the Space closed, so the two always pair), ``post_solve`` after every
        :meth:`step` for each touching pair. The arbiter (:class:`~jamkit.bodies.Arbiter`) carries
        ``shapes``, ``normal``, contact ``points``, ``overlap`` and the elastic normal ``force``.
        Collision types select the pairs as in pymunk: (None, None) matches every contact, (a, None)
        those with a shape of type a, (a, b) those between types a and b, with ``arbiter.shapes[0]``
        of type a; the most specific handler runs first, and a new call for the same types replaces
        that handler's given phases. The wall is ``space.wall`` (its ``collision_type`` settable).

        Contacts are soft: there is no solve phase to override, so ``pre_solve`` raises InputError.
        Events are read after each call (Box2D style): a contact that begins and ends within one
        ``step(dt, n_steps)`` call is not seen; use n_steps = 1 to follow every collision.

        >>> from jamkit import Space
        >>> import jamkit
        >>> p = jamkit.Packing([[0, 0], [1.05, 0]], [0.5, 0.5], boundary=jamkit.PeriodicBox(side=6.0),
        ...                    velocities=[[0.1, 0], [-0.1, 0]])
        >>> space = Space(p, kernel="numpy"); seen = []
        >>> space.on_collision(begin=lambda arb, sp, data: seen.append((data, round(arb.normal.x, 3))), data="hit")
        >>> _ = space.step(0.1, n_steps=5); seen
        [('hit', 1.0)]
        """
        if collision_type_a is None and collision_type_b is not None:
            raise InputError("collision_type_a can not be None if collision_type_b is not None; swap them.")
        if pre_solve is not None and not self.soft:
            raise InputError("pre_solve is not available with the paper's law (law=jamkit.LinearContact): its "
                             "contacts are springs with no solve phase to override; use begin, post_solve or "
                             "separate, or create the Space without law= (its soft contacts call pre_solve).")
        phases = (("begin", begin), ("pre_solve", pre_solve), ("post_solve", post_solve), ("separate", separate))
        for name, fn in phases:
            if fn is not None and not callable(fn):
                raise InputError(f"{name} must be a function f(arbiter, space, data), got {type(fn).__name__}.")
        h = self._collision.setdefault((collision_type_a, collision_type_b), {})
        for name, fn in phases:
            if fn is not None:
                h[name] = (fn, data)

    def add_collision_handler(self, collision_type_a: int, collision_type_b: int) -> "CollisionHandler":
        """pymunk 6's handler for contacts between two collision types: set its ``begin``,
        ``pre_solve``, ``post_solve`` and ``separate`` (``f(arbiter, space, data)``; ``data`` is the
        handler's dict). The same registry as :meth:`on_collision`."""
        return CollisionHandler(self, (collision_type_a, collision_type_b))

    def add_wildcard_collision_handler(self, collision_type_a: int) -> "CollisionHandler":
        """pymunk 6's handler for every contact of a shape of ``collision_type_a``."""
        return CollisionHandler(self, (collision_type_a, None))

    def add_default_collision_handler(self) -> "CollisionHandler":
        """pymunk 6's handler for every contact."""
        return CollisionHandler(self, (None, None))

    def _matching(self, ta: int, tb: int):
        """Handlers for a contact of types (ta, tb), most specific first, each with the swap flag that
        orders the arbiter's shapes as the handler's types."""
        found = []
        for key, swap in (((ta, tb), False), ((tb, ta), True), ((ta, None), False), ((tb, None), True),
                          ((None, None), False)):
            h = self._collision.get(key)
            if h is not None and all(h is not g for g, _ in found):
                found.append((h, swap))
        return found

    def _arbiter(self, key: tuple, p: Packing, c: Contacts | None, swap: bool, first: bool = False,
                 removal: bool = False) -> Arbiter:
        """The arbiter of contact ``key`` = (body_i, body_j or the wall) in state ``p``."""
        bi, other = key
        i = self._index.get(bi)
        xi, ri = p.positions[i], p.radii[i]
        if other is self.wall:
            # The boundary's wall rule for this one disk, touching or not (a separate event's arbiter).
            w = p.boundary.wall_contacts(xi[None, :], np.array([ri]), skin=math.inf)
            deepest = int(np.argmax(w.overlap))  # a disk in a box's corner touches two walls: the deeper one
            n = w.normal[deepest] if np.any(w.normal[deepest]) else np.array([1.0, 0.0])
            u = float(w.overlap[deepest])
            pa, pb = xi + ri * n, xi + (ri - u) * n
            kn = p.boundary.wall_law(p.law).kn
            shapes = (bi._shape, self.wall)
        else:
            j = self._index.get(other)
            d = p.boundary.displacement(p.positions[j] - xi)
            dist = float(np.hypot(*d))
            n = d / dist
            u = ri + p.radii[j] - dist
            pa, pb = xi + ri * n, xi + d - p.radii[j] * n
            kn = p.law.kn
            shapes = (bi._shape, other._shape)
        f = kn * max(u, 0.0) * n if c is not None else np.zeros(2)
        if swap:
            shapes, n, pa, pb, f = shapes[::-1], -n, pb, pa, -f
        return Arbiter(shapes, Vec2(*map(float, n)), (ContactPoint(Vec2(*map(float, pa)), Vec2(*map(float, pb)),
                                                                  float(-u)),),
                       float(u), Vec2(*map(float, f)), first, removal)

    def _contact_keys(self, c: Contacts) -> set:
        b = self._bodies
        keys = {(b[i], b[j]) for i, j in c.pairs.tolist()}
        keys.update((b[k], self.wall) for k in c.wall_index.tolist())
        return keys

    def _types(self, key: tuple) -> tuple[int, int]:
        other = key[1]._shape if isinstance(key[1], Body) else key[1]  # a disk's body, a scenery shape, the wall
        return key[0]._shape.collision_type, other.collision_type

    def _dispatch_collisions(self, p: Packing, post_solve: bool) -> None:
        """Diff the contacts of ``p`` against the open arbiters and call the on_collision handlers."""
        with self._callbacks():
            self._dispatch_locked(p, post_solve)

    def _dispatch_locked(self, p: Packing, post_solve: bool) -> None:
        if not self._collision:
            return
        if self.soft:  # the contacts present now (a first call, new disks, moved bodies)
            now = set(soft_engine.overlaps(self._soft_scene()))
            self._dispatch_soft(soft_engine.StepContacts({k: (np.zeros(2), None, None) for k in now}, now))
            return
        phases = {name for h in self._collision.values() for name in h}
        c = contacts(p)
        now = self._contact_keys(c)
        began, ended = now - self._open_arbiters, self._open_arbiters - now
        self._open_arbiters = now
        order = self._index.get
        def by_index(keys):
            return sorted(keys, key=lambda k: (order(k[0]), -1 if k[1] is self.wall else order(k[1])))

        if "begin" in phases:
            for key in by_index(began):
                self._call("begin", key, p, c, first=True)
        if post_solve and "post_solve" in phases:
            for key in by_index(now):
                self._call("post_solve", key, p, c)
        if "separate" in phases:
            for key in by_index(ended):
                self._call("separate", key, p, None)

    def _end_arbiters(self, bodies: set, p: Packing) -> None:
        """``separate`` (is_removal) for the open arbiters of ``bodies``, in state ``p``."""
        gone = {k for k in self._open_arbiters if k[0] in bodies or k[1] in bodies}
        self._open_arbiters -= gone
        self._ignored -= gone
        with self._callbacks():
            for key in sorted(gone, key=self._order):
                self._call("separate", key, p, None, removal=True)

    def _order(self, key: tuple) -> tuple:
        """Sort key of a contact: its first disk, then the wall, the other disk or the scenery shape."""
        other = key[1]
        if other is self.wall:
            return (self._index.get(key[0], -1), -1)
        if isinstance(other, Body):
            return (self._index.get(key[0], -1), self._index.get(other, -1))
        return (self._index.get(key[0], -1), self.n + self._scenery.index(other) if other in self._scenery else 10**9)

    def _call(self, phase: str, key: tuple, p: Packing, c: Contacts | None, first: bool = False,
              removal: bool = False, record=None, ended: bool = False) -> bool:
        """Run the ``phase`` callbacks of contact ``key``; False when one declined the contact (returned
        False or set ``arbiter.process_collision = False``)."""
        keep = True
        with self._callbacks():
            for h, swap in self._matching(*self._types(key)):
                if phase in h:
                    fn, data = h[phase]
                    if self.soft:
                        arb = self._soft_arbiter(key, swap, first, removal, record, ended)
                    else:
                        arb = self._arbiter(key, p, c, swap, first, removal)
                    if fn(arb, self, data) is False or not arb.process_collision:
                        keep = False
        return keep


    def _pre_solve(self) -> frozenset:
        """Run pre_solve for the open contacts; the engine keys of the contacts switched off this step."""
        off = set(self._ignored)
        if any("pre_solve" in h for h in self._collision.values()):
            with self._callbacks():
                for key in sorted(self._open_arbiters, key=self._order):
                    if key in self._open_arbiters and not self._call("pre_solve", key, self._packing, None):
                        off.add(key)
        return frozenset(self._engine_key(k) for k in off if k[0] in self._index and
                         (k[1] is self.wall or k[1] in self._index or k[1] in self._scenery))

    def _dispatch_soft(self, res: soft_engine.StepContacts, post_solve: bool = False) -> None:
        """begin / post_solve / separate from what the contacts did during the step: a contact that
        touched at some substep began (if it was not open), one that does not touch at the end separated;
        so a bounce within one step gets both, in that order."""
        touched = {self._space_key(k): v for k, v in res.touched.items()}
        now = {self._space_key(k) for k in res.touching}
        began = (set(touched) | now) - self._open_arbiters
        ended = (self._open_arbiters | set(touched)) - now
        self._open_arbiters = now
        self._ignored &= now
        if not self._collision:
            return
        phases = {name for h in self._collision.values() for name in h}
        with self._callbacks():
            if "begin" in phases:
                for key in sorted(began, key=self._order):
                    if not self._call("begin", key, None, None, first=True, record=touched.get(key),
                                      ended=key not in now):
                        self._ignored.add(key)
            if post_solve and "post_solve" in phases:
                for key in sorted(set(touched) | now, key=self._order):
                    self._call("post_solve", key, None, None, record=touched.get(key), ended=key not in now)
            if "separate" in phases:
                for key in sorted(ended, key=self._order):
                    self._call("separate", key, None, None, record=touched.get(key))

    def _soft_geometry(self, key: tuple):
        """(x_a, r_a, normal from a to b, overlap u, effective mass) of a contact at the current state."""
        bi, other = key
        i = self._index[bi]
        p = self._packing
        xi, ri = np.array(p.positions[i], float), float(p.radii[i])
        if other is self.wall:
            rr = float(np.hypot(*xi))
            n = xi / rr if rr > 0 else np.array([1.0, 0.0])
            return xi, ri, n, rr + ri - self._soft_container()[0], bi.mass
        if isinstance(other, Body):
            j = self._index[other]
            d = self._boundary.displacement(np.array(p.positions[j], float) - xi)
            dist = float(np.hypot(*d))
            return xi, ri, d / dist, ri + float(p.radii[j]) - dist, 1.0 / (1.0 / bi.mass + 1.0 / other.mass)
        body = other.body
        ends = (other._offset, other._offset) if isinstance(other, Circle) else (other._a, other._b)
        a, b = (np.asarray(body._position) + np.array(Vec2(*e).rotated(body._angle)) for e in ends)
        d = -capsule_offsets(xi[None, :], a[None, :], b[None, :])[0]  # from the disk to the shape
        dist = float(np.hypot(*d))
        n = d / dist if dist > 0 else np.array([0.0, -1.0])
        return xi, ri, n, ri + other.radius - dist, bi.mass

    def _soft_arbiter(self, key: tuple, swap: bool, first: bool, removal: bool, record=None,
                      ended: bool = False) -> Arbiter:
        """The arbiter of a soft contact: its current geometry, or, for a contact that touched during the
        step but no longer does (``ended``; begin and post_solve of a bounce within one step), the normal
        and overlap of its last touching substep; ``record`` = (impulse, last normal, last overlap) of
        :class:`~jamkit.soft.engine.StepContacts`."""
        xi, ri, n, u, meff = self._soft_geometry(key)
        if ended and record is not None and record[1] is not None:
            # the engine's normal points from disk i to j of a pair, from the shape (or wall) to the disk
            n = np.asarray(record[1], float) * (1.0 if isinstance(key[1], Body) else -1.0)
            u = float(record[2])
        impulse = None if record is None else record[0]
        f = meff * self._omega ** 2 * max(u, 0.0) * n
        pa, pb = xi + ri * n, xi + (ri - u) * n
        shape_a = key[0]._shape
        shape_b = key[1] if not isinstance(key[1], Body) else key[1]._shape
        # the engine's impulse acts on disk j of a pair, on the disk of a shape or wall contact
        imp = np.zeros(2) if impulse is None else np.asarray(impulse, float)
        imp_b = imp if isinstance(key[1], Body) else -imp
        shapes = (shape_a, shape_b)
        if swap:
            shapes, n, pa, pb, f, imp_b = shapes[::-1], -n, pb, pa, -f, -imp_b
        return Arbiter(shapes, Vec2(*map(float, n)), (ContactPoint(Vec2(*map(float, pa)), Vec2(*map(float, pb)),
                                                                  float(-u)),),
                       float(u), Vec2(*map(float, f)), first, removal, Vec2(*map(float, imp_b)),
                       shape_a.elasticity * shape_b.elasticity, shape_a.friction * shape_b.friction)


    # --- contact keys: the engine's (indices) and the Space's (objects) ----------------------------
    def _space_key(self, key: tuple) -> tuple:
        """An engine contact key as the Space's: (body, body), (body, scenery shape) or (body, wall)."""
        b = self._bodies
        if key[0] == "pair":
            return (b[key[1]], b[key[2]])
        if key[0] == "shape":
            return (b[key[1]], self._scenery[key[2]])
        return (b[key[1]], self.wall)

    def _valid_key(self, key: tuple) -> bool:
        """Whether both partners of a Space contact key are still in the Space."""
        other = key[1]
        return key[0] in self._index and (other is self.wall or other in self._index or other in self._scenery)

    def _engine_key(self, key: tuple) -> tuple:
        """A Space contact key as the engine's: ('pair', i, j) with i < j, ('shape', i, s) or ('wall', i)."""
        i = self._index[key[0]]
        other = key[1]
        if other is self.wall:
            return ("wall", i)
        if isinstance(other, Body):
            j = self._index[other]
            return ("pair", min(i, j), max(i, j))
        return ("shape", i, self._scenery.index(other))

    def contact_points(self) -> list:
        """(point_a, point_b) of every touching contact, each a (2,) array in the scene's length unit: the
        surface points of the two shapes (of the disk and the shape or wall), the collision points that
        ``space.debug_draw(options)`` shows.

        >>> import jamkit
        >>> s = jamkit.Space(jamkit.Packing([[0, 0], [0.9, 0]], [0.5, 0.5], boundary=jamkit.PeriodicBox(side=5.0)))
        >>> [(a.tolist(), b.tolist()) for a, b in s.contact_points()]
        [([0.5, 0.0], [0.4, 0.0])]
        """
        out = []
        if self.soft:
            for key in soft_engine.overlaps(self._soft_scene()):
                xi, ri, n, u, _ = self._soft_geometry(self._space_key(key))
                out.append((xi + ri * n, xi + (ri - u) * n))
            return out
        c = contacts(self.packing)
        p = self.packing
        for i, j in c.pairs.tolist():
            d = p.boundary.displacement(p.positions[j] - p.positions[i])
            n = d / np.hypot(*d)
            out.append((p.positions[i] + p.radii[i] * n, p.positions[j] - p.radii[j] * n))
        return out



class CollisionHandler:
    """pymunk 6's collision handler (``space.add_collision_handler(a, b)``): set ``begin``,
    ``pre_solve``, ``post_solve`` or ``separate`` to ``f(arbiter, space, data)``; ``data`` is a dict
    passed to every callback. Writes into the same registry as :meth:`Space.on_collision`."""

    __slots__ = ("_space", "_types", "data")

    def __init__(self, space: Collisions, types: tuple) -> None:
        self._space = space
        self._types = types
        self.data: dict = {}

    def _set(self, phase: str, fn) -> None:
        if fn is None:
            self._space._collision.get(self._types, {}).pop(phase, None)
            return
        self._space.on_collision(*self._types, data=self.data, **{phase: fn})

    def _get(self, phase: str):
        h = self._space._collision.get(self._types, {})
        return h[phase][0] if phase in h else None

    begin = property(lambda self: self._get("begin"), lambda self, fn: self._set("begin", fn),
                     doc="f(arbiter, space, data) when two shapes of these types start touching (overlap u > 0).")
    pre_solve = property(lambda self: self._get("pre_solve"), lambda self, fn: self._set("pre_solve", fn),
                         doc="f(arbiter, space, data) before a step acts on a touching pair; a pre_solve that declines "
                             "(returns False) switches that contact off "
                             "for the step (soft contacts only).")
    post_solve = property(lambda self: self._get("post_solve"), lambda self, fn: self._set("post_solve", fn),
                          doc="f(arbiter, space, data) after every step while the two shapes touch.")
    separate = property(lambda self: self._get("separate"), lambda self, fn: self._set("separate", fn),
                        doc="f(arbiter, space, data) when the two shapes stop touching (or one is removed).")

