"""Cross-checks of jamkit against pymunk (Chipmunk2D): contact geometry, collisions, hard-disk jamming.

pymunk is an impulse-based rigid-body engine: it has no contact stiffness, so overlaps, forces and
absolute pressures cannot be compared with jamkit's soft disks. Three things can (docs/pymunk.md):

1. **Contact geometry** (:func:`compare_contact_geometry`): on the same configuration both engines must
   find the same touching pairs, depths, normals and contact points, to round-off; the wall exactly
   against tangent segments, and within the polygon error against the ring pymunk simulates.
2. **Collisions** (:func:`rigid_collision`, :func:`pymunk_collision`, :func:`soft_collision`): two
   disks against the analytic rigid-body impact with Newton restitution and Coulomb friction.
3. **Hard-disk jamming** (:func:`jamming_ensemble`): pymunk's hard disks jam where the soft solver's
   pressure leaves zero, so rho_VC and Z_C must agree within bands set by the ensemble spread and by
   the two engines' different physics.

Analytic two-disk impact (uniform disks, :math:`I = m r^2 / 2`)
--------------------------------------------------------------
Disk 0 and disk 1 touch with unit normal n from 0 to 1 and tangent :math:`t = (-n_y, n_x)`. The
relative velocity of the contact points (1 relative to 0) has components

.. math:: g_n = (v_1 - v_0)\\cdot n, \\qquad g_t = (v_1 - v_0)\\cdot t - \\omega_0 r_0 - \\omega_1 r_1,

(:math:`g_n < 0`: approach). An impulse :math:`J = J_n n + J_t t` on disk 1 (-J on disk 0) changes
:math:`v_1` by :math:`J/m_1`, :math:`v_0` by :math:`-J/m_0` and both spins by :math:`-r_k J_t / I_k`, so

.. math:: \\Delta g_n = J_n / m^*, \\qquad \\Delta g_t = J_t\\,(1/m^* + r_0^2/I_0 + r_1^2/I_1) = 3 J_t / m^*

with :math:`m^* = m_0 m_1/(m_0 + m_1)`: for uniform disks the tangential effective mass is
:math:`m^*/3` (for solid spheres it would be :math:`2m^*/7`). Newton's restitution
:math:`g_n' = -e\\,g_n` gives :math:`J_n = (1+e)\\,m^*|g_n|`. Stopping the slip (rolling without
sliding at the contact) needs :math:`|J_t| = m^*|g_t|/3`; Coulomb allows :math:`|J_t| \\le \\mu J_n`. Hence

* **stick** if :math:`|g_t| \\le 3\\mu(1+e)|g_n|`: :math:`g_t' = 0`;
* **slide** throughout otherwise: :math:`J_t = -\\mu J_n\\,\\mathrm{sgn}\\,g_t`,
  :math:`g_t' = g_t - 3\\mu(1+e)|g_n|\\,\\mathrm{sgn}\\,g_t`.

In 2D the slip direction cannot reverse (slip decreases monotonically and, once zero, the rigid contact
sticks), so Newton's and Poisson's hypotheses agree here. We report the normal restitution
:math:`e_n = -g_n'/g_n`, the tangential restitution :math:`\\beta = -g_t'/g_t` (rigid: 0 when sticking,
:math:`3\\mu(1+e)|g_n|/|g_t| - 1 \\in (-1, 0)` when sliding) and the slip ratio
:math:`s = |J_t| / (\\mu J_n)` (1: slid throughout; rigid stick: :math:`|g_t|/(3\\mu(1+e)|g_n|) < 1`).

The soft model differs in the tangential direction
--------------------------------------------------
jamkit's contact has a tangential spring :math:`K_s = K_n/2` capped at :math:`\\mu K_n u` (Eq. 4) and
dashpots with damping ratio :math:`\\xi(e)`. Normal: the linear spring-dashpot contact gives exactly
:math:`g_n' = -e g_n` (contact ends at u = 0; :func:`jamkit.law.damping_ratio_from_restitution`), so e_n
matches as dt -> 0. Tangential: the cap uses the elastic force, and over a contact
:math:`\\int K_n u\\,dt = J_n` exactly (the dashpot impulse :math:`\\gamma\\int \\dot u\\,dt` vanishes
because u starts and ends at 0); so *when the contact slides throughout*, :math:`J_t = \\mu J_n` as in
the rigid model. The spring can only keep sliding while :math:`K_s|g_t| > \\mu K_n \\dot u`, which holds for
the whole contact when :math:`|g_t| > 3\\mu(1+e)|g_n|` (the rigid sliding condition; at the start it needs
only :math:`|g_t| > 2\\mu|g_n|`). Below it the rigid contact sticks with :math:`g_t' = 0`, while the soft
one sticks part of the time and its loaded spring springs back: :math:`g_t' \\ne 0` (often reversed,
:math:`\\beta > 0`), and :math:`s < 1` strictly (the cap is not met throughout). So: e_n must match in all
regimes; the stick/slip classification (s = 1 versus s < 1) must match; beta and s must match only in
the sliding regime. The soft run is made quasi-rigid by scaling the velocities to
:math:`|g| = \\epsilon\\,D\\,\\omega_0` (:math:`\\omega_0 = \\sqrt{K_n/m^*}`, default :math:`\\epsilon = 10^{-5}`):
the normal then turns by ~ :math:`\\pi\\epsilon\\,g_t/|g|` during the contact, an O(epsilon) error (at
:math:`\\epsilon = 10^{-3}` it is visible: the e_n error stalls near 7e-3 for g_t/g_n ~ 3).
"""

