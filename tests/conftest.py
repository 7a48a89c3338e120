"""Shared helpers for the core-solver tests: net forces, the Hessian of a frictionless packing, and the
distance of a relaxed packing from its exact minimum (the yardstick every relaxation tolerance uses).

Why a Hessian: a relaxation stops at max |F_alpha| <= max(tol * f_bar, FORCE_FLOOR * K_n), not at F = 0.
Near a stable minimum F = -H dx, so the relaxed state sits |dx| <= |F|_2 / lambda_min from the exact
minimum, lambda_min being the smallest eigenvalue of H off its zero modes (rotation about the wall's
centre, translations of a periodic box, free rattlers). F has no component along those zero modes
(internal forces carry no net force or torque; wall forces are central), so the bound holds. Tests
derive their tolerances from it instead of guessing.
"""

from __future__ import annotations

import functools
import signal

import numpy as np
import pytest

import jamkit as _jamkit
from jamkit import scenarios
from jamkit.kernels import kernel_params, numpy_ref
from jamkit.neighbors import near_wall, verlet_pairs
from jamkit.system import System

#: Settings for the property tests of these files: a fixed example sequence (deterministic runs, as the
#: design asks), no example database written into the repository, no per-example deadline (numba's
#: first call compiles).
DETERMINISTIC = dict(deadline=None, derandomize=True, database=None)


def net_force(p, kernel: str = "numpy") -> np.ndarray:
    """Generalised net force (N, dof) of ``p`` as the solver sees it (fresh System, dq = 0)."""
    return System(p, kernel).forces()[0]


def hessian(p, h: float = 1e-7) -> np.ndarray:
    """Hessian (2N, 2N) of the elastic energy of a frictionless packing, by central differences of the
    reference kernel's forces on a fixed pair list. Truncation error O(h^2 K / u) ~ 1e-12 K, round-off
    ~ eps f / h ~ 1e-11 K: far below the eigenvalues (>= 1e-3 K) that the bounds use."""
    assert not p.law.frictional
    pairs = verlet_pairs(p.positions, p.radii, p.boundary, 0.1)
    params = kernel_params(p)
    x0 = np.array(p.positions, dtype=float).ravel()
    H = np.empty((x0.size, x0.size))
    for k in range(x0.size):
        x = x0.copy()
        x[k] += h
        fp, _ = numpy_ref.frictionless_forces(x.reshape(-1, 2), None, p.radii, p.masses, pairs, params)
        x[k] -= 2 * h
        fm, _ = numpy_ref.frictionless_forces(x.reshape(-1, 2), None, p.radii, p.masses, pairs, params)
        H[:, k] = -(fp - fm).ravel() / (2 * h)
    return 0.5 * (H + H.T)


def distance_to_minimum(p) -> float:
    """Upper bound |F|_2 / lambda_min on the distance (units of d_S) from the frictionless packing ``p``
    to the exact minimum of its basin; asserts that the basin is a stable minimum."""
    ev = np.linalg.eigvalsh(hessian(p) / p.law.kn)
    zero = 1e-8 * ev[-1]
    assert ev[0] > -zero, f"not a minimum: lowest Hessian eigenvalue {ev[0]:.3g} K_n"
    lam = ev[ev > zero].min()
    return float(np.linalg.norm(net_force(p) / p.law.kn) / lam)


@functools.lru_cache(maxsize=None)
def near_static_start(n: int = 100, seed: int = 5, boundary: str = "circle", mu: float = 0.0):
    """A relaxed jammed packing (rho_V = 0.86) whose container is shrunk by 0.1 % (positions unchanged):
    close to a static state, so that every method and kernel falls into the same minimum."""
    p = scenarios.dense(n, rho_v=0.86, seed=seed, mu=mu, boundary=boundary, tol=1e-8)
    return p.replace(boundary=p.boundary.scaled(0.999))


