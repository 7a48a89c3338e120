"""The disks of a :class:`jamkit.Space` as rows: their bodies in disk order and their state arrays.

Body k of a Space is row k: its position and velocity (d_S and d_S per time unit with the paper's
law, the scene's own units with the soft contacts), its angle (rad) and its angular velocity (rad per
time unit). :class:`DiskRows` holds them so that ``body.position = ...`` writes one row: the edited
arrays wait beside the last :class:`~jamkit.packing.Packing`, and the next packing is built from them
once, when it is read (a step, a drawing, ``space.packing``). This is the interface a
:class:`jamkit.Body` in a Space calls (:meth:`DiskRows.read`, :meth:`DiskRows.write`); the Space
appends and removes rows through :mod:`jamkit.surgery`.
"""

from __future__ import annotations

import numpy as np

from .errors import InputError
from .packing import Packing
from .surgery import checked_centre, with_disks, without_disks

__all__ = ["DiskRows", "BODY_FIELDS"]

#: The body attributes that live in a row, and the Packing field each is stored in.
BODY_FIELDS = {"position": "positions", "velocity": "velocities", "angle": "angles",
               "angular_velocity": "spins"}

_NO_SPINS = ("a frictionless Space carries no spins (no torque ever acts on a disk); use a law with mu > 0 to "
             "spin disks.")


class DiskRows:
    """Bodies (in disk order), their rows, and the packing built from them.

    ``spins_beside`` True (the soft contacts): angular velocities are kept here, beside a frictionless
    packing; False (the paper's law): they are the packing's own ``spins`` (frictional laws) or do not
    exist (frictionless: always 0, and writing another value raises InputError). Angles are always kept
    here (a Packing has none).

    >>> import jamkit
    >>> rows = DiskRows(spins_beside=False)
    >>> rows.load(jamkit.Packing([[0.0, 0.0], [2.0, 0.0]], [0.5, 0.5], boundary=jamkit.PeriodicBox(side=5.0)))
    >>> body = object(); rows.adopt([object(), body])
    >>> rows.write(body, "position", (6.0, 1.0)); rows.read(body, "position").tolist()
    [1.0, 1.0]
    >>> rows.packing().positions.tolist()
    [[0.0, 0.0], [1.0, 1.0]]
    """

    __slots__ = ("bodies", "index", "angles", "spins", "spins_beside", "_built", "_edits")

    def __init__(self, spins_beside: bool) -> None:
        self.spins_beside = spins_beside
        #: The bodies in disk order, and each one's row.
        self.bodies: list = []
        self.index: dict = {}
        #: (N,) angles (rad), and (N,) angular velocities where they live beside the packing.
        self.angles = np.zeros(0)
        self.spins = np.zeros(0)
        self._built: Packing | None = None
        self._edits: dict[str, np.ndarray] = {}  # Packing fields written since _built, as full arrays

    # --- the packing --------------------------------------------------------------------------
    @property
    def n(self) -> int:
        """Number of disks (rows of the packing)."""
        return 0 if self._built is None else self._built.n

    def load(self, packing: Packing | None) -> None:
        """Make ``packing`` the current state of the rows (after a step, a relaxation, a new packing).
        Its disk count must be that of the bodies, or the bodies are adopted after (:meth:`adopt`)."""
        self._built = packing
        self._edits = {}

    def packing(self) -> Packing | None:
        """The current packing: the last one loaded, rebuilt once from the rows written since."""
        if self._edits:
            self._built = self._built.replace(**self._edits)
            self._edits = {}
        return self._built

    def _field(self, name: str) -> np.ndarray | None:
        return self._edits[name] if name in self._edits else getattr(self._built, name)

    def _edit(self, name: str) -> np.ndarray:
        """The writable array of Packing field ``name`` (a copy of the packing's, made at the first write)."""
        if name not in self._edits:
            current = getattr(self._built, name)
            shape = (self._built.n, 2) if name != "spins" else (self._built.n,)
            self._edits[name] = np.zeros(shape) if current is None else np.array(current, dtype=float)
        return self._edits[name]

    # --- what a Body calls --------------------------------------------------------------------
    def read(self, body, name: str):
        """Body attribute ``name`` (one of :data:`BODY_FIELDS`) of ``body``'s row: a (2,) array for
        position and velocity, a float for angle and angular velocity."""
        k = self.index[body]
        if name == "angle":
            return float(self.angles[k])
        if name == "angular_velocity":
            if self.spins_beside:
                return float(self.spins[k])
            spins = self._field("spins")
            return 0.0 if spins is None else float(spins[k])
        values = self._field(BODY_FIELDS[name])
        return np.zeros(2) if values is None else values[k]

    def write(self, body, name: str, value) -> None:
        """Set body attribute ``name`` of ``body``'s row (a checked pair or number): one row changes.
        A position is checked as a Packing checks its disks (:func:`jamkit.surgery.checked_centre`);
        a refused value changes nothing."""
        k = self.index[body]
        if name == "angle":
            self.angles[k] = value
        elif name == "angular_velocity" and self.spins_beside:
            self.spins[k] = value
        elif name == "angular_velocity" and not self._built.law.frictional:
            if value != 0.0:
                raise InputError(_NO_SPINS)
        elif name == "position":
            p = self._built
            centre = checked_centre(self._field("positions"), p.radii, p.boundary, k, value)
            self._edit("positions")[k] = centre
        else:
            self._edit(BODY_FIELDS[name])[k] = value

    # --- rows in and out ------------------------------------------------------------------------
    def adopt(self, bodies: list, angles=None, spins=None) -> None:
        """Give the last ``len(bodies)`` disks of the packing these bodies (with their angles and
        beside-the-packing spins, zeros when None)."""
        k = len(bodies)
        for body in bodies:
            self.index[body] = len(self.bodies)
            self.bodies.append(body)
        self.angles = np.concatenate((self.angles, np.zeros(k) if angles is None else angles))
        self.spins = np.concatenate((self.spins, np.zeros(k) if spins is None else spins))

    def append(self, positions, radii, velocities, spins, *, boundary, law, friction: bool) -> None:
        """Append disks to the packing (:func:`jamkit.surgery.with_disks`); their bodies follow by
        :meth:`adopt`."""
        self._built = with_disks(self.packing(), positions, radii, velocities, spins, boundary=boundary, law=law,
                                 friction=friction)

    def remove(self, keep: np.ndarray) -> list:
        """Remove the rows whose ``keep`` is False (:func:`jamkit.surgery.without_disks`); the others keep
        their order. Returns the removed bodies, each with its last state as ``(body, position,
        velocity, angle, angular velocity)``."""
        p = self.packing()
        gone = [(b, np.array(p.positions[k]), np.array(self.read(b, "velocity")), float(self.angles[k]),
                 self.read(b, "angular_velocity")) for k, b in enumerate(self.bodies) if not keep[k]]
        self.bodies = [b for k, b in enumerate(self.bodies) if keep[k]]
        self.index = {b: k for k, b in enumerate(self.bodies)}
        self.angles = self.angles[keep]
        self.spins = self.spins[keep]
        self.load(without_disks(p, keep))
        return gone

    def clear(self) -> list:
        """Forget every row and the packing; returns the bodies that were in."""
        bodies = self.bodies
        self.bodies, self.index, self.angles, self.spins = [], {}, np.zeros(0), np.zeros(0)
        self.load(None)
        return bodies
