"""Behaviour kept through refactors: a dozen small runs, one per protocol, method, boundary and kernel,
give the same ``states.csv`` bytes, the same packing-file digests and the same jamming record as on
commit 64eb56f, when they were recorded (``tests/golden/record.py``).

These are bit-for-bit comparisons on one machine (the numba and NumPy kernels are deterministic there,
tests/test_determinism.py); a refactor that reorders a floating-point sum fails here, which is the point.
"""

from __future__ import annotations

import pytest

from tests.golden.record import HERE, RUNS, jamming_record, run

pytestmark = pytest.mark.slow  # twelve runs, ~25 s: in .ci/run's slow phase


@pytest.mark.parametrize("name", sorted(RUNS))
def test_states_byte_identical_to_recorded(name, tmp_path):
    out = tmp_path / "run"
    run(name, out)
    golden = HERE / name
    assert (out / "states.csv").read_bytes() == (golden / "states.csv").read_bytes(), (
        f"{name}: states.csv differs from the record written before the refactor"
    )
    assert (out / "packings" / "SHA256SUMS").read_text() == (golden / "SHA256SUMS").read_text(), (
        f"{name}: a packing file's bytes differ from the record"
    )
    assert jamming_record(out) + "\n" == (golden / "jamming.json").read_text()
