"""Scenes: every start a run, test, benchmark or tutorial begins from, built here from a seed.

Two tiers, one code path (so that a number in a benchmark and a curve in a tutorial come from the same
builder):

* **builders with full control**: :func:`bidisperse_radii` (the 50:50 mixture, lambda = 1.4),
  :func:`random_loose_packing` (the paper's unjammed start: random sequential addition, no overlaps) and
  :func:`random_overlapping_packing` (the fixed-density quench start: uniform centres, overlaps allowed),
  each taking a :class:`~jamkit.law.LinearContact`;
* **seeded shorthands** the tests, benchmarks and tutorials share: :func:`loose`, :func:`overlapping`
  (the builders above with the contact law given by ``mu`` and ``kn``) and :func:`dense` (a loose start
  squeezed affinely, :func:`jamkit.protocols.squeeze_to`, and relaxed).

Units: small-disk diameter d_S = 1, so r_S = 0.5 and r_B = 0.5 * size_ratio.
"""

from __future__ import annotations

import math

import numpy as np

from .boundary import Boundary, boundary_class
from .constants import BIG_FRACTION, DEFAULT_BOUNDARY, DEFAULT_TOL, LOOSE_RHO, OVERLAP_RHO, SIZE_RATIO
from .errors import InputError
from .law import LinearContact
from .packing import Packing
from .protocols.steps import squeeze_to
from .relax import relax

__all__ = ["bidisperse_radii", "random_loose_packing", "random_overlapping_packing", "SMALL_RADIUS", "RSA_LIMIT",
           "OVERLAP_START_LIMIT", "loose", "overlapping", "dense"]

SMALL_RADIUS = 0.5
#: Random sequential addition of disks jams near rho ~ 0.547 (hard disks in the plane); in practice our
#: placement gives up well before. Starts above this are refused with a suggestion.
RSA_LIMIT = 0.5
_ATTEMPTS_PER_DISK = 5000
#: Densest random overlapping start offered (rho_V; the paper's runs end at 1.6). Beyond, most disks sit
#: on top of several others and "relax from a random start" is no longer the question a user means.
OVERLAP_START_LIMIT = 1.6


def bidisperse_radii(n: int, size_ratio: float = SIZE_RATIO, big_fraction: float = BIG_FRACTION,
                     seed: int = 0) -> np.ndarray:
    """Radii of a 50:50-style bidisperse mixture in random order.

    ``round(big_fraction * n)`` disks of radius ``0.5 * size_ratio``, the rest of radius 0.5 (units of
    d_S). The order is a seeded random permutation so that big and small disks are mixed in space.

    >>> r = bidisperse_radii(4, seed=1)
    >>> sorted(r.tolist())
    [0.5, 0.5, 0.7, 0.7]
    """
    n = _check_n(n)
    if not math.isfinite(size_ratio) or size_ratio < 1.0:
        raise InputError(f"size ratio lambda = r_B/r_S must be >= 1, got {size_ratio!r}.")
    if not 0.0 <= big_fraction <= 1.0:
        raise InputError(f"fraction of big disks k_B must be in [0, 1], got {big_fraction!r}.")
    n_big = int(round(big_fraction * n))
    radii = np.full(n, SMALL_RADIUS)
    radii[:n_big] = SMALL_RADIUS * size_ratio
    return np.random.default_rng(_check_seed(seed)).permutation(radii)


def _check_seed(seed) -> int:
    """Seeds are non-negative integers (numpy's rule; refused here with a sentence, not numpy's error)."""
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise InputError(f"a seed must be a non-negative integer, got {seed!r}.")
    return int(seed)


def _check_n(n) -> int:
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n <= 0:
        raise InputError(f"the number of disks N must be a positive integer, got {n!r}.")
    return int(n)


def _container(radii: np.ndarray, rho_v: float, boundary: str) -> Boundary:
    """The container of area A* = pi sum r^2 / rho_V (Eq. 5)."""
    area = math.pi * float(np.sum(radii**2)) / rho_v
    return boundary_class(boundary).from_area(area)


def random_overlapping_packing(
    n: int,
    rho_v: float = OVERLAP_RHO,
    *,
    boundary: str = DEFAULT_BOUNDARY,
    law: LinearContact | None = None,
    size_ratio: float = SIZE_RATIO,
    big_fraction: float = BIG_FRACTION,
    seed: int = 0,
) -> Packing:
    """The "quench from infinite temperature" start: disk centres uniformly at random, overlaps allowed.

    The container is sized so that :math:`\\rho_V = A / A^*` (Eq. 5) equals ``rho_v`` (any density in
    (0, OVERLAP_START_LIMIT]); each centre is drawn independently and uniformly where its whole disk fits:
    the periodic box, or the disk of radius R - r_i in the circular container (no disk-wall overlap at
    the start). Radii as :func:`bidisperse_radii`. Relaxing this state at fixed density is the
    fixed-density protocol of the jamming literature (O'Hern et al., PRE 68, 011306 (2003)).

    >>> p = random_overlapping_packing(50, 0.9, seed=2)
    >>> round(p.rho_v, 12)
    0.9
    """
    n = _check_n(n)
    if not (isinstance(rho_v, (int, float)) and 0.0 < rho_v <= OVERLAP_START_LIMIT):
        raise InputError(f"a random overlapping start needs 0 < rho_V <= {OVERLAP_START_LIMIT}; got rho_V = {rho_v!r}.")
    radii = bidisperse_radii(n, size_ratio, big_fraction, seed)
    bnd = _container(radii, rho_v, boundary)
    rng = np.random.default_rng(np.random.SeedSequence([seed, 104729]))
    try:
        positions = bnd.random_centres(rng, radii)
    except InputError as exc:
        raise InputError(f"at rho_V = {rho_v!r}, {exc}") from None
    return Packing(positions, radii, boundary=bnd, law=law or LinearContact())


