"""The fast kernel: the same arithmetic as ``numpy_ref``, as compiled loops (``@njit(cache=True)``); and
FIRE's step segment compiled over them (:func:`fire_segment`, at the end of this module). Each rule is
written once on this side: the disk-wall rule (:func:`_walls` over :func:`_circle_rows`, shared by the
frictionless and frictional kernels) and the stopping rule (:func:`stop_test`).

Held equal to the reference by tests (forces and torques to 1e-12 relative). Loops accumulate in pair
order, so results are deterministic; they differ from the reference's bincount sums only by round-off.
The frictional pair loop runs in blocks of three passes (gather, the law as a SIMD loop, scatter in pair
order: :func:`_frictional_pairs`). From ``THREADS_MIN_N`` disks FIRE's segment runs in two chunks of disks
on numba's threads (:func:`chunk_split`, ``_frictionless_chunked``, ``_frictional_chunked``, ``_kick_chunked``,
``_mix_drift_chunked``: the same inlined loops over a chunk's disks and pairs); its bits depend on the
chunks, never on the thread count.
The entry points called from Python are compiled with ``nogil=True``: a second Python thread can run a
relaxation at the same time (tests/test_kernels.py).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from .layout import (  # noqa: F401  (the event codes and entry points, re-exported for the driver)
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
    ENTRY_AFTER_KICK,
    ENTRY_AFTER_RESOLVE,
    ENTRY_TOP,
    GUARD,
    I_BACKSTEP,
    I_CHUNKS,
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

NAME = "numba"

#: The one fast-math flag the frictional kernel uses: a * b + c may be fused into one multiply-add (FMA),
#: which rounds once instead of twice, so results move by round-off only (held to the NumPy reference at
#: 1e-12 by tests/test_kernels.py) and stay bit-identical run to run on one machine. It makes the
#: frictional kernel 21-25 % faster (benchmarks/kernel_ab.py); the frictionless one gained nothing
#: measurable, so it is left without. No reassociation (sums keep pair order) and
#: no finite-math assumption (the blow-up guard relies on NaN and inf propagating).
_CONTRACT = {"contract"}


#: Wall contacts per block of the walls' passes (gather, the circle's geometry and the frictional law as
#: loops with no branch, which compile to SIMD, then the scatter in the disks' order), as for the pairs.
WALL_BLOCK = 64
_W_ROWS = 20
# Rows of the walls' scratch (one flat array, rows at constant offsets, as the pairs'): what the gather
# reads per contact, the geometry (u, the outward normal w), and what the law leaves for the scatter.
(_W_X, _W_Y, _W_R, _W_U, _W_WX, _W_WY, _W_QX, _W_QY, _W_QW, _W_ZX, _W_ZY, _W_VX, _W_VY, _W_VW, _W_M,
 _W_FX, _W_FY, _W_TA, _W_SX, _W_SY) = (WALL_BLOCK * row for row in range(_W_ROWS))


@njit(cache=True, inline="always")
def _circle_rows(w, m, side):
    # The circle's wall geometry (jamkit.boundaries.circle.circle_wall_contacts) of m gathered disks: the
    # overlap u = |x| + r - R and the outward normal x / |x| (0 for a disk on the centre); u <= 0 means no
    # contact. No branch, so that the loop compiles to SIMD (it does, division check and all). Inlined, it
    # takes each kernel's flags, as this rule always did. tests/test_boundary_interface.py holds it to
    # Python's rule.
    for q in range(m):
        x = w[_W_X + q]
        y = w[_W_Y + q]
        rr = math.sqrt(x**2 + y**2)
        w[_W_U + q] = rr + w[_W_R + q] - side
        w[_W_WX + q] = x / rr if rr > 0 else 0.0
        w[_W_WY + q] = y / rr if rr > 0 else 0.0


@njit(cache=True, inline="always")
def _walls(force, new_wall, pos, vel, dq, inv_r, radii, masses, wall_springs, params, xin, xit, damped, frictional,
           a, b, ncont, umax, near, t0, t1):
    # Every disk-wall contact of the boundary, the one compiled wall rule of both kernels, for the disks
    # near[t0 .. t1 - 1]: ``near`` lists (ascending) every disk that may touch a wall before the next rebuild
    # (System.near_wall; all disks when a caller has none), a chunk's disks a range of it. In blocks of
    # WALL_BLOCK contacts, four passes: the gather (a circle: every listed disk; a box: each flat wall s with
    # u = w.x + r - c > 0, jamkit.boundaries.segments.segment_wall_contacts), the circle's geometry
    # (_circle_rows), the frictional law (_wall_rows), and the scatter in the disks' order with the
    # frictionless law (written there: as an inlined function taking arrays it cost 18 ns per contact, likely
    # the arrays' reference counts; sums a += u^2, b += u) or the frictional law's results (springs into
    # new_wall; sums a += K_nw u^2 / 2 + K_sw |z|^2 / 2, b += K_nw u). `frictional` is a constant at each
    # call, so the dead branch compiles away; inlined, the body takes its caller's fast-math flags. Returns
    # a, b, the number of contacts and the running max u / D. A disk in a box's corner touches two walls;
    # wall s's spring of disk k sits in columns 2 s, 2 s + 1. Why the list and the passes: the scalar wall
    # loop over all N disks took 13-21 % of a force call (N = 20000-2000) for 1-3 % of its contacts.
    circle = params[P_KIND] == KIND_CIRCLE
    knw = params[P_KNW]
    ksw = params[P_KSW]
    inv_ksw = 1.0 / ksw if ksw > 0.0 else 0.0
    nwall = 1 if circle else (params.shape[0] - P_WALLS) // 3
    w = np.zeros(_W_ROWS * WALL_BLOCK)
    row_k = np.empty(WALL_BLOCK, dtype=np.int64)
    row_s = np.empty(WALL_BLOCK, dtype=np.int64)
    t = t0
    s = 0  # the wall slot of disk near[t] the gather looks at next (a block may end between two of them)
    while t < t1:
        m = 0
        while t < t1 and m < WALL_BLOCK:
            k = near[t]
            slot = s
            s += 1
            if s == nwall:
                s = 0
                t += 1
            if circle:
                w[_W_X + m] = pos[k, 0]
                w[_W_Y + m] = pos[k, 1]
            else:
                wx = params[P_WALLS + 3 * slot]
                wy = params[P_WALLS + 3 * slot + 1]
                u = pos[k, 0] * wx + pos[k, 1] * wy - params[P_WALLS + 3 * slot + 2] + radii[k]
                if u <= 0.0:
                    continue
                w[_W_U + m] = u
                w[_W_WX + m] = wx
                w[_W_WY + m] = wy
            w[_W_R + m] = radii[k]
            row_k[m] = k
            row_s[m] = slot
            if frictional:
                w[_W_QX + m] = dq[k, 0]
                w[_W_QY + m] = dq[k, 1]
                w[_W_QW + m] = dq[k, 2] * inv_r[k]
                w[_W_ZX + m] = wall_springs[k, 2 * slot]
                w[_W_ZY + m] = wall_springs[k, 2 * slot + 1]
                if damped:
                    w[_W_VX + m] = vel[k, 0]
                    w[_W_VY + m] = vel[k, 1]
                    w[_W_VW + m] = vel[k, 2] * inv_r[k]
                    w[_W_M + m] = masses[k]
            m += 1
        if circle:
            _circle_rows(w, m, params[P_SIZE])
        if frictional:
            _wall_rows(w, m, knw, ksw, inv_ksw, params[P_MUW], xin, xit, damped)
        for q in range(m):
            u = w[_W_U + q]
            if u <= 0.0:
                continue
            k = row_k[q]
            if frictional:
                force[k, 0] += w[_W_FX + q]
                force[k, 1] += w[_W_FY + q]
                force[k, 2] += w[_W_TA + q] * inv_r[k]  # (a w) x (f_t t) = a f_t
                zx = w[_W_SX + q]
                zy = w[_W_SY + q]
                new_wall[k, 2 * row_s[q]] = zx
                new_wall[k, 2 * row_s[q] + 1] = zy
                a += 0.5 * knw * u * u + 0.5 * ksw * (zx * zx + zy * zy)
                b += knw * u
            else:  # the frictionless law (Eq. 1, the wall the second body): K_nw u and the normal dashpot
                wx = w[_W_WX + q]
                wy = w[_W_WY + q]
                fw = knw * u
                if xin > 0.0:
                    fw += 2.0 * xin * math.sqrt(masses[k] * knw) * (vel[k, 0] * wx + vel[k, 1] * wy)
                force[k, 0] -= fw * wx  # inwards
                force[k, 1] -= fw * wy
                a += u * u
                b += u
            ncont += 1
            rk = w[_W_R + q]
            if u > umax * (2.0 * rk):
                umax = u / (2.0 * rk)
    return a, b, ncont, umax


@njit(cache=True, inline="always")
def _frictionless_pairs(force, pos, vel, has_vel, radii, masses, pairs, params, lo, hi, cross, split, cross_j,
                        cross_f):
    # Speed notes (same physics and formulas as numpy_ref; results differ only by round-off):
    # the force on i is summed in registers while consecutive pairs share i (the Verlet list is sorted
    # by i; any order stays correct, the partial sum is flushed when i changes); one division per
    # contact (1/|x|); energy and normal-force sums are accumulated as sum u^2 and sum u; disks far from
    # the wall skip the square root. Pairs lo .. hi - 1; with `cross`, a pair whose j >= split leaves F_j
    # in cross_j, cross_f (pair order) for the caller to add: another chunk owns disk j. (The serial
    # kernel passes the constant False: its loop compiles without the test, 2-3 % faster.)
    kn = params[P_KN]
    xin = params[P_XIN] if has_vel else 0.0
    periodic = params[P_KIND] == KIND_PERIODIC
    side = params[P_SIZE]
    usq = 0.0
    usum = 0.0
    ncont = 0
    umax = 0.0
    ncross = 0
    cur = -1
    fix = 0.0
    fiy = 0.0
    xi = 0.0
    yi = 0.0
    ri = 0.0
    for p in range(lo, hi):
        i = pairs[p, 0]
        j = pairs[p, 1]
        if i != cur:
            if cur >= 0:
                force[cur, 0] += fix
                force[cur, 1] += fiy
            cur = i
            fix = 0.0
            fiy = 0.0
            xi = pos[i, 0]
            yi = pos[i, 1]
            ri = radii[i]
        dx = pos[j, 0] - xi
        dy = pos[j, 1] - yi
        if periodic:
            dx -= side * np.round(dx / side)
            dy -= side * np.round(dy / side)
        dsum = ri + radii[j]
        d2 = dx * dx + dy * dy
        if d2 >= dsum * dsum:
            continue
        dist = math.sqrt(d2)
        u = dsum - dist
        inv = 1.0 / dist
        nx = dx * inv
        ny = dy * inv
        fn = kn * u
        if xin > 0.0:
            vn = (vel[j, 0] - vel[i, 0]) * nx + (vel[j, 1] - vel[i, 1]) * ny
            meff = masses[i] * masses[j] / (masses[i] + masses[j])
            fn -= 2.0 * xin * math.sqrt(meff * kn) * vn
        fx = fn * nx
        fy = fn * ny
        if cross and j >= split:
            cross_j[ncross] = j
            cross_f[ncross, 0] = fx
            cross_f[ncross, 1] = fy
            ncross += 1
        else:
            force[j, 0] += fx
            force[j, 1] += fy
        fix -= fx
        fiy -= fy
        usq += u * u
        usum += u
        ncont += 1
        if u > umax * dsum:
            umax = u / dsum
    if cur >= 0:
        force[cur, 0] += fix
        force[cur, 1] += fiy
    return usq, usum, ncont, umax, ncross


@njit(cache=True, nogil=True)
def _frictionless(pos, vel, has_vel, radii, masses, pairs, near, params):
    n = pos.shape[0]
    force = np.zeros((n, 2))
    nothing = np.zeros(0, dtype=np.int64)
    usq, usum, ncont, umax, _ = _frictionless_pairs(force, pos, vel, has_vel, radii, masses, pairs, params, 0,
                                                    pairs.shape[0], False, n, nothing, force)
    energy = 0.5 * params[P_KN] * usq
    fsum = params[P_KN] * usum
    if params[P_KIND] != KIND_PERIODIC:
        xin = params[P_XIN] if has_vel else 0.0
        usq, usum, ncont, umax = _walls_frictionless(force, pos, vel, radii, masses, params, xin, ncont, umax, near,
                                                     0, near.shape[0])
        energy += 0.5 * params[P_KNW] * usq
        fsum += params[P_KNW] * usum
    # A tuple of floats: cheaper to unpack in the Python loop than a small array.
    return force, (energy, fsum, float(ncont), umax)


@njit(cache=True, inline="always")
def chunk_split(pairs, n):
    """Where the list splits into two chunks of disks, 0 .. N/2 - 1 and N/2 .. N - 1: the first pair whose i
    is in the second half, or -1 when the list is not sorted by i with i < j (then the chunks' disks would
    not be their own; such a list runs serially)."""
    half = n // 2
    start = pairs.shape[0]
    for p in range(pairs.shape[0]):
        i = pairs[p, 0]
        if i >= pairs[p, 1] or (p > 0 and i < pairs[p - 1, 0]):
            return -1
        if i >= half and start == pairs.shape[0]:
            start = p
    return start


@njit(cache=True, inline="always")
def _add_cross(force, cross_j, cross_f, count):
    # The terms chunk 0 left for chunk 1's disks, in pair order, each row's columns in order (both kernels).
    for q in range(count):
        for col in range(force.shape[1]):
            force[cross_j[q], col] += cross_f[q, col]


@njit(cache=True, nogil=True, parallel=True)
def _frictionless_chunked(pos, vel, has_vel, radii, masses, pairs, near, params, start, cross_j, cross_f):
    # _frictionless in two chunks on numba's threads (prange): chunk c owns disks c N/2 .. (c + 1) N/2 - 1 and
    # the pairs whose i it owns (pairs 0 .. start - 1, start .. M - 1; chunk_split), writes only its own
    # disks' forces and leaves the other chunk's F_j in cross_j, cross_f (only chunk 0 can: j > i), added
    # after both. Sums: chunk 0's, then chunk 1's. So the bits depend on the chunks, not on the thread
    # count; they differ from the serial kernel's by round-off (another order of additions).
    n = pos.shape[0]
    half = n // 2
    wsplit = np.searchsorted(near, half)  # near[:wsplit] are chunk 0's disks
    force = np.empty((n, 2))
    sums = np.zeros((2, 7))
    xin = params[P_XIN] if has_vel else 0.0
    for c in prange(2):
        k0 = 0 if c == 0 else half
        k1 = half if c == 0 else n
        force[k0:k1] = 0.0  # first touched by the thread that writes it
        usq, usum, ncont, umax, ncross = _frictionless_pairs(force, pos, vel, has_vel, radii, masses, pairs,
                                                             params, 0 if c == 0 else start,
                                                             start if c == 0 else pairs.shape[0], c == 0,
                                                             half, cross_j, cross_f)
        wsq, wsum = 0.0, 0.0
        if params[P_KIND] != KIND_PERIODIC:
            wsq, wsum, ncont, umax = _walls_frictionless(force, pos, vel, radii, masses, params, xin, ncont, umax,
                                                         near, 0 if c == 0 else wsplit,
                                                         wsplit if c == 0 else near.shape[0])
        sums[c, 0], sums[c, 1], sums[c, 2], sums[c, 3] = usq, usum, ncont, umax
        sums[c, 4], sums[c, 5], sums[c, 6] = ncross, wsq, wsum
    _add_cross(force, cross_j, cross_f, int(sums[0, 4]))
    energy = 0.5 * params[P_KN] * (sums[0, 0] + sums[1, 0]) + 0.5 * params[P_KNW] * (sums[0, 5] + sums[1, 5])
    fsum = params[P_KN] * (sums[0, 1] + sums[1, 1]) + params[P_KNW] * (sums[0, 6] + sums[1, 6])
    return force, (energy, fsum, sums[0, 2] + sums[1, 2], max(sums[0, 3], sums[1, 3]))


def frictionless_forces(pos, vel, radii, masses, pairs, params, near=None):
    """Frictionless contact forces (N, 2) and stats (energy, sum K_n u, contacts, max u/D) of the disks at
    ``pos`` (N, 2) over the Verlet list ``pairs`` (M, 2), with the law and boundary in ``params``: per
    contact F_j = -F_i = (K_n u - gamma_n v_n) n (Eq. 1; n from i to j), the dashpot only when ``vel``
    (N, >= 2) is given and xi_n > 0; walls by the same law, for the disks ``near`` (ascending indices of
    every disk that may touch a wall: :func:`jamkit.neighbors.near_wall`; None, all). Units K_n d_S
    (energy K_n d_S^2). Compiled twin of :func:`jamkit.kernels.numpy_ref.frictionless_forces`."""
    near = _all_disks(pos.shape[0]) if near is None else near
    if vel is None:
        return _frictionless(pos, pos, False, radii, masses, pairs, near, params)
    return _frictionless(pos, vel, True, radii, masses, pairs, near, params)


def _all_disks(n):
    """The near-wall list of a caller without one: every disk, 0 .. n - 1."""
    return np.arange(n, dtype=np.int64)


@njit(cache=True, inline="always", fastmath=_CONTRACT)
def _tangential(zx, zy, ddx, ddy, vt, tx, ty, fe, ks, inv_ks, mu, gamma_t):
    # The tangential law (Eqs. 2-4) along the tangent t, the arithmetic of numpy_ref._tangential: in 2D
    # the tangent is one line, so the spring is its signed length zs along t. Rotated onto t, z keeps its
    # length: sign(z.t) |z| (0 for z = 0, a new contact); advanced by the slip dd.t; the force
    # f_t = K_s zs + gamma_t v_t capped at mu K_n u, the spring then (f_t - gamma_t v_t) / K_s. Why this
    # form: one square root and no division per contact made the frictional kernel 0.81-0.90x the time of
    # the vector rotation it replaced (sqrt(|z|^2 / |p|^2); benchmarks/README.md, issue 27).
    # Returns (f_t . t on i, zs).
    zt = zx * tx + zy * ty
    zs = ddx * tx + ddy * ty
    if zt != 0.0:
        zs += math.copysign(math.sqrt(zx * zx + zy * zy), zt)
    fts = ks * zs + gamma_t * vt
    limit = mu * fe
    if abs(fts) > limit:
        fts = math.copysign(limit, fts)
        zs = (fts - gamma_t * vt) * inv_ks
    return fts, zs


@njit(cache=True, inline="always", fastmath=_CONTRACT)
def _wall_rows(w, m, knw, ksw, inv_ksw, muw, xin, xit, damped):
    # The frictional disk-wall law of m gathered contacts (overlap u, outward normal w, tangential spring z),
    # the same for the circle and for flat walls: the wall is the second body at rest, lever a = r - u / 2
    # (Eq. 2), the tangential law of _tangential. Leaves the force on the disk, a f_t (its torque) and the new
    # spring; rows out of contact (u <= 0) are computed and left unread. The dashpot terms are selected, not
    # branched on, and the selects give the undamped law's exact values (f_w = K_nw u, v_t = gamma_t = 0), so
    # the loop compiles to SIMD.
    for q in range(m):
        u = w[_W_U + q]
        wx = w[_W_WX + q]
        wy = w[_W_WY + q]
        wtx = -wy
        wty = wx
        a = w[_W_R + q] - 0.5 * u
        rot = w[_W_QW + q] * a
        ddx = -(w[_W_QX + q] + rot * wtx)
        ddy = -(w[_W_QY + q] + rot * wty)
        fe = knw * u
        vrot = w[_W_VW + q] * a
        vx = -(w[_W_VX + q] + vrot * wtx)
        vy = -(w[_W_VY + q] + vrot * wty)
        vn = vx * wx + vy * wy
        vt = vx * wtx + vy * wty if damped else 0.0
        fw = fe - 2.0 * xin * math.sqrt(w[_W_M + q] * knw) * vn if damped else fe
        gamma_t = 2.0 * xit * math.sqrt(w[_W_M + q] * ksw) if damped else 0.0
        fts, zs = _tangential(w[_W_ZX + q], w[_W_ZY + q], ddx, ddy, vt, wtx, wty, fe, ksw, inv_ksw, muw, gamma_t)
        w[_W_FX + q] = -fw * wx + fts * wtx
        w[_W_FY + q] = -fw * wy + fts * wty
        w[_W_TA + q] = a * fts
        w[_W_SX + q] = zs * wtx
        w[_W_SY + q] = zs * wty


@njit(cache=True, fastmath=_CONTRACT)
def _walls_frictional(force, new_wall, pos, vel, dq, inv_r, radii, masses, wall_springs, params, xin, xit, damped,
                      a, b, ncont, umax, near, t0, t1):
    # The frictional kernel's walls (_walls with friction, FMA contraction on), a function of its own: the
    # pair loop of _frictional compiles without the wall code inlined beside it (two inlined copies, one per
    # boundary kind, measured 6-9 % slower per contact). Every function the walls call is inlined, and these
    # two functions carry their callers' error model: numba compiles a called function with flags of the
    # first caller that compiles it (numba issue 7168), so a function shared by the two kernels, or one whose
    # flags differ from its callers', rounds by whichever caller a process compiled first. Both happened
    # (tests/test_compile_order.py): the compile order changed a run's bits.
    return _walls(force, new_wall, pos, vel, dq, inv_r, radii, masses, wall_springs, params, xin, xit, damped,
                  True, a, b, ncont, umax, near, t0, t1)


@njit(cache=True)
def _walls_frictionless(force, pos, vel, radii, masses, params, xin, ncont, umax, near, t0, t1):
    # The frictionless kernel's walls (_walls without friction, no fast-math flags), as _walls_frictional.
    empty = np.zeros((0, 2))
    return _walls(force, empty, pos, vel, pos, radii, radii, masses, empty, params, xin, 0.0, False, False, 0.0,
                  0.0, ncont, umax, near, t0, t1)


#: Pairs per block of the frictional pair loop's three passes (gather, law, scatter): a block's scratch,
#: _ROWS rows of this many floats (24.6 kB), stays in the first-level cache.
FRICTION_BLOCK = 128
_ROWS = 24
# Rows of the scratch: what the gather pass reads per pair, and what the law pass leaves for the scatter.
# One flat array with each row at a constant offset: the law's loop then needs no run-time overlap check
# between its rows (two arrays, or rows of a 2D array, needed too many and kept it scalar).
(_G_DX, _G_DY, _G_RI, _G_RJ, _G_QX, _G_QY, _G_WI, _G_WJ, _G_ZX, _G_ZY, _G_VX, _G_VY, _G_VI, _G_VJ, _G_MEFF,
 _O_ON, _O_FX, _O_FY, _O_TI, _O_TJ, _O_U, _O_ZS, _O_SX, _O_SY) = (FRICTION_BLOCK * row for row in range(_ROWS))


@njit(cache=True, inline="always")
def _gather_pairs(w, pos, vel, dq, inv_r, radii, masses, pairs, springs, lo, m, periodic, side, damped):
    # The gather pass: what the contact law needs of pairs lo .. lo + m - 1, one row per quantity (the law's
    # loop then reads contiguous rows and compiles to SIMD; gathers, or the springs' (M, 2) rows, in its loop
    # kept it scalar). Undamped, the velocity rows stay the zeros the caller wrote once.
    cur = -1
    xi = 0.0
    yi = 0.0
    ri = 0.0
    qix = 0.0
    qiy = 0.0
    wi = 0.0
    for q in range(m):
        i = pairs[lo + q, 0]
        j = pairs[lo + q, 1]
        if i != cur:
            cur = i
            xi = pos[i, 0]
            yi = pos[i, 1]
            ri = radii[i]
            qix = dq[i, 0]
            qiy = dq[i, 1]
            wi = dq[i, 2] * inv_r[i]
        dx = pos[j, 0] - xi
        dy = pos[j, 1] - yi
        if periodic:
            dx -= side * np.round(dx / side)
            dy -= side * np.round(dy / side)
        w[_G_DX + q] = dx
        w[_G_DY + q] = dy
        w[_G_RI + q] = ri
        w[_G_RJ + q] = radii[j]
        w[_G_QX + q] = dq[j, 0] - qix
        w[_G_QY + q] = dq[j, 1] - qiy
        w[_G_WI + q] = wi  # d theta_i
        w[_G_WJ + q] = dq[j, 2] * inv_r[j]
        w[_G_ZX + q] = springs[lo + q, 0]
        w[_G_ZY + q] = springs[lo + q, 1]
        if damped:  # relative velocities and the effective mass, only needed by the dashpots
            w[_G_VX + q] = vel[j, 0] - vel[i, 0]
            w[_G_VY + q] = vel[j, 1] - vel[i, 1]
            w[_G_VI + q] = vel[i, 2] * inv_r[i]
            w[_G_VJ + q] = vel[j, 2] * inv_r[j]
            w[_G_MEFF + q] = masses[i] * masses[j] / (masses[i] + masses[j])


@njit(cache=True, fastmath=_CONTRACT, error_model="numpy")
def _frictional_law(w, m, kn, ks, inv_ks, mu, xin, xit):
    # The disk-disk frictional law (Eqs. 1-4) of m gathered pairs with no branch, so that the loop compiles
    # to SIMD: a pair out of contact gets zero force and spring (and _O_ON = 0); the dashpot terms are always
    # computed, exactly zero when undamped (zero velocities and effective masses: f - 0 = f, K_s z + 0 = K_s
    # z under FMA). error_model="numpy": a division by zero gives inf / nan (caught by the blow-up guard)
    # instead of a per-division check, which also kept the loop scalar. Lever arms a = r - u / 2; the
    # spring along the tangent as in _tangential.
    for q in range(m):
        dx = w[_G_DX + q]
        dy = w[_G_DY + q]
        ri = w[_G_RI + q]
        rj = w[_G_RJ + q]
        dsum = ri + rj
        d2 = dx * dx + dy * dy
        on = d2 < dsum * dsum
        dist = math.sqrt(d2)
        u = dsum - dist
        inv = 1.0 / dist
        nx = dx * inv
        ny = dy * inv
        tx = -ny
        ty = nx
        ai = ri - 0.5 * u
        aj = rj - 0.5 * u
        rot = w[_G_WJ + q] * aj + w[_G_WI + q] * ai
        ddx = w[_G_QX + q] - rot * tx
        ddy = w[_G_QY + q] - rot * ty
        fe = kn * u
        vrot = w[_G_VJ + q] * aj + w[_G_VI + q] * ai  # the relative contact-point velocity, for the dashpots
        vx = w[_G_VX + q] - vrot * tx
        vy = w[_G_VY + q] - vrot * ty
        vn = vx * nx + vy * ny
        vt = vx * tx + vy * ty
        meff = w[_G_MEFF + q]
        fn = fe - 2.0 * xin * math.sqrt(meff * kn) * vn
        gamma_t = 2.0 * xit * math.sqrt(meff * ks)
        fts, zs = _tangential(w[_G_ZX + q], w[_G_ZY + q], ddx, ddy, vt, tx, ty, fe, ks, inv_ks, mu, gamma_t)
        if not on:
            fn = 0.0
            fts = 0.0
            zs = 0.0
        w[_O_SX + q] = zs * tx if on else 0.0  # +0.0 out of contact, as before (0 * t may be -0.0)
        w[_O_SY + q] = zs * ty if on else 0.0
        w[_O_ON + q] = 1.0 if on else 0.0
        w[_O_FX + q] = -fn * nx + fts * tx
        w[_O_FY + q] = -fn * ny + fts * ty
        w[_O_TI + q] = ai * fts  # torques a (n x f_t t) = a f_t on both disks
        w[_O_TJ + q] = aj * fts
        w[_O_U + q] = u
        w[_O_ZS + q] = zs


@njit(cache=True, inline="always", fastmath=_CONTRACT)
def _frictional_pairs(force, new_springs, pos, vel, dq, inv_r, radii, masses, pairs, springs, params, lo, hi,
                      cross, split, cross_j, cross_f):
    # Pairs lo .. hi - 1 in blocks of FRICTION_BLOCK, three passes each: gather (_gather_pairs), the law
    # (_frictional_law, SIMD), scatter (here, in pair order). The scatter keeps the speed notes of
    # _frictionless: per-i partial sums in registers while consecutive pairs share i, torques accumulated
    # directly as tau / r in the force's third column; `cross` and split as in _frictionless_pairs (cross_f's
    # columns: F_x, F_y, tau / r of disk j). Why three passes: the law's loop is SIMD (8 pairs at a time with
    # AVX-512) only over contiguous rows; with the walls' early exit the frictional kernel takes 0.74-0.76x the
    # time of the one loop this replaced at N = 2000, 0.95x at 20000 (benchmarks/README.md, issue 27).
    kn = params[P_KN]
    ks = params[P_KS]
    inv_ks = 1.0 / ks if ks > 0.0 else 0.0
    xin = params[P_XIN]
    xit = params[P_XIT]
    damped = xin > 0.0 or xit > 0.0
    w = np.zeros(_ROWS * FRICTION_BLOCK)
    usq = 0.0
    zsq = 0.0
    usum = 0.0
    ncont = 0
    umax = 0.0
    cur = -1
    fix_acc = 0.0
    fiy_acc = 0.0
    ti_acc = 0.0
    ncross = 0
    for b in range(lo, hi, FRICTION_BLOCK):
        m = min(FRICTION_BLOCK, hi - b)
        _gather_pairs(w, pos, vel, dq, inv_r, radii, masses, pairs, springs, b, m, params[P_KIND] == KIND_PERIODIC,
                      params[P_SIZE], damped)
        _frictional_law(w, m, kn, ks, inv_ks, params[P_MU], xin, xit)
        for q in range(m):
            new_springs[b + q, 0] = w[_O_SX + q]
            new_springs[b + q, 1] = w[_O_SY + q]
            if w[_O_ON + q] == 0.0:
                continue
            i = pairs[b + q, 0]
            j = pairs[b + q, 1]
            if i != cur:
                if cur >= 0:
                    force[cur, 0] += fix_acc
                    force[cur, 1] += fiy_acc
                    force[cur, 2] += ti_acc * inv_r[cur]
                cur = i
                fix_acc = 0.0
                fiy_acc = 0.0
                ti_acc = 0.0
            fix = w[_O_FX + q]
            fiy = w[_O_FY + q]
            fix_acc += fix
            fiy_acc += fiy
            ti_acc += w[_O_TI + q]
            if cross and j >= split:
                cross_j[ncross] = j
                cross_f[ncross, 0] = -fix
                cross_f[ncross, 1] = -fiy
                cross_f[ncross, 2] = w[_O_TJ + q] * inv_r[j]
                ncross += 1
            else:
                force[j, 0] -= fix
                force[j, 1] -= fiy
                force[j, 2] += w[_O_TJ + q] * inv_r[j]
            u = w[_O_U + q]
            zs = w[_O_ZS + q]
            usq += u * u
            zsq += zs * zs
            usum += u
            ncont += 1
            dsum = w[_G_RI + q] + w[_G_RJ + q]
            if u > umax * dsum:
                umax = u / dsum
    if cur >= 0:
        force[cur, 0] += fix_acc
        force[cur, 1] += fiy_acc
        force[cur, 2] += ti_acc * inv_r[cur]
    return usq, zsq, usum, ncont, umax, ncross


@njit(cache=True, nogil=True, fastmath=_CONTRACT)
def _frictional(pos, vel, dq, radii, masses, pairs, near, springs, wall_springs, params):
    n = pos.shape[0]
    force = np.zeros((n, 3))
    inv_r = 1.0 / radii
    new_springs = np.zeros_like(springs)
    new_wall = np.zeros_like(wall_springs)
    nothing = np.zeros(0, dtype=np.int64)
    usq, zsq, usum, ncont, umax, _ = _frictional_pairs(force, new_springs, pos, vel, dq, inv_r, radii, masses,
                                                       pairs, springs, params, 0, pairs.shape[0], False, n,
                                                       nothing, force)
    energy = 0.5 * params[P_KN] * usq + 0.5 * params[P_KS] * zsq
    fsum = params[P_KN] * usum
    kind = params[P_KIND]
    if kind != KIND_PERIODIC:
        # The circle's sums continue the pairs', a box's start from zero and are added once (the orders of
        # the kernel's first version, kept bit for bit).
        circle = kind == KIND_CIRCLE
        xin, xit = params[P_XIN], params[P_XIT]
        e, f, ncont, umax = _walls_frictional(force, new_wall, pos, vel, dq, inv_r, radii, masses, wall_springs,
                                              params, xin, xit, xin > 0.0 or xit > 0.0, energy if circle else 0.0,
                                              fsum if circle else 0.0, ncont, umax, near, 0, near.shape[0])
        if circle:
            energy = e
            fsum = f
        else:
            energy += e
            fsum += f
    # A tuple of floats: cheaper to unpack in the Python loop than a small array.
    return force, new_springs, new_wall, (energy, fsum, float(ncont), umax)


@njit(cache=True, nogil=True, parallel=True, fastmath=_CONTRACT)
def _frictional_chunked(pos, vel, dq, radii, masses, pairs, near, springs, wall_springs, params, start, cross_j,
                        cross_f):
    # _frictional in the two chunks of _frictionless_chunked (each chunk's walls continue its pairs' sums;
    # chunk 0's sums, then chunk 1's): the springs of a pair are written by the chunk that owns its i.
    n = pos.shape[0]
    half = n // 2
    wsplit = np.searchsorted(near, half)
    force = np.empty((n, 3))
    inv_r = 1.0 / radii
    new_springs = np.zeros_like(springs)
    new_wall = np.zeros_like(wall_springs)
    sums = np.zeros((2, 5))
    xin, xit = params[P_XIN], params[P_XIT]
    for c in prange(2):
        k0 = 0 if c == 0 else half
        k1 = half if c == 0 else n
        force[k0:k1] = 0.0
        usq, zsq, usum, ncont, umax, ncross = _frictional_pairs(force, new_springs, pos, vel, dq, inv_r, radii,
                                                                masses, pairs, springs, params,
                                                                0 if c == 0 else start,
                                                                start if c == 0 else pairs.shape[0], c == 0,
                                                                half, cross_j, cross_f)
        e = 0.5 * params[P_KN] * usq + 0.5 * params[P_KS] * zsq
        f = params[P_KN] * usum
        if params[P_KIND] != KIND_PERIODIC:
            e, f, ncont, umax = _walls_frictional(force, new_wall, pos, vel, dq, inv_r, radii, masses,
                                                  wall_springs, params, xin, xit, xin > 0.0 or xit > 0.0, e, f,
                                                  ncont, umax, near, 0 if c == 0 else wsplit,
                                                  wsplit if c == 0 else near.shape[0])
        sums[c, 0], sums[c, 1], sums[c, 2], sums[c, 3], sums[c, 4] = e, f, ncont, umax, ncross
    _add_cross(force, cross_j, cross_f, int(sums[0, 4]))
    return force, new_springs, new_wall, (sums[0, 0] + sums[1, 0], sums[0, 1] + sums[1, 1],
                                          sums[0, 2] + sums[1, 2], max(sums[0, 3], sums[1, 3]))


def frictional_forces(pos, vel, dq, radii, masses, pairs, springs, wall_springs, params, near=None):
    """Frictional generalised forces (N, 3: F_x, F_y, tau / r), the updated ``springs`` (M, 2) and
    ``wall_springs`` (N, 2 S) and the stats of the disks at ``pos`` after the increment ``dq`` (N, 3):
    normal law Eq. 1, tangential springs rotated onto the tangent, advanced by the tangential slip and
    capped at mu K_n u (Eqs. 2-4, lever arms r - u/2); walls by the same law with their own K, mu. Units
    K_n d_S; ``near`` as in :func:`frictionless_forces`. Compiled twin of
    :func:`jamkit.kernels.numpy_ref.frictional_forces`."""
    near = _all_disks(pos.shape[0]) if near is None else near
    return _frictional(pos, vel, dq, radii, masses, pairs, near, springs, wall_springs, params)


@njit(cache=True, inline="always")
def _kick_disks(vel, force, inv_mass, dt, k0, k1):
    power = 0.0
    v2 = 0.0
    f2 = 0.0
    maxt = 0.0
    maxr = 0.0
    dof = vel.shape[1]
    # Columns unrolled (dof is 2 or 3) and one add per disk on each reduction chain: the loop is bound by
    # the latency of these sums, not by memory. Disks k0 .. k1 - 1.
    for k in range(k0, k1):
        f0 = force[k, 0]
        f1 = force[k, 1]
        v0 = vel[k, 0]
        v1 = vel[k, 1]
        pw = f0 * v0 + f1 * v1
        v0 += dt * f0 * inv_mass[k, 0]
        v1 += dt * f1 * inv_mass[k, 1]
        vel[k, 0] = v0
        vel[k, 1] = v1
        vv = v0 * v0 + v1 * v1
        ft = f0 * f0 + f1 * f1
        ff = ft
        if dof == 3:
            f3 = force[k, 2]
            v3 = vel[k, 2]
            pw += f3 * v3
            v3 += dt * f3 * inv_mass[k, 2]
            vel[k, 2] = v3
            vv += v3 * v3
            fr = f3 * f3
            ff += fr
            if fr > maxr:
                maxr = fr
        power += pw
        v2 += vv
        f2 += ff
        if ft > maxt:
            maxt = ft
    return power, v2, f2, maxt, maxr


@njit(cache=True, nogil=True)
def _kick(vel, force, inv_mass, dt):
    return _kick_disks(vel, force, inv_mass, dt, 0, vel.shape[0])


@njit(cache=True, nogil=True, parallel=True)
def _kick_chunked(vel, force, inv_mass, dt):
    # _kick on the two chunks' disks (as _frictionless_chunked), the sums chunk 0's plus chunk 1's.
    n = vel.shape[0]
    out = np.zeros((2, 5))
    for c in prange(2):
        out[c, 0], out[c, 1], out[c, 2], out[c, 3], out[c, 4] = _kick_disks(vel, force, inv_mass, dt,
                                                                            c * (n // 2), n if c else n // 2)
    return (out[0, 0] + out[1, 0], out[0, 1] + out[1, 1], out[0, 2] + out[1, 2], max(out[0, 3], out[1, 3]),
            max(out[0, 4], out[1, 4]))


def kick(vel, force, inv_mass, dt):
    """FIRE power F.v (before the kick), then v += dt F / m in place; return power, |v|^2, |F|^2, max residuals."""
    return _kick(vel, force, inv_mass, dt)


@njit(cache=True, inline="always")
def _drift_disks(pos, vel, force, c_v, c_f, dt, dq, disp, k0, k1):
    dof = vel.shape[1]
    dmax = 0.0
    for k in range(k0, k1):
        v0 = c_v * vel[k, 0] + c_f * force[k, 0]
        v1 = c_v * vel[k, 1] + c_f * force[k, 1]
        vel[k, 0] = v0
        vel[k, 1] = v1
        q0 = v0 * dt
        q1 = v1 * dt
        if dof == 3:  # only the frictional kernel reads dq (its springs); frictionless scenes skip the store
            dq[k, 0] = q0
            dq[k, 1] = q1
            v3 = c_v * vel[k, 2] + c_f * force[k, 2]
            vel[k, 2] = v3
            dq[k, 2] = v3 * dt
        pos[k, 0] += q0
        pos[k, 1] += q1
        a = disp[k, 0] + q0
        b = disp[k, 1] + q1
        disp[k, 0] = a
        disp[k, 1] = b
        d2 = a * a + b * b
        if d2 > dmax:
            dmax = d2
    return dmax


@njit(cache=True, nogil=True)
def _mix_drift(pos, vel, force, c_v, c_f, dt, dq, disp):
    return _drift_disks(pos, vel, force, c_v, c_f, dt, dq, disp, 0, vel.shape[0])


@njit(cache=True, nogil=True, parallel=True)
def _mix_drift_chunked(pos, vel, force, c_v, c_f, dt, dq, disp):
    # _mix_drift on the two chunks' disks: element by element the same arithmetic, and a max of the two
    # chunks' maxima, so bit for bit the serial result.
    n = vel.shape[0]
    out = np.zeros(2)
    for c in prange(2):
        out[c] = _drift_disks(pos, vel, force, c_v, c_f, dt, dq, disp, c * (n // 2), n if c else n // 2)
    return max(out[0], out[1])


def mix_drift(pos, vel, force, c_v, c_f, dt, dq, disp):
    """FIRE mixing v = c_v v + c_f F, then x += dt v in place (and dq = dt v with spins, the increment the
    frictional kernel's springs read; frictionless dq is left as it is); return the largest |disp|^2."""
    return _mix_drift(pos, vel, force, c_v, c_f, dt, dq, disp)


# --- FIRE's step segment ----------------------------------------------------------------------------
# In this module rather than its own: numba's on-disk cache is keyed by the source file alone, so a
# compiled caller in another file would keep running the old kernels after an edit here.
#
# FIRE's ordinary steps compiled: many steps per call to Python, the arithmetic of the Python segment
# (jamkit.kernels.numpy_ref.fire_segment) and its order. The one driver, jamkit.relax.fire.fire, calls a
# kernel's segment and handles the events it returns (codes and entry points in jamkit.kernels.layout):
# the Newton finish, the pending stability bound, rebuilds, the step limit, the guard and stopping. Every
# floating-point operation is the Python segment's, in the same order (no fast-math here), so the
# trajectory is bit-identical to it over the same force kernels: tests/test_fire_loop.py holds that (steps,
# positions, velocities, springs).


@njit(cache=True, inline="always")
def stop_test(max_f2, fsum, ncont, tol, floor):
    """The stopping rule, compiled (the arithmetic of :func:`jamkit.kernels.stopping.residual` and
    :func:`~jamkit.kernels.stopping.stop_reason`): from the largest squared residual force ``max_f2``,
    the sum of elastic normal forces ``fsum`` and the contact count ``ncont``, return (ratio, stop) with
    ratio = sqrt(max_f2) / f̄ (inf when f̄ = sum / ncont = 0) and stop = ratio <= tol or
    sqrt(max_f2) <= floor. Forces in units of K_n d_S."""
    fmax = math.sqrt(max_f2)
    fbar = fsum / ncont if ncont > 0 else 0.0
    ratio = fmax / fbar if fbar > 0 else math.inf
    return ratio, (ratio <= tol or fmax <= floor)


@njit(cache=True, nogil=True)
def _half_step_back(pos, vel, dq, disp, force, inv_mass, dt):
    """FIRE 2.0's half step back, compiled: the operations of :func:`jamkit.kernels.numpy_ref.half_step_back`
    (x -= dt v / 2, v = vel - dt F / m; on ``pos``, ``disp`` and written to ``dq``) in the same order, element
    by element. Return whether anything moved."""
    n, dof = vel.shape
    h = -0.5 * dt
    moved = False
    for k in range(n):
        for c in range(dof):
            b = (vel[k, c] - dt * force[k, c] * inv_mass[k, c]) * h
            dq[k, c] = b
            if b != 0.0:
                moved = True
    if moved:
        for k in range(n):
            for c in range(2):
                pos[k, c] += dq[k, c]
                disp[k, c] += dq[k, c]
    return moved


def half_step_back(pos, vel, dq, disp, force, inv_mass, dt):
    """FIRE 2.0's half step back on an uphill step (see :func:`_half_step_back`); return whether it moved."""
    return _half_step_back(pos, vel, dq, disp, force, inv_mass, dt)


@njit(cache=True, nogil=True)
def fire_segment(pos, vel, dq, disp, inv_mass, radii, masses, pairs, near, params, springs, wall_springs,
                 frictional, use_vel, force, stats, ctl, ictl, carry):
    """Run FIRE steps until an event; return (code, force, springs, wall_springs, stats) of the state the
    loop leaves, with ``ctl``, ``ictl`` and ``carry`` updated in place.

    The compiled twin of :func:`jamkit.kernels.numpy_ref.fire_segment` (the arguments, the events and the
    control vectors are described there and in :mod:`jamkit.kernels.layout`), over this module's kick,
    mix-drift and force kernels; bit for bit with ``ictl[I_CHUNKS]`` = 1. With 2 the kick,
    the drift and the forces run per chunk of disks on numba's threads: the same steps to round-off."""
    dt = ctl[C_DT]
    alpha = ctl[C_ALPHA]
    dt_max = ctl[C_DT_MAX]
    step = ictl[I_STEP]
    npos = ictl[I_NPOS]
    entry = ictl[I_ENTRY]
    energy, fsum, ncont, umax = stats
    # Two chunks of disks on numba's threads (I_CHUNKS = 2; the driver asks for them from
    # constants.THREADS_MIN_N): the kick and drift per chunk, the forces by the chunked kernels.
    start = chunk_split(pairs, pos.shape[0]) if ictl[I_CHUNKS] > 1 else -1
    chunked = start >= 0
    cross_j = np.empty(max(start, 0), dtype=np.int64)
    cross_f = np.empty((max(start, 0), vel.shape[1]))
    code = STOP
    while True:
        if entry == ENTRY_AFTER_FORCES:  # the driver rebuilt the list and computed the forces: judge them
            entry = ENTRY_TOP
            if not (energy <= ctl[C_E_LIMIT] and umax <= ctl[C_U_LIMIT]):
                code = GUARD
                break
            step += 1
        if entry == ENTRY_TOP:
            if chunked:
                power, v2, f2, mt, mr = _kick_chunked(vel, force, inv_mass, dt)
            else:
                power, v2, f2, mt, mr = _kick(vel, force, inv_mass, dt)
            max_f2 = mt if mt > mr else mr  # Python's max(mt, mr): the first on a tie, the same value
            carry[K_POWER] = power
            carry[K_V2] = v2
            carry[K_F2] = f2
            carry[K_MAX_F2] = max_f2
            ratio, stop = stop_test(max_f2, fsum, ncont, ctl[C_TOL], ctl[C_FLOOR])
            if stop:
                code = STOP
                break
            if step == ictl[I_MAX_STEPS]:
                code = LIMIT
                break
            if ictl[I_SETTLE_K] > 0:  # the settled trigger: the contact count unchanged for K kicks, and close
                nc = np.int64(ncont)
                ictl[I_STABLE] = ictl[I_STABLE] + 1 if nc == ictl[I_LAST_NCONT] else 0
                ictl[I_LAST_NCONT] = nc
                due = ictl[I_STABLE] >= ictl[I_SETTLE_K] and ratio <= ctl[C_SETTLED_SWITCH]
            else:
                due = step >= ictl[I_NEXT_NEWTON] and ratio <= ctl[C_SWITCH]
            if due:
                code = NEWTON
                break
        else:
            power = carry[K_POWER]
            v2 = carry[K_V2]
            f2 = carry[K_F2]
        if entry == ENTRY_AFTER_RESOLVE:
            dt = min(dt, dt_max)
            alpha *= ctl[C_F_ALPHA]
        elif power > 0.0:
            npos += 1
            if npos > ictl[I_N_MIN]:
                dt *= ctl[C_F_INC]
                if dt > dt_max:
                    if ictl[I_PENDING] != 0:  # the driver asks the network for its sharp bound
                        code = PENDING
                        break
                    dt = min(dt, dt_max)
                alpha *= ctl[C_F_ALPHA]
        else:
            if ictl[I_BACKSTEP] != 0 and _half_step_back(pos, vel, dq, disp, force, inv_mass, dt):
                ictl[I_N_BACK] += 1
                if frictional:  # the springs read the move back as their increment dq
                    force, springs, wall_springs, st = _frictional(pos, vel, dq, radii, masses, pairs, near,
                                                                   springs, wall_springs, params)
                else:
                    force, st = _frictionless(pos, vel, use_vel, radii, masses, pairs, near, params)
                energy, fsum, ncont, umax = st
            npos = 0
            if step >= ictl[I_DELAY]:
                alpha = ctl[C_ALPHA0]
                if dt * ctl[C_F_DEC] >= ctl[C_DT_MIN]:
                    dt *= ctl[C_F_DEC]
            vel[:] = 0.0
            _, v2, f2, _, _ = _kick(vel, force, inv_mass, dt)
        entry = ENTRY_TOP
        c_f = alpha * math.sqrt(v2 / f2) if f2 > 0 else 0.0
        if chunked:
            dmax2 = _mix_drift_chunked(pos, vel, force, 1.0 - alpha, c_f, dt, dq, disp)
        else:
            dmax2 = _mix_drift(pos, vel, force, 1.0 - alpha, c_f, dt, dq, disp)
        if dmax2 > ctl[C_REBUILD_D2]:
            code = REBUILD
            break
        if frictional and chunked:
            force, springs, wall_springs, st = _frictional_chunked(pos, vel, dq, radii, masses, pairs, near,
                                                                   springs, wall_springs, params, start, cross_j,
                                                                   cross_f)
        elif frictional:
            # dq is consumed here and rewritten by the next drift before it is read again, so it is not
            # zeroed per step; the driver zeroes it once when the loop hands the system back.
            force, springs, wall_springs, st = _frictional(pos, vel, dq, radii, masses, pairs, near, springs,
                                                           wall_springs, params)
        elif chunked:
            force, st = _frictionless_chunked(pos, vel, use_vel, radii, masses, pairs, near, params, start, cross_j,
                                              cross_f)
        else:
            force, st = _frictionless(pos, vel, use_vel, radii, masses, pairs, near, params)
        energy, fsum, ncont, umax = st
        if not (energy <= ctl[C_E_LIMIT] and umax <= ctl[C_U_LIMIT]):
            code = GUARD
            break
        step += 1
    ctl[C_DT] = dt
    ctl[C_ALPHA] = alpha
    ictl[I_STEP] = step
    ictl[I_NPOS] = npos
    ictl[I_ENTRY] = entry
    return code, force, springs, wall_springs, (energy, fsum, ncont, umax)
