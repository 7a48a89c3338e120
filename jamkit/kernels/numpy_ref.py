"""The readable reference kernel: vectorised NumPy over a Verlet pair list, accumulation by bincount.

Conventions (see jamkit.kernels): n is the unit normal from disk i to disk j; the normal force on i is
-(K_n u - gamma_n v_n) n; the tangential force on i is +K_s zeta (+ gamma_t v_t), capped at mu K_n u;
torques tau_i = a_i n x f_t,i and tau_j = a_j n x f_t,i with lever arms a = r - u/2 (Eq. 2).
"""

from __future__ import annotations

import math
import sys

import numpy as np

from ..boundaries.circle import circle_wall_contacts
from ..boundaries.segments import segment_wall_contacts
from .layout import (
    C_ALPHA,
    C_ALPHA0,
    C_DT,
    C_DT_MAX,
    C_DT_MIN,
    C_E_LIMIT,
    C_F_ALPHA,
    C_F_DEC,
    C_F_INC,
    C_FLOOR,
    C_REBUILD_D2,
    C_SETTLED_SWITCH,
    C_SWITCH,
    C_TOL,
    C_U_LIMIT,
    ENTRY_AFTER_FORCES,
    ENTRY_AFTER_RESOLVE,
    ENTRY_TOP,
    GUARD,
    I_BACKSTEP,
    I_DELAY,
    I_ENTRY,
    I_LAST_NCONT,
    I_MAX_STEPS,
    I_N_BACK,
    I_N_MIN,
    I_NEXT_NEWTON,
    I_NPOS,
    I_PENDING,
    I_SETTLE_K,
    I_STABLE,
    I_STEP,
    K_F2,
    K_MAX_F2,
    K_POWER,
    K_V2,
    KIND_CIRCLE,
    KIND_PERIODIC,
    KIND_SEGMENTS,
    LIMIT,
    NEWTON,
    P_KIND,
    P_KN,
    P_KNW,
    P_KS,
    P_KSW,
    P_MU,
    P_MUW,
    P_SIZE,
    P_WALLS,
    P_XIN,
    P_XIT,
    PENDING,
    REBUILD,
    STOP,
)
from .stopping import residual

NAME = "numpy"


def _pair_geometry(pos, radii, pairs, params):
    i, j = pairs[:, 0], pairs[:, 1]
    d = pos[j] - pos[i]
    if params[P_KIND] == KIND_PERIODIC:
        side = params[P_SIZE]
        d = d - side * np.round(d / side)
    dist = np.sqrt(d[:, 0] ** 2 + d[:, 1] ** 2)
    u = radii[i] + radii[j] - dist
    return i, j, d, dist, u


def _wall_geometry(pos, radii, params):
    """The boundary's one Python wall rule: (disk k, wall slot s, overlap u, normal x, normal y) of its
    contacts, a disk listed once per wall it touches; None without walls (the periodic box)."""
    kind = params[P_KIND]
    if kind == KIND_CIRCLE:
        w = circle_wall_contacts(pos, radii, params[P_SIZE])
    elif kind == KIND_SEGMENTS:
        w = segment_wall_contacts(pos, radii, params[P_WALLS:].reshape(-1, 3))
    else:
        return None
    return w.index, w.wall, w.overlap, w.normal[:, 0], w.normal[:, 1]


