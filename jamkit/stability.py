"""The explicit-integration stability bound dt < 2 / omega_max, and its check before a run.

omega_max^2 is the largest eigenvalue of M^{-1/2} K M^{-1/2}, with K the stiffness of the contact
springs (normal K_n, tangential K_s acting on the relative contact-point displacement including
rotation) over every *potential* contact of the Verlet list, since contacts form during a run. The
geometric term -f/|x| (I - n n) of the true Hessian only lowers eigenvalues, so this K bounds it from
above. Cheap bounds are tried first (block Gershgorin for any normals, at every rebuild; the per-disk block
bound for the current normals); only when neither clears the time step is the largest eigenvalue
computed (scipy eigsh).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
from numba import njit

from .constants import SKIN
from .errors import InstabilityError
from .neighbors import verlet_pairs
from .packing import Packing

if TYPE_CHECKING:  # scipy.sparse is imported by the two functions that build or solve W (0.2 s at import)
    import scipy.sparse as sp

    from .boundary import WallContacts


def _stiffness(p: Packing, skin: float) -> sp.csr_matrix:
    """Mass-weighted stiffness matrix W = M^{-1/2} K M^{-1/2} over potential contacts (sparse)."""
    pairs = verlet_pairs(p.positions, p.radii, p.boundary, skin)
    return _stiffness_of(p, p.positions, pairs, skin)


def _pair_normals(p: Packing, positions: np.ndarray, pairs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit vectors (n_x, n_y) from disk i to disk j of each listed pair (minimum image)."""
    d = p.boundary.displacement(positions[pairs[:, 1]] - positions[pairs[:, 0]])
    dist = np.maximum(np.hypot(d[:, 0], d[:, 1]), 1e-300)
    return d[:, 0] / dist, d[:, 1] / dist


def _stiffness_of(p: Packing, positions: np.ndarray, pairs: np.ndarray, skin: float,
                  masses: np.ndarray | None = None, wall: WallContacts | None = None) -> sp.csr_matrix:
    """W for the disks of ``p`` at ``positions`` over the listed ``pairs`` (and wall contacts within skin,
    ``wall`` if the caller has them), weighted by ``masses`` (N,; None: the packing's, pi r^2; the
    rotational column by 2 / m either way)."""
    import scipy.sparse as sp

    n, dof = p.n, 3 if p.law.frictional else 2
    i, j = pairs[:, 0], pairs[:, 1]
    nx, ny = _pair_normals(p, positions, pairs)
    rows, cols, vals = [], [], []
    # Each contact contributes k b b^T, with b the row of B mapping generalised coordinates to the
    # relative displacement along one direction.
    def add(b_idx, b_val, k):
        for a in range(len(b_idx)):
            for c in range(len(b_idx)):
                rows.append(b_idx[a])
                cols.append(b_idx[c])
                vals.append(k * b_val[a] * b_val[c])
    kn, ks = p.law.kn, p.law.ks
    m = p.masses if masses is None else masses
    w = np.repeat(1.0 / np.sqrt(m), dof)
    if dof == 3:
        w[2::3] = np.sqrt(2.0 / m)
    idx = lambda k, c: dof * k + c  # noqa: E731
    bi = [idx(i, 0), idx(i, 1), idx(j, 0), idx(j, 1)]
    add(bi, [-nx, -ny, nx, ny], kn)
    if dof == 3:
        tx, ty = -ny, nx
        # Rotational column r dtheta with lever arm r (the potential contact's u -> 0): entry -1 per disk.
        minus_one = -np.ones_like(tx)
        add(bi + [idx(i, 2), idx(j, 2)], [-tx, -ty, tx, ty, minus_one, minus_one], ks)
    if wall is None:
        wall = p.boundary.wall_contacts(positions, p.radii, skin)
    if wall.index.size:
        knw = p.boundary.wall_law(p.law).kn
        k, (wx, wy) = wall.index, wall.normal.T
        add([idx(k, 0), idx(k, 1)], [wx, wy], knw)
        if dof == 3:
            add([idx(k, 0), idx(k, 1), idx(k, 2)], [-wy, wx, np.ones_like(wx)], p.law.ks_ratio * knw)
    r = np.concatenate([np.atleast_1d(x) for x in rows]) if rows else np.zeros(0, int)
    c = np.concatenate([np.atleast_1d(x) for x in cols]) if cols else np.zeros(0, int)
    v = np.concatenate([np.atleast_1d(x) for x in vals]) if vals else np.zeros(0)
    v = v * w[r] * w[c]
    return sp.csr_matrix((v, (r, c)), shape=(n * dof, n * dof))