from __future__ import annotations

import math
import statistics
from dataclasses import dataclass

import numpy as np

from .boundary import CircularWall
from .errors import InputError
from .packing import Packing

__all__ = [
    "CollisionOutcome", "rigid_collision", "pymunk_collision", "soft_collision", "collision_outcome",
    "collision_cases", "collision_convergence", "compare_contact_geometry", "jamming_ensemble",
    "run_crosscheck", "format_table", "TOLERANCES", "SYSTEMATIC", "jamming_bands", "touching_numbers",
]

#: Tolerances of the cross-checks, each with its reason (see the module docstring and docs/pymunk.md).
TOLERANCES = {
    # Geometry: coordinates are O(R) ~ 15 d_S; both engines compute |x_j - x_i| and (x_j - x_i)/|.| in
    # double precision by different sequences of operations: ~ 10 eps R ~ 3e-14. 1e-11 leaves margin.
    "geometry": 1e-11,
    # Normal restitution in pymunk: one impulse, exact up to the solver's round-off.
    "pymunk_e": 1e-9,
    # Tangential outcome in pymunk (beta, slip) with the exact-normal placement: round-off.
    "pymunk_t": 1e-9,
    # Soft solver at dt = t_c / 400 and epsilon = 1e-5: O(dt) from the dashpot force jump at contact
    # onset (measured |e_n error| 8.5e-4 at t_c/400, halving with dt; docs/pymunk.md) and O(pi epsilon
    # g_t/g_n) ~ 1e-4 from the normal turning during the contact.
    "soft_e": 3e-3,
    # beta in the sliding regime: measured <= 2e-4 at t_c/400.
    "soft_t": 2e-3,
    # Stick/slip class of the soft contact: "slid throughout" when the slip ratio |J_t|/(mu J_n) is within
    # this of 1. Sliding cases reach 1 - 8e-4 at t_c/400 (O(dt)); the sticking case at 0.8 of the
    # threshold stays at 1 - 2e-2.
    "slip_class": 5e-3,
}


# --- collisions -------------------------------------------------------------------------------------

@dataclass(frozen=True)
class CollisionOutcome:
    """Outcome of a two-disk impact in the frame of the impact normal (see the module docstring).

    ``g_n``, ``g_t`` before and ``g_n_out``, ``g_t_out`` after (contact-point relative velocity of disk 1
    relative to disk 0), impulses on disk 1 ``j_n``, ``j_t``, normal restitution ``e_n = -g_n_out/g_n``,
    tangential restitution ``beta = -g_t_out/g_t`` (NaN if g_t = 0), slip ratio
    ``slip = |j_t| / (mu j_n)`` (NaN if mu = 0), and the ``regime`` ('stick' or 'slide') by the rigid
    criterion :math:`|g_t| \\le 3\\mu(1+e)|g_n|`.
    """

    g_n: float
    g_t: float
    g_n_out: float
    g_t_out: float
    j_n: float
    j_t: float
    e_n: float
    beta: float
    slip: float
    regime: str


def _frame(radii, normal):
    r = np.asarray(radii, float).reshape(2)
    if np.any(r <= 0):
        raise InputError("radii must be positive.")
    n = np.asarray(normal, float).reshape(2)
    norm = float(np.hypot(n[0], n[1]))
    if norm == 0:
        raise InputError("the impact normal must be a non-zero vector.")
    n = n / norm
    return r, n, np.array([-n[1], n[0]]), math.pi * r**2


def _contact_velocity(r, n, t, v, w):
    g = v[1] - v[0]
    return float(g @ n), float(g @ t - w[0] * r[0] - w[1] * r[1])


def collision_outcome(radii, v_in, w_in, v_out, w_out, *, normal=(1.0, 0.0), restitution: float = 1.0,
                      mu: float = 0.0) -> CollisionOutcome:
    """The :class:`CollisionOutcome` of velocities (2, 2) and spins (2,) before and after an impact."""
    r, n, t, m = _frame(radii, normal)
    v_in, v_out = np.asarray(v_in, float).reshape(2, 2), np.asarray(v_out, float).reshape(2, 2)
    w_in, w_out = np.asarray(w_in, float).reshape(2), np.asarray(w_out, float).reshape(2)
    gn, gt = _contact_velocity(r, n, t, v_in, w_in)
    gn2, gt2 = _contact_velocity(r, n, t, v_out, w_out)
    J = m[1] * (v_out[1] - v_in[1])
    jn, jt = float(J @ n), float(J @ t)
    slide = abs(gt) > 3.0 * mu * (1.0 + restitution) * abs(gn)
    return CollisionOutcome(
        g_n=gn, g_t=gt, g_n_out=gn2, g_t_out=gt2, j_n=jn, j_t=jt, e_n=-gn2 / gn,
        beta=(-gt2 / gt) if gt != 0 else math.nan,
        slip=(abs(jt) / (mu * jn)) if mu * jn > 0 else math.nan,
        regime="slide" if slide else "stick",
    )


def _check_collision(velocities, spins, restitution, mu):
    v = np.asarray(velocities, float).reshape(2, 2)
    w = np.asarray(spins, float).reshape(2)
    if not (np.all(np.isfinite(v)) and np.all(np.isfinite(w))):
        raise InputError("velocities and spins must be finite.")
    if not 0.0 <= restitution <= 1.0:
        raise InputError(f"restitution e must be in [0, 1], got {restitution!r}.")
    if not (math.isfinite(mu) and mu >= 0):
        raise InputError(f"friction mu must be >= 0, got {mu!r}.")
    return v, w


