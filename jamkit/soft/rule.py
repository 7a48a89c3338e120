"""The scale-free contact rule of a teaching Space (the anchor is Box2D v3's soft step).

A pymunk scene comes in its own units (pixels, kilograms, seconds; g = 900 px/s^2, r = 25 px,
dt = 1/60 s). jamkit's paper law has an absolute stiffness K_n, which is right for jamming (reduced
quantities P/K_n do not depend on it) but wrong for such a scene: at K_n = 1 a disk of mass 10 hitting
the floor at 1000 px/s would sink ~ v sqrt(m / K_n) = 3000 px into it. Box2D v3 sets a contact's
softness by a *frequency* and a *damping ratio* relative to the pair's mass and the substep; the
stiffness follows from them. jamkit's Space does the same with an explicit spring-dashpot:

* **frequency from the scene.** The contact angular frequency :math:`\\omega_c` (rad per time unit)
  is chosen so that the largest relative speed the scene can reach, :math:`v_s`, compresses a contact
  by at most a fraction :math:`\\delta` of the smallest radius :math:`r_{min}`: an undamped linear
  contact hit at speed v reaches :math:`u_{max} = v / \\omega_c`, so

  .. math:: \\omega_c = v_s / (\\delta\\, r_{min}).

  :math:`v_s` = twice the fastest body's speed (two bodies head on) + the free-fall speed
  :math:`\\sqrt{2 |g| H}` over the scene's extent H + the fastest kinematic point + the speed gravity
  adds in one user step :math:`|g| dt`. A scene where all of these are zero (at rest, no gravity)
  takes :math:`0.1\\, r_{min} / dt` (a tenth of a radius per user step), so that it still has a
  finite stiffness.
* **stiffness and damping relative to the pair's mass.** A pair of effective mass
  :math:`m_{eff} = (1/m_a + 1/m_b)^{-1}` (a static or kinematic partner has infinite mass, so
  :math:`m_{eff} = m_a`) gets :math:`k = m_{eff} \\omega_c^2` and a normal dashpot
  :math:`c_n = 2 \\zeta m_{eff} \\omega_c`; every pair then vibrates at the same :math:`\\omega_c`,
  whatever the masses, and the time step bound is one number.
* **restitution from the materials.** The pair's elasticity is pymunk's product rule
  :math:`e = e_a e_b`; the damping ratio is the one whose collision restitutes e
  (:func:`damping_ratio_for_elasticity`, for a normal force that never pulls).
* **friction from the materials.** :math:`\\mu = \\mu_a \\mu_b` (pymunk's product rule), Coulomb's
  cap :math:`|f_t| \\le \\mu f_n` on a tangential dashpot :math:`c_t = 2 m_{eff} \\omega_c` that drives
  the contact's sliding speed to zero (rolling without slipping), history-free.
* **substeps.** ``step(dt)`` runs ``ceil(dt / h)`` velocity-Verlet substeps of
  :math:`h = \\pi / (\\omega_c N_c)`: :math:`N_c` (``steps_per_contact``) substeps per collision
  (a collision lasts about :math:`\\pi / \\omega_c`). With :math:`N_c = 32`, :math:`\\omega_c h \\approx
  0.1`, far inside the explicit bound :math:`\\omega h < 2 / \\sqrt{z}` for z <= 400 neighbours, and
  the restitution and the largest overlap are resolved to about (omega h)^2 ~ 1 %.

* **deep overlaps.** Bodies placed into each other (a ball spawned on another, a teleport) overlap far
  deeper than any collision: released, a spring of frequency omega_c would fling them apart at
  omega_c u. Contacts deeper than twice the design overlap (2 delta r_min) push apart at no more than
  :func:`push_speed` v_push = sqrt(|g| r_min) (the speed of a fall through half a radius; 0.1 r_min /
  dt without gravity), as Box2D caps its contacts' push-out speed.

Units are the scene's own: whatever length, mass and time the user's numbers are in.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import InputError

__all__ = ["SoftContact", "elasticity_of_damping_ratio", "damping_ratio_for_elasticity", "scene_speed",
           "contact_frequency", "substeps", "push_speed", "ZETA_MAX"]

#: The largest normal damping ratio used; its collision restitutes
#: ``elasticity_of_damping_ratio(ZETA_MAX)`` (~0.02), the least bounce the soft contact can give. pymunk's
#: elasticity 0 (its default) maps here. Larger ratios would need smaller substeps (c h / m < 2).
ZETA_MAX = 4.0


@dataclass(frozen=True)
class SoftContact:
    """The teaching Space's default contacts: scale-free spring-dashpots (see the module notes).

    ``max_overlap`` is delta, the largest overlap a collision at the scene's top speed may reach, as a
    fraction of the smallest radius (default 0.02: 0.5 px for pymunk's r = 25 px ball);
    ``steps_per_contact`` N_c the substeps per collision time pi/omega_c. Materials (elasticity,
    friction) are the shapes' own, as in pymunk. Pass ``law=jamkit.LinearContact(...)`` to a Space for
    the paper's absolute law instead.

    >>> SoftContact().max_overlap
    0.02
    """

    max_overlap: float = 0.02
    steps_per_contact: int = 32

    def __post_init__(self) -> None:
        d = float(self.max_overlap)
        if not (math.isfinite(d) and 0.0 < d <= 0.5):
            raise InputError(f"max_overlap is a fraction of the smallest radius, in (0, 0.5]; "
                             f"got {self.max_overlap!r}.")
        n = self.steps_per_contact
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or not 8 <= n <= 10_000:
            raise InputError(f"steps_per_contact must be an integer from 8 to 10000 (fewer does not resolve a "
                             f"collision, more only costs time); got {n!r}.")
        object.__setattr__(self, "max_overlap", d)
        object.__setattr__(self, "steps_per_contact", int(n))


def elasticity_of_damping_ratio(zeta: float) -> float:
    """Restitution e of a head-on collision of a linear spring-dashpot whose force never pulls.

    With :math:`u'' + 2\\zeta\\omega u' + \\omega^2 u = 0`, u(0) = 0, u'(0) = v: the contact ends when
    the force :math:`m(\\omega^2 u + 2 \\zeta \\omega u')` first returns to zero (before u does, since the
    dashpot would pull after that), and the bodies leave at :math:`|u'|` of that moment, so
    :math:`e = -u'(t^*) / v`. Closed forms for the three regimes; :math:`\\omega` drops out.

    >>> round(elasticity_of_damping_ratio(0.0), 12), round(elasticity_of_damping_ratio(1.0), 6)
    (1.0, 0.135335)
    """
    z = float(zeta)
    if not (math.isfinite(z) and z >= 0.0):
        raise InputError(f"damping ratio must be >= 0, got {zeta!r}.")
    if z == 0.0:
        return 1.0
    if z < 1.0:
        wd = math.sqrt(1.0 - z * z)  # in units of omega
        # force zero: tan(wd t) = -2 z wd / (1 - 2 z^2); its first root wd t in (0, pi) lies just
        # before pi for small z (the half period) and at pi/2 for z = 1/sqrt(2)
        t = math.atan2(2.0 * z * wd, 2.0 * z * z - 1.0) / wd
        return -math.exp(-z * t) * (math.cos(wd * t) - z / wd * math.sin(wd * t))
    if z == 1.0:
        return math.exp(-2.0)  # u = v t e^{-t}: force zero at t = 2, u' = -v e^{-2}
    b = math.sqrt(z * z - 1.0)
    r1, r2 = -z + b, -z - b  # u = v (e^{r1 t} - e^{r2 t}) / (2 b)
    # force zero: (1 + 2 z r1) e^{r1 t} = (1 + 2 z r2) e^{r2 t}
    t = math.log((1.0 + 2.0 * z * r2) / (1.0 + 2.0 * z * r1)) / (r1 - r2)
    return -(r1 * math.exp(r1 * t) - r2 * math.exp(r2 * t)) / (2.0 * b)


def damping_ratio_for_elasticity(e: float) -> float:
    """The damping ratio zeta whose collision restitutes ``e`` (inverse of
    :func:`elasticity_of_damping_ratio`, by bisection; e is monotone in zeta). Elasticities below the
    least bounce ``elasticity_of_damping_ratio(ZETA_MAX)`` give ZETA_MAX; above 1 is refused.

    >>> z = damping_ratio_for_elasticity(0.5); round(elasticity_of_damping_ratio(z), 9)
    0.5
    """
    e = float(e)
    if not (math.isfinite(e) and 0.0 <= e <= 1.0):
        raise InputError(f"elasticity must be in [0, 1] (1: no energy lost; pymunk's values above 1 gain "
                         f"energy, which a soft contact can not give), got {e!r}.")
    if e >= 1.0:
        return 0.0
    if e <= elasticity_of_damping_ratio(ZETA_MAX):
        return ZETA_MAX
    lo, hi = 0.0, ZETA_MAX
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        if elasticity_of_damping_ratio(mid) > e:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def scene_speed(speeds: np.ndarray, gravity: np.ndarray, extent: float, kinematic_speed: float,
                dt: float, r_min: float) -> float:
    """v_s, the largest relative speed the scene can reach in the coming step (units of the scene).

    :math:`v_s = 2 \\max|v| + \\sqrt{2 |g| H} + v_{kin} + |g| dt`, or :math:`0.1\\, r_{min} / dt` when
    that is zero (a scene at rest).

    >>> scene_speed(np.array([3.0]), np.array([0.0, -900.0]), 200.0, 0.0, 1 / 60, 25.0)
    621.0
    """
    g = float(np.hypot(*gravity))
    v = 2.0 * (float(np.max(speeds)) if speeds.size else 0.0)
    v += math.sqrt(2.0 * g * max(extent, 0.0)) + kinematic_speed + g * dt
    return v if v > 0.0 else 0.1 * r_min / dt


def contact_frequency(v_scene: float, r_min: float, contact: SoftContact) -> float:
    """omega_c = v_s / (delta r_min), rad per time unit (module notes).

    >>> contact_frequency(1500.0, 25.0, SoftContact())
    3000.0
    """
    return v_scene / (contact.max_overlap * r_min)


def substeps(dt: float, omega: float, contact: SoftContact) -> tuple[int, float]:
    """(n, h): the number of substeps and their length, h = dt / n <= pi / (omega N_c).

    >>> substeps(1 / 60, 3000.0, SoftContact())
    (510, 3.26...e-05)
    """
    n = max(1, math.ceil(dt * omega * contact.steps_per_contact / math.pi))
    return n, dt / n


def push_speed(gravity: np.ndarray, r_min: float, dt: float) -> float:
    """v_push, the largest speed at which deeply overlapping bodies are pushed apart (module notes):
    :math:`\\sqrt{|g| r_{min}}`, or :math:`0.1\\, r_{min} / dt` without gravity.

    >>> push_speed(np.array([0.0, -900.0]), 25.0, 1 / 60)
    150.0
    """
    g = float(np.hypot(*gravity))
    return math.sqrt(g * r_min) if g > 0 else 0.1 * r_min / dt
