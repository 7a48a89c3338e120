"""Validation of the non-affine protocol against the paper and the jamming literature (see README.md)."""

import json
import subprocess
import sys

import numpy as np
import pytest

from jamkit.runs import read_states
from jamkit.theory_check import fit_k_u

pytestmark = pytest.mark.slow


def _run(tmp, *args):
    r = subprocess.run([sys.executable, "-m", "jamkit.cli", "compress", *args, "--out", str(tmp), "--quiet"],
                       capture_output=True, text=True, timeout=1800)
    assert r.returncode == 0, r.stderr
    return read_states(tmp), json.loads((tmp / "run.json").read_text())


@pytest.fixture(scope="module")
def frictionless(tmp_path_factory):
    return _run(tmp_path_factory.mktemp("v") / "mu0", "--n", "1000", "--mu", "0", "--seed", "1",
                "--rho-start", "0.70", "--rho-end", "1.2", "--d-rho", "0.005")


def test_jamming_density_and_contact_jump(frictionless):
    s, meta = frictionless
    jam = meta["jamming"]
    assert 0.80 <= jam["rho_vc"] <= 0.845
    jammed = s["p_star"] > 1e-8
    first = int(np.flatnonzero(jammed)[0])
    assert s["z"][first - 1] == 0.0, "below jamming a relaxed packing has no force-bearing contacts"
    assert 3.4 <= s["z"][first] <= 4.1
    assert 3.4 <= jam["z_c"] <= 4.1


def test_contact_number_rises_toward_six(frictionless):
    s, _ = frictionless
    z = s["z"][s["p_star"] > 1e-8]
    assert 5.3 <= z[-1] <= 6.2
    assert np.all(np.diff(z) > -0.05)


def test_overlap_grows_linearly_with_excess_density(frictionless):
    s, meta = frictionless
    k_u = fit_k_u(s["delta_rho_v"], s["u_mean"])
    assert 0.30 <= k_u <= 0.39


def test_friction_lowers_the_jamming_density(frictionless, tmp_path):
    _, meta0 = frictionless
    _, meta = _run(tmp_path / "mu05", "--n", "1000", "--mu", "0.5", "--seed", "1",
                   "--rho-start", "0.65", "--rho-end", "0.85", "--d-rho", "0.005")
    assert meta["jamming"]["rho_vc"] < meta0["jamming"]["rho_vc"]
