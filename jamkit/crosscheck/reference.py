"""Reference physics for the cross-checks: the analytic rigid impact of two uniform disks.

Nothing here runs an engine; :mod:`jamkit.crosscheck` compares pymunk's and jamkit's collisions with it.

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

Units: lengths in d_S, masses :math:`\\pi r^2`, any time unit (e_n, beta and s are dimensionless).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from ..errors import InputError

__all__ = ["CollisionOutcome", "ImpactFrame", "impact_frame", "contact_velocity", "collision_outcome",
           "check_impact", "rigid_collision"]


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


class ImpactFrame(NamedTuple):
    """The frame of an impact: ``radii`` (2,), unit ``normal`` n from disk 0 to disk 1, ``tangent``
    t = (-n_y, n_x), ``masses`` (2,) = pi r^2 (areal density 1)."""

    radii: np.ndarray
    normal: np.ndarray
    tangent: np.ndarray
    masses: np.ndarray


def impact_frame(radii, normal) -> ImpactFrame:
    """The :class:`ImpactFrame` of two disks of ``radii`` meeting along ``normal`` (any length > 0)."""
    r = np.asarray(radii, float).reshape(2)
    if np.any(r <= 0):
        raise InputError("radii must be positive.")
    n = np.asarray(normal, float).reshape(2)
    norm = float(np.hypot(n[0], n[1]))
    if norm == 0:
        raise InputError("the impact normal must be a non-zero vector.")
    n = n / norm
    return ImpactFrame(r, n, np.array([-n[1], n[0]]), math.pi * r**2)


def contact_velocity(r, n, t, v, w) -> tuple[float, float]:
    """(g_n, g_t): the contact-point velocity of disk 1 relative to disk 0 (module docstring), from radii
    ``r`` (2,), normal ``n``, tangent ``t``, velocities ``v`` (2, 2) and spins ``w`` (2,)."""
    g = v[1] - v[0]
    return float(g @ n), float(g @ t - w[0] * r[0] - w[1] * r[1])


def collision_outcome(radii, v_in, w_in, v_out, w_out, *, normal=(1.0, 0.0), restitution: float = 1.0,
                      mu: float = 0.0) -> CollisionOutcome:
    """The :class:`CollisionOutcome` of velocities (2, 2) and spins (2,) before and after an impact."""
    r, n, t, m = impact_frame(radii, normal)
    v_in, v_out = np.asarray(v_in, float).reshape(2, 2), np.asarray(v_out, float).reshape(2, 2)
    w_in, w_out = np.asarray(w_in, float).reshape(2), np.asarray(w_out, float).reshape(2)
    gn, gt = contact_velocity(r, n, t, v_in, w_in)
    gn2, gt2 = contact_velocity(r, n, t, v_out, w_out)
    J = m[1] * (v_out[1] - v_in[1])
    jn, jt = float(J @ n), float(J @ t)
    slide = abs(gt) > 3.0 * mu * (1.0 + restitution) * abs(gn)
    return CollisionOutcome(
        g_n=gn, g_t=gt, g_n_out=gn2, g_t_out=gt2, j_n=jn, j_t=jt, e_n=-gn2 / gn,
        beta=(-gt2 / gt) if gt != 0 else math.nan,
        slip=(abs(jt) / (mu * jn)) if mu * jn > 0 else math.nan,
        regime="slide" if slide else "stick",
    )


def check_impact(velocities, spins, restitution, mu) -> tuple[np.ndarray, np.ndarray]:
    """Velocities (2, 2) and spins (2,) as arrays, after checking them and e in [0, 1], mu >= 0; bad
    values raise :class:`~jamkit.errors.InputError`."""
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
    v, w = check_impact(velocities, spins, restitution, mu)
    r, n, t, m = impact_frame(radii, normal)
    gn, gt = contact_velocity(r, n, t, v, w)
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

