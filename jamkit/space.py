"""The teaching facade: a pymunk-like :class:`Space` on top of jamkit's pure core.

A Space owns one :class:`~jamkit.packing.Packing` (its dynamic disks), its static and kinematic scenery
and an :class:`~jamkit.events.EventHandlers` registry. ``step`` moves it by one of two contact
strategies:

* the default **scale-free soft contacts** (:mod:`jamkit.soft`, anchored on Box2D v3's soft step): the
  contact frequency follows from the scene's speeds and radii, stiffness and damping from each pair's
  mass and materials (pymunk's elasticity and friction product rule), with substeps inside every
  ``step(dt)``, so a pymunk script runs at pymunk's scale with nothing to tune;
* **the paper's law** (``law=jamkit.LinearContact(...)``, or a Space built from a packing):
  :func:`jamkit.dynamics.verlet_step` on a :class:`~jamkit.system.System`, dt checked against 2/omega_max.

Relaxation and compression (:func:`jamkit.relax`, :func:`jamkit.protocols.compress`) and
:func:`jamkit.measure` always use the packing's LinearContact; every method then reports what changed.

Two ways in, one state:

* **pymunk idioms** for small scenes: :class:`~jamkit.bodies.Body`, :class:`~jamkit.bodies.Circle`,
  :class:`~jamkit.bodies.Segment`, :meth:`Space.add`, :meth:`Space.remove`, ``body.position`` etc.,
  :meth:`Space.on_collision` with ``f(arbiter, space, data)`` callbacks,
  :meth:`Space.add_post_step_callback`, :attr:`Space.gravity`, :attr:`Space.damping`,
  :meth:`Space.step`, :meth:`Space.debug_draw`;
* the **bulk array API** for large scenes: ``Space(packing)``, :meth:`Space.add_disks`,
  :meth:`Space.on` with Box2D-style event arrays, :meth:`Space.relax`, :meth:`Space.compress_to`.

Every disk has a Body and a Circle (made for it when it came in through the array API), in disk order.
Units: the scene's own with the soft contacts; with the paper's law lengths in small-disk diameters d_S,
forces in K_n d_S, time in the unit of the packing's velocities (t0 = sqrt(m_S / K_n) is
``space.packing.time_unit``).
"""

from __future__ import annotations

import math
from typing import Callable

import numpy as np

from .bodies import Arbiter, Body, Circle, ContactPoint, Shape, Vec2, Wall
from .boundary import KERNEL_CIRCLE, Boundary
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
from .soft import engine as soft_engine
from .soft.plane import Plane
from .soft.rule import SoftContact, contact_frequency, scene_speed, substeps
from .stability import check_time_step
from .system import System

__all__ = ["Space"]


