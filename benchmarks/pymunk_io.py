"""Cost of reading and writing a pymunk scene: ``pymunk.batch`` bulk I/O against the per-body Python API.

``PymunkScene`` reads positions, velocities and spins in one C loop over the bodies (``state()``) and
writes velocities and spins the same way (``set_velocities``); the contact probe before the first step
(``contacts()`` on a fresh scene) saves, zeroes and restores every body's velocity, the ring's segment
bodies included. Each row is the best of 7 repeats (wall clock), on a loose packing of N disks in its
default ring (``segments_for(R)``: ~1000-1800 kinematic segment bodies).

    python benchmarks/pymunk_io.py            # N = 500 and 5000; needs pymunk (pip install jamkit[pymunk])
"""

from __future__ import annotations

import time

from _machine import print_machine, single_thread_env

single_thread_env()

import numpy as np  # noqa: E402

from jamkit.backends.pymunk import PymunkScene  # noqa: E402
from jamkit.scenarios import loose  # noqa: E402


def _best(fn, repeats: int = 7) -> float:
    best = float("inf")
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t)
    return best


def _per_body_read(scene):
    return (np.array([tuple(b.position) for b in scene.bodies]), np.array([tuple(b.velocity) for b in scene.bodies]),
            np.array([b.angular_velocity for b in scene.bodies]))


def _per_body_write(scene, v, w):
    for b, vk, wk in zip(scene.bodies, v, w):
        b.velocity, b.angular_velocity = (float(vk[0]), float(vk[1])), float(wk)


def main() -> None:
    print_machine()
    print(f"{'N':>6} {'segments':>9} {'operation':>26} {'bulk ms':>9} {'per-body ms':>12} {'ratio':>6}")
    for n in (500, 5000):
        scene = PymunkScene(loose(n, 0))
        rng = np.random.default_rng(0)
        v, w = rng.normal(0, 0.1, (n, 2)), rng.normal(0, 0.1, n)
        rows = (("read x, v, spin", lambda: scene.state(), lambda: _per_body_read(scene)),
                ("write v, spin", lambda: scene.set_velocities(v, w), lambda: _per_body_write(scene, v, w)))
        for label, bulk, per_body in rows:
            b, p = _best(bulk), _best(per_body)
            print(f"{n:>6} {scene.n_segments:>9} {label:>26} {1e3 * b:>9.3f} {1e3 * p:>12.3f} {p / b:>6.0f}")
        probe = _best(scene._probe)  # what contacts() runs once on a fresh scene
        print(f"{n:>6} {scene.n_segments:>9} {'contact probe (all bodies)':>26} {1e3 * probe:>9.3f} {'-':>12} {'':>6}")


if __name__ == "__main__":
    main()
