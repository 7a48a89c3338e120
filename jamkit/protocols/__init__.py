"""Compression protocols: the paper's non-affine compression, affine compression with and without new
contacts, and the search for the jamming point.

* **Non-affine** (paper section 2, step 2): shrink the container by the stretch ratio that raises rho_V
  by d rho_V, keep the disk positions (or, with ``rescale_positions``, rescale them affinely first:
  faster far from jamming), relax to static equilibrium, record; repeat. The stretch ratio follows from
  rho_V = A / (pi R^2): :math:`R'/R = \\sqrt{\\rho_V / (\\rho_V + d\\rho_V)}` (generated from the theory as
  ``jamkit.formulas.stretch_ratio``; the paper's printed Eq. 22 has a typo, see ``python -m theory
  report``). A periodic box is always compressed by rescaling box and positions.
* **Affine** (section 3.3): scale positions and container by the stretch ratio each step, no relaxation;
  contacts may form.
* **Affine without new contacts**: the same, counting only the contacts present at the start; every
  overlap then follows u = D - (D - u_0) sqrt(rho_0 / rho) (Eq. 25) and Z stays constant.
* **Log-spaced steps** (``log_steps``): states at rho_J + 1e-6 * 10^(k/K) above a jamming packing, for
  scaling laws over many decades of Delta rho_V.

**The jamming point, two kinds** (:class:`JammingPoint` says which). "Zero pressure" means
P* <= ZERO_PRESSURE = 1e-8 (see :mod:`jamkit.constants` for why that number).

* *Bracketed* (:func:`refine_jamming`, what a recorded run reports): the run's own path gives a
  bracket, its last unjammed and first jammed state; the bracket is narrowed by bisection, each trial
  one protocol step from the current lower end (the stored static state, frictional springs included),
  and rho_VC is the final bracket's midpoint. Why: a frictional packing's jamming density depends on
  its path (a finer path can stay unjammed beyond a coarser one's first jammed state), so only a point
  inside the run's own bracket is the run's jamming point; it guarantees Delta rho_V > 0 for every
  jammed state of the run. Cost: ceil(log2(bracket / precision)) trial relaxations and no more.
* *Pressure-targeted* (:func:`jam_at_pressure`): one configuration compressed and decompressed until
  P* = P_TARGET = 1e-7 within a factor 2 (O'Hern et al., PRE 68, 011306 (2003)). Why: for frictionless
  packings, above all in a periodic box, the question "the packing at vanishing pressure" is better
  posed than "the first jammed state of one path", and it is the start that scaling studies need.
* Both report the extrapolation of P*(rho_V) -> 0 through the first jammed states they found
  (:func:`extrapolate_jamming`): linear springs give P* = a (rho_V - rho_VC) near jamming, so the
  line's root estimates rho_VC more finely than the bracket when the path is frictionless.

The package: :mod:`~jamkit.protocols.steps` (one step's container change, the density grids, the
state record), :mod:`~jamkit.protocols.jamming` (the searches for the jamming point),
:mod:`~jamkit.protocols.record` (a run's jamming point, typed), :mod:`~jamkit.protocols.base` (what a
protocol owns, and the loop that runs one) and :mod:`~jamkit.protocols.kinds` (the protocols and their
registry :data:`PROTOCOLS`).
"""

from .base import AdaptiveSteps, FixedSteps, LogGrid, Protocol, Schedule, StepOptions, run_protocol
from .jamming import (
    JAMMING_MAX_HALVINGS,
    P_TARGET,
    P_TARGET_FACTOR,
    STOP_REASONS,
    TRIAL_STEPS_N1000,
    JammingKind,
    JammingPoint,
    extrapolate_contact_number,
    extrapolate_jamming,
    jam_at_pressure,
    refine_jamming,
    trial_step_limit,
)
from .kinds import (
    PROTOCOLS,
    Affine,
    AffineFixed,
    LogSteps,
    NonAffine,
    compress,
    compress_to,
    find_jamming_point,
    protocol_of,
)
from .record import Refinement, RunJamming
from .steps import (
    DT_CHECK_EVERY_RHO,
    LOG_STEP_START,
    MAX_RUN_STATES,
    CompressionState,
    PressureDropWarning,
    log_densities,
    scale_container,
    squeeze_to,
)

__all__ = [
    "compress", "CompressionState", "find_jamming_point", "refine_jamming", "jam_at_pressure",
    "extrapolate_jamming", "extrapolate_contact_number", "STOP_REASONS", "JammingPoint", "PROTOCOLS",
    "scale_container", "squeeze_to", "P_TARGET", "LOG_STEP_START",
    "compress_to", "log_densities", "PressureDropWarning", "JAMMING_MAX_HALVINGS", "trial_step_limit",
    "Protocol", "NonAffine", "Affine", "AffineFixed", "LogSteps", "protocol_of", "JammingKind", "RunJamming",
    "Refinement", "Schedule", "FixedSteps", "AdaptiveSteps", "LogGrid", "StepOptions", "run_protocol",
    "P_TARGET_FACTOR", "TRIAL_STEPS_N1000", "DT_CHECK_EVERY_RHO", "MAX_RUN_STATES",
]
