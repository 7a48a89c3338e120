"""The jamming point: the search inside a run's own bracket (:func:`refine_jamming`), the
pressure-targeted packing (:func:`jam_at_pressure`), the extrapolations of P* and Z to P* = 0, and the
kinds of jamming point (:class:`JammingKind`). See :mod:`jamkit.protocols` for why each exists.

"Zero pressure" means P* <= ZERO_PRESSURE = 1e-8 (see :mod:`jamkit.constants` for why that number).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum

import numpy as np

from .. import formulas
from ..constants import DEFAULT_TOL, JAMMING_PRECISION, RELAX_STEPS_EXPONENT, ZERO_PRESSURE
from ..errors import ConvergenceError, InputError
from ..measure import is_jammed, measure
from ..packing import Packing
from ..relax import relax
from .steps import scale_container

__all__ = ["JammingKind", "JammingPoint", "STOP_REASONS", "refine_jamming", "jam_at_pressure",
           "extrapolate_jamming", "extrapolate_contact_number", "trial_step_limit", "P_TARGET", "P_TARGET_FACTOR",
           "JAMMING_MAX_HALVINGS", "TRIAL_STEPS_N1000"]


#: Target pressure of a pressure-targeted jamming packing, P* = P / K_n (O'Hern, Silbert, Liu, Nagel,
#: PRE 68, 011306 (2003), compress and decompress until the pressure is 1e-7 in units of the spring
#: constant). It sits a decade above ZERO_PRESSURE = 1e-8, so every state in the target window counts
#: as jammed, and three decades below the first jammed states of a run with d rho_V ~ 1e-3.
P_TARGET = 1e-7
#: A pressure-targeted packing is accepted when P_TARGET / f <= P* <= f P_TARGET with this f: for
#: linear springs P* = a (rho_V - rho_VC), so the packing's excess density is known to the same factor.
P_TARGET_FACTOR = 2.0
#: A run's bracketed jamming search halves the run's own bracket (one step d_rho) at most this often,
#: 16-fold: the trials just around jamming are the costliest relaxations of a run (10-30k steps each at
#: N = 1000-2000), so four of them cost about what the compression's own approach to jamming costs.
JAMMING_MAX_HALVINGS = 4
#: Step limit of one bisection trial at N = 1000: about twice the costliest state of a recorded
#: N = 1000 compression (29k steps at mu = 10, 0.70 -> 0.90); scaled with N by trial_step_limit.
TRIAL_STEPS_N1000 = 60_000




class JammingKind(str, Enum):
    """Which jamming point a search or a run found (the value is the name run.json records).

    * ``BRACKETED``: a search's bisection inside a bracket (:func:`refine_jamming`), or, for a run with
      the refinement switched off, the midpoint of the run's own bracket;
    * ``REFINED``: a run's own bracket bisected (a BRACKETED search started from the stored lower state);
    * ``AT_OR_BELOW_START``: the start state is already jammed; rho_VC is only bounded above;
    * ``AFFINE_START``: the affine protocols start at a jamming packing found beforehand;
    * ``PRESSURE_TARGETED``: the packing at P* within a factor P_TARGET_FACTOR of P_TARGET
      (:func:`jam_at_pressure`), a log-steps run's start;
    * ``GIVEN_START``: a log-steps run's ``--from`` packing, taken as its jamming packing.
    """

    BRACKETED = "bracketed"
    REFINED = "refined"
    AT_OR_BELOW_START = "at_or_below_start"
    AFFINE_START = "affine_start"
    PRESSURE_TARGETED = "pressure-targeted"
    GIVEN_START = "given_start"


@dataclass(frozen=True)
class JammingPoint:
    """The jamming point of a compression, and which kind it is.

    ``kind`` BRACKETED: rho_VC is the midpoint of ``bracket`` = (last unjammed, first jammed) rho_V,
    narrowed by bisection inside the run's own bracket, so rho_VC = mid +- half the width; ``packing`` is
    the first jammed packing found, at ``rho_packing`` (> rho_VC). ``kind`` PRESSURE_TARGETED: the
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
    kind: JammingKind = JammingKind.BRACKETED
    rho_vc_extrapolated: float | None = None
    rho_packing: float = math.nan
    stopped: str = ""
    jammed_trials: int = 0
    jammed_points: tuple[tuple[float, float], ...] = ()

    def __post_init__(self) -> None:
        object.__setattr__(self, "kind", JammingKind(self.kind))  # a name is taken as its kind

    def as_dict(self) -> dict:
        """The point as run.json records it (floats, lists, the kind's name)."""
        return dict(rho_vc=self.rho_vc, z_c=self.z_c, z_c_no_rattlers=self.z_c_no_rattlers,
                    p_star=self.p_star, bracket=list(self.bracket), n_relaxations=self.n_relaxations,
                    n_unconverged=self.n_unconverged, kind=self.kind.value,
                    rho_vc_extrapolated=self.rho_vc_extrapolated, rho_packing=self.rho_packing,
                    bracket_width=float(self.bracket[1] - self.bracket[0]), stopped=self.stopped or None,
                    jammed_trials=self.jammed_trials)


#: Why a bisection of the jamming bracket stopped: its width reached the precision; a trial did not
#: reach equilibrium within its step limit (neither end may move to it); the trial budget
#: (``max_halvings``) was spent.
STOP_REASONS = ("converged_width", "trial_not_converged", "step_budget")


def _lowest_jammed(key, p_star, other, first: int) -> tuple[np.ndarray, np.ndarray]:
    """``key`` and ``other`` at the ``first`` jammed points (P* > ZERO_PRESSURE) of lowest ``key``
    (a stable sort), as float arrays."""
    key, ps, other = (np.asarray(v, float) for v in (key, p_star, other))
    keep = np.array([is_jammed(p) for p in ps], bool) if ps.size else np.zeros(0, bool)
    order = np.argsort(key[keep], kind="stable")[:first]
    return key[keep][order], other[keep][order]


def extrapolate_contact_number(p_star, z, first: int = 3) -> float | None:
    """Z_C read at P* -> 0: the intercept of the least-squares line Z = Z_C + b sqrt(P*) through the
    ``first`` jammed states of lowest P* (dimensionless).

    Near jamming Z - Z_C grows as sqrt(Delta rho_V) (the square-root law the paper fits in Fig. 5) and,
    for linear springs, P* grows as Delta rho_V, so Z is linear in sqrt(P*) there. Only states with
    P* > ZERO_PRESSURE enter; None with fewer than two distinct pressures.

    >>> round(extrapolate_contact_number([1e-4, 4e-4, 9e-4], [3.81, 3.82, 3.83]), 6)
    3.8
    """
    ps, zz = _lowest_jammed(p_star, p_star, z, first)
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
    rho, ps = _lowest_jammed(rho_v, p_star, p_star, first)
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


def _result(kind: JammingKind, rho_vc: float, bracket, q: Packing, jammed_points, trials: _Trials,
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
    return _result(JammingKind.BRACKETED, 0.5 * (lo + hi), (lo, hi), hi_p, jammed_points, trial, stopped)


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
    >>> jp.kind.value, 0.5e-5 <= jp.p_star <= 2e-5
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
        return _result(JammingKind.PRESSURE_TARGETED, q.rho_v, (unjammed_rho, first_jammed), q, jammed, trial)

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


