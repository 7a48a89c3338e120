"""Text formats: extended XYZ and LAMMPS data files read back with every measure kept, foreign files
read by the formats' specifications, malformed files refused with the line named, trajectories of a
run, and (when ``lmp`` is installed) LAMMPS itself reading the data file with jamkit's masses and forces.

What a text file carries: positions, radii, velocities, the boundary (kind, size, the wall's own K_n and
mu) and the contact law; LAMMPS also the spins. Not carried: tangential springs (per-contact history,
no place in a per-atom format). The scalar measures do not depend on them (tangential forces are
perpendicular to the branch vectors, so they drop out of the stress trace), which the frictional
round trips below check on a packing whose springs are loaded.
"""

from __future__ import annotations

import json
import math
import shlex
import shutil
import subprocess
import sys

import numpy as np
import pytest
from conftest import near_static_start, net_force

import jamkit
from jamkit import scenarios
from jamkit.constants import CONTACT_OVERLAP
from jamkit.io import export_run, read_lammps_data, read_xyz, read_xyz_frames, write_lammps_dump, write_xyz_trajectory

EPS = np.finfo(float).eps
COUNTS = ("z", "z_no_rattlers", "n_rattlers", "n_wall_contacts", "n_contacts")


@pytest.fixture(scope="module")
def frictional_circle():
    """A relaxed frictional packing with loaded springs and a wall with its own K_n and mu."""
    p = near_static_start(120, 3, "circle", 0.4)
    p = p.replace(boundary=jamkit.CircularWall(radius=p.boundary.radius, kn=2.0, mu=0.2))
    q, _ = jamkit.relax(p, tol=1e-8)
    assert np.any(q.spring_vectors != 0)
    return q


@pytest.fixture(scope="module")
def frictional_periodic():
    p = scenarios.dense(80, rho_v=0.9, seed=2, boundary="periodic")
    p = p.replace(law=jamkit.LinearContact(kn=3.0, mu=0.3, normal_damping=0.2))
    q, _ = jamkit.relax(p, tol=1e-8)
    assert np.any(q.spring_vectors != 0)
    return q


def _frictionless(boundary):
    p = scenarios.dense(60, rho_v=0.95, seed=4, boundary=boundary)
    v = np.random.default_rng(1).normal(size=(p.n, 2))
    return p.replace(velocities=v, law=jamkit.LinearContact(kn=2.5, tangential_damping=0.1))


def _write(p, path, fmt):
    (jamkit.io.write_xyz if fmt == "xyz" else jamkit.io.write_lammps_data)(p, path)


def _assert_same_setup(p, r):
    assert r.law == p.law and r.boundary == p.boundary
    assert np.array_equal(r.radii, p.radii)
    if p.velocities is not None:
        assert np.array_equal(r.velocities, p.velocities)


CASES = [("xyz", "circle"), ("xyz", "periodic"), ("lammps", "circle"), ("lammps", "periodic")]


