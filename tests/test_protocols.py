"""Compression protocols: the affine overlap law, new contacts under affine compression, the stretch
ratio, adaptive steps, and the jamming-point bisection."""

import numpy as np
import pytest

from jamkit import formulas
from jamkit.errors import InputError
from jamkit.measure import contacts, is_jammed
from jamkit.protocols import compress, find_jamming_point, refine_jamming, scale_container
from jamkit.scenarios import dense, loose


@pytest.fixture(scope="module")
def jammed():
    return dense(120, 0.90, seed=4, kernel="numba")


def test_stretch_ratio_lands_on_the_requested_density(jammed):
    rho = jammed.rho_v
    q = scale_container(jammed, formulas.stretch_ratio(rho, 0.005))
    # The derived ratio sqrt(rho / (rho + d rho)) is exact: only round-off of a square root remains.
    assert q.rho_v == pytest.approx(rho + 0.005, rel=1e-14)


def test_affine_fixed_follows_the_overlap_law_for_every_contact(jammed):
    """Eq. 25: u = D - (D - u0) sqrt(rho0 / rho) for every initial contact, Z constant.

    Positions are multiplied by a product of stretch ratios whose round-off grows like k * eps for k
    steps; with |x| ~ 10 and k = 20 the distance error is ~ 1e-13 d_S, hence atol 1e-12."""
    c0 = contacts(jammed)
    states = list(compress(jammed, jammed.rho_v + 0.2, 0.01, protocol="affine-fixed"))
    z0 = states[0].measures["z"]
    key0 = c0.pairs[:, 0] * jammed.n + c0.pairs[:, 1]
    for st in states[1:]:
        assert st.measures["z"] == z0
        c = contacts(st.packing)
        key = c.pairs[:, 0] * jammed.n + c.pairs[:, 1]
        assert np.isin(key0, key).all(), "an affine compression cannot open a contact"
        u = c.u[np.searchsorted(key, key0)]
        law = formulas.affine_fixed_overlap(c0.D, c0.u, jammed.rho_v, st.rho_v)
        np.testing.assert_allclose(u, law, rtol=0, atol=1e-12)


def test_plain_affine_creates_contacts(jammed):
    states = list(compress(jammed, jammed.rho_v + 0.2, 0.02, protocol="affine"))
    z = [s.measures["z"] for s in states]
    assert z[-1] > z[0], "new contacts form under plain affine compression"
    assert all(b >= a for a, b in zip(z, z[1:])), "affine compression only closes gaps"


def test_nonaffine_states_are_static_and_monotone():
    states = list(compress(loose(80, seed=2), 0.95, 0.05, kernel="numba"))
    rho = [s.rho_v for s in states]
    assert rho[0] == pytest.approx(0.4) and rho[-1] == pytest.approx(0.95, rel=1e-12)
    assert all(s.relax_report.converged for s in states)
    ps = [s.measures["p_star"] for s in states]
    assert ps[0] == 0.0 and ps[-1] > 0.01


def test_adaptive_is_fine_near_jamming_and_coarse_elsewhere():
    states = list(compress(loose(80, seed=2), 1.0, 0.01, adaptive=True, kernel="numba"))
    d = np.array([s.d_rho for s in states[1:]])
    jam = np.array([is_jammed(s.measures["p_star"]) for s in states[1:]])
    assert d[~jam].max() == pytest.approx(0.04)            # coarse below jamming
    first = np.flatnonzero(jam)[0]
    assert d[first] == pytest.approx(0.001)                 # the approach was redone finely
    assert d[-2] > d[first]                                  # and coarsened again deep in the jammed phase


#: rho_VC of loose(100, seed) over seeds 100-111 (not the test's seed), measured once before the band
#: was set (2026-12-15, commit of this test): ``[find_jamming_point(loose(100, seed=s), d_rho=0.01,
#: precision=2e-4, kernel="numba").rho_vc for s in range(100, 112)]``: mean 0.80082, sample standard
#: deviation 0.00424 (12 seeds). A new seed falls within 4 sqrt(s^2 + s^2/12) of the mean unless the
#: protocol or the physics changed (4 sigma: a 6e-5 false alarm rate for a normal spread).
RHO_VC_100 = (0.80082, 0.00424, 12)