@njit(cache=True, nogil=True)
def _gershgorin_rows(pairs, masses):
    """Per disk i, sum over its listed pairs of 1/m_i + 1/sqrt(m_i m_j): :func:`block_gershgorin_omega`'s
    row sums without the factor (k_n + 3 k_s), in one compiled pass over the list (the bound runs at
    every rebuild; at N = 10^5 it took 3.9 ms with NumPy bincounts, 2.1 ms with this pass). The sums over
    i-sides and j-sides are kept apart and added at the end, in pair order, as the bincounts did: the
    same bound bit for bit."""
    n = masses.shape[0]
    as_i = np.zeros(n)
    as_j = np.zeros(n)
    inv_m = np.empty(n)
    for k in range(n):  # per disk, not per pair: the same quotients, two divisions fewer per pair
        inv_m[k] = 1.0 / masses[k]
    for p in range(pairs.shape[0]):
        i = pairs[p, 0]
        j = pairs[p, 1]
        cross = 1.0 / math.sqrt(masses[i] * masses[j])
        as_i[i] += inv_m[i] + cross
        as_j[j] += inv_m[j] + cross
    return as_i + as_j


def block_gershgorin_omega(p: Packing, positions: np.ndarray, pairs: np.ndarray, skin: float = SKIN,
                           masses: np.ndarray | None = None, wall: WallContacts | None = None) -> float:
    """An upper bound of omega_max that holds for *any* normals of the listed pairs (1/time), in O(M).

    Block Gershgorin (Feingold & Varga 1962) on W with one (dof x dof) block per disk: lambda_max(W) <=
    max_i (||W_ii|| + sum_j ||W_ij||). A listed pair adds k_n u u^T + k_s v v^T with the mass-weighted
    normal and tangential rows u, v, whose disk-i parts have |u_i|^2 = 1/m_i and |v_i|^2 <= 3/m_i (the
    rotational column weighs 2/m_i); so ||W_ij|| <= (k_n + 3 k_s)/sqrt(m_i m_j) and ||W_ii|| <= sum over
    i's pairs of (k_n + 3 k_s)/m_i, plus (k_nw + 3 k_sw)/m_i for a disk within ``skin`` of the wall. No
    normal enters, so the bound stays valid while the pair list does: disks may move and turn their
    contacts until the next rebuild. ``masses`` (N,): the inertia the integrator uses (None: the packing's
    pi r^2; FIRE's scaled masses, :func:`jamkit.system.scaled_masses`), the rotational column 2 / m.
    ``wall``: ``p.boundary.wall_contacts(positions, p.radii, skin)`` if the caller has it (None: found here)."""
    m = p.masses if masses is None else masses
    law = p.law
    kt = 3.0 * law.ks if law.frictional else 0.0
    row = (law.kn + kt) * _gershgorin_rows(np.ascontiguousarray(pairs), m)
    near = (p.boundary.wall_contacts(positions, p.radii, skin) if wall is None else wall).index
    if near.size:
        knw = p.boundary.wall_law(law).kn
        # np.add.at: a disk in a box's corner is near two walls and gets both rows.
        np.add.at(row, near, knw * (1.0 + (3.0 * law.ks_ratio if law.frictional else 0.0)) / m[near])
    return math.sqrt(float(row.max(initial=0.0)))


def diagonal_block_omega(p: Packing, positions: np.ndarray, pairs: np.ndarray, skin: float = SKIN,
                         masses: np.ndarray | None = None) -> float:
    """An upper bound of omega_max of the network listed in ``pairs`` at ``positions`` (1/time), in O(M).

    W = sum over springs of k b b^T; a pair spring's row b has a part b_i on disk i and b_j on disk j, a
    wall spring's only one. From (b_i x_i + b_j x_j)^2 <= 2 (b_i x_i)^2 + 2 (b_j x_j)^2,
    x^T W x <= sum_i x_i^T D_i x_i with the per-disk (dof x dof) block D_i = 2 W_ii^pairs + W_ii^wall,
    so lambda_max(W) <= max_i lambda_max(D_i). Unlike :func:`block_gershgorin_omega` it uses the normals:
    a disk's contacts spread over directions share its block, so on static packings it is 1.1-1.2 x the
    exact omega_max (1.4-1.7 x for the Gershgorin bounds) and clears the default step caps without the
    eigenvalue solve (benchmarks/scale.py). Like the solve it holds for the normals at ``positions``.

    Rows (mass-weighted as in :func:`_stiffness_of`): normal (n) on each disk; tangential (t, sqrt 2) on
    disk i and (t, -sqrt 2) on disk j, t = (-n_y, n_x), the rotational column weighing sqrt(2 / m);
    ``masses`` as in :func:`block_gershgorin_omega`."""
    m = p.masses if masses is None else masses
    return _block_omega(_add_wall_blocks(p, positions, skin, _pair_blocks_numpy(p, positions, pairs, m), m),
                        p.law.frictional)