@pytest.mark.parametrize("fmt,boundary", CASES)
@pytest.mark.parametrize("friction", [False, True])
def test_round_trip_keeps_every_measure(tmp_path, fmt, boundary, friction, request):
    if friction:
        p = request.getfixturevalue(f"frictional_{boundary}")
    else:
        p = _frictionless(boundary)
    path = tmp_path / ("p.xyz" if fmt == "xyz" else "p.data")
    _write(p, path, fmt)
    r = jamkit.load_packing(path)
    _assert_same_setup(p, r)
    a, b = jamkit.measure(p, phi=True), jamkit.measure(r, phi=True)
    assert a.keys() == b.keys()
    c = jamkit.contacts(p)
    rel = 0.0
    if fmt == "xyz" and boundary == "circle":
        # The cell starts at 0 for every reader (ASE ignores Origin), so positions are written shifted
        # by R and shifted back: two roundings of at most half an ulp of a number <= 2R in size, so
        # |dx| <= ulp(2R) <= delta. Each overlap moves by <= 2 delta; no counted contact sits within
        # 2 delta of the counting threshold (checked), so every count is the same; a sum or mean of
        # terms linear in the overlaps moves by at most 2 delta / u_min relative (u_min: the smallest
        # counted overlap); 10x for the few further operations (branch lengths, normals, ratios).
        delta = 2 * p.boundary.radius * EPS
        assert np.abs(r.positions - p.positions).max() <= delta
        u = np.concatenate([c.u, c.wall_u])
        assert np.all(np.abs(u - CONTACT_OVERLAP) > 2 * delta)
        rel += 10 * 2 * delta / u.min()
    else:
        # repr is the shortest exact text of a double, and 2r / 2 is exact: bit for bit.
        assert np.array_equal(r.positions, p.positions)
    if friction:
        # Springs are not carried; their share of the stress trace is zero analytically (tangential
        # forces are perpendicular to the branches) and M round-off terms numerically, M contacts.
        rel += 4 * (c.n_contacts + len(c.wall_u)) * EPS
    for k in a:
        if k in COUNTS or rel == 0 or not isinstance(a[k], float) or math.isnan(a[k]):
            assert a[k] == b[k] or (math.isnan(a[k]) and math.isnan(b[k])), k
        elif k == "cor_du":  # a correlation coefficient in [-1, 1]: absolute
            assert abs(a[k] - b[k]) <= rel, k
        else:
            assert b[k] == pytest.approx(a[k], rel=rel, abs=0), k


def test_springs_are_not_carried_and_this_is_why_the_measures_survive(tmp_path, frictional_circle):
    """The text formats drop the tangential springs: the stress tensor's off-diagonal (friction) part
    goes, its trace (the pressure every measure uses) stays."""
    q = frictional_circle
    jamkit.io.write_lammps_data(q, tmp_path / "q.data")
    r = jamkit.load_packing(tmp_path / "q.data")
    assert r.spring_vectors.shape[0] == 0 and not np.any(r.wall_springs)
    T, Tr = jamkit.stress_tensor(q), jamkit.stress_tensor(r)
    assert np.abs(T - Tr).max() > 1e-3 * np.abs(T).max()
    # trace: the same sums in another order, relative round-off ~ N eps
    assert np.trace(Tr) == pytest.approx(np.trace(T), rel=q.n * EPS)


def test_xyz_follows_the_extended_xyz_specification(tmp_path):
    """ASE is not installed here, so the file is checked against the extended XYZ rules ASE and OVITO
    read by: N; a comment line of key=value pairs with a 9-number Lattice and Properties name:type:cols
    whose columns add up to each disk line; the column named ``masses`` is what ASE's get_masses()
    returns, so it must hold jamkit's masses (not sulphur's and boron's); positions inside the cell that
    starts at 0 (ASE ignores Origin)."""
    p = _frictionless("circle")
    path = tmp_path / "p.xyz"
    jamkit.io.write_xyz(p, path)
    lines = path.read_text().splitlines()
    assert int(lines[0]) == p.n and len(lines) == p.n + 2
    info = dict(tok.split("=", 1) for tok in shlex.split(lines[1]))
    assert "origin" not in {k.lower() for k in info}
    lattice = np.array(info["Lattice"].split(), dtype=float).reshape(3, 3)
    props = info["Properties"].split(":")
    names = props[::3]
    width = sum(int(c) for c in props[2::3])
    rows = [ln.split() for ln in lines[2:]]
    assert all(len(r) == width for r in rows)

    def col(name):
        at = sum(int(c) for c in props[2:3 * names.index(name):3])
        return np.array([[float(x) for x in r[at:at + int(props[3 * names.index(name) + 2])]] for r in rows])

    assert np.allclose(col("masses")[:, 0], p.masses, rtol=2 * EPS, atol=0)
    pos = col("pos")
    assert np.all(pos[:, :2] >= 0) and np.all(pos[:, :2] <= lattice[0, 0])  # centres in the cell from 0
    assert np.allclose(col("velo"), p.velocities, rtol=0, atol=0)


