"""Which bodies and shapes a :class:`jamkit.Space` holds: adding, removing, and the disks' rows.

:class:`Membership` is the part of the Space that maps pymunk-style objects onto its state: a dynamic
body and its circle are one row of the Space's :class:`~jamkit.rows.DiskRows` (appended in order;
indices above a removed disk shift down; the packing is built from the rows, and grown or cut by
:mod:`jamkit.surgery`), static and kinematic bodies and their shapes are its scenery, and
``body.position`` and friends read and write those rows (:meth:`DiskRows.read`, :meth:`DiskRows.write`).
Changes made from a collision callback wait until the step's callbacks have returned
(:mod:`jamkit.collisions`).
"""

from __future__ import annotations

import numpy as np

from .bodies import Body, Circle, Shape
from .errors import InputError
from .events import ContactEvents  # noqa: F401  (annotations of the Space's methods)
from .packing import Packing
from .surgery import renumbering

__all__ = ["Membership"]


class Membership:
    """Bodies, shapes and disk rows of a :class:`jamkit.Space` (a mixin: the Space holds the state)."""

    __slots__ = ()

    # --- the disks' rows (jamkit.rows.DiskRows holds them; these read as the Space's own state) -------
    @property
    def _packing(self) -> Packing | None:
        return self._rows.packing()

    @_packing.setter
    def _packing(self, packing: Packing | None) -> None:
        self._rows.load(packing)

    @property
    def _bodies(self) -> list:
        return self._rows.bodies

    @property
    def _index(self) -> dict:
        return self._rows.index

    @property
    def _angles(self) -> np.ndarray:
        return self._rows.angles

    @_angles.setter
    def _angles(self, value: np.ndarray) -> None:
        self._rows.angles = value

    @property
    def _spins(self) -> np.ndarray:
        return self._rows.spins

    @_spins.setter
    def _spins(self, value: np.ndarray) -> None:
        self._rows.spins = value

    # --- bodies and shapes ------------------------------------------------------------------------
    def _adopt_disks(self, k: int) -> None:
        """Make a Body and a Circle for the last k disks of the packing (they came in as arrays)."""
        r = self._rows.packing().radii
        bodies = []
        for idx in range(r.shape[0] - k, r.shape[0]):
            body = Body()
            Circle(body, float(r[idx]))
            bodies.append(body)
        self._enter(bodies)

    def _enter(self, bodies: list, angles=None, spins=None) -> None:
        """The bodies of the last disks appended: their rows are the Space's from now on."""
        self._rows.adopt(bodies, angles, spins)
        for body in bodies:
            body._space, body._rows = self, self._rows

    @property
    def bodies(self) -> list:
        """The bodies in the Space, in disk order (body k is disk k of :attr:`packing`)."""
        return list(self._bodies)

    @property
    def shapes(self) -> list:
        """The shapes in the Space: the disks' circles in disk order, then the static and kinematic
        scenery in the order added."""
        return [b._shape for b in self._bodies] + list(self._scenery)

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

        >>> from jamkit import Space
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
        self._enter(bodies, np.array([b._angle for b in bodies]), spin)
        self.handlers.renumber(np.arange(old_n), self.n)

    def _grow(self, pos, rad, vel, spins=None) -> None:
        """Append disks to the packing (the array half of add / add_disks): :func:`jamkit.surgery.with_disks`,
        the spins of a frictional paper's law carried in it."""
        self._rows.append(pos, rad, vel, spins, boundary=self._boundary, law=self._law,
                          friction=self._law.frictional and not self.soft)

    def remove(self, *objects) -> None:
        """Remove bodies or circles (either removes its disk); pymunk's ``space.remove``.

        Open contacts of the removed disks end first: ``separate`` callbacks get an arbiter with
        ``is_removal`` True and ``contact_ended`` handlers the state before the removal. The remaining
        disks keep their order (indices above a removed one shift down). Static and kinematic shapes
        (and bodies, with their shapes) are removed the same way. Inside a callback the removal waits
        until the step's callbacks have returned (pymunk: use ``add_post_step_callback``).

        >>> from jamkit import Space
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
        self._end_arbiters({b for k, b in enumerate(self._bodies) if k in gone}, p)
        self.handlers.renumber(renumbering(keep), int(keep.sum()), p)
        for b, position, velocity, angle, spin in self._rows.remove(keep):
            b._position, b._velocity, b._angle, b._angular_velocity = position, velocity, angle, spin
            b._shape._space = None
            b._space = b._rows = None

    # --- building from arrays -----------------------------------------------------------------------
    def add_disks(self, positions, radii, velocities=None) -> None:
        """Add disks (positions (k, 2) and radii (k,) in d_S; velocities (k, 2) or None = at rest).

        The bulk form of :meth:`add`: new disks are appended after the existing ones (each gets a Body
        and a Circle), at any time; open contacts stay open.

        >>> from jamkit import Space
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

        >>> from jamkit import Space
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
        for b in self._rows.clear():
            b._space = b._rows = None
        self._packing, self._boundary, self._law = packing, packing.boundary, packing.law
        self._adopt_disks(packing.n)
        self._started = False
        self._jammed = False
        self.time = 0.0