def frictionless_forces(pos, vel, radii, masses, pairs, params, near=None):
    """Frictionless contact forces (N, 2) and stats (energy, sum K_n u, contacts, max u/D) of the disks at
    ``pos`` (N, 2) over the Verlet list ``pairs`` (M, 2), with the law and boundary in ``params``: per
    contact F_j = -F_i = (K_n u - gamma_n v_n) n (Eq. 1; n from i to j, gamma_n = 2 xi_n sqrt(m_eff K_n)),
    the dashpot only when ``vel`` is given and xi_n > 0; walls by the same law (the wall a body at rest).
    Units K_n d_S (energy K_n d_S^2). ``near`` (the compiled kernel's list of the disks that may touch a
    wall) is accepted for the common signature and not read: the reference tests every disk against the
    walls, which is what makes it the check of a near-wall list.

    >>> import numpy as np
    >>> from jamkit.kernels import kernel_params
    >>> import jamkit
    >>> p = jamkit.Packing([[4.6, 5.0], [5.4, 5.0]], [0.5, 0.5], boundary=jamkit.PeriodicBox(side=10.0))
    >>> f, stats = frictionless_forces(p.positions, None, p.radii, p.masses, np.array([[0, 1]]), kernel_params(p))
    >>> np.round(f[:, 0], 12).tolist(), round(stats[1], 12)
    ([-0.2, 0.2], 0.2)
    """
    n = pos.shape[0]
    i, j, d, dist, u = _pair_geometry(pos, radii, pairs, params)
    c = u > 0
    i, j, d, dist, u = i[c], j[c], d[c], dist[c], u[c]
    nx, ny = d[:, 0] / dist, d[:, 1] / dist
    kn = params[P_KN]
    fn = kn * u
    elastic_sum = float(fn.sum())
    if params[P_XIN] > 0 and vel is not None:
        vn = (vel[j, 0] - vel[i, 0]) * nx + (vel[j, 1] - vel[i, 1]) * ny
        meff = masses[i] * masses[j] / (masses[i] + masses[j])
        fn = fn - 2.0 * params[P_XIN] * np.sqrt(meff * kn) * vn
    fx, fy = fn * nx, fn * ny  # force on j; minus that on i
    force = np.empty((n, 2))
    force[:, 0] = np.bincount(j, fx, n) - np.bincount(i, fx, n)
    force[:, 1] = np.bincount(j, fy, n) - np.bincount(i, fy, n)
    energy = 0.5 * kn * float(np.dot(u, u))
    ncont = u.shape[0]
    umax = float(np.max(u / (radii[i] + radii[j]))) if ncont else 0.0
    wall = _wall_geometry(pos, radii, params)
    if wall is not None:
        k, _, uw, wx, wy = wall
        knw = params[P_KNW]
        fw = knw * uw
        elastic_sum += float(fw.sum())
        if params[P_XIN] > 0 and vel is not None:
            vn = vel[k, 0] * wx + vel[k, 1] * wy
            fw = fw + 2.0 * params[P_XIN] * np.sqrt(masses[k] * knw) * vn
        np.subtract.at(force[:, 0], k, fw * wx)  # a disk in a corner is listed once per wall
        np.subtract.at(force[:, 1], k, fw * wy)
        energy += 0.5 * knw * float(np.dot(uw, uw))
        ncont += k.shape[0]
        if k.shape[0]:
            umax = max(umax, float(np.max(uw / (2.0 * radii[k]))))
    return force, (energy, elastic_sum, float(ncont), umax)


def _tangential(zeta, ddx, ddy, vt, tx, ty, fn_el, ks, mu, gamma_t):
    """The tangential law (Eqs. 2-4) of each contact along its tangent t (M,): return (f_t, zs), the force
    f_t t on i and the new spring zs t. In 2D the tangent is one line, so a spring (M, 2) is its signed
    length zs along t: rotated onto the current tangent it keeps its length, zs = sign(zeta.t) |zeta| (0 for
    zeta = 0: a new contact), then advances by the slip dd.t; f_t = K_s zs + gamma_t v_t, capped at
    |f_t| <= mu K_n u, and a sliding spring is set back to (f_t - gamma_t v_t) / K_s (Eq. 4; 0 if K_s = 0).
    Units: zeta, dd in d_S; forces K_n d_S. The compiled kernel does the same arithmetic; this scalar form
    (one square root, no division per contact) was chosen for its speed there: 0.81-0.90x the time of the
    vector rotation it replaced (benchmarks/README.md, issue 27)."""
    zt = zeta[:, 0] * tx + zeta[:, 1] * ty
    zs = ddx * tx + ddy * ty
    turned = np.flatnonzero(zt != 0.0)
    zs[turned] += np.copysign(np.sqrt(zeta[turned, 0] ** 2 + zeta[turned, 1] ** 2), zt[turned])
    ft = ks * zs + gamma_t * vt
    limit = mu * fn_el
    slide = np.abs(ft) > limit
    if np.any(slide):
        ft[slide] = np.copysign(limit[slide], ft[slide])
        zs[slide] = (ft[slide] - gamma_t[slide] * vt[slide]) * (1.0 / ks if ks > 0 else 0.0)
    return ft, zs


