"""The teaching facade: a pymunk-like :class:`Space` on top of jamkit's pure core.

A Space owns one :class:`~jamkit.packing.Packing` and an :class:`~jamkit.events.EventHandlers`
registry; every method calls the same core functions as the command line
(:func:`jamkit.dynamics.verlet_step` on a :class:`~jamkit.system.System`, :func:`jamkit.relax`,
:func:`jamkit.protocols.compress`, :func:`jamkit.measure`) and then reports what changed.

Two ways in, one state:

* **pymunk idioms** for small scenes: :class:`~jamkit.bodies.Body`, :class:`~jamkit.bodies.Circle`,
  :meth:`Space.add`, :meth:`Space.remove`, ``body.position`` etc., :meth:`Space.on_collision` with
  ``f(arbiter, space, data)`` callbacks, :attr:`Space.gravity`, :attr:`Space.damping`,
  :meth:`Space.step`, :meth:`Space.debug_draw`;
* the **bulk array API** for large scenes: ``Space(packing)``, :meth:`Space.add_disks`,
  :meth:`Space.on` with Box2D-style event arrays, :meth:`Space.relax`, :meth:`Space.compress_to`.

Every disk has a Body and a Circle (made for it when it came in through the array API), in disk order.
Events are Box2D style: contacts are compared between the states before and after each call, so
``step(dt, n_steps=k)`` reports the net change over its k steps. Units: lengths in small-disk diameters
d_S, forces in K_n d_S, time in the unit of the packing's velocities (that of
:func:`jamkit.dynamics.integrate`; t0 = sqrt(m_S / K_n) is ``space.packing.time_unit``).
"""

from __future__ import annotations

import math
from typing import Callable

import numpy as np

from .bodies import Arbiter, Body, Circle, ContactPoint, Vec2, Wall
from .boundary import Boundary
from .constants import D_RHO, DEFAULT_METHOD, DEFAULT_PROTOCOL, DEFAULT_TOL
from .dynamics import verlet_step
from .errors import InputError, InstabilityError
from .events import ContactEvents, Event, EventHandlers
from .kernels import KERNELS
from .law import LinearContact
from .measure import Contacts, contacts, is_jammed, measure
from .packing import Packing
from .protocols import compress
from .relax import RelaxReport, relax
from .stability import check_time_step
from .system import System

__all__ = ["Space"]


