"""One compression step and what is measured after it: the container change, the density grids, the
state record (:class:`CompressionState`) and its flags. No relaxation loop here; the protocols
(:mod:`jamkit.protocols.base`) compose these."""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, replace

import numpy as np

from ..errors import InputError
from ..measure import Contacts, contact_statistics, contacts, is_jammed, measure
from ..packing import Packing
from ..relax import RelaxReport

__all__ = ["CompressionState", "PressureDropWarning", "scale_container", "squeeze_to", "log_densities",
           "LOG_STEP_START", "MAX_RUN_STATES", "DT_CHECK_EVERY_RHO", "state_measures", "fixed_contacts_measures",
           "adaptive_increment", "step_flag"]

#: The time step is checked against 2/omega_max at the first relaxation of a compression and again each
#: time rho_V has grown by this much: omega_max grows only with the contact network (about as sqrt(Z)),
#: and the run-time blow-up guard covers the states in between. Checking every state would cost an
#: eigenvalue solve per state (~50 ms at N = 2000, a quarter of a frictional run).
DT_CHECK_EVERY_RHO = 0.05
#: First excess density Delta rho_V of log-spaced steps above a jamming packing (O'Hern et al. 2003
#: study Delta phi from ~1e-6 up); a pressure-targeted packing sits at Delta rho_V ~ P_TARGET / a ~ 3e-7.
LOG_STEP_START = 1e-6
#: The most states one compression may make: each state is a relaxation, a row and a packing file, so
#: more (days of relaxations, a states.csv of megabytes) is a mistyped option (log_steps = 1e9 used to ask
#: for a 33.9 GiB density grid before the first state). RunParams checks a run against it before it
#: starts (jamkit.runs.MAX_RUN_STATES), :func:`log_densities` when called directly.
MAX_RUN_STATES = 100_000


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


class PressureDropWarning(UserWarning):
    """A compression step's relaxation did not converge (after one retry), so its pressure, lower or not
    than the state before, may be an artefact: the state is recorded, flagged (CompressionState.flag)
    and announced, never silent."""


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


def log_densities(rho_from: float, rho_end: float, per_decade: int, rho_jamming: float,
                  start: float = LOG_STEP_START) -> np.ndarray:
    """The target densities of log-spaced steps: rho_J + start * 10^(k / per_decade), k = 0, 1, ...,
    those above ``rho_from`` and below ``rho_end``, then ``rho_end`` itself (units of rho_V).

    A grid of more than :data:`MAX_RUN_STATES` points is refused (the bound a run is held to).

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
    decades = math.log10((rho_end - rho_jamming) / start)
    count = math.ceil(per_decade * decades)
    if count > MAX_RUN_STATES:
        raise InputError(f"log_steps = {per_decade} states per decade over {decades:.1f} decades of Delta rho_V "
                         f"would make about {count:.3g} states, more than the {MAX_RUN_STATES} a run may hold "
                         f"(each is a relaxation and a packing file); use at most "
                         f"{int(MAX_RUN_STATES / max(decades, 1.0))} per decade.")
    k = np.arange(count)
    grid = rho_jamming + start * 10.0 ** (k / per_decade)
    eps = 1e-12 * rho_end
    grid = grid[(grid > rho_from + eps) & (grid < rho_end - eps)]
    return np.append(grid, rho_end)


def state_measures(p: Packing, c: Contacts | None = None, static: bool = True) -> dict:
    """:func:`jamkit.measure.measure` plus d2u_over_r2. States that are not in force balance (the affine
    protocols, ``static=False``) get P* from the stress tensor (exact form of Eq. 10, wall included): the
    wall force alone is not their pressure."""
    c = contacts(p) if c is None else c
    m = measure(p, c=c)
    m["d2u_over_r2"] = contact_statistics(p, c)["d2u_over_r2"]
    if not static:
        m["p_star"] = m["p_stress"] / p.law.kn
    return m


def fixed_contacts_measures(p0: Packing):
    """The measure of 'affine-fixed' states: :func:`state_measures` (not static) counting only the
    contacts of ``p0``, the start (new geometric overlaps are ignored)."""
    c0 = contacts(p0)
    keep = (c0.pairs[:, 0] * p0.n + c0.pairs[:, 1], c0.wall_index)
    return lambda q: state_measures(q, _restrict(contacts(q), keep, q.n), static=False)


def _restrict(c: Contacts, keep: tuple[np.ndarray, np.ndarray], n: int) -> Contacts:
    """Only the contacts whose keys (i * n + j; wall disk indices) are in ``keep``."""
    keys, wall = keep
    mask = np.isin(c.pairs[:, 0] * n + c.pairs[:, 1], keys)
    wmask = np.isin(c.wall_index, wall)
    return replace(
        c, pairs=c.pairs[mask], u=c.u[mask], normal=c.normal[mask], branch=c.branch[mask], D=c.D[mask],
        fn=c.fn[mask], ft=c.ft[mask], wall_index=c.wall_index[wmask], wall_u=c.wall_u[wmask],
        wall_normal=c.wall_normal[wmask], wall_fn=c.wall_fn[wmask], wall_ft=c.wall_ft[wmask],
    )


def adaptive_increment(rho: float, d_rho: float, rho_first_jammed: float | None) -> float:
    """The adaptive rule: coarse (4 d_rho) below jamming; after the first jammed state, steps grow with
    the distance from it, d = clip(Δrho / 2, d_rho / 10, 4 d_rho) (units of rho_V)."""
    if rho_first_jammed is None:
        return 4.0 * d_rho
    return float(np.clip(0.5 * (rho - rho_first_jammed), 0.1 * d_rho, 4.0 * d_rho))


def step_flag(report: RelaxReport | None, before: dict | None, m: dict, index: int) -> str:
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
