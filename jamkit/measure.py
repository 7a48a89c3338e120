"""Measurements on a static packing: pure functions, each with its equation number.

All lengths in d_S, forces in the units of K_n * d_S, pressures (2D: force per length) in units of K_n;
reduced quantities P* = P / K_n, K* = K / K_n and U = u / D are dimensionless and independent of K_n.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .boundaries.union import neighbour_lists
from .constants import CONTACT_FORCE_FRACTION, CONTACT_OVERLAP, CONTACT_ROUNDOFF, ZERO_PRESSURE
from .errors import InputError
from .neighbors import carry_springs, contact_pairs
from .packing import Packing

__all__ = [
    "Contacts", "contacts", "rattlers", "stress_tensor", "measure", "MEASURE_KEYS", "union_area",
    "packing_fraction", "bulk_modulus", "normal_forces", "contact_statistics", "force_distribution",
    "contact_number_density", "pressure_slope", "overlap_fraction_eq6",
]

#: Keys of :func:`measure`, identical to those of ``jamkit measure --json``.
MEASURE_KEYS = (
    "rho_v", "phi", "phi_eq6", "z", "z_with_wall", "z_no_rattlers", "n_rattlers", "n_wall_contacts",
    "p_wall", "p_stress", "p_stress_branch", "p_star", "u_mean", "u2_mean", "cor_du", "d2_over_r2", "n_contacts",
)


@dataclass(frozen=True)
class Contacts:
    """Contacts of a packing. Disk-disk: ``pairs`` (M, 2) i < j, overlap ``u`` (Eq. 1), unit ``normal``
    from i to j, ``branch`` x_j - x_i, radius sums ``D``, elastic normal force ``fn`` = K_n u and the
    tangential force on i ``ft`` (M, 2). Disk-wall: ``wall_index`` (K,), ``wall_u``, outward
    ``wall_normal``, ``wall_fn`` and ``wall_ft`` (force on the disk)."""

    pairs: np.ndarray
    u: np.ndarray
    normal: np.ndarray
    branch: np.ndarray
    D: np.ndarray
    fn: np.ndarray
    ft: np.ndarray
    wall_index: np.ndarray
    wall_u: np.ndarray
    wall_normal: np.ndarray
    wall_fn: np.ndarray
    wall_ft: np.ndarray

    @property
    def n_contacts(self) -> int:
        """N_C, the number of disk-disk contacts (M)."""
        return int(self.pairs.shape[0])


def contact_cut(p: Packing) -> float:
    """Smallest overlap (units of d_S) that counts as a force-bearing contact in ``p``.

    With :math:`\\bar u` the mean overlap above round-off (u > CONTACT_ROUNDOFF eps L, L the box side or
    container radius): where the packing has a force scale (:math:`\\bar u` > ZERO_PRESSURE d_S, i.e.
    P* >~ 1e-8 since f_bar ~ 1.2 P* K_n d_S), the cut is
    :math:`\\max(\\mathrm{CONTACT\\_ROUNDOFF}\\,\\epsilon L, \\min(\\mathrm{CONTACT\\_OVERLAP}, c\\,\\bar u))`,
    c = CONTACT_FORCE_FRACTION: the absolute 1e-9 d_S where forces are large, relative to them as
    P* -> 0. Without one (unjammed: every overlap is a relaxation leftover) it is CONTACT_OVERLAP.
    See :mod:`jamkit.constants` for the derivation."""
    floor = CONTACT_ROUNDOFF * _EPS * p.boundary.size
    pairs = contact_pairs(p.positions, p.radii, p.boundary, floor)
    u = []
    if pairs.shape[0]:
        d = p.boundary.displacement(p.positions[pairs[:, 1]] - p.positions[pairs[:, 0]])
        u.append(p.radii[pairs[:, 0]] + p.radii[pairs[:, 1]] - np.hypot(d[:, 0], d[:, 1]))
    u.append(p.boundary.wall_contacts(p.positions, p.radii, skin=-floor).overlap)
    u = np.concatenate(u) if u else np.zeros(0)
    u_mean = float(u.mean()) if u.size else 0.0
    if u_mean <= ZERO_PRESSURE:
        return CONTACT_OVERLAP
    return max(floor, min(CONTACT_OVERLAP, CONTACT_FORCE_FRACTION * u_mean))


_EPS = float(np.finfo(float).eps)


def contacts(p: Packing) -> Contacts:
    """All force-bearing contacts of ``p``, with the forces of the linear law (Eqs. 1-4).

    A contact is force-bearing when its overlap exceeds :func:`contact_cut` (1e-9 d_S in ordinary
    packings; relative to the mean overlap as P* -> 0): smaller overlaps are the numerical leftovers of
    a relaxation stopped at its tolerance or force floor.
    """
    cut = contact_cut(p)
    pairs = contact_pairs(p.positions, p.radii, p.boundary, cut)
    i, j = pairs[:, 0], pairs[:, 1]
    branch = p.boundary.displacement(p.positions[j] - p.positions[i])
    dist = np.hypot(branch[:, 0], branch[:, 1])
    D = p.radii[i] + p.radii[j]
    u = D - dist
    normal = branch / dist[:, None] if pairs.shape[0] else np.zeros((0, 2))
    law = p.law
    if law.frictional:
        ft = law.ks * carry_springs(p.spring_pairs, p.spring_vectors, pairs, p.n)
    else:
        ft = np.zeros((pairs.shape[0], 2))
    w = p.boundary.wall_contacts(p.positions, p.radii, skin=-cut)  # a disk in a corner: once per wall
    k, wu, wn = w.index, w.overlap, w.normal
    wall = p.boundary.wall_law(law)
    # wall_springs (N, 2 S): the spring of contact (k, s) in columns 2 s, 2 s + 1.
    wft = (wall.ks * p.wall_springs.reshape(p.n, -1, 2)[k, w.wall]) if law.frictional else np.zeros((k.shape[0], 2))
    return Contacts(pairs, u, normal, branch, D, law.kn * u, ft, k, wu, wn, wall.kn * wu, wft)


def rattlers(p: Packing, c: Contacts | None = None) -> np.ndarray:
    """Boolean mask of rattlers, by iterative removal.

    A disk is a rattler when it has fewer than 3 force-bearing contacts (frictionless; d + 1 in 2D) or
    fewer than 2 (frictional: two contacts can hold a disk when friction balances the torque), counting
    contacts with the wall and with disks that are not rattlers. Removing a rattler can make its
    neighbours rattlers, so the rule is applied until nothing changes.
    """
    c = contacts(p) if c is None else c
    need = 2 if p.law.frictional else 3
    n = p.n
    wall_count = np.bincount(c.wall_index, minlength=n)
    alive = np.ones(n, bool)
    while True:
        keep = alive[c.pairs[:, 0]] & alive[c.pairs[:, 1]]
        count = wall_count + np.bincount(c.pairs[keep].ravel(), minlength=n)
        new = alive & (count >= need)
        if np.array_equal(new, alive):
            return ~alive
        alive = new


def stress_tensor(p: Packing, c: Contacts | None = None, form: str = "exact") -> np.ndarray:
    """Average stress tensor T (Eq. 10), (2, 2), units of K_n (force per length).

    ``form='exact'``: :math:`T = \\frac{1}{A^*}\\sum_\\alpha\\sum_{\\bar\\alpha} f^{\\alpha\\bar\\alpha}
    \\otimes (x_C^{\\alpha\\bar\\alpha} - x^\\alpha)`, wall contacts included (contact point x_C at
    a = r - u/2 along the normal, Eq. 2). For a disk-disk pair both terms combine into f ⊗ x^{αᾱ}, so the
    exact form equals the branch form plus the wall terms. ``form='branch'``: the approximate form
    :math:`\\frac{1}{A^*}\\sum_{\\{\\alpha\\bar\\alpha\\}} f^{\\alpha\\bar\\alpha}\\otimes x^{\\alpha\\bar\\alpha}`
    over disk-disk contacts only. Compression has negative trace.
    """
    if form not in ("exact", "branch"):
        raise InputError("stress form must be 'exact' or 'branch'.")
    c = contacts(p) if c is None else c
    f_i = -c.fn[:, None] * c.normal + c.ft  # force on i from j
    T = np.einsum("ka,kb->ab", f_i, c.branch)
    if form == "exact" and c.wall_index.shape[0]:
        fw = -c.wall_fn[:, None] * c.wall_normal + c.wall_ft
        lever = (p.radii[c.wall_index] - 0.5 * c.wall_u)[:, None] * c.wall_normal
        T = T + np.einsum("ka,kb->ab", fw, lever)
    return T / p.boundary.area


def _pressure(T: np.ndarray) -> float:
    """P = -tr(T)/2 (Eq. 11; positive under compression, equal to |tr T|/2 for repulsive contacts)."""
    return float(-0.5 * np.trace(T)) + 0.0  # + 0.0 turns -0.0 (no contacts) into 0.0


def normal_forces(p: Packing) -> np.ndarray:
    """Normal force magnitudes K_n u of all disk-disk contacts (the force distribution's sample)."""
    return contacts(p).fn


def force_distribution(p: Packing, bins: int = 30) -> tuple[np.ndarray, np.ndarray]:
    """Probability density of the scaled normal force f / <f> over disk-disk contacts.

    Returns (bin centres, density) with ``bins`` equal bins on [0, max f/<f>]; the density integrates
    to 1. Empty arrays when there are no contacts.
    """
    f = normal_forces(p)
    if f.size == 0:
        return np.zeros(0), np.zeros(0)
    x = f / f.mean()
    dens, edges = np.histogram(x, bins=bins, range=(0.0, float(x.max())), density=True)
    return 0.5 * (edges[1:] + edges[:-1]), dens


def contact_number_density(p: Packing, c: Contacts | None = None) -> float:
    r"""Contact number density :math:`\rho_{NC} = N_C / A^* = Z \rho_V / (2 \langle A_G \rangle)` (Eq. 8),
    disk-disk contacts per unit area (units 1/d_S^2)."""
    c = contacts(p) if c is None else c
    return c.n_contacts / p.boundary.area


def contact_statistics(p: Packing, c: Contacts | None = None) -> dict:
    """Contact averages used by the theory: <U>, <U^2>, Cor(D, U), <D^2>/<r^2>, <D^2 (U - U^2)>/<r^2>.

    Averages run over disk-disk contacts, U = u / D; <r^2> runs over disks. Cor(D, U) is Pearson's
    correlation coefficient (Fig. 3); NaN when undefined (fewer than 2 contacts or no spread in D).
    """
    c = contacts(p) if c is None else c
    r2 = float(np.mean(p.radii**2))
    if c.n_contacts == 0:
        nan = float("nan")
        return dict(u_mean=0.0, u2_mean=0.0, cor_du=nan, d2_over_r2=nan, d2u_over_r2=0.0)
    U = c.u / c.D
    dd, du = c.D - c.D.mean(), U - U.mean()
    denom = math.sqrt(float(np.dot(dd, dd)) * float(np.dot(du, du)))
    return dict(
        u_mean=float(U.mean()),
        u2_mean=float(np.mean(U**2)),
        cor_du=float(np.dot(dd, du) / denom) if denom > 0 else float("nan"),
        d2_over_r2=float(np.mean(c.D**2) / r2),
        d2u_over_r2=float(np.mean(c.D**2 * (U - U**2)) / r2),
    )


def measure(p: Packing, phi: bool = False, c: Contacts | None = None) -> dict:
    """The bulk quantities of a static packing, keyed as ``jamkit measure --json`` (:data:`MEASURE_KEYS`).

    rho_v (Eq. 5); phi = union area / A* (the exact union of the disks clipped to the container, see
    :func:`packing_fraction`; only when ``phi=True``, else None); phi_eq6 = Eq. 6 as printed,
    rho_V - A_overlap / A*, not clipped to the container (:func:`overlap_fraction_eq6`; with phi);
    z = 2 N_C / N with rattlers, N_C the disk-disk contacts (the right-hand side of Eq. 7: this is the Z
    of the paper, whose Z_C = 3.79 counts "contacts between disks"); z_with_wall = (2 N_C + N_W) / N =
    (1/N) sum_alpha Z_alpha, the left-hand side of Eq. 7 with every disk's wall contact counted (larger
    by N_W / N, a boundary share that falls as N^(-1/2)); z_no_rattlers = 2 N_C' / (N - N_r) over non-rattlers;
    p_wall = f_tot / (2 pi R) (Eq. 9; None in a periodic box); p_stress and p_stress_branch = -tr(T)/2
    (Eq. 11) of the exact and branch forms of Eq. 10; p_star = p_wall / K_n (p_stress / K_n periodic);
    u_mean, u2_mean, cor_du, d2_over_r2 over disk-disk contacts; n_contacts = N_C.

    >>> import jamkit
    >>> p = jamkit.Packing([[4.55, 5.0], [5.45, 5.0]], [0.5, 0.5], boundary=jamkit.PeriodicBox(side=10.0))
    >>> m = jamkit.measure(p)
    >>> m["n_contacts"], round(m["z"], 3), round(m["u_mean"], 3)
    (1, 1.0, 0.1)
    """
    c = contacts(p) if c is None else c
    rat = rattlers(p, c)
    n, nr = p.n, int(rat.sum())
    keep = ~rat[c.pairs[:, 0]] & ~rat[c.pairs[:, 1]]
    p_stress = _pressure(stress_tensor(p, c, "exact"))
    p_branch = _pressure(stress_tensor(p, c, "branch"))
    if p.boundary.has_wall:
        p_wall = float(np.sum(c.wall_fn) / p.boundary.perimeter)
        p_star = p_wall / p.law.kn
    else:
        p_wall = None
        p_star = p_stress / p.law.kn
    stats = contact_statistics(p, c)
    return {
        "rho_v": p.rho_v,
        "phi": packing_fraction(p) if phi else None,
        "phi_eq6": overlap_fraction_eq6(p) if phi else None,
        "z": 2.0 * c.n_contacts / n,
        "z_with_wall": (2.0 * c.n_contacts + c.wall_index.shape[0]) / n,
        "z_no_rattlers": 2.0 * int(keep.sum()) / (n - nr) if n > nr else 0.0,
        "n_rattlers": nr,
        "n_wall_contacts": int(c.wall_index.shape[0]),
        "p_wall": p_wall,
        "p_stress": p_stress,
        "p_stress_branch": p_branch,
        "p_star": p_star,
        "u_mean": stats["u_mean"],
        "u2_mean": stats["u2_mean"],
        "cor_du": stats["cor_du"],
        "d2_over_r2": stats["d2_over_r2"],
        "n_contacts": c.n_contacts,
    }


def is_jammed(p_star: float) -> bool:
    """A relaxed state counts as jammed when P* exceeds :data:`~jamkit.constants.ZERO_PRESSURE`."""
    return p_star > ZERO_PRESSURE


# --- exact area of the union of disks, clipped to the container (Eq. 6) ---------------------------

def union_area(p: Packing) -> float:
    """Exact area of the union of the disks, clipped to the container (units d_S^2).

    The boundary clips by its own shape (:meth:`~jamkit.boundaries.base.Boundary.union_area`): circular
    container, Green's theorem on the boundary of (union of disks) ∩ container (arcs of each disk circle
    inside the container and inside no other disk, plus the arcs of the container inside some disk);
    periodic box, the sum of disk ∩ power-cell areas; a box of flat walls, the same pieces clipped by its
    walls. Triple and higher overlaps are handled exactly (no pair-lens approximation).

    >>> import jamkit
    >>> p = jamkit.Packing([[0.0, 0.0]], [0.5], boundary=jamkit.CircularWall(radius=3.0))
    >>> round(float(union_area(p)) / math.pi, 12)
    0.25
    """
    overlapping = contact_pairs(p.positions, p.radii, p.boundary)  # geometric overlap, u > 0
    return p.boundary.union_area(p.positions, p.radii, neighbour_lists(overlapping, p.n))


def packing_fraction(p: Packing) -> float:
    """Volume fraction :math:`\\varphi` = (area of the union of the disks, clipped to the container) / A*.

    This is what the container holds: the part of a disk pressed into the wall (a wall overlap) is not
    counted. The paper's Eq. 6, :math:`\\varphi = \\rho_V - A_\\mathrm{overlap}/A^*` with
    A_overlap the disk-disk intersections, counts the parts of disks beyond the wall and so exceeds this
    value by the disk area beyond the wall over A* (only where disks press into the wall; both agree in a
    periodic box). Eq. 6 is :func:`overlap_fraction_eq6`. Regions covered by three disks are exact in both.
    """
    return union_area(p) / p.boundary.area


def overlap_fraction_eq6(p: Packing) -> float:
    """Eq. 6 as printed: :math:`\\varphi_6 = \\rho_V - A_\\mathrm{overlap}/A^*`, with A_overlap the disk
    area counted more than once (A minus the area of the union, not clipped to the container; a region
    covered by k disks counts k - 1 times).

    Differs from :func:`packing_fraction` by the disk area that lies beyond the container wall (over A*).
    """
    if not p.boundary.has_wall:
        return packing_fraction(p)
    # Grown by 2 r_max, the container holds every disk whole (a centre lies within R + r_max).
    open_box = p.replace(boundary=p.boundary.scaled(1.0 + 2.0 * float(p.radii.max()) / p.boundary.size))
    return union_area(open_box) / p.boundary.area


# --- bulk modulus from a P*(rho_V) curve (Eqs. 15 and 30) ------------------------------------------

def pressure_slope(x: np.ndarray, p_star: np.ndarray) -> np.ndarray:
    """dP*/dx by the one finite-difference stencil jamkit uses for K* (runs and theory-check alike).

    Second-order central differences on the actual spacing inside, first-order one-sided differences at
    the two ends (``numpy.gradient(..., edge_order=1)``). Why first-order ends: P* has a kink at jamming
    and is strongly curved just above it; a second-order one-sided formula extrapolates that curvature
    into a slope that can even be negative at the first jammed state, while the first-order end is the
    secant slope, between the true slopes at its two points. ``x`` strictly increasing, length >= 2.
    """
    return np.gradient(p_star, x, edge_order=1)


def bulk_modulus(rho_v: np.ndarray, p_star: np.ndarray) -> np.ndarray:
    """Reduced bulk modulus :math:`K^* = \\rho_V\\, dP^*/d\\rho_V` (Eq. 15; Eq. 30 with rho_V = rho_VC + Δrho_V).

    Finite differences on the jammed part of the curve only (P* > ZERO_PRESSURE), because P* has a kink
    at jamming, with the stencil of :func:`pressure_slope` (second-order inside, first-order ends).
    Unjammed states get K* = 0; a lone jammed state gets NaN.

    >>> rho = np.array([0.80, 0.85, 0.90, 0.95])
    >>> bulk_modulus(rho, np.array([0.0, 0.05, 0.10, 0.15])).round(6).tolist()
    [0.0, 0.85, 0.9, 0.95]
    """
    rho_v, p_star = np.asarray(rho_v, float), np.asarray(p_star, float)
    if rho_v.shape != p_star.shape or rho_v.ndim != 1:
        raise InputError("rho_v and p_star must be 1-D arrays of the same length.")
    k = np.zeros_like(p_star)
    jam = np.flatnonzero(p_star > ZERO_PRESSURE)
    if jam.size == 1:
        k[jam] = np.nan
    elif jam.size >= 2:
        k[jam] = rho_v[jam] * pressure_slope(rho_v[jam], p_star[jam])
    return k
