"""The mutable workspace a relaxation or a dynamics run steps: arrays, pair list, springs.

Packings are immutable; stepping thousands of times needs arrays updated in place. ``System`` is built
from a :class:`~jamkit.packing.Packing`, stepped by the integrators in ``relax`` and ``dynamics``, and
turned back into a Packing by :meth:`System.to_packing`. Generalised arrays have ``dof`` = 2 columns
(frictionless: x, y) or 3 (frictional: x, y and the rotational column in translational units, r theta).

**Disk order.** With ``reorder`` the System numbers its disks along a Morton curve
(:func:`jamkit.cells.morton_order`) instead of the packing's order: partners in the pair list then sit
close in memory, and the force kernels' reads of disk j hit cache. ``System.order[k]`` is the packing
index of the System's disk k; ``System.packing`` is the packing in the System's order, the one every
array of the System matches, and :meth:`System.to_packing` returns the packing's own order. The sort is
done once, at construction: within one quasi-static relaxation disks move a fraction of a diameter, so
the order stays local. :meth:`System.for_relaxation` reorders from REORDER_MIN_N disks up, where it
pays (see :data:`jamkit.constants.REORDER_MIN_N`).

**Mass scaling.** With ``scaled_step`` the inertia the integrator divides by (``inv_mass``) is not the
disks' own but :func:`scaled_masses`, refreshed at every rebuild: each disk's mass proportional to the
stiffness of its listed contacts, so that every disk's own frequency sqrt(k_i / m_i) is the same, with the
scale set so that the step ``scaled_step`` is stable. Only a relaxation's path (FIRE's inertia is free)
may use it: the forces' dashpots keep the true ``masses``.
"""

from __future__ import annotations

import numpy as np

from .boundary import WallContacts
from .cells import morton_order
from .constants import REORDER_MIN_N, SKIN, STABILITY_SAFETY
from .errors import InputError, InstabilityError
from .kernels import KernelStats, get_kernel, kernel_params
from .neighbors import carry_springs, near_wall, verlet_pairs
from .packing import Packing
from .stability import diagonal_block_omega_fast

#: Scaled masses are normalised so that the per-disk block bound allows the run's step this much over: the
#: bound is computed at the rebuild's positions and read again when the step grows, after the disks moved
#: up to half a skin; the margin keeps it clearing the step there without the eigenvalue solve.
MASS_SCALING_MARGIN = 0.05


def contact_stiffness(packing: Packing, positions: np.ndarray, pairs: np.ndarray, skin: float) -> np.ndarray:
    """Per disk, the summed stiffness of its listed contacts (N,), units K_n:
    k_i = sum over the pairs of ``pairs`` that hold i of (K_n + K_s) + sum over the walls within ``skin`` of
    i of (K_nw + K_sw), the tangential terms with friction only, and at least the stiffness of one contact,
    K_n (+ K_s), for a disk with none (a rattler). The listed pairs are the potential contacts, the same
    network the stable step is computed for (:mod:`jamkit.stability`).

    >>> from jamkit import scenarios
    >>> p = scenarios.dense(20, 0.86, seed=0)
    >>> k = contact_stiffness(p, p.positions, verlet_pairs(p.positions, p.radii, p.boundary, SKIN), SKIN)
    >>> bool(k.min() >= p.law.kn), k.shape
    (True, (20,))
    """
    law, n = packing.law, packing.n
    one = law.kn + (law.ks if law.frictional else 0.0)
    k = one * np.bincount(np.asarray(pairs).ravel(), minlength=n).astype(float)
    wall = packing.boundary.wall_contacts(positions, packing.radii, skin).index
    if wall.size:
        knw = packing.boundary.wall_law(law).kn
        np.add.at(k, wall, knw * (1.0 + (law.ks_ratio if law.frictional else 0.0)))  # a box corner: two walls
    return np.maximum(k, one)


def scaled_masses(packing: Packing, positions: np.ndarray, pairs: np.ndarray, skin: float, dt: float) -> np.ndarray:
    """FIRE's scaled masses (N,), units of mass (pi r^2 with areal density 1, K_n t0^2): m'_i = c k_i, k_i
    the :func:`contact_stiffness` of disk i, so that every disk's own frequency sqrt(k_i / m'_i) =
    1 / sqrt(c) is the same; the rotational inertia scales with it (I'_i = m'_i r_i^2 / 2). The one free
    number, c = (dt (1 + MASS_SCALING_MARGIN) omega_b / (2 STABILITY_SAFETY))^2 with omega_b the per-disk
    block bound (:func:`jamkit.stability.diagonal_block_omega_fast`, an upper bound of omega_max) of the
    network with masses k, makes STABILITY_SAFETY 2 / omega_max' >= dt (1 + margin) for the scaled network:
    the step ``dt`` (absolute time; the run's cap) is stable and certified in O(M), without the eigenvalue
    solve. With no listed contact at all (omega_b = 0) the packing's own masses.

    >>> from jamkit import scenarios
    >>> p = scenarios.dense(30, 0.86, seed=0)
    >>> pairs = verlet_pairs(p.positions, p.radii, p.boundary, SKIN)
    >>> m = scaled_masses(p, p.positions, pairs, SKIN, 0.7 * p.time_unit)
    >>> k = contact_stiffness(p, p.positions, pairs, SKIN)
    >>> bool(np.allclose(k / m, (k / m)[0]))
    True
    """
    k = contact_stiffness(packing, positions, pairs, skin)
    omega_b = diagonal_block_omega_fast(packing, positions, pairs, skin, k)
    if omega_b == 0.0:
        return packing.masses
    return (dt * (1.0 + MASS_SCALING_MARGIN) * omega_b / (2.0 * STABILITY_SAFETY)) ** 2 * k