def _pair_blocks_numpy(p: Packing, positions: np.ndarray, pairs: np.ndarray, m: np.ndarray) -> np.ndarray:
    """The pair part of the per-disk blocks, (N, 6): xx, xy, yy, x-rot, y-rot, rot-rot of 2 W_ii^pairs
    (the last three zero when frictionless). The readable form of the compiled :func:`_pair_blocks`."""
    n, law = p.n, p.law
    i, j = pairs[:, 0], pairs[:, 1]
    nx, ny = _pair_normals(p, positions, pairs)
    both = np.concatenate([i, j])

    def doubled(values, k, sign=1.0):  # 2 k sum over the disk's pair rows, / m (sign: on disk j)
        return 2.0 * k * np.bincount(both, np.concatenate([values, sign * values]), n) / m

    blocks = np.zeros((n, 6))
    blocks[:, 0] = doubled(nx * nx, law.kn)
    blocks[:, 1] = doubled(nx * ny, law.kn)
    blocks[:, 2] = doubled(ny * ny, law.kn)
    if law.frictional:
        tx, ty, s2 = -ny, nx, math.sqrt(2.0)
        blocks[:, 0] += doubled(tx * tx, law.ks)
        blocks[:, 1] += doubled(tx * ty, law.ks)
        blocks[:, 2] += doubled(ty * ty, law.ks)
        blocks[:, 3] = doubled(s2 * tx, law.ks, -1.0)
        blocks[:, 4] = doubled(s2 * ty, law.ks, -1.0)
        blocks[:, 5] = doubled(np.full_like(tx, 2.0), law.ks)
    return blocks


def _add_unique(a: np.ndarray, index: np.ndarray, values) -> None:
    """``np.add.at(a, index, values)`` for an ``index`` without repeats."""
    a[index] += values


def _add_wall_blocks(p: Packing, positions: np.ndarray, skin: float, blocks: np.ndarray,
                     masses: np.ndarray, wall: WallContacts | None = None) -> np.ndarray:
    """``blocks`` (N, 6) plus W_ii^wall (weighted by ``masses``) of the disks within ``skin`` of the wall:
    normal row w (k_nw), with friction the tangential row (t_w, sqrt 2) (k_sw), t_w = (-w_y, w_x); in place,
    returned. ``wall``: those disks' contacts at ``positions`` if the caller has them (None: found here)."""
    law, bnd = p.law, p.boundary
    if wall is None:
        wall = bnd.wall_contacts(positions, p.radii, skin)
    if wall.index.size:
        wk, (wx, wy) = wall.index, wall.normal.T
        knw = bnd.wall_law(law).kn / masses[wk]
        # A disk in a box's corner is listed once per wall: its two blocks add up (np.add.at). With one
        # slot (the circle) each disk is listed once, and the plain indexed add, 3-5x cheaper, is the same.
        add = np.add.at if bnd.wall_slots > 1 else _add_unique
        add(blocks[:, 0], wk, knw * wx * wx)
        add(blocks[:, 1], wk, knw * wx * wy)
        add(blocks[:, 2], wk, knw * wy * wy)
        if law.frictional:
            ksw, s2 = law.ks_ratio * knw, math.sqrt(2.0)
            add(blocks[:, 0], wk, ksw * wy * wy)
            add(blocks[:, 1], wk, -(ksw * wx * wy))
            add(blocks[:, 2], wk, ksw * wx * wx)
            add(blocks[:, 3], wk, -(ksw * s2 * wy))
            add(blocks[:, 4], wk, ksw * s2 * wx)
            add(blocks[:, 5], wk, ksw * 2.0)
    return blocks


