"""Cross-checks against pymunk: the analytic rigid impact, the soft solver's collisions, the hard-disk
jamming protocol, the cross-check table, and (slow) the jamming ensembles of both engines.

Where the engines are expected to differ, and why (docs/pymunk.md):

* Collisions. Normal restitution must agree in all three (analytic, pymunk, jamkit). Tangentially,
  pymunk is a rigid Coulomb impact (sticks with g_t' = 0), jamkit a tangential spring capped by Coulomb:
  both give J_t = mu J_n when the contact slides throughout, but below the sliding threshold the soft
  spring springs back (beta > 0). So the classification must agree, and beta only when sliding.
* Jamming. pymunk's hard disks are compressed by a moving wall until it is blocked (dynamic arrest, no
  stiffness); jamkit's soft disks are minimised after each compression step and jam where P* leaves
  zero. Arrested packings sit slightly looser (rho lower by ~0.003) and are slightly hypostatic (Z'
  lower by ~0.1); with friction, rigid Coulomb contacts against tangential springs shift rho_J by ~0.01.
  The bands (:func:`jamkit.crosscheck.tolerances.jamming_bands`) are these systematic allowances plus 3 standard
  errors of the ensemble means.
"""

from __future__ import annotations

import math
import time

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

pytest.importorskip("pymunk")

from conftest import DETERMINISTIC  # noqa: E402

from jamkit import crosscheck as cc  # noqa: E402
from jamkit.errors import InputError  # noqa: E402
from jamkit.scenarios import loose  # noqa: E402

CASES = cc.collision_cases()


# --- the analytic impact --------------------------------------------------------------------------

@settings(max_examples=200, **DETERMINISTIC)
@given(r0=st.floats(0.3, 1.0), r1=st.floats(0.3, 1.0), gn=st.floats(-3.0, -0.01), gt=st.floats(-5.0, 5.0),
       w0=st.floats(-3.0, 3.0), e=st.floats(0.0, 1.0), mu=st.one_of(st.just(0.0), st.floats(1e-3, 2.0)),
       angle=st.floats(0.0, 6.3))
def test_rigid_impact_conserves_momentum_and_obeys_coulomb(r0, r1, gn, gt, w0, e, mu, angle):
    n = np.array([math.cos(angle), math.sin(angle)])
    t = np.array([-n[1], n[0]])
    v1 = gn * n + (gt + w0 * r0) * t  # contact velocity (gn, gt) with disk 0 spinning at w0
    o = cc.rigid_collision([r0, r1], [[0.0, 0.0], v1], [w0, 0.0], normal=n, restitution=e, mu=mu)
    assert o.g_n == pytest.approx(gn, abs=1e-12) and o.g_t == pytest.approx(gt, abs=1e-12)
    assert o.e_n == pytest.approx(e, abs=1e-12)
    assert o.j_n == pytest.approx((1 + e) * abs(gn) * (math.pi * r0**2 * math.pi * r1**2)
                                  / (math.pi * r0**2 + math.pi * r1**2), rel=1e-12)
    # Coulomb: |J_t| <= mu J_n; stick <=> g_t' = 0; sliding reduces |g_t| by 3 mu (1 + e) |g_n| without reversal.
    assert abs(o.j_t) <= mu * o.j_n * (1 + 1e-12) + 1e-15
    if abs(gt) < 1e-9:
        return  # g_t is round-off (~1e-17): the regime is arbitrary and g_t' ~ 0 either way
    if o.regime == "stick":
        assert abs(o.g_t_out) <= 1e-12 * (1 + abs(gt))
        assert abs(gt) <= 3 * mu * (1 + e) * abs(gn) * (1 + 1e-12)
    else:
        assert o.g_t_out * gt > 0
        assert abs(o.g_t_out) == pytest.approx(abs(gt) - 3 * mu * (1 + e) * abs(gn), abs=1e-12)
        if mu > 0:
            assert o.slip == pytest.approx(1.0, abs=1e-12)


