"""The teaching Space's contact forces and substep loop, compiled (numba) over candidate lists.

Three kinds of contact, one law (:mod:`jamkit.soft.rule`): disk-disk, disk-shape (a static or
kinematic *capsule*: pymunk's rounded segment, a static circle being a capsule of length 0) and
disk-container (the inside of a circular wall). For a contact of overlap u > 0, unit normal n
(towards the disk that feels +f), effective mass m_eff and the pair's damping ratio zeta and friction mu:

.. math::
    f_n = \\max(0,\\ m_{eff}\\omega_c^2 u - 2\\zeta m_{eff}\\omega_c v_n), \\qquad
    \\mathbf f_t = -\\min(\\mu f_n,\\ 2 m_{eff}\\omega_c |\\mathbf v_t|)\\,\\hat{\\mathbf v}_t

with v_n, v_t the normal and tangential parts of the contact points' relative velocity (v_n > 0
separating; rotation included, lever arm r). The readable NumPy reference over all pairs is
:mod:`jamkit.soft.reference`; tests hold this kernel to it.

Arrays (float64, C order): disks ``x`` (N, 2), ``v`` (N, 2), ``w`` (N,) angular velocity, ``th`` (N,)
angle, ``r``, ``inv_m``, ``inv_i`` (N,); candidate disk pairs ``pairs`` (M, 2) with ``pz``, ``pmu``,
``pon`` (M,) (damping ratio, friction, 1.0 when forces act, 0.0 for sensors or a pre_solve that
declined); shapes ``la``, ``lb`` (S, 2) body-frame endpoints, ``rad`` (S,), body centre ``sc`` (S, 2)
and angle ``sphi`` (S,) at the start of the segment, body velocity ``sv`` (S, 2) and spin ``sw`` (S,);
candidate disk-shape pairs ``spairs`` (K, 2) (disk, shape) with ``sz``, ``smu``, ``son``; the container
``wall`` = (R, zeta, mu) (R = inf: none) with ``won`` (N,) its switch per disk and ``period``
(0: none); ``ctl`` = (omega_c, gx, gy, keep, h, half_skin^2, kinematic speed, v_push).

*Placed* contacts (``pdeep``, ``sdeep``, ``wdeep`` > 0: bodies put into each other between steps, not
brought together by the motion) push their bodies apart at no more than ``v_push``
(:func:`jamkit.soft.rule.push_speed`): the normal force is capped at m_eff (v_push - v_n) / h, the force
that brings the separation speed to v_push in one substep, as Box2D caps its contacts' push-out speed;
a spring released from the overlap u would fling them apart at omega_c u. The flag clears when the
contact opens.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["forces", "run_segment"]


@njit(cache=True, inline="always")
def _law(u, vn, vtx, vty, meff, omega, zeta, mu, placed, push):
    """(f_n, f_tx, f_ty) of one contact (module notes); ``push`` = (v_push, h)."""
    fn = meff * omega * (omega * u - 2.0 * zeta * vn)
    if fn < 0.0:
        fn = 0.0  # a contact pushes, never pulls
    if placed:  # bodies put into each other separate at v_push at most, reached within one substep
        fn = min(fn, max(meff * (push[0] - vn) / push[1], 0.0))
    vt = math.sqrt(vtx * vtx + vty * vty)
    if vt == 0.0:
        return fn, 0.0, 0.0
    ft = min(mu * fn, 2.0 * meff * omega * vt)
    return fn, -ft * vtx / vt, -ft * vty / vt


@njit(cache=True)
def forces(t, x, v, w, r, inv_m, pairs, pz, pmu, pon, la, lb, rad, sc, sphi, sv, sw, spairs, sz, smu, son,
           wall, won, period, omega, pdeep, sdeep, wdeep, push, F, T, pu, pn, pf, su, sn, sf, wu, wn, wf):
    """Contact forces F (N, 2) and torques T (N,) at time t of the segment, written in place; each
    contact's overlap (``pu``/``su``/``wu``; <= 0 when apart), normal and force on its second body
    (the disk for shapes and the wall) recorded for the events."""
    F[:] = 0.0
    T[:] = 0.0
    for m in range(pairs.shape[0]):
        i, j = pairs[m, 0], pairs[m, 1]
        dx, dy = x[j, 0] - x[i, 0], x[j, 1] - x[i, 1]
        if period > 0.0:
            dx -= period * np.rint(dx / period)
            dy -= period * np.rint(dy / period)
        reach = r[i] + r[j]
        d2 = dx * dx + dy * dy
        pf[m, 0] = pf[m, 1] = 0.0
        if d2 >= reach * reach or d2 == 0.0:
            pu[m] = -1.0
            pdeep[m] = 0.0  # apart: a placed contact is over
            continue
        d = math.sqrt(d2)
        nx, ny = dx / d, dy / d
        pu[m] = reach - d
        pn[m, 0], pn[m, 1] = nx, ny
        if pon[m] == 0.0:
            continue
        # velocity of j's contact point relative to i's (levers -r_j n and +r_i n)
        vx = v[j, 0] - v[i, 0] + (w[j] * r[j] + w[i] * r[i]) * ny
        vy = v[j, 1] - v[i, 1] - (w[j] * r[j] + w[i] * r[i]) * nx
        vn = vx * nx + vy * ny
        fn, ftx, fty = _law(reach - d, vn, vx - vn * nx, vy - vn * ny, 1.0 / (inv_m[i] + inv_m[j]), omega,
                            pz[m], pmu[m], pdeep[m] > 0.0, push)
        fx, fy = fn * nx + ftx, fn * ny + fty
        pf[m, 0], pf[m, 1] = fx, fy
        F[j, 0] += fx
        F[j, 1] += fy
        F[i, 0] -= fx
        F[i, 1] -= fy
        lever = nx * fty - ny * ftx
        T[j] -= r[j] * lever
        T[i] -= r[i] * lever
    for m in range(spairs.shape[0]):
        i, s = spairs[m, 0], spairs[m, 1]
        cx, cy = sc[s, 0] + sv[s, 0] * t, sc[s, 1] + sv[s, 1] * t
        phi = sphi[s] + sw[s] * t
        co, si = math.cos(phi), math.sin(phi)
        ax, ay = cx + co * la[s, 0] - si * la[s, 1], cy + si * la[s, 0] + co * la[s, 1]
        bx, by = cx + co * lb[s, 0] - si * lb[s, 1], cy + si * lb[s, 0] + co * lb[s, 1]
        ex, ey = bx - ax, by - ay
        l2 = ex * ex + ey * ey
        tt = 0.0
        if l2 > 0.0:
            tt = min(1.0, max(0.0, ((x[i, 0] - ax) * ex + (x[i, 1] - ay) * ey) / l2))
        qx, qy = ax + tt * ex, ay + tt * ey
        dx, dy = x[i, 0] - qx, x[i, 1] - qy
        reach = r[i] + rad[s]
        d2 = dx * dx + dy * dy
        sf[m, 0] = sf[m, 1] = 0.0
        if d2 >= reach * reach:
            su[m] = -1.0
            sdeep[m] = 0.0
            continue
        if d2 > 0.0:
            d = math.sqrt(d2)
            nx, ny = dx / d, dy / d
        else:  # the centre on the segment's line: push along its left normal
            d = 0.0
            ln = math.sqrt(l2) if l2 > 0.0 else 1.0
            nx, ny = (-ey / ln, ex / ln) if l2 > 0.0 else (0.0, 1.0)
        su[m] = reach - d
        sn[m, 0], sn[m, 1] = nx, ny
        if son[m] == 0.0:
            continue
        # disk contact point (lever -r n) relative to the shape's point q
        vx = v[i, 0] + w[i] * r[i] * ny - (sv[s, 0] - sw[s] * (qy - cy))
        vy = v[i, 1] - w[i] * r[i] * nx - (sv[s, 1] + sw[s] * (qx - cx))
        vn = vx * nx + vy * ny
        fn, ftx, fty = _law(reach - d, vn, vx - vn * nx, vy - vn * ny, 1.0 / inv_m[i], omega, sz[m], smu[m],
                            sdeep[m] > 0.0, push)
        fx, fy = fn * nx + ftx, fn * ny + fty
        sf[m, 0], sf[m, 1] = fx, fy
        F[i, 0] += fx
        F[i, 1] += fy
        T[i] -= r[i] * (nx * fty - ny * ftx)
    R = wall[0]
    if R < np.inf:
        for i in range(x.shape[0]):
            wf[i, 0] = wf[i, 1] = 0.0
            rr = math.sqrt(x[i, 0] ** 2 + x[i, 1] ** 2)
            u = rr + r[i] - R
            wu[i] = u if rr > 0.0 else -1.0  # a centre on the wall's centre has no normal
            if wu[i] <= 0.0:
                wdeep[i] = 0.0
                continue
            nx, ny = -x[i, 0] / rr, -x[i, 1] / rr  # from the wall towards the disk
            wn[i, 0], wn[i, 1] = nx, ny
            if won[i] == 0.0:
                continue
            vx = v[i, 0] + w[i] * r[i] * ny
            vy = v[i, 1] - w[i] * r[i] * nx
            vn = vx * nx + vy * ny
            fn, ftx, fty = _law(u, vn, vx - vn * nx, vy - vn * ny, 1.0 / inv_m[i], omega, wall[1], wall[2],
                                wdeep[i] > 0.0, push)
            fx, fy = fn * nx + ftx, fn * ny + fty
            wf[i, 0], wf[i, 1] = fx, fy
            F[i, 0] += fx
            F[i, 1] += fy
            T[i] -= r[i] * (nx * fty - ny * ftx)


@njit(cache=True)
def run_segment(n_steps, x, v, w, th, r, inv_m, inv_i, pairs, pz, pmu, pon, la, lb, rad, sc, sphi, sv, sw,
                spairs, sz, smu, son, wall, won, period, ctl, pdeep, sdeep, wdeep, F, T, fresh, ptouch, pimp, plast,
                stouch, simp, slast, wtouch, wimp, wlast):
    """Up to ``n_steps`` velocity-Verlet substeps (h = ctl[4]) with gravity and damping, in place.

    Each substep: v, w times ``keep``; half kick; drift (positions and angles); forces at the new
    positions, the dashpots seeing the half-step velocities advanced by the last forces over h/2;
    half kick; times ``keep`` again. Stops early when a disk
    (plus the kinematic travel) has moved half the skin since the segment began, so that the caller
    rebuilds the candidate lists. Per contact it ORs ``*touch`` (overlap > 0 at some substep), adds
    h f to ``*imp`` (the impulse on the second body) and keeps the last touching normal and overlap
    in ``*last`` (nx, ny, u). Returns the substeps done (at least one: the caller's skin must cover a
    substep's move, see :func:`jamkit.soft.engine.advance`).
    """
    omega, gx, gy, keep, h, half_skin2, vkin = ctl[0], ctl[1], ctl[2], ctl[3], ctl[4], ctl[5], ctl[6]
    push = np.array([ctl[7], h])
    n = x.shape[0]
    pu, pn, pf = np.zeros(pairs.shape[0]), np.zeros((pairs.shape[0], 2)), np.zeros((pairs.shape[0], 2))
    su, sn, sf = np.zeros(spairs.shape[0]), np.zeros((spairs.shape[0], 2)), np.zeros((spairs.shape[0], 2))
    wu, wn, wf = np.zeros(n), np.zeros((n, 2)), np.zeros((n, 2))
    disp = np.zeros((n, 2))
    ve, we = v.copy(), w.copy()  # the velocities the dashpots see at the new positions
    if fresh:  # the step's first segment; later ones go on with the forces the last one ended with
        forces(0.0, x, v, w, r, inv_m, pairs, pz, pmu, pon, la, lb, rad, sc, sphi, sv, sw, spairs, sz, smu, son,
               wall, won, period, omega, pdeep, sdeep, wdeep, push, F, T, pu, pn, pf, su, sn, sf, wu, wn,
               wf)
    t = 0.0
    done = 0
    while done < n_steps:
        for i in range(n):
            v[i, 0] = keep * v[i, 0] + 0.5 * h * (F[i, 0] * inv_m[i] + gx)
            v[i, 1] = keep * v[i, 1] + 0.5 * h * (F[i, 1] * inv_m[i] + gy)
            w[i] = keep * w[i] + 0.5 * h * T[i] * inv_i[i]
            x[i, 0] += h * v[i, 0]
            x[i, 1] += h * v[i, 1]
            th[i] += h * w[i]
            disp[i, 0] += h * v[i, 0]
            disp[i, 1] += h * v[i, 1]
        t += h
        # dashpots at the full-step velocity, extrapolated with the last forces: second order (the
        # half-step velocity alone lags by h/2 and puts an O(omega h) error in the restitution)
        for i in range(n):
            ve[i, 0] = v[i, 0] + 0.5 * h * (F[i, 0] * inv_m[i] + gx)
            ve[i, 1] = v[i, 1] + 0.5 * h * (F[i, 1] * inv_m[i] + gy)
            we[i] = w[i] + 0.5 * h * T[i] * inv_i[i]
        forces(t, x, ve, we, r, inv_m, pairs, pz, pmu, pon, la, lb, rad, sc, sphi, sv, sw, spairs, sz, smu, son,
               wall, won, period, omega, pdeep, sdeep, wdeep, push, F, T, pu, pn, pf, su, sn, sf, wu, wn,
               wf)
        moved = 0.0
        fastest = 0.0
        for i in range(n):
            v[i, 0] = keep * (v[i, 0] + 0.5 * h * (F[i, 0] * inv_m[i] + gx))
            v[i, 1] = keep * (v[i, 1] + 0.5 * h * (F[i, 1] * inv_m[i] + gy))
            w[i] = keep * (w[i] + 0.5 * h * T[i] * inv_i[i])
            moved = max(moved, disp[i, 0] ** 2 + disp[i, 1] ** 2)
            fastest = max(fastest, v[i, 0] ** 2 + v[i, 1] ** 2)
        for m in range(pairs.shape[0]):
            if pu[m] > 0.0:
                ptouch[m] = True
                pimp[m, 0] += h * pf[m, 0]
                pimp[m, 1] += h * pf[m, 1]
                plast[m, 0], plast[m, 1], plast[m, 2] = pn[m, 0], pn[m, 1], pu[m]
        for m in range(spairs.shape[0]):
            if su[m] > 0.0:
                stouch[m] = True
                simp[m, 0] += h * sf[m, 0]
                simp[m, 1] += h * sf[m, 1]
                slast[m, 0], slast[m, 1], slast[m, 2] = sn[m, 0], sn[m, 1], su[m]
        if wall[0] < np.inf:
            for i in range(n):
                if wu[i] > 0.0:
                    wtouch[i] = True
                    wimp[i, 0] += h * wf[i, 0]
                    wimp[i, 1] += h * wf[i, 1]
                    wlast[i, 0], wlast[i, 1], wlast[i, 2] = wn[i, 0], wn[i, 1], wu[i]
        done += 1
        # stop while the next substep (twice this one's largest move, for margin) still stays inside
        # half the skin: no pair outside the candidate lists can then have come into contact
        travel = math.sqrt(moved) + vkin * t + 2.0 * h * (math.sqrt(fastest) + vkin)
        if travel * travel > half_skin2:
            break
    return done
