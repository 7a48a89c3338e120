"""Packing files: lossless round trips (so measuring a saved packing gives the numbers of the run that
made it), clear errors for bad files, atomic writes, and the OVITO / LAMMPS exports."""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import near_static_start

import jamkit
from jamkit import scenarios


def _same_measure(a: dict, b: dict) -> None:
    assert a.keys() == b.keys()
    for k in a:
        x, y = a[k], b[k]
        if isinstance(x, float) and math.isnan(x):
            assert isinstance(y, float) and math.isnan(y), k
        else:
            assert x == y, k  # identical, not approximately equal


@pytest.fixture(scope="module")
def frictional_packing():
    """A relaxed frictional packing with loaded springs and a wall with its own stiffness and friction."""
    p = near_static_start(120, 3, "circle", 0.4)
    p = p.replace(boundary=jamkit.CircularWall(radius=p.boundary.radius, kn=2.0, mu=0.2))
    q, _ = jamkit.relax(p, tol=1e-8)
    assert np.any(q.spring_vectors != 0) and np.any(q.wall_springs != 0)
    return q


def test_frictional_round_trip_is_lossless(tmp_path, frictional_packing):
    q = frictional_packing
    path = tmp_path / "state.npz"
    jamkit.save_packing(q, path)
    r = jamkit.load_packing(path)
    for name in ("positions", "radii", "spins", "spring_pairs", "spring_vectors", "wall_springs"):
        assert np.array_equal(getattr(q, name), getattr(r, name)), name
    assert r.law == q.law and r.boundary == q.boundary
    _same_measure(jamkit.measure(q, phi=True), jamkit.measure(r, phi=True))
    # The springs matter: without them the stress tensor loses its friction part (the trace does not
    # change, tangential forces being perpendicular to the branches), and relaxing the loaded packing
    # continues exactly as relaxing the original would.
    bare = q.replace(spring_pairs=None, spring_vectors=None, wall_springs=None)
    T, Tb = jamkit.stress_tensor(q), jamkit.stress_tensor(bare)
    assert np.abs(T - Tb).max() > 1e-3 * np.abs(T).max()
    assert np.trace(T) == pytest.approx(np.trace(Tb), rel=1e-12)
    assert np.array_equal(jamkit.stress_tensor(r), T)
    a, ra = jamkit.relax(q.replace(boundary=q.boundary.scaled(0.999)), tol=1e-8)
    b, rb = jamkit.relax(r.replace(boundary=r.boundary.scaled(0.999)), tol=1e-8)
    assert ra.steps == rb.steps and np.array_equal(a.positions, b.positions)
    assert np.array_equal(a.spring_vectors, b.spring_vectors)


def test_periodic_round_trip_with_velocities(tmp_path):
    p = scenarios.dense(80, rho_v=0.9, seed=2, boundary="periodic")
    v = np.random.default_rng(0).normal(size=(p.n, 2))
    p = p.replace(velocities=v, law=jamkit.LinearContact(kn=3.0, normal_damping=0.2, tangential_damping=0.1))
    path = tmp_path / "periodic.npz"
    jamkit.save_packing(p, path)
    r = jamkit.load_packing(path)
    assert np.array_equal(r.positions, p.positions) and np.array_equal(r.velocities, p.velocities)
    assert r.law == p.law and r.boundary == p.boundary and r.spins is None
    _same_measure(jamkit.measure(p), jamkit.measure(r))


def test_atomic_overwrite_leaves_no_temporary_files(tmp_path):
    p = near_static_start(60, 2, "circle")
    path = tmp_path / "a.npz"
    jamkit.save_packing(p, path)
    jamkit.save_packing(p.replace(boundary=p.boundary.scaled(1.01)), path)
    assert sorted(x.name for x in tmp_path.iterdir()) == ["a.npz"]
    assert jamkit.load_packing(path).boundary.radius == pytest.approx(p.boundary.radius * 1.01, rel=1e-15)
    # a file in a directory that does not exist yet: created
    jamkit.save_packing(p, tmp_path / "deeper" / "b.npz")
    assert (tmp_path / "deeper" / "b.npz").is_file()


def test_bad_files_are_input_errors(tmp_path):
    with pytest.raises(jamkit.InputError, match="does not exist"):
        jamkit.load_packing(tmp_path / "missing.npz")
    junk = tmp_path / "junk.npz"
    junk.write_bytes(b"this is not a zip archive")
    with pytest.raises(jamkit.InputError, match="not a readable"):
        jamkit.load_packing(junk)
    other = tmp_path / "other.npz"
    np.savez(other, positions=np.zeros((2, 2)))
    with pytest.raises(jamkit.InputError, match="not a jamkit packing"):
        jamkit.load_packing(other)
    # a packing file with a field missing
    from jamkit.io import packing_arrays

    arrays = packing_arrays(near_static_start(60, 2, "circle"))
    del arrays["radii"]
    broken = tmp_path / "broken.npz"
    np.savez(broken, **arrays)
    with pytest.raises(jamkit.InputError, match="lacks the field"):
        jamkit.load_packing(broken)
    # a packing file whose content is invalid is refused by the same checks as user input
    arrays = packing_arrays(near_static_start(60, 2, "circle"))
    arrays["radii"] = -arrays["radii"]
    bad = tmp_path / "bad.npz"
    np.savez(bad, **arrays)
    with pytest.raises(jamkit.InputError, match="radii must be positive"):
        jamkit.load_packing(bad)


