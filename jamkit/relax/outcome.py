"""What a relaxation returns: each method's :class:`MethodOutcome` to the dispatcher, and the user's
:class:`RelaxReport`."""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import NamedTuple

from ..kernels import KernelStats
from ..system import System
from .criterion import Residual

__all__ = ["MethodOutcome", "RelaxReport"]


class MethodOutcome(NamedTuple):
    """The end of one method's run: the stepped ``system`` at its last state, why it stopped
    ('converged', 'force floor', 'max_steps' or 'stalled (...)'), the steps (or iterations) taken, the
    last state's residual and kernel stats, and the Newton iterations of a frictionless FIRE finish."""

    system: System
    reason: str
    steps: int
    residual: Residual
    stats: KernelStats
    newton_iterations: int = 0


@dataclass(frozen=True)
class RelaxReport:
    """What a relaxation did. ``residual`` is max force (or torque/r) over the mean contact force
    (dimensionless); ``max_force`` and ``mean_contact_force`` in units of K_n d_S, ``energy`` (elastic) in
    K_n d_S^2."""

    method: str
    kernel: str
    converged: bool
    reason: str
    steps: int
    residual: float
    max_force: float
    mean_contact_force: float
    n_contacts: int
    energy: float
    wall_seconds: float
    n_rebuilds: int
    newton_iterations: int = 0

    def as_dict(self) -> dict:
        """The report's fields as a plain dict (for JSON)."""
        return asdict(self)
