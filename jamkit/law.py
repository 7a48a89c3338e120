"""The linear contact law of the paper (Eqs. 1-4): its parameters, and the dashpot <-> restitution conversions.

Normal force :math:`f_n = K_n u` along the normal (Eq. 3), tangential spring :math:`K_s = r K_n` on the
accumulated tangential displacement :math:`\\zeta`, capped by Coulomb's :math:`\\mu K_n u` (Eq. 4).
Optional dashpots in parallel with both springs, each given by its damping ratio
:math:`\\xi` (coefficient :math:`\\gamma = 2 \\xi \\sqrt{m_\\mathrm{eff} K}` per contact). The Coulomb cap
uses the elastic normal force :math:`K_n u` so that it does not depend on the damping. Forces in units
of :math:`K_n d_S` when ``kn = 1``. The forces themselves are written out in the kernels
(:mod:`jamkit.kernels`), which read these parameters through ``kernel_params``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .errors import InputError

__all__ = [
    "LinearContact",
    "damping_ratio_from_restitution",
    "restitution_from_damping_ratio",
]


def damping_ratio_from_restitution(e: float) -> float:
    """Damping ratio :math:`\\xi` giving normal restitution ``e`` for a linear spring-dashpot.

    :math:`\\xi = -\\ln e / \\sqrt{\\pi^2 + \\ln^2 e}` (inverse of
    :func:`restitution_from_damping_ratio`).

    >>> round(damping_ratio_from_restitution(1.0), 12)
    0.0
    """
    e = float(e)
    if not 0.0 < e <= 1.0:
        raise InputError(f"restitution coefficient must be in (0, 1], got {e!r}.")
    ln = math.log(e)
    return -ln / math.sqrt(math.pi**2 + ln**2)


def restitution_from_damping_ratio(xi: float) -> float:
    """Restitution of a head-on collision for a linear spring-dashpot of damping ratio ``xi`` < 1.

    The contact lasts half a damped period, :math:`\\pi/\\omega_d` with
    :math:`\\omega_d = \\omega_0 \\sqrt{1-\\xi^2}`; the approach speed decays by
    :math:`e = \\exp(-\\pi \\xi / \\sqrt{1 - \\xi^2})`.

    >>> round(restitution_from_damping_ratio(damping_ratio_from_restitution(0.5)), 12)
    0.5
    """
    if not 0.0 <= xi < 1.0:
        raise InputError(f"damping ratio must be in [0, 1) for a bouncing contact, got {xi!r}.")
    return math.exp(-math.pi * xi / math.sqrt(1.0 - xi * xi))


@dataclass(frozen=True)
class LinearContact:
    """Linear normal and tangential contact with Coulomb friction (paper Eqs. 3-4).

    Parameters
    ----------
    kn : normal stiffness K_n (force per length; default 1).
    mu : Coulomb friction coefficient (>= 0). ``mu = 0`` scenes carry no spins and no tangential springs.
    ks_ratio : K_s / K_n (paper: 0.5).
    normal_damping, tangential_damping : damping ratios xi of the dashpots (0 = none). Use
        :func:`damping_ratio_from_restitution` to set them from a restitution coefficient.

    >>> LinearContact(kn=1.0, mu=0.5).ks
    0.5
    """

    kn: float = 1.0
    mu: float = 0.0
    ks_ratio: float = 0.5
    normal_damping: float = 0.0
    tangential_damping: float = 0.0

    def __post_init__(self) -> None:
        for name in ("kn", "mu", "ks_ratio", "normal_damping", "tangential_damping"):
            value = float(getattr(self, name))
            if not math.isfinite(value):
                raise InputError(f"LinearContact {name} must be finite, got {value!r}.")
            object.__setattr__(self, name, value)
        if self.kn <= 0:
            raise InputError(f"normal stiffness K_n must be > 0, got {self.kn!r}.")
        if self.mu < 0:
            raise InputError(f"friction coefficient mu must be >= 0, got {self.mu!r}.")
        if self.ks_ratio < 0:
            raise InputError(f"ks_ratio = K_s/K_n must be >= 0, got {self.ks_ratio!r}.")
        if self.normal_damping < 0 or self.tangential_damping < 0:
            raise InputError("damping ratios must be >= 0.")

    @property
    def ks(self) -> float:
        """Tangential stiffness K_s = ks_ratio K_n (force per length, Eq. 3)."""
        return self.ks_ratio * self.kn

    @property
    def frictional(self) -> bool:
        """True when the scene needs spins and tangential springs."""
        return self.mu > 0.0

    @property
    def damped(self) -> bool:
        """True when either contact dashpot is on (normal or tangential damping > 0)."""
        return self.normal_damping > 0.0 or self.tangential_damping > 0.0

    @classmethod
    def with_restitution(cls, e: float, **kwargs: float) -> "LinearContact":
        """A law whose normal dashpot gives restitution ``e`` (tangential dashpot: same ratio)."""
        xi = damping_ratio_from_restitution(e)
        return cls(normal_damping=xi, tangential_damping=xi, **kwargs)

