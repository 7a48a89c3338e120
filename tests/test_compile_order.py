"""The compiled kernels give the same bits whatever a process compiles first.

numba compiles a function that another compiled function calls with flags of the first caller that compiles
it (numba issue 7168), and caches that version for every later process. So a callee shared by callers of
different fast-math flags or error models rounds one way or the other by the compile order. This happened
in issue 27 (the walls in passes): a run whose first force call was frictional (``jamkit compress --mu
0.5``) cached another frictional kernel than a run that first relaxed a frictionless packing, and the two
runs' states.csv differed in the last digits. Each case runs in a fresh process with an empty numba cache:
"kernels first" calls the frictional and frictionless forces before any relaxation compiles FIRE's
segment, "relax first" relaxes a frictionless packing first (FIRE's segment then compiles the frictional
kernel as a function it calls). Both then print digests of the same forces and of a
short frictional and a frictionless relaxation; they must be equal. Planted defect it fails on:
``error_model="numpy"`` on the two wall functions, whose callers have Python's (the frictional relaxation's
digest differs), as they were before the fix.
"""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap

import pytest

SCRIPT = textwrap.dedent('''
    import hashlib, sys
    import numpy as np
    import jamkit
    from jamkit.system import System

    def scene(mu, damping=0.0):
        g = np.random.default_rng(5)
        n = 300
        radii = g.uniform(0.35, 0.75, n)
        R = float(np.sqrt(np.sum(radii**2) / 0.9))
        rad, ang = R * np.sqrt(g.uniform(0, 1, n)), g.uniform(0, 2 * np.pi, n)
        law = jamkit.LinearContact(mu=mu, normal_damping=damping, tangential_damping=damping)
        return jamkit.Packing(np.column_stack((rad * np.cos(ang), rad * np.sin(ang))), radii,
                              boundary=jamkit.CircularWall(radius=R), law=law)

    def forces():
        out = []
        for mu, damping in ((0.5, 0.0), (0.5, 0.3), (0.0, 0.0)):
            s = System(scene(mu, damping))
            g = np.random.default_rng(1)
            s.vel[:] = g.normal(0.0, 1e-3, s.vel.shape)
            if mu > 0:
                s.springs[:] = g.normal(0.0, 1e-3, s.springs.shape)
                s.dq[:] = g.normal(0.0, 1e-5, s.dq.shape)
            f, stats = s.forces()
            out.append(hashlib.sha256(f.tobytes() + repr(tuple(stats)).encode()).hexdigest()[:16])
        return out

    def relaxation(mu):
        q, _ = jamkit.relax(scene(mu), max_steps=3000, on_limit="flag")
        return [hashlib.sha256(np.asarray(q.positions).tobytes()).hexdigest()[:16]]

    if sys.argv[1] == "kernels first":
        print(forces() + relaxation(0.5) + relaxation(0.0))
    else:  # FIRE's segment compiles first, and the frictional kernel as a function it calls
        relaxation(0.0)
        print(forces() + relaxation(0.5) + relaxation(0.0))
''')


def _digests(order: str, cache) -> str:
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache))
    done = subprocess.run([sys.executable, "-c", SCRIPT, order], env=env, capture_output=True, text=True,
                          timeout=600)
    assert done.returncode == 0, done.stderr[-2000:]
    return done.stdout.strip()


@pytest.mark.slow  # two fresh processes compile every kernel: ~1 min
def test_the_bits_do_not_depend_on_what_a_process_compiles_first(tmp_path):
    first = _digests("kernels first", tmp_path / "cache-kernels-first")
    second = _digests("relax first", tmp_path / "cache-relax-first")
    assert first == second, f"kernels first: {first}\nrelax first:   {second}"
