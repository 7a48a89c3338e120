"""Property tests of the validation boundary: the Packing constructor and the packing-file loader.

Valid inputs construct (and keep their values exactly); each kind of invalid input raises InputError;
the loader, fed random bytes, cut archives or fields of the wrong type, raises InputError and nothing
else. The strategies build inputs from scratch, so a check that is missing or too loose shows up as an
example that constructs, and a check that is too strict as a valid example that raises.
"""

from __future__ import annotations

import io
import zipfile

import numpy as np
import pytest
from conftest import DETERMINISTIC
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import jamkit
from jamkit.io import load_packing, packing_arrays
from jamkit.packing import COINCIDENT_FRACTION  # only to build inputs either side of it

SETTINGS = settings(max_examples=60, suppress_health_check=[HealthCheck.too_slow], **DETERMINISTIC)


@st.composite
def valid_inputs(draw):
    """(positions, radii, boundary) of a legal packing: centres inside a circular wall (or anywhere, for
    a periodic box), overlaps allowed, no two centres within a hundred times the coincidence cut."""
    n = draw(st.integers(1, 25))
    radii = np.array(draw(st.lists(st.floats(0.1, 2.0), min_size=n, max_size=n)))
    periodic = draw(st.booleans())
    size = draw(st.floats(5.0, 40.0))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    if periodic:
        size = max(size, 2.1 * radii.max())  # the box side must exceed a disk diameter
        positions = rng.uniform(-2 * size, 3 * size, (n, 2))  # any values: stored wrapped
        boundary = jamkit.PeriodicBox(side=size)
    else:
        rad = size * np.sqrt(rng.random(n))
        ang = 2 * np.pi * rng.random(n)
        positions = np.column_stack((rad * np.cos(ang), rad * np.sin(ang)))
        if n and draw(st.booleans()):
            positions[0] = [size, 0.0]  # a centre exactly on the wall is inside
        boundary = jamkit.CircularWall(radius=size)
    if draw(st.booleans()):
        positions = np.round(positions).astype(np.int64)  # integer input is converted
        # rounding can make centres coincide; keep the first of each group
        _, keep = np.unique(positions, axis=0, return_index=True)
        keep = np.sort(keep)
        positions, radii = positions[keep], radii[keep]
        if not periodic:
            inside = np.hypot(positions[:, 0], positions[:, 1]) <= size
            positions, radii = positions[inside], radii[inside]
    d = positions[:, None, :] - positions[None, :, :]
    if periodic:
        d = d - size * np.round(d / size)
    dist = np.hypot(d[..., 0], d[..., 1]) + np.eye(len(radii)) * 1e9
    cut = COINCIDENT_FRACTION * 2 * radii.min() if len(radii) else 0.0
    if len(radii) == 0 or dist.min() < 100 * cut:
        return draw(valid_inputs())  # rare: try another draw
    return positions, radii, boundary


@SETTINGS
@given(valid_inputs())
def test_valid_inputs_construct_and_keep_their_values(case):
    positions, radii, boundary = case
    p = jamkit.Packing(positions, radii, boundary=boundary)
    assert p.positions.dtype == np.float64 and p.radii.dtype == np.float64
    assert not p.positions.flags.writeable
    assert np.array_equal(p.radii, radii)
    if isinstance(boundary, jamkit.CircularWall):
        assert np.array_equal(p.positions, np.asarray(positions, float))
    else:
        assert np.all((p.positions >= 0) & (p.positions < boundary.side))
        # wrapping moves each centre by whole box sides (to round-off of the coordinates' magnitude)
        shift = (np.asarray(positions, float) - p.positions) / boundary.side
        assert np.allclose(shift, np.round(shift), rtol=0, atol=1e-12 * (1 + np.abs(positions).max()) / boundary.side)


