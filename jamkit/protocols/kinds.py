"""The compression protocols (one class each) and their registry :data:`PROTOCOLS`, plus the public
functions that run one: :func:`compress`, :func:`compress_to` and :func:`find_jamming_point`.

Adding a protocol: a subclass of :class:`jamkit.protocols.base.Protocol` here (its step, start, resume
rule and jamming point) and one line in :data:`PROTOCOLS`; the CLI's ``--protocol`` choices and
RunParams' validator read the registry.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator
from dataclasses import replace

from .. import formulas
from ..constants import D_RHO, DEFAULT_METHOD, DEFAULT_PROTOCOL, DEFAULT_TOL, JAMMING_PRECISION
from ..errors import InputError
from ..measure import is_jammed
from ..packing import Packing
from ..predict import PREDICTORS, predict_extrapolate, predict_linear
from ..relax import RelaxReport, relax
from .base import Protocol, StepOptions, Walk, run_protocol
from .jamming import JammingKind, JammingPoint, jam_at_pressure, refine_jamming
from .record import RunJamming
from .steps import (
    DT_CHECK_EVERY_RHO,
    CompressionState,
    fixed_contacts_measures,
    scale_container,
    squeeze_to,
    state_measures,
)

__all__ = ["NonAffine", "Affine", "AffineFixed", "LogSteps", "PROTOCOLS", "protocol_of", "compress", "compress_to",
           "find_jamming_point"]

#: What run.json's jamming record says for the kinds a start defines.
_NOTES = {
    JammingKind.AT_OR_BELOW_START: "the start packing is already jammed; start from a looser packing to locate rho_VC",
    JammingKind.AFFINE_START: "start state of the affine protocol",
    JammingKind.PRESSURE_TARGETED: "log-spaced steps start at this jamming packing; delta_rho_v is measured from it",
}
_NOTES[JammingKind.GIVEN_START] = _NOTES[JammingKind.PRESSURE_TARGETED]


class NonAffine(Protocol):
    """The paper's compression (section 2, step 2): shrink the container by the stretch ratio that raises
    rho_V by d rho_V, :math:`R'/R = \\sqrt{\\rho_V / (\\rho_V + d\\rho_V)}` (``formulas.stretch_ratio``),
    keep the disk positions (or rescale them with ``rescale_positions``), relax to static equilibrium.
    Start: the loose packing squeezed to rho_start and relaxed (``stepwise_start``: compressed there in
    steps of d_rho, the paper's path). Jamming point: the run's own bracket, refined by bisection."""

    name = "nonaffine"
    relaxes = True
    takes_log_steps = True

    def step(self, p: Packing, rho: float, d_rho: float, opts: StepOptions,
             walk: Walk) -> tuple[Packing, RelaxReport]:
        """Shrink, predict (``opts.predictor``), relax; an unconverged relaxation is continued once. The
        time step is checked at the first step and each time rho_V grew by DT_CHECK_EVERY_RHO."""
        check = rho + d_rho >= walk.rho_checked + DT_CHECK_EVERY_RHO
        walk.rho_checked = rho + d_rho if check else walk.rho_checked
        start = scale_container(p, formulas.stretch_ratio(rho, d_rho), rescale_positions=opts.rescale_positions)
        begin = start
        if opts.predictor == "linear":
            begin = predict_linear(start).packing
        elif opts.predictor == "extrapolate" and walk.last_move is not None:
            begin = predict_extrapolate(start, walk.last_move[0], d_rho / walk.last_move[1]).packing
        kw = dict(method=opts.method, tol=opts.tol, kernel=opts.kernel, on_limit="flag")
        q, report = relax(begin, check_dt=check, **kw)
        if not report.converged:
            # One more run of the step limit from where it stopped, before the state is flagged.
            q, more = relax(q, check_dt=False, **kw)
            report = replace(more, steps=report.steps + more.steps,
                             wall_seconds=report.wall_seconds + more.wall_seconds)
        if opts.predictor == "extrapolate":
            walk.last_move = (start.boundary.displacement(q.positions - start.positions), d_rho)
        return q, report

    def prepare(self, par, base: Packing) -> Packing:
        """Squeeze ``base`` to rho_start and relax it once (or compress it there stepwise); the path to
        rho_start is not recorded (its cost is run.json's start_seconds)."""
        if par.rho_start > base.rho_v and par.stepwise_start:
            return compress_to(base, par.rho_start, par.d_rho, method=par.method, tol=par.tol, kernel=par.kernel,
                               rescale_positions=par.rescale_positions)
        if par.rho_start > base.rho_v:
            base, _ = relax(squeeze_to(base, par.rho_start), method=par.method, tol=par.tol, kernel=par.kernel)
        return base

    def jamming(self, par, rows, bracket, refine: Callable[[], JammingPoint]) -> RunJamming | None:
        """REFINED (``refine()`` inside the run's bracket), BRACKETED (``refine_jamming`` off),
        AT_OR_BELOW_START (the start is jammed), or None (the run never jammed)."""
        fj = next((i for i, r in enumerate(rows) if is_jammed(r["p_star"])), None)
        if fj is None:
            return None
        if fj == 0:
            return RunJamming.start_jammed(rows[0], _NOTES[JammingKind.AT_OR_BELOW_START])
        if not par.refine_jamming:
            return RunJamming.from_bracket(rows, fj, bracket)
        return RunJamming.refined(refine(), rows, fj, bracket, par.mu)


class LogSteps(NonAffine):
    """Non-affine steps to log-spaced excess densities, rho_V = rho_J + LOG_STEP_START * 10^(k/K) with K =
    ``per_decade`` (:func:`jamkit.protocols.log_densities`), for scaling laws over many decades of
    Delta rho_V. Start: the pressure-targeted jamming packing (:func:`jam_at_pressure`, P* ~ P_TARGET) of
    the non-affine start, or the ``--from`` packing as given; that start is the jamming point. Reached
    through the ``log_steps`` option of the 'nonaffine' protocol, so it has no registry name."""

    name = None

    def __init__(self, per_decade: int):
        self.per_decade = per_decade

    def schedule(self, packing, rho_end, d_rho, *, adaptive, log_steps, rho_jamming):
        """The log grid of ``per_decade`` (or of ``log_steps`` when given) above ``rho_jamming``."""
        return super().schedule(packing, rho_end, d_rho, adaptive=adaptive,
                                log_steps=self.per_decade if log_steps is None else log_steps, rho_jamming=rho_jamming)

    def prepare(self, par, base: Packing) -> Packing:
        """The non-affine start, compressed and decompressed to P* within a factor 2 of P_TARGET."""
        base = super().prepare(par, base)
        return jam_at_pressure(base, d_rho=par.d_rho, method=par.method, tol=par.tol, kernel=par.kernel,
                               rescale_positions=par.rescale_positions).packing

    def jamming(self, par, rows, bracket, refine) -> RunJamming:
        """The start state: PRESSURE_TARGETED, or GIVEN_START for a ``--from`` packing."""
        kind = JammingKind.GIVEN_START if par.from_packing else JammingKind.PRESSURE_TARGETED
        return RunJamming.at_start(kind, rows[0], _NOTES[kind])


class Affine(Protocol):
    """Affine compression (section 3.3): positions and container scaled by the stretch ratio each step,
    no relaxation; contacts may form; P* from the stress tensor (the states are not in force balance).
    Start: a jamming packing found beforehand (:func:`find_jamming_point`), which is the jamming point."""

    name = "affine"
    relaxes = False

    def step(self, p, rho, d_rho, opts, walk) -> tuple[Packing, None]:
        """The affine squeeze by :math:`\\sqrt{\\rho_V / (\\rho_V + d\\rho_V)}`."""
        return scale_container(p, formulas.stretch_ratio(rho, d_rho), rescale_positions=True), None

    def measurer(self, start: Packing):
        """:func:`state_measures` with P* from the stress tensor."""
        return lambda q: state_measures(q, static=False)

    def prepare(self, par, base: Packing) -> Packing:
        """The jamming packing of ``base`` (non-affine steps of max(d_rho, 0.002), then bisection)."""
        return find_jamming_point(base, d_rho=max(par.d_rho, 0.002), precision=par.jamming_precision,
                                  method=par.method, tol=par.tol, kernel=par.kernel).packing

    def jamming(self, par, rows, bracket, refine) -> RunJamming:
        """AFFINE_START: the start state."""
        return RunJamming.at_start(JammingKind.AFFINE_START, rows[0], _NOTES[JammingKind.AFFINE_START])


class AffineFixed(Affine):
    """Affine compression counting only the contacts present at the start: every overlap then follows
    u = D - (D - u_0) sqrt(rho_0 / rho) (Eq. 25) and Z stays constant."""

    name = "affine-fixed"

    def measurer(self, start: Packing):
        """:func:`state_measures` over the start's contacts only."""
        return fixed_contacts_measures(start)

    def resumes_from_any_state(self, par) -> bool:
        """Never: the start's contact set lives inside the compression, so a resume replays the path."""
        return False


#: The protocols by name (the CLI's --protocol choices and RunParams.protocol's).
PROTOCOLS: dict[str, type[Protocol]] = {cls.name: cls for cls in (NonAffine, Affine, AffineFixed)}


def protocol_of(par) -> Protocol:
    """The protocol object of RunParams ``par``: :class:`LogSteps` when ``log_steps``, else by name."""
    return LogSteps(par.log_steps) if par.log_steps else PROTOCOLS[par.protocol]()


def _resolve(protocol: str | Protocol) -> Protocol:
    if isinstance(protocol, Protocol):
        return protocol
    if protocol not in PROTOCOLS:
        raise InputError(f"unknown protocol {protocol!r}; choose one of {', '.join(PROTOCOLS)}.")
    return PROTOCOLS[protocol]()


def _check(p: Packing, rho_end: float, d_rho: float) -> None:
    if not (math.isfinite(d_rho) and d_rho > 0):
        raise InputError(f"the density increment d_rho must be > 0, got {d_rho!r}.")
    if not (math.isfinite(rho_end) and rho_end > p.rho_v):
        raise InputError(f"rho_end = {rho_end!r} must exceed the start density rho_V = {p.rho_v:.6g}.")


def _check_predictor(predictor: str, packing: Packing) -> None:
    if predictor not in PREDICTORS:
        raise InputError(f"unknown predictor {predictor!r}; choose one of {', '.join(PREDICTORS)}.")
    if predictor == "linear" and packing.law.frictional:
        raise InputError("predictor='linear' is for frictionless packings (mu = 0); use 'extrapolate' or 'none'.")


def compress(
    packing: Packing,
    rho_end: float,
    d_rho: float = D_RHO,
    *,
    protocol: str | Protocol = DEFAULT_PROTOCOL,
    adaptive: bool = False,
    rescale_positions: bool = False,
    method: str = DEFAULT_METHOD,
    tol: float = DEFAULT_TOL,
    kernel: str | None = None,
    start_index: int = 0,
    rho_first_jammed: float | None = None,
    relax_start: bool = True,
    log_steps: int | None = None,
    rho_jamming: float | None = None,
    predictor: str = "none",
) -> Iterator[CompressionState]:
    """Compress ``packing`` from its rho_V to ``rho_end`` in steps of ``d_rho``; yield each state.

    ``protocol``: a name of :data:`PROTOCOLS` or a :class:`Protocol` object. The first state yielded is
    the start itself (relaxed when ``relax_start`` and the protocol relaxes); the last has rho_V = rho_end
    (the final step is shortened to land on it). With ``adaptive`` the increments follow
    :func:`jamkit.protocols.steps.adaptive_increment`; a coarse step that lands in a jammed state from an
    unjammed one is retried in steps of d_rho / 10 from the last unjammed state, so the approach to
    jamming is resolved finely. ``start_index`` and ``rho_first_jammed`` let a resumed run continue its
    numbering and its adaptive schedule.

    With ``log_steps`` = K the states sit at log-spaced excess densities instead,
    rho_V = rho_J + LOG_STEP_START * 10^(k/K) (:func:`log_densities`), from Delta rho_V = 1e-6 above
    the jamming density ``rho_jamming`` (default: the start's rho_V, e.g. a pressure-targeted jamming
    packing) up to ``rho_end``; ``d_rho`` is then unused.

    ``predictor`` ('none', 'linear' or 'extrapolate'; non-affine only) moves the disks towards the next
    static state before each relaxation (:mod:`jamkit.predict`). Measured at N = 2000, rho_V = 0.86
    (benchmarks/predictor.py) it saves 0-16 % of the FIRE steps and no wall time, and near jamming a
    step with contact changes can end in another minimum than without it, so the default is 'none'
    (where the minimum is unique the state is the same: tests/test_predict.py).

    A relaxation that hits its step limit is continued once from where it stopped; a state that is
    still unconverged is kept, flagged (``CompressionState.flag``) and announced with a
    :class:`PressureDropWarning`. A jammed state with a lower P* than the state before is flagged
    'pressure fell' (after a converged relaxation that is a rearrangement, not an error).

    >>> import jamkit
    >>> from jamkit.scenarios import loose
    >>> states = list(compress(loose(30, seed=1), 0.45, 0.025, kernel="numpy"))
    >>> [round(s.rho_v, 3) for s in states]
    [0.4, 0.425, 0.45]
    """
    if not isinstance(packing, Packing):
        raise InputError("compress needs a jamkit.Packing to start from.")
    proto = _resolve(protocol)
    _check(packing, rho_end, d_rho)
    _check_predictor(predictor, packing)
    schedule = proto.schedule(packing, rho_end, d_rho, adaptive=adaptive, log_steps=log_steps,
                              rho_jamming=rho_jamming)
    opts = StepOptions(method, tol, kernel, rescale_positions, predictor)
    return run_protocol(proto, packing, rho_end, d_rho, opts, schedule=schedule, adaptive=adaptive,
                        start_index=start_index, rho_first_jammed=rho_first_jammed, relax_start=relax_start)


def compress_to(packing: Packing, rho_v: float, d_rho: float, **kwargs) -> Packing:
    """The last state of :func:`compress` (non-affine, in steps of ``d_rho``) up to ``rho_v``: the
    paper's stepwise compression from a loose start (section 2), used as a run's start."""
    for st in compress(packing, rho_v, d_rho, **kwargs):
        last = st
    return last.packing


def find_jamming_point(packing: Packing, *, d_rho: float = 0.002, precision: float = JAMMING_PRECISION,
                       rho_max: float = 1.2, method: str = "fire", tol: float = DEFAULT_TOL,
                       kernel: str | None = None, max_halvings: int | None = None) -> JammingPoint:
    """Compress ``packing`` non-affinely in steps of ``d_rho`` until it jams, then narrow the bracket
    between the last unjammed and the first jammed state to ``precision`` (:func:`refine_jamming`; here
    without a cap on the halvings unless ``max_halvings`` is given).

    >>> from jamkit.scenarios import loose
    >>> jp = find_jamming_point(loose(40, seed=3, rho_v=0.45), d_rho=0.02, precision=0.005, kernel="numpy")
    >>> lo, hi = jp.bracket
    >>> 0.6 < jp.rho_vc < 0.95 and hi - lo <= 0.005 and lo < jp.rho_vc < hi
    True
    """
    prev = None
    for st in compress(packing, rho_max, d_rho, method=method, tol=tol, kernel=kernel):
        if is_jammed(st.measures["p_star"]):
            if prev is None:
                raise InputError("the start packing is already jammed (P* > 0); start from a looser packing.")
            return refine_jamming(prev.packing, st.rho_v, st.packing, precision=precision, method=method,
                                  tol=tol, kernel=kernel, max_halvings=max_halvings)
        prev = st
    raise InputError(f"the packing did not jam below rho_V = {rho_max}; raise rho_max.")