def random_loose_packing(
    n: int,
    rho_v: float = LOOSE_RHO,
    *,
    boundary: str = DEFAULT_BOUNDARY,
    law: LinearContact | None = None,
    size_ratio: float = SIZE_RATIO,
    big_fraction: float = BIG_FRACTION,
    seed: int = 0,
) -> Packing:
    """The paper's unjammed initial state: disks placed at random without overlap at density ``rho_v``
    (default :data:`jamkit.constants.LOOSE_RHO`).

    The container is sized so that :math:`\\rho_V = A / A^*` (Eq. 5) equals ``rho_v``; disks are added one
    at a time at uniformly random positions (random sequential addition, big disks first), rejecting any
    that would overlap a placed disk or the wall. Raises :class:`InputError` when the density cannot be
    reached this way.

    >>> p = random_loose_packing(50, 0.3, seed=2)
    >>> round(p.rho_v, 12)
    0.3
    """
    n = _check_n(n)
    if not (0.0 < rho_v <= RSA_LIMIT):
        raise InputError(
            f"a random loose start needs 0 < rho_V <= {RSA_LIMIT} (random sequential addition cannot "
            f"place non-overlapping disks much denser); got rho_V = {rho_v!r}. Start lower and compress."
        )
    radii = bidisperse_radii(n, size_ratio, big_fraction, seed)
    bnd = _container(radii, rho_v, boundary)
    rng = np.random.default_rng(np.random.SeedSequence([seed, 7919]))
    positions = _place(radii, bnd, rng)
    return Packing(positions, radii, boundary=bnd, law=law or LinearContact())


def _place(radii: np.ndarray, bnd: Boundary, rng: np.random.Generator) -> np.ndarray:
    """Random sequential addition on a cell grid (cells of side 2 r_max), big disks first."""
    n = radii.shape[0]
    order = np.argsort(-radii, kind="stable")
    cell = 2.0 * radii.max()
    periodic = bnd.period is not None  # grid cells wrap around like the positions
    lo, hi, _ = bnd.cell()
    extent = hi - lo
    ncell = max(1, int(extent // cell))
    cell = extent / ncell
    grid: dict[tuple[int, int], list[int]] = {}
    pos = np.zeros((n, 2))
    placed = np.zeros(n, bool)
    batch = 64
    for k in order:
        r = radii[k]
        done = False
        for _ in range(_ATTEMPTS_PER_DISK // batch):
            cand = bnd.random_centres(rng, np.full(batch, r))
            for c in cand:
                shifted = c - lo
                ci, cj = int(shifted[0] // cell), int(shifted[1] // cell)
                neigh = []
                for di in (-1, 0, 1):
                    for dj in (-1, 0, 1):
                        key = ((ci + di) % ncell, (cj + dj) % ncell) if periodic else (ci + di, cj + dj)
                        neigh.extend(grid.get(key, ()))
                if neigh:
                    idx = np.asarray(neigh)
                    d = bnd.displacement(pos[idx] - c)
                    if np.any(np.einsum("ij,ij->i", d, d) < (radii[idx] + r) ** 2):
                        continue
                pos[k] = c
                placed[k] = True
                grid.setdefault((ci % ncell, cj % ncell) if periodic else (ci, cj), []).append(int(k))
                done = True
                break
            if done:
                break
        if not done:
            raise InputError(
                f"random placement could not fit disk {int(placed.sum()) + 1} of {n} at rho_V = "
                f"{float(np.pi * np.sum(radii ** 2) / bnd.area):.3f}; choose a lower start density."
            )
    return pos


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
    (overlaps allowed; :func:`random_overlapping_packing`). ``relax`` it to get a static
    packing at ``rho_v``."""
    return random_overlapping_packing(n, rho_v, boundary=boundary, law=LinearContact(kn=kn, mu=mu), seed=seed,
                                      size_ratio=size_ratio, big_fraction=big_fraction)


def dense(n: int, rho_v: float = 0.86, seed: int = 0, *, mu: float = 0.0, kn: float = 1.0,
          boundary: str = DEFAULT_BOUNDARY, kernel: str | None = None, tol: float = DEFAULT_TOL) -> Packing:
    """A static packing at ``rho_v``: a loose start squeezed affinely to ``rho_v`` and relaxed by FIRE."""
    q, _ = relax(squeeze_to(loose(n, seed, mu=mu, kn=kn, boundary=boundary), rho_v), tol=tol, kernel=kernel)
    return q
