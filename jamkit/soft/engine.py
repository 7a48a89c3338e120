"""One ``Space.step(dt)`` of the teaching Space's soft contacts: substeps, candidate lists, contact records.

:func:`advance` takes the scene as arrays (:class:`Scene`), chooses nothing (the Space has chosen
omega_c and the substep by :mod:`jamkit.soft.rule`), runs the substeps with the compiled kernel
(:mod:`jamkit.soft.kernel`, candidate lists rebuilt when a disk has moved half the skin) or the NumPy
reference (:mod:`jamkit.soft.reference`, every pair), and returns what the contacts did over the step:
for every contact that touched at some substep, its impulse on the second body, its last normal and
overlap, and whether it still touches at the end (:class:`StepContacts`). Units: the scene's own.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np
from scipy.spatial import cKDTree

from .reference import capsule_offsets, capsule_points, reference_forces
from .rule import damping_ratio_for_elasticity

__all__ = ["Scene", "StepContacts", "advance", "pair_damping"]


@dataclass
class Scene:
    """The arrays one step reads and moves (disks in place; shapes are the static and kinematic ones).

    Disks (N): ``x``, ``v`` (N, 2), ``w``, ``th``, ``r``, ``inv_m``, ``inv_i``, ``e`` (elasticity),
    ``mu`` (friction), ``sensor`` (bool). Shapes (S): body-frame endpoints ``la``, ``lb`` (S, 2), ``rad``,
    ``se``, ``smu``, ``ssensor``, their bodies' centre ``sc`` (S, 2), angle ``sphi``, velocity ``sv``
    (S, 2) and spin ``sw``. Container: ``wall`` = (R, elasticity, friction) with R = inf for none;
    ``period`` the periodic side (0 for none); a fourth entry True in ``wall`` makes it a sensor;
    ``v_push``: the speed at which placed contacts separate at most (jamkit.soft.kernel)."""

    x: np.ndarray
    v: np.ndarray
    w: np.ndarray
    th: np.ndarray
    r: np.ndarray
    inv_m: np.ndarray
    inv_i: np.ndarray
    e: np.ndarray
    mu: np.ndarray
    sensor: np.ndarray
    la: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    lb: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    rad: np.ndarray = field(default_factory=lambda: np.zeros(0))
    se: np.ndarray = field(default_factory=lambda: np.zeros(0))
    smu: np.ndarray = field(default_factory=lambda: np.zeros(0))
    ssensor: np.ndarray = field(default_factory=lambda: np.zeros(0, bool))
    sc: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    sphi: np.ndarray = field(default_factory=lambda: np.zeros(0))
    sv: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    sw: np.ndarray = field(default_factory=lambda: np.zeros(0))
    wall: tuple = (np.inf, 0.0, 0.0)
    period: float = 0.0
    v_push: float = np.inf

    @property
    def kinematic_speed(self) -> float:
        """The fastest point of any shape (|v| + |w| times its farthest endpoint), scene units."""
        if not self.rad.size:
            return 0.0
        arm = np.maximum(np.hypot(*self.la.T), np.hypot(*self.lb.T)) + self.rad
        return float(np.max(np.hypot(*self.sv.T) + np.abs(self.sw) * arm))


@dataclass
class StepContacts:
    """What the contacts did during one step. Keys: ``('pair', i, j)`` (i < j, disk indices),
    ``('shape', i, s)`` and ``('wall', i)``; ``touched`` maps each key that overlapped at some substep to
    (impulse on the second body (2,), last normal (2,) towards the second body... of the disk for
    shapes and the wall, last overlap u); ``touching`` is the set of keys overlapping at the end;
    ``placed`` the keys still flagged as placed (bodies put into each other, not yet apart)."""

    touched: dict
    touching: set
    placed: set = field(default_factory=set)


@lru_cache(maxsize=4096)
def _zeta(e: float) -> float:
    return damping_ratio_for_elasticity(e)


def pair_damping(e_product: np.ndarray) -> np.ndarray:
    """Damping ratios zeta for an array of pair elasticities (e_a e_b), one bisection per distinct value."""
    flat = np.asarray(e_product, float).ravel()
    values, inverse = np.unique(flat, return_inverse=True)
    return np.array([_zeta(float(x)) for x in values])[inverse].reshape(np.shape(e_product))


def _candidates(sc: Scene, skin: float, disabled: frozenset):
    """Candidate disk pairs (M, 2) and disk-shape pairs (K, 2) within ``skin`` of touching, with their
    materials (zeta, mu, on)."""
    n = sc.x.shape[0]
    if n > 1:
        if sc.period > 0:
            tree = cKDTree(np.mod(sc.x, sc.period), boxsize=sc.period)
        else:
            tree = cKDTree(sc.x)
        pairs = tree.query_pairs(2.0 * float(sc.r.max()) + skin, output_type="ndarray").astype(np.int64)
        if pairs.size:
            pairs.sort(axis=1)
            d = sc.x[pairs[:, 1]] - sc.x[pairs[:, 0]]
            if sc.period > 0:
                d -= sc.period * np.rint(d / sc.period)
            near = np.hypot(d[:, 0], d[:, 1]) < sc.r[pairs[:, 0]] + sc.r[pairs[:, 1]] + skin
            pairs = pairs[near]
            pairs = pairs[np.lexsort((pairs[:, 1], pairs[:, 0]))]
        pairs = pairs.reshape(-1, 2)
    else:
        pairs = np.zeros((0, 2), np.int64)
    i, j = pairs[:, 0], pairs[:, 1]
    pz = pair_damping(sc.e[i] * sc.e[j])
    pmu = sc.mu[i] * sc.mu[j]
    pon = (~(sc.sensor[i] | sc.sensor[j])).astype(float)
    s_count = sc.rad.shape[0]
    if s_count and n:
        a, b, _ = capsule_points(0.0, sc.la, sc.lb, sc.sc, sc.sphi, sc.sv, sc.sw)
        ii, ss = (g.ravel() for g in np.meshgrid(np.arange(n), np.arange(s_count), indexing="ij"))
        d = capsule_offsets(sc.x[ii], a[ss], b[ss])
        near = np.hypot(d[:, 0], d[:, 1]) < sc.r[ii] + sc.rad[ss] + skin
        spairs = np.column_stack((ii[near], ss[near])).astype(np.int64)
    else:
        spairs = np.zeros((0, 2), np.int64)
    di, ss = spairs[:, 0], spairs[:, 1]
    sz = pair_damping(sc.e[di] * sc.se[ss])
    smu = sc.mu[di] * sc.smu[ss]
    son = (~(sc.sensor[di] | sc.ssensor[ss])).astype(float)
    if disabled:
        pon = np.array([0.0 if ("pair", a_, b_) in disabled else o for (a_, b_), o in zip(pairs.tolist(), pon)])
        son = np.array([0.0 if ("shape", a_, b_) in disabled else o for (a_, b_), o in zip(spairs.tolist(), son)])
    return pairs, pz, pmu, pon, spairs, sz, smu, son


def _wall_args(sc: Scene, disabled: frozenset):
    """The container for the kernels: (R, zeta, mu) and the switch per disk (N,)."""
    R, e, mu = sc.wall[:3]
    won = (~sc.sensor).astype(float) if not (len(sc.wall) > 3 and sc.wall[3]) else np.zeros(sc.x.shape[0])
    for key in disabled:
        if key[0] == "wall":
            won[key[1]] = 0.0
    return np.array([R, pair_damping(np.array([e]))[0] if np.isfinite(R) else 0.0, mu]), won


def advance(sc: Scene, n_steps: int, h: float, omega: float, gravity, keep: float, *, kernel: str = "numba",
            skin: float | None = None, disabled: frozenset = frozenset(), open_keys=None,
            placed: frozenset = frozenset()) -> StepContacts:
    """Run ``n_steps`` substeps of length ``h`` on ``sc`` in place (disks and the shapes' bodies move).

    ``omega`` is omega_c, ``gravity`` (gx, gy), ``keep`` the velocity factor applied before and after
    each substep (damping^(h/2)); ``disabled`` holds contact keys whose forces are switched off for this
    step (a pre_solve that declined). ``skin`` (default half the smallest radius, or four substeps' moves of
    the fastest point if that is more) pads the candidate lists. A contact overlapping at the start that
    is not in ``open_keys`` (the contacts touching at the end of the previous step; None: every one
    present is new), or that is in ``placed``, was *placed*: it separates at ``sc.v_push`` at most.
    Returns the :class:`StepContacts` of the step.
    """
    if skin is None:  # half the smallest radius, and at least four substeps' moves of the fastest point
        fastest = float(np.hypot(sc.v[:, 0], sc.v[:, 1]).max()) if sc.r.size else 0.0
        skin = max(0.5 * float(sc.r.min()) if sc.r.size else 1.0, 4.0 * h * (fastest + sc.kinematic_speed))
    touched: dict = {}
    touching: set = set()
    if sc.x.shape[0] == 0:
        _move_shapes(sc, n_steps * h)
        return StepContacts(touched, touching)
    open_keys = frozenset() if open_keys is None else frozenset(open_keys)
    if kernel == "numpy":
        return _advance_reference(sc, n_steps, h, omega, gravity, keep, disabled, open_keys, placed)
    from .kernel import run_segment

    wall, won = _wall_args(sc, disabled)
    done = 0
    F, T = np.zeros_like(sc.x), np.zeros(sc.x.shape[0])
    flagged: set | None = None  # the placed contacts, carried from segment to segment
    while done < n_steps:
        pairs, pz, pmu, pon, spairs, sz, smu, son = _candidates(sc, skin, disabled)
        m, k, n = pairs.shape[0], spairs.shape[0], sc.x.shape[0]
        keys = ([("pair", a, b) for a, b in pairs.tolist()], [("shape", a, b) for a, b in spairs.tolist()],
                [("wall", i) for i in range(n)])
        if flagged is None:  # the step's start: overlapping and new, or placed before
            now = {key for key, u in _final_overlaps(sc, pairs, spairs).items() if u > 0}
            flagged = {key for key in now if key not in open_keys or key in placed}
        pdeep, sdeep, wdeep = (np.array([1.0 if key in flagged else 0.0 for key in ks]) for ks in keys)
        ptouch, stouch, wtouch = np.zeros(m, bool), np.zeros(k, bool), np.zeros(n, bool)
        pimp, simp, wimp = np.zeros((m, 2)), np.zeros((k, 2)), np.zeros((n, 2))
        plast, slast, wlast = np.zeros((m, 3)), np.zeros((k, 3)), np.zeros((n, 3))
        ctl = np.array([omega, gravity[0], gravity[1], keep, h, (0.5 * skin) ** 2, sc.kinematic_speed, sc.v_push])
        got = run_segment(n_steps - done, sc.x, sc.v, sc.w, sc.th, sc.r, sc.inv_m, sc.inv_i, pairs, pz, pmu, pon,
                          sc.la, sc.lb, sc.rad, sc.sc, sc.sphi, sc.sv, sc.sw, spairs, sz, smu, son, wall, won,
                          float(sc.period), ctl, pdeep, sdeep, wdeep, F, T, done == 0,
                          ptouch, pimp, plast, stouch, simp, slast, wtouch, wimp, wlast)
        done += got
        _move_shapes(sc, got * h)
        flagged = {key for ks, fl in zip(keys, (pdeep, sdeep, wdeep)) for key, f in zip(ks, fl) if f > 0}
        for keys, hit, imp, last in ((map(tuple, pairs.tolist()), ptouch, pimp, plast),
                                     (map(tuple, spairs.tolist()), stouch, simp, slast),
                                     (((i,) for i in range(n)), wtouch, wimp, wlast)):
            kind = "pair" if hit is ptouch else "shape" if hit is stouch else "wall"
            for key, t_, im, la_ in zip(keys, hit, imp, last):
                if t_:
                    _record(touched, (kind, *key), im, la_)
        if done >= n_steps:
            touching = {key for key, u in _final_overlaps(sc, pairs, spairs).items() if u > 0}
    return StepContacts(touched, touching, flagged & touching)


def _record(touched: dict, key: tuple, imp, last) -> None:
    if key in touched:
        old = touched[key]
        touched[key] = (old[0] + imp, np.array(last[:2]), float(last[2]))
    else:
        touched[key] = (np.array(imp, float), np.array(last[:2]), float(last[2]))


def _move_shapes(sc: Scene, t: float) -> None:
    """Advance the shapes' bodies by their velocities over time t (kinematic motion)."""
    if sc.rad.size:
        sc.sc += sc.sv * t
        sc.sphi += sc.sw * t


def _materials(sc: Scene, disabled: frozenset):
    """The all-pairs material matrices of the reference: zeta, mu and on for disk pairs (N, N) and
    disk-shape pairs (N, S), and the wall's (R, zeta, mu, on)."""
    n, s_count = sc.x.shape[0], sc.rad.shape[0]
    p_on = ~(sc.sensor[:, None] | sc.sensor[None, :])
    s_on = ~(sc.sensor[:, None] | sc.ssensor[None, :])
    for key in disabled:
        if key[0] == "pair":
            p_on[key[1], key[2]] = False
        elif key[0] == "shape":
            s_on[key[1], key[2]] = False
    wall, won = _wall_args(sc, disabled)
    return (pair_damping(np.outer(sc.e, sc.e)), np.outer(sc.mu, sc.mu), p_on,
            pair_damping(np.outer(sc.e, sc.se)) if s_count else np.zeros((n, 0)), np.outer(sc.mu, sc.smu), s_on,
            (*wall, won))


def _reference(sc: Scene, t: float, omega: float, mats, h: float = 1.0, placed=None):
    pz, pmu, pon, sz, smu, son, wall = mats
    return reference_forces(t, sc.x, sc.v, sc.w, sc.r, sc.inv_m, pz, pmu, pon, sc.la, sc.lb, sc.rad, sc.sc,
                            sc.sphi, sc.sv, sc.sw, sz, smu, son, wall, sc.period, omega, placed, (sc.v_push, h))


def _keys(pairs, shapes, walls):
    """(key, touching row) for the contacts of a reference evaluation."""
    for kind, tch in (("pair", pairs), ("shape", shapes)):
        for m, (a, b) in enumerate(tch.index.tolist()):
            yield (kind, a, b), tch, m
    for m, (a, _) in enumerate(walls.index.tolist()):
        yield ("wall", a), walls, m


def overlaps(sc: Scene) -> dict:
    """Every contact overlapping now: key -> (normal towards the second body (2,), overlap u), from the
    reference geometry (the contacts present before a step, and the arbiters' geometry)."""
    if sc.x.shape[0] == 0:
        return {}
    _, _, *touching = _reference(sc, 0.0, 1.0, _materials(sc, frozenset()))
    return {key: (tch.normal[m], float(tch.u[m])) for key, tch, m in _keys(*touching)}


def _final_overlaps(sc: Scene, pairs, spairs) -> dict:
    """Overlap u of every candidate contact now (key -> u; <= 0 apart), over the candidate lists (they
    hold every touching pair)."""
    out = {}
    if pairs.size:
        d = sc.x[pairs[:, 1]] - sc.x[pairs[:, 0]]
        if sc.period > 0:
            d -= sc.period * np.rint(d / sc.period)
        u = sc.r[pairs[:, 0]] + sc.r[pairs[:, 1]] - np.hypot(d[:, 0], d[:, 1])
        out.update(((("pair", i, j), uk) for (i, j), uk in zip(pairs.tolist(), u.tolist())))
    if spairs.size:
        a, b, _ = capsule_points(0.0, sc.la, sc.lb, sc.sc, sc.sphi, sc.sv, sc.sw)
        i, s = spairs[:, 0], spairs[:, 1]
        d = capsule_offsets(sc.x[i], a[s], b[s])
        u = sc.r[i] + sc.rad[s] - np.hypot(d[:, 0], d[:, 1])
        out.update(((("shape", ik, sk), uk) for (ik, sk), uk in zip(spairs.tolist(), u.tolist())))
    if np.isfinite(sc.wall[0]):
        u = np.hypot(sc.x[:, 0], sc.x[:, 1]) + sc.r - sc.wall[0]
        out.update(((("wall", i), u[i]) for i in np.flatnonzero(u > 0).tolist()))
    return out


def _advance_reference(sc: Scene, n_steps: int, h: float, omega: float, gravity, keep: float,
                       disabled: frozenset, open_keys: frozenset, placed: frozenset) -> StepContacts:
    """The same substeps with :func:`reference_forces` over every pair (the NumPy kernel)."""
    mats = _materials(sc, disabled)
    g = np.asarray(gravity, float)
    n = sc.x.shape[0]
    flags = (np.zeros((n, n), bool), np.zeros((n, sc.rad.shape[0]), bool), np.zeros(n, bool))
    for key in overlaps(sc):
        if key not in open_keys or key in placed:
            flags[_KIND[key[0]]][key[1:]] = True
    touched: dict = {}
    F, T, *_ = _reference(sc, 0.0, omega, mats, h, flags)
    t = 0.0
    for _ in range(int(n_steps)):
        sc.v[:] = keep * sc.v + 0.5 * h * (F * sc.inv_m[:, None] + g)
        sc.w[:] = keep * sc.w + 0.5 * h * T * sc.inv_i
        sc.x += h * sc.v
        sc.th += h * sc.w
        t += h
        half = (sc.v.copy(), sc.w.copy())
        sc.v[:] = sc.v + 0.5 * h * (F * sc.inv_m[:, None] + g)  # the dashpots' velocities (kernel notes)
        sc.w[:] = sc.w + 0.5 * h * T * sc.inv_i
        F, T, *touching = _reference(sc, t, omega, mats, h, flags)
        sc.v[:], sc.w[:] = half
        flags = _still_touching(flags, touching)
        sc.v[:] = keep * (sc.v + 0.5 * h * (F * sc.inv_m[:, None] + g))
        sc.w[:] = keep * (sc.w + 0.5 * h * T * sc.inv_i)
        for key, tch, m in _keys(*touching):
            _record(touched, key, h * tch.force[m], (*tch.normal[m], tch.u[m]))
    _move_shapes(sc, t)
    touching = set(overlaps(sc))
    return StepContacts(touched, touching, {key for key in touching if flags[_KIND[key[0]]][key[1:]]})


_KIND = {"pair": 0, "shape": 1, "wall": 2}


def _still_touching(flags, touching):
    """The placed flags of the contacts that still touch (a flag clears when its contact opens)."""
    out = tuple(np.zeros_like(f) for f in flags)
    for kind, tch in enumerate(touching):
        for row in (tch.index if kind < 2 else tch.index[:, :1]).tolist():
            out[kind][tuple(row)] = flags[kind][tuple(row)]
    return out
