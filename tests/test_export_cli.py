"""``jamkit export --pos-columns``: the OVITO 2D form of the extended XYZ, reachable from the command line."""

from __future__ import annotations

import jamkit
from jamkit import scenarios
from jamkit.cli import main


def _pos_width(path) -> int:
    """The number of pos columns the file's own header declares (read from the file, not from jamkit)."""
    header = path.read_text().splitlines()[1]
    props = header.split("Properties=")[1].split()[0].split(":")
    return int(props[props.index("pos") + 2])


def test_export_pos_columns_writes_the_two_column_form_for_a_packing_and_a_run(tmp_path, capsys):
    # Defect: the option is parsed but not passed on (the file keeps three columns).
    p = scenarios.dense(12, rho_v=0.9, seed=1, boundary="periodic")
    src = tmp_path / "p.npz"
    jamkit.save_packing(p, src)
    assert main(["export", str(src), "--out", str(tmp_path / "two.xyz"), "--pos-columns", "2"]) == 0
    assert main(["export", str(src), "--out", str(tmp_path / "three.xyz")]) == 0
    assert _pos_width(tmp_path / "two.xyz") == 2 and _pos_width(tmp_path / "three.xyz") == 3
    jamkit.io.write_xyz(p, tmp_path / "lib.xyz", pos_columns=2)
    assert (tmp_path / "two.xyz").read_bytes() == (tmp_path / "lib.xyz").read_bytes()
    run = tmp_path / "run"
    assert main(["compress", "--n", "20", "--rho-start", "0.85", "--rho-end", "0.87", "--d-rho", "0.01",
                 "--out", str(run), "--quiet"]) == 0
    assert main(["export", str(run), "--out", str(tmp_path / "traj.xyz"), "--pos-columns", "2"]) == 0
    assert _pos_width(tmp_path / "traj.xyz") == 2
    assert len(jamkit.io.read_xyz_frames(tmp_path / "traj.xyz")) >= 2


def test_export_pos_columns_with_lammps_is_a_user_error(tmp_path, capsys):
    # Defect: the option is silently ignored for LAMMPS, which always writes x, y and z.
    p = scenarios.dense(12, rho_v=0.9, seed=1, boundary="periodic")
    jamkit.save_packing(p, tmp_path / "p.npz")
    rc = main(["export", str(tmp_path / "p.npz"), "--format", "lammps", "--out", str(tmp_path / "p.data"),
               "--pos-columns", "2"])
    assert rc == 2 and "--pos-columns applies to --format xyz only" in capsys.readouterr().err
    assert not (tmp_path / "p.data").exists()
