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
        return 1.0

    @property
    def area(self) -> float:
        return math.inf

    @property
    def perimeter(self) -> float:
        return 0.0

    def scaled(self, factor: float) -> "Plane":
        raise InputError(_NO_CONTAINER)

    def with_area(self, area: float) -> "Plane":
        raise InputError(_NO_CONTAINER)

    @classmethod
    def from_area(cls, area: float) -> "Plane":
        raise InputError(_NO_CONTAINER)

    @property
    def kernel_args(self) -> KernelBoundary:
        return KernelBoundary(KERNEL_CIRCLE, math.inf)  # a circle too large to touch: no wall contacts

    def check_disks(self, positions: np.ndarray, radii: np.ndarray) -> np.ndarray:
        return positions

    def random_centres(self, rng, radii):
        raise InputError(_NO_CONTAINER)

    def cell(self) -> Cell:
        raise InputError(_NO_CONTAINER)

    def clip_path(self, transform):
        raise InputError(_NO_CONTAINER)

    def draw(self, ax, **style):
        return None

    def record(self) -> dict:
        raise InputError(_NO_CONTAINER)

    @classmethod
    def from_record(cls, size, kn=None, mu=None) -> "Plane":
        raise InputError(_NO_CONTAINER)

    @classmethod
    def from_cell(cls, lo, length):
        raise InputError(_NO_CONTAINER)

    def lammps(self, law, pair: str) -> LammpsBox:
        raise InputError(_NO_CONTAINER)
