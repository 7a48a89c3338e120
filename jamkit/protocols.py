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
* **Jamming point**: bracket rho_VC between the last zero-pressure state and the first finite-pressure
  one, then bisect by recompressing from the saved lower state. "Zero pressure" means
  P* <= ZERO_PRESSURE = 1e-8 (see :mod:`jamkit.constants` for why that number).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace
from typing import Iterator

import numpy as np

from . import formulas
from .boundary import PeriodicBox
from .constants import DEFAULT_TOL
from .errors import InputError
from .measure import Contacts, contacts, contact_statistics, is_jammed, measure
from .packing import Packing
from .relax import RelaxReport, relax

__all__ = ["compress", "CompressionState", "find_jamming_point", "JammingPoint", "PROTOCOLS", "shrink"]

PROTOCOLS = ("nonaffine", "affine", "affine-fixed")

#: The time step is checked against 2/omega_max at the first relaxation of a compression and again each
#: time rho_V has grown by this much: omega_max grows only with the contact network (about as sqrt(Z)),
#: and the run-time blow-up guard covers the states in between. Checking every state would cost an
#: eigenvalue solve per state (~50 ms at N = 2000, a quarter of a frictional run).
DT_CHECK_EVERY_RHO = 0.05


@dataclass(frozen=True)
class CompressionState:
    """One recorded state of a compression: its index, density, packing (static for 'nonaffine'),
    the measurements (:func:`jamkit.measure` keys plus ``d2u_over_r2``), the relaxation report (None for
    the affine protocols), the increment d rho_V that led to it, and its wall time in seconds."""

    index: int
    rho_v: float
    packing: Packing
    measures: dict
    relax_report: RelaxReport | None
    d_rho: float
    wall_seconds: float


def shrink(p: Packing, factor: float, rescale_positions: bool = False) -> Packing:
    """Shrink the boundary by ``factor`` (< 1); positions are kept, or rescaled with it (always in a
    periodic box, whose positions live in the box)."""
    if rescale_positions or isinstance(p.boundary, PeriodicBox):
        return p.replace(positions=p.positions * factor, boundary=p.boundary.scaled(factor))
    return p.replace(boundary=p.boundary.scaled(factor))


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


def compress(
    packing: Packing,
    rho_end: float,
    d_rho: float = 0.005,
    *,
    protocol: str = "nonaffine",
    adaptive: bool = False,
    rescale_positions: bool = False,
    method: str = "fire",
    tol: float = DEFAULT_TOL,
    kernel: str | None = None,
    start_index: int = 0,
    rho_first_jammed: float | None = None,
    relax_start: bool = True,
) -> Iterator[CompressionState]:
    """Compress ``packing`` from its rho_V to ``rho_end`` in steps of ``d_rho``; yield each state.

    The first state yielded is the start itself (relaxed when ``relax_start`` and the protocol is
    'nonaffine'); the last has rho_V = rho_end (the final step is shortened to land on it). With
    ``adaptive`` the increments follow :func:`_next_increment`; a coarse step that lands in a jammed
    state from an unjammed one is retried in steps of d_rho / 10 from the last unjammed state, so the
    approach to jamming is resolved finely. ``start_index`` and ``rho_first_jammed`` let a resumed run
    continue its numbering and its adaptive schedule.

    >>> import jamkit
    >>> from jamkit.scenarios import loose
    >>> states = list(compress(loose(30, seed=1), 0.45, 0.025, kernel="numpy"))
    >>> [round(s.rho_v, 3) for s in states]
    [0.4, 0.425, 0.45]
    """
    _check(packing, rho_end, d_rho, protocol)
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
    yield CompressionState(start_index, p.rho_v, p, m, report, 0.0, time.perf_counter() - t)
    index = start_index
    eps = 1e-12 * rho_end
    rho_checked = -math.inf
    while p.rho_v < rho_end - eps:
        rho = p.rho_v
        step = min(_next_increment(rho, d_rho, adaptive, rho_first_jammed), rho_end - rho)
        t = time.perf_counter()
        if protocol == "nonaffine":
            check = rho + step >= rho_checked + DT_CHECK_EVERY_RHO
            rho_checked = rho + step if check else rho_checked
            q, report = relax(shrink(p, formulas.stretch_ratio(rho, step), rescale_positions),
                              method=method, tol=tol, kernel=kernel, check_dt=check, on_limit="flag")
            m = meas(q)
            if adaptive and rho_first_jammed is None and is_jammed(m["p_star"]) and step > d_rho / 10 * 1.000001:
                # Overshot into jamming with a coarse step: redo the approach finely from p.
                fine = compress(p, rho + step, d_rho / 10, protocol=protocol, method=method, tol=tol,
                                kernel=kernel, start_index=index, relax_start=False)
                next(fine)  # p itself, already yielded
                for st in fine:
                    index = st.index
                    p = st.packing
                    if rho_first_jammed is None and is_jammed(st.measures["p_star"]):
                        rho_first_jammed = st.rho_v
                    yield st
                continue
        else:
            q, report = shrink(p, formulas.stretch_ratio(rho, step), rescale_positions=True), None
            m = meas(q)
        index += 1
        if rho_first_jammed is None and is_jammed(m["p_star"]):
            rho_first_jammed = q.rho_v
        p = q
        yield CompressionState(index, q.rho_v, q, m, report, step, time.perf_counter() - t)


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
    """The jamming point of a compression: rho_VC within ``precision`` (the first jammed density found,
    ``bracket`` = (last unjammed, first jammed) rho_V), Z_C with and without rattlers, P* there, the
    packing at jamming, and how many trial relaxations it took (and how many hit their step limit)."""

    rho_vc: float
    z_c: float
    z_c_no_rattlers: float
    p_star: float
    bracket: tuple[float, float]
    packing: Packing
    n_relaxations: int
    n_unconverged: int = 0

    def as_dict(self) -> dict:
        return dict(rho_vc=self.rho_vc, z_c=self.z_c, z_c_no_rattlers=self.z_c_no_rattlers,
                    p_star=self.p_star, bracket=list(self.bracket), n_relaxations=self.n_relaxations,
                    n_unconverged=self.n_unconverged)


