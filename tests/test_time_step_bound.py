"""The per-disk block bound of omega_max (stability.diagonal_block_omega, issue 13): an upper bound of
the exact omega_max of the listed network, sharp where its inequality is an equality, and a pure saving:
the relaxation it short-cuts takes the very same path as with the eigenvalue solve."""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import sharp_networks

import jamkit
from jamkit import constants as C
from jamkit import scenarios, stability
from jamkit.neighbors import verlet_pairs

BOUNDS = ["diagonal_block_omega", "diagonal_block_omega_fast"]  # the NumPy form and the compiled one


def _bound_and_exact(p, which="diagonal_block_omega"):
    pairs = verlet_pairs(p.positions, p.radii, p.boundary, C.SKIN)
    exact = math.sqrt(np.linalg.eigvalsh(stability._stiffness_of(p, p.positions, pairs, C.SKIN).toarray()).max())
    return getattr(stability, which)(p, p.positions, pairs, C.SKIN), exact


@pytest.mark.parametrize("which", BOUNDS)
@pytest.mark.parametrize("boundary", ["circle", "periodic"])
@pytest.mark.parametrize("mu", [0.0, 0.5, 10.0])
@pytest.mark.parametrize("rho_v", [0.5, 0.9, 1.5])
def test_the_block_bound_is_never_below_omega_max(boundary, mu, rho_v, which):
    """lambda_max(W) <= max_i lambda_max(2 W_ii^pairs + W_ii^wall) for every listed network: a dense
    eigenvalue solve of the same matrix on random overlapping starts (wall contacts, frictional rows)."""
    for seed in range(3):
        p = scenarios.overlapping(40, seed, rho_v=rho_v, mu=mu, boundary=boundary)
        bound, exact = _bound_and_exact(p, which)
        assert exact <= bound * (1 + 1e-12)


@pytest.mark.parametrize("boundary", ["circle", "periodic"])
@pytest.mark.parametrize("mu", [0.0, 0.5])
def test_the_compiled_block_bound_equals_the_numpy_one(boundary, mu):
    """The compiled pair sums (stability._pair_blocks) give the NumPy form's bound to round-off, on static
    packings of 400 disks and on overlapping starts (where wall and pair rows both matter)."""
    for p in (scenarios.dense(400, 0.9, seed=1, mu=mu, boundary=boundary),
              scenarios.overlapping(300, 2, rho_v=1.2, mu=mu, boundary=boundary)):
        pairs = verlet_pairs(p.positions, p.radii, p.boundary, C.SKIN)
        a = stability.diagonal_block_omega(p, p.positions, pairs, C.SKIN)
        b = stability.diagonal_block_omega_fast(p, p.positions, pairs, C.SKIN)
        assert b == pytest.approx(a, rel=1e-12)


def test_the_compiled_block_bound_of_a_frictional_disk_on_the_wall():
    """A single frictional disk pressed on the wall: its block is the wall's alone (normal, tangential
    and rotational rows), so each wall entry decides the bound; both forms must agree, and, W being that
    one block (nothing is doubled), equal the dense eigenvalue solve of W (the two forms share the wall
    rows, so only this comparison can catch a wrong wall entry)."""
    law = jamkit.LinearContact(mu=0.5)
    p = jamkit.Packing([[4.52, 0.0]], [0.5], boundary=jamkit.CircularWall(radius=5.0), law=law)
    pairs = verlet_pairs(p.positions, p.radii, p.boundary, C.SKIN)
    a = stability.diagonal_block_omega(p, p.positions, pairs, C.SKIN)
    assert a > 0 and stability.diagonal_block_omega_fast(p, p.positions, pairs, C.SKIN) == pytest.approx(a, rel=1e-12)
    assert a == pytest.approx(_bound_and_exact(p)[1], rel=1e-9)


@pytest.mark.parametrize("which", BOUNDS)
def test_the_block_bound_is_sharp_where_its_inequality_is_an_equality(which):
    """Each factor and sign is needed (conftest.sharp_networks). The ring's alternating mode: the doubled
    pair block gives exactly 2 * 2 K_n / m. The disk on the wall: the wall block enters once. The
    frictional chain, where each disk is the first disk of one pair and the second of the next: the two
    rows meeting on a disk, (t, sqrt 2) and (t, -sqrt 2), add to a block without translation-rotation
    coupling whose largest eigenvalue is 2 * 4 K_s / m, the exact value again. The frictional pair's
    12 K_n / m the bound must reach (the rotational weight sqrt 2)."""
    for name, (p, omega2) in sharp_networks().items():
        b, e = _bound_and_exact(p, which)
        assert e == pytest.approx(math.sqrt(omega2), rel=1e-9), name
        if name == "pair":
            assert b >= e * (1 - 1e-12), name
        else:
            assert b == pytest.approx(e, rel=1e-9), name


def test_closed_form_largest_eigenvalue_of_3x3_blocks():
    """The trigonometric solution against LAPACK, degenerate spectra included (a triple and a double
    eigenvalue, the zero matrix), to a few ulps of the spectral radius."""
    rng = np.random.default_rng(1)
    a = rng.normal(size=(500, 3, 3))
    a = a + a.transpose(0, 2, 1)
    a[0], a[1], a[2] = np.eye(3), np.diag([2.0, 2.0, 1.0]), 0.0
    expected = np.linalg.eigvalsh(a)[:, -1]
    scale = np.abs(np.linalg.eigvalsh(a)).max(axis=1)
    assert np.all(np.abs(stability._largest_eigenvalue_3x3(a) - expected) <= 64 * np.finfo(float).eps * (scale + 1))


@pytest.mark.parametrize("mu", [0.0, 0.5])
def test_the_block_bound_changes_no_trajectory(monkeypatch, mu):
    """The block bound only decides whether the eigenvalue solve is needed: the step is min(cap, 0.9 x the
    bound) and the block bound is below the exact one, so a run that skips the solve is the run that makes
    it. The same shrink relaxed with the block bound disabled (it then never clears) is byte-identical."""
    p = scenarios.dense(300, 0.86, 2, mu=mu)
    start = jamkit.protocols.scale_container(p, 0.999)
    q1, r1 = jamkit.relax(start)
    monkeypatch.setattr(stability, "diagonal_block_omega_fast", lambda *a, **k: math.inf)
    q2, r2 = jamkit.relax(start)
    assert r1.steps == r2.steps
    assert q1.positions.tobytes() == q2.positions.tobytes()
