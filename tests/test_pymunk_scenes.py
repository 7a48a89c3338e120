"""pymunk's own kind of scene at pymunk's scale (r = 25 px, m = 10, g = 900 px/s^2, dt = 1/60 s), run
with ``import jamkit as pymunk`` and, where the engines should agree, side by side with pymunk itself.

The soft contacts' tolerances come from their rule (jamkit.soft.rule): a collision at the scene's top
speed overlaps by at most delta = 2 % of the smallest radius; a substep is h = pi / (omega_c N_c) with
N_c = 32, so omega_c h = pi / 32 and an entry into or exit from a contact between two substeps changes
a collision's energy by at most (omega_c h)^2 ~ 1 %."""

from __future__ import annotations

import math

import numpy as np
import pytest

import jamkit
import jamkit as jpm  # the scripts below read as pymunk scripts
from jamkit.errors import InputError
from jamkit.soft.rule import SoftContact

R, M, G, DT = 25.0, 10.0, 900.0, 1 / 60
DELTA = SoftContact().max_overlap
OMEGA_H = math.pi / SoftContact().steps_per_contact


def _ball(space, mod, x, y, vx=0.0, vy=0.0, e=1.0, mu=0.0, r=R, m=M):
    b = mod.Body(m, mod.moment_for_circle(m, 0, r, (0, 0)))
    b.position = (x, y)
    b.velocity = (vx, vy)
    c = mod.Circle(b, r, (0, 0))
    c.elasticity, c.friction = e, mu
    space.add(b, c)
    return b, c


def _floor(space, mod, e=1.0, mu=0.0, half=400.0, y=0.0, radius=0.0):
    s = mod.Segment(space.static_body, (-half, y), (half, y), radius)
    s.elasticity, s.friction = e, mu
    space.add(s)
    return s


# --- bouncing: no tunnelling, |v| kept at elasticity 1 ------------------------------------------------

def test_a_ball_bouncing_on_a_thin_static_segment_keeps_its_height_and_never_sinks():
    """Dropped from 200 px onto a segment of radius 0 at elasticity 1: it never sinks more than delta r
    (plus the fall speed's share of a frame, none: the rule's speed covers the fall), and every apex
    comes back to the drop height within one (omega_c h)^2 per bounce."""
    space = jpm.Space()
    space.gravity = (0.0, -G)
    _floor(space, jpm)
    ball, _ = _ball(space, jpm, 0.0, 200.0)
    begins = []
    space.on_collision(begin=lambda arb, s, d: begins.append(s.time))
    lowest, apex, rising = 1e9, [], False
    y_prev = 200.0
    for _ in range(8 * 60):
        space.step(DT)
        y = ball.position.y
        lowest = min(lowest, y)
        if rising and y < y_prev:
            apex.append(y_prev)
        rising = y > y_prev
        y_prev = y
    assert lowest > R * (1 - DELTA)
    n = len(begins)
    assert n >= 5 and len(apex) >= n - 1
    assert np.all(np.abs(np.array(apex) - 200.0) <= 200.0 * n * OMEGA_H**2 + G * DT**2)  # frame sampling


def test_head_on_collision_at_1200_px_per_s_like_pymunk():
    """Two balls at +-1200 px/s (2400 px/s closing, 40 px per frame): neither engine lets them pass;
    both return the speeds (elasticity 1), jamkit to (omega_c h)^2."""
    pymunk = pytest.importorskip("pymunk")
    results = {}
    for mod in (pymunk, jpm):
        space = mod.Space()
        a, _ = _ball(space, mod, -100.0, 0.0, vx=1200.0)
        b, _ = _ball(space, mod, 100.0, 0.0, vx=-1200.0)
        gaps = []
        for _ in range(20):
            space.step(DT)
            gaps.append(b.position.x - a.position.x)
        results[mod.__name__] = (min(gaps), a.velocity.x, b.velocity.x)
    for name, (gap, va, vb) in results.items():
        assert gap > 0, name  # never passed through each other
        assert va == pytest.approx(-1200.0, rel=OMEGA_H**2) and vb == pytest.approx(1200.0, rel=OMEGA_H**2), name