def _block_omega(blocks: np.ndarray, frictional: bool) -> float:
    """sqrt of the largest eigenvalue over the per-disk blocks (N, 6): each 2 x 2 in closed form when
    frictionless, each 3 x 3 by :func:`_largest_eigenvalue_3x3` with friction."""
    axx, axy, ayy = blocks[:, 0], blocks[:, 1], blocks[:, 2]
    if not frictional:
        half_trace, det = 0.5 * (axx + ayy), axx * ayy - axy * axy
        lam = half_trace + np.sqrt(np.maximum(half_trace * half_trace - det, 0.0))
        return math.sqrt(float(lam.max(initial=0.0)))
    D = np.empty((blocks.shape[0], 3, 3))
    D[:, 0, 0], D[:, 0, 1], D[:, 1, 1] = axx, axy, ayy
    D[:, 0, 2], D[:, 1, 2], D[:, 2, 2] = blocks[:, 3], blocks[:, 4], blocks[:, 5]
    D[:, 1, 0], D[:, 2, 0], D[:, 2, 1] = D[:, 0, 1], D[:, 0, 2], D[:, 1, 2]
    return math.sqrt(max(float(_largest_eigenvalue_3x3(D).max(initial=0.0)), 0.0))


@njit(cache=True, nogil=True)
def _pair_blocks(pos, pairs, masses, kn, ks, frictional, periodic, side):
    """The pair part of :func:`diagonal_block_omega`'s per-disk blocks in one compiled pass (the
    readable NumPy form is there): for each listed pair, 2 k b b^T / m on each of its disks for the
    normal row b = n (k = K_n) and, with friction, the tangential row (t, +-sqrt 2) (k = K_s; + on disk
    i, - on disk j). Columns: xx, xy, yy, x-rot, y-rot, rot-rot (the last three zero when frictionless)."""
    n = masses.shape[0]
    out = np.zeros((n, 6))
    s2 = math.sqrt(2.0)
    an = np.empty(n)  # 2 K_n / m and 2 K_s / m per disk, not per pair: the same quotients
    bs = np.empty(n)
    for k in range(n):
        an[k] = 2.0 * kn / masses[k]
        bs[k] = 2.0 * ks / masses[k]
    for p in range(pairs.shape[0]):
        i = pairs[p, 0]
        j = pairs[p, 1]
        dx = pos[j, 0] - pos[i, 0]
        dy = pos[j, 1] - pos[i, 1]
        if periodic:
            dx -= side * np.round(dx / side)
            dy -= side * np.round(dy / side)
        dist = max(math.sqrt(dx * dx + dy * dy), 1e-300)
        nx = dx / dist
        ny = dy / dist
        for k, sign in ((i, 1.0), (j, -1.0)):
            a = an[k]
            out[k, 0] += a * nx * nx
            out[k, 1] += a * nx * ny
            out[k, 2] += a * ny * ny
            if frictional:
                b = bs[k]
                out[k, 0] += b * ny * ny  # t = (-n_y, n_x)
                out[k, 1] -= b * nx * ny
                out[k, 2] += b * nx * nx
                out[k, 3] -= b * sign * s2 * ny
                out[k, 4] += b * sign * s2 * nx
                out[k, 5] += b * 2.0
    return out


def diagonal_block_omega_fast(p: Packing, positions: np.ndarray, pairs: np.ndarray, skin: float = SKIN,
                              masses: np.ndarray | None = None, wall: WallContacts | None = None) -> float:
    """:func:`diagonal_block_omega` with its pair sums compiled (:func:`_pair_blocks`): the same bound to
    round-off (tests/test_time_step_bound.py holds the two together and this one against dense
    eigenvalue solves), 5-10x faster; what the time-step check runs. ``wall`` as in
    :func:`block_gershgorin_omega`."""
    law, bnd = p.law, p.boundary
    m = p.masses if masses is None else np.ascontiguousarray(masses, dtype=float)
    periodic = bnd.period is not None
    blocks = _pair_blocks(np.ascontiguousarray(positions, dtype=float), np.ascontiguousarray(pairs),
                          m, float(law.kn), float(law.ks), bool(law.frictional), periodic,
                          float(bnd.period) if periodic else 0.0)
    return _block_omega(_add_wall_blocks(p, positions, skin, blocks, m, wall), law.frictional)