class Space:
    """A packing you can step, relax, compress and watch, with pymunk-style objects and callbacks.

    Parameters
    ----------
    packing : a :class:`~jamkit.packing.Packing` to start from, or None to add disks later with
        :meth:`add` or :meth:`add_disks` (then ``boundary`` is required).
    boundary : :class:`~jamkit.CircularWall` or :class:`~jamkit.PeriodicBox` (only without ``packing``).
        It is the container pymunk users would build from static segments.
    law : :class:`~jamkit.LinearContact` (only without ``packing``; default ``LinearContact()``).
    kernel : force kernel for every call, 'numba' (default when it imports) or 'numpy'.

    Array-style callbacks: :meth:`on` for ``'contact_began'``, ``'contact_ended'``, ``'static'``
    (a relaxation reached equilibrium) and ``'jammed'`` (first jammed state of a compression); each
    receives one :class:`~jamkit.events.Event`. The first call that looks at contacts reports every
    contact present as began (as pymunk begins shapes that overlap when added); after that, the
    events of a call are the set difference of the contact lists before and after it, and a contact
    ends only after it began. :meth:`close` (or leaving a ``with`` block) ends the open contacts.
    ``space.time`` is the simulated time advanced by :meth:`step` (relaxation and compression are
    quasi-static and do not advance it). Setting an attribute a Space does not have raises
    AttributeError.

    >>> import jamkit
    >>> space = Space(boundary=jamkit.PeriodicBox(side=6.0), kernel="numpy")
    >>> space.add_disks([[1.0, 1.0], [1.8, 1.0]], [0.5, 0.5])
    >>> log = []
    >>> _ = space.on("contact_ended", lambda ev: log.append(ev.pairs.tolist()))
    >>> report = space.relax()
    >>> log, space.n, round(space.rho_v, 4)
    ([[[0, 1]]], 2, 0.0436)
    """

    __slots__ = ("_packing", "_boundary", "_law", "kernel", "handlers", "_started", "_jammed", "time",
                 "_bodies", "_index", "_angles", "_pending", "_gravity", "_damping", "_collision",
                 "_open_arbiters", "_seen", "wall", "static_body")

    def __init__(self, packing: Packing | None = None, *, boundary: Boundary | None = None,
                 law: LinearContact | None = None, kernel: str | None = None) -> None:
        if packing is not None:
            if not isinstance(packing, Packing):
                raise InputError(f"Space(packing) needs a jamkit.Packing, got {type(packing).__name__}.")
            if boundary is not None or law is not None:
                raise InputError("give either a packing or a boundary (and law), not both: the packing "
                                 "already carries its boundary and law.")
            boundary, law = packing.boundary, packing.law
        if boundary is not None and not isinstance(boundary, Boundary):
            raise InputError("boundary must be a jamkit boundary: one of jamkit.CircularWall, jamkit.PeriodicBox.")
        if law is not None and not isinstance(law, LinearContact):
            raise InputError("law must be a jamkit.LinearContact.")
        if kernel is not None and kernel not in KERNELS:
            raise InputError(f"unknown kernel {kernel!r}; choose one of {', '.join(map(repr, KERNELS))}.")
        self._packing = packing
        self._boundary = boundary
        self._law = law if law is not None else LinearContact()
        self.kernel = kernel
        self.handlers = EventHandlers()
        self._started = False
        self._jammed = False
        self.time = 0.0
        self._bodies: list[Body] = []
        self._index: dict[Body, int] = {}
        self._angles = np.zeros(0)
        self._pending: list[Body] = []
        self._gravity = np.zeros(2)
        self._damping = 1.0
        self._collision: dict[tuple, dict] = {}
        self._open_arbiters: set = set()
        self._seen: Packing | None = None  # the last state whose contacts were dispatched
        #: The boundary as a shape: the partner of every disk-wall contact in an :class:`Arbiter`.
        self.wall = Wall()
        #: pymunk's static body; here the boundary has no body, so it is None.
        self.static_body = None
        if packing is not None:
            self._adopt_disks(packing.n)

    # --- bodies and shapes ------------------------------------------------------------------------
    def _adopt_disks(self, k: int) -> None:
        """Make a Body and a Circle for the last k disks of the packing (they came in as arrays)."""
        r = self._packing.radii
        for idx in range(self._packing.n - k, self._packing.n):
            body = Body()
            Circle(body, float(r[idx]))
            body._space = self
            self._index[body] = len(self._bodies)
            self._bodies.append(body)
        self._angles = np.concatenate((self._angles, np.zeros(k)))

    @property
    def bodies(self) -> list:
        """The bodies in the Space, in disk order (body k is disk k of :attr:`packing`)."""
        return list(self._bodies)

    @property
    def shapes(self) -> list:
        """The circles in the Space, in disk order."""
        return [b._shape for b in self._bodies]

    def _index_of(self, body: Body) -> int:
        return self._index[body]

    def _row(self, name: str, k: int):
        p = self.packing
        if name == "positions":
            return p.positions[k]
        if name == "velocities":
            return np.zeros(2) if p.velocities is None else p.velocities[k]
        return 0.0 if p.spins is None else p.spins[k]  # spins

    def _set_row(self, name: str, k: int, value) -> None:
        p = self.packing
        if name == "spins" and not p.law.frictional:
            if value != 0.0:
                raise InputError("a frictionless Space carries no spins (no torque ever acts on a disk); "
                                 "use a law with mu > 0 to spin disks.")
            return
        current = getattr(p, name)
        arr = (np.zeros((p.n, 2)) if current is None else np.array(current, dtype=float))
        arr[k] = value
        self._packing = p.replace(**{name: arr})

    def add(self, *objects) -> None:
        """Add bodies and circles (pymunk: ``space.add(body, circle)``); a disk appears when both are in.

        A circle's body must be added in the same call or before (as in pymunk). The new disks take the
        bodies' positions, velocities, angles and angular velocities and are appended after the
        existing disks (indices of the others do not change). Allowed at any time: open contacts stay
        open, and the new disks' contacts begin at the next step.

        >>> import jamkit
        >>> space = Space(boundary=jamkit.CircularWall(radius=4.0))
        >>> body = jamkit.Body(); body.position = (1.0, 0.5)
        >>> space.add(body, jamkit.Circle(body, 0.5)); space.n, space.packing.positions.tolist()
        (1, [[1.0, 0.5]])
        """
        if self._boundary is None:
            raise InputError("this Space has no boundary; create it as Space(boundary=jamkit.CircularWall("
                             "radius=...)) or Space(boundary=jamkit.PeriodicBox(side=...)).")
        bodies = [o for o in objects if isinstance(o, Body)]
        circles = [o for o in objects if isinstance(o, Circle)]
        other = [o for o in objects if not isinstance(o, (Body, Circle))]
        if other:
            raise InputError(f"Space.add takes jamkit.Body and jamkit.Circle objects, got "
                             f"{type(other[0]).__name__}.")
        for b in bodies:
            if b._space is not None or b in self._pending:
                raise InputError("this body is already in a Space; remove it first.")
        for c in circles:
            if c.body._space is not None:
                raise InputError("this circle is already in a Space; remove it first.")
            if c.body not in bodies and c.body not in self._pending:
                raise InputError("add the circle's body too, in the same call or before: "
                                 "space.add(body, circle).")
        ready = []
        for b in bodies + list(self._pending):
            if b._shape is not None and b._shape in circles and b not in ready:
                ready.append(b)
        self._pending = [b for b in self._pending + bodies if b not in ready]
        if ready:
            self._append(ready)

    def _append(self, bodies: list[Body]) -> None:
        pos = np.array([b._position for b in bodies])
        vel = np.array([b._velocity for b in bodies])
        rad = np.array([b._shape.radius for b in bodies])
        spin = np.array([b._angular_velocity for b in bodies])
        if not self._law.frictional and np.any(spin != 0):
            raise InputError("a frictionless Space carries no spins (no torque ever acts on a disk); "
                             "use a law with mu > 0 to spin disks.")
        old_n = self.n
        self._grow(pos, rad, vel if np.any(vel) else None, spin)
        for b in bodies:
            b._space = self
            self._index[b] = len(self._bodies)
            self._bodies.append(b)
        self._angles = np.concatenate((self._angles, [b._angle for b in bodies]))
        self.handlers.renumber(np.arange(old_n), self.n)

    def _grow(self, pos, rad, vel, spins=None) -> None:
        """Append disks to the packing (the array half of add / add_disks)."""
        k = pos.shape[0]
        p = self._packing
        if p is None:
            extra = dict(spins=spins) if self._law.frictional else {}
            self._packing = Packing(pos, rad, boundary=self._boundary, law=self._law, velocities=vel, **extra)
            return
        old_vel = p.velocities
        if vel is not None or old_vel is not None:
            old_vel = np.zeros((p.n, 2)) if old_vel is None else old_vel
            vel = np.vstack((old_vel, np.zeros((k, 2)) if vel is None else vel))
        extra = {}
        if self._law.frictional:
            new_spins = np.zeros(k) if spins is None else spins
            extra = dict(spins=np.concatenate((p.spins, new_spins)), spring_pairs=p.spring_pairs,
                         spring_vectors=p.spring_vectors, wall_springs=np.vstack((p.wall_springs, np.zeros((k, 2)))))
        self._packing = Packing(np.vstack((p.positions, pos)), np.concatenate((p.radii, rad)),
                                boundary=p.boundary, law=p.law, velocities=vel, **extra)

    def remove(self, *objects) -> None:
        """Remove bodies or circles (either removes its disk); pymunk's ``space.remove``.

        Open contacts of the removed disks end first: ``separate`` callbacks get an arbiter with
        ``is_removal`` True and ``contact_ended`` handlers the state before the removal. The remaining
        disks keep their order (indices above a removed one shift down).

        >>> import jamkit
        >>> space = Space(jamkit.Packing([[0, 0], [2, 0]], [0.5, 0.5], boundary=jamkit.PeriodicBox(side=5.0)))
        >>> space.remove(space.bodies[0]); space.n, space.packing.positions.tolist()
        (1, [[2.0, 0.0]])
        """
        gone = set()
        for o in objects:
            body = o.body if isinstance(o, Circle) else o
            if not isinstance(body, Body):
                raise InputError(f"Space.remove takes jamkit.Body and jamkit.Circle objects, got "
                                 f"{type(o).__name__}.")
            if body in self._pending:
                self._pending.remove(body)
                continue
            if body._space is not self:
                raise InputError("this body is not in this Space.")
            gone.add(self._index[body])
        if not gone:
            return
        p = self.packing
        keep = np.array([k not in gone for k in range(p.n)])
        new_index = np.where(keep, np.cumsum(keep) - 1, -1)
        self._end_arbiters({b for k, b in enumerate(self._bodies) if k in gone}, p)
        self.handlers.renumber(new_index, int(keep.sum()), p)
        for k in sorted(gone):
            b = self._bodies[k]
            b._position, b._velocity = np.array(p.positions[k]), np.array(self._row("velocities", k))
            b._angle, b._angular_velocity = float(self._angles[k]), float(self._row("spins", k))
            b._space = None
        self._bodies = [b for k, b in enumerate(self._bodies) if keep[k]]
        self._index = {b: k for k, b in enumerate(self._bodies)}
        self._angles = self._angles[keep]
        if not keep.any():
            self._packing = None
            return
        extra = {}
        if p.law.frictional:
            sp = p.spring_pairs
            alive = keep[sp[:, 0]] & keep[sp[:, 1]] if sp.size else np.zeros(0, bool)
            extra = dict(spins=p.spins[keep], spring_pairs=new_index[sp[alive]].reshape(-1, 2),
                         spring_vectors=p.spring_vectors[alive], wall_springs=p.wall_springs[keep])
        vel = None if p.velocities is None else p.velocities[keep]
        self._packing = Packing(p.positions[keep], p.radii[keep], boundary=p.boundary, law=p.law,
                                velocities=vel, **extra)

    # --- building from arrays -----------------------------------------------------------------------
    def add_disks(self, positions, radii, velocities=None) -> None:
        """Add disks (positions (k, 2) and radii (k,) in d_S; velocities (k, 2) or None = at rest).

        The bulk form of :meth:`add`: new disks are appended after the existing ones (each gets a Body
        and a Circle), at any time; open contacts stay open.

        >>> import jamkit
        >>> s = Space(boundary=jamkit.CircularWall(radius=3.0))
        >>> s.add_disks([[0.0, 0.0]], [0.5]); s.add_disks([[1.5, 0.0]], [0.7]); s.n
        2
        """
        if self._boundary is None:
            raise InputError("this Space has no boundary; create it as Space(boundary=jamkit.CircularWall("
                             "radius=...)) or Space(boundary=jamkit.PeriodicBox(side=...)).")
        pos = np.asarray(positions, dtype=float).reshape(-1, 2) if np.size(positions) else np.zeros((0, 2))
        rad = np.atleast_1d(np.asarray(radii, dtype=float))
        if pos.shape[0] != rad.shape[0]:
            raise InputError(f"add_disks got {pos.shape[0]} positions but {rad.shape[0]} radii.")
        if pos.shape[0] == 0:
            return
        vel = None if velocities is None else np.asarray(velocities, dtype=float).reshape(-1, 2)
        old_n = self.n
        self._grow(pos, rad, vel)
        self._adopt_disks(pos.shape[0])
        self.handlers.renumber(np.arange(old_n), self.n)

    def set_packing(self, packing: Packing) -> None:
        """Replace the packing: open contacts of the old one end (``contact_ended``) first.

        The bodies of the old disks leave the Space; the new disks get new ones.

        >>> import jamkit
        >>> s = Space(jamkit.Packing([[0, 0]], [0.5], boundary=jamkit.PeriodicBox(side=4.0)))
        >>> s.set_packing(jamkit.Packing([[0, 0], [2, 0]], [0.5, 0.5], boundary=jamkit.PeriodicBox(side=4.0)))
        >>> s.n
        2
        """
        if not isinstance(packing, Packing):
            raise InputError(f"set_packing needs a jamkit.Packing, got {type(packing).__name__}.")
        self.handlers.flush(self._packing)
        if self._packing is not None:
            self._end_arbiters(set(self._bodies), self._packing)
        for b in self._bodies:
            b._space = None
        self._bodies, self._index, self._angles = [], {}, np.zeros(0)
        self._packing, self._boundary, self._law = packing, packing.boundary, packing.law
        self._adopt_disks(packing.n)
        self._started = False
        self._jammed = False
        self.time = 0.0

    def close(self) -> ContactEvents:
        """End every open contact (dispatching ``contact_ended`` and ``separate``); the Space can be
        used again after.

        >>> Space().close().empty
        True
        """
        if self._packing is not None:
            self._end_arbiters(set(self._bodies), self._packing)
        self._seen = None  # the next call reports the contacts present as began again
        return self.handlers.flush(self._packing)

    def __enter__(self) -> "Space":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # --- body forces ------------------------------------------------------------------------------
    @property
    def gravity(self) -> Vec2:
        """Uniform acceleration g (d_S per time unit squared) on every disk: a body force m g in
        :meth:`step` (pymunk's ``space.gravity``; default (0, 0)). Relaxations and compressions are
        of the contact forces alone and ignore it.

        >>> s = Space(); s.gravity = (0, -9.8); s.gravity
        Vec2(x=0.0, y=-9.8)
        """
        return Vec2(*map(float, self._gravity))

    @gravity.setter
    def gravity(self, value) -> None:
        v = np.asarray(value, dtype=float).reshape(-1)
        if v.shape != (2,) or not np.all(np.isfinite(v)):
            raise InputError(f"gravity must be a pair of finite numbers (gx, gy), got {value!r}.")
        self._gravity = v

    @property
    def damping(self) -> float:
        """Fraction of every velocity (and angular velocity) kept after one time unit, as pymunk's
        ``space.damping`` (default 1: no damping; 0.9 loses 10 % per time unit).

        Without other forces :math:`v(t) = v_0\\, d^{\\,t}`, exactly at every step: each step of dt
        multiplies the velocities by :math:`d^{dt/2}` before and after the velocity-Verlet step (a
        symmetric splitting, so positions follow :math:`x_0 + v_0 (1 - d^t) / (-\\ln d)` to O(dt^2)).

        >>> s = Space(); s.damping = 0.9; s.damping
        0.9
        """
        return self._damping

    @damping.setter
    def damping(self, value) -> None:
        d = float(value)
        if not (0.0 <= d <= 1.0):
            raise InputError(f"damping is the fraction of velocity kept per time unit, between 0 and 1; "
                             f"got {value!r} (above 1 it would pump energy in).")
        self._damping = d

    # --- callbacks ------------------------------------------------------------------------------
    def on(self, name: str, fn: Callable[[Event], object] | None = None):
        """Register ``fn(event)`` for ``name`` (see :meth:`jamkit.events.EventHandlers.on`); returns fn.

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
        if pre_solve is not None:
            raise InputError("pre_solve is not available: jamkit contacts are soft springs with no solve "
                             "phase to override; use begin, post_solve or separate.")
        for name, fn in (("begin", begin), ("post_solve", post_solve), ("separate", separate)):
            if fn is not None and not callable(fn):
                raise InputError(f"{name} must be a function f(arbiter, space, data), got {type(fn).__name__}.")
        h = self._collision.setdefault((collision_type_a, collision_type_b), {})
        for name, fn in (("begin", begin), ("post_solve", post_solve), ("separate", separate)):
            if fn is not None:
                h[name] = (fn, data)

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
            n = w.normal[0] if np.any(w.normal[0]) else np.array([1.0, 0.0])
            u = float(w.overlap[0])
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
        return key[0]._shape.collision_type, (self.wall if key[1] is self.wall else key[1]._shape).collision_type

    def _dispatch_collisions(self, p: Packing, post_solve: bool) -> None:
        """Diff the contacts of ``p`` against the open arbiters and call the on_collision handlers."""
        if not self._collision:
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
        order = self._index.get
        for key in sorted(gone, key=lambda k: (order(k[0]), -1 if k[1] is self.wall else order(k[1]))):
            self._call("separate", key, p, None, removal=True)

    def _call(self, phase: str, key: tuple, p: Packing, c: Contacts | None, first: bool = False,
              removal: bool = False) -> None:
        for h, swap in self._matching(*self._types(key)):
            if phase in h:
                fn, data = h[phase]
                fn(self._arbiter(key, p, c, swap, first, removal), self, data)

    # --- state ----------------------------------------------------------------------------------
    @property
    def packing(self) -> Packing:
        """The current packing (immutable; replaced by every step, relaxation and compression state)."""
        if self._packing is None:
            raise InputError("this Space has no disks yet; call add(body, circle) or add_disks(positions, "
                             "radii) first.")
        return self._packing

    @property
    def n(self) -> int:
        """Number of disks (0 before :meth:`add_disks`)."""
        return 0 if self._packing is None else self._packing.n

    @property
    def rho_v(self) -> float:
        """Volume density :math:`\\rho_V = \\sum \\pi r^2 / A^*` (Eq. 5) of the current packing."""
        return self.packing.rho_v

    @property
    def angles(self) -> np.ndarray:
        """(N,) disk angles in radians, advanced by :meth:`step` from the spins (read-only copy)."""
        return self._angles.copy()

    @property
    def contacts(self) -> Contacts:
        """The force-bearing contacts of the current packing (:func:`jamkit.measure.contacts`):
        ``.pairs`` (M, 2), ``.fn`` normal forces (K_n d_S), ``.wall_index`` and ``.wall_fn``."""
        return contacts(self.packing)

    def measure(self, phi: bool = False) -> dict:
        """:func:`jamkit.measure` of the current packing (keys :data:`jamkit.MEASURE_KEYS`).

        >>> import jamkit
        >>> s = Space(jamkit.Packing([[-0.45, 0], [0.45, 0]], [0.5, 0.5], boundary=jamkit.PeriodicBox(side=10.0)))
        >>> s.measure()["n_contacts"]
        1
        """
        return measure(self.packing, phi=phi)

    # --- running --------------------------------------------------------------------------------
    def _begin(self) -> Packing:
        """Mark the Space started and make the registries see the current state (the first call
        dispatches the contacts already present as began)."""
        p = self.packing
        self._started = True
        if p is not self._seen:  # new disks, moved bodies or a first call: report what is there now
            self._after(p)
        return p

    def _after(self, p: Packing, post_solve: bool = False) -> ContactEvents:
        self._packing = self._seen = p
        events = self.handlers.update(p)
        self._dispatch_collisions(p, post_solve)
        return events

    def _inertia(self, p: Packing):
        """Body masses and moments (N,) when some body was given its own, else None (the packing's)."""
        if all(b._mass is None and b._moment is None for b in self._bodies):
            return None
        mass = np.array([b.mass for b in self._bodies])
        moment = np.array([b.moment for b in self._bodies])
        return mass, moment

    def step(self, dt: float, n_steps: int = 1) -> ContactEvents:
        """Advance by ``n_steps`` velocity-Verlet steps of ``dt`` with gravity and damping.

        Each step: velocities times :math:`d^{dt/2}` (:attr:`damping`), one velocity-Verlet step
        (:func:`jamkit.dynamics.verlet_step`) under the contact forces plus the weight m g
        (:attr:`gravity`), velocities times :math:`d^{dt/2}` again. Bodies with their own ``mass`` or
        ``moment`` use them for inertia and weight. With neither gravity, damping nor own masses this is
        :func:`jamkit.dynamics.integrate`, bit for bit. Under gravity alone a free disk follows
        :math:`x_0 + v_0 t + g t^2 / 2` exactly (velocity Verlet integrates a constant force exactly).

        ``dt`` is in the time unit of the velocities, as for ``integrate``; it is checked against the
        stable bound 2/omega_max of the contact network at the start of the call. Contact events
        (:meth:`on`, :meth:`on_collision`) are computed between the states before and after the call,
        Box2D style: a contact that begins and ends within the ``n_steps`` is not reported; use
        ``n_steps=1`` to follow every collision. Returns the events dispatched.

        >>> import jamkit
        >>> p = jamkit.Packing([[0, 0], [1.05, 0]], [0.5, 0.5], boundary=jamkit.PeriodicBox(side=6.0),
        ...                    velocities=[[0.1, 0], [-0.1, 0]])
        >>> s = Space(p, kernel="numpy")
        >>> s.step(0.1, n_steps=5).began.tolist()
        [[0, 1]]
        """
        if isinstance(n_steps, bool) or not isinstance(n_steps, (int, np.integer)) or n_steps < 1:
            raise InputError(f"n_steps must be a positive integer, got {n_steps!r}.")
        dt = float(dt)
        if not (np.isfinite(dt) and dt > 0):
            raise InputError(f"the time step dt must be a positive number, got {dt!r}.")
        p = self._begin()
        inertia = self._inertia(p)
        s = System(p, self.kernel)
        if inertia is None:
            check_time_step(p, dt)
        else:
            mass, moment = inertia
            # omega^2 of M^-1 K scales as 1/m: with M' >= c M, omega'_max <= omega_max / sqrt(c).
            ratio = mass / p.masses
            if s.frictional:
                ratio = np.minimum(ratio, moment / p.inertia)
            c = float(ratio.min())
            try:
                check_time_step(p, dt / math.sqrt(c))
            except InstabilityError:
                raise InstabilityError(f"time step dt = {dt:.4g} is above the stable bound of this contact "
                                       f"network with the bodies' masses (lightest at {c:.3g} x pi r^2); "
                                       f"use a smaller time step.") from None
            s.masses = mass
            s.inv_mass[:, 0] = s.inv_mass[:, 1] = 1.0 / mass
            if s.frictional:
                s.inv_mass[:, 2] = p.radii**2 / moment  # d(omega r)/dt = (tau / r) r^2 / I
        pull = None
        if np.any(self._gravity != 0):
            weight = np.zeros((p.n, s.dof))
            weight[:, :2] = s.masses[:, None] * self._gravity

            def pull(force, vel):
                return force + weight
        keep = self._damping ** (0.5 * dt)
        force, _ = s.forces()
        if pull is not None:
            force = pull(force, s.vel)
        for _ in range(int(n_steps)):
            if keep != 1.0:
                s.vel *= keep
            if s.frictional:
                # The rotation of this step, as verlet_step moves the rotational column: dt v_half.
                self._angles += dt * (s.vel[:, 2] + 0.5 * dt * force[:, 2] * s.inv_mass[:, 2]) / p.radii
            force, _ = verlet_step(s, force, dt, damp=pull)
            if keep != 1.0:
                s.vel *= keep
        self.time += dt * int(n_steps)
        return self._after(s.to_packing(at_rest=False), post_solve=True)

    def relax(self, method: str = DEFAULT_METHOD, tol: float = DEFAULT_TOL, *, max_steps: int = 200_000,
              dt_max: float | None = None, on_limit: str = "raise", damping: str = "local",
              damping_strength: float | None = None) -> RelaxReport:
        """Relax to static equilibrium with :func:`jamkit.relax` (same parameters, the Space's kernel).

        Dispatches the contact events between the states before and after, then ``'static'`` with the
        report when the relaxation converged. Returns the :class:`~jamkit.relax.RelaxReport`. The
        equilibrium is that of the contact forces alone (no gravity), at rest.

        >>> import jamkit
        >>> s = Space(jamkit.Packing([[-0.45, 0], [0.45, 0]], [0.5, 0.5], boundary=jamkit.PeriodicBox(side=10.0)),
        ...           kernel="numpy")
        >>> s.relax().converged
        True
        """
        p = self._begin()
        q, report = relax(p, method=method, tol=tol, kernel=self.kernel, max_steps=max_steps, dt_max=dt_max,
                          on_limit=on_limit, damping=damping, damping_strength=damping_strength)
        self._after(q)
        if report.converged:
            self.handlers.emit("static", q, report=report)
        return report

    def compress_to(self, rho_v: float, d_rho: float = D_RHO, *, protocol: str = DEFAULT_PROTOCOL,
                    adaptive: bool = False, method: str = DEFAULT_METHOD, tol: float = DEFAULT_TOL) -> list:
        """Compress to volume density ``rho_v`` with :func:`jamkit.protocols.compress`; return its states.

        Each yielded ``CompressionState`` becomes the Space's packing in turn; its contact events are
        dispatched, then ``'static'`` when it came out of a converged relaxation, and ``'jammed'``
        (once per Space) at the first state with :func:`jamkit.measure.is_jammed` of its P*.
        ``d_rho`` is the density increment, ``protocol`` 'nonaffine' (the paper's), 'affine' or
        'affine-fixed'; ``adaptive``, ``method`` and ``tol`` as for ``compress``.

        >>> import jamkit
        >>> from jamkit.scenarios import loose
        >>> s = Space(loose(20, seed=1), kernel="numpy")
        >>> jammed = s.on("jammed", lambda ev: print("jammed at", round(ev.packing.rho_v, 3)))
        >>> states = s.compress_to(0.45, 0.025)
        >>> [round(st.rho_v, 3) for st in states]
        [0.4, 0.425, 0.45]
        """
        p = self._begin()
        states = []
        for state in compress(p, rho_v, d_rho, protocol=protocol, adaptive=adaptive, method=method,
                                        tol=tol, kernel=self.kernel):
            self._after(state.packing)
            report = state.relax_report
            if report is not None and report.converged:
                self.handlers.emit("static", state.packing, report=report)
            if not self._jammed and is_jammed(state.measures["p_star"]):
                self._jammed = True
                self.handlers.emit("jammed", state.packing, report=report, measures=state.measures)
            states.append(state)
        return states

    # --- seeing it ----------------------------------------------------------------------------------
    def debug_draw(self, ax, *, forces: bool = True, force_scale: float | None = None, legend: bool = False):
        """Draw the Space on a matplotlib Axes (pymunk: ``space.debug_draw(DrawOptions(ax))``).

        Disks coloured by species with a line from the centre showing each body's angle, the container,
        and the force network (:func:`jamkit.plot.draw_on_axes`; ``force_scale`` is the reference force
        in K_n d_S drawn at the reference width, None = the largest force of this state). Works on any
        Axes, under any backend (Agg included). Returns the :class:`~jamkit.plot.Drawing` (its artists).

        >>> import jamkit
        >>> from matplotlib.figure import Figure
        >>> s = Space(jamkit.Packing([[-0.45, 0], [0.45, 0]], [0.5, 0.7], boundary=jamkit.CircularWall(radius=1.3)))
        >>> d = s.debug_draw(Figure().add_subplot())
        >>> len(d.disks.get_offsets()), len(d.forces.get_paths())
        (2, 1)
        """
        from .plot import draw_on_axes

        return draw_on_axes(ax, self.packing, forces=forces, force_scale=force_scale, legend=legend,
                            angles=self._angles, rattlers=False)

    def __repr__(self) -> str:
        if self._packing is None:
            return f"Space(n=0, boundary={self._boundary!r})"
        return f"Space(n={self.n}, rho_v={self.rho_v:.4f}, boundary={self._packing.boundary.kind})"
