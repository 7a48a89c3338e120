"""Extended XYZ (OVITO, ASE): one packing per frame, written with jamkit's record and read back.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from ..boundary import Boundary
from ..errors import InputError
from ..law import LinearContact
from ..packing import Packing
from .files import atomic_write_text, check_input_file
from .text import (
    KEY_VALUE,
    box_container,
    check_flat,
    law_and_boundary,
    no_second_container,
    number_rows,
    parse_floats,
    text_record,
)

__all__ = ["POS_COLUMNS", "write_xyz", "write_xyz_trajectory", "read_xyz", "read_xyz_frames"]


# --- extended XYZ ----------------------------------------------------------------------------------

#: How many position columns :func:`write_xyz` may write: 3 (x, y, z = 0; what ASE reads) or 2 (x, y;
#: what makes OVITO read the cell as 2D, ``SimulationCell.is2D``, and what ASE refuses).
POS_COLUMNS = (3, 2)


def _check_pos_columns(pos_columns) -> None:
    if isinstance(pos_columns, bool) or pos_columns not in POS_COLUMNS:
        raise InputError(f"pos_columns must be 3 (x, y, z = 0: ASE and OVITO read it; OVITO as a 3D cell) or 2 "
                         f"(x, y: OVITO reads a 2D cell, ASE cannot read it), got {pos_columns!r}.")


def _xyz_frame(p: Packing, forces: bool, info: dict[str, str] | None = None, pos_columns: int = 3) -> str:
    from ..measure import contacts

    n = p.n
    # radius and Mass are names OVITO maps to its standard Radius and Mass properties (so the labels S and
    # B do not give sulphur's and boron's radii and masses); masses is the name ASE's get_masses() reads.
    cols = ["species:S:1", f"pos:R:{pos_columns}", "radius:R:1", "masses:R:1", "Mass:R:1"]
    f = np.zeros((n, 2))
    if forces:
        c = contacts(p)
        fi = -c.fn[:, None] * c.normal + c.ft
        np.add.at(f, c.pairs[:, 0], fi)
        np.add.at(f, c.pairs[:, 1], -fi)
        cols.append("forces:R:3")  # ASE's name and shape for per-atom forces (get_forces), z = 0
    if p.velocities is not None:
        cols.append("velo:R:2")
    rec = text_record(p)
    lo, hi, periodic = p.boundary.cell()
    # ASE ignores Origin, so the cell starts at 0 for every reader: positions are shifted by -lo and a
    # walled container's centre is stated (the reader shifts back).
    L, shift, pbc = hi - lo, np.array([-lo, -lo]), ("T T F" if periodic else "F F F")
    if not periodic:
        rec["wall_center"] = f'"{-lo!r} {-lo!r}"'
    pos = p.positions + shift
    header = (f'Lattice="{L!r} 0.0 0.0 0.0 {L!r} 0.0 0.0 0.0 1.0" Properties={":".join(cols)} pbc="{pbc}" '
              + " ".join(f"{k}={v}" for k, v in {**rec, **(info or {})}.items()))
    small = p.radii.min()
    masses = p.masses
    lines = [str(n), header]
    for k in range(n):
        s = "S" if p.radii[k] <= small * (1 + 1e-9) else "B"
        m = repr(float(masses[k]))
        row = [s, repr(float(pos[k, 0])), repr(float(pos[k, 1])), *(["0.0"] if pos_columns == 3 else []),
               repr(float(p.radii[k])), m, m]
        if forces:
            row += [f"{f[k, 0]:.12g}", f"{f[k, 1]:.12g}", "0.0"]
        if p.velocities is not None:
            row += [repr(float(p.velocities[k, 0])), repr(float(p.velocities[k, 1]))]
        lines.append(" ".join(row))
    return "\n".join(lines) + "\n"


def write_xyz(p: Packing, path: str | os.PathLike, forces: bool = True, *, pos_columns: int = 3) -> None:
    """Extended XYZ (OVITO, ASE), one frame; :func:`read_xyz` reads it back.

    Columns: ``species`` S (small) / B (big) — labels, not sulphur and boron — ``pos`` (x, y and z = 0;
    ``pos_columns=2``: x, y only, see below), ``radius`` (d_S; OVITO's Radius property), ``masses`` and
    ``Mass`` (both m = pi r^2, areal density 1: ``masses`` is what ASE's ``Atoms.get_masses()`` returns,
    ``Mass`` is OVITO's Mass property), ``forces`` (net disk-disk contact force, units K_n d_S, three
    columns with z = 0: ASE's ``Atoms.get_forces()``, OVITO's Force; with ``forces=True``) and ``velo``
    (d_S per time unit, when the packing has velocities). The comment line holds the cell
    (``Lattice``; a circle's cell is its bounding square, from 0), ``pbc`` and jamkit's record:
    ``boundary``, ``boundary_size`` (R or L), ``wall_center`` (circle: the wall's centre in the file's
    frame, (R, R)), ``wall_kn``, ``wall_mu``, ``kn``, ``mu``, ``ks_ratio``, the damping coefficients
    and ``jamkit_version``. Tangential springs and spins are not written (see the module notes).

    2D: the cell's third vector is (0, 0, 1) with ``pbc="T T F"`` (periodic box) or ``"F F F"``
    (circle), z = 0 for every disk: ASE's flags for a slab periodic in x and y only (a zero third vector
    would make OVITO's periodic analyses refuse the cell as degenerate). OVITO marks a cell 2D only when
    ``pos`` has two columns, which ASE cannot read: ``pos_columns=2`` writes such a file for OVITO.

    >>> import os, tempfile, jamkit
    >>> p = jamkit.Packing([[0.0, 0.0], [0.9, 0.0]], [0.5, 0.7], boundary=jamkit.CircularWall(radius=3.0))
    >>> path = os.path.join(tempfile.mkdtemp(), "p.xyz")
    >>> jamkit.io.write_xyz(p, path)
    >>> q = jamkit.load_packing(path)
    >>> q.boundary, bool(abs(q.positions - p.positions).max() <= 6 * 2.3e-16)
    (CircularWall(radius=3.0, kn=None, mu=None), True)
    """
    _check_pos_columns(pos_columns)
    atomic_write_text(path, _xyz_frame(p, forces, pos_columns=pos_columns))


def write_xyz_trajectory(packings, path: str | os.PathLike, forces: bool = True,
                         infos: list[dict[str, str]] | None = None, *, pos_columns: int = 3) -> int:
    """A multi-frame extended XYZ file (OVITO's trajectory, ASE ``read(path, index=":")``), one frame
    per packing in order, each as :func:`write_xyz` writes it (``pos_columns`` as there) plus the
    ``infos`` key-values; returns the number of frames."""
    _check_pos_columns(pos_columns)
    frames = [_xyz_frame(p, forces, infos[k] if infos else None, pos_columns) for k, p in enumerate(packings)]
    if not frames:
        raise InputError("a trajectory needs at least one packing.")
    atomic_write_text(path, "".join(frames))
    return len(frames)



def _xyz_frames(path: Path, container) -> list[Packing]:
    lines = path.read_text(encoding="utf-8", errors="replace").splitlines()
    while lines and not lines[-1].strip():
        lines.pop()
    frames, k, where = [], 0, str(path)
    while k < len(lines):
        try:
            n = int(lines[k].strip())
        except ValueError:
            raise InputError(f"{where} line {k + 1}: expected the number of disks of a frame, found "
                             f"{lines[k].strip()[:60]!r}.") from None
        if n <= 0 or k + 1 >= len(lines):
            raise InputError(f"{where} line {k + 1}: a frame needs a positive disk count and a comment line.")
        frames.append(_xyz_parse_frame(lines, k, n, where, container))
        k += n + 2
    if not frames:
        raise InputError(f"{where} is empty.")
    return frames


def _xyz_properties(spec: str, where: str, line: int) -> dict[str, tuple[int, int, str]]:
    """``name -> (first column, number of columns, type)`` from a Properties string."""
    parts = spec.split(":")
    if len(parts) % 3:
        raise InputError(f"{where} line {line}: Properties={spec!r} is not a list of name:type:columns.")
    cols, at = {}, 0
    for name, kind, count in zip(parts[::3], parts[1::3], parts[2::3]):
        if kind not in ("S", "R", "I", "L") or not count.isdigit():
            raise InputError(f"{where} line {line}: Properties entry {name}:{kind}:{count} is not "
                             f"name:S|R|I|L:columns.")
        cols[name.lower()] = (at, int(count), kind)
        at += int(count)
    return cols


def _xyz_parse_frame(lines: list[str], k: int, n: int, where: str, container) -> Packing:
    info = {m.group(1).lower(): m.group(2).strip('"') for m in KEY_VALUE.finditer(lines[k + 1])}
    props = _xyz_properties(info.get("properties", "species:S:1:pos:R:3"), where, k + 2)
    if "pos" not in props or props["pos"][1] < 2:
        raise InputError(f"{where} line {k + 2}: the Properties have no pos column with x and y.")
    if "radius" not in props:
        raise InputError(f"{where} line {k + 2}: the Properties have no radius column; jamkit needs "
                         f"each disk's radius (Properties=...:radius:R:1).")
    width = sum(c for _, c, _ in props.values())
    rows = number_rows(lines, k + 2, n, width, where, "disk")

    def column(name, ncol):
        at = props[name][0]
        out = []
        for r, toks in enumerate(rows):
            out.append(parse_floats(toks[at:at + ncol], where, k + 3 + r))
        return np.array(out, dtype=float)

    pos = column("pos", props["pos"][1])
    radii = column("radius", 1)[:, 0]
    if pos.shape[1] == 3:
        check_flat(pos[:, 2], where)
    velocities = column("velo", 2) if "velo" in props and props["velo"][1] >= 2 else None
    try:
        lattice = np.array([float(x) for x in info["lattice"].split()]) if "lattice" in info else None
    except ValueError:
        raise InputError(f"{where} line {k + 2}: Lattice={info['lattice']!r} is not 9 numbers.") from None
    if lattice is not None and (lattice.size != 9 or np.any(lattice[[1, 2, 3, 5]] != 0)):
        raise InputError(f"{where} line {k + 2}: jamkit reads an axis-aligned cell (Lattice=\"Lx 0 0 0 Ly 0 "
                         f"0 0 Lz\"), not {info['lattice']!r}.")
    if "boundary" in info:  # jamkit's record
        no_second_container(container, f"{where} line {k + 2}")
        law, boundary = law_and_boundary(info, f"{where} line {k + 2}")
        try:  # a walled container's centre in the file's frame (absent for a periodic box: no shift)
            shift = np.array([float(x) for x in info.get("wall_center", "0 0").split()])
        except ValueError:
            shift = np.zeros(0)
        if shift.size != 2:
            raise InputError(f"{where} line {k + 2}: wall_center={info['wall_center']!r} is not two numbers.")
    else:
        law = LinearContact()
        if container is None:
            if info.get("pbc", "F F F").split()[:2] == ["T", "T"]:
                container = "periodic"
            else:
                raise InputError(f"{where} line {k + 2}: no jamkit record and no periodic cell (pbc); say "
                                 f"which container the disks are in: --format xyz:circle (the circle "
                                 f"inscribed in the Lattice cell) or xyz:periodic, or container= a boundary.")
        if lattice is None and not isinstance(container, Boundary):
            raise InputError(f"{where} line {k + 2}: no Lattice cell to take the {container} container from.")
        origin = np.array([float(x) for x in info.get("origin", "0 0 0").split()][:2]) if lattice is not None \
            else np.zeros(2)
        length = lattice[[0, 4]] if lattice is not None else np.zeros(2)
        boundary, shift = box_container(container, origin, length, f"{where} line {k + 2}")
    try:
        return Packing(pos[:, :2] - shift, radii, boundary=boundary, law=law, velocities=velocities)
    except InputError as exc:
        raise InputError(f"{where} (frame at line {k + 1}): {exc}") from None


def read_xyz(path: str | os.PathLike, *, frame: int = -1, container: str | Boundary | None = None) -> Packing:
    """Read one frame (default: the last, as ASE does) of an extended XYZ file.

    Needs ``pos`` (x, y; a z column must be the same for all disks) and ``radius`` columns; ``velo`` is
    read when present, ``species`` and ``masses`` are optional and not used (jamkit's disks have areal
    density 1, m = pi r^2; static measures do not depend on masses). The container and contact law come
    from jamkit's record (:func:`write_xyz`); a file without it is a frictionless packing with K_n = 1 in
    ``container``: ``"periodic"`` (the Lattice cell, which must be square; the default when pbc="T T
    ..."), ``"circle"`` (the circle inscribed in the cell) or a :class:`CircularWall` /
    :class:`PeriodicBox` for positions already in jamkit's frame. Malformed files raise
    :class:`InputError` naming the line.
    """
    frames = read_xyz_frames(path, container=container)
    try:
        return frames[frame]
    except IndexError:
        raise InputError(f"{str(path)!r} has {len(frames)} frame(s); there is no frame {frame}.") from None


def read_xyz_frames(path: str | os.PathLike, *, container: str | Boundary | None = None) -> list[Packing]:
    """Every frame of an extended XYZ file (a trajectory), as :func:`read_xyz` reads one."""
    path = check_input_file(path)
    return _xyz_frames(path, container)

