"""The command line: JSON keys, exit status 2 with a one-line message and no traceback."""

import json
import subprocess
import sys

import numpy as np
import pytest

from jamkit import MEASURE_KEYS, load_packing, measure, save_packing
from jamkit.cli import main
from jamkit.scenarios import dense

EXPECTED_KEYS = ["rho_v", "phi", "phi_eq6", "z", "z_with_wall", "z_no_rattlers", "n_rattlers", "n_wall_contacts",
                 "p_wall", "p_stress", "p_stress_branch", "p_star", "u_mean", "u2_mean", "cor_du", "d2_over_r2",
                 "n_contacts"]


def run(*args):
    return subprocess.run([sys.executable, "-m", "jamkit.cli", *args], capture_output=True, text=True, timeout=300)


@pytest.fixture(scope="module")
def packing_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("p") / "q.npz"
    save_packing(dense(60, 0.88, seed=2, mu=0.4), path)
    return path


def test_measure_json_keys_are_exactly_the_documented_ones(packing_file, capsys):
    assert main(["measure", str(packing_file), "--json", "--phi"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert list(out) == EXPECTED_KEYS == list(MEASURE_KEYS)
    assert out["phi"] is not None and out["phi"] < out["rho_v"]
    ref = measure(load_packing(packing_file), phi=True)
    assert out == pytest.approx(ref, rel=1e-15)


def test_relax_roundtrip(tmp_path, packing_file, capsys):
    out = tmp_path / "r.npz"
    assert main(["relax", str(packing_file), "--out", str(out), "--json", "--squeeze", "0.9"]) == 0
    rep = json.loads(capsys.readouterr().out)
    assert rep["report"]["converged"] and rep["measure"]["rho_v"] == pytest.approx(0.9)
    assert load_packing(out).law.mu == 0.4


@pytest.mark.parametrize("args,needle", [
    (["measure", "does-not-exist.npz"], "does not exist"),
    (["relax", "{p}", "--out", "{tmp}/o.npz", "--method", "newton"], "invalid choice: 'newton'"),
    (["relax", "{p}", "--out", "{tmp}/o.npz", "--tol", "-1"], "tol must be"),
    (["init", "--n", "-5", "--out", "{tmp}/i.npz"], "positive integer"),
    (["init", "--n", "10", "--mu", "-1", "--out", "{tmp}/i.npz"], "mu must be >= 0"),
    (["init", "--n", "10", "--kn", "0", "--out", "{tmp}/i.npz"], "K_n must be > 0"),
    (["init", "--n", "100", "--rho", "0.8", "--out", "{tmp}/i.npz"], "random loose start"),
    (["compress", "--n", "0", "--out", "{tmp}/run"], "positive integer"),
    (["compress", "--n", "10", "--rho-start", "0.9", "--rho-end", "0.8", "--out", "{tmp}/run"], "must be larger"),
    (["compress", "--resume", "--out", "{tmp}"], "not a jamkit run directory"),
])
def test_user_errors_exit_2_without_traceback(tmp_path, packing_file, args, needle, capsys):
    """In this process: ``python -m jamkit.cli`` is ``sys.exit(main())``, so main's status and stderr are the
    process's (an exception escaping main would fail this test as it would print a traceback there);
    the real processes below keep that wrapper tested, on argparse's path and on the library's."""
    args = [a.format(p=packing_file, tmp=tmp_path) for a in args]
    capsys.readouterr()
    try:
        code = main(args)
    except SystemExit as exc:  # argparse's errors leave through SystemExit
        code = exc.code
    err = capsys.readouterr().err
    assert code == 2, err
    assert "Traceback" not in err and needle in err
    assert len(err.strip().splitlines()) == 1


def test_a_user_error_exits_2_without_traceback_in_a_real_process(tmp_path, packing_file):
    r = run("relax", str(packing_file), "--out", str(tmp_path / "o.npz"), "--method", "newton")
    assert r.returncode == 2, r.stderr
    assert "Traceback" not in r.stderr and "invalid choice: 'newton'" in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1


def test_negative_radius_file_is_a_user_error(tmp_path, packing_file):
    with np.load(packing_file) as z:
        data = {k: z[k] for k in z.files}
    data["radii"] = -data["radii"]
    bad = tmp_path / "bad.npz"
    np.savez(bad, **data)
    r = run("measure", str(bad))
    assert r.returncode == 2 and "radii must be positive" in r.stderr and "Traceback" not in r.stderr


def test_overlapping_start_relaxes(tmp_path, packing_file):
    # Two disks almost on top of each other (u/D = 0.999) are a non-degenerate start: the overlap guard
    # judges growth during the run, not the input (issue 8), so the relaxation succeeds and separates them.
    p = load_packing(packing_file)
    pos = p.positions.copy()
    pos[1] = pos[0] + 1e-3
    save_packing(p.replace(positions=pos), tmp_path / "o.npz")
    r = run("relax", str(tmp_path / "o.npz"), "--out", str(tmp_path / "oo.npz"))
    assert r.returncode == 0 and "Traceback" not in r.stderr
    q = load_packing(tmp_path / "oo.npz")
    d = q.positions[1] - q.positions[0]
    assert np.hypot(*d) > 0.5 * (q.radii[0] + q.radii[1])  # pushed apart, not stuck on top of each other