def test_rigid_impact_does_not_create_energy():
    rng = np.random.default_rng(0)
    for _ in range(200):
        r = rng.uniform(0.3, 1.0, 2)
        m = np.pi * r**2
        v = rng.normal(0, 1, (2, 2))
        w = rng.normal(0, 1, 2)
        n = np.array([1.0, 0.0])
        if (v[1] - v[0]) @ n >= 0:
            v[1, 0] = v[0, 0] - abs(v[1, 0]) - 0.1
        o = cc.rigid_collision(r, v, w, normal=n, restitution=float(rng.uniform()), mu=float(rng.uniform(0, 2)))
        # kinetic energy change = work of the impulse at the mean contact velocity (<= 0 for e <= 1)
        work = 0.5 * (o.j_n * (o.g_n + o.g_n_out) + o.j_t * (o.g_t + o.g_t_out))
        assert work <= 1e-12 * (1 + np.sum(m * np.sum(v**2, axis=1)))


# --- soft solver against the rigid impact ------------------------------------------------------

@pytest.mark.parametrize("case", CASES, ids=lambda c: c["name"])
def test_soft_collision_matches_the_rigid_outcome_where_it_must(case):
    kw = {k: case[k] for k in ("normal", "restitution", "mu")}
    args = (case["radii"], case["velocities"], case["spins"])
    rig, soft = cc.rigid_collision(*args, **kw), cc.soft_collision(*args, **kw)
    assert soft.e_n == pytest.approx(rig.e_n, abs=cc.TOLERANCES["soft_e"])
    if case["mu"] == 0:
        return
    slid = soft.slip >= 1 - cc.TOLERANCES["slip_class"]
    assert slid == (rig.regime == "slide")
    if rig.regime == "slide":
        assert soft.beta == pytest.approx(rig.beta, abs=cc.TOLERANCES["soft_t"])
    else:
        # The soft spring stores energy and gives it back: the rigid contact sticks (beta = 0), the
        # soft one reverses the slip. Coulomb still bounds the tangential impulse.
        assert soft.beta > 0.05 and soft.slip < 1


def test_soft_collision_converges_at_first_order_in_dt():
    rows = cc.collision_convergence(steps=(50, 100, 200, 400))
    err = [r["err_e"] for r in rows]
    for a, b in zip(err, err[1:]):
        assert a / b == pytest.approx(2.0, rel=0.25)
    assert rows[-1]["err_beta"] < cc.TOLERANCES["soft_t"]


def test_collision_inputs_are_validated():
    with pytest.raises(InputError):
        cc.rigid_collision([0.5, 0.5], [[0, 0], [1.0, 0]])  # separating
    with pytest.raises(InputError):
        cc.rigid_collision([0.5, -0.5], [[0, 0], [-1.0, 0]])
    with pytest.raises(InputError):
        cc.rigid_collision([0.5, 0.5], [[0, 0], [-1.0, 0]], restitution=1.5)
    with pytest.raises(InputError):
        cc.soft_collision([0.5, 0.5], [[0, 0], [-1.0, 0]], restitution=0.0)
    with pytest.raises(InputError):
        cc.soft_collision([0.5, 0.5], [[0, 0], [-1.0, 0]], epsilon=0.5)


# --- hard-disk jamming in pymunk (fast smoke test) ---------------------------------------------

def test_compress_to_jamming_reaches_a_blocked_hard_disk_packing():
    from jamkit.backends.pymunk import compress_to_jamming

    t = time.perf_counter()
    hj = compress_to_jamming(loose(120, 1))
    assert time.perf_counter() - t < 30
    assert 0.76 < hj.rho_v < 0.86
    # Small packings jam looser and with more rattlers than N = 500 (the wall layer weighs more).
    assert 3.0 < hj.z_no_rattlers < 4.2 and 0 <= hj.rattler_fraction < 0.3
    # Blocked past the 1e-4 stop criterion (that part holds by construction), and not far past it: the
    # wall moves 5e-4 d_S between two checks, and no overlap can grow by more than the wall's travel
    # plus the overlap correction's own error (~2e-5), so the mean stays below 1e-4 + 5e-4.
    assert hj.mean_overlap > 1e-4
    assert hj.mean_overlap < 1e-4 + 5e-4
    assert hj.packing.n == 120 and abs(hj.packing.rho_v / hj.rho_v - 1) < 1e-4  # circle of radius h vs n-gon
    with pytest.raises(InputError):
        compress_to_jamming(loose(20, 1), wall_speed=-1.0)


# --- the table ------------------------------------------------------------------------------------

