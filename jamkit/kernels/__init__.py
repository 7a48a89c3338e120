"""Force kernels: the readable NumPy reference and the numba fast path, with one signature.

Every kernel module provides

``frictionless_forces(pos, vel, radii, masses, pairs, params, near=None) -> (force (N, 2), stats (4,))``
``frictional_forces(pos, vel, dq, radii, masses, pairs, springs, wall_springs, params, near=None)
    -> (force (N, 3), springs (M, 2), wall_springs (N, 2 S), stats (4,))``
``kick(vel, force, inv_mass, dt) -> (power, v2, f2, max_f2_translation, max_f2_rotation)``
``mix_drift(pos, vel, force, c_v, c_f, dt, dq, disp) -> max |disp|^2``
``fire_segment(pos, vel, dq, disp, inv_mass, radii, masses, pairs, near, params, springs, wall_springs,
    frictional, use_vel, force, stats, ctl, ictl, carry) -> (event, force, springs, wall_springs, stats)``
    (FIRE's ordinary steps until an event for :func:`jamkit.relax.fire.fire`, the one driver; control
    vectors and events laid out in :mod:`.layout`)

``vel``, ``dq`` and the frictional ``force`` are generalised (N, 3) arrays whose third column is the
rotational part in translational units: omega r, r dtheta, tau / r. ``pairs`` (M, 2) is a Verlet pair
list (i < j); ``near`` the ascending indices of the disks that may touch a wall before the next rebuild
(:func:`jamkit.neighbors.near_wall`; None: every disk), the only disks the compiled kernels test against
the walls (the NumPy reference tests all); ``springs`` (M, 2) the tangential springs aligned with the
pairs; ``wall_springs`` (N, 2 S) the disk-wall springs, columns 2 s, 2 s + 1 for wall slot s (S = 1 for
the circle, one slot per wall of a box: a disk in a corner carries two). ``stats`` is the plain tuple of
floats ``(elastic energy, sum of contact normal forces, number of contacts, max reduced overlap u/D)``
(a plain tuple because numba returns one cheaply); :meth:`jamkit.system.System.forces` hands it on as a
:class:`KernelStats`. ``params`` is built by :func:`kernel_params`. Each kernel writes out the law of
jamkit.law (Eqs. 1-4), no more. :mod:`.stopping` holds the stopping rule the Python segment and every
relaxation method read.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ..errors import InputError
from .layout import (  # noqa: F401  (re-exported: the params layout)
    KIND_CIRCLE,
    KIND_PERIODIC,
    KIND_SEGMENTS,
    P_KIND,
    P_KN,
    P_KNW,
    P_KS,
    P_KSW,
    P_MU,
    P_MUW,
    P_SIZE,
    P_WALLS,
    P_XIN,
    P_XIT,
)

KERNELS = ("numba", "numpy")


class KernelStats(NamedTuple):
    """The scalars a force evaluation reports beside the forces, over disk-disk and disk-wall contacts
    (contact c has overlap u_c > 0; a disk-wall contact has D = 2 r, a disk-disk one D = r_i + r_j).

    ``energy``: elastic energy E = sum_c K_n u_c^2 / 2 (+ K_s |xi_c|^2 / 2 with friction), units K_n d_S^2.
    ``normal_force_sum``: sum_c K_n u_c of the elastic normal forces (no dashpots), units K_n d_S.
    ``n_contacts``: number of contacts (a float, as the kernels count it).
    ``max_overlap``: largest reduced overlap max_c u_c / D_c (dimensionless; 0 without contacts).

    >>> KernelStats(0.5, 1.0, 1.0, 0.01).normal_force_sum
    1.0
    """

    energy: float
    normal_force_sum: float
    n_contacts: float
    max_overlap: float


def kernel_params(packing) -> np.ndarray:
    """Pack the law and boundary of ``packing`` into the float vector the kernels read (layout in
    :mod:`jamkit.kernels.layout`: 10 floats, then a box's walls)."""
    law, bnd = packing.law, packing.boundary
    wall = bnd.wall_law(law)
    code, size, walls = bnd.kernel_args
    return np.array([
        law.kn, law.ks, law.mu, law.normal_damping, law.tangential_damping,
        wall.kn, wall.ks, wall.mu, code, size, *walls,
    ])


def get_kernel(name: str | None = None):
    """The kernel module called ``name`` ('numba' or 'numpy'; None picks numba when it imports)."""
    if name is None:
        try:
            from . import numba_fast
            return numba_fast
        except ImportError:  # pragma: no cover - numba is a hard dependency; this is a safety net
            from . import numpy_ref
            return numpy_ref
    if name == "numba":
        from . import numba_fast
        return numba_fast
    if name == "numpy":
        from . import numpy_ref
        return numpy_ref
    raise InputError(f"unknown kernel {name!r}; choose one of {', '.join(KERNELS)}.")
