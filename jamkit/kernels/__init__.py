"""Force kernels: the readable NumPy reference and the numba fast path, with one signature.

Every kernel module provides

``frictionless_forces(pos, vel, radii, masses, pairs, params) -> (force (N, 2), stats (4,))``
``frictional_forces(pos, vel, dq, radii, masses, pairs, springs, wall_springs, params)
    -> (force (N, 3), springs (M, 2), wall_springs (N, 2), stats (4,))``
``kick(vel, force, inv_mass, dt) -> (power, v2, f2, max_f2_translation, max_f2_rotation)``
``mix_drift(pos, vel, force, c_v, c_f, dt, dq, disp) -> max |disp|^2``

``vel``, ``dq`` and the frictional ``force`` are generalised (N, 3) arrays whose third column is the
rotational part in translational units: omega r, r dtheta, tau / r. ``pairs`` (M, 2) is a Verlet pair
list (i < j); ``springs`` (M, 2) the tangential springs aligned with it. ``stats`` is the tuple of
floats ``(elastic energy, sum of contact normal forces, number of contacts, max reduced overlap u/D)``.
``params`` is built by :func:`kernel_params`. Kernels contain no physics beyond jamkit.law.
"""

from __future__ import annotations

import numpy as np

from ..boundary import KERNEL_CIRCLE, KERNEL_PERIODIC
from ..errors import InputError

# Indices into the params vector.
P_KN, P_KS, P_MU, P_XIN, P_XIT, P_KNW, P_KSW, P_MUW, P_KIND, P_SIZE = range(10)
KIND_CIRCLE, KIND_PERIODIC = KERNEL_CIRCLE, KERNEL_PERIODIC  # the boundary's code, Boundary.kernel_args

KERNELS = ("numba", "numpy")


def kernel_params(packing) -> np.ndarray:
    """Pack the law and boundary of ``packing`` into the float vector the kernels read."""
    law, bnd = packing.law, packing.boundary
    wall = bnd.wall_law(law)
    return np.array([
        law.kn, law.ks, law.mu, law.normal_damping, law.tangential_damping,
        wall.kn, wall.ks, wall.mu, *bnd.kernel_args,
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