def test_ase_reads_the_forces_masses_and_positions(tmp_path):
    # Defect (issue 25): the 2-column 'force' was an array to ASE, not forces (get_forces() raised).
    # ASE itself reads the file; its forces are held to the solver's own net force (System, no io code).
    aseio = pytest.importorskip("ase.io")
    p = scenarios.dense(50, rho_v=0.95, seed=1, boundary="periodic")
    # off balance, so that net forces are O(K_n u) and not the relaxation's leftovers
    p = p.replace(positions=p.positions + np.random.default_rng(0).uniform(-0.02, 0.02, size=p.positions.shape))
    path = tmp_path / "p.xyz"
    jamkit.io.write_xyz(p, path)
    atoms = aseio.read(path)
    f = atoms.get_forces()
    assert f.shape == (p.n, 3) and np.all(f[:, 2] == 0)
    want = net_force(p)
    # 12 significant digits are written (relative rounding <= 5e-13 of each component); sums of <= 7
    # terms K_n u of size <= max|f| add ~30 eps of it: 1e-11 of the largest force bounds both.
    assert np.abs(f[:, :2] - want).max() <= 1e-11 * np.abs(want).max()
    assert np.array_equal(atoms.get_masses(), p.masses)
    L = p.boundary.side
    shift = atoms.positions[:, :2] - p.positions  # one translation for every disk, into ASE's cell from 0
    assert np.ptp(shift, axis=0).max() <= 4 * EPS * L and np.all(atoms.get_scaled_positions(wrap=False)[:, :2] < 1)
    assert atoms.pbc.tolist() == [True, True, False]


_OVITO_READ = """
import json, sys
from ovito.io import import_file
d = import_file(sys.argv[1]).compute()
parts = d.particles
print(json.dumps({"names": list(parts.keys()), "is2d": bool(d.cell.is2D), "pbc": list(d.cell.pbc),
                  "radius": parts["Radius"][...].tolist(), "mass": parts["Mass"][...].tolist(),
                  "pos": parts.positions[...].tolist(), "force": parts.forces[...].tolist()}))
"""


