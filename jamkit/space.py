"""The teaching facade: a pymunk-like :class:`Space` on top of jamkit's pure core.

A Space owns one :class:`~jamkit.packing.Packing` and an :class:`~jamkit.events.EventHandlers`
registry; every method calls the same core functions as the command line
(:func:`jamkit.dynamics.integrate`, :func:`jamkit.relax`, :func:`jamkit.protocols.compress`,
:func:`jamkit.measure`) and then reports what changed. It holds no physics of its own.

Events are Box2D style: contacts are compared between the states before and after each call, so
``step(dt, n_steps=k)`` reports the net change over its k steps. Units: lengths in small-disk diameters
d_S, forces in K_n d_S, time in the unit of the packing's velocities (that of
:func:`jamkit.dynamics.integrate`; t0 = sqrt(m_S / K_n) is ``space.packing.time_unit``).
"""

from __future__ import annotations

import importlib
from typing import Callable

import numpy as np

from .boundary import Boundary, CircularWall, PeriodicBox
from .constants import DEFAULT_TOL
from .dynamics import integrate
from .errors import InputError
from .events import ContactEvents, Event, EventHandlers
from .law import LinearContact
from .measure import Contacts, contacts, is_jammed, measure
from .packing import Packing
from .relax import RelaxReport, relax

__all__ = ["Space"]


