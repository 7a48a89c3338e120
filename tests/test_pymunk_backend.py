"""The pymunk backend: the scene it builds, bulk reads, contact geometry against jamkit, events, the
segment ring and its kinematic motion, and two-disk collisions against the analytic rigid impact.

Where the engines are expected to agree exactly: geometry (both compute the same circle-circle and
circle-line distances in double precision) and the one-impulse outcome of an isolated impact. Where
they are not: anything involving stiffness (pymunk has none). See docs/pymunk.md.
"""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

pymunk = pytest.importorskip("pymunk")

from conftest import DETERMINISTIC  # noqa: E402

import jamkit  # noqa: E402
from jamkit import constants  # noqa: E402
from jamkit.backends import pymunk as pm  # noqa: E402
from jamkit.crosscheck import TOLERANCES, collision_cases, pymunk_collision, rigid_collision  # noqa: E402
from jamkit.errors import InputError  # noqa: E402
from jamkit.measure import contacts  # noqa: E402
from jamkit.neighbors import contact_pairs  # noqa: E402
from jamkit.protocols import squeeze_to  # noqa: E402
from jamkit.scenarios import loose  # noqa: E402

GEOM = TOLERANCES["geometry"]


# --- packaging ------------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def without_pymunk() -> dict:
    """One fresh interpreter for the three claims about jamkit without pymunk (one start-up, not three):
    first which modules ``import jamkit, jamkit.crosscheck`` loaded (before pymunk is hidden, so that the
    core's own imports are what is seen), then, with ``pymunk`` hidden, the backend's import error and
    which backend modules docs/build_api.py's walk lists (a package whose import raises InputError)."""
    import json
    from pathlib import Path

    build_api = Path(__file__).resolve().parents[1] / "docs" / "build_api.py"
    code = (
        "import sys, json, importlib.util\n"
        "import jamkit, jamkit.crosscheck\n"
        "core = ['pymunk' in sys.modules, 'jamkit.backends.pymunk' in sys.modules]\n"
        "sys.modules['pymunk'] = None; sys.modules['pymunk.batch'] = None\n"
        "try:\n"
        "    import jamkit.backends.pymunk\n"
        "    missing = 'imported'\n"
        "except jamkit.errors.InputError as e:\n"
        "    missing = 'OK ' + str(e)\n"
        f"spec = importlib.util.spec_from_file_location('build_api', {str(build_api)!r})\n"
        "m = importlib.util.module_from_spec(spec); spec.loader.exec_module(m)\n"
        "listed = [n for n in m.public_modules() if 'pymunk' in n]\n"
        "print(json.dumps(dict(core=core, missing=missing, listed=listed)))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stdout + out.stderr
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_missing_pymunk_raises_an_input_error_naming_the_extra(without_pymunk):
    assert without_pymunk["missing"].startswith("OK"), without_pymunk
    assert "pip install jamkit[pymunk]" in without_pymunk["missing"]


def test_the_core_does_not_import_pymunk(without_pymunk):
    assert without_pymunk["core"] == [False, False], without_pymunk


def test_the_api_reference_leaves_the_backend_out_without_pymunk(without_pymunk):
    """docs/build_api.py walks jamkit's packages; the backend is a package, whose import raises
    InputError without pymunk: the walk must list it as left out, not stop."""
    assert without_pymunk["listed"] == ["!jamkit.backends.pymunk"], without_pymunk


def test_a_pymunk_without_the_private_symbol_fails_at_import_with_a_jamkit_error():
    """The shim checks pymunk's private API when the backend is imported: a pymunk whose cffi module
    lacks cpShapesCollide must stop there with a sentence naming the symbol and the checked versions."""
    code = (
        "import types, pymunk.batch, pymunk._chipmunk_cffi as c\n"
        "c.lib = types.SimpleNamespace()\n"
        "import jamkit.errors\n"
        "try:\n"
        "    import jamkit.backends.pymunk\n"
        "except jamkit.errors.JamkitError as e:\n"
        "    print('OK', e)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.stdout.startswith("OK"), out.stdout + out.stderr
    assert "cpShapesCollide" in out.stdout and "7.4.0" in out.stdout


def test_private_api_check_names_a_missing_function_or_attribute():
    from types import SimpleNamespace

    from jamkit.backends.pymunk import _chipmunk
    from jamkit.errors import JamkitError

    _chipmunk.check_private_api()  # the installed pymunk has them
    with pytest.raises(JamkitError, match="cpShapesCollide"):
        _chipmunk.check_private_api(lib=SimpleNamespace())
    with pytest.raises(JamkitError, match=r"Shape\._shape"):
        _chipmunk.check_private_api(shape=object())


def test_only_the_shim_touches_pymunks_private_api():
    """cffi module, C functions (cp...) and the C-pointer attributes of pymunk objects appear in
    jamkit/backends/pymunk/_chipmunk.py only (jamkit's own Space has ``_shape``/``_space`` attributes of
    its own, so those are looked for in the backend alone)."""
    import re
    from pathlib import Path

    root = Path(jamkit.__file__).parent
    shim = root / "backends" / "pymunk" / "_chipmunk.py"
    anywhere = re.compile(r"_chipmunk_cffi|\bcp[A-Z]\w*\(")
    backend_only = re.compile(r"\._shape\b|\._space\b|\._body\b")
    for f in root.rglob("*.py"):
        if f == shim:
            continue
        text = f.read_text()
        assert not anywhere.search(text), f
        if "backends" in f.parts:
            assert not backend_only.search(text), f


def test_collide_is_chipmunks_circle_segment_test():
    """A disk of radius 0.5 at the origin against the vertical segment x = a (radius 0): distance
    a - 0.5 along +x when they touch (a < 0.5), None when they do not (worked by hand)."""
    from jamkit.backends.pymunk import _chipmunk

    disk = pymunk.Circle(pymunk.Body(1.0, 1.0), 0.5)
    disk.cache_bb()
    wall = pymunk.Body(body_type=pymunk.Body.STATIC)
    for a, expect in ((0.4, -0.1), (0.6, None)):
        seg = pymunk.Segment(wall, (a, -1.0), (a, 1.0), 0.0)
        seg.cache_bb()
        hit = _chipmunk.collide(disk, seg)
        if expect is None:
            assert hit is None
        else:
            assert hit.distance == pytest.approx(expect, abs=1e-15)
            assert hit.normal == pytest.approx((1.0, 0.0), abs=1e-15)
            assert hit.point_a == pytest.approx((0.5, 0.0), abs=1e-15)
            assert hit.point_b == pytest.approx((0.4, 0.0), abs=1e-15)


# --- the scene ------------------------------------------------------------------------------------

def test_scene_has_the_same_masses_moments_and_pair_materials():
    p = loose(40, 1, mu=0.49)
    scene = pm.PymunkScene(p, restitution=0.36)
    assert scene.space.gravity == (0, 0)
    assert scene.space.sleep_time_threshold == math.inf
    for k, (b, s) in enumerate(zip(scene.bodies, scene.shapes)):
        assert b.mass == pytest.approx(np.pi * p.radii[k] ** 2, rel=1e-15)
        assert b.moment == pytest.approx(0.5 * b.mass * p.radii[k] ** 2, rel=1e-15)
        assert s.radius == p.radii[k]
        # pymunk multiplies the two shapes' values: the pair must get mu and e.
        assert s.friction * s.friction == pytest.approx(0.49, rel=1e-15)
        assert s.elasticity * s.elasticity == pytest.approx(0.36, rel=1e-15)
    seg = scene.wall_shapes[0]
    assert scene.shapes[0].friction * seg.friction == pytest.approx(0.49, rel=1e-15)
    assert scene.shapes[0].elasticity * seg.elasticity == pytest.approx(0.36, rel=1e-15)


def test_wall_friction_of_the_circular_wall_is_the_pair_value():
    p = loose(20, 2, mu=0.25)
    p = p.replace(boundary=jamkit.CircularWall(radius=p.boundary.radius, mu=0.64))
    scene = pm.PymunkScene(p)
    assert scene.shapes[3].friction * scene.wall_shapes[5].friction == pytest.approx(0.64, rel=1e-15)


def test_bulk_reads_match_the_per_body_api():
    rng = np.random.default_rng(3)
    p = loose(200, 4, mu=0.3)
    p = p.replace(velocities=rng.normal(0, 0.1, (200, 2)), spins=rng.normal(0, 0.1, 200))
    scene = pm.PymunkScene(p)
    scene.set_wall_speed(0.01)
    scene.step(0.05, 20)
    pos, vel, spin = scene.state()
    assert np.array_equal(pos, np.array([tuple(b.position) for b in scene.bodies]))
    assert np.array_equal(vel, np.array([tuple(b.velocity) for b in scene.bodies]))
    assert np.array_equal(spin, np.array([b.angular_velocity for b in scene.bodies]))
    assert np.array_equal(scene.positions, pos)


def test_bulk_writes_match_the_per_body_api():
    """set_velocities writes every disk in one C loop; each body must then hold its own row, and the
    wall segments keep their velocity."""
    rng = np.random.default_rng(5)
    p = loose(150, 4, mu=0.3)
    scene = pm.PymunkScene(p)
    scene.set_wall_speed(0.01)
    wall_v = [tuple(b.velocity) for b in scene.wall_bodies]
    v, w = rng.normal(0, 0.1, (150, 2)), rng.normal(0, 0.1, 150)
    scene.set_velocities(v, w)
    assert np.array_equal(np.array([tuple(b.velocity) for b in scene.bodies]), v)
    assert np.array_equal(np.array([b.angular_velocity for b in scene.bodies]), w)
    assert [tuple(b.velocity) for b in scene.wall_bodies] == wall_v
    scene.set_velocities(spins=np.zeros(150))  # velocities kept
    assert np.array_equal(scene.velocities, v) and np.array_equal(scene.spins, np.zeros(150))
    for bad in (dict(velocities=np.zeros((149, 2))), dict(spins=np.full(150, np.nan))):
        with pytest.raises(InputError):
            scene.set_velocities(**bad)


def test_bad_input_is_refused_with_input_errors():
    p = loose(10, 0)
    for kw in (dict(restitution=1.5), dict(mu=-1.0), dict(iterations=0), dict(collision_slop=-1.0),
               dict(collision_bias=2.0), dict(damping=0.0)):
        with pytest.raises(InputError):
            pm.PymunkScene(p, **kw)
    with pytest.raises(InputError, match="periodic"):
        pm.PymunkScene(loose(10, 0, boundary="periodic"))
    with pytest.raises(InputError):
        pm.PymunkScene("not a packing")
    with pytest.raises(InputError):
        pm.ring_error(1.0, 2)
    with pytest.raises(InputError):
        pm.contact_geometry(p, wall="square")
    frictionless = loose(10, 0)
    bnd = jamkit.CircularWall(radius=frictionless.boundary.radius, mu=0.5)
    with pytest.raises(InputError, match="frictional wall"):
        pm.PymunkScene(frictionless.replace(boundary=bnd))


# --- contact geometry -----------------------------------------------------------------------------

def _random_dense(seed: int, n: int, density: float) -> jamkit.Packing:
    """Disks of the paper's two radii placed uniformly in a circle at rho_V = ``density``: most overlap
    each other and many overlap the wall (centres up to R - r/2 from the centre)."""
    g = np.random.default_rng(seed)
    radii = jamkit.bidisperse_radii(n, seed=seed)
    R = math.sqrt(np.sum(radii**2) / density)
    rad = (R - 0.5 * radii) * np.sqrt(g.uniform(0, 1, n))
    ang = g.uniform(0, 2 * np.pi, n)
    pos = np.column_stack((rad * np.cos(ang), rad * np.sin(ang)))
    return jamkit.Packing(pos, radii, boundary=jamkit.CircularWall(radius=R))


@settings(max_examples=40, **DETERMINISTIC)
@given(seed=st.integers(0, 10_000), n=st.integers(2, 120), density=st.floats(0.3, 1.4))
def test_contact_geometry_is_identical_to_jamkits_with_the_wall(seed, n, density):
    p = _random_dense(seed, n, density)
    jk = contacts(p)
    c = pm.contact_geometry(p)
    # The raw pair set (u > 0) and jamkit's neighbour search.
    assert np.array_equal(c.pairs, contact_pairs(p.positions, p.radii, p.boundary))
    keep = c.u > constants.CONTACT_OVERLAP
    assert np.array_equal(c.pairs[keep], jk.pairs)
    np.testing.assert_allclose(c.u[keep], jk.u, rtol=0, atol=GEOM)
    np.testing.assert_allclose(c.normal[keep], jk.normal, rtol=0, atol=GEOM)
    x_c = p.positions[jk.pairs[:, 0]] + (p.radii[jk.pairs[:, 0]] - 0.5 * jk.u)[:, None] * jk.normal
    np.testing.assert_allclose(c.point[keep], x_c, rtol=0, atol=GEOM)
    wkeep = c.wall_u > constants.CONTACT_OVERLAP
    assert np.array_equal(c.wall_index[wkeep], jk.wall_index)
    np.testing.assert_allclose(c.wall_u[wkeep], jk.wall_u, rtol=0, atol=GEOM)
    np.testing.assert_allclose(c.wall_normal[wkeep], jk.wall_normal, rtol=0, atol=GEOM)


def test_a_relaxed_dense_packing_has_identical_geometry():
    from jamkit.crosscheck import compare_contact_geometry

    p, _ = jamkit.relax(squeeze_to(loose(150, 3), 0.9), tol=1e-4)
    g = compare_contact_geometry(p)
    assert g["pairs_equal"] and g["raw_pairs_equal"] and g["wall_equal"]
    assert g["n_pairs"] > 250 and g["n_wall"] > 20
    for key in ("depth", "normal", "point", "wall_depth", "wall_normal", "wall_point"):
        assert g[key] <= GEOM, key
    # The ring: depth deficit in [0, R (1 - cos(pi/n))], normals within the chord angle.
    assert -GEOM <= g["ring_depth_min"] and g["ring_depth"] <= g["ring_bound"] + GEOM
    assert g["ring_normal"] <= g["ring_normal_bound"] + GEOM
    assert g["ring_missing"] == 0


@pytest.mark.parametrize("n_seg", [64, 500])
def test_ring_depth_deficit_is_bounded_by_the_polygon_error(n_seg):
    """For every disk and the chord nearest to it: u_circle - u_segment = rho (1 - cos delta) lies in
    [0, R (1 - cos(pi/n))]; with few segments the bound is large enough to see it attained."""
    p = _random_dense(11, 300, 0.8)
    ring = pm.contact_geometry(p, wall="ring", n_segments=n_seg)
    k, u, normal = ring.deepest_wall()
    rr = np.hypot(p.positions[:, 0], p.positions[:, 1])
    deficit = (rr + p.radii - p.boundary.radius)[k] - u
    bound = pm.ring_error(p.boundary.radius, n_seg)
    assert deficit.min() >= -GEOM and deficit.max() <= bound + GEOM
    assert deficit.max() > 0.2 * bound  # the bound is tight, not vacuous
    # pymunk's depth against the nearest chord is the analytic x . n_k + r - h, its normal n_k.
    kk = np.rint(np.arctan2(p.positions[k, 1], p.positions[k, 0]) * n_seg / (2 * np.pi))
    a = 2 * np.pi * kk / n_seg
    u_line = p.positions[k, 0] * np.cos(a) + p.positions[k, 1] * np.sin(a) + p.radii[k] - p.boundary.radius
    np.testing.assert_allclose(u, u_line, rtol=0, atol=GEOM)
    np.testing.assert_allclose(normal, np.column_stack((np.cos(a), np.sin(a))), rtol=0, atol=GEOM)
    # every disk deeper into the circle than the bound touches the ring
    assert set(np.flatnonzero(rr + p.radii - p.boundary.radius > bound)) <= set(k.tolist())


def test_touching_counts_gaps_below_the_tolerance_against_disks_and_chords():
    """Worked by hand: a row of three disks (r = 0.5) with gaps -1e-3 (overlap) and 5e-5 along y = 0 on
    the left, a fourth 3e-4 beyond the third, and a disk on the +x axis 5e-5 inside the chord whose
    normal is (1, 0) (chord 0 of the ring, inner surface x = h = R). At gap_tol = 1e-4 the first two
    pairs and the wall disk touch; the 3e-4 pair does not (nor at twice the tolerance)."""
    r, R = 0.5, 6.0
    x = [-4.0, -4.0 + 1.0 - 1e-3]
    x += [x[-1] + 1.0 + 5e-5, x[-1] + 2.0 + 5e-5 + 3e-4]
    pos = [[xx, 0.0] for xx in x] + [[R - r - 5e-5, 0.0]]
    p = jamkit.Packing(pos, [r] * 5, boundary=jamkit.CircularWall(radius=R))
    scene = pm.PymunkScene(p, n_segments=64)
    t = pm.touching(scene, 1e-4)
    assert t.pairs.tolist() == [[0, 1], [1, 2]]
    np.testing.assert_allclose(t.gap, [-1e-3, 5e-5], rtol=0, atol=1e-12)  # round-off of O(R) coordinates
    assert t.wall_index.tolist() == [4]
    np.testing.assert_allclose(t.wall_gap, [5e-5], rtol=0, atol=1e-12)
    assert pm.touching(scene, 1e-3).pairs.tolist() == [[0, 1], [1, 2], [2, 3]]


def test_segments_for_meets_its_tolerance():
    for R in (3.0, 15.0, 40.0):
        n = pm.segments_for(R, 1e-5)
        assert pm.ring_error(R, n) <= 1e-5 < pm.ring_error(R, n - 1) or n == 64


# --- events and the moving wall -------------------------------------------------------------------

def test_begin_and_separate_map_onto_pairs_and_the_wall():
    p = jamkit.Packing([[-1.0, 0.0], [1.0, 0.0], [0.0, 2.0]], [0.5, 0.5, 0.5],
                       boundary=jamkit.CircularWall(radius=3.0),
                       velocities=[[0.5, 0.0], [-0.5, 0.0], [0.0, 0.4]])
    scene = pm.PymunkScene(p, restitution=1.0, events=True)
    scene.step(0.01, 200)  # 0 and 1 meet at t = 1 and part; 2 reaches the wall at t = 1.25
    assert (0, 1) in scene.events.began and (0, 1) in scene.events.ended
    assert (2, pm.WALL) in scene.events.began and (2, pm.WALL) in scene.events.ended
    assert scene.events.began.index((0, 1)) < scene.events.began.index((2, pm.WALL))
    ev = scene.events.as_contact_events()
    assert ev.empty  # every contact that began also ended: no net change
    scene.events.clear()
    assert scene.events.began == [] and scene.events.ended == []


def test_moving_wall_changes_the_apothem_and_rho_v():
    p = loose(100, 5)
    scene = pm.PymunkScene(p, n_segments=256)
    h0 = scene.apothem
    assert h0 == pytest.approx(p.boundary.radius, rel=1e-14)
    assert scene.area == pytest.approx(256 * h0**2 * math.tan(math.pi / 256), rel=1e-14)
    scene.set_wall_speed(0.05)
    scene.step(0.02, 100)
    assert scene.apothem == pytest.approx(h0 - 0.05 * 2.0, rel=1e-12)
    assert scene.rho_v == pytest.approx(p.disk_area / scene.area, rel=1e-14)
    q = scene.to_packing()
    assert q.boundary.radius == pytest.approx(scene.apothem, rel=1e-15)
    # No disk got through the ring: every centre lies inside the polygon (gap > -overlap tolerance).
    assert scene.wall_gaps().min() > -0.01


def test_fast_wall_does_not_tunnel_below_the_documented_step():
    """The wall advances 0.05 d_S per step here, 500 times the jamming protocol's; still nothing escapes
    (a disk must move r + s >= 0.55 d_S in one step to jump a segment)."""
    p = loose(200, 6)
    scene = pm.PymunkScene(p, n_segments=512)
    scene.set_wall_speed(1.0)
    scene.step(0.05, 60)
    pos = scene.positions
    assert np.all(scene.wall_gaps(pos) > -0.2)
    assert np.all(np.hypot(pos[:, 0], pos[:, 1]) < scene.apothem)


def test_a_contact_probe_before_the_first_step_leaves_the_trajectory_bit_identical():
    """contacts() before any step runs a collision pass of dt = 1e-300 with every velocity zeroed and
    the overlap correction off: no impulse, so no cached impulse for the next step's warm start (which
    scales them by dt / 1e-300) and no trace on the trajectory. A dense frictional packing (many
    overlapping contacts, where a non-zero probe impulse would be amplified ~1e298)."""
    rng = np.random.default_rng(1)
    p = squeeze_to(loose(200, 7, mu=0.3), 0.85)
    p = p.replace(velocities=rng.normal(0, 0.1, (200, 2)), spins=rng.normal(0, 0.1, 200))
    states = []
    for probe in (True, False):
        scene = pm.PymunkScene(p)
        scene.set_wall_speed(0.01)
        if probe:
            c = scene.contacts()
            assert c.n_contacts > 100 and np.all(c.impulse == 0) and np.all(c.wall_impulse == 0)
        scene.step(0.02, 50)
        states.append(scene.state())
    for a, b in zip(*states):
        assert np.array_equal(a, b)


def test_contacts_after_a_step_are_those_of_the_current_positions():
    p = squeeze_to(loose(150, 7), 0.8)
    scene = pm.PymunkScene(p)
    scene.set_wall_speed(0.01)
    scene.step(0.02, 10)
    q = scene.to_packing()
    c = scene.contacts()
    assert np.array_equal(c.pairs, contact_pairs(q.positions, q.radii, q.boundary))


# --- collisions -----------------------------------------------------------------------------------

@pytest.mark.parametrize("case", collision_cases(), ids=lambda c: c["name"])
def test_pymunk_impact_is_the_rigid_impact(case):
    """With the exact-normal placement pymunk resolves the impact by one impulse: restitution, stick and
    slip equal the analytic values to round-off (pair elasticity = e, pair friction = mu)."""
    kw = {k: case[k] for k in ("normal", "restitution", "mu")}
    args = (case["radii"], case["velocities"], case["spins"])
    rig, got = rigid_collision(*args, **kw), pymunk_collision(*args, **kw)
    assert got.e_n == pytest.approx(rig.e_n, abs=TOLERANCES["pymunk_e"])
    assert got.g_t_out == pytest.approx(rig.g_t_out, abs=TOLERANCES["pymunk_t"])
    assert got.j_n == pytest.approx(rig.j_n, rel=1e-12)
    if case["mu"] > 0:
        assert got.slip == pytest.approx(rig.slip, abs=TOLERANCES["pymunk_t"])


def test_flying_in_converges_to_the_rigid_impact_at_first_order():
    """Flying in, pymunk sees the contact only after the disks overlap, at most one step after they
    touched, with the normal turned by theta <= |g_t| dt / D. In that frame the approach speed reads
    g_n + g_t theta, so |e_n error| <= (1 + e) g_t^2 dt / (|g_n| D): first order in dt, for every phase
    of the arrival within a step."""
    case = collision_cases()[3]
    kw = {k: case[k] for k in ("normal", "restitution", "mu")}
    args = (case["radii"], case["velocities"], case["spins"])
    rig = rigid_collision(*args, **kw)
    coef = (1 + case["restitution"]) * rig.g_t**2 / (abs(rig.g_n) * sum(case["radii"]))
    worst = {}
    for dt in (4e-3, 1e-3, 2.5e-4):
        errs = [abs(pymunk_collision(*args, **kw, dt=dt, approach=0.3 + phase * dt).e_n - rig.e_n)
                for phase in (0.05, 0.3, 0.55, 0.8)]
        assert max(errs) <= coef * dt
        worst[dt] = max(errs)
    assert worst[2.5e-4] < worst[4e-3] / 8


def test_two_disk_collision_refuses_separating_disks():
    with pytest.raises(InputError):
        pm.two_disk_collision([0.5, 0.5], [[0, 0], [1.0, 0]])