def frictional_forces(pos, vel, dq, radii, masses, pairs, springs, wall_springs, params, near=None):
    """Frictional generalised forces (N, 3: F_x, F_y, tau / r), the updated ``springs`` (M, 2) and
    ``wall_springs`` (N, 2 S) and the stats of the disks at ``pos`` after the increment ``dq`` (N, 3):
    the normal law of Eq. 1; tangential springs zeta rotated onto the current tangent, advanced by the
    tangential slip and capped at mu K_n u (Eqs. 2-4; f_t = K_s zeta + gamma_t v_t on i, lever arms
    a = r - u/2, torques a n x f_t); walls by the same law with their own K_n, K_s, mu. Units K_n d_S.
    ``near`` as in :func:`frictionless_forces` (not read)."""
    n = pos.shape[0]
    i_all, j_all, d, dist, u = _pair_geometry(pos, radii, pairs, params)
    c = np.flatnonzero(u > 0)
    i, j, d, dist, u = i_all[c], j_all[c], d[c], dist[c], u[c]
    nx, ny = d[:, 0] / dist, d[:, 1] / dist
    tx, ty = -ny, nx
    kn, ks, mu = params[P_KN], params[P_KS], params[P_MU]
    ai, aj = radii[i] - 0.5 * u, radii[j] - 0.5 * u
    rot = dq[j, 2] / radii[j] * aj + dq[i, 2] / radii[i] * ai
    ddx = dq[j, 0] - dq[i, 0] - rot * tx
    ddy = dq[j, 1] - dq[i, 1] - rot * ty
    fn_el = kn * u
    fn = fn_el.copy()
    vrot = vel[j, 2] / radii[j] * aj + vel[i, 2] / radii[i] * ai
    vx = vel[j, 0] - vel[i, 0] - vrot * tx
    vy = vel[j, 1] - vel[i, 1] - vrot * ty
    vn = vx * nx + vy * ny
    meff = masses[i] * masses[j] / (masses[i] + masses[j])
    if params[P_XIN] > 0:
        fn = fn - 2.0 * params[P_XIN] * np.sqrt(meff * kn) * vn
    gamma_t = 2.0 * params[P_XIT] * np.sqrt(meff * ks) * np.ones_like(u)
    ft, zs = _tangential(springs[c], ddx, ddy, vx * tx + vy * ty, tx, ty, fn_el, ks, mu, gamma_t)
    new_springs = np.zeros_like(springs)
    new_springs[c] = np.column_stack((zs * tx, zs * ty))
    # Force on i: -fn n + f_t t; on j the opposite. Torques: both a (n x f_t t) = a f_t.
    fix, fiy = -fn * nx + ft * tx, -fn * ny + ft * ty
    force = np.empty((n, 3))
    force[:, 0] = np.bincount(i, fix, n) - np.bincount(j, fix, n)
    force[:, 1] = np.bincount(i, fiy, n) - np.bincount(j, fiy, n)
    # bincount of an empty index array is int64 even with float weights: force float (wall-only scenes).
    torque = (np.bincount(i, ai * ft, n) + np.bincount(j, aj * ft, n)).astype(float)
    energy = 0.5 * kn * float(np.dot(u, u)) + 0.5 * ks * float(np.dot(zs, zs))
    elastic_sum = float(fn_el.sum())
    ncont = u.shape[0]
    umax = float(np.max(u / (radii[i] + radii[j]))) if ncont else 0.0
    new_wall = np.zeros(wall_springs.shape)  # C order, so that its (N, S, 2) reshape below is a view
    wall = _wall_geometry(pos, radii, params)
    if wall is not None:
        k, slot, uw, wx, wy = wall
        knw, ksw, muw = params[P_KNW], params[P_KSW], params[P_MUW]
        wtx, wty = -wy, wx
        a = radii[k] - 0.5 * uw
        rot = dq[k, 2] / radii[k] * a
        ddx, ddy = -(dq[k, 0] + rot * wtx), -(dq[k, 1] + rot * wty)
        vrot = vel[k, 2] / radii[k] * a
        vx, vy = -(vel[k, 0] + vrot * wtx), -(vel[k, 1] + vrot * wty)
        vn = vx * wx + vy * wy
        fw_el = knw * uw
        fw = fw_el - 2.0 * params[P_XIN] * np.sqrt(masses[k] * knw) * vn if params[P_XIN] > 0 else fw_el
        gamma_w = 2.0 * params[P_XIT] * np.sqrt(masses[k] * ksw)
        zeta = wall_springs.reshape(n, -1, 2)[k, slot]  # (N, 2 S) read as (N, S, 2): slot s of disk k
        ft, zs = _tangential(zeta, ddx, ddy, vx * wtx + vy * wty, wtx, wty, fw_el, ksw, muw, gamma_w)
        zw = np.column_stack((zs * wtx, zs * wty))
        new_wall.reshape(n, -1, 2)[k, slot] = zw
        np.add.at(force[:, 0], k, -fw * wx + ft * wtx)
        np.add.at(force[:, 1], k, -fw * wy + ft * wty)
        np.add.at(torque, k, a * ft)  # (a w) x (f_t t) = a f_t
        energy += 0.5 * knw * float(np.dot(uw, uw)) + 0.5 * ksw * float(np.sum(zw**2))
        elastic_sum += float(fw_el.sum())
        ncont += k.shape[0]
        if k.shape[0]:
            umax = max(umax, float(np.max(uw / (2.0 * radii[k]))))
    force[:, 2] = torque / radii
    return force, new_springs, new_wall, (energy, elastic_sum, float(ncont), umax)