class Space:
    """A packing you can step, relax, compress and watch, with pymunk-style callbacks.

    Parameters
    ----------
    packing : a :class:`~jamkit.packing.Packing` to start from, or None to add disks later with
        :meth:`add_disks` (then ``boundary`` is required).
    boundary : :class:`~jamkit.CircularWall` or :class:`~jamkit.PeriodicBox` (only without ``packing``).
    law : :class:`~jamkit.LinearContact` (only without ``packing``; default ``LinearContact()``).
    kernel : force kernel for every call, 'numba' (default when it imports) or 'numpy'.

    Register callbacks with :meth:`on` for ``'contact_began'``, ``'contact_ended'``, ``'static'``
    (a relaxation reached equilibrium) and ``'jammed'`` (first jammed state of a compression); each
    receives one :class:`~jamkit.events.Event`. The first call that looks at contacts reports every
    contact present as began (as pymunk begins shapes that overlap when added); after that, the
    events of a call are the set difference of the contact lists before and after it, and a contact
    ends only after it began. :meth:`close` (or leaving a ``with`` block) ends the open contacts.
    ``space.time`` is the simulated time advanced by :meth:`step` (relaxation and compression are
    quasi-static and do not advance it).

    >>> import jamkit
    >>> space = Space(boundary=jamkit.PeriodicBox(side=6.0), kernel="numpy")
    >>> space.add_disks([[1.0, 1.0], [1.8, 1.0]], [0.5, 0.5])
    >>> log = []
    >>> _ = space.on("contact_ended", lambda ev: log.append(ev.pairs.tolist()))
    >>> report = space.relax()
    >>> log, space.n, round(space.rho_v, 4)
    ([[[0, 1]]], 2, 0.0436)
    """

    def __init__(self, packing: Packing | None = None, *, boundary: Boundary | None = None,
                 law: LinearContact | None = None, kernel: str | None = None) -> None:
        if packing is not None:
            if not isinstance(packing, Packing):
                raise InputError(f"Space(packing) needs a jamkit.Packing, got {type(packing).__name__}.")
            if boundary is not None or law is not None:
                raise InputError("give either a packing or a boundary (and law), not both: the packing "
                                 "already carries its boundary and law.")
            boundary, law = packing.boundary, packing.law
        if boundary is not None and not isinstance(boundary, (CircularWall, PeriodicBox)):
            raise InputError("boundary must be a jamkit.CircularWall or a jamkit.PeriodicBox.")
        if law is not None and not isinstance(law, LinearContact):
            raise InputError("law must be a jamkit.LinearContact.")
        if kernel not in (None, "numba", "numpy"):
            raise InputError(f"unknown kernel {kernel!r}; choose 'numba' or 'numpy'.")
        self._packing = packing
        self._boundary = boundary
        self._law = law if law is not None else LinearContact()
        self.kernel = kernel
        self.handlers = EventHandlers()
        self._started = False
        self._jammed = False
        self.time = 0.0

    # --- building -------------------------------------------------------------------------------
    def add_disks(self, positions, radii, velocities=None) -> None:
        """Add disks (positions (k, 2) and radii (k,) in d_S; velocities (k, 2) or None = at rest).

        Only before the first step, relaxation or compression, so that disk indices in events stay
        meaningful. New disks are appended after the existing ones.

        >>> import jamkit
        >>> s = Space(boundary=jamkit.CircularWall(radius=3.0))
        >>> s.add_disks([[0.0, 0.0]], [0.5]); s.add_disks([[1.5, 0.0]], [0.7]); s.n
        2
        """
        if self._started:
            raise InputError("add disks before the first step, relax or compress_to; build a new Space "
                             "(or call set_packing) to change the disks afterwards.")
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
        p = self._packing
        if p is None:
            self._packing = Packing(pos, rad, boundary=self._boundary, law=self._law, velocities=vel)
            return
        k = pos.shape[0]
        old_vel = p.velocities
        if vel is not None or old_vel is not None:
            old_vel = np.zeros((p.n, 2)) if old_vel is None else old_vel
            vel = np.vstack((old_vel, np.zeros((k, 2)) if vel is None else vel))
        extra = {}
        if self._law.frictional:
            extra = dict(spins=np.concatenate((p.spins, np.zeros(k))), spring_pairs=p.spring_pairs,
                         spring_vectors=p.spring_vectors, wall_springs=np.vstack((p.wall_springs, np.zeros((k, 2)))))
        self._packing = Packing(np.vstack((p.positions, pos)), np.concatenate((p.radii, rad)),
                                boundary=p.boundary, law=p.law, velocities=vel, **extra)

    def set_packing(self, packing: Packing) -> None:
        """Replace the packing: open contacts of the old one end (``contact_ended``) first.

        >>> import jamkit
        >>> s = Space(jamkit.Packing([[0, 0]], [0.5], boundary=jamkit.PeriodicBox(side=4.0)))
        >>> s.set_packing(jamkit.Packing([[0, 0], [2, 0]], [0.5, 0.5], boundary=jamkit.PeriodicBox(side=4.0)))
        >>> s.n
        2
        """
        if not isinstance(packing, Packing):
            raise InputError(f"set_packing needs a jamkit.Packing, got {type(packing).__name__}.")
        self.handlers.flush(self._packing)
        self._packing, self._boundary, self._law = packing, packing.boundary, packing.law
        self._started = False
        self._jammed = False
        self.time = 0.0

    def close(self) -> ContactEvents:
        """End every open contact (dispatching ``contact_ended``); the Space can be used again after.

        >>> Space().close().empty
        True
        """
        return self.handlers.flush(self._packing)

    def __enter__(self) -> "Space":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # --- callbacks ------------------------------------------------------------------------------
    def on(self, name: str, fn: Callable[[Event], object] | None = None):
        """Register ``fn(event)`` for ``name`` (see :meth:`jamkit.events.EventHandlers.on`); returns fn.

        >>> Space().on("teleport", print)
        Traceback (most recent call last):
        ...
        jamkit.errors.InputError: unknown event 'teleport'; valid events are 'contact_began', 'contact_ended', 'static', 'jammed'.
        """
        return self.handlers.on(name, fn)

    # --- state ----------------------------------------------------------------------------------
    @property
    def packing(self) -> Packing:
        """The current packing (immutable; replaced by every step, relaxation and compression state)."""
        if self._packing is None:
            raise InputError("this Space has no disks yet; call add_disks(positions, radii) first.")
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
        """Mark the Space started and make the registry see the current state (the first call
        dispatches the contacts already present as began)."""
        p = self.packing
        self._started = True
        self.handlers.update(p)
        return p

    def step(self, dt: float, n_steps: int = 1) -> ContactEvents:
        """Advance by ``n_steps`` velocity-Verlet steps of ``dt`` (:func:`jamkit.dynamics.integrate`).

        ``dt`` is in the time unit of the velocities, as for ``integrate``; it is checked against the
        stable bound 2/omega_max. One ``integrate`` call does all ``n_steps`` (it builds its workspace
        once per call), and contact events are computed between the states before and after the call,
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
        self._packing = integrate(p, dt, int(n_steps), kernel=self.kernel)
        self.time += dt * int(n_steps)
        return self.handlers.update(self._packing)

    def relax(self, method: str = "fire", tol: float = DEFAULT_TOL, *, max_steps: int = 200_000,
              dt_max: float | None = None, on_limit: str = "raise", damping: str = "local",
              damping_strength: float | None = None) -> RelaxReport:
        """Relax to static equilibrium with :func:`jamkit.relax` (same parameters, the Space's kernel).

        Dispatches the contact events between the states before and after, then ``'static'`` with the
        report when the relaxation converged. Returns the :class:`~jamkit.relax.RelaxReport`.

        >>> import jamkit
        >>> s = Space(jamkit.Packing([[-0.45, 0], [0.45, 0]], [0.5, 0.5], boundary=jamkit.PeriodicBox(side=10.0)),
        ...           kernel="numpy")
        >>> s.relax().converged
        True
        """
        p = self._begin()
        q, report = relax(p, method=method, tol=tol, kernel=self.kernel, max_steps=max_steps, dt_max=dt_max,
                          on_limit=on_limit, damping=damping, damping_strength=damping_strength)
        self._packing = q
        self.handlers.update(q)
        if report.converged:
            self.handlers.emit("static", q, report=report)
        return report

    def compress_to(self, rho_v: float, d_rho: float = 0.005, *, protocol: str = "nonaffine",
                    adaptive: bool = False, method: str = "fire", tol: float = DEFAULT_TOL) -> list:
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
        protocols = importlib.import_module("jamkit.protocols")
        p = self._begin()
        states = []
        for state in protocols.compress(p, rho_v, d_rho, protocol=protocol, adaptive=adaptive, method=method,
                                        tol=tol, kernel=self.kernel):
            self._packing = state.packing
            self.handlers.update(state.packing)
            report = state.relax_report
            if report is not None and report.converged:
                self.handlers.emit("static", state.packing, report=report)
            if not self._jammed and is_jammed(state.measures["p_star"]):
                self._jammed = True
                self.handlers.emit("jammed", state.packing, report=report, measures=state.measures)
            states.append(state)
        return states

    def __repr__(self) -> str:
        if self._packing is None:
            return f"Space(n=0, boundary={self._boundary!r})"
        return f"Space(n={self.n}, rho_v={self.rho_v:.4f}, boundary={self._packing.boundary.kind})"
