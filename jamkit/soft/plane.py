"""The unbounded plane: the boundary of a ``Space()`` made without a container, as pymunk's Space is.

It has no wall, no period and no area (rho_V = 0): disks meet only each other and the static and
kinematic shapes of the scene. It exists so that a teaching scene's disks can live in a
:class:`~jamkit.packing.Packing` like every other; the paper's protocols need a container and refuse it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..boundary import KERNEL_CIRCLE, Boundary, Cell, KernelBoundary, LammpsBox
from ..errors import InputError

__all__ = ["Plane"]

_NO_CONTAINER = ("this scene has no container (an unbounded Space); the paper's protocols and the file "
                 "formats need one: build the Space with boundary=jamkit.CircularWall(radius=...) or "
                 "jamkit.PeriodicBox(side=...).")


@dataclass(frozen=True)
class Plane(Boundary):
    """The whole plane (no container). ``size`` is 1: the length scale of round-off tests only.

    >>> Plane().area, Plane().has_wall
    (inf, False)
    """

    kind = "plane"

    @property
    def size(self) -> float:
        """1: the plane has no length of its own (round-off tests use this scale)."""
        return 1.0

    @property
    def area(self) -> float:
        """inf: rho_V of a scene in the plane is 0."""
        return math.inf

    @property
    def perimeter(self) -> float:
        """0: no wall."""
        return 0.0

    def scaled(self, factor: float) -> "Plane":
        """Refused: the plane has no container to scale (InputError)."""
        raise InputError(_NO_CONTAINER)

    def with_area(self, area: float) -> "Plane":
        """Refused: the plane has no area to set (InputError)."""
        raise InputError(_NO_CONTAINER)

    @classmethod
    def from_area(cls, area: float) -> "Plane":
        """Refused: the plane has no area (InputError)."""
        raise InputError(_NO_CONTAINER)

    @property
    def kernel_args(self) -> KernelBoundary:
        """A circle too large to touch: the kernels see no wall contacts."""
        return KernelBoundary(KERNEL_CIRCLE, math.inf)  # a circle too large to touch: no wall contacts

    def check_disks(self, positions: np.ndarray, radii: np.ndarray) -> np.ndarray:
        """Every disk is inside the plane: the positions as they are."""
        return positions

    def random_centres(self, rng, radii):
        """Refused: no region to draw centres from (InputError)."""
        raise InputError(_NO_CONTAINER)

    def cell(self) -> Cell:
        """Refused: no cell to draw or write (InputError)."""
        raise InputError(_NO_CONTAINER)

    def clip_path(self, transform):
        """Refused: nothing to clip to (InputError)."""
        raise InputError(_NO_CONTAINER)

    def draw(self, ax, **style):
        """Draws nothing (there is no outline); returns None."""
        return None

    def record(self) -> dict:
        """Refused: the plane is not written to files (InputError)."""
        raise InputError(_NO_CONTAINER)

    @classmethod
    def from_record(cls, size, kn=None, mu=None) -> "Plane":
        """Refused: no file holds a plane (InputError)."""
        raise InputError(_NO_CONTAINER)

    @classmethod
    def from_cell(cls, lo, length):
        """Refused: no cell makes a plane (InputError)."""
        raise InputError(_NO_CONTAINER)

    def lammps(self, law, pair: str) -> LammpsBox:
        """Refused: LAMMPS needs a box (InputError)."""
        raise InputError(_NO_CONTAINER)
