"""Relaxation: the three methods agree, K_n drops out in reduced units, the stopping rule and the step
limit behave as documented, and bad input or a too-large time step fails loudly.

Tolerances come from ``conftest.distance_to_minimum``: a state stopped at residual F is within
delta = |F|_2 / lambda_min of the exact minimum of its basin; two such states differ by <= delta_a +
delta_b per coordinate, their overlaps by twice that and P* by |grad P*| (delta_a + delta_b).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import assert_same_static_state, near_static_start, net_force

import jamkit
from jamkit import scenarios
from jamkit.constants import FORCE_FLOOR
from jamkit.protocols import squeeze_to


@pytest.mark.parametrize("boundary", ["circle", "periodic"])
def test_fire_damped_and_lbfgs_reach_the_same_static_packing(boundary):
    """From a start close to a static state (a jammed packing whose container shrank 0.1 %) the three
    methods fall into the same minimum. FIRE and damped dynamics run to tol = 1e-9; L-BFGS-B to 1e-6, as
    its energy round-off stalls it near 1e-7 (PERFORMANCE-NOTES). Each comparison uses the bound derived
    from the two results' actual residuals, so the looser L-BFGS tolerance widens only its own bound."""
    start = near_static_start(100, 5, boundary)
    out = {}
    for method, tol in (("fire", 1e-9), ("damped", 1e-9), ("lbfgs", 1e-6)):
        q, rep = jamkit.relax(start, method=method, tol=tol)
        assert rep.converged and rep.method == method
        assert rep.residual <= tol or rep.max_force <= FORCE_FLOOR
        out[method] = q
    for method in ("damped", "lbfgs"):
        delta = assert_same_static_state(out["fire"], out[method])
        # The comparison is sharp: another minimum differs by O(<u> D) in some overlap; delta is far below.
        assert delta < 1e-2 * jamkit.measure(out["fire"])["u_mean"]


@pytest.mark.parametrize("boundary", ["circle", "periodic"])
def test_reduced_quantities_do_not_depend_on_kn(boundary):
    """Same start relaxed with K_n = 1e3 and 1e6. In reduced units (lengths d_S, forces K_n d_S, time t0 =
    sqrt(m_S / K_n); FIRE's steps are fixed multiples of t0 and the force floor scales with K_n) the two
    runs are the same computation; only the rounding of the scaled numbers differs. So (1) they take the
    same FIRE decisions: the same number of steps and of pair-list rebuilds; (2) "beyond round-off" is
    bounded rigorously by the basin argument: both end within delta of the same minimum, so P*, Z, <U>
    agree to |grad| delta (here ~2e-7 relative for P* at tol = 1e-9; the observed difference is ~1e-15)."""
    start = near_static_start(100, 5, boundary)
    runs = [jamkit.relax(start.replace(law=jamkit.LinearContact(kn=kn)), tol=1e-9) for kn in (1e3, 1e6)]
    (qa, ra), (qb, rb) = runs
    assert ra.steps == rb.steps and ra.n_rebuilds == rb.n_rebuilds
    assert_same_static_state(qa, qb)
    # P* does not depend on K_n, while the absolute pressures carry it (factor 1e3); both to the basin
    # bound above (~2e-7 relative), allowed 1e-6.
    ma, mb = jamkit.measure(qa), jamkit.measure(qb)
    assert mb["p_star"] == pytest.approx(ma["p_star"], rel=1e-6)
    for key in ("p_stress", "p_stress_branch") + (("p_wall",) if boundary == "circle" else ()):
        assert mb[key] == pytest.approx(1e3 * ma[key], rel=1e-6)


def test_frictional_fire_balances_forces_and_torques():
    """The FIRE state of a frictional packing satisfies the documented criterion: max |F| and max |tau|/r
    below tol times the mean contact force (or the absolute floor)."""
    start = near_static_start(100, 5, "circle", 0.5)
    q, rep = jamkit.relax(start, tol=1e-8)
    f = net_force(q)
    assert f.shape[1] == 3
    limit = max(1e-8 * rep.mean_contact_force, FORCE_FLOOR)
    assert np.hypot(f[:, 0], f[:, 1]).max() <= limit * (1 + 1e-9)
    assert np.abs(f[:, 2]).max() <= limit * (1 + 1e-9)
    # The report describes the returned packing.
    c = jamkit.contacts(q)
    assert rep.n_contacts == c.n_contacts + c.wall_index.size


