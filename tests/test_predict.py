"""A predictor changes where a relaxation starts, never the static state it reaches (jamkit.predict).

The reached state is held to the tolerance's own distance from the minimum. To first order a state
with residual force F sits at x - x* = H^+ F from the minimum x* (H the Hessian of the elastic energy),
so |x - x*| <= |F| / lambda_min, lambda_min the smallest eigenvalue of H once its zero modes are
removed. The Hessian here is built by central differences of the kernel's forces (independent of
predict.stiffness_matrix) on a periodic packing without rattlers, whose only zero modes are the two
translations.
"""

from __future__ import annotations

import numpy as np
import pytest

import jamkit
from jamkit import predict, scenarios
from jamkit.errors import InputError
from jamkit.measure import rattlers
from jamkit.protocols import compress, scale_container
from jamkit.system import System


def _forces(p):
    f, stats = System(p, "numpy").forces()
    return f, float(stats.energy)


def _hessian(p, h=1e-7):
    """-dF/dx by central differences (2N x 2N); error O(h^2 k / u) ~ 1e-12 k_n here, far below lambda_min."""
    n = p.n
    H = np.zeros((2 * n, 2 * n))
    for a in range(2 * n):
        dx = np.zeros((n, 2))
        dx.flat[a] = h
        fp, _ = _forces(p.replace(positions=p.positions + dx))
        fm, _ = _forces(p.replace(positions=p.positions - dx))
        H[:, a] = -(fp - fm).ravel() / (2 * h)
    return 0.5 * (H + H.T)


@pytest.fixture(scope="module")
def step():
    """An elastic 0.1 % compression step of a rattler-free periodic packing: its start and its minimum."""
    q = scenarios.dense(120, 1.2, seed=1, boundary="periodic", tol=1e-10)
    assert not rattlers(q).any()  # precondition of the bound: no zero modes but the translations
    start = scale_container(q, 0.999)
    ref, rep = jamkit.relax(start, tol=1e-10)  # at the force floor: the minimum to ~1e-11 d_S
    assert rep.converged
    return start, ref


def _distance_and_bound(p, ref):
    """|x - x*| without the common translation, and the first-order bound 2 (|F| + |F*|) / lambda_min.
    Factor 2: the bound is linear; H changes by less than that over a distance far below the smallest
    overlap, which is checked."""
    d = p.boundary.displacement(p.positions - ref.positions)
    d -= d.mean(axis=0)
    lam = np.linalg.eigvalsh(_hessian(ref))
    lam_min = lam[2]  # lam[0], lam[1]: the two translations (~0)
    assert lam_min > 1e3 * max(abs(lam[0]), abs(lam[1]))
    c = jamkit.contacts(ref)
    assert np.abs(d).max() < 0.1 * c.u.min()
    f, _ = _forces(p)
    f_ref, _ = _forces(ref)
    return float(np.linalg.norm(d)), 2.0 * (np.linalg.norm(f) + np.linalg.norm(f_ref)) / lam_min


@pytest.mark.parametrize("kind", ["linear", "extrapolate"])
def test_prediction_does_not_change_the_static_state(step, kind):
    start, ref = step
    if kind == "linear":
        pred = predict.predict_linear(start)
    else:  # the step's own non-affine displacement, as from a previous identical step, 1.5x too long
        pred = predict.predict_extrapolate(start, 1.5 * (ref.positions - start.positions))
    assert pred.accepted and pred.max_displacement > 0
    got, rep = jamkit.relax(pred.packing, tol=1e-6)
    assert rep.converged
    dist, bound = _distance_and_bound(got, ref)
    assert dist <= bound


def test_prediction_never_raises_the_energy(step):
    # A wild "previous displacement" (0.2 d_S random per disk) would raise the energy many-fold: the
    # guard must halve it until it lowers the energy, or refuse it. Energies from the kernel, not predict.
    start, _ = step
    g = np.random.default_rng(0)
    e0 = _forces(start)[1]
    for _ in range(5):
        pred = predict.predict_extrapolate(start, g.normal(0.0, 0.2, (start.n, 2)))
        assert _forces(pred.packing)[1] <= e0
        assert pred.accepted or pred.packing is start


def test_prediction_of_a_frictional_step_loads_the_springs():
    # The predicted displacement (half of the step's own relaxation: downhill, so it is accepted) is a
    # tangential slip of the sticking contacts: the predicted packing's springs must carry it (all
    # springs zero before, nonzero after).
    q = scenarios.dense(60, 0.95, seed=2, mu=0.5, boundary="periodic")
    start = scale_container(q, 0.999).replace(spring_pairs=None, spring_vectors=None, wall_springs=None)
    relaxed, _ = jamkit.relax(start)
    pred = predict.predict_extrapolate(start, 0.5 * start.boundary.displacement(relaxed.positions - start.positions))
    assert pred.accepted
    assert pred.packing.spring_vectors is not None and np.abs(pred.packing.spring_vectors).max() > 0


def test_bad_predictor_options_fail_loudly():
    p = scenarios.loose(20, seed=0)
    with pytest.raises(InputError, match="unknown predictor"):
        next(compress(p, 0.5, 0.05, predictor="newton"))
    with pytest.raises(InputError, match="frictionless"):
        next(compress(scenarios.loose(20, seed=0, mu=0.5), 0.5, 0.05, predictor="linear"))
    with pytest.raises(InputError, match="frictionless"):
        predict.predict_linear(scenarios.loose(20, seed=0, mu=0.5))
    with pytest.raises(InputError, match="previous displacement"):
        predict.predict_extrapolate(p, np.zeros((3, 2)))


@pytest.mark.parametrize("kind", ["linear", "extrapolate"])
def test_compression_with_a_predictor_reaches_the_same_states(kind):
    # Three elastic 0.1 % steps of a dense periodic packing: the same contact network and P* as without
    # a predictor. P* is a sum of forces, each known to the tolerance tol * f_mean; relative 1e-4 is the
    # tol = 1e-6 residual over the ~1e2 contacts per unit of P* resolution, with two decades of margin.
    q = scenarios.dense(80, 1.2, seed=0, boundary="periodic", tol=1e-10)
    rho = q.rho_v
    plain = list(compress(q, rho + 0.003, 0.001, relax_start=False))
    pred = list(compress(q, rho + 0.003, 0.001, relax_start=False, predictor=kind))
    assert len(plain) == len(pred) == 4
    for a, b in zip(plain, pred):
        assert a.measures["z"] == b.measures["z"]
        assert b.measures["p_star"] == pytest.approx(a.measures["p_star"], rel=1e-4)


def test_frictional_compression_with_extrapolation_converges():
    # The frictional path of compress(predictor='extrapolate'): every state is relaxed to the tolerance
    # (torques included) and carries springs; the first step has no previous displacement to extrapolate.
    q = scenarios.dense(60, 0.95, seed=2, mu=0.5, boundary="periodic")
    states = list(compress(q, q.rho_v + 0.003, 0.001, relax_start=False, predictor="extrapolate"))
    assert len(states) == 4
    for st in states[1:]:
        assert st.relax_report.converged  # residual <= tol (forces and torques) or the force floor
        assert st.packing.spring_vectors is not None
