"""LAMMPS data files (``atom_style sphere``, ``dimension 2``) and LAMMPS text dumps of a trajectory.
"""

from __future__ import annotations

import os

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
    is_float,
    law_and_boundary,
    no_second_container,
    parse_floats,
    text_record,
)

__all__ = ["FRICTION_NOTE", "write_lammps_data", "write_lammps_dump", "read_lammps_data"]


# --- LAMMPS ------------------------------------------------------------------------------------------

def _lammps_mass_density(radii: np.ndarray) -> np.ndarray:
    """Per-atom ``density`` for ``atom_style sphere`` such that LAMMPS's mass is jamkit's pi r^2.

    LAMMPS's read_data sets mass = density * (4/3) pi r^3 for sphere-style atoms also when the
    simulation is 2D (read_data docs: "for 2d simulations of spheres, this command will treat them as
    spheres when converting density to mass"; atom_vec_sphere.cpp), so density = 3 / (4 r).
    """
    return 3.0 / (4.0 * radii)


#: The header's warning for a frictional packing: what LAMMPS does without the tangential springs.
FRICTION_NOTE = (
    "# Friction: the tangential springs (each contact's history) are NOT in this file. LAMMPS starts",
    "# every contact's spring at zero, so with the pair style above its first forces are those of this",
    "# packing without its tangential forces, and a packing static in jamkit is in general not static",
    "# in LAMMPS (each disk feels minus the net tangential force jamkit had on it). Relax it in LAMMPS",
    "# before measuring there, or continue from jamkit's .npz file, which keeps the springs.",
)


def write_lammps_data(p: Packing, path: str | os.PathLike) -> None:
    """LAMMPS data file for ``atom_style sphere`` and ``dimension 2``: ``id type diameter density x y z``
    (type 1 small, 2 big; z = 0, box z in [-0.5, 0.5]), with a ``Velocities`` section when the packing
    has velocities. The density column is 3 / (4 r), so that LAMMPS's mass is pi r^2 (areal density 1,
    see :func:`_lammps_mass_density`). The title line carries jamkit's record (boundary, size, law) so
    that :func:`read_lammps_data` restores the packing; a circular wall of radius R centred at the origin
    lives in the box [-R, R]^2 and the header comments give the LAMMPS commands for it
    (``region ... cylinder`` and ``fix wall/gran/region``). Spins go into the Velocities section (wz);
    tangential springs are not written, and for a frictional packing the header says what that means
    in LAMMPS (:data:`FRICTION_NOTE`: its first forces are the packing's without tangential forces).

    >>> import os, tempfile, jamkit
    >>> p = jamkit.Packing([[0.0, 0.0], [0.9, 0.0]], [0.5, 0.7], boundary=jamkit.PeriodicBox(side=4.0))
    >>> path = os.path.join(tempfile.mkdtemp(), "p.data")
    >>> jamkit.io.write_lammps_data(p, path)
    >>> [line.split()[2:4] for line in open(path).read().splitlines()[-2:]]  # diameter, density 3/(4r)
    [['1.0', '1.5'], ['1.4', '1.0714285714285714']]
    >>> jamkit.load_packing(path).positions.tolist() == p.positions.tolist()
    True
    """
    b = p.boundary
    rec = text_record(p)
    title = "LAMMPS data file written by jamkit (2D disks, atom_style sphere): " + " ".join(
        f"{k}={v}" for k, v in rec.items())
    law = p.law
    # LAMMPS's Hooke contact is F_n = K_n u like jamkit's; friction needs the history variant (springs).
    pair = "hooke/history" if law.frictional else "hooke"
    lo, hi, _ = b.cell()
    box = b.lammps(law, pair)
    notes = [*(f"# {line}" for line in box.description), "#   dimension 2", f"#   boundary {box.flags}",
             "#   atom_style sphere", "#   read_data THIS_FILE", *(f"#   {line}" for line in box.commands)]
    notes += ["#   comm_modify vel yes",
              f"#   pair_style gran/{pair} {law.kn!r} {law.ks!r} 0.0 0.0 {law.mu!r} 0",
              "#   pair_coeff * *",
              "#   fix flat all enforce2d",
              "#   fix move all nve/sphere disc    # disc: I = m r^2 / 2 as in jamkit",
              "# Units: d_S = 1 (small-disk diameter), masses pi r^2, K_n as above; the density column is",
              "# 3 / (4 r) because LAMMPS's mass is density * (4/3) pi r^3 even in 2D."]
    if law.frictional:
        notes += FRICTION_NOTE
    small = p.radii.min()
    dens = _lammps_mass_density(p.radii)
    lines = [title, *notes, "", f"{p.n} atoms", "2 atom types", "",
             f"{lo!r} {hi!r} xlo xhi", f"{lo!r} {hi!r} ylo yhi", "-0.5 0.5 zlo zhi", "", "Atoms # sphere", ""]
    for k in range(p.n):
        t = 1 if p.radii[k] <= small * (1 + 1e-9) else 2
        lines.append(f"{k + 1} {t} {2 * float(p.radii[k])!r} {float(dens[k])!r} "
                     f"{float(p.positions[k, 0])!r} {float(p.positions[k, 1])!r} 0.0")
    if p.velocities is not None:
        lines += ["", "Velocities", ""]
        spins = p.spins if p.spins is not None else np.zeros(p.n)
        for k in range(p.n):
            lines.append(f"{k + 1} {float(p.velocities[k, 0])!r} {float(p.velocities[k, 1])!r} 0.0 "
                         f"0.0 0.0 {float(spins[k])!r}")
    atomic_write_text(path, "\n".join(lines) + "\n")