def rigid_collision(radii, velocities, spins=(0.0, 0.0), *, normal=(1.0, 0.0), restitution: float = 1.0,
                    mu: float = 0.0) -> CollisionOutcome:
    """The analytic rigid-body impact of two uniform disks (module docstring): Newton restitution e,
    Coulomb friction mu, stick when :math:`|g_t| \\le 3\\mu(1+e)|g_n|`.

    >>> o = rigid_collision([0.5, 0.5], [[0, 0], [-1.0, 0.5]], restitution=0.5, mu=0.5)
    >>> o.regime, round(o.e_n, 12), round(o.g_t_out, 12)
    ('stick', 0.5, 0.0)
    >>> o = rigid_collision([0.5, 0.5], [[0, 0], [-1.0, 3.0]], restitution=0.5, mu=0.5)
    >>> o.regime, round(o.g_t_out, 12), round(o.slip, 12)
    ('slide', 0.75, 1.0)
    """
    v, w = _check_collision(velocities, spins, restitution, mu)
    r, n, t, m = _frame(radii, normal)
    gn, gt = _contact_velocity(r, n, t, v, w)
    if gn >= 0:
        raise InputError("the disks must approach: (v_1 - v_0) . n < 0.")
    mstar = m[0] * m[1] / (m[0] + m[1])
    jn = (1.0 + restitution) * mstar * (-gn)
    jt_stick = -mstar * gt / 3.0
    jt = jt_stick if abs(jt_stick) <= mu * jn else -math.copysign(mu * jn, gt)
    J = jn * n + jt * t
    inertia = 0.5 * m * r**2
    v_out = np.array([v[0] - J / m[0], v[1] + J / m[1]])
    w_out = w - r * jt / inertia
    return collision_outcome(r, v, w, v_out, w_out, normal=n, restitution=restitution, mu=mu)


def pymunk_collision(radii, velocities, spins=(0.0, 0.0), *, normal=(1.0, 0.0), restitution: float = 1.0,
                     mu: float = 0.0, dt: float = 1e-3, approach: float = 0.0) -> CollisionOutcome:
    """The same impact in pymunk (:func:`jamkit.backends.pymunk.two_disk_collision`): pair elasticity
    e and friction mu (sqrt of each on each shape). ``approach`` = 0 resolves the impact with the exact
    normal; ``approach`` > 0 flies the disks in and converges as O(dt)."""
    from .backends.pymunk import two_disk_collision

    v, w = _check_collision(velocities, spins, restitution, mu)
    v_out, w_out = two_disk_collision(radii, v, w, normal=normal, restitution=restitution, mu=mu, dt=dt,
                                      approach=approach)
    return collision_outcome(radii, v, w, v_out, w_out, normal=normal, restitution=restitution, mu=mu)


def soft_collision(radii, velocities, spins=(0.0, 0.0), *, normal=(1.0, 0.0), restitution: float = 1.0,
                   mu: float = 0.0, steps_per_contact: int = 400, epsilon: float = 1e-5,
                   kn: float = 1.0, kernel: str | None = "numpy") -> CollisionOutcome:
    """The same impact with jamkit's soft contact (``LinearContact.with_restitution(e, mu=mu)``,
    K_s = K_n/2) integrated by :func:`jamkit.dynamics.integrate` with dt = t_c / ``steps_per_contact``,
    t_c = pi / omega_d the duration of a head-on contact. Velocities are scaled to
    :math:`|g| = \\epsilon D \\omega_0` for the run and scaled back (the rigid outcome is linear in them)."""
    from .dynamics import integrate
    from .law import LinearContact

    v, w = _check_collision(velocities, spins, restitution, mu)
    r, n, t, m = _frame(radii, normal)
    if not (isinstance(steps_per_contact, (int, np.integer)) and steps_per_contact >= 4):
        raise InputError("steps_per_contact must be an integer >= 4.")
    if not 0 < epsilon < 0.1:
        raise InputError("epsilon must be in (0, 0.1): the soft run must stay quasi-rigid.")
    if restitution <= 0:
        raise InputError("the soft contact needs restitution e > 0 (e = 0 is an overdamped contact).")
    gn, gt = _contact_velocity(r, n, t, v, w)
    if gn >= 0:
        raise InputError("the disks must approach: (v_1 - v_0) . n < 0.")
    law = LinearContact.with_restitution(restitution, mu=mu, kn=kn)
    mstar = m[0] * m[1] / (m[0] + m[1])
    w0 = math.sqrt(kn / mstar)
    xi = law.normal_damping
    tc = math.pi / (w0 * math.sqrt(1.0 - xi * xi))
    D = float(r.sum())
    scale = epsilon * D * w0 / math.hypot(gn, gt)
    dt = tc / steps_per_contact
    p = Packing(np.array([[0.0, 0.0], D * n]), r, boundary=CircularWall(radius=100.0), law=law,
                velocities=v * scale, spins=(w * scale) if law.frictional else None)
    # Contact lasts ~t_c (a sliding or sticking tangential part does not lengthen it); 1.5 t_c suffices.
    q = integrate(p, dt, int(1.5 * steps_per_contact) + 2, kernel=kernel)
    if np.hypot(*(q.positions[1] - q.positions[0])) <= D:
        raise InputError("the soft contact had not ended after 1.5 t_c.")  # pragma: no cover
    w_out = (q.spins / scale) if law.frictional else w
    return collision_outcome(r, v, w, q.velocities / scale, w_out, normal=n, restitution=restitution, mu=mu)