def kick(vel, force, inv_mass, dt):
    """FIRE power F.v (before the kick), then v += dt F / m in place; return power, |v|^2, |F|^2, max residuals."""
    power = float(np.vdot(force, vel))
    vel += dt * force * inv_mass
    f2 = force[:, 0] ** 2 + force[:, 1] ** 2
    max_rot = float(np.max(force[:, 2] ** 2)) if force.shape[1] == 3 else 0.0
    return power, float(np.vdot(vel, vel)), float(np.vdot(force, force)), float(f2.max()), max_rot


def mix_drift(pos, vel, force, c_v, c_f, dt, dq, disp):
    """FIRE mixing v = c_v v + c_f F, then x += dt v in place (and dq = dt v with spins, the increment the
    frictional kernel's springs read; frictionless dq is left as it is); return the largest |disp|^2."""
    vel *= c_v
    vel += c_f * force
    step = np.multiply(vel, dt, out=dq) if vel.shape[1] == 3 else vel * dt  # dq only where springs read it
    pos += step[:, :2]
    disp += step[:, :2]
    return float(np.max(disp[:, 0] ** 2 + disp[:, 1] ** 2))


def half_step_back(pos, vel, dq, disp, force, inv_mass, dt):
    """FIRE 2.0's half step back on an uphill step (Guénolé et al. 2020, Algorithm 2): x -= dt v / 2 with v
    = vel - dt F / m the velocity of the last drift (``vel`` holds it after this step's kick), in place on
    ``pos`` and ``disp`` (N, 2) and written to ``dq`` (N, dof; with friction the increment the springs read
    next, so that they follow the move back, the rotational column included). Units d_S, t0. Return
    whether anything moved (False from rest). :func:`jamkit.kernels.numba_fast.half_step_back` is its
    compiled twin, the same operations in the same order."""
    back = (vel - dt * force * inv_mass) * (-0.5 * dt)
    dq[:] = back
    if not np.any(back != 0.0):
        return False
    pos += back[:, :2]
    disp += back[:, :2]
    return True