def refine_jamming(lower: Packing, upper_rho: float, upper: Packing, *, precision: float = 1e-4,
                   method: str = "fire", tol: float = DEFAULT_TOL, kernel: str | None = None,
                   rescale_positions: bool = False, max_walk: int = 200) -> JammingPoint:
    """Bisect between a static unjammed packing ``lower`` and a jammed one ``upper`` at ``upper_rho``.

    Each trial recompresses the current lower packing (shrinking its container, as the protocol does)
    to the midpoint and relaxes it; a jammed midpoint becomes the new upper end, an unjammed one the new
    lower start. Stops when the bracket is narrower than ``precision`` (in rho_V).

    The packing reported at jamming must itself come from the fine path: after the bisection the walk
    goes on from the last unjammed trial in steps of at most ``precision`` until it jams (at most
    ``max_walk`` steps). Frictionless packings jam at the first of them; frictional ones are path
    dependent, and a finer path can stay unjammed past the coarse upper end. A trial that hits the
    relaxation step limit is classified by its pressure and counted in ``n_unconverged``.
    """
    if not precision > 0:
        raise InputError(f"precision must be > 0, got {precision!r}.")
    lo_p, hi_p = lower, None
    lo, hi = lower.rho_v, upper_rho
    count = unconverged = 0

    def trial(start: Packing, rho0: float, rho1: float) -> tuple[Packing, bool]:
        nonlocal count, unconverged
        q, rep = relax(shrink(start, formulas.stretch_ratio(rho0, rho1 - rho0), rescale_positions),
                       method=method, tol=tol, kernel=kernel, on_limit="flag")
        count += 1
        unconverged += not rep.converged
        return q, is_jammed(measure(q)["p_star"])

    while hi - lo > precision:
        mid = 0.5 * (lo + hi)
        q, jammed = trial(lo_p, lo, mid)
        if jammed:
            hi, hi_p = mid, q
        else:
            lo, lo_p = mid, q
    # The jammed end may have been reached by a long step from an older lower end; the packing at
    # jamming is the one reached from the final lower end by steps of at most `precision`.
    for _ in range(max_walk):
        step = min(precision, hi - lo) if hi - lo > 0 else precision
        q, jammed = trial(lo_p, lo, lo + step)
        if jammed:
            hi, hi_p = lo + step, q
            break
        lo, lo_p = lo + step, q
    else:
        hi_p = hi_p or upper  # the fine path did not jam within max_walk steps: keep the bisection's end
    m = measure(hi_p)
    return JammingPoint(hi_p.rho_v, m["z"], m["z_no_rattlers"], m["p_star"], (lo, hi), hi_p, count, unconverged)


def find_jamming_point(packing: Packing, *, d_rho: float = 0.002, precision: float = 1e-4,
                       rho_max: float = 1.2, method: str = "fire", tol: float = DEFAULT_TOL,
                       kernel: str | None = None) -> JammingPoint:
    """Compress ``packing`` non-affinely in steps of ``d_rho`` until it jams, then bisect to ``precision``.

    >>> from jamkit.scenarios import loose
    >>> jp = find_jamming_point(loose(40, seed=3, rho_v=0.45), d_rho=0.02, precision=0.005, kernel="numpy")
    >>> 0.6 < jp.rho_vc < 0.95 and jp.bracket[1] - jp.bracket[0] <= 0.005
    True
    """
    prev = None
    for st in compress(packing, rho_max, d_rho, method=method, tol=tol, kernel=kernel):
        if is_jammed(st.measures["p_star"]):
            if prev is None:
                raise InputError("the start packing is already jammed (P* > 0); start from a looser packing.")
            return refine_jamming(prev.packing, st.rho_v, st.packing, precision=precision, method=method,
                                  tol=tol, kernel=kernel)
        prev = st
    raise InputError(f"the packing did not jam below rho_V = {rho_max}; raise rho_max.")
