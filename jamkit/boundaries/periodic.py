"""The periodic square box: no wall, minimum-image separations, positions in [0, L)^2 (units d_S)."""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from ..errors import InputError
from .base import KERNEL_PERIODIC, Boundary, Cell, DiskImages, KernelBoundary, LammpsBox, positive
from .union import power_cell_union_area

__all__ = ["PeriodicBox"]


@dataclass(frozen=True)
class PeriodicBox(Boundary):
    """A square periodic box of side ``side`` (units of d_S), positions in [0, side)^2.

    Area :math:`A^* = L^2`; separations follow the minimum-image convention. No wall: no wall contacts,
    no wall pressure.

    >>> PeriodicBox(side=4.0).displacement(np.array([3.5, -2.5]))
    array([-0.5,  1.5])
    """

    side: float

    kind = "periodic"
    description = "periodic square box"
    scales_positions = True

    def __post_init__(self) -> None:
        object.__setattr__(self, "side", positive("PeriodicBox side", self.side))

    @property
    def size(self) -> float:
        return self.side

    @property
    def area(self) -> float:
        return self.side**2

    @property
    def perimeter(self) -> float:
        return 0.0

    @property
    def period(self) -> float:
        return self.side

    def scaled(self, factor: float) -> "PeriodicBox":
        return replace(self, side=self.side * positive("scale factor", factor))

    def with_area(self, area: float) -> "PeriodicBox":
        return replace(self, side=math.sqrt(positive("area", area)))

    @classmethod
    def from_area(cls, area: float) -> "PeriodicBox":
        return cls(side=math.sqrt(positive("area", area)))

    def wrap(self, positions: np.ndarray) -> np.ndarray:
        return np.mod(positions, self.side)

    def displacement(self, d: np.ndarray) -> np.ndarray:
        return d - self.side * np.round(d / self.side)

    @property
    def kernel_args(self) -> KernelBoundary:
        return KernelBoundary(KERNEL_PERIODIC, self.side)

    def union_area(self, positions: np.ndarray, radii: np.ndarray, neighbours: list[list[int]]) -> float:
        """The union of the disks by power cells over minimum-image separations
        (:func:`~jamkit.boundaries.union.power_cell_union_area`); nothing to clip."""
        return power_cell_union_area(positions, radii, neighbours, self.displacement)

    def check_disks(self, positions: np.ndarray, radii: np.ndarray) -> np.ndarray:
        """Disk diameters below the side (a disk must not touch its own image); positions wrapped into
        [0, L)^2."""
        if np.any(radii >= self.side / 2):
            raise InputError("a disk diameter must be smaller than the periodic box side.")
        if np.any((positions < 0) | (positions >= self.side)):
            positions = self.wrap(positions)
            # mod(-tiny, L) rounds to L itself: fold that one value back to 0 so that [0, L) holds.
            positions[positions >= self.side] = 0.0
        return positions

    def random_centres(self, rng: np.random.Generator, radii: np.ndarray) -> np.ndarray:
        return rng.random((radii.shape[0], 2)) * self.side

    def cell(self) -> Cell:
        return Cell(0.0, self.side, True)

    def images(self, positions: np.ndarray, radii: np.ndarray) -> DiskImages:
        """The disks and the periodic images of those that cross the box edges (drawn clipped to the box)."""
        side = self.side
        idx, cen = [np.arange(positions.shape[0])], [positions]
        need = {0: (np.ones(positions.shape[0], bool),) * 2,
                1: (positions[:, 0] - radii < 0, positions[:, 1] - radii < 0),
                -1: (positions[:, 0] + radii > side, positions[:, 1] + radii > side)}
        for sx in (-1, 0, 1):
            for sy in (-1, 0, 1):
                if sx == 0 and sy == 0:
                    continue
                k = np.flatnonzero(need[sx][0] & need[sy][1])
                if k.size:
                    idx.append(k)
                    cen.append(positions[k] + side * np.array([sx, sy], float))
        return DiskImages(np.concatenate(idx), np.vstack(cen), True)

    def clip_path(self, transform):
        from matplotlib.patches import Rectangle
        return Rectangle((0.0, 0.0), self.side, self.side, transform=transform)

    def draw(self, ax, **style):
        """The box outline, dashed: it is no wall."""
        from matplotlib.patches import Rectangle
        patch = Rectangle((0.0, 0.0), self.side, self.side,
                          **{"fill": False, "lw": 1.2, "ec": "k", "ls": "--", "zorder": 3, **style})
        ax.add_patch(patch)
        return patch

    def record(self) -> dict:
        return {"kind": self.kind, "size": self.side, "kn": None, "mu": None}

    @classmethod
    def from_record(cls, size: float, kn: float | None = None, mu: float | None = None) -> "PeriodicBox":
        if kn is not None or mu is not None:
            raise InputError("a periodic box has no wall, but the record gives it a wall K_n or mu; remove "
                             "wall_kn and wall_mu from the file or make it a circular boundary.")
        return cls(side=size)

    @classmethod
    def from_cell(cls, lo: np.ndarray, length: np.ndarray) -> tuple["PeriodicBox", np.ndarray]:
        """The box itself, its origin moved to (0, 0)."""
        return cls(side=float(length[0])), lo

    def lammps(self, law, pair: str) -> LammpsBox:
        return LammpsBox((f"A periodic square box of side {self.side!r}. In the input script:",), "p p p", ())
