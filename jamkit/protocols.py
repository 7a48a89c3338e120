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
"""

from __future__ import annotations

import math
import time
import warnings
from dataclasses import dataclass, replace
from typing import Iterator

import numpy as np

from . import formulas
from .constants import (
    D_RHO,
    DEFAULT_METHOD,
    DEFAULT_PROTOCOL,
    DEFAULT_TOL,
    JAMMING_PRECISION,
    RELAX_STEPS_EXPONENT,
    ZERO_PRESSURE,
)
from .errors import ConvergenceError, InputError
from .measure import Contacts, contact_statistics, contacts, is_jammed, measure
from .packing import Packing
from .predict import PREDICTORS, predict_extrapolate, predict_linear
from .relax import RelaxReport, relax

__all__ = [
    "compress", "CompressionState", "find_jamming_point", "refine_jamming", "jam_at_pressure",
    "extrapolate_jamming", "extrapolate_contact_number", "STOP_REASONS", "JammingPoint", "PROTOCOLS",
    "scale_container", "squeeze_to", "P_TARGET", "LOG_STEP_START",
    "compress_to", "log_densities", "PressureDropWarning", "JAMMING_MAX_HALVINGS", "trial_step_limit",
]

PROTOCOLS = ("nonaffine", "affine", "affine-fixed")

#: The time step is checked against 2/omega_max at the first relaxation of a compression and again each
#: time rho_V has grown by this much: omega_max grows only with the contact network (about as sqrt(Z)),
#: and the run-time blow-up guard covers the states in between. Checking every state would cost an
#: eigenvalue solve per state (~50 ms at N = 2000, a quarter of a frictional run).
DT_CHECK_EVERY_RHO = 0.05

#: Target pressure of a pressure-targeted jamming packing, P* = P / K_n (O'Hern, Silbert, Liu, Nagel,
#: PRE 68, 011306 (2003), compress and decompress until the pressure is 1e-7 in units of the spring
#: constant). It sits a decade above ZERO_PRESSURE = 1e-8, so every state in the target window counts
#: as jammed, and three decades below the first jammed states of a run with d rho_V ~ 1e-3.
P_TARGET = 1e-7
#: A pressure-targeted packing is accepted when P_TARGET / f <= P* <= f P_TARGET with this f: for
#: linear springs P* = a (rho_V - rho_VC), so the packing's excess density is known to the same factor.
P_TARGET_FACTOR = 2.0
#: First excess density Delta rho_V of log-spaced steps above a jamming packing (O'Hern et al. 2003
#: study Delta phi from ~1e-6 up); a pressure-targeted packing sits at Delta rho_V ~ P_TARGET / a ~ 3e-7.
LOG_STEP_START = 1e-6
#: A run's bracketed jamming search halves the run's own bracket (one step d_rho) at most this often,
#: 16-fold: the trials just around jamming are the costliest relaxations of a run (10-30k steps each at
#: N = 1000-2000), so four of them cost about what the compression's own approach to jamming costs.
JAMMING_MAX_HALVINGS = 4
#: Step limit of one bisection trial at N = 1000: about twice the costliest state of a recorded
#: N = 1000 compression (29k steps at mu = 10, 0.70 -> 0.90); scaled with N by trial_step_limit.
TRIAL_STEPS_N1000 = 60_000


@dataclass(frozen=True)
class CompressionState:
    """One recorded state of a compression: its index, density, packing (static for 'nonaffine'),
    the measurements (:func:`jamkit.measure` keys plus ``d2u_over_r2``), the relaxation report (None for
    the affine protocols), the increment d rho_V that led to it, its wall time in seconds, and a
    ``flag`` ('' when all is well) naming what went wrong: 'relaxation did not converge' (after one
    retry) and/or 'pressure fell' (a jammed state whose P* is below its predecessor's)."""

    index: int
    rho_v: float
    packing: Packing
    measures: dict
    relax_report: RelaxReport | None
    d_rho: float
    wall_seconds: float
    flag: str = ""


def scale_container(p: Packing, factor: float, *, rescale_positions: bool = False) -> Packing:
    """One protocol step's container change: lengths of the boundary times ``factor`` (< 1 compresses:
    rho_V becomes rho_V / factor^2). Disk positions are kept (the non-affine step: new overlaps at the
    wall, for relax to resolve), or with ``rescale_positions`` multiplied by ``factor`` too (the affine
    step; always in a periodic box, whose positions live in the box). No relaxation.

    >>> from jamkit.scenarios import loose
    >>> p = loose(20, seed=1)
    >>> q = scale_container(p, 0.99)
    >>> bool((q.positions == p.positions).all()), round(q.rho_v * 0.99**2 / p.rho_v, 12)
    (True, 1.0)
    """
    if rescale_positions or p.boundary.scales_positions:
        return p.replace(positions=p.positions * factor, boundary=p.boundary.scaled(factor))
    try:
        return p.replace(boundary=p.boundary.scaled(factor))
    except InputError as exc:  # the only check a valid packing can fail here: centres left outside the wall
        raise InputError(f"shrinking the container by the factor {factor:.6g} leaves disks wholly outside the "
                         f"wall ({exc}) The previous state was not relaxed far enough from the wall: lower the "
                         "compression step d_rho, or rescale positions with the container.") from None


def squeeze_to(p: Packing, rho_v: float) -> Packing:
    """The affine squeeze to a density: :func:`scale_container` with positions rescaled, by the stretch
    ratio :math:`\\sqrt{\\rho_V / \\rho_V'}` that makes rho_V (Eq. 5) equal ``rho_v`` (a target, not a
    step; ``rho_v`` below the current density expands). No relaxation: overlaps grow with it.

    >>> from jamkit.scenarios import loose
    >>> round(squeeze_to(loose(20, seed=1), 0.86).rho_v, 12)
    0.86
    """
    if isinstance(rho_v, bool) or not isinstance(rho_v, (int, float)) or not (math.isfinite(rho_v) and rho_v > 0):
        raise InputError(f"the target density rho_V must be a positive finite number, got {rho_v!r}.")
    return scale_container(p, math.sqrt(p.rho_v / rho_v), rescale_positions=True)


def _check(p: Packing, rho_end: float, d_rho: float, protocol: str) -> None:
    if not isinstance(p, Packing):
        raise InputError("compress needs a jamkit.Packing to start from.")
    if protocol not in PROTOCOLS:
        raise InputError(f"unknown protocol {protocol!r}; choose one of {', '.join(PROTOCOLS)}.")
    if not (math.isfinite(d_rho) and d_rho > 0):
        raise InputError(f"the density increment d_rho must be > 0, got {d_rho!r}.")
    if not (math.isfinite(rho_end) and rho_end > p.rho_v):
        raise InputError(f"rho_end = {rho_end!r} must exceed the start density rho_V = {p.rho_v:.6g}.")


def _measures(p: Packing, c: Contacts | None = None, static: bool = True) -> dict:
    """measure() plus d2u_over_r2. States that are not in force balance (the affine protocols) get
    P* from the stress tensor (exact form of Eq. 10, wall included): the wall force alone is not
    their pressure."""
    c = contacts(p) if c is None else c
    m = measure(p, c=c)
    m["d2u_over_r2"] = contact_statistics(p, c)["d2u_over_r2"]
    if not static:
        m["p_star"] = m["p_stress"] / p.law.kn
    return m


def _next_increment(rho: float, d_rho: float, adaptive: bool, rho_first_jammed: float | None) -> float:
    """Adaptive rule: coarse (4 d_rho) below jamming; after the first jammed state, steps grow with the
    distance from it, d = clip(Δrho / 2, d_rho / 10, 4 d_rho). Fixed otherwise."""
    if not adaptive:
        return d_rho
    if rho_first_jammed is None:
        return 4.0 * d_rho
    return float(np.clip(0.5 * (rho - rho_first_jammed), 0.1 * d_rho, 4.0 * d_rho))


class PressureDropWarning(UserWarning):
    """A compression step's relaxation did not converge (after one retry), so its pressure, lower or not
    than the state before, may be an artefact: the state is recorded, flagged (CompressionState.flag)
    and announced, never silent."""


def log_densities(rho_from: float, rho_end: float, per_decade: int, rho_jamming: float,
                  start: float = LOG_STEP_START) -> np.ndarray:
    """The target densities of log-spaced steps: rho_J + start * 10^(k / per_decade), k = 0, 1, ...,
    those above ``rho_from`` and below ``rho_end``, then ``rho_end`` itself (units of rho_V).

    >>> log_densities(0.84, 0.8410001, 1, 0.84).round(10).tolist()
    [0.840001, 0.84001, 0.8401, 0.841, 0.8410001]
    """
    if not (isinstance(per_decade, (int, np.integer)) and per_decade >= 1):
        raise InputError(f"log_steps (points per decade) must be a positive integer, got {per_decade!r}.")
    if not (math.isfinite(start) and start > 0):
        raise InputError(f"the first log step Delta rho_V must be > 0, got {start!r}.")
    if rho_end <= rho_jamming + start:
        raise InputError(f"rho_end = {rho_end!r} must exceed the jamming density {rho_jamming:.8g} by more than "
                         f"the first log step {start:g}.")
    k = np.arange(math.ceil(per_decade * math.log10((rho_end - rho_jamming) / start)))
    grid = rho_jamming + start * 10.0 ** (k / per_decade)
    eps = 1e-12 * rho_end
    grid = grid[(grid > rho_from + eps) & (grid < rho_end - eps)]
    return np.append(grid, rho_end)


def compress(
    packing: Packing,
    rho_end: float,
    d_rho: float = D_RHO,
    *,
    protocol: str = DEFAULT_PROTOCOL,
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

    The first state yielded is the start itself (relaxed when ``relax_start`` and the protocol is
    'nonaffine'); the last has rho_V = rho_end (the final step is shortened to land on it). With
    ``adaptive`` the increments follow :func:`_next_increment`; a coarse step that lands in a jammed
    state from an unjammed one is retried in steps of d_rho / 10 from the last unjammed state, so the
    approach to jamming is resolved finely. ``start_index`` and ``rho_first_jammed`` let a resumed run
    continue its numbering and its adaptive schedule.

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
    _check(packing, rho_end, d_rho, protocol)
    if predictor not in PREDICTORS:
        raise InputError(f"unknown predictor {predictor!r}; choose one of {', '.join(PREDICTORS)}.")
    if predictor == "linear" and packing.law.frictional:
        raise InputError("predictor='linear' is for frictionless packings (mu = 0); use 'extrapolate' or 'none'.")
    last_move = None  # (non-affine displacement of the last step, its d_rho) for 'extrapolate'
    grid = None
    if log_steps is not None:
        if adaptive:
            raise InputError("choose either adaptive or log-spaced steps (log_steps), not both.")
        rho_j = packing.rho_v if rho_jamming is None else float(rho_jamming)
        grid = iter(log_densities(packing.rho_v, rho_end, log_steps, rho_j))
    t = time.perf_counter()
    p, report = packing, None
    if protocol == "nonaffine" and relax_start:
        p, report = relax(p, method=method, tol=tol, kernel=kernel, on_limit="flag")
    if protocol == "affine-fixed":
        c0 = contacts(p)
        keep = (c0.pairs[:, 0] * p.n + c0.pairs[:, 1], c0.wall_index)
        meas = lambda q: _measures(q, _restrict(contacts(q), keep, q.n), static=False)  # noqa: E731
    elif protocol == "affine":
        meas = lambda q: _measures(q, static=False)  # noqa: E731
    else:
        meas = _measures
    m = meas(p)
    if rho_first_jammed is None and is_jammed(m["p_star"]):
        rho_first_jammed = p.rho_v
    yield CompressionState(start_index, p.rho_v, p, m, report, 0.0, time.perf_counter() - t,
                           _flag(report, None, m, start_index))
    prev_m = m
    index = start_index
    eps = 1e-12 * rho_end
    rho_checked = -math.inf
    while p.rho_v < rho_end - eps:
        rho = p.rho_v
        if grid is not None:
            step = float(next(grid)) - rho
        else:
            step = min(_next_increment(rho, d_rho, adaptive, rho_first_jammed), rho_end - rho)
        t = time.perf_counter()
        if protocol == "nonaffine":
            check = rho + step >= rho_checked + DT_CHECK_EVERY_RHO
            rho_checked = rho + step if check else rho_checked
            start = scale_container(p, formulas.stretch_ratio(rho, step), rescale_positions=rescale_positions)
            begin = start
            if predictor == "linear":
                begin = predict_linear(start).packing
            elif predictor == "extrapolate" and last_move is not None:
                begin = predict_extrapolate(start, last_move[0], step / last_move[1]).packing
            q, report = relax(begin, method=method, tol=tol, kernel=kernel, check_dt=check, on_limit="flag")
            if not report.converged:
                # One more run of the step limit from where it stopped, before the state is flagged.
                q, more = relax(q, method=method, tol=tol, kernel=kernel, check_dt=False, on_limit="flag")
                report = replace(more, steps=report.steps + more.steps,
                                 wall_seconds=report.wall_seconds + more.wall_seconds)
            if predictor == "extrapolate":
                last_move = (start.boundary.displacement(q.positions - start.positions), step)
            m = meas(q)
            if adaptive and rho_first_jammed is None and is_jammed(m["p_star"]) and step > d_rho / 10 * 1.000001:
                # Overshot into jamming with a coarse step: redo the approach finely from p.
                fine = compress(p, rho + step, d_rho / 10, protocol=protocol, method=method, tol=tol,
                                kernel=kernel, start_index=index, relax_start=False, predictor=predictor)
                next(fine)  # p itself, already yielded
                for st in fine:
                    index = st.index
                    p, prev_m = st.packing, st.measures
                    if rho_first_jammed is None and is_jammed(st.measures["p_star"]):
                        rho_first_jammed = st.rho_v
                    yield st
                continue
        else:
            q, report = scale_container(p, formulas.stretch_ratio(rho, step), rescale_positions=True), None
            m = meas(q)
        index += 1
        flag = _flag(report, prev_m, m, index)
        prev_m = m
        if rho_first_jammed is None and is_jammed(m["p_star"]):
            rho_first_jammed = q.rho_v
        p = q
        yield CompressionState(index, q.rho_v, q, m, report, step, time.perf_counter() - t, flag)


def compress_to(packing: Packing, rho_v: float, d_rho: float, **kwargs) -> Packing:
    """The last state of :func:`compress` (non-affine, in steps of ``d_rho``) up to ``rho_v``: the
    paper's stepwise compression from a loose start (section 2), used as a run's start."""
    for st in compress(packing, rho_v, d_rho, **kwargs):
        last = st
    return last.packing


def _flag(report: RelaxReport | None, before: dict | None, m: dict, index: int) -> str:
    """'' or what is special about a step. A fall of P* after a converged relaxation is a rearrangement
    (physics: flagged only); after an unconverged one it may be an artefact, so every unconverged step
    is announced with a PressureDropWarning."""
    why = []
    failed = report is not None and not report.converged
    if failed:
        why.append("relaxation did not converge")
    if before is not None and is_jammed(before["p_star"]) and m["p_star"] < before["p_star"]:
        why.append("pressure fell")
    if failed:
        warnings.warn(f"state {index}: {' and '.join(why)} (P* = {m['p_star']:.4g}"
                      + (f", before {before['p_star']:.4g}" if before is not None else "") + ")"
                      + (f", residual {report.residual:.3g} after {report.steps} steps" if report is not None
                         and not report.converged else "") + "; the state is flagged in CompressionState.flag.",
                      PressureDropWarning, stacklevel=3)
    return "; ".join(why)


def _restrict(c: Contacts, keep: tuple[np.ndarray, np.ndarray], n: int) -> Contacts:
    """Only the contacts present at the start ('affine-fixed'): new geometric overlaps are ignored."""
    keys, wall = keep
    mask = np.isin(c.pairs[:, 0] * n + c.pairs[:, 1], keys)
    wmask = np.isin(c.wall_index, wall)
    return replace(
        c, pairs=c.pairs[mask], u=c.u[mask], normal=c.normal[mask], branch=c.branch[mask], D=c.D[mask],
        fn=c.fn[mask], ft=c.ft[mask], wall_index=c.wall_index[wmask], wall_u=c.wall_u[wmask],
        wall_normal=c.wall_normal[wmask], wall_fn=c.wall_fn[wmask], wall_ft=c.wall_ft[wmask],
    )


# --- jamming point ----------------------------------------------------------------------------------



@dataclass(frozen=True)
class JammingPoint:
    """The jamming point of a compression, and which kind it is.

    ``kind`` 'bracketed': rho_VC is the midpoint of ``bracket`` = (last unjammed, first jammed) rho_V,
    narrowed by bisection inside the run's own bracket, so rho_VC = mid +- half the width; ``packing`` is
    the first jammed packing found, at ``rho_packing`` (> rho_VC). ``kind`` 'pressure-targeted': the
    packing at P* within a factor P_TARGET_FACTOR of the target (rho_VC = rho_packing, O'Hern's phi_J).
    ``rho_vc_extrapolated``: where the least-squares line P* = a (rho_V - rho_VC) through the jammed
    states found on the way reaches zero (None with fewer than two). Z_C with and without rattlers and
    P* are those of ``packing``; ``n_relaxations`` counts the trial relaxations (``n_unconverged`` those
    that hit their step limit). ``stopped``: why the bisection ended (one of :data:`STOP_REASONS`;
    empty for other kinds); ``jammed_trials``: how many trials came out jammed (none: the upper end is
    still the run's first jammed state); ``jammed_points``: (rho_V, P*) of every jammed state the
    search saw, the upper end first."""

    rho_vc: float
    z_c: float
    z_c_no_rattlers: float
    p_star: float
    bracket: tuple[float, float]
    packing: Packing
    n_relaxations: int
    n_unconverged: int = 0
    kind: str = "bracketed"
    rho_vc_extrapolated: float | None = None
    rho_packing: float = math.nan
    stopped: str = ""
    jammed_trials: int = 0
    jammed_points: tuple[tuple[float, float], ...] = ()

    def as_dict(self) -> dict:
        return dict(rho_vc=self.rho_vc, z_c=self.z_c, z_c_no_rattlers=self.z_c_no_rattlers,
                    p_star=self.p_star, bracket=list(self.bracket), n_relaxations=self.n_relaxations,
                    n_unconverged=self.n_unconverged, kind=self.kind,
                    rho_vc_extrapolated=self.rho_vc_extrapolated, rho_packing=self.rho_packing,
                    bracket_width=float(self.bracket[1] - self.bracket[0]), stopped=self.stopped or None,
                    jammed_trials=self.jammed_trials)


#: Why a bisection of the jamming bracket stopped: its width reached the precision; a trial did not
#: reach equilibrium within its step limit (neither end may move to it); the trial budget
#: (``max_halvings``) was spent.
STOP_REASONS = ("converged_width", "trial_not_converged", "step_budget")


def extrapolate_contact_number(p_star, z, first: int = 3) -> float | None:
    """Z_C read at P* -> 0: the intercept of the least-squares line Z = Z_C + b sqrt(P*) through the
    ``first`` jammed states of lowest P* (dimensionless).

    Near jamming Z - Z_C grows as sqrt(Delta rho_V) (the square-root law the paper fits in Fig. 5) and,
    for linear springs, P* grows as Delta rho_V, so Z is linear in sqrt(P*) there. Only states with
    P* > ZERO_PRESSURE enter; None with fewer than two distinct pressures.

    >>> round(extrapolate_contact_number([1e-4, 4e-4, 9e-4], [3.81, 3.82, 3.83]), 6)
    3.8
    """
    ps, zz = np.asarray(p_star, float), np.asarray(z, float)
    keep = np.array([is_jammed(p) for p in ps], bool) if ps.size else np.zeros(0, bool)
    order = np.argsort(ps[keep], kind="stable")[:first]
    ps, zz = ps[keep][order], zz[keep][order]
    if np.unique(ps).size < 2:
        return None
    _, intercept = np.polyfit(np.sqrt(ps), zz, 1)
    return float(intercept)


def extrapolate_jamming(rho_v, p_star, first: int = 3) -> float | None:
    """rho_VC where the least-squares line through the ``first`` jammed states (lowest rho_V) reaches
    P* = 0.

    Near jamming linear springs give :math:`P^* = a\\,(\\rho_V - \\rho_{VC})` (P* is linear in the mean
    overlap, and <U> = K_U Delta rho_V, paper Fig. 4 / O'Hern et al. 2003); only states with
    P* > ZERO_PRESSURE enter, and only the first few, because the slope a grows as contacts are added
    (a line through states further up would land below rho_VC). Returns None with fewer than two
    distinct jammed densities or a slope <= 0.

    >>> round(extrapolate_jamming([0.841, 0.842, 0.843], [0.0, 4e-4, 8e-4]), 6)
    0.841
    """
    rho, ps = np.asarray(rho_v, float), np.asarray(p_star, float)
    keep = np.array([is_jammed(p) for p in ps], bool) if ps.size else np.zeros(0, bool)
    order = np.argsort(rho[keep], kind="stable")[:first]
    rho, ps = rho[keep][order], ps[keep][order]
    if np.unique(rho).size < 2:
        return None
    a, b = np.polyfit(rho, ps, 1)
    return float(-b / a) if a > 0 else None


class _Trials:
    """Relax trial states reached from a static packing by one change of container; count them."""

    def __init__(self, method: str, tol: float, kernel: str | None, rescale_positions: bool,
                 max_steps: int | None = None):
        self.kw = dict(method=method, tol=tol, kernel=kernel, on_limit="flag")
        if max_steps is not None:
            self.kw["max_steps"] = max_steps
        self.rescale = rescale_positions
        self.count = self.unconverged = 0
        self.converged = True  # of the last trial

    def __call__(self, start: Packing, rho: float) -> tuple[Packing, float]:
        """Relax ``start`` taken to density ``rho`` (compressed or, below it, decompressed); (packing, P*)."""
        ratio = formulas.stretch_ratio(start.rho_v, rho - start.rho_v)
        q, rep = relax(scale_container(start, ratio, rescale_positions=self.rescale), **self.kw)
        self.count += 1
        self.converged = rep.converged
        self.unconverged += not rep.converged
        return q, float(measure(q)["p_star"])


def trial_step_limit(n: int) -> int:
    """Step limit of one bisection trial: TRIAL_STEPS_N1000 * (N / 1000)^0.65 (never below it), the
    N-dependence of the steps per relaxation (RELAX_STEPS_EXPONENT, see jamkit/constants.py)."""
    return int(round(TRIAL_STEPS_N1000 * max(1.0, n / 1000) ** RELAX_STEPS_EXPONENT))


def _result(kind: str, rho_vc: float, bracket, q: Packing, jammed_points, trials: _Trials,
            stopped: str = "") -> JammingPoint:
    m = measure(q)
    rho_x = extrapolate_jamming(*zip(*jammed_points)) if jammed_points else None
    points = tuple((float(r), float(ps)) for r, ps in jammed_points)
    return JammingPoint(float(rho_vc), m["z"], m["z_no_rattlers"], m["p_star"], (float(bracket[0]), float(bracket[1])),
                        q, trials.count, trials.unconverged, kind, rho_x, q.rho_v, stopped,
                        max(0, len(points) - 1), points)


def refine_jamming(lower: Packing, upper_rho: float, upper: Packing, *, precision: float = JAMMING_PRECISION,
                   method: str = "fire", tol: float = DEFAULT_TOL, kernel: str | None = None,
                   rescale_positions: bool = False, max_halvings: int | None = JAMMING_MAX_HALVINGS,
                   trial_steps: int | None = None) -> JammingPoint:
    """Narrow a run's own jamming bracket by bisection; the 'bracketed' jamming point.

    ``lower`` is the run's last unjammed static state and ``upper`` (at ``upper_rho``) its first jammed
    one. Each trial takes the current lower packing, springs and all, to the midpoint by the protocol's
    own step (shrink the container, relax): a warm start one half-bracket away. A jammed midpoint
    becomes the upper end, an unjammed one the lower end (and the next start). The bisection stops when
    the bracket is at most ``precision`` wide, or after ``max_halvings`` trials (default
    JAMMING_MAX_HALVINGS = 4: a 16-fold narrower bracket, 3.1e-4 for a run step of 0.005; None: no
    cap), or at the first trial that does not reach equilibrium within ``trial_steps`` (default
    :func:`trial_step_limit`), whichever comes first; no walk. So the search costs a few relaxations
    like the run's own near jamming, not more (a frictional packing just below jamming can creep for
    10^5 steps). The bracket reached is reported; an unconverged trial is counted in ``n_unconverged``
    and not used. rho_VC is the final bracket's midpoint, so it lies inside the run's bracket and every
    jammed state of the run sits above it (Delta rho_V > 0), even with friction, where the path of a
    trial (one long step) can stay unjammed beyond the run's first jammed state: then the bracket only
    shrinks from below.
    """
    if not (math.isfinite(precision) and precision > 0):
        raise InputError(f"precision must be > 0, got {precision!r}.")
    if not upper_rho > lower.rho_v:
        raise InputError(f"the bracket's upper end rho_V = {upper_rho!r} must exceed its lower end "
                         f"{lower.rho_v:.6g}.")
    p_hi = float(measure(upper)["p_star"])
    if is_jammed(measure(lower)["p_star"]) or not is_jammed(p_hi):
        raise InputError("refine_jamming needs an unjammed lower state (P* = 0) and a jammed upper state "
                         "(P* > 0); pass the run's last unjammed and first jammed states.")
    if max_halvings is not None and not (isinstance(max_halvings, int) and max_halvings >= 0):
        raise InputError(f"max_halvings must be None or an integer >= 0, got {max_halvings!r}.")
    trial = _Trials(method, tol, kernel, rescale_positions,
                    trial_step_limit(lower.n) if trial_steps is None else trial_steps)
    lo_p, lo, hi_p, hi = lower, lower.rho_v, upper, float(upper_rho)
    jammed_points = [(hi, p_hi)]
    stopped = "converged_width"
    while hi - lo > precision:
        if max_halvings is not None and trial.count >= max_halvings:
            stopped = "step_budget"
            break
        mid = 0.5 * (lo + hi)
        q, ps = trial(lo_p, mid)
        if not trial.converged:
            stopped = "trial_not_converged"
            break  # not a static state: neither end may move to it
        if is_jammed(ps):
            hi, hi_p = mid, q
            jammed_points.append((mid, ps))
        else:
            lo, lo_p = mid, q
    return _result("bracketed", 0.5 * (lo + hi), (lo, hi), hi_p, jammed_points, trial, stopped)


def jam_at_pressure(packing: Packing, p_target: float = P_TARGET, *, within: float = P_TARGET_FACTOR,
                    d_rho: float = 0.002, rho_max: float = 1.2, method: str = "fire",
                    tol: float = DEFAULT_TOL, kernel: str | None = None, rescale_positions: bool = False,
                    max_trials: int = 60) -> JammingPoint:
    """The 'pressure-targeted' jamming packing: compress and decompress one configuration until its
    relaxed reduced pressure P* is within a factor ``within`` of ``p_target`` (O'Hern et al. 2003).

    Steps of ``d_rho`` (up from an unjammed start, down from a jammed one) first bracket the target
    window. Each later trial takes the *current* configuration (the last trial's, springs and all) to a
    new density: the secant root of P* = a (rho_V - rho_VC) through the last two jammed states inside the
    bracket (exact for linear springs while the contact network holds), else the regula-falsi point
    between the bracket's ends, else (outside the middle 98 % of the bracket, or after two trials that
    did not halve it) the midpoint. A bracket that closes on a pressure jump (two configurations: an
    unjammed one below and a jammed one far above the window, a hair apart) restarts the compression
    from the unjammed one in steps ten times smaller. Well posed for frictionless packings; with
    friction the answer depends on the path. Raises ConvergenceError after ``max_trials`` trials once
    the window is bracketed.

    >>> from jamkit.scenarios import loose
    >>> jp = jam_at_pressure(loose(40, seed=3, rho_v=0.45, boundary="periodic"), 1e-5, d_rho=0.02, kernel="numpy")
    >>> jp.kind, 0.5e-5 <= jp.p_star <= 2e-5
    ('pressure-targeted', True)
    """
    if not (math.isfinite(within) and within > 1):
        raise InputError(f"within must be a factor > 1, got {within!r}.")
    if not (math.isfinite(p_target) and p_target / within > ZERO_PRESSURE):
        raise InputError(f"the target pressure P* = {p_target!r} divided by within = {within:g} must exceed "
                         f"the zero-pressure threshold {ZERO_PRESSURE:g}, or unjammed states would pass.")
    if not (math.isfinite(d_rho) and d_rho > 0):
        raise InputError(f"the density increment d_rho must be > 0, got {d_rho!r}.")
    trial = _Trials(method, tol, kernel, rescale_positions)
    lo_win, hi_win = p_target / within, p_target * within
    cur, ps = trial(packing, packing.rho_v)
    below = above = None                      # (rho_V, P*, packing) of the bracket's ends
    history: list[tuple[float, float]] = []   # (rho_V, P*) of every trial, in order
    unjammed_rho = -math.inf

    def record(q: Packing, ps: float) -> bool:
        nonlocal below, above, unjammed_rho
        history.append((q.rho_v, ps))
        if not is_jammed(ps):
            unjammed_rho = max(unjammed_rho, q.rho_v)
        if ps < lo_win:
            below = (q.rho_v, ps, q)
        elif ps > hi_win:
            above = (q.rho_v, ps, q)
        else:
            return True
        return False

    def done(q: Packing) -> JammingPoint:
        # The extrapolation uses the final branch only (after the last restart at a pressure jump).
        jammed = [h for h in history[branch:] if is_jammed(h[1])]
        first_jammed = min(r for r, p in history if is_jammed(p))
        return _result("pressure-targeted", q.rho_v, (unjammed_rho, first_jammed), q, jammed, trial)

    if record(cur, ps):
        return done(cur)
    step, n_bracketed, last_width, stalled, branch = d_rho, 0, math.inf, 0, 0
    while True:
        if above is None or below is None:
            rho = cur.rho_v + step if above is None else cur.rho_v - step
            if rho > rho_max:
                raise InputError(f"the packing did not reach P* = {p_target:g} below rho_V = {rho_max}; raise rho_max.")
            if rho <= 0:
                raise InputError("decompression reached rho_V = 0 without unjamming; the packing is not valid.")
        else:
            lo, hi = below[0], above[0]
            width = hi - lo
            if width <= 1e-9 * hi:
                # A pressure jump: restart from the state below, in finer steps, on its own branch.
                cur, above, step, branch = below[2], None, step / 10, len(history)
                continue
            if n_bracketed >= max_trials:
                break
            n_bracketed += 1
            stalled = stalled + 1 if width > 0.5 * last_width else 0
            last_width = min(last_width, width)
            inside = [h for h in history if lo <= h[0] <= hi and is_jammed(h[1])][-2:]
            if len(inside) == 2 and inside[0][0] != inside[1][0]:
                (r0, p0), (r1, p1) = inside
                rho = r1 + (p_target - p1) * (r1 - r0) / (p1 - p0)
            else:
                rho = lo + width * (p_target - below[1]) / (above[1] - below[1])
            if stalled >= 2 or not (lo + 0.01 * width < rho < hi - 0.01 * width):
                rho, stalled = 0.5 * (lo + hi), 0
        cur, ps = trial(cur, rho)
        if record(cur, ps):
            return done(cur)
    raise ConvergenceError(
        f"no relaxed state with P* within a factor {within:g} of {p_target:g} after {trial.count} trials "
        f"(bracket rho_V = {below[0]:.12g} .. {above[0]:.12g}, P* = {below[1]:.3g} .. {above[1]:.3g}); "
        "widen the window (within) or raise max_trials.")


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
