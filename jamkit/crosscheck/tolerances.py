"""Tolerances of the pymunk cross-checks, each with its derivation or measured reason, in one place.

:data:`TOLERANCES`: geometry and two-disk collisions (reasons beside each value; the collision physics
in :mod:`jamkit.crosscheck.reference` and :mod:`jamkit.crosscheck`). :data:`SYSTEMATIC` and
:func:`jamming_bands`: the hard-disk jamming comparison (ensemble bands). The ring tolerances of the
pymunk scene itself (how finely the circle is cut into chords) belong to the scene:
:data:`jamkit.backends.pymunk.RING_TOLERANCE`, :data:`jamkit.backends.pymunk.GEOMETRY_RING_TOLERANCE`.
"""

from __future__ import annotations

import math

__all__ = ["TOLERANCES", "SYSTEMATIC", "GAP_KEYS", "jamming_bands"]

#: Tolerances of the cross-checks, each with its reason (the soft model: :mod:`jamkit.crosscheck`; docs/pymunk.md).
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


#: Systematic allowances of the jamming comparison, (frictionless, frictional); see :func:`jamming_bands`.
SYSTEMATIC = {
    "rho": (0.006, 0.015),
    "z_nr": (0.15, 0.15),
    "rattlers": (0.04, 0.08),
}
#: Keys compared like with like under pymunk's touching rule, and the allowance each borrows.
GAP_KEYS = {"z_gap": "z_nr", "rattlers_gap": "rattlers"}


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
    for key, borrowed in GAP_KEYS.items():
        if f"jamkit_{key}" not in s:
            continue
        base = key.removesuffix("_gap")
        e = math.sqrt((s[f"jamkit_{key}"][1] ** 2 + s[f"pymunk_{base}"][1] ** 2) / k)
        sys_k = SYSTEMATIC[borrowed][col]
        out[key] = (sys_k + 3 * e, f"systematic {sys_k} + 3 SE {3 * e:.2g} (same touching rule)")
    return out