def random_scene(seed: int, n: int, periodic: bool, frictional: bool, damped: bool, density: float = 1.0):
    """A random overlapping configuration with everything the kernels read, for kernel-level tests.

    Radii uniform in [0.35, 0.75] d_S at rho_V = ``density`` (so most disks overlap; some overlaps are
    large), random velocities and spins, random tangential springs on every listed pair and wall contact
    (some beyond the Coulomb cap, so the cap acts), random increments dq (translation and rotation) as the
    integrators pass them, and random dashpots. Returns a dict of kernel arguments plus the Packing.
    """
    from jamkit import CircularWall, LinearContact, Packing, PeriodicBox

    g = np.random.default_rng(seed)
    radii = g.uniform(0.35, 0.75, n)
    area = np.pi * np.sum(radii**2) / density
    if periodic:
        side = max(np.sqrt(area), 2.0 * radii.max() + 0.1)
        bnd = PeriodicBox(side=side)
        pos = g.uniform(0, side, (n, 2))
    else:
        R = np.sqrt(area / np.pi)
        rad = R * np.sqrt(g.uniform(0, 1, n))
        ang = g.uniform(0, 2 * np.pi, n)
        pos = np.column_stack((rad * np.cos(ang), rad * np.sin(ang)))
        kw = dict(kn=float(g.choice([1.0, 2.0])), mu=float(g.uniform(0.1, 1.0))) if g.random() < 0.5 else {}
        bnd = CircularWall(radius=R, **kw)
    xi = (float(g.uniform(0, 0.9)), float(g.uniform(0, 0.9))) if damped else (0.0, 0.0)
    law = LinearContact(kn=float(g.choice([1.0, 1e3])), mu=float(g.uniform(0.05, 1.0)) if frictional else 0.0,
                        normal_damping=xi[0], tangential_damping=xi[1])
    p = Packing(pos, radii, boundary=bnd, law=law)
    dof = 3 if frictional else 2
    pairs = verlet_pairs(p.positions, p.radii, p.boundary, 0.1)
    return dict(
        packing=p, pos=np.array(p.positions), radii=p.radii, masses=p.masses, pairs=pairs,
        near=near_wall(p.positions, p.radii, p.boundary, 0.1),
        vel=g.normal(0, 0.1, (n, dof)) * np.sqrt(law.kn), dq=g.normal(0, 0.01, (n, dof)),
        springs=g.normal(0, 0.03, (pairs.shape[0], 2)), wall_springs=g.normal(0, 0.03, (n, 2)),
        params=kernel_params(p),
    )


def call_kernel(k, s, idx=None):
    """Run kernel module ``k`` on scene ``s``, on all listed pairs or on the subset ``idx`` (with their
    springs); returns a dict with force (N, dof), stats and, frictional, the updated springs."""
    pairs, springs = s["pairs"], s["springs"]
    if idx is not None:
        idx = np.asarray(idx, dtype=np.int64)
        pairs = np.ascontiguousarray(pairs[idx]).reshape(-1, 2)
        springs = np.ascontiguousarray(springs[idx]).reshape(-1, 2)
    if s["packing"].law.frictional:
        f, sp, wsp, st = k.frictional_forces(s["pos"], s["vel"], s["dq"], s["radii"], s["masses"], pairs,
                                             springs, s["wall_springs"], s["params"], s["near"])
        return dict(force=f, springs=sp, wall_springs=wsp, stats=st)
    vel = s["vel"] if s["packing"].law.damped else None
    f, st = k.frictionless_forces(s["pos"], vel, s["radii"], s["masses"], pairs, s["params"], s["near"])
    return dict(force=f, stats=st)