def collision_cases() -> list[dict]:
    """The collisions the cross-check runs, each a dict of (name, radii, velocities, spins, normal,
    restitution, mu): head-on equal and unequal disks, oblique sticking and sliding impacts (the
    friction threshold is :math:`|g_t| = 3\\mu(1+e)|g_n|`; the two marginal cases sit at 0.8 and 1.25 times
    it), and a slide driven by spin alone."""
    n = (0.6, 0.8)
    t = (-0.8, 0.6)

    def rel(gn, gt, nn=n, tt=t):  # velocity of disk 1 (disk 0 at rest) with contact velocity (gn, gt)
        return ((0.0, 0.0), (gn * nn[0] + gt * tt[0], gn * nn[1] + gt * tt[1]))

    return [
        dict(name="head-on e=0.5", radii=(0.5, 0.5), velocities=((0, 0), (-1.0, 0.0)), spins=(0, 0),
             normal=(1.0, 0.0), restitution=0.5, mu=0.0),
        dict(name="head-on unequal e=0.9", radii=(0.5, 0.7), velocities=((0.3, 0), (-0.7, 0.0)), spins=(0, 0),
             normal=(1.0, 0.0), restitution=0.9, mu=0.0),
        dict(name="oblique stick mu=0.5", radii=(0.5, 0.7), velocities=rel(-1.0, 0.5), spins=(0, 0),
             normal=n, restitution=0.5, mu=0.5),
        dict(name="oblique slide mu=0.2", radii=(0.5, 0.7), velocities=rel(-0.6, 2.0), spins=(0, 0),
             normal=n, restitution=0.5, mu=0.2),
        dict(name="marginal stick 0.8x", radii=(0.5, 0.5), velocities=rel(-1.0, 1.44, (1.0, 0.0), (0.0, 1.0)),
             spins=(0, 0), normal=(1.0, 0.0), restitution=0.5, mu=0.4),
        dict(name="marginal slide 1.25x", radii=(0.5, 0.5), velocities=rel(-1.0, 2.25, (1.0, 0.0), (0.0, 1.0)),
             spins=(0, 0), normal=(1.0, 0.0), restitution=0.5, mu=0.4),
        dict(name="spin-driven slide mu=0.3", radii=(0.5, 0.5), velocities=((0, 0), (-1.0, 0.0)),
             spins=(4.0, 0.0), normal=(1.0, 0.0), restitution=0.8, mu=0.3),
    ]


def collision_convergence(case: dict | None = None, steps=(25, 50, 100, 200, 400, 800)) -> list[dict]:
    """Soft-solver outcome of ``case`` (default: the oblique sliding one) as dt = t_c / steps shrinks,
    with its errors against the rigid result: the convergence table of docs/pymunk.md."""
    case = collision_cases()[3] if case is None else case
    kw = {k: case[k] for k in ("normal", "restitution", "mu")}
    rigid = rigid_collision(case["radii"], case["velocities"], case["spins"], **kw)
    rows = []
    for s in steps:
        o = soft_collision(case["radii"], case["velocities"], case["spins"], steps_per_contact=s, **kw)
        rows.append(dict(steps_per_contact=s, e_n=o.e_n, beta=o.beta, slip=o.slip,
                         err_e=abs(o.e_n - rigid.e_n),
                         err_beta=abs(o.beta - rigid.beta) if not math.isnan(rigid.beta) else math.nan))
    return rows


# --- contact geometry -------------------------------------------------------------------------------

