"""Relaxation methods as objects: each a small frozen dataclass with its own options, validated when it is
built, that runs itself (:meth:`RelaxMethod.run`). :data:`METHODS` (name -> class) is the one list of the
names; :func:`method_from_name` builds a method from a name and options (the CLI's and the old keyword
interface's edge). Adding a method is a class here plus its registry line.

>>> Fire(dt_max=0.5).dt_max, Damped(damping="viscous").name, sorted(METHODS)
(0.5, 'damped', ['damped', 'fire', 'lbfgs'])
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace
from typing import ClassVar

import numpy as np

from ..constants import NEWTON_TRIGGERS
from ..errors import InputError
from ..packing import Packing
from .damped import DAMPINGS, damped
from .fire import fire
from .lbfgs import lbfgs_relax
from .outcome import MethodOutcome
from .steplimit import checked_dt
from .variants import VARIANTS

__all__ = ["RelaxMethod", "Fire", "Damped", "LBFGS", "METHODS", "method_from_name", "with_options"]


def _flag(name: str, value) -> None:
    if not isinstance(value, (bool, np.bool_)):
        raise InputError(f"{name} must be true or false, got {value!r}.")


@dataclass(frozen=True)
class RelaxMethod:
    """A relaxation method: its options are its fields, its name is :attr:`name` (a key of
    :data:`METHODS`), and :meth:`run` relaxes a packing with them."""

    name: ClassVar[str] = ""

    def run(self, packing: Packing, tol: float, kernel: str | None, max_steps: int) -> MethodOutcome:
        """Relax ``packing`` until the stopping rule holds with ``tol`` (max residual over mean contact
        force, dimensionless) or ``max_steps`` steps (iterations) pass, with the force ``kernel`` ('numba',
        'numpy' or None); return the :class:`~jamkit.relax.outcome.MethodOutcome`."""
        raise NotImplementedError


@dataclass(frozen=True)
class Fire(RelaxMethod):
    """FIRE (Bitzek et al., PRL 97, 170201 (2006); with spins when mu > 0), :mod:`jamkit.relax.fire`.

    ``newton``: frictionless only: when FIRE has been slow (:func:`~jamkit.relax.fire.newton_spacing`
    steps) and is close (residual below NEWTON_SWITCH), finish with Newton's method on the elastic energy
    (:mod:`jamkit.newton`). ``dt_max``: largest time step in units of t0 = sqrt(m_S/K_n), a positive finite
    number refused (InstabilityError naming the bound) at or above 2/omega_max; None: 0.9 of the network's
    bound, capped at FIRE_DT_MAX (0.7) frictionless and FIRE_DT_MAX_FRICTIONAL (0.5) frictional.
    ``check_dt``: with ``dt_max`` given, check it against 2/omega_max before the run; with the default,
    take the step from the current network's bound, re-evaluated at every pair-list rebuild
    (:class:`~jamkit.relax.steplimit.StepLimit`); False: the default cap, unchecked.
    ``newton_trigger``: when the Newton finish is tried, one of NEWTON_TRIGGERS: 'schedule' (above) or
    'settled' (the contact count unchanged for NEWTON_SETTLED_STEPS steps and the force ratio at most
    NEWTON_SETTLED_SWITCH; :func:`~jamkit.relax.fire.fire`).
    ``mass_scaling``: each disk's translational and rotational inertia scaled to the stiffness k_i of its
    listed contacts, m'_i = c k_i, c set so that the run's step cap is stable with a margin
    (:func:`jamkit.system.scaled_masses`), refreshed at every pair-list rebuild, the stable step computed for
    those masses; the static state it relaxes to meets the same stopping rule (default False: the disks'
    own masses). ``variant``: 'fire' (Bitzek et al. 2006 with jamkit's constants) or 'fire2' (FIRE 2.0,
    Guénolé et al. 2020: its constants, delay and half step back; :mod:`jamkit.relax.variants`).

    >>> Fire().newton, Fire(newton=False, dt_max=0.3).dt_max, Fire(variant="fire2", mass_scaling=True).variant
    (True, 0.3, 'fire2')
    """

    newton: bool = True
    dt_max: float | None = None
    check_dt: bool = True
    newton_trigger: str = "schedule"
    mass_scaling: bool = False
    variant: str = "fire"
    name: ClassVar[str] = "fire"

    def __post_init__(self):
        _flag("newton", self.newton)
        if self.newton_trigger not in NEWTON_TRIGGERS:
            raise InputError(f"newton_trigger must be one of {', '.join(NEWTON_TRIGGERS)}, "
                             f"got {self.newton_trigger!r}.")
        _flag("check_dt", self.check_dt)
        _flag("mass_scaling", self.mass_scaling)
        if not isinstance(self.variant, str) or self.variant not in VARIANTS:
            raise InputError(f"FIRE variant must be one of {', '.join(VARIANTS)}, got {self.variant!r}.")
        checked_dt(self.dt_max)

    def run(self, packing: Packing, tol: float, kernel: str | None, max_steps: int) -> MethodOutcome:
        """FIRE on ``packing`` (see :meth:`RelaxMethod.run`)."""
        return fire(packing, tol, kernel, max_steps, self.dt_max, self.check_dt, self.newton, self.newton_trigger,
                    self.mass_scaling, self.variant)


@dataclass(frozen=True)
class Damped(RelaxMethod):
    """Damped velocity-Verlet dynamics with the law's contact dashpots, :mod:`jamkit.relax.damped`.

    ``damping``: 'local' (Cundall, force F - c |F| sign(v), c = ``strength`` in [0, 1), default
    CUNDALL_DAMPING = 0.7), 'viscous' (force F - (rate / t0) m v, rate = ``strength`` >= 0 in units of
    1/t0, default VISCOUS_DAMPING_RATE = 0.5) or 'none' (contact dashpots only). ``dt_max`` and
    ``check_dt`` as for :class:`Fire` (default step capped at DAMPED_DT = 0.3 t0).

    >>> Damped().damping, Damped(damping="viscous", strength=0.1).strength
    ('local', 0.1)
    """

    damping: str = "local"
    strength: float | None = None
    dt_max: float | None = None
    check_dt: bool = True
    name: ClassVar[str] = "damped"

    def __post_init__(self):
        if self.damping not in DAMPINGS:
            raise InputError(f"damping must be 'local', 'viscous' or 'none', got {self.damping!r}.")
        s = self.strength
        if s is not None:
            if isinstance(s, bool) or not isinstance(s, (int, float, np.integer, np.floating)) or not (
                    math.isfinite(s) and s >= 0):
                raise InputError(f"damping strength must be a finite number >= 0 (or None for the default), got {s!r}.")
            if self.damping == "local" and not s < 1.0:
                raise InputError(f"Cundall local damping must be in [0, 1), got {s!r}.")
        _flag("check_dt", self.check_dt)
        checked_dt(self.dt_max)

    def run(self, packing: Packing, tol: float, kernel: str | None, max_steps: int) -> MethodOutcome:
        """Damped dynamics on ``packing`` (see :meth:`RelaxMethod.run`)."""
        return damped(packing, tol, kernel, max_steps, self.dt_max, self.damping, self.strength, self.check_dt)


@dataclass(frozen=True)
class LBFGS(RelaxMethod):
    """scipy's L-BFGS-B on the elastic energy E = sum_c K_n u_c^2 / 2, frictionless packings only
    (:mod:`jamkit.relax.lbfgs`; ``max_steps`` counts its iterations). No options.

    >>> LBFGS().name
    'lbfgs'
    """

    name: ClassVar[str] = "lbfgs"

    def run(self, packing: Packing, tol: float, kernel: str | None, max_steps: int) -> MethodOutcome:
        """L-BFGS on ``packing`` (see :meth:`RelaxMethod.run`)."""
        return lbfgs_relax(packing, tol, kernel, max_steps)


class MethodRegistry(dict):
    """Relaxation method classes by name (a dict; its own type so that it names its home module)."""


#: The relaxation methods by name: the one source of the names (the CLI's ``--method`` choices, RunParams).
METHODS = MethodRegistry(fire=Fire, damped=Damped, lbfgs=LBFGS)


def _refuse_foreign(cls: type[RelaxMethod], options: dict) -> None:
    own = [f.name for f in fields(cls)]
    foreign = sorted(set(options) - set(own))
    if foreign:
        has = f"its options are {', '.join(own)}" if own else "it has no options"
        raise InputError(f"relaxation method {cls.name!r} has no option {', '.join(foreign)}; {has}.")


def method_from_name(name: str, **options) -> RelaxMethod:
    """The method called ``name`` (a key of :data:`METHODS`) built with ``options``; InputError, in a
    sentence, for an unknown name or an option the method does not have.

    >>> method_from_name("damped", damping="none")
    Damped(damping='none', strength=None, dt_max=None, check_dt=True)
    """
    if not isinstance(name, str) or name not in METHODS:
        raise InputError(f"unknown relaxation method {name!r}; choose one of {', '.join(METHODS)}.")
    cls = METHODS[name]
    _refuse_foreign(cls, options)
    return cls(**options)


def with_options(method: RelaxMethod, **options) -> RelaxMethod:
    """``method`` with ``options`` replaced (validated again); InputError for an option it does not have.

    >>> with_options(Fire(), check_dt=False)
    Fire(newton=True, dt_max=None, check_dt=False, newton_trigger='schedule', mass_scaling=False, variant='fire')
    """
    _refuse_foreign(type(method), options)
    return replace(method, **options) if options else method