def write_lammps_dump(packings, path: str | os.PathLike, timesteps: list[int] | None = None) -> int:
    """A LAMMPS text dump (``dump custom``: ``id type radius mass x y z``), one snapshot per packing, for
    OVITO or LAMMPS's ``rerun``; a circle's box is [-R, R]^2 with fixed (``ff``) bounds. Returns the
    number of snapshots."""
    out = []
    for k, p in enumerate(packings):
        b = p.boundary
        lo, hi, periodic = b.cell()
        flag = "pp" if periodic else "ff"
        small = p.radii.min()
        out += ["ITEM: TIMESTEP", str(timesteps[k] if timesteps else k), "ITEM: NUMBER OF ATOMS", str(p.n),
                f"ITEM: BOX BOUNDS {flag} {flag} ff", f"{lo!r} {hi!r}", f"{lo!r} {hi!r}", "-0.5 0.5",
                "ITEM: ATOMS id type radius mass x y z"]
        for j in range(p.n):
            t = 1 if p.radii[j] <= small * (1 + 1e-9) else 2
            out.append(f"{j + 1} {t} {float(p.radii[j])!r} {float(p.masses[j])!r} "
                       f"{float(p.positions[j, 0])!r} {float(p.positions[j, 1])!r} 0.0")
    if not out:
        raise InputError("a trajectory needs at least one packing.")
    atomic_write_text(path, "\n".join(out) + "\n")
    return sum(1 for line in out if line == "ITEM: TIMESTEP")


def _code(line: str) -> str:
    """A data-file line without its ``#`` comment, stripped."""
    return line.split("#", 1)[0].strip()


def _read_header(lines: list[str], where: str) -> tuple[dict[str, list[float]], int]:
    """The header's ``numbers keyword`` lines as ``{keyword: numbers}`` (``"atoms"``, ``"xlo xhi"``, ...)
    and the index of the first section line; the header must give N atoms and an orthogonal box."""
    header: dict[str, list[float]] = {}
    k = 1
    while k < len(lines):
        text = _code(lines[k])
        if text and not is_float(text.split()[0]):
            break  # first section keyword
        if text:
            tokens = text.split()
            nums = [t for t in tokens if is_float(t)]
            key = " ".join(t for t in tokens if not is_float(t))
            header[key] = parse_floats(nums, where, k + 1)
        k += 1
    if "atoms" not in header:
        raise InputError(f"{where}: the header has no 'N atoms' line.")
    for key in ("xlo xhi", "ylo yhi"):
        if key not in header or len(header[key]) != 2:
            raise InputError(f"{where}: the header has no '{key}' line with two numbers.")
    if any(v != 0 for v in header.get("xy xz yz", [])):
        raise InputError(f"{where}: a triclinic box (xy xz yz) cannot hold a jamkit packing.")
    return header, k


def _read_sections(lines: list[str], k: int, n: int, where: str):
    """The numbered lines ``[(index, line)]`` of the Atoms and Velocities sections (None when absent),
    from line index ``k`` on; other sections are skipped. The Atoms section must be atom_style sphere
    with ``n`` lines."""
    atoms = vel = None
    while k < len(lines):
        text = _code(lines[k])
        style = lines[k].split("#", 1)[1].strip() if "#" in lines[k] else ""
        if not text:
            k += 1
            continue
        name = text
        k += 1
        while k < len(lines) and not _code(lines[k]):
            k += 1
        start = k
        while k < len(lines) and (not _code(lines[k]) or is_float(_code(lines[k]).split()[0])):
            k += 1
        body = [i for i in range(start, k) if _code(lines[i])]
        if name == "Atoms":
            if style and style != "sphere":
                raise InputError(f"{where} line {start}: the Atoms section is '{style}'; jamkit reads "
                                 f"atom_style sphere (id type diameter density x y z).")
            if len(body) != n:
                raise InputError(f"{where} line {start}: the Atoms section has {len(body)} lines, the header "
                                 f"announced {n} atoms.")
            atoms = [(i, lines[i]) for i in body]
        elif name == "Velocities":
            vel = [(i, lines[i]) for i in body]
    if atoms is None:
        raise InputError(f"{where}: no Atoms section.")
    return atoms, vel