def compare_contact_geometry(packing: Packing, *, n_segments: int | None = None) -> dict:
    """pymunk's contacts of ``packing`` against jamkit's, as a dict of differences.

    Disk-disk pairs and wall contacts are compared among contacts with overlap above
    ``jamkit.constants.CONTACT_OVERLAP`` (jamkit's force-bearing contacts, :func:`jamkit.measure.contacts`);
    the raw pair sets (u > 0) against :func:`jamkit.neighbors.contact_pairs`. Keys: ``pairs_equal``,
    ``raw_pairs_equal``, ``wall_equal``, ``n_pairs``, ``n_wall``, ``depth``, ``normal``, ``point``,
    ``wall_depth``, ``wall_normal``, ``wall_point`` (largest absolute differences, d_S), and for the
    segment ring ``ring_depth`` (largest jamkit - pymunk depth, must lie in [0, ``ring_bound``]),
    ``ring_normal`` (largest normal difference, must be <= ``ring_normal_bound`` = 2 sin(pi/2n)).
    """
    from . import constants
    from .backends.pymunk import GEOMETRY_RING_TOLERANCE, contact_geometry, ring_error, segments_for
    from .measure import contacts
    from .neighbors import contact_pairs

    if not isinstance(packing, Packing) or not isinstance(packing.boundary, CircularWall):
        raise InputError("compare_contact_geometry needs a jamkit.Packing in a CircularWall.")
    cut = getattr(constants, "CONTACT_OVERLAP", 0.0)
    jk = contacts(packing)
    raw = contact_pairs(packing.positions, packing.radii, packing.boundary)
    pm = contact_geometry(packing, wall="tangent")
    keep = pm.u > cut
    wkeep = pm.wall_u > cut
    out = dict(n_pairs=jk.n_contacts, n_wall=int(jk.wall_index.shape[0]))
    out["raw_pairs_equal"] = bool(np.array_equal(raw, pm.pairs))
    out["pairs_equal"] = bool(np.array_equal(jk.pairs, pm.pairs[keep]))
    out["wall_equal"] = bool(np.array_equal(jk.wall_index, pm.wall_index[wkeep]))

    def diff(a, b):
        return float(np.max(np.abs(a - b), initial=0.0)) if a.shape == b.shape else math.inf

    x_c = packing.positions[jk.pairs[:, 0]] + (packing.radii[jk.pairs[:, 0]] - 0.5 * jk.u)[:, None] * jk.normal
    out["depth"] = diff(jk.u, pm.u[keep])
    out["normal"] = diff(jk.normal, pm.normal[keep])
    out["point"] = diff(x_c, pm.point[keep])
    k = jk.wall_index
    xw = packing.positions[k] + (packing.radii[k] - 0.5 * jk.wall_u)[:, None] * jk.wall_normal
    out["wall_depth"] = diff(jk.wall_u, pm.wall_u[wkeep])
    out["wall_normal"] = diff(jk.wall_normal, pm.wall_normal[wkeep])
    out["wall_point"] = diff(xw, pm.wall_point[wkeep])
    # The ring: depths against chords sit below the circle's by 0 .. R (1 - cos(pi/n)).
    R = packing.boundary.radius
    n = segments_for(R, GEOMETRY_RING_TOLERANCE) if n_segments is None else int(n_segments)
    ring = contact_geometry(packing, wall="ring", n_segments=n)
    bound = ring_error(R, n)
    rr = np.hypot(packing.positions[:, 0], packing.positions[:, 1])
    u_circle = rr + packing.radii - R
    # A disk pressed into the ring also overlaps the neighbouring chords; its deepest chord contact is
    # the one with the nearest chord, whose deficit the bound is about.
    rk, ru, rn = ring.deepest_wall()
    out["ring_depth_min"] = float(np.min(u_circle[rk] - ru, initial=0.0))
    out["ring_depth"] = float(np.max(u_circle[rk] - ru, initial=0.0))
    radial = packing.positions[rk] / rr[rk, None] if rk.size else np.zeros((0, 2))
    out["ring_normal"] = float(np.max(np.hypot(*(radial - rn).T), initial=0.0)) if rk.size else 0.0
    out["ring_bound"] = bound
    out["ring_normal_bound"] = 2.0 * math.sin(math.pi / (2 * n))
    # Every jamkit wall contact deeper than the bound must be found on the ring.
    deep = np.flatnonzero(u_circle > bound)
    out["ring_missing"] = int(np.setdiff1d(deep, rk).shape[0])
    out["n_segments"] = n
    return out


# --- jamming ------------------------------------------------------------------------------------------

def touching_numbers(p: Packing, gap_tol: float) -> tuple[float, float, float]:
    """(Z, Z without rattlers, rattler fraction) of ``p`` with "touching" = gap below ``gap_tol`` (d_S),
    overlaps included: the rule pymunk's hard-disk packings are counted with
    (:func:`jamkit.backends.pymunk.compress_to_jamming`), applied to a jamkit packing. Z counts disk-disk
    contacts only (2 M / N, Eq. 7); rattlers by :func:`jamkit.rattlers` on these contact lists.
    """
    from .measure import Contacts, rattlers
    from .neighbors import verlet_pairs

    pos, r = p.positions, p.radii
    pairs = verlet_pairs(pos, r, p.boundary, max(float(gap_tol), 0.0))
    d = p.boundary.displacement(pos[pairs[:, 1]] - pos[pairs[:, 0]])
    gap = np.hypot(d[:, 0], d[:, 1]) - r[pairs[:, 0]] - r[pairs[:, 1]]
    pairs = pairs[gap < gap_tol]
    wall = np.flatnonzero(p.boundary.radius - np.hypot(pos[:, 0], pos[:, 1]) - r < gap_tol)
    m, k = pairs.shape[0], wall.shape[0]
    zm, zk = np.zeros(m), np.zeros(k)
    c = Contacts(pairs=pairs, u=zm, normal=np.zeros((m, 2)), branch=np.zeros((m, 2)), D=zm, fn=zm,
                 ft=np.zeros((m, 2)), wall_index=wall, wall_u=zk, wall_normal=np.zeros((k, 2)), wall_fn=zk,
                 wall_ft=np.zeros((k, 2)))
    rat = rattlers(p, c)
    n, nr = p.n, int(rat.sum())
    keep = ~rat[pairs[:, 0]] & ~rat[pairs[:, 1]]
    return 2.0 * m / n, (2.0 * int(keep.sum()) / (n - nr) if n > nr else 0.0), nr / n


