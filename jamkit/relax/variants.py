"""FIRE's variants as data: the constants and the uphill rule a FIRE segment runs with (issue 27).

``fire``: the FIRE of Bitzek et al., PRL 97, 170201 (2006), with jamkit's constants (:mod:`jamkit.constants`):
on an uphill step (P = F.v <= 0) the velocities are zeroed, dt *= f_dec and alpha = alpha0.

``fire2``: FIRE 2.0 (Guénolé et al., Comput. Mater. Sci. 175, 109584 (2020), Algorithm 2; LAMMPS's
``min_style fire`` default): N_delay = 20 downhill steps before dt may grow, alpha0 = 0.25, f_inc = 1.1,
f_dec = 0.5, f_alpha = 0.99, dt_min = 0.02 dt0 (LAMMPS's ``tmin``); on an uphill step the half step back
x -= dt v / 2, v = 0, and, from step N_delay of the run on, dt *= f_dec (never below dt_min) and
alpha = alpha0. The half step back is a real move here: the forces are evaluated at the backstepped
positions (with friction the springs read the move as their increment dq, so that they stay the integral
of the contacts' tangential motion), one force evaluation more per uphill step; LAMMPS keeps the old forces.

>>> VARIANTS["fire2"].n_min, VARIANTS["fire2"].alpha0, VARIANTS["fire"].backstep
(20, 0.25, False)
"""

from __future__ import annotations

from dataclasses import dataclass

from .. import constants as C

__all__ = ["FireVariant", "VARIANTS"]


@dataclass(frozen=True)
class FireVariant:
    """FIRE's constants: ``n_min`` downhill steps before dt grows by ``f_inc`` (and alpha by ``f_alpha``);
    uphill, dt *= ``f_dec`` (not below ``dt_min_ratio`` dt0, dt0 the run's first step) and alpha =
    ``alpha0`` unless the run is within its first ``delay`` steps; ``backstep``: the half step back
    x -= dt v / 2 on an uphill step. All dimensionless (ratios and step counts)."""

    name: str
    n_min: int
    f_inc: float
    f_dec: float
    alpha0: float
    f_alpha: float
    dt_min_ratio: float
    delay: int
    backstep: bool


#: The variants by name: the one list of ``Fire(variant=...)``'s choices.
VARIANTS = {
    "fire": FireVariant("fire", C.FIRE_N_MIN, C.FIRE_F_INC, C.FIRE_F_DEC, C.FIRE_ALPHA0, C.FIRE_F_ALPHA,
                        dt_min_ratio=0.0, delay=0, backstep=False),
    "fire2": FireVariant("fire2", n_min=20, f_inc=1.1, f_dec=0.5, alpha0=0.25, f_alpha=0.99, dt_min_ratio=0.02,
                         delay=20, backstep=True),
}
