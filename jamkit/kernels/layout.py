"""The layout of the float vector ``params`` that every force kernel reads (built by
:func:`jamkit.kernels.kernel_params`), and the boundary codes in it. Its own module so that the kernels
read it without importing their package's face (which loads them)."""

from __future__ import annotations

from ..boundary import KERNEL_CIRCLE, KERNEL_PERIODIC

#: Indices into params: the law (K_n, K_s, mu, the normal and tangential damping coefficients), the
#: wall's law, the boundary's kernel code and its size (R or L).
P_KN, P_KS, P_MU, P_XIN, P_XIT, P_KNW, P_KSW, P_MUW, P_KIND, P_SIZE = range(10)
KIND_CIRCLE, KIND_PERIODIC = KERNEL_CIRCLE, KERNEL_PERIODIC  # the boundary's code, Boundary.kernel_args