def jamming_ensemble(n: int = 500, seeds: int = 5, mu: float = 0.0, *, progress: bool = False,
                     kernel: str | None = None, pymunk_options: dict | None = None) -> dict:
    """jamkit's and pymunk's jamming points over ``seeds`` seeds of ``jamkit.scenarios.loose(n, seed, mu)``.

    jamkit: :func:`jamkit.protocols.find_jamming_point` (soft disks, rho_VC = midpoint of the bracket
    between the last state with P* <= 1e-8 and the first with P* > 1e-8, bisected to 1e-4).
    pymunk: :func:`jamkit.backends.pymunk.compress_to_jamming` (hard disks
    compressed by the moving wall until it is blocked). Returns per-seed lists and their means and
    standard deviations. ``jamkit_*_gap`` are jamkit's packings counted with pymunk's touching rule
    (:func:`touching_numbers` at pymunk's ``gap_tol``), so that Z is compared like with like.
    """
    from .backends.pymunk import compress_to_jamming
    from .protocols import find_jamming_point
    from .scenarios import loose

    rows = []
    for s in range(seeds):
        start = loose(n, s, mu=mu)
        jp = find_jamming_point(start, kernel=kernel)
        from .measure import measure

        m = measure(jp.packing)
        hj = compress_to_jamming(start, **(pymunk_options or {}))
        zg, zg_nr, fr_g = touching_numbers(jp.packing, hj.gap_tol)
        rows.append(dict(
            seed=s, jamkit_rho=jp.rho_vc, jamkit_z=jp.z_c, jamkit_z_nr=jp.z_c_no_rattlers,
            jamkit_rattlers=m["n_rattlers"] / n, jamkit_z_gap=zg, jamkit_z_nr_gap=zg_nr,
            jamkit_rattlers_gap=fr_g, pymunk_rho=hj.rho_v, pymunk_z=hj.z,
            pymunk_z_nr=hj.z_no_rattlers, pymunk_rattlers=hj.rattler_fraction,
            pymunk_mean_overlap=hj.mean_overlap, pymunk_max_overlap=hj.max_overlap,
            pymunk_seconds=hj.wall_seconds,
        ))
        if progress:
            print(f"seed {s}: jamkit rho_VC {jp.rho_vc:.4f} Z_C' {jp.z_c_no_rattlers:.3f} | pymunk rho_J "
                  f"{hj.rho_v:.4f} Z' {hj.z_no_rattlers:.3f}", flush=True)
    summary = {}
    for key in rows[0]:
        if key == "seed":
            continue
        vals = [r[key] for r in rows]
        summary[key] = (statistics.fmean(vals), statistics.stdev(vals) if len(vals) > 1 else 0.0)
    return dict(rows=rows, summary=summary, n=n, seeds=seeds, mu=mu)


# --- the whole cross-check ------------------------------------------------------------------------

def _row(check: str, jamkit_value, pymunk_value, tolerance, passed: bool, note: str = "") -> dict:
    return dict(check=check, jamkit=jamkit_value, pymunk=pymunk_value, tolerance=tolerance,
                passed=bool(passed), note=note)


