"""pymunk idioms on jamkit.Space: Body/Circle/add/remove, on_collision, gravity, damping, attributes.

Where the two engines should agree (the step at which a head-on contact begins, begin/separate
pairing, the velocity decay of space.damping) the test runs pymunk itself; elsewhere the expectation is
derived (free fall, the exponential, the half period of a linear contact)."""

from __future__ import annotations

import math

import numpy as np
import pytest

import jamkit
from jamkit.dynamics import integrate
from jamkit.errors import InputError, InstabilityError
from jamkit.protocols import squeeze_to
from jamkit.scenarios import loose

EPS = np.finfo(float).eps


def _disk(space, x, y, r=0.5, vx=0.0, vy=0.0, **body):
    b = jamkit.Body(**body)
    b.position = (x, y)
    b.velocity = (vx, vy)
    c = jamkit.Circle(b, r)
    space.add(b, c)
    return b, c


# --- bodies, shapes and attributes ---------------------------------------------------------------

def test_body_and_circle_map_onto_the_packing():
    space = jamkit.Space(boundary=jamkit.CircularWall(radius=5.0), kernel="numpy")
    b0, c0 = _disk(space, 1.0, 0.5, r=0.7, vx=0.1)
    b1 = jamkit.Body()
    space.add(b1)  # a body alone is no disk yet ...
    assert space.n == 1
    b1.position = (-2.0, 0.0)
    space.add(jamkit.Circle(b1, 0.5))  # ... until its circle comes in
    p = space.packing
    assert p.positions.tolist() == [[1.0, 0.5], [-2.0, 0.0]] and p.radii.tolist() == [0.7, 0.5]
    assert p.velocities.tolist() == [[0.1, 0.0], [0.0, 0.0]]
    assert b0.mass == pytest.approx(math.pi * 0.49) and b0.moment == pytest.approx(0.5 * math.pi * 0.49 ** 2)
    assert space.bodies == [b0, b1] and space.shapes == [c0, b1._shape]
    # Written between steps, read back from the packing.
    b1.position = (-1.5, 0.25)
    b1.velocity = (0.0, -0.2)
    assert space.packing.positions[1].tolist() == [-1.5, 0.25] and b1.velocity == (0.0, -0.2)
    assert b1.position.x == -1.5 and tuple(b1.position) == (-1.5, 0.25)


def test_unknown_attributes_raise_attribute_error():
    space = jamkit.Space(boundary=jamkit.PeriodicBox(side=6.0))
    b, c = _disk(space, 1.0, 1.0)
    for obj, name in ((space, "gravty"), (b, "positon"), (c, "radus"), (space.wall, "radius")):
        with pytest.raises(AttributeError):
            setattr(obj, name, 1.0)
    with pytest.raises(AttributeError, match="mass"):
        c.density = 0.5  # pymunk's per-shape density: here the body's own mass
    # Per-shape materials act with the soft contacts; a Space with the paper's law refuses them by name.
    paper = jamkit.Space(boundary=jamkit.PeriodicBox(side=6.0), law=jamkit.LinearContact())
    body = jamkit.Body()
    shape = jamkit.Circle(body, 0.5)
    shape.elasticity = 0.5
    with pytest.raises(InputError, match="with_restitution"):
        paper.add(body, shape)


def test_bad_values_raise_input_errors():
    space = jamkit.Space(boundary=jamkit.PeriodicBox(side=6.0), law=jamkit.LinearContact())
    b, _ = _disk(space, 1.0, 1.0)
    with pytest.raises(InputError, match="gravity"):
        space.gravity = (0, 0, -1)
    with pytest.raises(InputError, match="damping"):
        space.damping = 1.5
    with pytest.raises(InputError, match="frictionless"):
        b.angular_velocity = 1.0
    with pytest.raises(InputError, match="offset"):
        jamkit.Circle(jamkit.Body(), 0.5, offset=(0.1, 0))
    with pytest.raises(InputError, match="already has a circle"):
        jamkit.Circle(b, 0.5)
    with pytest.raises(InputError, match="body too"):
        space.add(jamkit.Circle(jamkit.Body(), 0.5))
    with pytest.raises(InputError, match="pre_solve"):
        space.on_collision(pre_solve=lambda a, s, d: None)
    with pytest.raises(InputError, match="swap"):
        space.on_collision(None, 1, begin=lambda a, s, d: None)
    with pytest.raises(InputError, match="already in a Space"):
        space.add(b)
    with pytest.raises(InputError, match=r"on_collision\(begin=f\)"):
        space.on("begin", print)