def test_xyz_export(tmp_path):
    """Extended XYZ: N, a header OVITO parses, one line per disk with species, position, radius and the
    net disk-disk contact force; in a periodic box those forces sum to zero (Newton's third law)."""
    p = scenarios.dense(50, rho_v=0.9, seed=1, boundary="periodic")
    path = tmp_path / "p.xyz"
    jamkit.io.write_xyz(p, path)
    lines = path.read_text().splitlines()
    assert int(lines[0]) == p.n and len(lines) == p.n + 2
    assert 'Properties=species:S:1:pos:R:3:radius:R:1:masses:R:1:Mass:R:1:forces:R:3' in lines[1]
    assert 'pbc="T T F"' in lines[1]
    rows = [ln.split() for ln in lines[2:]]
    assert {r[0] for r in rows} == {"S", "B"}
    data = np.array([[float(x) for x in r[1:]] for r in rows])
    assert np.array_equal(data[:, :2], p.positions)
    assert np.array_equal(data[:, 3], p.radii) and np.array_equal(data[:, 4], p.masses)
    assert np.array_equal(data[:, 5], p.masses)  # Mass (OVITO's name) beside masses (ASE's)
    assert np.abs(data[:, 6:8].sum(axis=0)).max() < 1e-10 and np.all(data[:, 8] == 0)
    # species follow the radii
    assert all((r[0] == "B") == (rad > 0.5) for r, rad in zip(rows, p.radii))


def test_lammps_data_export(tmp_path):
    p = near_static_start(60, 2, "circle")
    path = tmp_path / "p.data"
    jamkit.io.write_lammps_data(p, path)
    text = path.read_text().splitlines()
    assert f"{p.n} atoms" in text and "2 atom types" in text
    atoms = text[text.index("Atoms # sphere") + 2:]
    assert len(atoms) == p.n
    cols = np.array([[float(x) for x in ln.split()] for ln in atoms])
    assert np.array_equal(cols[:, 0], np.arange(1, p.n + 1))
    assert np.allclose(cols[:, 2], 2 * p.radii) and np.allclose(cols[:, 4:6], p.positions, atol=1e-11)
    lo, hi = (float(x) for x in text[[ln.endswith("xlo xhi") for ln in text].index(True)].split()[:2])
    assert lo == pytest.approx(-p.boundary.radius) and hi == pytest.approx(p.boundary.radius)
    # LAMMPS's mass for a sphere-style atom is density * (4/3) pi r^3, also in 2D (read_data docs,
    # atom_vec_sphere.cpp); the density column must turn that into jamkit's pi r^2 (0.785 for r = 0.5,
    # not 0.524 with density 1). tests/test_formats.py runs LAMMPS itself on the file when it is installed.
    lammps_mass = cols[:, 3] * 4 / 3 * np.pi * (cols[:, 2] / 2) ** 3
    assert np.allclose(lammps_mass, p.masses, rtol=4 * np.finfo(float).eps, atol=0)
    assert any("region" in ln and "cylinder" in ln for ln in text)
    assert any("wall/gran/region" in ln for ln in text)


def test_compressed_packing_files_are_deflated_npz_that_numpy_reads(tmp_path):
    """save_packing writes its own zip (zlib level NPZ_ZLIB_LEVEL): every member deflated, np.load reads
    it, and it loads to the same packing (springs included) as the uncompressed file."""
    import zipfile

    from jamkit.io import load_packing, save_packing

    p = scenarios.dense(60, 0.9, seed=1, mu=0.5)
    save_packing(p, tmp_path / "z.npz")
    save_packing(p, tmp_path / "raw.npz", compress=False)
    with zipfile.ZipFile(tmp_path / "z.npz") as z:
        assert {i.compress_type for i in z.infolist()} == {zipfile.ZIP_DEFLATED}
    with np.load(tmp_path / "z.npz") as z, np.load(tmp_path / "raw.npz") as r:
        assert sorted(z.files) == sorted(r.files)
        for k in r.files:  # byte for byte: NaN fields (a wall law taken from the disks') included
            assert z[k].dtype == r[k].dtype and z[k].tobytes() == r[k].tobytes(), k
    a, b = load_packing(tmp_path / "z.npz"), load_packing(tmp_path / "raw.npz")
    assert np.array_equal(a.positions, b.positions) and np.array_equal(a.spring_vectors, b.spring_vectors)
    assert len(a.spring_pairs) > 0