def _newton_due(ctl, ictl, ncont: int, ratio: float, scheduled: bool) -> bool:
    """Whether a Newton finish is due after this kick: with the settled trigger (``ictl[I_SETTLE_K]`` > 0)
    once the contact count ``ncont`` has stayed the same for K kicks (counted in ``ictl`` here) and the force
    ratio is at most ``ctl[C_SETTLED_SWITCH]``; otherwise ``scheduled`` (the newton_spacing schedule's test)."""
    if ictl[I_SETTLE_K] <= 0:
        return scheduled
    ictl[I_STABLE] = ictl[I_STABLE] + 1 if ncont == ictl[I_LAST_NCONT] else 0
    ictl[I_LAST_NCONT] = ncont
    return bool(ictl[I_STABLE] >= ictl[I_SETTLE_K] and ratio <= ctl[C_SETTLED_SWITCH])


def fire_segment(pos, vel, dq, disp, inv_mass, radii, masses, pairs, near, params, springs, wall_springs,
                 frictional, use_vel, force, stats, ctl, ictl, carry, ops=None):
    """Run FIRE steps (Bitzek et al., PRL 97, 170201 (2006)) until an event; return (code, force,
    springs, wall_springs, stats) of the state the loop leaves, with ``ctl``, ``ictl`` and ``carry``
    updated in place. Every kernel module has this function (:func:`jamkit.kernels.numba_fast.fire_segment`
    is its compiled twin, bit for bit); :func:`jamkit.relax.fire.fire` is the one driver over it.

    One step, semi-implicit Euler: the kick v += dt F / m (its power P = F.v taken before it), the stopping
    rule (:mod:`jamkit.kernels.stopping`), then downhill (P > 0) npos += 1 and, after FIRE_N_MIN such steps,
    dt *= FIRE_F_INC (up to dt_max) and alpha *= FIRE_F_ALPHA; uphill npos = 0, alpha = FIRE_ALPHA0,
    dt *= FIRE_F_DEC and the kick again from rest; then the mixing v = (1 - alpha) v + alpha |v| F / |F|,
    the drift x += dt v and the forces at the new positions. The segment returns (code in
    :mod:`jamkit.kernels.layout`) when the stopping rule holds (STOP), at ``max_steps`` (LIMIT), when a
    Newton finish is due (NEWTON), when the step would grow past a pending dt_max (PENDING), when the
    disks moved half a skin (REBUILD, before the forces) and when the guard's cheap test fails (GUARD);
    the driver resumes it at ``ictl[I_ENTRY]``.

    Arrays as in :mod:`jamkit.kernels` (``pos`` (N, 2), ``vel``, ``dq``, ``force``, ``inv_mass`` (N, dof),
    ``disp`` (N, 2) since the last rebuild, ``near``); ``stats`` the kernels' 4-tuple of the current forces;
    ``ctl`` (float64, C_SIZE), ``ictl`` (int64, I_SIZE) and ``carry`` (float64, K_SIZE) laid out in
    :mod:`jamkit.kernels.layout`. ``ops``: the kernel module whose kick, mix-drift and forces step the
    segment (default: this one), so that the Python segment runs over the numba kernels as the reference
    the compiled one is held to."""
    k = _SELF if ops is None else ops
    # Python floats from here on (the same doubles as the array's, cheaper to compute with).
    dt, alpha, dt_max, tol, floor, switch, e_limit, u_limit, rebuild_d2, f_inc, f_dec, alpha0, f_alpha = (
        float(ctl[c]) for c in (C_DT, C_ALPHA, C_DT_MAX, C_TOL, C_FLOOR, C_SWITCH, C_E_LIMIT, C_U_LIMIT,
                                C_REBUILD_D2, C_F_INC, C_F_DEC, C_ALPHA0, C_F_ALPHA))
    step, npos, entry = int(ictl[I_STEP]), int(ictl[I_NPOS]), int(ictl[I_ENTRY])
    max_steps, next_newton, n_min = int(ictl[I_MAX_STEPS]), int(ictl[I_NEXT_NEWTON]), int(ictl[I_N_MIN])
    damp_vel = vel if use_vel else None
    while True:
        if entry == ENTRY_AFTER_FORCES:  # the driver rebuilt the list and computed the forces: judge them
            entry = ENTRY_TOP
            if not (stats[0] <= e_limit and stats[3] <= u_limit):
                code = GUARD
                break
            step += 1
        if entry == ENTRY_TOP:
            power, v2, f2, mt, mr = k.kick(vel, force, inv_mass, dt)
            max_f2 = max(mt, mr)
            carry[K_POWER], carry[K_V2], carry[K_F2], carry[K_MAX_F2] = power, v2, f2, max_f2
            res = residual(max_f2, stats)
            if res.ratio <= tol or res.max_force <= floor:
                code = STOP
                break
            if step == max_steps:
                code = LIMIT
                break
            if _newton_due(ctl, ictl, int(stats[2]), res.ratio, step >= next_newton and res.ratio <= switch):
                code = NEWTON
                break
        else:
            power, v2, f2 = carry[K_POWER], carry[K_V2], carry[K_F2]
        if entry == ENTRY_AFTER_RESOLVE:
            dt = min(dt, dt_max)
            alpha *= f_alpha
        elif power > 0.0:
            npos += 1
            if npos > n_min:
                dt *= f_inc
                if dt > dt_max:
                    if ictl[I_PENDING] != 0:  # the driver asks the network for its sharp bound
                        code = PENDING
                        break
                    dt = min(dt, dt_max)
                alpha *= f_alpha
        else:
            # Uphill: (FIRE 2.0: half step back) stop, shrink dt, restart alpha (FIRE 2.0: after its delay).
            if ictl[I_BACKSTEP] != 0 and half_step_back(pos, vel, dq, disp, force, inv_mass, dt):
                ictl[I_N_BACK] += 1
                if frictional:  # the springs read the move back as their increment dq
                    force, springs, wall_springs, stats = k.frictional_forces(pos, vel, dq, radii, masses, pairs,
                                                                              springs, wall_springs, params, near)
                else:
                    force, stats = k.frictionless_forces(pos, damp_vel, radii, masses, pairs, params, near)
            npos = 0
            if step >= ictl[I_DELAY]:
                alpha = alpha0
                if dt * f_dec >= float(ctl[C_DT_MIN]):
                    dt *= f_dec
            vel[:] = 0.0
            _, v2, f2, _, _ = k.kick(vel, force, inv_mass, dt)
        entry = ENTRY_TOP
        c_f = alpha * math.sqrt(v2 / f2) if f2 > 0 else 0.0
        if k.mix_drift(pos, vel, force, 1.0 - alpha, c_f, dt, dq, disp) > rebuild_d2:
            code = REBUILD
            break
        if frictional:  # dq: written by every drift before the springs read it (zeroed once, by the driver)
            force, springs, wall_springs, stats = k.frictional_forces(pos, vel, dq, radii, masses, pairs, springs,
                                                                      wall_springs, params, near)
        else:
            force, stats = k.frictionless_forces(pos, damp_vel, radii, masses, pairs, params, near)
        if not (stats[0] <= e_limit and stats[3] <= u_limit):
            code = GUARD
            break
        step += 1
    ctl[C_DT], ctl[C_ALPHA] = dt, alpha
    ictl[I_STEP], ictl[I_NPOS], ictl[I_ENTRY] = step, npos, entry
    return code, force, springs, wall_springs, stats


_SELF = sys.modules[__name__]