def test_step_without_gravity_or_damping_is_integrate_bit_for_bit():
    p = squeeze_to(loose(30, seed=4), 0.85)
    p = p.replace(velocities=np.random.default_rng(1).normal(0, 0.01, (30, 2)))
    space = jamkit.Space(p, kernel="numpy")
    space.step(0.05, n_steps=40)
    ref = integrate(p, 0.05, 40, kernel="numpy")
    assert np.array_equal(space.packing.positions, ref.positions)
    assert np.array_equal(space.packing.velocities, ref.velocities)


# --- gravity ---------------------------------------------------------------------------------------

@pytest.mark.parametrize("mass", [None, 5.0])
def test_free_fall_is_exact(mass):
    """Velocity Verlet integrates a constant force exactly: x(t) = x0 + v0 t + g t^2 / 2 and
    v(t) = v0 + g t at every step, up to round-off. Round-off: each of n steps adds a few ulps of the
    coordinates (|x| <= 40), so n * 8 eps * 40 bounds the error. The weight is m g, so a heavier body
    (mass=5) falls the same way."""
    g, dt, n = np.array([0.02, -0.3]), 0.05, 200
    space = jamkit.Space(boundary=jamkit.CircularWall(radius=50.0), law=jamkit.LinearContact(), kernel="numpy")
    space.gravity = tuple(g)
    x0, v0 = np.array([1.0, 30.0]), np.array([0.1, 0.2])
    body, _ = _disk(space, *x0, r=0.7, vx=v0[0], vy=v0[1], mass=mass)
    for k in range(1, n + 1):
        space.step(dt)
        if k % 50 == 0:
            t = k * dt
            tol = k * 8 * EPS * 40
            np.testing.assert_allclose(body.position, x0 + v0 * t + 0.5 * g * t**2, rtol=0, atol=tol)
            np.testing.assert_allclose(body.velocity, v0 + g * t, rtol=0, atol=tol)
    assert space.time == pytest.approx(n * dt)


def test_gravity_matches_pymunk_velocities():
    """pymunk's semi-implicit Euler gives v_n = v0 + g n dt exactly, as velocity Verlet does."""
    pymunk = pytest.importorskip("pymunk")
    g, dt, n = (0.0, -9.8), 1 / 60, 90
    ps = pymunk.Space()
    ps.gravity = g
    pb = pymunk.Body(1.0, 1.0)
    pb.position = (0, 0)
    ps.add(pb, pymunk.Circle(pb, 0.5))
    space = jamkit.Space(boundary=jamkit.CircularWall(radius=1000.0), law=jamkit.LinearContact(), kernel="numpy")
    space.gravity = g
    body, _ = _disk(space, 0.0, 0.0)
    for _ in range(n):
        ps.step(dt)
        space.step(dt)
    assert body.velocity.y == pytest.approx(pb.velocity.y, rel=1e-12)
    assert body.velocity.y == pytest.approx(-9.8 * n * dt, rel=1e-12)
    # Positions: pymunk moves bodies before it updates velocities, x_{n+1} = x_n + v_n dt, so it lags
    # g t^2 / 2 by g t dt / 2; Verlet is exact.
    t = n * dt
    assert body.position.y == pytest.approx(-9.8 * t * t / 2, rel=1e-12)
    assert pb.position.y - body.position.y == pytest.approx(9.8 * t * dt / 2, rel=1e-9)


# --- damping ---------------------------------------------------------------------------------------