def _atoms_table(atoms, n: int, where: str) -> np.ndarray:
    """The Atoms section as an (n, 7) array ``id type diameter density x y z``, sorted by atom id."""
    data = []
    for i, line in atoms:
        toks = line.split("#", 1)[0].split()
        if len(toks) not in (7, 10):
            raise InputError(f"{where} line {i + 1}: expected 7 or 10 columns (id type diameter density x y "
                             f"z [ix iy iz]), found {len(toks)}: {line.strip()[:60]!r}.")
        data.append(parse_floats(toks[:7], where, i + 1))
    data = np.array(data)
    data = data[np.argsort(data[:, 0], kind="stable")]
    if np.unique(data[:, 0]).size != n:
        raise InputError(f"{where}: atom IDs in the Atoms section are not unique.")
    check_flat(data[:, 6], where)
    return data


def _velocities_table(vel, ids: np.ndarray, where: str) -> tuple[np.ndarray, np.ndarray]:
    """Velocities (N, 2) in d_S per time unit and spins wz (N,) in rad per time unit, in the order of
    ``ids``, from the Velocities section (``id vx vy vz wx wy wz``)."""
    vmap = {}
    for i, line in vel:
        toks = line.split("#", 1)[0].split()
        if len(toks) != 7:
            raise InputError(f"{where} line {i + 1}: expected 7 columns (id vx vy vz wx wy wz), found "
                             f"{len(toks)}.")
        vals = parse_floats(toks, where, i + 1)
        vmap[vals[0]] = vals[1:3] + vals[6:7]
    missing = [int(x) for x in ids if x not in vmap]
    if missing:
        raise InputError(f"{where}: the Velocities section lacks atom {missing[0]}.")
    table = np.array([vmap[x] for x in ids])
    return table[:, :2], table[:, 2]


def read_lammps_data(path: str | os.PathLike, *, container: str | Boundary | None = None) -> Packing:
    """Read a LAMMPS data file with ``atom_style sphere`` atoms (``id type diameter density x y z``
    [image flags]; the ``Velocities`` section when present; other sections are skipped).

    The container and law come from jamkit's record on the title line (:func:`write_lammps_data`). A
    data file does not say whether the box is periodic, so for any other file give ``container``:
    ``"periodic"`` (the box, which must be square) or ``"circle"`` (the circle inscribed in the box), or
    a :class:`CircularWall` / :class:`PeriodicBox` for positions in jamkit's frame; the law is then
    frictionless with K_n = 1. The density column is not used: jamkit's masses are pi r^2. A triclinic
    box, other atom styles and malformed lines raise :class:`InputError` naming the line.
    """
    path = check_input_file(path)
    where = str(path)
    lines = path.read_text(encoding="utf-8", errors="replace").splitlines()
    if not lines:
        raise InputError(f"{where} is empty.")
    title = lines[0]
    rec = {m.group(1): m.group(2).strip('"') for m in KEY_VALUE.finditer(title)} if "jamkit" in title else {}
    header, k = _read_header(lines, where)
    atoms, vel = _read_sections(lines, k, int(header["atoms"][0]), where)
    data = _atoms_table(atoms, int(header["atoms"][0]), where)
    velocities = spins = None
    if vel is not None:
        velocities, spins = _velocities_table(vel, data[:, 0], where)
    lo = np.array([header["xlo xhi"][0], header["ylo yhi"][0]])
    length = np.array([header["xlo xhi"][1], header["ylo yhi"][1]]) - lo
    if rec.get("boundary"):
        no_second_container(container, f"{where} line 1")
        law, boundary = law_and_boundary(rec, f"{where} line 1")
        shift = np.zeros(2)
    else:
        if container is None:
            raise InputError(f"{where}: a LAMMPS data file does not say whether its box is periodic and this "
                             f"one has no jamkit record; give the container: --format lammps:periodic or "
                             f"lammps:circle (the circle inscribed in the box), or container=.")
        law = LinearContact()
        boundary, shift = box_container(container, lo, length, where)
    try:
        return Packing(data[:, 4:6] - shift, data[:, 2] / 2, boundary=boundary, law=law, velocities=velocities,
                       spins=spins if law.frictional else None)
    except InputError as exc:
        raise InputError(f"{where}: {exc}") from None
