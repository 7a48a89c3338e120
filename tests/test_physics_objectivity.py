"""Objectivity of the frictional contact law, for both kernels, against analytic expectations (issue 14).

A rigid motion of the whole scene must not load any spring: under a rigid rotation by Theta the
tangential springs turn with the frame (stay tangential, keep their length), the contact forces turn with
the frame, torques are unchanged. These tests drive the kernels directly with rigid increments dq (the
rotational column is r dtheta), so they check the spring kinematics themselves, not a consequence of
them. The defects they are for: a spring that is not rotated onto the new tangent, a wrong sign of the
rotational term in the relative contact-point displacement, a lever arm other than a = r - u/2.

Why the tolerance is what it is. For a rigid rotation by dtheta about any point, the centres move along
the chord, so the tangential relative displacement is |x_ij| sin(dtheta) while the disks' surfaces turn
by (a_i + a_j) dtheta = |x_ij| dtheta (a_i + a_j = r_i + r_j - u = |x_ij|). Each step therefore adds a
spurious slip |x_ij| (dtheta - sin dtheta) <= |x_ij| dtheta^3 / 6 to a spring, and K steps add at most
K |x_ij| dtheta^3 / 6 (the rotation onto the new tangent keeps the length exactly). A factor 2 covers
the round-off of K updates (~K eps |zeta|, orders below).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import jamkit
from jamkit import scenarios
from jamkit.kernels import get_kernel, kernel_params
from jamkit.neighbors import carry_springs, verlet_pairs

KERNELS = ["numba", "numpy"]


def _rot(theta: float) -> np.ndarray:
    c, s = math.cos(theta), math.sin(theta)
    return np.array([[c, -s], [s, c]])


def _forces(kernel, p, pos, dq, pairs, springs, wall):
    """Kernel call at positions ``pos`` with increment ``dq`` (velocities zero: no dashpot acts)."""
    k = get_kernel(kernel)
    n = p.n
    vel = np.zeros((n, 3))
    return k.frictional_forces(np.ascontiguousarray(pos), vel, np.ascontiguousarray(dq), p.radii, p.masses,
                               pairs, np.ascontiguousarray(springs), np.ascontiguousarray(wall),
                               kernel_params(p))


def _loaded_pair(mu=0.5):
    """Disks r = 0.5 and 0.7 at overlap u = 0.08 along a normal at 0.4 rad, with a spring of length
    0.04 along the tangent (K_s |zeta| = 0.02 < mu K_n u = 0.04: sticking), far from the wall."""
    r = np.array([0.5, 0.7])
    u = 0.08
    dist = r.sum() - u
    n = np.array([math.cos(0.4), math.sin(0.4)])
    t = np.array([-n[1], n[0]])
    pos = np.array([[0.3, -0.2], [0.3, -0.2] + dist * n])
    law = jamkit.LinearContact(mu=mu)
    p = jamkit.Packing(pos, r, boundary=jamkit.CircularWall(radius=50.0), law=law)
    zeta = 0.04 * t
    return p, pos, np.array([[0, 1]], dtype=np.int64), zeta[None, :], dist


def _drive_rigidly(kernel, p, pos, pairs, springs, wall, theta_total, steps, centre, shift):
    """Move the scene rigidly: each step rotates every centre by theta_total/steps about ``centre``,
    spins every disk by the same angle (dq rotational column r dtheta) and translates by ``shift``."""
    dth = theta_total / steps
    R = _rot(dth)
    for _ in range(steps):
        new = (pos - centre) @ R.T + centre + shift
        centre = centre + shift
        dq = np.column_stack((new - pos, p.radii * dth))
        _, springs, wall, _ = _forces(kernel, p, new, dq, pairs, springs, wall)
        pos = new
    return pos, springs, wall


@pytest.mark.parametrize("kernel", KERNELS)
@pytest.mark.parametrize("theta", [math.pi / 2, -2.5])
def test_loaded_pair_moved_rigidly_keeps_its_spring_in_the_frame(kernel, theta):
    p, pos, pairs, zeta0, dist = _loaded_pair()
    wall0 = np.zeros((2, 2))
    f0, s0, _, st0 = _forces(kernel, p, pos, np.zeros((2, 3)), pairs, zeta0, wall0)
    assert np.allclose(s0, zeta0, rtol=0, atol=1e-15)  # dq = 0 leaves a tangential spring alone
    steps = 1000
    pos1, s1, _ = _drive_rigidly(kernel, p, pos, pairs, s0, wall0, theta, steps,
                                 centre=np.array([1.0, 2.0]), shift=np.array([3e-3, -1e-3]))
    R = _rot(theta)
    bound = 2 * steps * dist * abs(theta / steps) ** 3 / 6 + 1e-14
    assert np.abs(s1[0] - R @ zeta0[0]).max() <= bound
    n1 = (pos1[1] - pos1[0]) / np.linalg.norm(pos1[1] - pos1[0])
    assert abs(float(np.dot(s1[0], n1))) <= bound  # still tangential
    # Forces in the new frame: F' = R F on both disks, torques (third column tau / r) unchanged.
    f1, _, _, st1 = _forces(kernel, p, pos1, np.zeros((2, 3)), pairs, s1, wall0)
    fscale = p.law.ks * bound + 1e-14
    assert np.abs(f1[:, :2] - f0[:, :2] @ R.T).max() <= 2 * fscale
    assert np.abs(f1[:, 2] - f0[:, 2]).max() <= 2 * fscale
    # Elastic energy: same overlap; the spring length changes by at most ``bound``, so
    # |dE| <= K_s |zeta| bound + K_s bound^2 / 2.
    assert abs(st1[0] - st0[0]) <= p.law.ks * (0.04 * bound + bound**2) + 1e-15


@pytest.mark.parametrize("kernel", KERNELS)
def test_frame_rotation_rotates_forces_and_springs(kernel):
    """Passive change of frame (positions, springs rotated by Theta at once, dq = 0): the kernel's forces
    are R F and its torques are unchanged, to round-off (a few eps of the force scale)."""
    p, pos, pairs, zeta0, _ = _loaded_pair()
    f0, s0, _, _ = _forces(kernel, p, pos, np.zeros((2, 3)), pairs, zeta0, np.zeros((2, 2)))
    R = _rot(1.1)
    f1, s1, _, _ = _forces(kernel, p, pos @ R.T, np.zeros((2, 3)), pairs, zeta0 @ R.T, np.zeros((2, 2)))
    scale = 1e-13 * np.abs(f0).max()
    assert np.abs(f1[:, :2] - f0[:, :2] @ R.T).max() <= scale
    assert np.abs(f1[:, 2] - f0[:, 2]).max() <= scale
    assert np.abs(s1 - s0 @ R.T).max() <= 1e-15


@pytest.fixture(scope="module")
def frictional_packing():
    """A FIRE-relaxed frictional packing (mu = 0.5) with loaded springs, its wall moved far away (R x 3):
    only disk-disk contacts remain, so a rigid rotation about any centre is a rigid motion of the whole
    scene (a fixed wall is not rotated with the disks and would rightly load its springs)."""
    q = scenarios.dense(60, rho_v=0.9, seed=3, mu=0.5)
    return q.replace(boundary=jamkit.CircularWall(radius=3 * q.boundary.radius), wall_springs=np.zeros((q.n, 2)))


@pytest.mark.parametrize("kernel", KERNELS)
def test_whole_frictional_packing_moved_rigidly(kernel, frictional_packing):
    p = frictional_packing
    pairs = verlet_pairs(p.positions, p.radii, p.boundary, 0.1)
    springs = carry_springs(p.spring_pairs, p.spring_vectors, pairs, p.n)
    assert np.hypot(*springs.T).max() > 1e-4  # not vacuous: springs are loaded
    wall = np.zeros((p.n, 2))
    pos = np.array(p.positions)
    f0, s0, _, st0 = _forces(kernel, p, pos, np.zeros((p.n, 3)), pairs, springs, wall)
    theta, steps = math.pi / 2, 400
    pos1, s1, _ = _drive_rigidly(kernel, p, pos, pairs, s0, wall, theta, steps,
                                 centre=np.array([0.7, -0.3]), shift=np.array([1e-3, 2e-3]))
    i, j = pairs[:, 0], pairs[:, 1]
    dist = np.hypot(*(pos1[j] - pos1[i]).T)
    live = dist < p.radii[i] + p.radii[j]
    assert live.sum() > p.n  # the contact network is intact
    R = _rot(theta)
    bound = 2 * steps * dist.max() * (theta / steps) ** 3 / 6 + 1e-14
    assert np.abs(s1 - s0 @ R.T)[live].max() <= bound
    n1 = (pos1[j] - pos1[i]) / dist[:, None]
    assert np.abs(np.einsum("ka,ka->k", s1, n1))[live].max() <= bound
    assert np.all(s1[~live] == 0.0)
    f1, _, _, st1 = _forces(kernel, p, pos1, np.zeros((p.n, 3)), pairs, s1, wall)
    zmax = max(int(np.bincount(pairs[live].ravel(), minlength=p.n).max()), 1)
    fscale = zmax * p.law.ks * bound + 1e-12
    assert np.abs(f1[:, :2] - f0[:, :2] @ R.T).max() <= 2 * fscale
    assert np.abs(f1[:, 2] - f0[:, 2]).max() <= 2 * fscale
    zlen = np.hypot(*s0.T)
    assert abs(st1[0] - st0[0]) <= p.law.ks * float(np.sum(zlen * bound + bound**2)) + 1e-13 * st0[0]
