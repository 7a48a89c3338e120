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

import numpy as np

from .bodies import Body, Shape, Vec2, Wall
from .boundary import Boundary
from .collisions import CollisionHandler, Collisions  # noqa: F401  (CollisionHandler: re-exported)
from .constants import D_RHO, DEFAULT_METHOD, DEFAULT_PROTOCOL, DEFAULT_TOL
from .dynamics import verlet_step
from .errors import InputError, InstabilityError
from .events import ContactEvents, EventHandlers
from .kernels import KERNELS
from .law import LinearContact
from .measure import Contacts, contacts, is_jammed, measure
from .membership import Membership
from .packing import Packing
from .protocols import compress
from .relax import RelaxReport, relax
from .rows import DiskRows
from .soft.plane import Plane
from .soft.rule import SoftContact
from .soft.stepping import SoftStepping
from .stability import check_time_step
from .system import System

__all__ = ["Space"]


class Space(Membership, Collisions, SoftStepping):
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

    __slots__ = ("_rows", "_boundary", "_law", "kernel", "handlers", "_started", "_jammed", "time",
                 "_pending", "_gravity", "_damping", "_collision", "_open_arbiters", "_seen", "wall", "static_body",
                 "_contact", "_omega", "_scenery", "_kinematic", "_locked", "_deferred", "_post_step", "_ignored",
                 "_placed", "_stepped")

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
        #: The disks: their bodies in disk order, their state arrays and the packing built from them.
        self._rows = DiskRows(spins_beside=self._contact is not None)
        self._packing = packing
        self._boundary = boundary if boundary is not None else Plane()
        self._law = law if isinstance(law, LinearContact) else LinearContact()
        self.kernel = kernel
        self.handlers = EventHandlers()
        self._started = False
        self._jammed = False
        self.time = 0.0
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
        self._placed: set = set()  # contacts of bodies put into each other, pushed apart gently
        self._stepped = False  # no soft step yet: every overlap present at the first one was placed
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

    # --- state ----------------------------------------------------------------------------------
    @property
    def packing(self) -> Packing:
        """The current packing (immutable; replaced by every step, relaxation and compression state, and
        built once from the bodies' rows when ``body.position`` and friends were written since)."""
        if self._packing is None:
            raise InputError("this Space has no disks yet; call add(body, circle) or add_disks(positions, "
                             "radii) first.")
        return self._packing

    @property
    def boundary(self) -> Boundary:
        """The container: the packing's boundary, or the Space's own (the unbounded
        :class:`~jamkit.soft.plane.Plane` when it was built without one)."""
        return self._boundary

    @property
    def n(self) -> int:
        """Number of disks (0 before :meth:`add_disks`)."""
        return self._rows.n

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

    def _no_scenery(self, what: str) -> None:
        """Refuse a quasi-static protocol while scenery is present: it would act on the disks alone."""
        if self._scenery:
            raise InputError(f"{what} follows the paper's law on the disks and their container alone, and this "
                             f"Space has {len(self._scenery)} static or kinematic shape(s) it would ignore; remove "
                             "them (space.remove(shape)) or build the container as a boundary.")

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
        self._no_scenery("relax")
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
        self._no_scenery("compress_to")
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
        (:func:`jamkit.packing_drawing.draw_on_axes`; ``force_scale`` is the reference force drawn at the reference
        width, None = the largest force of this state); it returns the
        :class:`~jamkit.packing_drawing.Drawing`. A scene with scenery or without a container goes through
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
        from .packing_drawing import draw_on_axes

        return draw_on_axes(options, self.packing, forces=forces, force_scale=force_scale, legend=legend,
                            angles=self._angles, rattlers=False)

    def __repr__(self) -> str:
        if self._packing is None:
            return f"Space(n=0, boundary={self._boundary!r})"
        return f"Space(n={self.n}, rho_v={self.rho_v:.4f}, boundary={self._packing.boundary.kind})"
