"""The fast kernel: the same arithmetic as ``numpy_ref``, as compiled loops (``@njit(cache=True)``).

Held equal to the reference by tests (forces and torques to 1e-12 relative). Loops accumulate in pair
order, so results are deterministic; they differ from the reference's bincount sums only by round-off.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from . import KIND_PERIODIC, P_KIND, P_KN, P_KNW, P_KS, P_KSW, P_MU, P_MUW, P_SIZE, P_XIN, P_XIT

NAME = "numba"


@njit(cache=True)
def _frictionless(pos, vel, has_vel, radii, masses, pairs, params):
    n = pos.shape[0]
    force = np.zeros((n, 2))
    kn = params[P_KN]
    xin = params[P_XIN] if has_vel else 0.0
    periodic = params[P_KIND] == KIND_PERIODIC
    side = params[P_SIZE]
    energy = 0.0
    fsum = 0.0
    ncont = 0
    umax = 0.0
    for p in range(pairs.shape[0]):
        i = pairs[p, 0]
        j = pairs[p, 1]
        dx = pos[j, 0] - pos[i, 0]
        dy = pos[j, 1] - pos[i, 1]
        if periodic:
            dx -= side * np.round(dx / side)
            dy -= side * np.round(dy / side)
        dsum = radii[i] + radii[j]
        d2 = dx * dx + dy * dy
        if d2 >= dsum * dsum:
            continue
        dist = math.sqrt(d2)
        u = dsum - dist
        nx = dx / dist
        ny = dy / dist
        fe = kn * u
        fn = fe
        if xin > 0.0:
            vn = (vel[j, 0] - vel[i, 0]) * nx + (vel[j, 1] - vel[i, 1]) * ny
            meff = masses[i] * masses[j] / (masses[i] + masses[j])
            fn -= 2.0 * xin * math.sqrt(meff * kn) * vn
        fx = fn * nx
        fy = fn * ny
        force[j, 0] += fx
        force[j, 1] += fy
        force[i, 0] -= fx
        force[i, 1] -= fy
        energy += 0.5 * kn * u * u
        fsum += fe
        ncont += 1
        if u / dsum > umax:
            umax = u / dsum
    if not periodic:
        knw = params[P_KNW]
        for k in range(n):
            rr = math.sqrt(pos[k, 0] ** 2 + pos[k, 1] ** 2)
            u = rr + radii[k] - side
            if u <= 0.0:
                continue
            wx = pos[k, 0] / rr if rr > 0 else 0.0
            wy = pos[k, 1] / rr if rr > 0 else 0.0
            fe = knw * u
            fw = fe
            if xin > 0.0:
                fw += 2.0 * xin * math.sqrt(masses[k] * knw) * (vel[k, 0] * wx + vel[k, 1] * wy)
            force[k, 0] -= fw * wx
            force[k, 1] -= fw * wy
            energy += 0.5 * knw * u * u
            fsum += fe
            ncont += 1
            if u / (2.0 * radii[k]) > umax:
                umax = u / (2.0 * radii[k])
    stats = np.empty(4)
    stats[0] = energy
    stats[1] = fsum
    stats[2] = ncont
    stats[3] = umax
    return force, stats


def frictionless_forces(pos, vel, radii, masses, pairs, params):
    if vel is None:
        return _frictionless(pos, pos, False, radii, masses, pairs, params)
    return _frictionless(pos, vel, True, radii, masses, pairs, params)


@njit(cache=True, inline="always")
def _tangential(zx, zy, ddx, ddy, vtx, vty, nx, ny, fn_el, ks, mu, gamma_t):
    # Rotate the spring onto the current tangent, keeping its length.
    zn = zx * nx + zy * ny
    px = zx - zn * nx
    py = zy - zn * ny
    old = math.sqrt(zx * zx + zy * zy)
    new = math.sqrt(px * px + py * py)
    s = old / new if new > 0.0 else 0.0
    zx = px * s
    zy = py * s
    dn = ddx * nx + ddy * ny
    zx += ddx - dn * nx
    zy += ddy - dn * ny
    ftx = ks * zx + gamma_t * vtx
    fty = ks * zy + gamma_t * vty
    limit = mu * fn_el
    mag = math.sqrt(ftx * ftx + fty * fty)
    if mag > limit:
        s = limit / mag
        ftx *= s
        fty *= s
        if ks > 0.0:
            zx = (ftx - gamma_t * vtx) / ks
            zy = (fty - gamma_t * vty) / ks
        else:
            zx = 0.0
            zy = 0.0
    return ftx, fty, zx, zy


@njit(cache=True)
def _frictional(pos, vel, dq, radii, masses, pairs, springs, wall_springs, params):
    n = pos.shape[0]
    force = np.zeros((n, 3))
    torque = np.zeros(n)
    new_springs = np.zeros_like(springs)
    new_wall = np.zeros_like(wall_springs)
    kn = params[P_KN]
    ks = params[P_KS]
    mu = params[P_MU]
    xin = params[P_XIN]
    xit = params[P_XIT]
    damped = xin > 0.0 or xit > 0.0
    periodic = params[P_KIND] == KIND_PERIODIC
    side = params[P_SIZE]
    energy = 0.0
    fsum = 0.0
    ncont = 0
    umax = 0.0
    for p in range(pairs.shape[0]):
        i = pairs[p, 0]
        j = pairs[p, 1]
        dx = pos[j, 0] - pos[i, 0]
        dy = pos[j, 1] - pos[i, 1]
        if periodic:
            dx -= side * np.round(dx / side)
            dy -= side * np.round(dy / side)
        dsum = radii[i] + radii[j]
        d2 = dx * dx + dy * dy
        if d2 >= dsum * dsum:
            continue
        dist = math.sqrt(d2)
        u = dsum - dist
        nx = dx / dist
        ny = dy / dist
        tx = -ny
        ty = nx
        ai = radii[i] - 0.5 * u
        aj = radii[j] - 0.5 * u
        rot = dq[j, 2] / radii[j] * aj + dq[i, 2] / radii[i] * ai
        ddx = dq[j, 0] - dq[i, 0] - rot * tx
        ddy = dq[j, 1] - dq[i, 1] - rot * ty
        fe = kn * u
        fn = fe
        vtx = 0.0
        vty = 0.0
        gamma_t = 0.0
        if damped:  # relative contact-point velocity, only needed by the dashpots
            vrot = vel[j, 2] / radii[j] * aj + vel[i, 2] / radii[i] * ai
            vx = vel[j, 0] - vel[i, 0] - vrot * tx
            vy = vel[j, 1] - vel[i, 1] - vrot * ty
            vn = vx * nx + vy * ny
            vtx = vx - vn * nx
            vty = vy - vn * ny
            meff = masses[i] * masses[j] / (masses[i] + masses[j])
            fn -= 2.0 * xin * math.sqrt(meff * kn) * vn
            gamma_t = 2.0 * xit * math.sqrt(meff * ks)
        ftx, fty, zx, zy = _tangential(springs[p, 0], springs[p, 1], ddx, ddy, vtx, vty,
                                       nx, ny, fe, ks, mu, gamma_t)
        new_springs[p, 0] = zx
        new_springs[p, 1] = zy
        fix = -fn * nx + ftx
        fiy = -fn * ny + fty
        force[i, 0] += fix
        force[i, 1] += fiy
        force[j, 0] -= fix
        force[j, 1] -= fiy
        cross = nx * fty - ny * ftx
        torque[i] += ai * cross
        torque[j] += aj * cross
        energy += 0.5 * kn * u * u + 0.5 * ks * (zx * zx + zy * zy)
        fsum += fe
        ncont += 1
        if u / dsum > umax:
            umax = u / dsum
    if not periodic:
        knw = params[P_KNW]
        ksw = params[P_KSW]
        muw = params[P_MUW]
        for k in range(n):
            rr = math.sqrt(pos[k, 0] ** 2 + pos[k, 1] ** 2)
            u = rr + radii[k] - side
            if u <= 0.0:
                continue
            wx = pos[k, 0] / rr if rr > 0 else 0.0
            wy = pos[k, 1] / rr if rr > 0 else 0.0
            wtx = -wy
            wty = wx
            a = radii[k] - 0.5 * u
            rot = dq[k, 2] / radii[k] * a
            ddx = -(dq[k, 0] + rot * wtx)
            ddy = -(dq[k, 1] + rot * wty)
            fe = knw * u
            fw = fe
            vtx = 0.0
            vty = 0.0
            gamma_t = 0.0
            if damped:
                vrot = vel[k, 2] / radii[k] * a
                vx = -(vel[k, 0] + vrot * wtx)
                vy = -(vel[k, 1] + vrot * wty)
                vn = vx * wx + vy * wy
                vtx = vx - vn * wx
                vty = vy - vn * wy
                fw -= 2.0 * xin * math.sqrt(masses[k] * knw) * vn
                gamma_t = 2.0 * xit * math.sqrt(masses[k] * ksw)
            ftx, fty, zx, zy = _tangential(wall_springs[k, 0], wall_springs[k, 1], ddx, ddy,
                                           vtx, vty, wx, wy, fe, ksw, muw, gamma_t)
            new_wall[k, 0] = zx
            new_wall[k, 1] = zy
            force[k, 0] += -fw * wx + ftx
            force[k, 1] += -fw * wy + fty
            torque[k] += a * (wx * fty - wy * ftx)
            energy += 0.5 * knw * u * u + 0.5 * ksw * (zx * zx + zy * zy)
            fsum += fe
            ncont += 1
            if u / (2.0 * radii[k]) > umax:
                umax = u / (2.0 * radii[k])
    for k in range(n):
        force[k, 2] = torque[k] / radii[k]
    stats = np.empty(4)
    stats[0] = energy
    stats[1] = fsum
    stats[2] = ncont
    stats[3] = umax
    return force, new_springs, new_wall, stats


def frictional_forces(pos, vel, dq, radii, masses, pairs, springs, wall_springs, params):
    return _frictional(pos, vel, dq, radii, masses, pairs, springs, wall_springs, params)


@njit(cache=True)
def _kick(vel, force, inv_mass, dt):
    power = 0.0
    v2 = 0.0
    f2 = 0.0
    maxt = 0.0
    maxr = 0.0
    n, dof = vel.shape
    for k in range(n):
        for c in range(dof):
            power += force[k, c] * vel[k, c]
            vel[k, c] += dt * force[k, c] * inv_mass[k, c]
            v2 += vel[k, c] * vel[k, c]
            f2 += force[k, c] * force[k, c]
        ft = force[k, 0] ** 2 + force[k, 1] ** 2
        if ft > maxt:
            maxt = ft
        if dof == 3 and force[k, 2] ** 2 > maxr:
            maxr = force[k, 2] ** 2
    return power, v2, f2, maxt, maxr


def kick(vel, force, inv_mass, dt):
    """FIRE power F.v (before the kick), then v += dt F / m in place; return power, |v|^2, |F|^2, max residuals."""
    return _kick(vel, force, inv_mass, dt)


@njit(cache=True)
def _mix_drift(pos, vel, force, c_v, c_f, dt, dq, disp):
    n, dof = vel.shape
    dmax = 0.0
    for k in range(n):
        for c in range(dof):
            vel[k, c] = c_v * vel[k, c] + c_f * force[k, c]
            dq[k, c] = vel[k, c] * dt
        pos[k, 0] += dq[k, 0]
        pos[k, 1] += dq[k, 1]
        disp[k, 0] += dq[k, 0]
        disp[k, 1] += dq[k, 1]
        d2 = disp[k, 0] ** 2 + disp[k, 1] ** 2
        if d2 > dmax:
            dmax = d2
    return dmax


def mix_drift(pos, vel, force, c_v, c_f, dt, dq, disp):
    """FIRE mixing v = c_v v + c_f F, then x += dt v in place; return the largest |disp|^2."""
    return _mix_drift(pos, vel, force, c_v, c_f, dt, dq, disp)
