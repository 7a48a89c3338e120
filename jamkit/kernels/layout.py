"""The layout of the float vector ``params`` that every force kernel reads (built by
:func:`jamkit.kernels.kernel_params`), and the boundary codes in it. Its own module so that the kernels
read it without importing their package's face (which loads them)."""

from __future__ import annotations

from ..boundaries.base import KERNEL_CIRCLE, KERNEL_PERIODIC, KERNEL_SEGMENTS

#: Indices into params: the law (K_n, K_s, mu, the normal and tangential damping coefficients), the
#: wall's law, the boundary's kernel code and its size (R, L or the box's inradius); from P_WALLS on, a
#: box's flat walls as (n_x, n_y, c) triples (none for the circle and the periodic box).
P_KN, P_KS, P_MU, P_XIN, P_XIT, P_KNW, P_KSW, P_MUW, P_KIND, P_SIZE, P_WALLS = range(11)
KIND_CIRCLE, KIND_PERIODIC, KIND_SEGMENTS = KERNEL_CIRCLE, KERNEL_PERIODIC, KERNEL_SEGMENTS  # Boundary.kernel_args