def run_crosscheck(n: int = 500, seeds: int = 5, mu: float = 0.0, progress: bool = False) -> list[dict]:
    """Run every cross-check and return one row per check: ``check`` (name), ``jamkit`` and ``pymunk``
    values, ``tolerance`` (None: reported, not compared), ``passed``, ``note``. Values are floats,
    ints or strings, so the rows serialise to JSON as they are.

    Geometry on a dense random configuration of ``n`` disks; the collision cases of
    :func:`collision_cases`; the jamming ensemble of ``seeds`` seeds at friction ``mu``
    (:func:`jamming_ensemble`) with the bands of :func:`jamming_bands`.
    """
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 50:
        raise InputError(f"n must be an integer >= 50 (a jammed packing needs a bulk), got {n!r}.")
    if isinstance(seeds, bool) or not isinstance(seeds, (int, np.integer)) or seeds < 2:
        raise InputError(f"seeds must be an integer >= 2 (the bands use the ensemble spread), got {seeds!r}.")
    if not (isinstance(mu, (int, float)) and math.isfinite(mu) and 0 <= mu <= 10):
        raise InputError(f"mu must be a number in [0, 10], got {mu!r}.")
    rows: list[dict] = []
    say = print if progress else (lambda *a, **k: None)

    # 1. geometry
    say("contact geometry ...", flush=True)
    from .protocols import squeeze_to
    from .relax import relax
    from .scenarios import loose

    dense, _ = relax(squeeze_to(loose(n, 0), 0.88), tol=1e-3, on_limit="flag")
    g = compare_contact_geometry(dense)
    tol = TOLERANCES["geometry"]
    rows.append(_row("geometry: disk pairs (u > 1e-9)", g["n_pairs"], g["n_pairs"] if g["pairs_equal"] else -1, 0,
                     g["pairs_equal"] and g["raw_pairs_equal"], "identical sets"))
    rows.append(_row("geometry: depth max |diff|", 0.0, g["depth"], tol, g["depth"] <= tol, "d_S"))
    rows.append(_row("geometry: normal max |diff|", 0.0, g["normal"], tol, g["normal"] <= tol))
    rows.append(_row("geometry: contact point max |diff|", 0.0, g["point"], tol, g["point"] <= tol, "d_S"))
    rows.append(_row("geometry: wall contacts (tangent segments)", g["n_wall"], g["n_wall"] if g["wall_equal"] else -1,
                     0, g["wall_equal"], "identical sets"))
    rows.append(_row("geometry: wall depth max |diff|", 0.0, g["wall_depth"], tol, g["wall_depth"] <= tol, "d_S"))
    rows.append(_row("geometry: wall normal max |diff|", 0.0, g["wall_normal"], tol, g["wall_normal"] <= tol))
    ok = -tol <= g["ring_depth_min"] and g["ring_depth"] <= g["ring_bound"] + tol and g["ring_missing"] == 0
    rows.append(_row(f"geometry: ring of {g['n_segments']} chords, depth deficit", 0.0, g["ring_depth"],
                     g["ring_bound"], ok, "0 <= deficit <= R(1-cos(pi/n))"))

    # 2. collisions
    say("collisions ...", flush=True)
    for case in collision_cases():
        kw = {k: case[k] for k in ("normal", "restitution", "mu")}
        args = (case["radii"], case["velocities"], case["spins"])
        rig = rigid_collision(*args, **kw)
        pm = pymunk_collision(*args, **kw)
        soft = soft_collision(*args, **kw)
        name = case["name"]
        rows.append(_row(f"collision {name}: e_n pymunk vs analytic", rig.e_n, pm.e_n, TOLERANCES["pymunk_e"],
                         abs(pm.e_n - rig.e_n) <= TOLERANCES["pymunk_e"], "jamkit column: analytic"))
        rows.append(_row(f"collision {name}: e_n jamkit vs analytic", soft.e_n, rig.e_n, TOLERANCES["soft_e"],
                         abs(soft.e_n - rig.e_n) <= TOLERANCES["soft_e"], "pymunk column: analytic"))
        if case["mu"] > 0:
            soft_class = "slide" if soft.slip >= 1 - TOLERANCES["slip_class"] else "stick"
            pm_class = "slide" if pm.slip >= 1 - TOLERANCES["pymunk_t"] else "stick"
            rows.append(_row(f"collision {name}: stick/slip", soft_class, pm_class, 0,
                             soft_class == pm_class == rig.regime,
                             f"analytic {rig.regime}; slip ratio jamkit {soft.slip:.4f}, pymunk {pm.slip:.4f}"))
            rows.append(_row(f"collision {name}: beta pymunk vs analytic", rig.beta, pm.beta, TOLERANCES["pymunk_t"],
                             abs(pm.beta - rig.beta) <= TOLERANCES["pymunk_t"], "jamkit column: analytic"))
            if rig.regime == "slide":
                rows.append(_row(f"collision {name}: beta jamkit vs analytic", soft.beta, rig.beta,
                                 TOLERANCES["soft_t"], abs(soft.beta - rig.beta) <= TOLERANCES["soft_t"],
                                 "sliding: both give J_t = mu J_n"))
            else:
                rows.append(_row(f"collision {name}: beta jamkit (stick, not compared)", soft.beta, rig.beta,
                                 None, True, "soft spring springs back; rigid sticks (beta 0)"))

    # 3. jamming
    say(f"jamming ensemble: N = {n}, {seeds} seeds, mu = {mu} ...", flush=True)
    ens = jamming_ensemble(n, seeds, mu, progress=progress)
    bands = jamming_bands(ens)
    s = ens["summary"]
    for key, label in (("rho", "rho_VC (mean)"), ("z_nr", "Z_C without rattlers (mean)"),
                       ("z_gap", "Z_C with rattlers, both touching = gap < 1e-4 d_S (mean)"),
                       ("rattlers_gap", "rattler fraction, both touching = gap < 1e-4 d_S (mean)")):
        jv, pv = s[f"jamkit_{key}"][0], s[f"pymunk_{key.removesuffix('_gap')}"][0]
        band, why = bands[key]
        rows.append(_row(f"jamming mu={mu}: {label}", jv, pv, band, abs(jv - pv) <= band, why))
    # Reported, not compared: they count different things (see jamming_bands), or hold by construction.
    for key, label, why in (
            ("z", "Z_C with rattlers, jamkit force-bearing (u > 1e-9) (mean)",
             "not like with like: a relaxed rattler carries no force-bearing contact but rests within 1e-4 "
             "of its cage; compare the gap row"),
            ("rattlers", "rattler fraction, jamkit force-bearing (mean)", "as above")):
        rows.append(_row(f"jamming mu={mu}: {label}", s[f"jamkit_{key}"][0], s[f"pymunk_{key}"][0], None, True, why))
    rows.append(_row(f"jamming mu={mu}: pymunk residual overlap (mean, d_S)", None, s["pymunk_mean_overlap"][0],
                     None, True, "the protocol's stop criterion (> 1e-4): reported, not a check"))
    return rows


#: Systematic allowances of the jamming comparison, (frictionless, frictional); see :func:`jamming_bands`.
SYSTEMATIC = {
    "rho": (0.006, 0.015),
    "z_nr": (0.15, 0.15),
    "rattlers": (0.04, 0.08),
}
#: Keys compared like with like under pymunk's touching rule, and the allowance each borrows.
_GAP_KEYS = {"z_gap": "z_nr", "rattlers_gap": "rattlers"}


