"""Cost of the pymunk-style loop: ``space.step(dt)`` per frame, and writing every body's position.

Each ``Space.step`` call checks dt against the contact network's stable bound (``check_time_step``),
builds the stepping workspace and computes the contact events once (``on`` handlers and one
``on_collision`` handler registered); the steps inside one call are the bare velocity-Verlet loop.
The second table writes ``body.position`` for every body of the Space once (pymunk scripts do this to
place or reset a scene), then reads ``space.packing``: the bodies' state lives in the Space's arrays,
so each write sets one row and the packing is built once, when it is next read.
Medians of 5 repeats, wall clock and (in brackets) CPU time of this process.

    python benchmarks/space_step.py            # N = 150 and 1000, dense packing at rho_V = 0.85
"""

from __future__ import annotations

import os

for _name in ("OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "OMP_NUM_THREADS"):
    os.environ[_name] = "1"  # before numpy is imported: threaded BLAS on 2 shared cores is much slower

import statistics  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _machine import print_machine  # noqa: E402

import jamkit  # noqa: E402
from jamkit.scenarios import dense  # noqa: E402


def _time(fn, repeats: int = 5) -> tuple[float, float]:
    wall, cpu = [], []
    for _ in range(repeats):
        t, c = time.perf_counter(), time.process_time()
        fn()
        wall.append(time.perf_counter() - t)
        cpu.append(time.process_time() - c)
    return statistics.median(wall), statistics.median(cpu)


def _step_table() -> None:
    print(f"{'N':>6} {'call pattern':>22} {'ms per step (wall [cpu])':>28}")
    for n in (150, 1000):
        space = jamkit.Space(dense(n, 0.85, seed=1))
        space.on_collision(begin=lambda arbiter, space, data: None)
        space.on("contact_began", lambda event: None)
        space.step(0.05)  # compile the kernels, dispatch the first contacts
        calls = 100
        for label, fn in ((f"step(dt) x {calls}", lambda: [space.step(0.05) for _ in range(calls)]),
                          (f"step(dt, {calls}) x 1", lambda: space.step(0.05, calls))):
            wall, cpu = _time(fn)
            print(f"{n:>6} {label:>22} {1e3 * wall / calls:>14.3f} [{1e3 * cpu / calls:.3f}]")


def _write_positions(space) -> None:
    """Write every body's position once (its own, moved by 1e-6 d_S), then read the packing."""
    for body in space.bodies:
        x, y = body.position
        body.position = (x + 1e-6, y)
    _ = space.packing.positions


def _position_table() -> None:
    print(f"\n{'N':>6} {'Space':>14} {'ms to write every body.position (wall [cpu])':>46}")
    for n in (150, 1000):
        p = dense(n, 0.85, seed=1)
        soft = jamkit.Space(boundary=p.boundary)
        soft.add_disks(p.positions, p.radii)
        for label, space in (("paper's law", jamkit.Space(p)), ("soft contacts", soft)):
            wall, cpu = _time(lambda space=space: _write_positions(space))
            print(f"{n:>6} {label:>14} {1e3 * wall:>32.3f} [{1e3 * cpu:.3f}]")


def main() -> None:
    print_machine()
    _step_table()
    _position_table()


if __name__ == "__main__":
    main()
