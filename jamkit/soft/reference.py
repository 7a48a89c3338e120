"""The readable NumPy reference of the teaching Space's contacts: every pair, no candidate lists.

The same law as :mod:`jamkit.soft.kernel` (see its notes), written over arrays of all disk pairs,
all disk-shape pairs and all disks against the container, so that the compiled kernel's candidate
lists, loops and in-place updates can be checked against it (tests/test_soft_contacts.py).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

__all__ = ["reference_forces", "capsule_points", "capsule_offsets", "Touching"]


class Touching(NamedTuple):
    """The overlapping contacts of one kind: ``index`` (K, 2) (i, j), (i, s) or (i, 0) for the wall,
    overlap ``u`` (K,), unit ``normal`` (K, 2) towards the second body (the disk, for shapes and the
    wall) and the ``force`` (K, 2) on it (zero where the contact is switched off)."""

    index: np.ndarray
    u: np.ndarray
    normal: np.ndarray
    force: np.ndarray


def _law(u, vn, vt, meff, omega, zeta, mu, placed, push):
    """f_n (K,) and f_t (K, 2) of contacts with overlap u > 0 (module notes of jamkit.soft.kernel);
    ``placed`` (K,) bool marks the contacts that separate at v_push at most, ``push`` = (v_push, h)."""
    fn = np.maximum(meff * omega**2 * u - 2.0 * zeta * meff * omega * vn, 0.0)
    fn = np.where(placed, np.minimum(fn, np.maximum(meff * (push[0] - vn) / push[1], 0.0)), fn)
    speed = np.hypot(vt[:, 0], vt[:, 1])
    cap = np.minimum(mu * fn, 2.0 * meff * omega * speed)
    unit = np.divide(vt, speed[:, None], out=np.zeros_like(vt), where=speed[:, None] > 0)
    return fn, -cap[:, None] * unit


def _cross(w, p):
    """w x p for spins w (K,) and planar vectors p (K, 2)."""
    return np.column_stack((-w * p[:, 1], w * p[:, 0]))


def capsule_points(t, la, lb, sc, sphi, sv, sw):
    """World endpoints (a, b) (S, 2) and centres (S, 2) of the shapes at time t of the segment."""
    c = sc + sv * t
    phi = sphi + sw * t
    co, si = np.cos(phi), np.sin(phi)

    def rot(p):
        return np.column_stack((co * p[:, 0] - si * p[:, 1], si * p[:, 0] + co * p[:, 1]))
    return c + rot(la), c + rot(lb), c


def capsule_offsets(x, a, b):
    """x - q (K, 2): from the closest point q of each segment a-b (K, 2) to its point x (K, 2), the one
    rule of where a disk meets a capsule (a segment of length 0 is a circle: q = a)."""
    e = b - a
    l2 = np.einsum("kd,kd->k", e, e)
    t = np.clip(np.divide(np.einsum("kd,kd->k", x - a, e), l2, out=np.zeros_like(l2), where=l2 > 0), 0.0, 1.0)
    return x - a - t[:, None] * e


def _apply(F, T, i, r, nrm, fn, ft, on):
    """Add the force fn n + f_t (switched by ``on``) and its torque (lever -r n) to disks i."""
    f = (fn[:, None] * nrm + ft) * on[:, None]
    np.add.at(F, i, f)
    np.add.at(T, i, -r[i] * (nrm[:, 0] * ft[:, 1] - nrm[:, 1] * ft[:, 0]) * on)
    return f


def reference_forces(t, x, v, w, r, inv_m, pair_zeta, pair_mu, pair_on, la, lb, rad, sc, sphi, sv, sw,
                     shape_zeta, shape_mu, shape_on, wall, period, omega, placed=None, push=(np.inf, 1.0)):
    """Forces (N, 2), torques (N,) and the touching contacts of every kind at time t.

    ``pair_zeta``, ``pair_mu``, ``pair_on`` (N, N) are the disk pairs' damping ratios, frictions and
    switches (entries i < j read), ``shape_*`` (N, S) the disk-shape ones; ``wall`` = (R, zeta, mu, on)
    with ``on`` (N,) the switch per disk; ``placed`` = (pairs (N, N), shapes (N, S), wall (N,)) bool
    marks placed contacts, which separate at v_push at most, ``push`` = (v_push, h) (jamkit.soft.kernel).
    Returns (F, T, pairs, shapes, wall) with the last three :class:`Touching`.
    """
    n = x.shape[0]
    if placed is None:
        placed = (np.zeros((n, n), bool), np.zeros((n, la.shape[0]), bool), np.zeros(n, bool))
    F, T = np.zeros((n, 2)), np.zeros(n)
    i, j = np.triu_indices(n, 1)
    d = x[j] - x[i]
    if period > 0:
        d -= period * np.rint(d / period)
    dist = np.hypot(d[:, 0], d[:, 1])
    k = (r[i] + r[j] - dist > 0) & (dist > 0)
    i, j, d, dist = i[k], j[k], d[k], dist[k]
    u = r[i] + r[j] - dist
    nrm = d / dist[:, None]
    vrel = v[j] + _cross(w[j], -r[j, None] * nrm) - v[i] - _cross(w[i], r[i, None] * nrm)
    vn = np.einsum("kd,kd->k", vrel, nrm)
    fn, ft = _law(u, vn, vrel - vn[:, None] * nrm, 1.0 / (inv_m[i] + inv_m[j]), omega, pair_zeta[i, j],
                  pair_mu[i, j], placed[0][i, j], push)
    on = pair_on[i, j].astype(float)
    f = (fn[:, None] * nrm + ft) * on[:, None]  # on j; -f on i
    np.add.at(F, j, f)
    np.add.at(F, i, -f)
    lever = (nrm[:, 0] * ft[:, 1] - nrm[:, 1] * ft[:, 0]) * on  # levers -r_j n (on j) and +r_i n (on i)
    np.add.at(T, j, -r[j] * lever)
    np.add.at(T, i, -r[i] * lever)
    pairs = Touching(np.column_stack((i, j)), u, nrm, f)
    s_count = la.shape[0]
    shapes = Touching(np.zeros((0, 2), int), np.zeros(0), np.zeros((0, 2)), np.zeros((0, 2)))
    if s_count and n:
        a, b, c = capsule_points(t, la, lb, sc, sphi, sv, sw)
        ii, ss = (g.ravel() for g in np.meshgrid(np.arange(n), np.arange(s_count), indexing="ij"))
        d = capsule_offsets(x[ii], a[ss], b[ss])
        q = x[ii] - d
        dist = np.hypot(d[:, 0], d[:, 1])
        k = (r[ii] + rad[ss] - dist > 0) & (dist > 0)
        ii, ss, d, dist, q = ii[k], ss[k], d[k], dist[k], q[k]
        u = r[ii] + rad[ss] - dist
        nrm = d / dist[:, None]
        vs = sv[ss] + _cross(sw[ss], q - c[ss])
        vrel = v[ii] + _cross(w[ii], -r[ii, None] * nrm) - vs
        vn = np.einsum("kd,kd->k", vrel, nrm)
        fn, ft = _law(u, vn, vrel - vn[:, None] * nrm, 1.0 / inv_m[ii], omega, shape_zeta[ii, ss], shape_mu[ii, ss],
                      placed[1][ii, ss], push)
        f = _apply(F, T, ii, r, nrm, fn, ft, shape_on[ii, ss].astype(float))
        shapes = Touching(np.column_stack((ii, ss)), u, nrm, f)
    walls = Touching(np.zeros((0, 2), int), np.zeros(0), np.zeros((0, 2)), np.zeros((0, 2)))
    if np.isfinite(wall[0]) and n:
        rr = np.hypot(x[:, 0], x[:, 1])
        k = np.flatnonzero((rr + r - wall[0] > 0) & (rr > 0))
        u = rr[k] + r[k] - wall[0]
        nrm = -x[k] / rr[k, None]
        vrel = v[k] + _cross(w[k], -r[k, None] * nrm)
        vn = np.einsum("kd,kd->k", vrel, nrm)
        fn, ft = _law(u, vn, vrel - vn[:, None] * nrm, 1.0 / inv_m[k], omega, wall[1], wall[2],
                      placed[2][k], push)
        f = _apply(F, T, k, r, nrm, fn, ft, np.asarray(wall[3], float)[k])
        walls = Touching(np.column_stack((k, np.zeros_like(k))), u, nrm, f)
    return F, T, pairs, shapes, walls
