"""Shared, seeded scene builders: tests, benchmarks and tutorials build their scenes here, so that a
number in a benchmark and a curve in a tutorial come from the same code path."""

from __future__ import annotations

import math

from .constants import BIG_FRACTION, DEFAULT_BOUNDARY, DEFAULT_TOL, LOOSE_RHO, OVERLAP_RHO, SIZE_RATIO
from .errors import InputError
from .law import LinearContact
from .packing import Packing
from .relax import relax
from .scene import random_loose_packing, random_overlapping_packing

__all__ = ["loose", "overlapping", "dense", "squeeze"]


def loose(n: int, seed: int = 0, *, rho_v: float = LOOSE_RHO, mu: float = 0.0, kn: float = 1.0,
          boundary: str = DEFAULT_BOUNDARY, size_ratio: float = SIZE_RATIO, big_fraction: float = BIG_FRACTION
          ) -> Packing:
    """The paper's unjammed start: ``n`` bidisperse disks (lambda = 1.4, k_B = 0.5) placed at random."""
    return random_loose_packing(n, rho_v, boundary=boundary, law=LinearContact(kn=kn, mu=mu), seed=seed,
                                size_ratio=size_ratio, big_fraction=big_fraction)


def overlapping(n: int, seed: int = 0, *, rho_v: float = OVERLAP_RHO, mu: float = 0.0, kn: float = 1.0,
                boundary: str = DEFAULT_BOUNDARY, size_ratio: float = SIZE_RATIO,
                big_fraction: float = BIG_FRACTION) -> Packing:
    """The fixed-density quench start: ``n`` bidisperse disks with uniformly random centres at ``rho_v``
    (overlaps allowed; :func:`jamkit.scene.random_overlapping_packing`). ``relax`` it to get a static
    packing at ``rho_v``."""
    return random_overlapping_packing(n, rho_v, boundary=boundary, law=LinearContact(kn=kn, mu=mu), seed=seed,
                                      size_ratio=size_ratio, big_fraction=big_fraction)


def squeeze(p: Packing, rho_v: float) -> Packing:
    """Rescale boundary and positions affinely so that rho_V becomes ``rho_v`` (no relaxation)."""
    if isinstance(rho_v, bool) or not isinstance(rho_v, (int, float)) or not (math.isfinite(rho_v) and rho_v > 0):
        raise InputError(f"the target density rho_V must be a positive finite number, got {rho_v!r}.")
    f = math.sqrt(p.rho_v / rho_v)
    return p.replace(positions=p.positions * f, boundary=p.boundary.scaled(f))


def dense(n: int, rho_v: float = 0.86, seed: int = 0, *, mu: float = 0.0, kn: float = 1.0,
          boundary: str = DEFAULT_BOUNDARY, kernel: str | None = None, tol: float = DEFAULT_TOL) -> Packing:
    """A static packing at ``rho_v``: a loose start squeezed affinely to ``rho_v`` and relaxed by FIRE."""
    q, _ = relax(squeeze(loose(n, seed, mu=mu, kn=kn, boundary=boundary), rho_v), tol=tol, kernel=kernel)
    return q
