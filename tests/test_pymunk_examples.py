"""pymunk's own example scenes (shipped in its wheel, ``pymunk.examples``), run with jamkit in pymunk's
place (``import jamkit as pymunk``), headless (``SDL_VIDEODRIVER=dummy``), side by side with pymunk.

``bouncing_balls``: balls (m = 10, r = 25 px, elasticity and friction 0.95 / 0.9) spawn every 100
frames at y = 200 and fall (g = 900 px/s^2 downwards on screen) onto an L of two static segments; a ball
past y = 500 is removed. The example only uses circles and segments, so it must run unchanged."""

from __future__ import annotations

import importlib.util
import os
import random
import sys
import types

import numpy as np
import pytest

from jamkit.soft.rule import SoftContact

os.environ.setdefault("SDL_VIDEODRIVER", "dummy")  # headless: before pygame initialises its display
os.environ.setdefault("SDL_AUDIODRIVER", "dummy")
os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")
pytest.importorskip("pymunk")
pygame = pytest.importorskip("pygame")

EXAMPLES = os.path.join(os.path.dirname(importlib.util.find_spec("pymunk").origin), "examples")


def _load(name: str, engine: str):
    """The example module with ``pymunk`` bound to ``engine`` ('pymunk' or 'jamkit') while it imports."""
    saved = {k: v for k, v in sys.modules.items() if k == "pymunk" or k.startswith("pymunk.")}
    if engine == "jamkit":
        import jamkit.pygame_util
        vec = types.ModuleType("pymunk.vec2d")
        vec.Vec2d = jamkit.Vec2d
        for k in saved:
            del sys.modules[k]
        sys.modules.update({"pymunk": jamkit, "pymunk.pygame_util": jamkit.pygame_util, "pymunk.vec2d": vec})
    try:
        spec = importlib.util.spec_from_file_location(f"_{name}_{engine}", os.path.join(EXAMPLES, f"{name}.py"))
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
    finally:
        for k in [k for k in sys.modules if k == "pymunk" or k.startswith("pymunk.")]:
            del sys.modules[k]
        sys.modules.update(saved)
    return module


def _distance_to_segment(p, a, b):
    a, b, p = np.asarray(a, float), np.asarray(b, float), np.asarray(p, float)
    t = np.clip((p - a) @ (b - a) / ((b - a) @ (b - a)), 0, 1)
    return float(np.hypot(*(p - a - t * (b - a))))


def _run_bouncing_balls(engine: str, frames: int = 300):
    module = _load("bouncing_balls", engine)
    random.seed(1)
    game = module.BouncyBalls()
    lines = [(s.a, s.b) for s in game._space.shapes if hasattr(s, "a")]
    first, closest = [], np.inf
    for _ in range(frames):
        game._space.step(game._dt)
        game._update_balls()
        for ball in game._balls:
            for a, b in lines:
                closest = min(closest, _distance_to_segment(ball.body.position, a, b))
        if game._balls:
            first.append(tuple(game._balls[0].body.position))
        game._clear_screen()
        game._draw_objects()
    pixels = pygame.surfarray.array3d(game._screen)
    return np.array(first[:200]), closest, len(game._balls), pixels


def test_bouncing_balls_runs_unchanged_and_follows_pymunk():
    """No ball ever sinks into the L by more than delta r; the first ball's path over 200 frames (the
    drop, its bounces, and the second ball spawned onto it at frame 110, overlapping it by 3 px: placed
    bodies are pushed apart gently, as pymunk does) stays within one radius of pymunk's (the two engines resolve
    the same bounces with different contact laws: pymunk's impulses with a 0.1 px slop, jamkit's soft
    springs); the screen shows the scene (not one flat colour)."""
    ours, closest, n_ours, pixels = _run_bouncing_balls("jamkit")
    theirs, _, n_theirs, _ = _run_bouncing_balls("pymunk")
    assert closest >= 25.0 * (1 - SoftContact().max_overlap)
    assert n_ours == n_theirs
    gap = np.hypot(*(ours - theirs).T)
    assert gap.max() <= 25.0, f"largest gap {gap.max():.1f} px"
    assert len(np.unique(pixels.reshape(-1, 3), axis=0)) > 3


def test_jamkit_pygame_util_draws_like_pymunks():
    """jamkit.pygame_util's DrawOptions paints the same pixels (to within anti-aliasing) as pymunk's own
    DrawOptions for the same jamkit Space: the drawing protocol is the one pymunk defines."""
    import pymunk.pygame_util

    import jamkit.pygame_util
    space = jamkit.Space()
    floor = jamkit.Segment(space.static_body, (50, 300), (550, 300), 4.0)
    space.add(floor)
    body = jamkit.Body(10, 100)
    body.position = (300, 200)
    space.add(body, jamkit.Circle(body, 25))
    shots = []
    for options in (jamkit.pygame_util.DrawOptions, pymunk.pygame_util.DrawOptions):
        surface = pygame.Surface((600, 400))
        surface.fill((255, 255, 255))
        space.debug_draw(options(surface))
        shots.append(pygame.surfarray.array3d(surface).astype(int))
    painted = [np.any(s != 255, axis=2) for s in shots]
    assert painted[0].sum() > 1000  # the ball (~2000 px) and the floor
    overlap = (painted[0] & painted[1]).sum() / max(painted[0].sum(), painted[1].sum())
    assert overlap > 0.9


def test_contact_with_friction_runs_its_own_main_loop(monkeypatch):
    """pymunk's ``contact_with_friction``, its own ``main()`` as it stands (y up, light balls of 0.1 on a
    rough L, its post_solve callback drawing every contact point): run for 240 frames (the event queue
    then says QUIT; the frame clock does not wait). Every ball stays out of the L's segments (to delta r)
    and the callback saw contacts."""
    import jamkit.pygame_util
    from jamkit.space import Space

    frames, spaces, closest = [0], [], [np.inf]

    class Watched(Space):
        __slots__ = ()

        def step(self, dt, n_steps=1):
            events = super().step(dt, n_steps)
            lines = [(s.a, s.b) for s in self.shapes if hasattr(s, "a")]
            for x in (self.packing.positions if self.n else []):
                for a, b in lines:
                    closest[0] = min(closest[0], _distance_to_segment(x, a, b))
            return events

    def Space_(*args, **kwargs):
        space = Watched(*args, **kwargs)
        spaces.append(space)
        return space

    def events():
        frames[0] += 1
        return [pygame.event.Event(pygame.QUIT)] if frames[0] > 240 else []

    module = _load("contact_with_friction", "jamkit")
    monkeypatch.setattr(jamkit.pygame_util, "positive_y_is_up", True)
    monkeypatch.setattr(module.pymunk if hasattr(module, "pymunk") else jamkit, "Space", Space_)
    monkeypatch.setattr(pygame.event, "get", events)

    class Clock:  # the example's frame clock, without the wait
        def tick(self, *args):
            return 0

        def get_fps(self):
            return 0.0

    monkeypatch.setattr(pygame.time, "Clock", Clock)
    drawn, draw = [], module.draw_collision

    def draw_and_count(arbiter, space, surface):
        drawn.append(arbiter.contact_point_set.points[0].distance)
        return draw(arbiter, space, surface)  # the example's own: contact points through to_pygame

    monkeypatch.setattr(module, "draw_collision", draw_and_count)
    module.main()
    assert spaces and frames[0] > 240
    assert closest[0] >= 25.0 * (1 - SoftContact().max_overlap)
    assert len(drawn) > 100 and max(drawn) <= 0  # contact points of touching pairs: distance -u