def jamming_bands(ens: dict) -> dict:
    """Tolerance bands for the ensemble means, jamkit versus pymunk: band = systematic + 3 SE.

    **Statistical part.** SE is the standard error of the difference of the two ensemble means,
    :math:`\\sqrt{(s_j^2 + s_p^2)/k}` over k seeds (N = 500: s(rho) ~ 0.002-0.005, s(Z') ~ 0.01-0.04).

    **Systematic part** (:data:`SYSTEMATIC`), from the different physics, measured in docs/pymunk.md:

    * rho_VC, frictionless 0.006: pymunk's hard disks are compressed at a finite rate by a moving wall
      and jam where the wall is blocked (dynamic arrest); jamkit's soft disks are minimised after each
      step (FIRE, quasi-static). Measured (seed 0): blocking densities 0.8157, 0.8178, 0.8193, 0.8217 at
      wall speeds 0.005, 0.002, 0.001 (default), 0.0005, against jamkit's 0.821-0.822: slower
      compression approaches the quasi-static value from below, and the default sits ~0.003 below it
      (ensemble mean difference 0.0026-0.004). jamkit's own per-seed values moved by up to 0.0035 when
      its FIRE step changed. 0.006 covers both.
    * rho_VC, frictional 0.015: in addition pymunk's Coulomb contact is rigid (it sticks at once, no
      tangential compliance) while jamkit's tangential spring K_s = K_n/2 first loads elastically, and
      FIRE is not a physical dynamics for the tangential degrees of freedom. Frictional jamming densities
      depend on the protocol at the 0.01 level: measured difference 0.007-0.009; jamkit's own per-seed
      values moved by up to 0.008 when its FIRE step changed; pymunk's rate dependence is 0.001.
    * Z without rattlers 0.15 (both): a packing arrested by a moving wall is fragile: it blocks the
      compression with a slightly hypostatic network (measured ~15 missing constraints of ~940 at
      N = 500, Z' lower by 0.11), whereas a minimised packing is isostatic; plus the choice of the
      "touching" gap (Z' changes by <= 0.05 between gap 1e-6 and 1e-4 d_S, a plateau).
    * rattler fraction 0.04 / 0.08: rattlers are the disks with fewer than 3 (2 with friction) contacts;
      their number follows the weakest contacts, which the two "touching" criteria (overlap > 1e-9 d_S
      of a packing at P* ~ 1e-8 against gap < 1e-4 d_S of a hard packing) count differently.
    * Z with rattlers is compared like with like only: jamkit's packings counted with pymunk's touching
      rule (gap < 1e-4 d_S, :func:`touching_numbers`), against pymunk's. Allowance: the Z' one (the
      arrested network's missing constraints); rattlers at the same rule: the rattler allowance.
      jamkit's own Z (force-bearing contacts, u > 1e-9 d_S) is reported beside it, not compared: a
      relaxed rattler has no force-bearing contact (FIRE leaves it at the force floor, overlaps ~1e-11)
      but rests within 1e-4 of its cage, where pymunk's rule counts its contacts. With friction that
      was the whole 11 % gap of Z with rattlers at mu = 0.5, N = 500, 5 seeds: jamkit 2.547 +- 0.051
      (force-bearing, 14.2 % rattlers) against pymunk 2.854 +- 0.048 (touching, 10.2 %); counted with
      the same rule jamkit has 2.830 +- 0.043 and 10.1 % rattlers (docs/pymunk.md).

    The bands were fixed before the comparison they judge: the statistical part from the ensemble, the
    systematic parts from separate measurements of their causes (wall speed, touching gap, FIRE step).
    """
    k = ens["seeds"]
    col = 1 if ens["mu"] > 0 else 0
    s = ens["summary"]
    out = {}

    def se(key):
        return math.sqrt((s[f"jamkit_{key}"][1] ** 2 + s[f"pymunk_{key}"][1] ** 2) / k)

    for key, pair in SYSTEMATIC.items():
        out[key] = (pair[col] + 3 * se(key), f"systematic {pair[col]} + 3 SE {3 * se(key):.2g}")
    for key, borrowed in _GAP_KEYS.items():
        if f"jamkit_{key}" not in s:
            continue
        base = key.removesuffix("_gap")
        e = math.sqrt((s[f"jamkit_{key}"][1] ** 2 + s[f"pymunk_{base}"][1] ** 2) / k)
        sys_k = SYSTEMATIC[borrowed][col]
        out[key] = (sys_k + 3 * e, f"systematic {sys_k} + 3 SE {3 * e:.2g} (same touching rule)")
    return out


def _fmt(v) -> str:
    if v is None:
        return "-"
    if isinstance(v, bool):
        return str(v)
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, float):
        if v == 0:
            return "0"
        if math.isnan(v):
            return "nan"
        return f"{v:.4g}" if 1e-3 <= abs(v) < 1e4 else f"{v:.2e}"
    return str(v)


def format_table(rows: list[dict]) -> str:
    """A fixed-width text table of :func:`run_crosscheck` rows, with a PASS/FAIL summary line.

    >>> print(format_table([dict(check="demo", jamkit=1.0, pymunk=1.0, tolerance=0.1, passed=True, note="")]))
    check  jamkit  pymunk  tolerance  passed  note
    -----  ------  ------  ---------  ------  ----
    demo   1       1       0.1        yes
    <BLANKLINE>
    1 of 1 checks passed
    """
    if not isinstance(rows, list) or not all(isinstance(r, dict) for r in rows):
        raise InputError("format_table needs the list of dicts that run_crosscheck returns.")
    head = ["check", "jamkit", "pymunk", "tolerance", "passed", "note"]
    def verdict(r):
        if r.get("tolerance") is None:
            return "-"  # reported, not compared
        return "yes" if r.get("passed") else "NO"

    body = [[str(r.get("check", "")), _fmt(r.get("jamkit")), _fmt(r.get("pymunk")), _fmt(r.get("tolerance")),
             verdict(r), str(r.get("note", ""))] for r in rows]
    widths = [max(len(h), *(len(b[i]) for b in body)) if body else len(h) for i, h in enumerate(head)]
    lines = ["  ".join(h.ljust(w) for h, w in zip(head, widths)).rstrip(),
             "  ".join("-" * w for w in widths).rstrip()]
    lines += ["  ".join(c.ljust(w) for c, w in zip(b, widths)).rstrip() for b in body]
    compared = [r for r in rows if r.get("tolerance") is not None]
    passed = sum(1 for r in compared if r.get("passed"))
    lines += ["", f"{passed} of {len(compared)} checks passed" + (
        f" ({len(rows) - len(compared)} rows reported, not compared)" if len(compared) < len(rows) else "")]
    return "\n".join(lines)
