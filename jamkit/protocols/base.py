"""What a compression protocol is (:class:`Protocol`) and the loop that runs one (:func:`run_protocol`).

A protocol owns
* its **step**: how one increment d rho_V changes the packing (:meth:`Protocol.step`) and how a state
  is measured (:meth:`Protocol.measurer`), and whether the start is relaxed (``relaxes``);
* its **schedule**: the increments (:meth:`Protocol.schedule`: fixed, adaptive or log-spaced);
* its **start**: the packing a recorded run starts from (:meth:`Protocol.start`);
* its **resume rule**: whether a killed run goes on from its last recorded state or is replayed from
  the start (:meth:`Protocol.resumes_from_any_state`);
* its **jamming point** as a typed result (:meth:`Protocol.jamming`, a :class:`RunJamming`).
The protocols themselves are in :mod:`jamkit.protocols.kinds`, named in its registry ``PROTOCOLS``.
"""

from __future__ import annotations

import math
import time
from abc import ABC, abstractmethod
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field, replace
from typing import ClassVar

from ..constants import LOOSE_RHO
from ..errors import InputError
from ..measure import is_jammed
from ..packing import Packing
from ..relax import RelaxReport, relax
from . import steps
from .jamming import JammingPoint
from .record import RunJamming
from .steps import CompressionState, adaptive_increment, log_densities, step_flag

__all__ = ["Protocol", "StepOptions", "Schedule", "FixedSteps", "AdaptiveSteps", "LogGrid", "run_protocol"]


@dataclass(frozen=True)
class StepOptions:
    """How a step relaxes: ``method``, force tolerance ``tol`` (K_n d_S), ``kernel``, whether positions are
    rescaled with the container (``rescale_positions``) and the ``predictor``."""

    method: str
    tol: float
    kernel: str | None
    rescale_positions: bool = False
    predictor: str = "none"


@dataclass
class Walk:
    """What a compression remembers between its steps: the rho_V at which the time step was last checked
    and the last non-affine displacement with its d_rho (for the 'extrapolate' predictor)."""

    rho_checked: float = -math.inf
    last_move: tuple | None = None


class Schedule(ABC):
    """The increments d rho_V of a compression."""

    @abstractmethod
    def next_step(self, rho: float, rho_end: float, rho_first_jammed: float | None) -> float:
        """The next increment from ``rho`` (the last state's rho_V)."""


@dataclass(frozen=True)
class FixedSteps(Schedule):
    """Steps of ``d_rho``, the last one shortened to land on rho_end."""

    d_rho: float

    def next_step(self, rho, rho_end, rho_first_jammed):
        """min(d_rho, rho_end - rho)."""
        return min(self.d_rho, rho_end - rho)


@dataclass(frozen=True)
class AdaptiveSteps(Schedule):
    """:func:`jamkit.protocols.steps.adaptive_increment`'s steps, the last one shortened to land on rho_end."""

    d_rho: float

    def next_step(self, rho, rho_end, rho_first_jammed):
        """min(adaptive increment, rho_end - rho)."""
        return min(adaptive_increment(rho, self.d_rho, rho_first_jammed), rho_end - rho)


@dataclass
class LogGrid(Schedule):
    """The steps to the densities of :func:`jamkit.protocols.log_densities`, in order."""

    targets: Iterator[float] = field(repr=False)

    @classmethod
    def above(cls, packing: Packing, rho_end: float, per_decade: int, rho_jamming: float | None) -> "LogGrid":
        """The log grid from ``packing``'s rho_V to rho_end, K = ``per_decade`` states per decade above
        ``rho_jamming`` (default: the packing's own rho_V)."""
        rho_j = packing.rho_v if rho_jamming is None else float(rho_jamming)
        return cls(iter(log_densities(packing.rho_v, rho_end, per_decade, rho_j)))

    def next_step(self, rho, rho_end, rho_first_jammed):
        """The next grid density minus ``rho``."""
        return float(next(self.targets)) - rho


