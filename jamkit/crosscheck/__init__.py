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

The harness lives here: the engine runs of each case (:func:`pymunk_collision`, :func:`soft_collision`),
the cases themselves, the geometry and jamming comparisons and the whole table (:func:`run_crosscheck`).
What they are compared against is in :mod:`jamkit.crosscheck.reference` (the analytic rigid impact,
derived there), and every tolerance with its reason in :mod:`jamkit.crosscheck.tolerances`.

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

import numpy as np

from ..boundary import CircularWall
from ..errors import InputError
from ..packing import Packing
from ..report import format_compact
from ..report import format_table as format_table_of
from .reference import (
    CollisionOutcome,
    check_impact,
    collision_outcome,
    contact_velocity,
    impact_frame,
    rigid_collision,
)
from .tolerances import SYSTEMATIC, TOLERANCES, jamming_bands

__all__ = [
    "CollisionOutcome", "rigid_collision", "pymunk_collision", "soft_collision", "collision_outcome",
    "collision_cases", "collision_convergence", "compare_contact_geometry", "jamming_ensemble",
    "run_crosscheck", "format_table", "TOLERANCES", "SYSTEMATIC", "jamming_bands", "touching_numbers",
]


def pymunk_collision(radii, velocities, spins=(0.0, 0.0), *, normal=(1.0, 0.0), restitution: float = 1.0,
                     mu: float = 0.0, dt: float = 1e-3, approach: float = 0.0) -> CollisionOutcome:
    """The same impact in pymunk (:func:`jamkit.backends.pymunk.two_disk_collision`): pair elasticity
    e and friction mu (sqrt of each on each shape). ``approach`` = 0 resolves the impact with the exact
    normal; ``approach`` > 0 flies the disks in and converges as O(dt)."""
    from ..backends.pymunk import two_disk_collision

    v, w = check_impact(velocities, spins, restitution, mu)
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
    from ..dynamics import integrate
    from ..law import LinearContact

    v, w = check_impact(velocities, spins, restitution, mu)
    r, n, t, m = impact_frame(radii, normal)
    if not (isinstance(steps_per_contact, (int, np.integer)) and steps_per_contact >= 4):
        raise InputError("steps_per_contact must be an integer >= 4.")
    if not 0 < epsilon < 0.1:
        raise InputError("epsilon must be in (0, 0.1): the soft run must stay quasi-rigid.")
    if restitution <= 0:
        raise InputError("the soft contact needs restitution e > 0 (e = 0 is an overdamped contact).")
    gn, gt = contact_velocity(r, n, t, v, w)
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
    from .. import constants
    from ..backends.pymunk import GEOMETRY_RING_TOLERANCE, contact_geometry, ring_error, segments_for
    from ..backends.pymunk.ring import ring_radius
    from ..measure import contacts
    from ..neighbors import contact_pairs

    R = ring_radius(packing, "compare_contact_geometry")
    cut = constants.CONTACT_OVERLAP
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
    from ..measure import Contacts, rattlers
    from ..neighbors import verlet_pairs

    pos, r = p.positions, p.radii
    pairs = verlet_pairs(pos, r, p.boundary, max(float(gap_tol), 0.0))
    d = p.boundary.displacement(pos[pairs[:, 1]] - pos[pairs[:, 0]])
    gap = np.hypot(d[:, 0], d[:, 1]) - r[pairs[:, 0]] - r[pairs[:, 1]]
    pairs = pairs[gap < gap_tol]
    wall = p.boundary.wall_contacts(pos, r, skin=gap_tol).index  # gap to the wall below gap_tol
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
    from ..backends.pymunk import compress_to_jamming
    from ..measure import measure
    from ..protocols import find_jamming_point
    from ..scenarios import loose

    rows = []
    for s in range(seeds):
        start = loose(n, s, mu=mu)
        jp = find_jamming_point(start, kernel=kernel)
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
    from ..protocols import squeeze_to
    from ..relax import relax
    from ..scenarios import loose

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

    cells = [dict(check=str(r.get("check", "")), jamkit=format_compact(r.get("jamkit")),
                  pymunk=format_compact(r.get("pymunk")), tolerance=format_compact(r.get("tolerance")),
                  passed=verdict(r), note=str(r.get("note", ""))) for r in rows]
    lines = [format_table_of(cells, head, align="left")]
    compared = [r for r in rows if r.get("tolerance") is not None]
    passed = sum(1 for r in compared if r.get("passed"))
    lines += ["", f"{passed} of {len(compared)} checks passed" + (
        f" ({len(rows) - len(compared)} rows reported, not compared)" if len(compared) < len(rows) else "")]
    return "\n".join(lines)
