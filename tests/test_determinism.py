"""Determinism: the same inputs and seed give bit-identical results on the same machine, per kernel
(Box2D-style: hash the final state)."""

import hashlib

import numpy as np
import pytest

import jamkit
from jamkit.protocols import compress, squeeze_to
from jamkit.scenarios import loose


def _digest(p: jamkit.Packing) -> str:
    h = hashlib.sha256()
    for a in (p.positions, p.radii, p.spring_pairs, p.spring_vectors, p.wall_springs):
        if a is not None:
            h.update(np.ascontiguousarray(a).tobytes())
    return h.hexdigest()


@pytest.mark.parametrize("kernel", ["numba", "numpy"])
@pytest.mark.parametrize("mu", [0.0, 0.5])
def test_same_seed_same_bits(kernel, mu):
    def once():
        states = list(compress(squeeze_to(loose(60, seed=7, mu=mu), 0.8), 0.9, 0.05, kernel=kernel))
        return _digest(states[-1].packing)

    assert once() == once()


def test_scene_generation_is_seeded():
    assert _digest(loose(100, seed=3)) == _digest(loose(100, seed=3))
    assert _digest(loose(100, seed=3)) != _digest(loose(100, seed=4))