class Protocol(ABC):
    """A compression protocol (see the module docstring for what it owns). ``name`` is its registry
    name (None for one reached through an option, as log steps are); ``relaxes``: whether each state is
    relaxed to static equilibrium (then the start is relaxed too); ``takes_log_steps``: whether a run of
    it may ask for log-spaced steps (``log_steps``; it then runs as :class:`jamkit.protocols.LogSteps`)."""

    name: ClassVar[str | None] = None
    relaxes: ClassVar[bool] = True
    takes_log_steps: ClassVar[bool] = False

    # -- the step -----------------------------------------------------------------------------------
    @abstractmethod
    def step(self, p: Packing, rho: float, d_rho: float, opts: StepOptions,
             walk: Walk) -> tuple[Packing, RelaxReport | None]:
        """The state one increment ``d_rho`` above ``p`` (at rho_V = ``rho``) and its relaxation report."""

    def measurer(self, start: Packing) -> Callable[[Packing], dict]:
        """The measurement of this protocol's states (:func:`jamkit.protocols.steps.state_measures`)."""
        return steps.state_measures

    def schedule(self, packing: Packing, rho_end: float, d_rho: float, *, adaptive: bool,
                 log_steps: int | None, rho_jamming: float | None) -> Schedule:
        """Fixed steps of ``d_rho``, adaptive steps, or ``log_steps`` per decade above ``rho_jamming``."""
        if log_steps is not None:
            if adaptive:
                raise InputError("choose either adaptive or log-spaced steps (log_steps), not both.")
            return LogGrid.above(packing, rho_end, log_steps, rho_jamming)
        return AdaptiveSteps(d_rho) if adaptive else FixedSteps(d_rho)

    # -- a recorded run -------------------------------------------------------------------------------
    def start(self, par, given: Packing | None) -> Packing:
        """The packing a run with RunParams ``par`` starts from: ``given`` (the ``--from`` packing, its
        law's K_n and mu replaced by the run's when they differ; ks_ratio and damping stay the file's),
        else :meth:`prepare` of the loose random start."""
        if given is not None:
            if given.law.mu != par.mu or given.law.kn != par.kn:
                given = given.replace(law=replace(given.law, kn=par.kn, mu=par.mu))
            return given
        from ..scenarios import loose  # deferred: scenarios imports protocols.steps, whose package imports this
        base = loose(par.n, par.seed, rho_v=min(LOOSE_RHO, par.rho_start), mu=par.mu, kn=par.kn,
                     boundary=par.boundary, size_ratio=par.size_ratio, big_fraction=par.big_fraction)
        return self.prepare(par, base)

    @abstractmethod
    def prepare(self, par, base: Packing) -> Packing:
        """The run's start made from the loose random packing ``base`` (rho_V = min(LOOSE_RHO, rho_start))."""

    def resumes_from_any_state(self, par) -> bool:
        """Whether a compression with RunParams ``par`` continues from any recorded state exactly as it
        would have gone on (its next states then depend only on the state's packing, index and the first
        jammed rho_V); otherwise a resume replays the path from the start. True unless ``adaptive`` (a
        fine walk towards a target set before the kill) or an option whose row in
        :data:`jamkit.runs.params.FIELD_RULES` is not memoryless is set away from its default."""
        return not par.adaptive and not par.stateful_options()

    @abstractmethod
    def jamming(self, par, rows: list[dict], bracket: tuple[int, int] | None,
                refine: Callable[[], JammingPoint]) -> RunJamming | None:
        """The run's jamming point from its ``rows`` (states.csv rows), the state indices of its bracket
        (last unjammed, first jammed) and ``refine``, which bisects that bracket when called."""


def run_protocol(protocol: Protocol, packing: Packing, rho_end: float, d_rho: float, opts: StepOptions, *,
                 schedule: Schedule, adaptive: bool = False, start_index: int = 0,
                 rho_first_jammed: float | None = None, relax_start: bool = True) -> Iterator[CompressionState]:
    """The states of ``protocol`` from ``packing`` to ``rho_end`` (see :func:`jamkit.protocols.compress`)."""
    t = time.perf_counter()
    p, report = packing, None
    if protocol.relaxes and relax_start:
        p, report = relax(p, method=opts.method, tol=opts.tol, kernel=opts.kernel, on_limit="flag")
    meas = protocol.measurer(p)
    m = meas(p)
    if rho_first_jammed is None and is_jammed(m["p_star"]):
        rho_first_jammed = p.rho_v
    yield CompressionState(start_index, p.rho_v, p, m, report, 0.0, time.perf_counter() - t,
                           step_flag(report, None, m, start_index))
    prev_m, index, walk = m, start_index, Walk()
    eps = 1e-12 * rho_end
    while p.rho_v < rho_end - eps:
        rho = p.rho_v
        step = schedule.next_step(rho, rho_end, rho_first_jammed)
        t = time.perf_counter()
        q, report = protocol.step(p, rho, step, opts, walk)
        m = meas(q)
        if (protocol.relaxes and adaptive and rho_first_jammed is None and is_jammed(m["p_star"])
                and step > d_rho / 10 * 1.000001):
            # Overshot into jamming with a coarse step: redo the approach finely from p (positions kept,
            # as the fine walk always did).
            fine = run_protocol(protocol, p, rho + step, d_rho / 10, StepOptions(opts.method, opts.tol, opts.kernel,
                                predictor=opts.predictor), schedule=FixedSteps(d_rho / 10), start_index=index,
                                relax_start=False)
            next(fine)  # p itself, already yielded
            for st in fine:
                index = st.index
                p, prev_m = st.packing, st.measures
                if rho_first_jammed is None and is_jammed(st.measures["p_star"]):
                    rho_first_jammed = st.rho_v
                yield st
            continue
        index += 1
        flag = step_flag(report, prev_m, m, index)
        prev_m = m
        if rho_first_jammed is None and is_jammed(m["p_star"]):
            rho_first_jammed = q.rho_v
        p = q
        yield CompressionState(index, q.rho_v, q, m, report, step, time.perf_counter() - t, flag)