def _ovito_reads(path):
    """What OVITO (its Python module, in a fresh interpreter: it brings Qt) reads from a file."""
    pytest.importorskip("ovito")
    out = subprocess.run([sys.executable, "-c", _OVITO_READ, str(path)], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr[-2000:]
    return json.loads(out.stdout.strip().splitlines()[-1])


@pytest.mark.parametrize("boundary", ["circle", "periodic"])
def test_ovito_maps_radius_mass_and_forces_to_its_own_properties(tmp_path, boundary):
    # Defect (issue 25): OVITO read 'masses' as a user property, and the species S and B got sulphur's and
    # boron's masses. OVITO itself reads the file; its values are held to the packing's own radii and
    # masses (pi r^2) and, with no wall, to the solver's net force (System, no io code).
    p = scenarios.dense(30, rho_v=0.95, seed=5, boundary=boundary)
    # off balance, so that net forces are O(K_n u) and not the relaxation's leftovers
    p = p.replace(positions=p.positions + np.random.default_rng(0).uniform(-0.02, 0.02, size=p.positions.shape))
    jamkit.io.write_xyz(p, tmp_path / "p.xyz")
    got = _ovito_reads(tmp_path / "p.xyz")
    assert {"Radius", "Mass", "Force", "Position"} <= set(got["names"])
    # OVITO keeps radii and masses in float32: equal once rounded to float32 (the file's repr floats are exact)
    assert np.array_equal(np.float32(got["radius"]), np.float32(p.radii))
    assert np.array_equal(np.float32(got["mass"]), np.float32(p.masses))
    assert got["pbc"] == [boundary == "periodic", boundary == "periodic", False]
    if boundary == "periodic":  # the file's forces are disk-disk only; net_force adds the wall's
        want = net_force(p)
        # 12 significant digits are written; OVITO's Force is float64 (as in the ASE test above)
        assert np.abs(np.array(got["force"])[:, :2] - want).max() <= 1e-11 * np.abs(want).max()


def test_two_position_columns_make_ovito_read_a_2d_cell_and_jamkit_the_same_packing(tmp_path):
    # Defect (issue 25): the cell was not flagged 2D. OVITO marks a cell 2D when pos has two columns
    # (with three it keeps a 3D cell whatever the third vector); ASE needs three, so it is an option.
    p = _frictionless("periodic")
    jamkit.io.write_xyz(p, tmp_path / "ovito.xyz", pos_columns=2)
    jamkit.io.write_xyz(p, tmp_path / "ase.xyz")
    assert _ovito_reads(tmp_path / "ovito.xyz")["is2d"] and not _ovito_reads(tmp_path / "ase.xyz")["is2d"]
    q = jamkit.load_packing(tmp_path / "ovito.xyz")
    assert np.array_equal(q.positions, p.positions) and q.boundary == p.boundary and q.law == p.law
    with pytest.raises(jamkit.InputError, match="pos_columns must be 3"):
        jamkit.io.write_xyz(p, tmp_path / "bad.xyz", pos_columns=1)
    assert not (tmp_path / "bad.xyz").exists()


def test_foreign_files(tmp_path):
    """Files jamkit did not write: positions and radii only, the container from the periodic cell or
    given; the law is the default frictionless one."""
    xyz = tmp_path / "other.xyz"
    xyz.write_text('3\nLattice="6 0 0 0 6 0 0 0 6" Properties=species:S:1:pos:R:3:radius:R:1 pbc="T T T"\n'
                   "Ar 1 1 2 0.5\nAr 2 1 2 0.7\nAr 5.5 5 2 0.5\n")
    p = jamkit.load_packing(xyz)
    assert p.boundary == jamkit.PeriodicBox(side=6.0) and p.law == jamkit.LinearContact()
    assert np.array_equal(p.positions, [[1, 1], [2, 1], [5.5, 5]]) and np.array_equal(p.radii, [0.5, 0.7, 0.5])
    # 0.5 + 0.7 - 1 = 0.2 overlap between the first two, 0.5 + 0.5 - |(-1.5, 2)| < 0 across the boundary
    assert jamkit.measure(p)["n_contacts"] == 1
    # non-periodic cell: the container must be said; the circle inscribed in the cell, centred in it
    open_cell = tmp_path / "open.xyz"
    open_cell.write_text('1\nLattice="4 0 0 0 4 0 0 0 1" Origin="-1 -1 0" Properties=pos:R:2:radius:R:1\n1 1 0.5\n')
    with pytest.raises(jamkit.InputError, match="xyz:circle"):
        jamkit.load_packing(open_cell)
    c = jamkit.load_packing(open_cell, format="xyz:circle")
    assert c.boundary == jamkit.CircularWall(radius=2.0) and np.array_equal(c.positions, [[0.0, 0.0]])
    # LAMMPS: a data file never says whether it is periodic
    data = tmp_path / "other.data"
    data.write_text("made elsewhere\n\n2 atoms\n1 atom types\n0 5 xlo xhi\n0 5 ylo yhi\n-0.5 0.5 zlo zhi\n\n"
                    "Masses\n\n1 1.0\n\nAtoms # sphere\n\n2 1 1.4 1 2 1 0 0 0 0\n1 1 1.0 1 1 1 0\n")
    with pytest.raises(jamkit.InputError, match="lammps:periodic"):
        jamkit.load_packing(data)
    q = jamkit.load_packing(data, format="lammps:periodic")
    assert q.boundary == jamkit.PeriodicBox(side=5.0)
    assert np.array_equal(q.positions, [[1, 1], [2, 1]]) and np.array_equal(q.radii, [0.5, 0.7])  # by id
    q = read_lammps_data(data, container="circle")
    assert q.boundary == jamkit.CircularWall(radius=2.5) and np.array_equal(q.positions, [[-1.5, -1.5], [-0.5, -1.5]])


def test_format_from_content_and_extension(tmp_path):
    """An .npz is a zip archive whatever its name (``--out q`` without an extension still loads); text
    formats go by extension or --format; a jamkit file refuses a second, conflicting container."""
    p = _frictionless("circle")
    jamkit.save_packing(p, tmp_path / "q")
    jamkit.save_packing(p, tmp_path / "q.xyz")
    for name in ("q", "q.xyz"):
        assert np.array_equal(jamkit.load_packing(tmp_path / name).positions, p.positions)
    jamkit.io.write_xyz(p, tmp_path / "p.xyz")
    with pytest.raises(jamkit.InputError, match="must not be given as well"):
        jamkit.load_packing(tmp_path / "p.xyz", format="xyz:periodic")
    with pytest.raises(jamkit.InputError, match="unknown packing format"):
        jamkit.load_packing(tmp_path / "p.xyz", format="pdb")


@pytest.mark.parametrize("name,text,match", [
    ("a.xyz", "two\nx\n", "line 1: expected the number of disks"),
    ("b.xyz", '2\nProperties=species:S:1:pos:R:3:radius:R:1 pbc="T T T" Lattice="5 0 0 0 5 0 0 0 5"\n'
              "A 1 1 0 0.5\nA 2 2 0\n", "line 4: expected 5 columns"),
    ("c.xyz", '1\nProperties=species:S:1:pos:R:3:radius:R:1 pbc="T T T" Lattice="5 0 0 0 5 0 0 0 5"\n'
              "A 1 1 0 half\n", "line 3: 'half' is not a number"),
    ("d.xyz", '1\nProperties=species:S:1:pos:R:3 pbc="T T T" Lattice="5 0 0 0 5 0 0 0 5"\nA 1 1 0\n',
     "line 2: the Properties have no radius column"),
    ("e.xyz", '3\nProperties=species:S:1:pos:R:3:radius:R:1 pbc="T T T" Lattice="5 0 0 0 5 0 0 0 5"\n'
              "A 1 1 0 0.5\n", "ends at line 3"),
    ("f.xyz", '2\nProperties=pos:R:3:radius:R:1 pbc="T T T" Lattice="5 0 0 0 5 0 0 0 5"\n'
              "1 1 0 0.5\n3 3 1 0.5\n", "3D configuration"),
    ("g.data", "t\n\n2 atoms\n0 5 xlo xhi\n0 5 ylo yhi\n\nAtoms # sphere\n\n1 1 1 1 1 1 0\n2 1 1 1 x 3 0\n",
     "line 10: 'x' is not a number"),
    ("h.data", "t\n\n2 atoms\n0 5 xlo xhi\n0 5 ylo yhi\n\nAtoms # sphere\n\n1 1 1 1 1 1 0\n2 1 1 1 3\n",
     "line 10: expected 7 or 10 columns"),
    ("i.data", "t\n\n1 atoms\n0 5 xlo xhi\n0 5 ylo yhi\n\nAtoms # atomic\n\n1 1 1 1 1\n", "atom_style sphere"),
    ("j.data", "t\n\n3 atoms\n0 5 xlo xhi\n0 5 ylo yhi\n\nAtoms # sphere\n\n1 1 1 1 1 1 0\n",
     "has 1 lines, the header announced 3"),
    ("k.txt", "whatever\n", "cannot tell the format"),
])
def test_malformed_files_name_the_line(tmp_path, name, text, match):
    path = tmp_path / name
    path.write_text(text)
    container = "periodic" if path.suffix == ".data" else None  # so that the data files fail on their lines
    with pytest.raises(jamkit.InputError, match=match):
        jamkit.load_packing(path, container=container)


def test_cli_reads_text_formats_and_errors_in_one_line(tmp_path, capsys):
    from jamkit.cli import main

    p = _frictionless("periodic")
    jamkit.io.write_lammps_data(p, tmp_path / "p.data")
    (tmp_path / "p.txt").write_bytes((tmp_path / "p.data").read_bytes())
    assert main(["measure", str(tmp_path / "p.txt"), "--format", "lammps", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["p_star"] == jamkit.measure(p)["p_star"]
    (tmp_path / "bad.xyz").write_text("1\nProperties=pos:R:2\n0 0\n")
    assert main(["measure", str(tmp_path / "bad.xyz")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "radius column" in err and "Traceback" not in err
    # export reads text too: LAMMPS data -> extended XYZ -> the same packing
    assert main(["export", str(tmp_path / "p.data"), "--format", "xyz", "--out", str(tmp_path / "p.xyz")]) == 0
    assert np.array_equal(jamkit.load_packing(tmp_path / "p.xyz").positions, p.positions)


def test_trajectory_of_a_run(tmp_path):
    from jamkit.cli import main
    from jamkit.runs import RunParams, run_compression

    run = tmp_path / "run"
    run_compression(run, RunParams(n=30, seed=1, rho_start=0.80, rho_end=0.86, d_rho=0.02), progress=False)
    files = sorted((run / "packings").glob("state_*.npz"))
    assert len(files) >= 3
    assert main(["export", str(run), "--format", "xyz", "--out", str(tmp_path / "traj.xyz")]) == 0
    frames = read_xyz_frames(tmp_path / "traj.xyz")
    assert len(frames) == len(files)
    for f, fr in zip(files, frames):
        orig = jamkit.load_packing(f)
        assert fr.boundary == orig.boundary and np.abs(fr.positions - orig.positions).max() <= \
            2 * orig.boundary.radius * EPS
    text = (tmp_path / "traj.xyz").read_text()
    assert text.count("state=") == len(files)
    assert read_xyz(tmp_path / "traj.xyz").boundary == frames[-1].boundary  # default: the last frame
    assert export_run(run, tmp_path / "traj.dump", format="lammps") == len(files)
    dump = (tmp_path / "traj.dump").read_text().splitlines()
    assert dump.count("ITEM: TIMESTEP") == len(files)


def test_multi_frame_writer_and_dump(tmp_path):
    a, b = _frictionless("periodic"), _frictionless("circle")
    assert write_xyz_trajectory([a, b], tmp_path / "t.xyz") == 2
    fa, fb = read_xyz_frames(tmp_path / "t.xyz")
    assert fa.boundary == a.boundary and fb.boundary == b.boundary
    assert write_lammps_dump([a, b], tmp_path / "t.dump") == 2
    lines = (tmp_path / "t.dump").read_text().splitlines()
    i = lines.index("ITEM: ATOMS id type radius mass x y z")
    row = lines[i + 1].split()
    assert float(row[3]) == a.masses[0] and float(row[4]) == a.positions[0, 0]


LMP = shutil.which("lmp") or shutil.which("lmp_serial")


def _lammps_run_0(p, tmp_path) -> np.ndarray:
    """LAMMPS reads ``p``'s data file with the header's own commands and computes its forces once (run
    0); returns the dumped ``id mass radius fx fy`` rows (also writes tmp_path/back.data)."""
    data = tmp_path / "p.data"
    jamkit.io.write_lammps_data(p, data)
    text = data.read_text().splitlines()
    script = [ln[4:] for ln in text if ln.startswith("#   ")]
    script = [ln.split("#")[0].replace("THIS_FILE", str(data)) for ln in script]
    script += ["units lj", "compute m all property/atom mass radius",
               f"dump d all custom 1 {tmp_path / 'out.txt'} id mass radius fx fy",
               'dump_modify d format float %.17g sort id', "run 0",
               f"write_data {tmp_path / 'back.data'}"]
    # units must come before read_data
    script.insert(0, script.pop(script.index("units lj")))
    (tmp_path / "in.lmp").write_text("\n".join(script) + "\n")
    done = subprocess.run([LMP, "-in", str(tmp_path / "in.lmp"), "-log", "none", "-screen", "none"],
                          cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-2000:]
    out = (tmp_path / "out.txt").read_text().splitlines()
    rows = np.array([[float(x) for x in ln.split()] for ln in out[out.index("ITEM: ATOMS id mass radius fx fy") + 1:]])
    return rows


@pytest.mark.skipif(LMP is None, reason="LAMMPS (lmp) is not installed")
@pytest.mark.parametrize("boundary", ["circle", "periodic"])
def test_lammps_reads_the_data_file_with_jamkit_masses_and_forces(tmp_path, boundary):
    """LAMMPS itself reads the file with the header's own commands: every atom's mass is pi r^2 (not
    (4/3) pi r^3), and the net force on every disk (disk-disk Hooke and, for the circle, the
    wall/gran/region wall) equals jamkit's. Forces are sums of <= 7 terms K_n u, each overlap computed
    from coordinates of size <= L with relative round-off ~ 4 eps, so they agree to ~ 30 eps K_n L;
    1e3 eps K_n L leaves a 30x margin. LAMMPS prints %.17g, exact for doubles."""
    p = scenarios.dense(60, rho_v=0.95, seed=4, boundary=boundary)
    # off balance, so that net forces are O(K_n u) and not the relaxation's leftovers
    shaken = p.positions + np.random.default_rng(0).uniform(-0.02, 0.02, size=p.positions.shape)
    p = p.replace(positions=shaken, law=jamkit.LinearContact(kn=2.0))
    rows = _lammps_run_0(p, tmp_path)
    assert np.array_equal(rows[:, 0], np.arange(1, p.n + 1))
    assert np.allclose(rows[:, 1], p.masses, rtol=4 * EPS, atol=0)
    assert np.array_equal(rows[:, 2], p.radii)
    f = net_force(p)
    assert np.abs(f).max() > 1e-3  # a loaded packing: the comparison means something
    L = 2 * p.boundary.radius if boundary == "circle" else p.boundary.side
    assert np.abs(rows[:, 3:5] - f).max() <= 1e3 * EPS * p.law.kn * L
    # and the file LAMMPS writes back (write_data, 17 digits, no jamkit record) reads as the same disks
    back = read_lammps_data(tmp_path / "back.data", container=boundary)
    assert back.boundary == p.boundary  # the box, or the circle inscribed in LAMMPS's box
    assert np.array_equal(back.radii, p.radii) and np.array_equal(back.positions, p.positions)


@pytest.mark.skipif(LMP is None, reason="LAMMPS (lmp) is not installed")
@pytest.mark.parametrize("which", ["frictional_circle", "frictional_periodic"])
def test_lammps_sees_a_frictional_packing_without_its_springs_as_the_header_says(tmp_path, request, which):
    # Defect (issue 25): the header suggested the frictional pair style as if it reproduced the packing;
    # LAMMPS then found forces up to 0.076 on a static packing. The header now says what LAMMPS does:
    # its first forces are those of the packing without its springs. LAMMPS itself is held to that
    # sentence, against the solver's forces (System) of the same packing with its springs removed.
    p = request.getfixturevalue(which)
    jamkit.io.write_lammps_data(p, tmp_path / "p.data")
    header = [ln for ln in (tmp_path / "p.data").read_text().splitlines() if ln.startswith("#")]
    assert any("springs" in ln and "NOT in this file" in ln for ln in header)
    rows = _lammps_run_0(p, tmp_path)
    bare = p.replace(spring_pairs=None, spring_vectors=None, wall_springs=None)
    L = 2 * p.boundary.radius if which == "frictional_circle" else p.boundary.side
    # the same bound as the frictionless comparison above (sums of <= 7 terms K_n u, round-off ~ 30 eps K_n L)
    kn = max(p.law.kn, getattr(p.boundary, "kn", None) or 0.0)  # the stiffer of the disks and the wall
    assert np.abs(rows[:, 3:5] - net_force(bare)[:, :2]).max() <= 1e3 * EPS * kn * L
    if which == "frictional_circle":  # its wall has friction too: LAMMPS finds the static packing loaded
        assert np.abs(net_force(p)[:, :2]).max() <= 1e-7 < 1e-4 <= np.abs(rows[:, 3:5]).max()