class Space:
    """A packing you can step, relax, compress and watch, with pymunk-style objects and callbacks.

    Parameters
    ----------
    packing : a :class:`~jamkit.packing.Packing` to start from (its law is the paper's, used by
        ``step`` too), or None to add disks later with :meth:`add` or :meth:`add_disks`.
    boundary : :class:`~jamkit.CircularWall` or :class:`~jamkit.PeriodicBox` (only without ``packing``);
        None: the unbounded plane, as pymunk's Space (build walls from ``Segment`` scenery).
    law : None (default): ``step`` uses the scale-free soft contacts, :class:`jamkit.soft.SoftContact`
        (pass one to change its overlap or substeps) and the shapes' own materials; or
        :class:`~jamkit.LinearContact`: ``step`` uses the paper's law for every pair.
    kernel : force kernel for every call, 'numba' (default when it imports) or 'numpy' (the readable
        reference; slow for the soft contacts' many substeps).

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
                 "_open_arbiters", "_seen", "wall", "static_body", "_contact", "_omega", "_scenery",
                 "_kinematic", "_spins", "_locked", "_deferred", "_post_step", "_ignored", "_last_step")

    def __init__(self, packing: Packing | None = None, *, boundary: Boundary | None = None,
                 law: LinearContact | SoftContact | None = None, kernel: str | None = None) -> None:
        if packing is not None:
            if not isinstance(packing, Packing):
                raise InputError(f"Space(packing) needs a jamkit.Packing, got {type(packing).__name__}.")
            if boundary is not None or law is not None:
                raise InputError("give either a packing or a boundary (and law), not both: the packing "
                                 "already carries its boundary and law.")
            boundary, law = packing.boundary, packing.law
        if boundary is not None and not isinstance(boundary, Boundary):
            raise InputError("boundary must be a jamkit boundary: one of jamkit.CircularWall, jamkit.PeriodicBox "
                             "(or none: an unbounded plane, as pymunk's Space).")
        if law is not None and not isinstance(law, (LinearContact, SoftContact)):
            raise InputError("law must be a jamkit.LinearContact (the paper's law) or a jamkit.soft.SoftContact "
                             "(the default scale-free contacts).")
        if kernel is not None and kernel not in KERNELS:
            raise InputError(f"unknown kernel {kernel!r}; choose one of {', '.join(map(repr, KERNELS))}.")
        #: The contact strategy of ``step``: SoftContact (scale-free, the shapes' materials) unless the
        #: Space was given the paper's LinearContact (or a packing, which carries one).
        self._contact = law if isinstance(law, SoftContact) else SoftContact() if law is None else None
        self._packing = packing
        self._boundary = boundary if boundary is not None else Plane()
        self._law = law if isinstance(law, LinearContact) else LinearContact()
        self.kernel = kernel
        self.handlers = EventHandlers()
        self._started = False
        self._jammed = False
        self.time = 0.0
        self._bodies: list[Body] = []
        self._index: dict[Body, int] = {}
        self._angles = np.zeros(0)
        self._spins = np.zeros(0)
        self._pending: list[Body] = []
        self._gravity = np.zeros(2)
        self._damping = 1.0
        self._collision: dict[tuple, dict] = {}
        self._open_arbiters: set = set()
        self._seen: Packing | None = None  # the last state whose contacts were dispatched
        self._omega = 0.0  # the soft contacts' frequency, raised (never lowered) as the scene speeds up
        self._scenery: list[Shape] = []  # static and kinematic shapes, in the order added
        self._kinematic: list[Body] = []  # static and kinematic bodies added (their shapes' owners)
        self._locked = False  # True while callbacks run: changes to the Space wait until they return
        self._deferred: list = []
        self._post_step: dict = {}
        self._ignored: set = set()  # contacts a begin callback declined, until they separate
        self._last_step: tuple | None = None
        #: The boundary as a shape: the partner of every disk-wall contact in an :class:`Arbiter`.
        self.wall = Wall()
        #: pymunk's static body: attach static scenery to it (``Segment(space.static_body, a, b, r)``).
        self.static_body = Body(body_type=Body.STATIC)
        self.static_body._space = self
        if packing is not None:
            self._adopt_disks(packing.n)

    @property
    def soft(self) -> bool:
        """Whether ``step`` uses the scale-free soft contacts (True unless the Space was given the paper's
        :class:`~jamkit.LinearContact`, directly or through a packing)."""
        return self._contact is not None

    @property
    def contact_frequency(self) -> float:
        """omega_c of the soft contacts (rad per time unit; :mod:`jamkit.soft.rule`), 0 before the first
        step and for the paper's law."""
        return self._omega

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
        self._spins = np.concatenate((self._spins, np.zeros(k)))

    @property
    def bodies(self) -> list:
        """The bodies in the Space, in disk order (body k is disk k of :attr:`packing`)."""
        return list(self._bodies)

    @property
    def shapes(self) -> list:
        """The shapes in the Space: the disks' circles in disk order, then the static and kinematic
        scenery in the order added."""
        return [b._shape for b in self._bodies] + list(self._scenery)

    def _index_of(self, body: Body) -> int:
        return self._index[body]

    def _row(self, name: str, k: int):
        p = self.packing
        if name == "positions":
            return p.positions[k]
        if name == "velocities":
            return np.zeros(2) if p.velocities is None else p.velocities[k]
        if self.soft:  # spins of the soft contacts live beside the packing (its law is frictionless)
            return self._spins[k]
        return 0.0 if p.spins is None else p.spins[k]  # spins

    def _set_row(self, name: str, k: int, value) -> None:
        p = self.packing
        if name == "spins" and self.soft:
            self._spins[k] = value
            return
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
        """Add bodies and shapes (pymunk: ``space.add(body, circle)``, ``space.add(segment)``).

        A dynamic body's disk appears when both it and its circle are in; its circle's body must be
        added in the same call or before (as in pymunk). The new disks take the bodies' positions,
        velocities, angles and angular velocities and are appended after the existing disks (indices of
        the others do not change). Static and kinematic bodies and their circles and segments are the
        scenery (``space.static_body`` is always in). Allowed at any time; inside a collision or
        post-step callback the change waits until the callbacks of the step have returned, as in
        pymunk, so the Space is never half changed. Open contacts stay open, and the new disks'
        contacts begin at the next step.

        >>> import jamkit
        >>> space = Space(boundary=jamkit.CircularWall(radius=4.0))
        >>> body = jamkit.Body(); body.position = (1.0, 0.5)
        >>> space.add(body, jamkit.Circle(body, 0.5)); space.n, space.packing.positions.tolist()
        (1, [[1.0, 0.5]])
        """
        if self._locked:
            self._deferred.append((self.add, objects))
            return
        bodies = [o for o in objects if isinstance(o, Body)]
        shapes = [o for o in objects if isinstance(o, Shape)]
        other = [o for o in objects if not isinstance(o, (Body, Shape))]
        if other:
            raise InputError(f"Space.add takes jamkit.Body, jamkit.Circle and jamkit.Segment objects, got "
                             f"{type(other[0]).__name__}" + (" (jamkit has no joints or constraints)." if
                                                            "Joint" in type(other[0]).__name__ or "Spring" in
                                                            type(other[0]).__name__ else "."))
        scenery = [o for o in shapes if o.body._body_type != Body.DYNAMIC]
        circles = [o for o in shapes if o.body._body_type == Body.DYNAMIC]
        if scenery and not self.soft:
            raise InputError("static and kinematic shapes collide through the Space's default soft contacts; "
                             "this Space follows the paper's law (law=jamkit.LinearContact(...)). Create it "
                             "without law= to add scenery.")
        if not self.soft and any(c.has_material for c in circles):
            raise InputError("this Space follows the paper's law for every pair (law=jamkit.LinearContact(...), "
                             "e.g. LinearContact.with_restitution(e, mu=...)); per-shape elasticity and friction "
                             "need the default soft contacts: create the Space without law=.")
        for b in bodies:
            if b._body_type != Body.DYNAMIC:
                if b._space is not None and b._space is not self:
                    raise InputError("this body is already in another Space; remove it first.")
                if b is not self.static_body and b not in self._kinematic:
                    b._space = self
                    self._kinematic.append(b)
                continue
            if b._space is not None or b in self._pending:
                raise InputError("this body is already in a Space; remove it first.")
        for c in scenery:
            if c._space is not None:
                raise InputError("this shape is already in a Space; remove it first.")
            if c.body is not self.static_body and c.body not in self._kinematic:
                raise InputError("add the shape's body too, in the same call or before: space.add(body, shape) "
                                 "(or attach it to space.static_body).")
        for c in scenery:
            c._space = self
            self._scenery.append(c)
        for c in circles:
            if c.body._space is not None:
                raise InputError("this circle is already in a Space; remove it first.")
            if c.body not in bodies and c.body not in self._pending:
                raise InputError("add the circle's body too, in the same call or before: "
                                 "space.add(body, circle).")
        dynamic = [b for b in bodies if b._body_type == Body.DYNAMIC]
        ready = []
        for b in dynamic + list(self._pending):
            if b._shape is not None and b._shape in circles and b not in ready:
                ready.append(b)
        self._pending = [b for b in self._pending + dynamic if b not in ready]
        if ready:
            self._append(ready)

    def add_post_step_callback(self, callback_function, key, *args, **kwargs) -> bool:
        """Call ``callback_function(space, key, *args, **kwargs)`` once, after the current (or next)
        step's collision callbacks have returned (pymunk's post-step callbacks; the place to remove a
        body a collision callback found). One callback per ``key``: returns False (and adds nothing)
        when ``key`` is already waiting, True otherwise.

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

    def _append(self, bodies: list[Body]) -> None:
        pos = np.array([b._position for b in bodies])
        vel = np.array([b._velocity for b in bodies])
        rad = np.array([b._shape.radius for b in bodies])
        spin = np.array([b._angular_velocity for b in bodies])
        if not self.soft and not self._law.frictional and np.any(spin != 0):
            raise InputError("a frictionless Space carries no spins (no torque ever acts on a disk); "
                             "use a law with mu > 0 to spin disks.")
        old_n = self.n
        self._grow(pos, rad, vel if np.any(vel) else None, spin)
        for b in bodies:
            b._space = self
            self._index[b] = len(self._bodies)
            self._bodies.append(b)
        self._angles = np.concatenate((self._angles, [b._angle for b in bodies]))
        self._spins = np.concatenate((self._spins, spin))
        self.handlers.renumber(np.arange(old_n), self.n)

    def _grow(self, pos, rad, vel, spins=None) -> None:
        """Append disks to the packing (the array half of add / add_disks)."""
        k = pos.shape[0]
        p = self._packing
        if p is None:
            extra = dict(spins=spins) if self._law.frictional and not self.soft else {}
            self._packing = Packing(pos, rad, boundary=self._boundary, law=self._law, velocities=vel, **extra)
            return
        old_vel = p.velocities
        if vel is not None or old_vel is not None:
            old_vel = np.zeros((p.n, 2)) if old_vel is None else old_vel
            vel = np.vstack((old_vel, np.zeros((k, 2)) if vel is None else vel))
        extra = {}
        if self._law.frictional and not self.soft:
            new_spins = np.zeros(k) if spins is None else spins
            extra = dict(spins=np.concatenate((p.spins, new_spins)), spring_pairs=p.spring_pairs,
                         spring_vectors=p.spring_vectors, wall_springs=np.vstack((p.wall_springs, np.zeros((k, 2)))))
        self._packing = Packing(np.vstack((p.positions, pos)), np.concatenate((p.radii, rad)),
                                boundary=p.boundary, law=p.law, velocities=vel, **extra)

    def remove(self, *objects) -> None:
        """Remove bodies or circles (either removes its disk); pymunk's ``space.remove``.

        Open contacts of the removed disks end first: ``separate`` callbacks get an arbiter with
        ``is_removal`` True and ``contact_ended`` handlers the state before the removal. The remaining
        disks keep their order (indices above a removed one shift down). Static and kinematic shapes
        (and bodies, with their shapes) are removed the same way. Inside a callback the removal waits
        until the step's callbacks have returned (pymunk: use ``add_post_step_callback``).

        >>> import jamkit
        >>> space = Space(jamkit.Packing([[0, 0], [2, 0]], [0.5, 0.5], boundary=jamkit.PeriodicBox(side=5.0)))
        >>> space.remove(space.bodies[0]); space.n, space.packing.positions.tolist()
        (1, [[2.0, 0.0]])
        """
        if self._locked:
            self._deferred.append((self.remove, objects))
            return
        gone = set()
        scenery = set()
        for o in objects:
            if isinstance(o, Shape) and o.body._body_type != Body.DYNAMIC:
                scenery.add(o)
                continue
            if isinstance(o, Body) and o._body_type != Body.DYNAMIC:
                scenery.update(sh for sh in o._scenery if sh._space is self)
                if o in self._kinematic:
                    self._kinematic.remove(o)
                    o._space = None
                continue
            body = o.body if isinstance(o, Shape) else o
            if not isinstance(body, Body):
                raise InputError(f"Space.remove takes jamkit.Body, jamkit.Circle and jamkit.Segment objects, "
                                 f"got {type(o).__name__}.")
            if body in self._pending:
                self._pending.remove(body)
                continue
            if body._space is not self:
                raise InputError("this body is not in this Space.")
            gone.add(self._index[body])
        if scenery:
            missing = [sh for sh in scenery if sh._space is not self]
            if missing:
                raise InputError("this shape is not in this Space.")
            self._end_arbiters(scenery, self._packing)
            self._scenery = [sh for sh in self._scenery if sh not in scenery]
            for sh in scenery:
                sh._space = None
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
            b._shape._space = None
            b._space = None
        self._bodies = [b for k, b in enumerate(self._bodies) if keep[k]]
        self._index = {b: k for k, b in enumerate(self._bodies)}
        self._angles = self._angles[keep]
        self._spins = self._spins[keep]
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
        self._bodies, self._index, self._angles, self._spins = [], {}, np.zeros(0), np.zeros(0)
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
              removal: bool = False, impulse=None) -> bool:
        """Run the ``phase`` callbacks of contact ``key``; False when one declined the contact (returned
        False or set ``arbiter.process_collision = False``)."""
        keep = True
        with self._callbacks():
            for h, swap in self._matching(*self._types(key)):
                if phase in h:
                    fn, data = h[phase]
                    if self.soft:
                        arb = self._soft_arbiter(key, swap, first, removal, impulse)
                    else:
                        arb = self._arbiter(key, p, c, swap, first, removal)
                    if fn(arb, self, data) is False or not arb.process_collision:
                        keep = False
        return keep

    # --- soft contacts (the default of step) ----------------------------------------------------
    def _soft_scene(self) -> soft_engine.Scene:
        """The Space as the arrays of :mod:`jamkit.soft.engine` (copies; the step writes them back)."""
        n = self.n
        if n:
            p = self._packing
            shapes = [b._shape for b in self._bodies]
            mass = np.array([b.mass for b in self._bodies])
            moment = np.array([b.moment for b in self._bodies])
            disks = dict(x=np.array(p.positions, float), v=(np.zeros((n, 2)) if p.velocities is None
                                                            else np.array(p.velocities, float)),
                         w=np.array(self._spins, float), th=np.array(self._angles, float), r=np.array(p.radii),
                         inv_m=1.0 / mass, inv_i=1.0 / moment, e=np.array([c.elasticity for c in shapes]),
                         mu=np.array([c.friction for c in shapes]), sensor=np.array([bool(c.sensor) for c in shapes]))
        else:
            z2, z1 = np.zeros((0, 2)), np.zeros(0)
            disks = dict(x=z2, v=z2.copy(), w=z1, th=z1.copy(), r=z1.copy(), inv_m=z1.copy(), inv_i=z1.copy(),
                         e=z1.copy(), mu=z1.copy(), sensor=np.zeros(0, bool))
        sc = self._scenery
        ends = [(s._offset, s._offset) if isinstance(s, Circle) else (s._a, s._b) for s in sc]
        moving = [s.body._body_type == Body.KINEMATIC for s in sc]
        scenery = dict(
            la=np.array([a for a, _ in ends], float).reshape(-1, 2),
            lb=np.array([b for _, b in ends], float).reshape(-1, 2),
            rad=np.array([s.radius for s in sc], float), se=np.array([s.elasticity for s in sc], float),
            smu=np.array([s.friction for s in sc], float), ssensor=np.array([bool(s.sensor) for s in sc], bool),
            sc=np.array([s.body._position for s in sc], float).reshape(-1, 2),
            sphi=np.array([s.body._angle for s in sc], float),
            sv=np.array([s.body._velocity if k else (0.0, 0.0) for s, k in zip(sc, moving)], float).reshape(-1, 2),
            sw=np.array([s.body._angular_velocity if k else 0.0 for s, k in zip(sc, moving)], float))
        return soft_engine.Scene(**disks, **scenery, wall=self._soft_container(),
                                 period=self._boundary.period or 0.0)

    def _soft_container(self) -> tuple:
        """The container as the soft contacts see it: (R, elasticity, friction, sensor) of a circular
        wall, R = inf for none (the plane's is an infinite circle; a periodic box has no wall)."""
        code, size = self._boundary.kernel_args
        if not self._boundary.has_wall:
            return (np.inf, 0.0, 0.0)
        if code != KERNEL_CIRCLE:
            raise InputError(f"the soft contacts know circular containers only, not a {self._boundary.kind!r} "
                             "boundary; build its walls from Segment scenery on space.static_body, or step with "
                             "the paper's law (law=jamkit.LinearContact(...)).")
        return (size, self.wall.elasticity, self.wall.friction, self.wall.sensor)

    def _extent(self, sc: soft_engine.Scene) -> float:
        """H: how far the scene reaches along gravity (disks, scenery, container), for the free-fall speed."""
        g = self._gravity
        norm = float(np.hypot(*g))
        if norm == 0.0:
            return 0.0
        pts = [sc.x + sc.r[:, None] * g / norm, sc.x - sc.r[:, None] * g / norm]
        if sc.rad.size:
            a, b, _ = soft_engine.capsule_points(0.0, sc.la, sc.lb, sc.sc, sc.sphi, sc.sv, sc.sw)
            pts += [a, b]
        if np.isfinite(sc.wall[0]):
            pts.append(np.array([g, -g]) * sc.wall[0] / norm)
        h = np.concatenate(pts) @ (g / norm)
        return float(h.max() - h.min()) if h.size else 0.0

    def _step_soft(self, dt: float, n_steps: int) -> ContactEvents:
        """``step`` with the soft contacts: substeps under the rule of :mod:`jamkit.soft.rule`."""
        if self.n:
            self._begin()
        sc = self._soft_scene()
        total = dt * n_steps
        for k, b in enumerate(self._bodies):  # applied forces act as impulses F dt (pymunk's v += F/m dt)
            if b._force.any() or b._torque:
                sc.v[k] += b._force * total * sc.inv_m[k]
                sc.w[k] += b._torque * total * sc.inv_i[k]
            b._force, b._torque = np.zeros(2), 0.0
        if self.n:
            r_min = float(sc.r.min())
            speed = scene_speed(np.hypot(sc.v[:, 0], sc.v[:, 1]), self._gravity, self._extent(sc),
                                sc.kinematic_speed, dt, r_min)
            self._omega = max(self._omega, contact_frequency(speed, r_min, self._contact))
            n_sub, h = substeps(total, self._omega, self._contact)
            disabled = self._pre_solve()
            res = soft_engine.advance(sc, n_sub, h, self._omega, self._gravity, self._damping ** (0.5 * h),
                                      kernel=self.kernel or "numba", disabled=disabled)
            if not np.all(np.isfinite(sc.x)) or not np.all(np.isfinite(sc.v)):
                raise InstabilityError(f"the soft contacts blew up (omega_c = {self._omega:.4g}, substep {h:.3g}); "
                                       "this is a bug, please report the scene.")
            try:
                q = self._packing.replace(positions=sc.x, velocities=sc.v)
            except InputError as exc:
                raise InstabilityError(f"a disk left the container during the step ({exc})") from None
            self._spins, self._angles = sc.w, sc.th
        for b in self._kinematic:
            if b._body_type == Body.KINEMATIC:
                b._position = b._position + b._velocity * total
                b._angle += b._angular_velocity * total
        self.time += total
        if not self.n:
            self._run_deferred()
            return ContactEvents.none()
        self._packing = self._seen = q
        events = self.handlers.update(q)
        self._dispatch_soft(res, post_solve=True)
        return events

    def _space_key(self, key: tuple) -> tuple:
        """An engine contact key as the Space's: (body, body), (body, scenery shape) or (body, wall)."""
        b = self._bodies
        if key[0] == "pair":
            return (b[key[1]], b[key[2]])
        if key[0] == "shape":
            return (b[key[1]], self._scenery[key[2]])
        return (b[key[1]], self.wall)

    def _engine_key(self, key: tuple) -> tuple:
        i = self._index[key[0]]
        other = key[1]
        if other is self.wall:
            return ("wall", i)
        if isinstance(other, Body):
            j = self._index[other]
            return ("pair", min(i, j), max(i, j))
        return ("shape", i, self._scenery.index(other))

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
        touched = {self._space_key(k): v[0] for k, v in res.touched.items()}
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
                    if not self._call("begin", key, None, None, first=True, impulse=touched.get(key)):
                        self._ignored.add(key)
            if post_solve and "post_solve" in phases:
                for key in sorted(set(touched) | now, key=self._order):
                    self._call("post_solve", key, None, None, impulse=touched.get(key))
            if "separate" in phases:
                for key in sorted(ended, key=self._order):
                    self._call("separate", key, None, None, impulse=touched.get(key))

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
        rot = Vec2(1.0, 0.0).rotated(body._angle)
        ends = (other._offset, other._offset) if isinstance(other, Circle) else (other._a, other._b)
        a, b = (np.asarray(body._position) + np.array(Vec2(*e).rotated(rot.angle)) for e in ends)
        e = b - a
        l2 = float(e @ e)
        t = 0.0 if l2 == 0 else min(1.0, max(0.0, float((xi - a) @ e) / l2))
        d = a + t * e - xi
        dist = float(np.hypot(*d))
        n = d / dist if dist > 0 else np.array([0.0, -1.0])
        return xi, ri, n, ri + other.radius - dist, bi.mass

    def _soft_arbiter(self, key: tuple, swap: bool, first: bool, removal: bool, impulse) -> Arbiter:
        xi, ri, n, u, meff = self._soft_geometry(key)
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
        try:
            dt = float(dt)
        except (TypeError, ValueError):
            raise InputError(f"the time step dt must be a positive number, got {dt!r}.") from None
        if not (np.isfinite(dt) and dt > 0):
            raise InputError(f"the time step dt must be a positive number, got {dt!r}.")
        if self._locked:
            raise InputError("step() was called from a collision callback; change the Space there and let the "
                             "step return (or use space.add_post_step_callback).")
        if self.soft:
            return self._step_soft(dt, int(n_steps))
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
    def debug_draw(self, options, *, forces: bool = True, force_scale: float | None = None, legend: bool = False):
        """Draw the Space (pymunk: ``space.debug_draw(options)``).

        ``options`` is either pymunk-style drawing options (anything with ``draw_circle``: jamkit's
        :class:`jamkit.matplotlib_util.DrawOptions` and :class:`jamkit.pygame_util.DrawOptions`, or
        pymunk's own), which draw every shape, the container and the contact points
        (:func:`jamkit.debug_draw.draw_space`; returns None), or a matplotlib Axes. On an Axes a packing
        in a container is drawn as the paper's figures are: disks coloured by species with a line from
        the centre showing each body's angle, the container, and the force network
        (:func:`jamkit.plot.draw_on_axes`; ``force_scale`` is the reference force drawn at the reference
        width, None = the largest force of this state); it returns the
        :class:`~jamkit.plot.Drawing`. A scene with scenery or without a container goes through
        ``matplotlib_util.DrawOptions(ax)`` (returned). Works under any backend (Agg included).

        >>> import jamkit
        >>> from matplotlib.figure import Figure
        >>> s = Space(jamkit.Packing([[-0.45, 0], [0.45, 0]], [0.5, 0.7], boundary=jamkit.CircularWall(radius=1.3)))
        >>> d = s.debug_draw(Figure().add_subplot())
        >>> len(d.disks.get_offsets()), len(d.forces.get_paths())
        (2, 1)
        """
        from .debug_draw import draw_space

        if hasattr(options, "draw_circle"):
            return draw_space(self, options)
        if self._scenery or isinstance(self._boundary, Plane) or self._packing is None:
            from .matplotlib_util import DrawOptions

            drawing = DrawOptions(options)
            draw_space(self, drawing)
            options.set_aspect("equal")
            options.autoscale_view()
            return drawing
        from .plot import draw_on_axes

        return draw_on_axes(options, self.packing, forces=forces, force_scale=force_scale, legend=legend,
                            angles=self._angles, rattlers=False)

    def _contact_points(self) -> list:
        """(point_a, point_b) of every open contact (the collision points the drawing options show)."""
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

    def __repr__(self) -> str:
        if self._packing is None:
            return f"Space(n=0, boundary={self._boundary!r})"
        return f"Space(n={self.n}, rho_v={self.rho_v:.4f}, boundary={self._packing.boundary.kind})"


class CollisionHandler:
    """pymunk 6's collision handler (``space.add_collision_handler(a, b)``): set ``begin``,
    ``pre_solve``, ``post_solve`` or ``separate`` to ``f(arbiter, space, data)``; ``data`` is a dict
    passed to every callback. Writes into the same registry as :meth:`Space.on_collision`."""

    __slots__ = ("_space", "_types", "data")

    def __init__(self, space: Space, types: tuple) -> None:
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

    begin = property(lambda self: self._get("begin"), lambda self, fn: self._set("begin", fn))
    pre_solve = property(lambda self: self._get("pre_solve"), lambda self, fn: self._set("pre_solve", fn))
    post_solve = property(lambda self: self._get("post_solve"), lambda self, fn: self._set("post_solve", fn))
    separate = property(lambda self: self._get("separate"), lambda self, fn: self._set("separate", fn))