def _break(kind: str, positions: np.ndarray, radii: np.ndarray, boundary, rng):
    """One kind of invalid input made from a valid one: (positions, radii, boundary)."""
    pos = np.asarray(positions, float).copy()
    rad = radii.copy()
    k = int(rng.integers(len(rad)))
    if kind == "complex":
        return pos + 1j * rng.random(pos.shape), rad, boundary
    if kind == "complex with zero imaginary part":
        return pos.astype(complex), rad, boundary
    if kind == "nan position":
        pos[k, int(rng.integers(2))] = np.nan
    elif kind == "infinite position":
        pos[k, int(rng.integers(2))] = -np.inf
    elif kind == "nan radius":
        rad[k] = np.nan
    elif kind == "zero radius":
        rad[k] = 0.0
    elif kind == "negative radius":
        rad[k] = -rad[k]
    elif kind == "text":
        return pos.astype(str), rad, boundary
    elif kind == "boolean":
        return pos > 0, rad, boundary
    elif kind == "objects":
        obj = np.empty(pos.shape, dtype=object)
        obj[:] = pos
        return obj, rad, boundary
    elif kind == "wrong shape":
        return np.column_stack((pos, pos[:, :1])), rad, boundary
    elif kind == "flat positions":
        return pos.ravel(), rad, boundary
    elif kind == "count mismatch":
        return pos, np.append(rad, 0.5), boundary
    elif kind == "ragged":
        return [list(row) for row in pos] + [[1.0]], np.append(rad, 0.5), boundary
    elif kind == "coincident":
        j = (k + 1) % len(rad)
        if j == k:  # a single disk: add a second one on top of it
            return np.vstack((pos, pos)), np.append(rad, rad), boundary
        # within the cut, in a random direction
        tiny = 0.5 * COINCIDENT_FRACTION * 2 * rad.min() * rng.random()
        ang = 2 * np.pi * rng.random()
        pos[j] = pos[k] + tiny * np.array([np.cos(ang), np.sin(ang)])
        if isinstance(boundary, jamkit.CircularWall) and np.hypot(*pos[j]) > boundary.radius:
            pos[j] = pos[k]
    elif kind == "centre outside the wall":
        if isinstance(boundary, jamkit.PeriodicBox):
            boundary = jamkit.CircularWall(radius=boundary.side / 2)
            pos = pos - boundary.radius  # some centres may already be inside: move one out
        # wholly outside: the centre at least R + r_k from the wall's centre
        ang = 2 * np.pi * rng.random()
        pos[k] = (boundary.radius + rad[k]) * (1 + 1e-12 + rng.random()) * np.array([np.cos(ang), np.sin(ang)])
    return pos, rad, boundary


INVALID_KINDS = ["complex", "complex with zero imaginary part", "nan position", "infinite position", "nan radius",
                 "zero radius", "negative radius", "text", "boolean", "objects", "wrong shape", "flat positions",
                 "count mismatch", "ragged", "coincident", "centre outside the wall"]


@SETTINGS
@given(valid_inputs(), st.sampled_from(INVALID_KINDS), st.integers(0, 2**32 - 1))
def test_each_invalid_kind_raises_input_error(case, kind, seed):
    positions, radii, boundary = _break(kind, *case, np.random.default_rng(seed))
    with pytest.raises(jamkit.InputError):
        jamkit.Packing(positions, radii, boundary=boundary)


@pytest.mark.parametrize("kind", INVALID_KINDS)
def test_every_invalid_kind_is_refused_at_least_once(kind):
    """Each kind on a fixed circular example (so no kind is only ever drawn for inputs it cannot break)."""
    rng = np.random.default_rng(1)
    pos = np.array([[0.0, 0.0], [1.5, 0.0], [0.0, -2.0]])
    positions, radii, boundary = _break(kind, pos, np.array([0.5, 0.7, 0.5]), jamkit.CircularWall(radius=4.0), rng)
    with pytest.raises(jamkit.InputError):
        jamkit.Packing(positions, radii, boundary=boundary)


def test_complex_input_is_refused_without_a_warning(recwarn):
    with pytest.raises(jamkit.InputError, match="real numbers"):
        jamkit.Packing([[0, 0], [1j, 0]], [0.5, 0.5], boundary=jamkit.CircularWall(radius=3.0))
    assert not recwarn.list, "a complex input must be refused, not cast with a ComplexWarning"


@pytest.mark.parametrize("scale", [1e-3, 1.0, 1e3])
def test_coincidence_is_judged_relative_to_disk_size(scale):
    """Where the line must lie, from the contact normal n = d/|d| of a pair: its round-off error is
    eps |x| / |d| for centres of magnitude |x| (here ~1 disk size). At |d| = 1e-6 d the normal is good to
    ~1e-10 and the pair is a legitimate overlapping start; at |d| = 1e-12 d it is wrong by ~1e-4 and at
    d = 0 undefined, so those must be refused. Scaling every length must not move the line."""
    wall = jamkit.CircularWall(radius=10.0 * scale)
    radii = [0.5 * scale, 0.7 * scale]
    jamkit.Packing([[0, 0], [1e-6 * scale, 0]], radii, boundary=wall)
    for d in (1e-12 * scale, 0.0):
        with pytest.raises(jamkit.InputError, match="coincident"):
            jamkit.Packing([[0, 0], [d, 0]], radii, boundary=wall)