def test_damping_is_the_fraction_of_velocity_kept_per_time_unit():
    """No other force: v(t) = v0 d^t exactly at every step (the splitting multiplies by d^(dt/2) twice),
    and x(t) = x0 + v0 (1 - d^t) / lambda with lambda = -ln d, to the midpoint rule's error
    T dt^2 max|v''| / 24 = T dt^2 |v0| lambda^2 / 24 (v'' = lambda^2 v)."""
    d, dt, n = 0.5, 0.05, 200
    lam = -math.log(d)
    space = jamkit.Space(boundary=jamkit.CircularWall(radius=50.0), law=jamkit.LinearContact(), kernel="numpy")
    space.damping = d
    v0 = np.array([0.3, -0.1])
    body, _ = _disk(space, 0.0, 0.0, vx=v0[0], vy=v0[1])
    space.step(dt, n_steps=n)
    t = n * dt
    np.testing.assert_allclose(body.velocity, v0 * d**t, rtol=n * 4 * EPS)
    bound = t * dt**2 * np.abs(v0) * lam**2 / 24
    err = np.abs(np.array(body.position) - v0 * (1 - d**t) / lam)
    assert np.all(err <= bound + 1e-14) and np.all(err > 0.1 * bound)  # second order, not exact


def test_damping_matches_pymunk():
    """pymunk: v <- v d^dt each step; the same velocities step by step. Half a second (30 steps) is
    enough: a wrong damping rule (d per step or per substep instead of d^dt) differs at the first step by
    far more than rtol; each step costs ~80 substeps of the reference kernel."""
    pymunk = pytest.importorskip("pymunk")
    d, dt = 0.9, 1 / 60
    ps = pymunk.Space()
    ps.damping = d
    pb = pymunk.Body(1.0, 1.0)
    pb.velocity = (2.0, 1.0)
    ps.add(pb, pymunk.Circle(pb, 0.5))
    space = jamkit.Space(boundary=jamkit.CircularWall(radius=1000.0), kernel="numpy")
    space.damping = d
    body, _ = _disk(space, 0.0, 0.0, vx=2.0, vy=1.0)
    for _ in range(30):
        ps.step(dt)
        space.step(dt)
        np.testing.assert_allclose(body.velocity, tuple(pb.velocity), rtol=1e-12)
    np.testing.assert_allclose(body.velocity, (2.0 * d**0.5, 1.0 * d**0.5), rtol=1e-12)


# --- collisions ------------------------------------------------------------------------------------

def _pymunk_head_on(pymunk, dt, n):
    ps = pymunk.Space()
    for x, v in ((-1.125, 0.1), (1.125, -0.1)):
        m = math.pi * 0.25
        b = pymunk.Body(m, pymunk.moment_for_circle(m, 0, 0.5))
        b.position, b.velocity = (x, 0), (v, 0)
        c = pymunk.Circle(b, 0.5)
        c.elasticity = 1.0
        ps.add(b, c)
    log, step = [], [0]
    ps.on_collision(begin=lambda a, s, data: log.append(("begin", step[0], data)),
                    separate=lambda a, s, data: log.append(("separate", step[0], data)), data="pm")
    for k in range(n):
        step[0] = k
        ps.step(dt)
    return log


def test_head_on_collision_begin_and_separate_like_pymunk():
    """Surfaces 1.25 d_S apart closing at 0.2: contact at t = 6.25, inside step 62 for both engines.
    pymunk bounces rigidly (separate on the next step); the soft contact lasts half a period of the
    spring on the reduced mass, pi sqrt(m/2 / K_n) = 1.97, i.e. 20 steps of 0.1 (+-1 for detection)."""
    pymunk = pytest.importorskip("pymunk")
    dt, n = 0.1, 120
    pm = _pymunk_head_on(pymunk, dt, n)
    space = jamkit.Space(boundary=jamkit.CircularWall(radius=4.0), law=jamkit.LinearContact(), kernel="numpy")
    a, ca = _disk(space, -1.125, 0.0, vx=0.1)
    b, cb = _disk(space, 1.125, 0.0, vx=-0.1)
    log, step = [], [0]
    space.on_collision(begin=lambda arb, s, data: log.append(("begin", step[0], data, arb)),
                       separate=lambda arb, s, data: log.append(("separate", step[0], data, arb)), data="jk")
    for k in range(n):
        step[0] = k
        space.step(dt)
    assert [e[0] for e in log] == [e[0] for e in pm] == ["begin", "separate"]
    assert log[0][1] == pm[0][1] == 62 and [e[2] for e in log] == ["jk", "jk"]
    half_period = math.pi * math.sqrt(0.5 * math.pi * 0.25)
    assert abs((log[1][1] - log[0][1]) - half_period / dt) <= 1
    begin, sep = log[0][3], log[1][3]
    assert begin.shapes == (ca, cb) and begin.bodies == (a, b) and begin.is_first_contact
    assert sep.shapes == (ca, cb) and sep.force == (0.0, 0.0) and sep.overlap <= 0 and not sep.is_removal


