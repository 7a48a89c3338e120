"""Boundaries behind one interface: the paper's circular container and the periodic box.

A boundary knows geometry only: area, displacement between two points, where positions live, and how
to rescale itself. The circular wall also carries the stiffness and friction of its contacts
(``None`` means "the same as the disks'"), because the paper's disk-wall contacts obey the same linear
law as disk-disk contacts. Lengths are in units of the small-disk diameter d_S.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from .errors import InputError

__all__ = ["CircularWall", "PeriodicBox", "Boundary"]


def _positive(name: str, value: float) -> float:
    value = float(value)
    if not math.isfinite(value) or value <= 0.0:
        raise InputError(f"{name} must be a positive finite number, got {value!r}.")
    return value


@dataclass(frozen=True)
class CircularWall:
    """A rigid circular container of radius ``radius`` centred at the origin (units of d_S).

    Disk-wall contacts use the linear law with stiffness ``kn`` and friction ``mu``; ``None`` means the
    disks' values. Area :math:`A^* = \\pi R^2`.

    >>> CircularWall(radius=10.0).area
    314.159...
    """

    radius: float
    kn: float | None = None
    mu: float | None = None

    kind = "circle"

    def __post_init__(self) -> None:
        object.__setattr__(self, "radius", _positive("CircularWall radius", self.radius))
        if self.kn is not None:
            object.__setattr__(self, "kn", _positive("CircularWall kn", self.kn))
        if self.mu is not None:
            mu = float(self.mu)
            if not math.isfinite(mu) or mu < 0:
                raise InputError(f"CircularWall mu must be >= 0, got {self.mu!r}.")
            object.__setattr__(self, "mu", mu)

    @property
    def size(self) -> float:
        return self.radius

    @property
    def area(self) -> float:
        return math.pi * self.radius**2

    @property
    def perimeter(self) -> float:
        return 2.0 * math.pi * self.radius

    def scaled(self, factor: float) -> "CircularWall":
        """The same wall with its radius multiplied by ``factor``."""
        return replace(self, radius=self.radius * _positive("scale factor", factor))

    def with_area(self, area: float) -> "CircularWall":
        return replace(self, radius=math.sqrt(_positive("area", area) / math.pi))

    def wrap(self, positions: np.ndarray) -> np.ndarray:
        return positions

    def displacement(self, d: np.ndarray) -> np.ndarray:
        """Separation vectors ``d`` are already the shortest ones in an open container."""
        return d


@dataclass(frozen=True)
class PeriodicBox:
    """A square periodic box of side ``side`` (units of d_S), positions in [0, side)^2.

    Area :math:`A^* = L^2`; separations follow the minimum-image convention.

    >>> PeriodicBox(side=4.0).displacement(np.array([3.5, -2.5]))
    array([-0.5,  1.5])
    """

    side: float

    kind = "periodic"

    def __post_init__(self) -> None:
        object.__setattr__(self, "side", _positive("PeriodicBox side", self.side))

    @property
    def size(self) -> float:
        return self.side

    @property
    def area(self) -> float:
        return self.side**2

    def scaled(self, factor: float) -> "PeriodicBox":
        return replace(self, side=self.side * _positive("scale factor", factor))

    def with_area(self, area: float) -> "PeriodicBox":
        return replace(self, side=math.sqrt(_positive("area", area)))

    def wrap(self, positions: np.ndarray) -> np.ndarray:
        return np.mod(positions, self.side)

    def displacement(self, d: np.ndarray) -> np.ndarray:
        return d - self.side * np.round(d / self.side)


Boundary = CircularWall | PeriodicBox


def boundary_from_record(kind: str, size: float, kn: float | None = None, mu: float | None = None) -> Boundary:
    """Rebuild a boundary from the fields stored in a packing file."""
    if kind == "circle":
        return CircularWall(radius=size, kn=kn, mu=mu)
    if kind == "periodic":
        return PeriodicBox(side=size)
    raise InputError(f"unknown boundary kind {kind!r}; expected 'circle' or 'periodic'.")
