"""What still differs from pymunk: the same pymunk-scale scenes run with pymunk and with jamkit's Space.

Scenes (r = 25 px, m = 10, g = 900 px/s^2, dt = 1/60 s, ``import jamkit as pymunk`` style):

* bounce: a ball dropped from 200 px onto a thin static segment, elasticity 1; apex heights;
* restitution: a ball at 500 px/s onto a segment, elasticities 0.8 x 0.5 (pymunk's product: 0.4);
* rolling: a disk sliding at 300 px/s on a rough floor; theory ends rolling at 2/3 of it;
* head-on: two balls at +-1200 px/s, elasticity 1;
* column: three balls in a channel 2.2 r wide; rest heights (exact: r, 3r, 5r);
* pile: twenty balls poured into a static box; height of their centre of mass after 6 s;
* bouncing_balls: pymunk's own example, ms per frame (median over frames).

Prints one table (pymunk | jamkit | theory where there is one) and writes
``benchmarks/out/pymunk_side_by_side.json`` and ``.png`` (the bounce heights over time).

    python benchmarks/pymunk_side_by_side.py [--quick]
"""

from __future__ import annotations

import os

for _name in ("OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "OMP_NUM_THREADS"):
    os.environ[_name] = "1"  # before numpy is imported: threaded BLAS on 2 shared cores is much slower
os.environ.setdefault("SDL_VIDEODRIVER", "dummy")

import argparse  # noqa: E402
import json  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _machine import OUT, print_machine  # noqa: E402

import jamkit  # noqa: E402

R, M, G, DT = 25.0, 10.0, 900.0, 1 / 60


def _ball(space, mod, x, y, vx=0.0, vy=0.0, e=1.0, mu=0.0):
    b = mod.Body(M, mod.moment_for_circle(M, 0, R, (0, 0)))
    b.position, b.velocity = (x, y), (vx, vy)
    c = mod.Circle(b, R, (0, 0))
    c.elasticity, c.friction = e, mu
    space.add(b, c)
    return b


def _segment(space, mod, a, b, radius=0.0, e=1.0, mu=0.0):
    s = mod.Segment(space.static_body, a, b, radius)
    s.elasticity, s.friction = e, mu
    space.add(s)


def bounce(mod, seconds):
    space = mod.Space()
    space.gravity = (0.0, -G)
    _segment(space, mod, (-400, 0), (400, 0))
    ball = _ball(space, mod, 0.0, 200.0)
    ys = []
    for _ in range(int(seconds / DT)):
        space.step(DT)
        ys.append(ball.position.y)
    ys = np.array(ys)
    apex = [ys[k] for k in range(1, len(ys) - 1) if ys[k - 1] < ys[k] >= ys[k + 1]]
    return {"first apex (px)": apex[0] if apex else float("nan"), "last apex (px)": apex[-1] if apex else
            float("nan"), "lowest centre (px)": float(ys.min()), "_heights": ys.tolist()}


def restitution(mod):
    space = mod.Space()
    _segment(space, mod, (-400, 0), (400, 0), e=0.5)
    ball = _ball(space, mod, 0.0, 100.0, vy=-500.0, e=0.8)
    for _ in range(30):
        space.step(DT)
    return {"rebound / impact (e 0.8 x 0.5)": ball.velocity.y / 500.0}


def rolling(mod):
    space = mod.Space()
    space.gravity = (0.0, -G)
    _segment(space, mod, (-5000, 0), (5000, 0), e=0.0, mu=1.0)
    ball = _ball(space, mod, 0.0, R, vx=300.0, e=0.0, mu=0.5)
    for _ in range(120):
        space.step(DT)
    return {"rolling speed / sliding speed": ball.velocity.x / 300.0}


def head_on(mod):
    space = mod.Space()
    a = _ball(space, mod, -100.0, 0.0, vx=1200.0)
    b = _ball(space, mod, 100.0, 0.0, vx=-1200.0)
    gaps = []
    for _ in range(20):
        space.step(DT)
        gaps.append(b.position.x - a.position.x)
    return {"head-on: closest centres (px)": min(gaps), "head-on: speed after (px/s)": abs(a.velocity.x)}


def column(mod):
    space = mod.Space()
    space.gravity = (0.0, -G)
    w = 1.1 * R
    for a, b in (((-w, 0), (w, 0)), ((-w, 0), (-w, 600)), ((w, 0), (w, 600))):
        _segment(space, mod, a, b, e=0.0, mu=0.5)
    balls = [_ball(space, mod, 0.0, R + 2.5 * R * k + 5.0, e=0.0, mu=0.5) for k in range(3)]
    for _ in range(300):
        space.step(DT)
    return {f"column: ball {k + 1} rests at (px)": b.position.y for k, b in enumerate(balls)}


def pile(mod, seconds):
    space = mod.Space()
    space.gravity = (0.0, -G)
    half = 4 * R
    for a, b in (((-half, 0), (half, 0)), ((-half, 0), (-half, 800)), ((half, 0), (half, 800))):
        _segment(space, mod, a, b, radius=1.0, mu=0.5)
    rng = np.random.default_rng(3)
    balls = [_ball(space, mod, 55.0 * (k % 3 - 1) + rng.uniform(-10, 10), 100.0 + 55.0 * (k // 3), e=0.0, mu=0.5)
             for k in range(20)]
    for _ in range(int(seconds / DT)):
        space.step(DT)
    return {"pile: centre of mass height (px)": float(np.mean([b.position.y for b in balls]))}


def example_frame_ms(engine: str, frames: int) -> dict:
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
    import random

    from test_pymunk_examples import _load  # the loader the example test uses
    module = _load("bouncing_balls", engine)
    random.seed(1)
    game = module.BouncyBalls()
    times = []
    for _ in range(frames):
        t = time.perf_counter()
        game._space.step(game._dt)
        game._update_balls()
        times.append(time.perf_counter() - t)
    return {"bouncing_balls: ms per frame (median)": 1e3 * statistics.median(times[10:])}


THEORY = {"rebound / impact (e 0.8 x 0.5)": 0.4, "rolling speed / sliding speed": 2 / 3,
          "head-on: speed after (px/s)": 1200.0, "column: ball 1 rests at (px)": R,
          "column: ball 2 rests at (px)": 3 * R, "column: ball 3 rests at (px)": 5 * R,
          "first apex (px)": 200.0, "last apex (px)": 200.0}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="shorter runs (seconds), for the smoke test")
    args = ap.parse_args()
    import pymunk

    print_machine()
    seconds = 2.0 if args.quick else 8.0
    rows: dict[str, dict] = {}
    heights = {}
    for name, mod in (("pymunk", pymunk), ("jamkit", jamkit)):
        jamkit_warm = _ball(mod.Space(), mod, 0, 0)  # noqa: F841  (numba compiles on jamkit's first step)
        out = bounce(mod, seconds)
        heights[name] = out.pop("_heights")
        for part in (out, restitution(mod), rolling(mod), head_on(mod), column(mod), pile(mod, seconds / 1.5),
                     example_frame_ms(name, 60 if args.quick else 300)):
            for key, value in part.items():
                rows.setdefault(key, {})[name] = float(value)
    print(f"{'quantity':<40} {'pymunk':>12} {'jamkit':>12} {'theory':>10}")
    for key, vals in rows.items():
        theory = THEORY.get(key)
        print(f"{key:<40} {vals['pymunk']:>12.4g} {vals['jamkit']:>12.4g} "
              f"{'' if theory is None else f'{theory:.4g}':>10}")
    OUT.mkdir(parents=True, exist_ok=True)
    (OUT / "pymunk_side_by_side.json").write_text(json.dumps({"rows": rows, "theory": THEORY}, indent=1))
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(7, 3.5))
    for name, ys in heights.items():
        ax.plot(np.arange(1, len(ys) + 1) * DT, ys, label=name)
    ax.axhline(R, color="k", lw=0.5, ls=":")
    ax.set(xlabel="time (s)", ylabel="ball centre height (px)", title="ball dropped from 200 px, elasticity 1")
    ax.legend()
    fig.tight_layout()
    fig.savefig(OUT / "pymunk_side_by_side.png", dpi=110)
    print(f"wrote {OUT / 'pymunk_side_by_side.json'} and .png")


if __name__ == "__main__":
    main()