def test_arbiter_geometry_and_force():
    """Two disks at distance 0.9 (u = 0.1 for r = 0.5, 0.5): normal from a to b, surface points, the
    elastic force K_n u along the normal; the wall contact of a disk with |x| + r - R = 0.05."""
    space = jamkit.Space(boundary=jamkit.CircularWall(radius=3.0, kn=2.0), law=jamkit.LinearContact(kn=3.0),
                         kernel="numpy")
    _, ca = _disk(space, 0.0, 0.0)
    _, cb = _disk(space, 0.0, 0.9)
    _, cw = _disk(space, -2.55, 0.0)
    seen = []
    space.on_collision(begin=lambda arb, s, data: seen.append(arb))
    space.step(1e-6)
    assert len(seen) == 2
    disk, wall = seen
    assert disk.shapes == (ca, cb) and wall.shapes == (cw, space.wall)
    np.testing.assert_allclose(disk.normal, (0, 1), atol=1e-12)
    assert disk.overlap == pytest.approx(0.1, abs=1e-9)
    np.testing.assert_allclose(disk.force, (0, 3.0 * 0.1), atol=1e-8)
    pt = disk.points[0]
    np.testing.assert_allclose(pt.point_a, (0, 0.5), atol=1e-8)
    np.testing.assert_allclose(pt.point_b, (0, 0.4), atol=1e-8)
    assert pt.distance == pytest.approx(-0.1, abs=1e-9)
    np.testing.assert_allclose(wall.normal, (-1, 0), atol=1e-12)
    assert wall.overlap == pytest.approx(0.05, abs=1e-9)
    np.testing.assert_allclose(wall.force, (-2.0 * 0.05, 0), atol=1e-8)  # the wall's own K_n


def test_collision_types_select_and_order_shapes():
    space = jamkit.Space(boundary=jamkit.PeriodicBox(side=10.0), kernel="numpy")
    _, c0 = _disk(space, 2.0, 2.0)
    _, c1 = _disk(space, 2.9, 2.0)
    _, c2 = _disk(space, 6.0, 6.0)
    _, c3 = _disk(space, 6.9, 6.0)
    c0.collision_type, c1.collision_type, c2.collision_type, c3.collision_type = 1, 2, 1, 1
    typed, wild, every = [], [], []
    space.on_collision(2, 1, begin=lambda arb, s, d: typed.append(arb.shapes))
    space.on_collision(1, None, begin=lambda arb, s, d: wild.append(arb.shapes))
    space.on_collision(begin=lambda arb, s, d: every.append(arb.shapes))
    space.step(0.01)
    assert typed == [(c1, c0)]  # shapes ordered as the handler's types (2, 1)
    assert set(wild) == {(c0, c1), (c2, c3)}
    assert set(every) == {(c0, c1), (c2, c3)}