def test_jamming_point_bisection_brackets_the_transition():
    from jamkit.measure import rattlers
    jp = find_jamming_point(loose(100, seed=5), d_rho=0.01, precision=2e-4, kernel="numba")
    lo, hi = jp.bracket
    # rho_VC is the final bracket's midpoint; the packing reported is the bracket's jammed end.
    assert hi - lo <= 2e-4 and lo < jp.rho_vc < hi and jp.rho_packing == pytest.approx(hi, abs=1e-12)
    assert is_jammed(jp.p_star)
    # Isostatic counting on the rigid (non-rattler) network: N' disks have 2 N' degrees of freedom and
    # one zero mode (rotation about the container's centre: contacts are central, the wall circular).
    # A rigid network needs at least 2 N' - 1 constraints (disk-disk plus disk-wall contacts). Above
    # jamming the excess grows as Z - Z_C ~ Z_C sqrt(delta rho_V) (paper, Fig. 5); the packing is at
    # most the bracket width w above it, so the excess is <= N' Z_C sqrt(w) / 2 contacts, allowed twice
    # that (finite-size prefactor) plus one (positive pressure needs one more than the bare count).
    q = jp.packing
    c = contacts(q)
    rat = rattlers(q, c)
    n_rigid = q.n - int(rat.sum())
    keep = ~rat[c.pairs[:, 0]] & ~rat[c.pairs[:, 1]]
    constraints = int(keep.sum()) + int(np.sum(~rat[c.wall_index]))
    excess = n_rigid * 3.79 * np.sqrt(hi - lo) + 1
    assert 2 * n_rigid - 1 <= constraints <= 2 * n_rigid + excess
    # Not vacuous: most disks are in the rigid network (the ensemble below has Z / Z' ~ 0.95, i.e. ~5 %
    # rattlers at N = 100; an empty network would pass the count trivially).
    assert n_rigid >= 0.8 * q.n
    # rho_VC within 4 seed standard deviations of the ensemble of other seeds (RHO_VC_100).
    mean, std, k = RHO_VC_100
    assert abs(jp.rho_vc - mean) <= 4 * std * np.sqrt(1 + 1 / k)


@pytest.mark.parametrize("bad", [dict(rho_end=0.3), dict(d_rho=0.0), dict(protocol="isotropic")])
def test_bad_compression_input(bad):
    args = dict(rho_end=0.6, d_rho=0.01, protocol="nonaffine")
    args.update(bad)
    with pytest.raises(InputError):
        next(compress(loose(20, seed=1), args.pop("rho_end"), **args))


def test_frictional_jamming_point_lies_in_the_compression_bracket():
    """With friction a trial (one long step from the lower end) can stay unjammed beyond the path's
    first jammed state; the jamming point must still lie inside the bracket the path gave, below its
    first jammed state, so that no jammed state of the path gets Delta rho_V <= 0."""
    states = []
    for st in compress(loose(100, seed=2, mu=10.0), 1.0, 0.02, kernel="numba"):
        states.append(st)
        if is_jammed(st.measures["p_star"]):
            break
    lower, upper = states[-2], states[-1]
    # No cap on halvings and relax's own step limit: this test is about where the point lies, not cost.
    jp = refine_jamming(lower.packing, upper.rho_v, upper.packing, precision=2e-4, kernel="numba",
                        max_halvings=None, trial_steps=200_000)
    lo, hi = jp.bracket
    assert lower.rho_v <= lo < jp.rho_vc < hi <= upper.rho_v
    assert hi - lo <= 2e-4 and is_jammed(jp.p_star)


def test_affine_states_report_the_stress_pressure(jammed):
    """An affine state is not in force balance, so its P* is the stress pressure (Eq. 10 exact form,
    wall lever terms included), recomputed here by brute force from the start packing scaled by
    lambda = sqrt(rho_0 / rho) (Eq. 23): P* = [sum_pairs u (D - u) + sum_wall u_w (r - u_w / 2)] / (2 A*)
    over every overlapping pair (u > CONTACT_OVERLAP, the measurement cut) and wall contact. The scaled
    positions carry a few eps of round-off per step: 1e-12 relative."""
    from jamkit.constants import CONTACT_OVERLAP
    states = list(compress(jammed, jammed.rho_v + 0.1, 0.05, protocol="affine"))
    r = jammed.radii
    i, j = np.triu_indices(jammed.n, 1)
    for st in states[1:]:
        lam = np.sqrt(jammed.rho_v / st.packing.rho_v)
        pos = jammed.positions * lam
        R = jammed.boundary.radius * lam
        u = r[i] + r[j] - np.hypot(*(pos[j] - pos[i]).T)
        u = u[u > CONTACT_OVERLAP]
        D = (r[i] + r[j])[r[i] + r[j] - np.hypot(*(pos[j] - pos[i]).T) > CONTACT_OVERLAP]
        uw = np.hypot(*pos.T) + r - R
        on = uw > CONTACT_OVERLAP
        expected = (np.sum(u * (D - u)) + np.sum(uw[on] * (r[on] - uw[on] / 2))) / (2 * np.pi * R**2)
        m = st.measures
        assert m["p_star"] == pytest.approx(expected, rel=1e-12)
        assert abs(m["p_wall"] - expected) > 1e-3 * expected  # the wall alone is not the pressure here