def test_soft_contacts_at_their_top_speed_overlap_at_most_delta():
    """Head on at +-1200 px/s the closing speed is the rule's v_s = 2 max|v|, so the deepest overlap is
    v_s / omega_c = delta r (an undamped linear contact), to the substeps' amplitude error (omega_c h)^2.
    Sampled 15 times per collision (steps of dt / 400), the deepest sample lies within 2 % of it."""
    space = jpm.Space()
    a, _ = _ball(space, jpm, -30.0, 0.0, vx=1200.0)
    b, _ = _ball(space, jpm, 30.0, 0.0, vx=-1200.0)
    deepest = []
    for _ in range(150):
        space.step(DT / 400)
        deepest.append(2 * R - (b.position.x - a.position.x))
    assert max(deepest) <= DELTA * R * (1 + OMEGA_H**2)
    assert max(deepest) > 0.98 * DELTA * R * (1 - OMEGA_H**2)  # the rule is no more cautious than it says
    assert a.velocity.x == pytest.approx(-1200.0, rel=OMEGA_H**2)


def test_elasticity_is_the_product_of_the_shapes():
    """Ball elasticity 0.8 on a segment of 0.5: the rebound over the impact speed is 0.4 (pymunk's
    product rule), measured in free flight without gravity. Error bound: the dashpot switches on with
    a jump 2 zeta m omega_c v when the contact appears inside a substep, so up to h of it is missed:
    |rebound / impact - e| <= 2 zeta omega_c h + (omega_c h)^2 (the second-order rest)."""
    from jamkit.soft.rule import damping_ratio_for_elasticity
    space = jpm.Space()
    _floor(space, jpm, e=0.5)
    ball, _ = _ball(space, jpm, 0.0, 100.0, vy=-500.0, e=0.8)
    for _ in range(30):
        space.step(DT)
    bound = 2 * damping_ratio_for_elasticity(0.4) * OMEGA_H + OMEGA_H**2
    assert abs(ball.velocity.y / 500.0 - 0.4) <= bound


def test_friction_turns_sliding_into_rolling_at_two_thirds_of_the_speed():
    """A disk (I = m r^2 / 2) sliding without spin on a rough floor ends rolling at v0 / (1 + I / (m r^2))
    = 2 v0 / 3 whatever mu is (momentum and angular momentum about the contact point are conserved);
    the floor's friction acts through the product mu_a mu_b."""
    space = jpm.Space()
    space.gravity = (0.0, -G)
    _floor(space, jpm, e=0.0, mu=1.0, half=5000.0)
    ball, _ = _ball(space, jpm, 0.0, R, vx=300.0, e=0.0, mu=0.5)
    for _ in range(120):
        space.step(DT)
    assert ball.velocity.x == pytest.approx(200.0, rel=1e-2)
    assert ball.angular_velocity * R == pytest.approx(-ball.velocity.x, rel=1e-2)  # rolling: v = -w r


# --- rest heights and piles -------------------------------------------------------------------------

def _column(mod, n=3):
    """n balls dropped into a static channel 2.2 r wide: they come to rest stacked on one another."""
    space = mod.Space()
    space.gravity = (0.0, -G)
    w = 1.1 * R
    for a, b in (((-w, 0), (w, 0)), ((-w, 0), (-w, 600)), ((w, 0), (w, 600))):
        s = mod.Segment(space.static_body, a, b, 0.0)
        s.elasticity, s.friction = 0.0, 0.5
        space.add(s)
    balls = [_ball(space, mod, 0.0, R + 2.5 * R * k + 5.0, e=0.0, mu=0.5)[0] for k in range(n)]
    for _ in range(300):
        space.step(DT)
    return [b.position.y for b in balls]


def test_a_column_of_balls_rests_at_pymunks_heights():
    """Rest heights r, 3r, 5r: pymunk lets each contact sink by its collision slop (0.1 px); jamkit's
    sink m g / k = g / omega_c^2 per ball above. Both within 2 % of a radius of each other."""
    pymunk = pytest.importorskip("pymunk")
    ours, theirs = _column(jpm), _column(pymunk)
    assert np.allclose(ours, [R, 3 * R, 5 * R], atol=0.02 * R)
    assert np.allclose(ours, theirs, atol=0.02 * R)