def _largest_eigenvalue_3x3(a: np.ndarray) -> np.ndarray:
    """Largest eigenvalue of each symmetric 3 x 3 matrix of the stack ``a`` (n, 3, 3), in closed form.

    The trigonometric solution of the characteristic cubic (Smith 1961): with q = tr(A) / 3,
    p = sqrt(tr((A - qI)^2) / 6) and r = det((A - qI) / p) / 2, lambda_max = q + 2 p cos(acos(r) / 3).
    Array arithmetic instead of a batched LAPACK call (3x faster at n = 2000); exact to round-off, which
    the time step's safety factor covers many times over."""
    q = (a[:, 0, 0] + a[:, 1, 1] + a[:, 2, 2]) / 3.0
    b00, b11, b22 = a[:, 0, 0] - q, a[:, 1, 1] - q, a[:, 2, 2] - q
    b01, b02, b12 = a[:, 0, 1], a[:, 0, 2], a[:, 1, 2]
    p = np.sqrt((b00 * b00 + b11 * b11 + b22 * b22 + 2.0 * (b01 * b01 + b02 * b02 + b12 * b12)) / 6.0)
    det = b00 * (b11 * b22 - b12 * b12) - b01 * (b01 * b22 - b12 * b02) + b02 * (b01 * b12 - b11 * b02)
    r = np.clip(det / (2.0 * np.where(p > 0.0, p, 1.0) ** 3), -1.0, 1.0)
    return q + 2.0 * p * np.cos(np.arccos(r) / 3.0)


def _omega(W: sp.csr_matrix, exact: bool) -> float:
    from scipy.sparse.linalg import eigsh

    if W.nnz == 0:
        return 0.0
    if not exact:
        return math.sqrt(float(np.max(np.asarray(abs(W).sum(axis=1)))))
    if W.shape[0] <= 64:
        lam = float(np.linalg.eigvalsh(W.toarray()).max())
    else:
        # A fixed start vector: ARPACK's default is random from a generator whose state lives in the
        # process, so the same network could give a bound differing in the last digits by call history.
        v0 = np.random.default_rng(0).standard_normal(W.shape[0])
        lam = float(eigsh(W, k=1, which="LA", return_eigenvectors=False, tol=1e-6, v0=v0)[0])
    return math.sqrt(max(lam, 0.0))


def omega_max(p: Packing, skin: float = SKIN, exact: bool = True) -> float:
    """Highest angular frequency of the contact network (1/time); Gershgorin bound if not ``exact``."""
    return _omega(_stiffness(p, skin), exact)


def stable_bound(p: Packing, positions: np.ndarray, pairs: np.ndarray, clear: float, skin: float = SKIN,
                 masses: np.ndarray | None = None, wall: WallContacts | None = None) -> float:
    """The bound 2 / omega_max (absolute time) of the network listed in ``pairs`` at ``positions``.

    The per-disk block bound first (:func:`diagonal_block_omega_fast`, O(M)): its omega is an upper bound of
    omega_max, so 2 / omega_block is a certified lower bound of the true one; when that already reaches
    ``clear`` (the step the caller wants to take) it is returned without building W or solving.
    Otherwise the largest eigenvalue is computed. A caller taking min(its step, a fraction of the result)
    takes the same step either way whenever the result clears it, so the short cut changes no trajectory.
    ``masses`` (N,): the integrator's inertia (None: the packing's pi r^2) and ``wall`` (the wall contacts
    within ``skin`` at ``positions``, None: found here), as in :func:`block_gershgorin_omega`."""
    if wall is None:  # found once for the block bound and the solve
        wall = p.boundary.wall_contacts(positions, p.radii, skin)
    block = diagonal_block_omega_fast(p, positions, pairs, skin, masses, wall)
    if block == 0.0:
        return math.inf
    if 2.0 / block >= clear:
        return 2.0 / block
    om = _omega(_stiffness_of(p, positions, pairs, skin, masses, wall), exact=True)
    return 2.0 / om if om > 0 else math.inf


def check_time_step(p: Packing, dt: float, skin: float = SKIN, masses: np.ndarray | None = None) -> float:
    """Raise :class:`InstabilityError` if ``dt`` >= 2 / omega_max; return the bound 2 / omega_max
    (the per-disk block lower bound of it when that already clears ``dt``); ``masses`` as in
    :func:`stable_bound`."""
    bound = stable_bound(p, p.positions, verlet_pairs(p.positions, p.radii, p.boundary, skin),
                         math.nextafter(dt, math.inf), skin, masses)
    if dt >= bound:
        t0 = p.time_unit
        raise InstabilityError(
            f"time step dt = {dt / t0:.4g} t0 is above the explicit-integration bound 2/omega_max = "
            f"{bound / t0:.4g} t0 for this contact network; use a smaller time step."
        )
    return bound