def test_format_table_lists_every_row_and_counts_passes():
    rows = [dict(check="a", jamkit=1.0, pymunk=1.5e-13, tolerance=1e-11, passed=True, note="x"),
            dict(check="b", jamkit="slide", pymunk="stick", tolerance=0, passed=False, note="")]
    text = cc.format_table(rows)
    assert "1 of 2 checks passed" in text and "NO" in text and "1.50e-13" in text
    with pytest.raises(InputError):
        cc.format_table("not rows")


@pytest.mark.parametrize("kw", [dict(n=10), dict(n=500.0), dict(seeds=1), dict(seeds=True), dict(mu=-0.1),
                                dict(mu=float("nan"))])
def test_run_crosscheck_validates_its_inputs(kw):
    with pytest.raises(InputError):
        cc.run_crosscheck(**kw)


def test_jamming_bands_add_systematic_and_three_standard_errors():
    summ = {f"{e}_{k}": (m, 0.01) for e in ("jamkit", "pymunk") for k, m in
            (("rho", 0.82), ("z_nr", 3.7), ("z", 3.6), ("rattlers", 0.05))}
    summ.update(jamkit_z_gap=(3.6, 0.02), jamkit_rattlers_gap=(0.05, 0.0))
    b = cc.jamming_bands(dict(seeds=5, mu=0.0, summary=summ))
    se = math.sqrt(2 * 0.01**2 / 5)
    assert b["rho"][0] == pytest.approx(cc.SYSTEMATIC["rho"][0] + 3 * se)
    # Z with rattlers is compared only under one touching rule; it borrows the Z' allowance.
    assert b["z_gap"][0] == pytest.approx(cc.SYSTEMATIC["z_nr"][0] + 3 * math.sqrt((0.02**2 + 0.01**2) / 5))
    assert b["rattlers_gap"][0] == pytest.approx(cc.SYSTEMATIC["rattlers"][0] + 3 * math.sqrt(0.01**2 / 5))
    assert "z" not in b
    assert cc.jamming_bands(dict(seeds=5, mu=0.5, summary=summ))["rho"][0] > b["rho"][0]


def test_touching_numbers_count_gaps_and_overlaps():
    """Frictional disks (a rattler has fewer than 2 contacts). A row of four with gaps -1e-3 (overlap),
    5e-5 (touching at gap_tol = 1e-4) and 2e-4 (not touching); and two overlapping disks each 5e-5 from
    the wall. Worked by hand: the row has 2 touching pairs (3 at gap_tol = 1e-3) and, removed
    iteratively, only rattlers; the wall pair holds each other against the wall (1 disk + 1 wall contact
    each), so it is not. Z = 2 M / N counts disk-disk pairs only."""
    import jamkit
    r, R = 0.5, 5.0
    x = [0.0, 1.0 - 1e-3, 2.0 - 1e-3 + 5e-5, 3.0 - 1e-3 + 5e-5 + 2e-4]
    rho = R - r - 5e-5
    th = math.asin((2 * r - 1e-3) / (2 * rho))
    pos = [[xx - 1.5, 0.0] for xx in x] + [[rho * math.sin(a), rho * math.cos(a)] for a in (-th, th)]
    p = jamkit.Packing(pos, [r] * 6, boundary=jamkit.CircularWall(R), law=jamkit.LinearContact(mu=0.5))
    z, z_nr, fr = cc.touching_numbers(p, 1e-4)
    assert z == pytest.approx(2 * 3 / 6) and fr == pytest.approx(4 / 6) and z_nr == pytest.approx(1.0)
    z, z_nr, fr = cc.touching_numbers(p, 1e-3)
    assert z == pytest.approx(2 * 4 / 6) and fr == pytest.approx(4 / 6)


# --- slow: the ensembles ----------------------------------------------------------------------------

@pytest.mark.slow
@pytest.mark.parametrize("mu", [0.0, 0.5])
def test_jamming_ensembles_agree_within_the_bands(mu):
    """N = 500, 5 seeds: rho_VC and Z_C without rattlers, pymunk against jamkit, within the bands.
    Measured on a 2-core machine: 109 s (mu = 0) and 115 s (mu = 0.5); up to twice that when shared."""
    ens = cc.jamming_ensemble(500, 5, mu)
    bands = cc.jamming_bands(ens)
    s = ens["summary"]
    for key in ("rho", "z_nr", "z_gap", "rattlers_gap"):
        diff = abs(s[f"jamkit_{key}"][0] - s[f"pymunk_{key.removesuffix('_gap')}"][0])
        assert diff <= bands[key][0], (key, diff, bands[key])