def test_remove_separates_and_post_solve_runs_every_step():
    space = jamkit.Space(boundary=jamkit.PeriodicBox(side=10.0), law=jamkit.LinearContact(), kernel="numpy")
    b0, c0 = _disk(space, 2.0, 2.0)
    b1, c1 = _disk(space, 2.9, 2.0)
    b2, c2 = _disk(space, 5.0, 5.0)
    log = []
    space.on_collision(begin=lambda arb, s, d: log.append(("begin", arb.shapes)),
                       post_solve=lambda arb, s, d: log.append(("post", arb.shapes)),
                       separate=lambda arb, s, d: log.append(("separate", arb.shapes, arb.is_removal)))
    ended = []
    space.on("contact_ended", lambda ev: ended.append(ev.pairs.tolist()))
    space.step(0.01)
    space.step(0.01)
    assert log == [("begin", (c0, c1)), ("post", (c0, c1)), ("post", (c0, c1))]
    last = space.packing.positions[0].copy()
    space.remove(c0)
    assert log[-1] == ("separate", (c0, c1), True) and ended == [[[0, 1]]]
    assert space.n == 2 and space.bodies == [b1, b2] and b0.space is None
    assert b0.position == tuple(last)  # a removed body keeps its last state
    b2.position = (3.8, 2.0)  # now touching b1 (index 0) as disk 1
    space.step(0.01)
    assert log[-2:] == [("begin", (c1, c2)), ("post", (c1, c2))]
    space.close()
    assert log[-1] == ("separate", (c1, c2), True)
    begins = sum(e[0] == "begin" for e in log)
    assert begins == sum(e[0] == "separate" for e in log)


def test_frictional_spin_advances_the_angle():
    """A free disk spinning at omega turns by omega t (no torque: exact up to round-off)."""
    space = jamkit.Space(boundary=jamkit.CircularWall(radius=5.0), law=jamkit.LinearContact(mu=0.5),
                         kernel="numpy")
    b, _ = _disk(space, 0.0, 0.0)
    b.angular_velocity = 0.3
    space.step(0.1, n_steps=50)
    assert b.angle == pytest.approx(0.3 * 5.0, rel=1e-12) and b.angular_velocity == pytest.approx(0.3)


def test_light_bodies_tighten_the_stable_time_step():
    """A body 100x lighter than pi r^2 raises omega_max by 10: a dt stable for the packing's masses
    is refused for the bodies' (the bound check scales with the lightest mass ratio)."""
    p = squeeze_to(loose(20, seed=2, boundary="periodic"), 0.9)
    bound = jamkit.stability.check_time_step(p, 1e-3)
    space = jamkit.Space(p, kernel="numpy")
    space.step(0.5 * bound)  # fine with the default masses
    light = jamkit.Space(boundary=p.boundary, law=jamkit.LinearContact(), kernel="numpy")
    for x, r in zip(p.positions, p.radii):
        _disk(light, *x, r=r, mass=math.pi * r * r / 100)
    with pytest.raises(InstabilityError, match="masses"):
        light.step(0.5 * bound)


# --- seeing it -------------------------------------------------------------------------------------

def test_debug_draw_under_agg_draws_every_disk_contact_and_angle():
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    space = jamkit.Space(squeeze_to(loose(30, seed=5), 0.9), kernel="numpy")
    c = space.contacts
    fig = Figure()
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    d = space.debug_draw(ax)
    fig.canvas.draw()
    assert len(d.disks.get_offsets()) == 30 and len(d.angles.get_segments()) == 30
    assert len(d.forces.get_paths()) == c.n_contacts + c.wall_index.size
    assert d.outline in ax.patches


def test_the_docs_example_runs_as_written():
    """The pymunk-style script of docs/pymunk.md, executed as it stands: the ball bounces on the floor
    segment, each bounce an upward impulse on the ball of about 2 m v = 2 * 10 * sqrt(2 g h) (the floor
    feels it downwards), h = 200 - 25 px."""
    from pathlib import Path

    text = (Path(__file__).resolve().parent.parent / "docs" / "pymunk.md").read_text(encoding="utf-8")
    code = text.split("```python", 1)[1].split("```", 1)[0]
    printed = []
    env = {"print": lambda *a: printed.append(a)}
    exec(compile(code, "docs/pymunk.md", "exec"), env)
    assert len(printed) >= 2 and all(p[0] == "bounce" for p in printed)
    impulse = 2 * 10 * math.sqrt(2 * 900 * 175)
    assert printed[0][1].y == pytest.approx(-impulse, rel=0.01)  # gravity acts during the ~1 ms contact