def test_a_pile_in_a_static_box_settles_inside_it():
    """Twenty balls poured into a box of four segments come to rest inside it, none sunk into a wall or
    another ball by more than delta r, and (elasticity 0) nearly at rest."""
    space = jpm.Space()
    space.gravity = (0.0, -G)
    half = 4 * R
    for a, b in (((-half, 0), (half, 0)), ((-half, 0), (-half, 800)), ((half, 0), (half, 800)),
                 ((-half, 800), (half, 800))):
        s = jpm.Segment(space.static_body, a, b, 1.0)
        s.friction = 0.5
        space.add(s)
    rng = np.random.default_rng(3)
    for k in range(20):  # three columns, jittered, below the lid
        _ball(space, jpm, 55.0 * (k % 3 - 1) + rng.uniform(-10, 10), 100.0 + 55.0 * (k // 3), e=0.0, mu=0.5)
    for _ in range(6 * 60):
        space.step(DT)
    x = space.packing.positions
    inner = half - 1.0 - R  # the walls' surfaces are their radius (1 px) inside the segments' lines
    assert np.all(np.abs(x[:, 0]) <= inner + DELTA * R) and np.all(x[:, 1] >= R + 1.0 - DELTA * R)
    d = np.hypot(*(x[:, None] - x[None, :]).transpose(2, 0, 1)) + 3 * R * np.eye(20)
    assert d.min() >= 2 * R * (1 - DELTA)
    assert np.abs(space.packing.velocities).max() < 5.0  # px/s: settled


# --- scale freedom ------------------------------------------------------------------------------------

@pytest.mark.parametrize("length, time, mass", [(0.02, 1.0, 1.0), (1.0, 0.1, 1.0), (40.0, 3.0, 1e-3)])
def test_a_scene_behaves_the_same_at_any_length_time_and_mass_scale(length, time, mass):
    """The rule fixes omega_c from speeds and radii and k from masses, so a scene in other units is
    the same scene: positions / L and velocities T / L agree to round-off over 200 steps."""
    def run(L, T, Mm):
        space = jpm.Space()
        space.gravity = (0.0, -G * L / T**2)
        _floor(space, jpm, e=0.7, mu=0.4, half=400 * L)
        b1, _ = _ball(space, jpm, 0.0, 80.0 * L, vx=50.0 * L / T, e=0.9, mu=0.3, r=R * L, m=M * Mm)
        b2, _ = _ball(space, jpm, 30.0 * L, 200.0 * L, e=0.9, mu=0.3, r=0.7 * R * L, m=3.0 * Mm)
        for _ in range(200):
            space.step(DT * T)
        return np.array([*b1.position, *b2.position]) / L, np.array([*b1.velocity, *b2.velocity]) * T / L
    x0, v0 = run(1.0, 1.0, 1.0)
    x1, v1 = run(length, time, mass)
    np.testing.assert_allclose(x1, x0, rtol=1e-7, atol=1e-7 * R)
    np.testing.assert_allclose(v1, v0, rtol=1e-6, atol=1e-6 * 100)


# --- kinematic bodies, static circles, sensors -------------------------------------------------------

def test_a_kinematic_paddle_throws_a_resting_ball_at_twice_its_speed():
    """An elastic collision with an infinitely heavy wall moving at V sends the ball off at 2V."""
    space = jpm.Space()
    paddle = jpm.Body(body_type=jpm.Body.KINEMATIC)
    paddle.position = (0.0, 0.0)
    paddle.velocity = (0.0, 300.0)
    seg = jpm.Segment(paddle, (-100, 0), (100, 0), 5.0)
    seg.elasticity = 1.0
    space.add(paddle, seg)
    ball, _ = _ball(space, jpm, 0.0, 100.0)
    for _ in range(30):
        space.step(DT)
    assert ball.velocity.y == pytest.approx(600.0, rel=OMEGA_H**2)
    assert paddle.position.y == pytest.approx(300.0 * 30 * DT)


def test_a_static_circle_deflects_and_a_sensor_only_reports():
    space = jpm.Space()
    peg = jpm.Circle(space.static_body, 10.0, (0.0, 0.0))
    peg.elasticity = 1.0
    space.add(peg)
    gate = jpm.Segment(space.static_body, (200, -100), (200, 100), 1.0)
    gate.sensor = True
    gate.collision_type = 7
    space.add(gate)
    hits = []
    space.on_collision(0, 7, begin=lambda arb, s, d: hits.append(arb.shapes))
    ball, circle = _ball(space, jpm, -200.0, 0.0, vx=400.0)
    other, _ = _ball(space, jpm, 100.0, 300.0, vx=0.0)
    other.velocity = (0.0, 0.0)
    for _ in range(60):
        space.step(DT)
    assert ball.velocity.x == pytest.approx(-400.0, rel=OMEGA_H**2)  # head on: straight back
    # a ball sent through the sensor gate passes it, reported once
    space2 = jpm.Space()
    gate2 = jpm.Segment(space2.static_body, (0, -100), (0, 100), 1.0)
    gate2.sensor = True
    space2.add(gate2)
    seen = []
    space2.on_collision(begin=lambda arb, s, d: seen.append("begin"), separate=lambda arb, s, d: seen.append("end"))
    b, _ = _ball(space2, jpm, -100.0, 0.0, vx=600.0)
    for _ in range(40):
        space2.step(DT)
    assert b.velocity.x == pytest.approx(600.0) and b.position.x > 100 and seen == ["begin", "end"]


# --- changing the space from callbacks ----------------------------------------------------------------

def test_a_body_removed_from_a_collision_callback_with_a_post_step_callback():
    space = jpm.Space()
    space.gravity = (0.0, -G)
    floor = _floor(space, jpm)
    floor.collision_type = 2
    ball, circle = _ball(space, jpm, 0.0, 100.0)
    circle.collision_type = 1
    keeper, _ = _ball(space, jpm, 300.0, 300.0)
    removed = []

    def begin(arbiter, space_, data):
        shape = arbiter.shapes[0]
        space_.add_post_step_callback(lambda s, key: (s.remove(key, key.body), removed.append(key)), shape)

    space.on_collision(1, 2, begin=begin)
    for _ in range(120):
        space.step(DT)
    assert removed == [circle] and ball.space is None and space.n == 1 and space.bodies == [keeper]
    assert len(space.packing.positions) == 1 and circle not in space.shapes


def test_adding_and_removing_inside_callbacks_waits_for_the_step():
    """A begin callback that adds a body and one that removes a body: both apply after the step's
    callbacks, the Space stays consistent and keeps stepping (pymunk defers them the same way)."""
    space = jpm.Space()
    space.gravity = (0.0, -G)
    _floor(space, jpm)
    a, ca = _ball(space, jpm, 0.0, 60.0)
    b, cb = _ball(space, jpm, 200.0, 60.0)
    spawned = []

    def begin(arbiter, space_, data):
        if arbiter.shapes[0] is ca and not spawned:
            new, _ = _ball(space_, jpm, -200.0, 300.0)  # add inside the callback
            spawned.append(new)
            assert space_.n == 2  # not yet
        if arbiter.shapes[0] is cb:
            space_.remove(cb, b)  # remove inside the callback
            assert space_.n == 2 or spawned  # not yet

    space.on_collision(begin=begin)
    for _ in range(90):
        space.step(DT)
    assert spawned and spawned[0].space is space and b.space is None
    assert space.n == 2 and len(space.bodies) == 2 and space.packing.n == 2


def test_step_from_a_callback_is_refused():
    space = jpm.Space()
    _floor(space, jpm)
    _ball(space, jpm, 0.0, R - 1.0)
    space.on_collision(begin=lambda arb, s, d: s.step(DT))
    with pytest.raises(InputError, match="callback"):
        space.step(DT)


def test_pre_solve_and_process_collision_switch_a_contact_off():
    """pymunk 7: arbiter.process_collision = False in pre_solve lets the ball through the floor that
    step; begin returning False (pymunk <= 6) ignores the contact until it separates."""
    space = jpm.Space()
    space.gravity = (0.0, -G)
    _floor(space, jpm)
    ball, _ = _ball(space, jpm, 0.0, 40.0)

    def let_through(arbiter, space_, data):
        arbiter.process_collision = False

    space.on_collision(begin=lambda arb, s, d: False, pre_solve=let_through)
    for _ in range(60):
        space.step(DT)
    assert ball.position.y < -R  # fell through


# --- pymunk's everyday names ---------------------------------------------------------------------------

def test_pymunk_names_exist_or_say_what_to_use():
    assert jpm.moment_for_circle(10, 0, 25, (0, 0)) == pytest.approx(3125.0)
    assert jpm.moment_for_circle(1.0, 0.0, 1.0, (3.0, 4.0)) == pytest.approx(0.5 + 25.0)
    assert jpm.Vec2d(1, 2) + jpm.Vec2d(3, 4) == (4, 6) and jpm.Vec2d(3, 4).length == 5
    assert jpm.Space().static_body.body_type == jpm.Body.STATIC
    with pytest.raises(InputError, match="polygons"):
        jpm.Poly.create_box(jpm.Body(), (10, 10))
    with pytest.raises(AttributeError, match="joints"):
        _ = jpm.PinJoint
    with pytest.raises(AttributeError, match="collision_type"):
        _ = jpm.ShapeFilter
    with pytest.raises(InputError, match="static or kinematic"):
        jpm.Segment(jpm.Body(1, 1), (0, 0), (1, 0), 1)
    with pytest.raises(InputError, match="number"):
        jpm.Body(mass="1")
    assert jpm.Body(mass=0).mass == 0.0  # pymunk's meaning of 0: from the shape; none yet
    b = jpm.Body()
    jpm.Circle(b, 2.0)
    assert b.mass == pytest.approx(4 * math.pi)


def test_impulses_and_forces_act_as_in_pymunk():
    """An impulse J changes v by J/m at once; a force F applied before a step changes it by F dt / m
    (pymunk's v += F/m dt), off-centre both spin the body by (r x J) / I."""
    pymunk = pytest.importorskip("pymunk")
    for mod in (pymunk, jpm):
        space = mod.Space()
        b, _ = _ball(space, mod, 0.0, 0.0)
        b.apply_impulse_at_local_point((100.0, 0.0), (0.0, 10.0))
        assert b.velocity.x == pytest.approx(10.0) and b.angular_velocity == pytest.approx(-1000.0 / 3125.0)
        b.apply_force_at_world_point((0.0, 600.0), (0.0, 0.0))
        space.step(DT)
        assert b.velocity.y == pytest.approx(600.0 / M * DT, rel=1e-9)
        assert b.force == (0.0, 0.0)


def test_pymunk_6_collision_handlers():
    space = jpm.Space()
    space.gravity = (0.0, -G)
    _floor(space, jpm)
    _ball(space, jpm, 0.0, 60.0)
    h = space.add_default_collision_handler()
    h.data["hits"] = 0

    def begin(arbiter, space_, data):
        data["hits"] += 1
        return True

    h.begin = begin
    for _ in range(60):
        space.step(DT)
    assert h.data["hits"] >= 1 and h.begin is begin


def test_debug_draw_with_jamkits_and_pymunks_draw_options():
    """space.debug_draw draws every shape through jamkit's matplotlib options and pymunk's own (its
    draw_circle and draw_fat_segment are called for our shapes)."""
    from matplotlib.figure import Figure

    import jamkit.matplotlib_util
    space = jpm.Space()
    _floor(space, jpm, radius=2.0)
    jpm.Circle(space.static_body, 5.0, (50, 50))
    space.add(*[s for s in space.static_body.shapes if s.space is None])
    _ball(space, jpm, 0.0, 30.0)
    ax = Figure().add_subplot()
    opts = jamkit.matplotlib_util.DrawOptions(ax)
    space.debug_draw(opts)
    assert len(ax.patches) == 3  # the ball, the peg, the floor
    pymunk = pytest.importorskip("pymunk")
    calls = []

    class Spy(pymunk.SpaceDebugDrawOptions):
        def draw_circle(self, *a):
            calls.append("circle")

        def draw_fat_segment(self, *a):
            calls.append("fat")

        def draw_segment(self, *a):
            calls.append("segment")

        def draw_dot(self, *a):
            calls.append("dot")

    space.debug_draw(Spy())
    assert calls.count("circle") == 2 and calls.count("fat") == 1


def test_bodies_placed_into_each_other_are_pushed_apart_gently():
    """Two balls created overlapping by half a radius (no approach speed: they were placed, not thrown)
    separate at no more than v_push = sqrt(g r) (a spring released from u would throw them apart at
    omega_c u, 40x faster here), then collide normally: a later head-on bounce keeps its speed."""
    from jamkit.soft.rule import push_speed
    space = jpm.Space()
    space.gravity = (0.0, -G)
    _floor(space, jpm, e=1.0, half=5000.0)
    a, _ = _ball(space, jpm, -0.75 * R, R)
    b, _ = _ball(space, jpm, 0.75 * R, R)
    v_push = push_speed(np.array([0.0, -G]), R, DT)
    fastest = 0.0
    for _ in range(60):
        space.step(DT)
        fastest = max(fastest, abs(a.velocity.x), abs(b.velocity.x))
    assert b.position.x - a.position.x >= 2 * R * (1 - DELTA)  # apart
    assert fastest <= 0.5 * v_push * (1 + 2 * OMEGA_H)  # each ball half the separation speed
    assert fastest > 0.25 * v_push  # and they did get pushed
    a.velocity, b.velocity = (300.0, 0.0), (-300.0, 0.0)  # now thrown at each other: a normal collision
    for _ in range(30):
        space.step(DT)
    assert b.velocity.x == pytest.approx(300.0, rel=OMEGA_H**2)


def test_quasi_static_protocols_refuse_a_space_with_scenery():
    """relax and compress_to use the paper's law on the disks and their container: with scenery present
    they would ignore it, so they refuse (and work again once it is removed)."""
    space = jpm.Space(boundary=jamkit.CircularWall(radius=200.0))
    floor = _floor(space, jpm, half=100.0)
    _ball(space, jpm, 0.0, 60.0)
    with pytest.raises(InputError, match="static or kinematic"):
        space.relax()
    with pytest.raises(InputError, match="static or kinematic"):
        space.compress_to(0.1)
    space.remove(floor)
    assert space.relax().converged