def p_star_gradient(p) -> float:
    """|grad P*|_2 over the 2N coordinates (units 1/d_S), so that |dP*| <= |grad P*| |dx|_2 to first order.

    Circular wall: P* = P_a / K_n = sum_w (K_w / K_n) u_w / (2 pi R) (Eq. 9), du_w/dx_k = x_k / |x_k|.
    Periodic box: P* = P_stress / K_n = sum_c u_c (D_c - u_c) / (2 A*) (Eqs. 10-12), du_c/dx_i = +n_c,
    du_c/dx_j = -n_c."""
    from jamkit import CircularWall, contacts

    c = contacts(p)
    g = np.zeros((p.n, 2))
    if isinstance(p.boundary, CircularWall):
        kw = (p.boundary.kn or p.law.kn) / p.law.kn
        np.add.at(g, c.wall_index, kw * c.wall_normal / p.boundary.perimeter)
    else:
        coef = ((c.D - 2 * c.u) / (2 * p.boundary.area))[:, None] * c.normal
        np.add.at(g, c.pairs[:, 0], coef)
        np.add.at(g, c.pairs[:, 1], -coef)
    return float(np.linalg.norm(g))


def assert_same_static_state(qa, qb):
    """Assert that two frictionless relaxed packings are the same static state, to the derived bound."""
    delta = distance_to_minimum(qa) + distance_to_minimum(qb)
    ca, cb = _jamkit.contacts(qa), _jamkit.contacts(qb)
    assert np.array_equal(ca.pairs, cb.pairs) and np.array_equal(ca.wall_index, cb.wall_index)
    assert np.abs(ca.u - cb.u).max() <= 2 * delta
    ma, mb = _jamkit.measure(qa), _jamkit.measure(qb)
    assert abs(ma["p_star"] - mb["p_star"]) <= p_star_gradient(qa) * delta + 1e-13 * ma["p_star"]
    for key in ("z", "z_no_rattlers", "n_rattlers", "n_wall_contacts"):
        assert ma[key] == mb[key], key
    # <U> = mean of u_c / D_c moves by at most 2 delta / D_min
    assert abs(ma["u_mean"] - mb["u_mean"]) <= 2 * delta / ca.D.min() + 1e-13 * ma["u_mean"]
    return delta


def sharp_networks() -> dict:
    """Small contact networks whose omega_max is known in closed form, as ``name: (packing, omega^2)``
    (K_n = 1, small-disk mass m = pi/4): the stability bounds are tested for being above it and, where
    their inequality is an equality, equal to it.

    * ``ring``: ten equal disks in a periodic row; the alternating mode has omega^2 = 4 K_n / m.
    * ``wall``: one disk pressed on the circular wall; omega^2 = K_n / m.
    * ``pair``: one frictional pair with K_s = 2 K_n; the tangential-rotational mode
      omega^2 = K_s (1 + 2)(2 / m) = 12 K_n / m.
    * ``chain``: the ring with friction, K_s = 2 K_n; all disks turning the same way move neighbouring
      contact points apart: omega^2 = 8 K_s / m = 16 K_n / m."""
    m = np.pi * 0.25
    row = [[0.95 * k, 0.0] for k in range(10)]
    sticky = _jamkit.LinearContact(mu=0.5, ks_ratio=2.0)
    return {
        "ring": (_jamkit.Packing(row, [0.5] * 10, boundary=_jamkit.PeriodicBox(side=9.5)), 4.0 / m),
        "wall": (_jamkit.Packing([[4.52, 0.0]], [0.5], boundary=_jamkit.CircularWall(radius=5.0)), 1.0 / m),
        "pair": (_jamkit.Packing([[0.0, 0.0], [0.95, 0.0]], [0.5, 0.5], boundary=_jamkit.PeriodicBox(side=9.0),
                                 law=sticky), 12.0 / m),
        "chain": (_jamkit.Packing(row, [0.5] * 10, boundary=_jamkit.PeriodicBox(side=9.5), law=sticky), 16.0 / m),
    }


@pytest.fixture
def python_sigint():
    """Python's own SIGINT handler (KeyboardInterrupt) for the test, the previous one restored after: in a
    test runner's worker SIGINT may not reach it (one xdist worker of a CI run: the cause was not found), and
    a test of Ctrl-C then waits for an interrupt that never comes."""
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    yield
    signal.signal(signal.SIGINT, previous)