def test_static_packing_needs_no_steps():
    q = near_static_start(60, 2, "circle")
    q, _ = jamkit.relax(q, tol=1e-9)
    q2, rep = jamkit.relax(q, tol=1e-9)
    assert rep.steps == 0 and np.array_equal(q2.positions, q.positions)


def test_unjammed_packing_stops_at_the_force_floor():
    """Below jamming the mean contact force goes to zero; the absolute floor ends the relaxation."""
    p = scenarios.loose(80, seed=1, rho_v=0.4)
    # a few overlaps to remove: squeeze the loose start a little
    p = squeeze_to(p, 0.6)
    q, rep = jamkit.relax(p)
    assert rep.converged
    assert jamkit.measure(q)["p_star"] < 1e-8


def test_step_limit_raises_or_flags():
    start = near_static_start(100, 5, "circle")
    with pytest.raises(jamkit.ConvergenceError, match="max_steps"):
        jamkit.relax(start, tol=1e-9, max_steps=5)
    q, rep = jamkit.relax(start, tol=1e-9, max_steps=5, on_limit="flag")
    assert not rep.converged and rep.reason == "max_steps" and rep.steps == 5
    assert rep.residual > 1e-9
    assert isinstance(q, jamkit.Packing)
    with pytest.raises(jamkit.ConvergenceError):
        jamkit.relax(start, method="damped", tol=1e-9, max_steps=5)
    q, rep = jamkit.relax(start, method="lbfgs", tol=1e-9, max_steps=3, on_limit="flag")
    assert not rep.converged


@pytest.mark.parametrize("kwargs, match", [
    (dict(method="newton"), "unknown relaxation method"),
    (dict(tol=0.0), "tol"),
    (dict(tol=-1e-6), "tol"),
    (dict(tol=float("nan")), "tol"),
    (dict(on_limit="ignore"), "on_limit"),
    (dict(max_steps=0), "max_steps"),
    (dict(max_steps=10.5), "max_steps"),
    (dict(method="damped", damping="magic"), "damping"),
    (dict(method="damped", damping="local", damping_strength=1.0), "Cundall"),
])
def test_bad_relax_arguments_are_input_errors(kwargs, match):
    with pytest.raises(jamkit.InputError, match=match):
        jamkit.relax(near_static_start(60, 2, "circle"), **kwargs)


def test_lbfgs_refuses_friction():
    with pytest.raises(jamkit.InputError, match="frictionless"):
        jamkit.relax(near_static_start(60, 2, "circle", 0.5), method="lbfgs")


@pytest.mark.parametrize("method", ["fire", "damped"])
def test_time_step_above_the_bound_is_refused(method):
    """dt_max = 5 t0 is above 2/omega_max (~0.93 t0 at rho_V = 0.86): refused before the run, naming both."""
    with pytest.raises(jamkit.InstabilityError, match=r"dt = 5 t0.*2/omega_max = 0\.\d+ t0"):
        jamkit.relax(near_static_start(100, 5, "circle"), method=method, dt_max=5.0)


def test_blow_up_during_a_run_is_caught():
    """With the pre-run check switched off, damped dynamics at dt = 5 t0 blows up within a few steps; the
    in-run guard (disks passing through each other / energy growth / non-finite numbers) raises."""
    with pytest.raises(jamkit.InstabilityError, match="numerical blow-up at step"):
        jamkit.relax(near_static_start(100, 5, "circle"), method="damped", dt_max=5.0, check_dt=False)


def test_fire_is_stable_just_below_the_bound():
    """FIRE with dt_max just below 2/omega_max converges (and is not refused)."""
    from jamkit.stability import omega_max

    p = near_static_start(100, 5, "circle")
    bound = 2 / omega_max(p) / p.time_unit
    q, rep = jamkit.relax(p, dt_max=0.95 * bound, tol=1e-8)
    assert rep.converged
    assert math.isfinite(rep.energy)


def test_a_stepped_state_outside_the_wall_is_an_instability_not_an_input_error():
    # Defect: the workspace turned back into a Packing raised InputError ("centre outside the wall"),
    # blaming the user's input for what the integration did.
    from jamkit.errors import InstabilityError
    from jamkit.system import System

    p = jamkit.Packing([[0.0, 0.0], [1.5, 0.0]], [0.5, 0.5], boundary=jamkit.CircularWall(radius=3.0))
    s = System(p, "numpy")
    s.pos[1] = [4.0, 0.0]  # driven through the wall, wholly outside
    with pytest.raises(InstabilityError, match="not a valid packing"):
        s.to_packing()