def test_periodic_coincidence_across_the_box_edge():
    box = jamkit.PeriodicBox(side=10.0)
    with pytest.raises(jamkit.InputError, match="coincident"):
        jamkit.Packing([[1e-12, 5.0], [10.0 - 1e-12, 5.0]], [0.5, 0.5], boundary=box)


def test_copies_check_coincidence_only_when_the_disks_change(monkeypatch):
    """Packing.replace and at_rest skip the centres' coincidence check when positions, radii and boundary
    are unchanged (they were checked when the original was made), and run it when one of them changes:
    a replace that moves a disk onto another is refused, a copy with a new law is not checked again."""
    import jamkit.packing as packing_module

    p = jamkit.Packing([[0.0, 0.0], [1.0, 0.0]], [0.5, 0.5], boundary=jamkit.CircularWall(radius=5.0))
    calls = []
    real = packing_module._check_coincident
    monkeypatch.setattr(packing_module, "_check_coincident", lambda *a: calls.append(1) or real(*a))
    p.replace(law=jamkit.LinearContact(mu=0.5)).at_rest()
    assert calls == []
    for changes in (dict(positions=[[0.0, 0.0], [0.0, 0.0]]), dict(radii=[0.5, 0.6]),
                    dict(boundary=jamkit.CircularWall(radius=6.0))):
        calls.clear()
        try:
            p.replace(**changes)
        except jamkit.InputError as e:
            assert "coincident" in str(e)
        assert calls == [1], changes


def test_wrapped_positions_stay_below_the_side():
    """mod(-tiny, L) rounds to L; the packing must still hold positions in [0, L)."""
    p = jamkit.Packing([[-1e-300, 5.0]], [0.5], boundary=jamkit.PeriodicBox(side=10.0))
    assert 0.0 <= p.positions[0, 0] < 10.0


# --- the file loader ------------------------------------------------------------------------------

def _good_arrays(mu: float = 0.0) -> dict:
    p = jamkit.random_loose_packing(12, 0.3, law=jamkit.LinearContact(mu=mu), seed=5)
    return packing_arrays(p)


def _npz_bytes(arrays: dict, compress: bool = False) -> bytes:
    buf = io.BytesIO()
    (np.savez_compressed if compress else np.savez)(buf, **arrays)
    return buf.getvalue()


#: a frictional packing file, stored and deflated (the two layouts save_packing writes)
BLOBS = {False: _npz_bytes(_good_arrays(0.5)), True: _npz_bytes(_good_arrays(0.5), compress=True)}


def _load_bytes(tmp_path_factory, data: bytes, name: str = "f.npz"):
    path = tmp_path_factory.mktemp("load") / name
    path.write_bytes(data)
    return load_packing(path)


@SETTINGS
@given(st.binary(min_size=0, max_size=2000))
def test_random_bytes_are_input_errors(tmp_path_factory, data):
    with pytest.raises(jamkit.InputError):
        _load_bytes(tmp_path_factory, data)


@SETTINGS
@given(st.binary(min_size=0, max_size=300))
def test_random_bytes_after_a_zip_signature_are_input_errors(tmp_path_factory, data):
    with pytest.raises(jamkit.InputError):
        _load_bytes(tmp_path_factory, b"PK\x03\x04" + data)


@SETTINGS
@given(st.booleans(), st.floats(0.0, 1.0, exclude_max=True))
def test_truncated_archives_are_input_errors(tmp_path_factory, compressed, fraction):
    blob = BLOBS[compressed]
    with pytest.raises(jamkit.InputError):
        _load_bytes(tmp_path_factory, blob[: int(fraction * len(blob))])


@SETTINGS
@given(st.booleans(), st.integers(0, 10**6), st.integers(1, 255))
def test_flipped_bytes_load_or_raise_input_error(tmp_path_factory, compressed, where, xor):
    """A damaged byte may land in padding (the file still loads) but may never raise anything else."""
    b = bytearray(BLOBS[compressed])
    b[where % len(b)] ^= xor
    try:
        p = _load_bytes(tmp_path_factory, bytes(b))
    except jamkit.InputError:
        return
    assert isinstance(p, jamkit.Packing)


FIELDS = ["positions", "radii", "boundary_kind", "boundary_size", "wall_kn", "wall_mu", "kn", "mu", "ks_ratio",
          "normal_damping", "tangential_damping", "spins", "spring_pairs", "spring_vectors", "wall_springs", "format"]

#: dtypes no field of a packing file may have
WRONG_DTYPES = [np.complex128, np.bool_, "U8", "S8", "datetime64[s]", "timedelta64[s]"]


