"""What the two text formats (extended XYZ, LAMMPS data) share: jamkit's scalar record of a packing
as ``key=value`` text, its reading back into a law and a boundary, the container of a foreign file, and
the number parsing whose errors name the file and line.
"""

from __future__ import annotations

import re

import numpy as np

from .._version import __version__
from ..boundary import BOUNDARIES, Boundary, boundary_from_record
from ..errors import InputError
from ..law import LinearContact
from ..packing import Packing
from .npz import packing_arrays

__all__ = ["KEY_VALUE", "text_record", "law_and_boundary", "check_flat", "box_container", "no_second_container",
           "number_rows", "parse_floats", "is_float"]

# Both text formats carry the same scalar record as a .npz file (the names of packing_arrays): the boundary kind and
# size, the wall's K_n and mu, and the contact law. Floats are written with repr(), the shortest text
# that reads back as the same double, so a periodic packing and a LAMMPS circle come back bit for bit.
# Not carried: spins and tangential springs. Springs belong to contacts, not to disks, and neither
# format has a place for per-contact history; the scalar measures do not depend on them (tangential
# forces are perpendicular to the branch vectors, so they drop out of the trace of the stress tensor and
# out of P), but the off-diagonal stress and a continued relaxation do: use .npz to restart a run.


#: The float fields of the record, named as in :func:`jamkit.io.npz.packing_arrays`.
_RECORD_FLOATS = ("boundary_size", "wall_kn", "wall_mu", "kn", "mu", "ks_ratio", "normal_damping",
                  "tangential_damping")
#: One ``key=value`` or ``key="a b c"`` of an extended XYZ comment line or a LAMMPS title line.
KEY_VALUE = re.compile(r'([A-Za-z_][A-Za-z0-9_-]*)=("[^"]*"|\S+)')


def text_record(p: Packing) -> dict[str, str]:
    """The scalar fields of a packing file as text (repr: exact round trip); unset wall values left out."""
    arrays = packing_arrays(p)
    rec = {"boundary": str(arrays["boundary_kind"])}
    for key in _RECORD_FLOATS:
        v = float(arrays[key])
        if not np.isnan(v):
            rec[key] = repr(v)
    rec["jamkit_version"] = __version__
    return rec


def law_and_boundary(rec: dict[str, str], where: str):
    """The contact law and boundary of a text record (keys as in :func:`text_record`); defaults for absent
    law fields, so a foreign file is a frictionless packing with K_n = 1."""
    def num(key, default=None):
        if key not in rec:
            return default
        try:
            return float(rec[key])
        except ValueError:
            raise InputError(f"{where}: {key}={rec[key]!r} is not a number.") from None
    default = LinearContact()
    law = LinearContact(kn=num("kn", default.kn), mu=num("mu", default.mu),
                        ks_ratio=num("ks_ratio", default.ks_ratio),
                        normal_damping=num("normal_damping", default.normal_damping),
                        tangential_damping=num("tangential_damping", default.tangential_damping))
    if "boundary_size" not in rec:
        raise InputError(f"{where}: the jamkit record has boundary={rec['boundary']} but no boundary_size.")
    boundary = boundary_from_record({"kind": rec["boundary"], "size": num("boundary_size"),
                                     "kn": num("wall_kn"), "mu": num("wall_mu")})
    return law, boundary


def check_flat(z: np.ndarray, where: str) -> None:
    """Refuse a 3D configuration: the z coordinates (N,) must all be equal (jamkit packings are 2D)."""
    if z.size and np.any(z != z[0]):
        raise InputError(f"{where}: the z coordinates differ between disks; jamkit packings are 2D "
                         f"(all z equal), this file holds a 3D configuration.")


def box_container(container: str | Boundary, lo: np.ndarray, length: np.ndarray, where: str):
    """Boundary and origin shift for a file without jamkit's record: ``"periodic"`` = the box itself,
    ``"circle"`` = the circle inscribed in the box, centred in it; a Boundary is used as given (positions
    in jamkit's frame, the circle centred at the origin)."""
    if isinstance(container, Boundary):
        return container, np.zeros(2)
    if not isinstance(container, str) or container not in BOUNDARIES:
        raise InputError(f"container must be {', '.join(map(repr, BOUNDARIES))} or a boundary, got {container!r}.")
    if not (np.all(length > 0) and length[0] == length[1]):
        raise InputError(f"{where}: the box is {length[0]:g} x {length[1]:g}; jamkit reads a square box as "
                         f"a periodic box or as the circle inscribed in it, so the box must be square.")
    return BOUNDARIES[container].from_cell(lo, length)


def no_second_container(container, where: str) -> None:
    """Refuse a ``container`` given for a file that carries jamkit's own boundary record."""
    if container is not None:
        raise InputError(f"{where}: the file carries jamkit's own boundary record, so a container "
                         f"({container}) must not be given as well; drop it (or the ':{container}' of "
                         f"--format).")


def number_rows(lines: list[str], start: int, count: int, ncols: int | tuple[int, ...], where: str, what: str):
    """``count`` rows of numbers from ``lines[start:]``, each with ``ncols`` columns; errors name the line."""
    allowed = (ncols,) if isinstance(ncols, int) else ncols
    rows = []
    for k in range(start, start + count):
        if k >= len(lines):
            raise InputError(f"{where}: the file ends at line {len(lines)}, but {count} {what} lines were "
                             f"announced (line {start + 1} on).")
        tokens = lines[k].split()
        if len(tokens) not in allowed:
            raise InputError(f"{where} line {k + 1}: expected {' or '.join(map(str, allowed))} columns "
                             f"({what}), found {len(tokens)}: {lines[k].strip()[:60]!r}.")
        rows.append(tokens)
    return rows


def parse_floats(tokens: list[str], where: str, line: int) -> list[float]:
    """The tokens as floats; the first that is not a number is named with its file and (1-based) line."""
    try:
        return [float(t) for t in tokens]
    except ValueError:
        bad = next(t for t in tokens if not is_float(t))
        raise InputError(f"{where} line {line}: {bad!r} is not a number.") from None


def is_float(t: str) -> bool:
    """Does Python's ``float`` read the token ``t``?"""
    try:
        float(t)
        return True
    except ValueError:
        return False