class System:
    """The arrays one relaxation or dynamics run steps in place (see the module docstring): ``pos`` (N, 2),
    generalised ``vel`` and ``dq`` (N, dof), ``disp`` (N, 2) since the last pair list, ``inv_mass``
    (N, dof) of the ``inertia`` (N,; the disks' ``masses``, or with ``scaled_step`` (a time step, absolute
    time) :func:`scaled_masses` for that step, refreshed at every rebuild), the Verlet list ``pairs``
    (M, 2) with its ``skin`` (d_S) and the wall's, ``near_wall`` (the disks within the skin of a wall,
    :func:`~jamkit.neighbors.near_wall`; ``wall_listed``, the wall contacts it was read from, found at
    ``listed_at``), the tangential ``springs`` (M, 2) and ``wall_springs`` with
    friction, and the force ``kernel``. Units: d_S, t0, K_n."""

    def __init__(self, packing: Packing, kernel: str | None = None, skin: float = SKIN, reorder: bool = False,
                 scaled_step: float | None = None):
        self.order = None
        if reorder:
            self.order = morton_order(packing.positions, 2.0 * float(packing.radii.max()) + skin)
            packing = packing.permuted(self.order)
        self.packing = packing
        self.kernel = get_kernel(kernel)
        self.params = kernel_params(packing)
        self.frictional = packing.law.frictional
        self.dof = 3 if self.frictional else 2
        self.skin = skin
        self.boundary = packing.boundary
        self.radii = packing.radii
        self.masses = packing.masses
        n = packing.n
        self.pos = np.array(packing.positions, dtype=float)
        self.scaled_step = scaled_step
        self.inertia = self.masses
        self.inv_mass = self._inverse_inertia(self.masses)
        self.vel = np.zeros((n, self.dof))
        if packing.velocities is not None:
            self.vel[:, :2] = packing.velocities
        if self.frictional and packing.spins is not None:
            self.vel[:, 2] = packing.spins * self.radii
        self.dq = np.zeros((n, self.dof))
        self.disp = np.zeros((n, 2))
        self.pairs = verlet_pairs(self.pos, self.radii, self.boundary, skin)
        self._list_walls()
        self.n_rebuilds = 0
        self._scale_inertia()
        if self.frictional:
            self.springs = carry_springs(packing.spring_pairs, packing.spring_vectors, self.pairs, n)
            self.wall_springs = np.array(packing.wall_springs, dtype=float)
        self.use_vel = packing.law.damped

    @classmethod
    def for_relaxation(cls, packing: Packing, kernel: str | None = None,
                       scaled_step: float | None = None) -> "System":
        """The System a relaxation steps: ``packing`` at rest, in Morton order from REORDER_MIN_N disks, with
        FIRE's scaled masses for the step ``scaled_step`` (absolute time) unless it is None."""
        return cls(packing.at_rest(), kernel, reorder=packing.n >= REORDER_MIN_N, scaled_step=scaled_step)

    def _inverse_inertia(self, masses: np.ndarray) -> np.ndarray:
        """(N, dof) columns 1/m, 1/m (and 2/m with spins) of ``masses`` (N,)."""
        inv_m = 1.0 / masses
        # Rotational column: d(omega r)/dt = r tau / I = (tau / r) * r^2 / I = (tau / r) * 2 / m.
        cols = [inv_m, inv_m] + ([2.0 * inv_m] if self.frictional else [])
        return np.ascontiguousarray(np.column_stack(cols))

    def _scale_inertia(self) -> None:
        """With mass scaling, ``inertia`` and ``inv_mass`` (in place) from the current pair list."""
        if self.scaled_step is not None:
            self.inertia = scaled_masses(self.packing, self.pos, self.pairs, self.skin, self.scaled_step)
            self.inv_mass[:] = self._inverse_inertia(self.inertia)

    # --- pair list ----------------------------------------------------------------------------
    def rebuild(self) -> None:
        """New Verlet pair list (and ``near_wall``, the wall's) at the current positions (wrapped into a
        periodic cell), the springs carried over to it, ``disp`` zeroed, the scaled masses (with mass
        scaling) refreshed."""
        self.pos[:] = self.boundary.wrap(self.pos)  # into the periodic cell (a no-op for walls)
        new = verlet_pairs(self.pos, self.radii, self.boundary, self.skin)
        if self.frictional:
            self.springs = carry_springs(self.pairs, self.springs, new, self.pos.shape[0])
        self.pairs = new
        self._list_walls()
        self.disp[:] = 0.0
        self.n_rebuilds += 1
        self._scale_inertia()

    def _list_walls(self) -> None:
        # The wall contacts within the skin at the list's positions: the wall's Verlet list, and the step
        # bound's wall rows while the disks have not moved (one wall rule call per rebuild, not three).
        self.wall_listed = self.boundary.wall_contacts(self.pos, self.radii, self.skin)
        self.listed_at = self.pos.copy()
        self.near_wall = near_wall(self.pos, self.radii, self.boundary, self.skin, self.wall_listed)

    def listed_wall(self) -> WallContacts | None:
        """The wall contacts within the skin found at the last rebuild (``boundary.wall_contacts(pos, radii,
        skin)``) while ``pos`` is still exactly where they were found; None once the disks have moved."""
        return self.wall_listed if np.array_equal(self.pos, self.listed_at) else None

    def list_state(self) -> tuple:
        """What a rebuild replaces (the pair list, the wall's list and its contacts, the rebuild count), for
        :meth:`restore_list` after an attempt that may rebuild (the Newton finish); arrays by reference:
        a rebuild makes new ones."""
        return self.pairs, self.near_wall, self.wall_listed, self.listed_at, self.n_rebuilds

    def restore_list(self, state: tuple) -> None:
        """Put back a :meth:`list_state` (the caller restores ``pos`` to where it was taken)."""
        self.pairs, self.near_wall, self.wall_listed, self.listed_at, self.n_rebuilds = state

    def maybe_rebuild(self, max_disp2: float) -> None:
        """Rebuild when the largest squared displacement since the last list exceeds (skin / 2)^2 (d_S^2)."""
        if max_disp2 > (0.5 * self.skin) ** 2:
            self.rebuild()

    # --- forces -------------------------------------------------------------------------------
    def forces(self):
        """Generalised force (N, dof) and :class:`~jamkit.kernels.KernelStats` at the current positions; updates
        springs (dq consumed)."""
        k = self.kernel
        if self.frictional:
            force, self.springs, self.wall_springs, stats = k.frictional_forces(
                self.pos, self.vel, self.dq, self.radii, self.masses, self.pairs, self.springs,
                self.wall_springs, self.params, self.near_wall)
        else:
            force, stats = k.frictionless_forces(
                self.pos, self.vel if self.use_vel else None, self.radii, self.masses, self.pairs, self.params,
                self.near_wall)
            return force, KernelStats._make(stats)
        self.dq[:] = 0.0  # the springs have absorbed this displacement (frictionless kernels ignore dq)
        return force, KernelStats._make(stats)

    def in_contact(self) -> np.ndarray:
        """Mask of disks touching another disk or the wall at the current positions."""
        i, j = self.pairs[:, 0], self.pairs[:, 1]
        d = self.boundary.displacement(self.pos[j] - self.pos[i])
        touch = np.einsum("ij,ij->i", d, d) < (self.radii[i] + self.radii[j]) ** 2
        mask = np.zeros(self.pos.shape[0], bool)
        mask[i[touch]] = True
        mask[j[touch]] = True
        mask[self.boundary.wall_contacts(self.pos, self.radii).index] = True
        return mask

    def kinetic_energy(self) -> float:
        """Kinetic energy sum m v^2 / 2 (+ I omega^2 / 2 with spins), units K_n d_S^2."""
        return 0.5 * float(np.sum(self.vel**2 / self.inv_mass))

    # --- back to an immutable packing ---------------------------------------------------------
    def to_packing(self, at_rest: bool = True) -> Packing:
        """The stepped state as a (validated) Packing. A state that validation refuses (a centre pushed
        through the wall, coincident or non-finite centres) came from the integration, not from the user:
        it is reported as the numerical failure it is."""
        try:
            return self._to_packing(at_rest)
        except InputError as exc:
            raise InstabilityError(
                f"the integration reached a state that is not a valid packing ({exc}) This is a numerical "
                "blow-up or a disk driven through the wall: lower the time step or the compression step."
            ) from None

    def _to_packing(self, at_rest: bool) -> Packing:
        p = self.packing
        pos = self.boundary.wrap(self.pos)
        vel = None if at_rest else self.vel[:, :2].copy()
        if not self.frictional:
            q = p.replace(positions=pos, velocities=vel)
        else:
            live = np.any(self.springs != 0.0, axis=1)
            spins = np.zeros(p.n) if at_rest else self.vel[:, 2] / self.radii
            q = p.replace(positions=pos, velocities=vel, spins=spins,
                          spring_pairs=self.pairs[live].copy(), spring_vectors=self.springs[live].copy(),
                          wall_springs=self.wall_springs.copy())
        return q if self.order is None else q.permuted(np.argsort(self.order))
