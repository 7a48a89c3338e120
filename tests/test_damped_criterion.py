"""The damped method's stopping rule judges the contact forces, not the damped ones (regression: global
viscous damping used to cancel part of the unbalanced force and report convergence early)."""

import numpy as np
import pytest

import jamkit
from jamkit.scenarios import dense
from jamkit.system import System


@pytest.mark.parametrize("damping,strength", [("viscous", 2.0), ("local", 0.7)])
def test_reported_residual_is_that_of_the_returned_packing(damping, strength):
    p = dense(150, 0.88, seed=1)
    p = p.replace(boundary=p.boundary.scaled(0.999))
    q, rep = jamkit.relax(p, method="damped", damping=damping, damping_strength=strength, tol=1e-3)
    force, stats = System(q, "numpy").forces()  # q is at rest: no dashpot or damping force
    residual = np.sqrt(np.max(np.sum(force**2, axis=1))) / (stats.normal_force_sum / stats.n_contacts)
    # Same positions, other kernel: equal up to the kernels' 1e-12 agreement.
    assert residual == pytest.approx(rep.residual, rel=1e-9)
    assert residual <= 1e-3