def _as_dtype(value: np.ndarray, dtype) -> np.ndarray:
    try:
        return np.asarray(value).astype(dtype)
    except (TypeError, ValueError):
        return np.zeros(np.shape(value), dtype=dtype)


@SETTINGS
@given(st.sampled_from(FIELDS), st.sampled_from(WRONG_DTYPES))
def test_fields_of_a_wrong_dtype_are_input_errors(tmp_path_factory, name, dtype):
    arrays = _good_arrays(0.5)
    if name in ("boundary_kind", "format"):
        if np.dtype(dtype).kind == "U":
            dtype = np.float64  # text is these fields' right type: a number is the wrong one
    arrays[name] = _as_dtype(arrays[name], dtype)
    with pytest.raises(jamkit.InputError):
        _load_bytes(tmp_path_factory, _npz_bytes(arrays))


@SETTINGS
@given(st.sampled_from(FIELDS), st.lists(st.integers(0, 3), min_size=0, max_size=3),
       st.sampled_from([np.float64, np.int64, np.float32, np.uint8]))
def test_fields_of_any_shape_load_or_raise_input_error(tmp_path_factory, name, shape, dtype):
    """A numeric field of a random shape: the loader returns a Packing or raises InputError, nothing else."""
    arrays = _good_arrays(0.5)
    arrays[name] = np.ones(shape, dtype=dtype)
    try:
        p = _load_bytes(tmp_path_factory, _npz_bytes(arrays))
    except jamkit.InputError:
        return
    assert isinstance(p, jamkit.Packing)


def test_missing_each_field_is_an_input_error(tmp_path):
    for name in ["positions", "radii", "boundary_kind", "boundary_size", "kn", "mu", "format"]:
        arrays = _good_arrays()
        del arrays[name]
        path = tmp_path / f"no_{name}.npz"
        path.write_bytes(_npz_bytes(arrays))
        with pytest.raises(jamkit.InputError):
            load_packing(path)


def test_pickled_content_stays_refused(tmp_path):
    arrays = _good_arrays()
    arrays["positions"] = np.array([object()] * 12, dtype=object)
    path = tmp_path / "pickled.npz"
    path.write_bytes(_npz_bytes(arrays))
    with pytest.raises(jamkit.InputError, match="pickled"):
        load_packing(path)


def test_a_text_file_is_told_what_format_was_expected(tmp_path):
    # Named like an .npz (a .xyz name would send it to the XYZ reader, which names the bad line itself).
    path = tmp_path / "p.npz"
    path.write_text("2\nLattice=\"4 0 0 0 4 0 0 0 1\"\nS 0 0 0\nS 1 0 0\n")
    with pytest.raises(jamkit.InputError, match="text file.*npz") as err:
        load_packing(path)
    assert "pickle" not in str(err.value)


def test_an_archive_member_that_is_not_npy(tmp_path):
    path = tmp_path / "odd.npz"
    with zipfile.ZipFile(path, "w") as zf:
        zf.writestr("format.npy", b"\x93NUMPY\x01\x00garbage")
    with pytest.raises(jamkit.InputError):
        load_packing(path)


def test_centres_projected_onto_the_wall_are_inside():
    """x = R u / |u| lands within an ulp or two of the wall, either side: inside, to round-off."""
    u = np.random.default_rng(4).standard_normal((400, 2))
    R = 3.72492
    pos = R * u / np.hypot(u[:, 0], u[:, 1])[:, None]
    assert np.any(np.hypot(pos[:, 0], pos[:, 1]) > R)  # the case this test is for does occur
    jamkit.Packing(pos, np.full(400, 0.5), boundary=jamkit.CircularWall(radius=R))


def test_a_centre_beyond_the_wall_of_a_disk_still_in_contact_is_legal():
    """Dense static states (rho_V ~ 1.5) press small disks into the soft wall by more than their radius:
    the centre lies beyond R while the disk still overlaps the inside. Such a packing is valid; a disk
    wholly outside (centre at R + r or more) is not."""
    wall = jamkit.CircularWall(radius=5.0)
    r = np.array([0.5, 0.5])
    deep = np.array([[0.0, 0.0], [5.0 + 0.3, 0.0]])           # u_w = 0.8 > r: centre beyond the wall
    p = jamkit.Packing(deep, r, boundary=wall)
    assert np.hypot(*p.positions[1]) > wall.radius
    with pytest.raises(jamkit.InputError, match="wholly outside"):
        jamkit.Packing(np.array([[0.0, 0.0], [5.0 + 0.6, 0.0]]), r, boundary=wall)   # wholly outside
