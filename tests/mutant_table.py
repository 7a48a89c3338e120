"""The planted defects of the mutation check (``python -m tests.mutants``): each mutant is a list of exact
text replacements, an *anchor* snippet of jamkit's sources and its defective version, applied to every
kernel where the defect applies. The runner and its rules are in tests/mutants.py."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Edit:
    """Replace ``old`` by ``new`` in ``path``; ``old`` must occur exactly ``count`` times."""

    path: str
    old: str
    new: str
    count: int = 1


@dataclass(frozen=True)
class Mutant:
    name: str
    defect: str
    edits: tuple[Edit, ...]


NP, NB = "jamkit/kernels/numpy_ref.py", "jamkit/kernels/numba_fast.py"

MUTANTS: tuple[Mutant, ...] = (
    Mutant("spring_rotation", "tangential springs are projected onto the new tangent instead of rotated onto it "
           "(they lose length as the contact turns; both kernels, pair and wall)", (
        Edit(NP, "    zs[turned] += np.copysign(np.sqrt(zeta[turned, 0] ** 2 + zeta[turned, 1] ** 2), zt[turned])\n",
             "    zs[turned] += zt[turned]\n"),
        Edit(NB, "        zs += math.copysign(math.sqrt(zx * zx + zy * zy), zt)\n", "        zs += zt\n"),
    )),
    Mutant("spring_rotation_sign", "a turned spring keeps its length but not its direction along the tangent "
           "(|z| instead of sign(z.t) |z|; both kernels, pair and wall)", (
        Edit(NP, "np.copysign(np.sqrt(zeta[turned, 0] ** 2 + zeta[turned, 1] ** 2), zt[turned])",
             "np.abs(np.sqrt(zeta[turned, 0] ** 2 + zeta[turned, 1] ** 2) + 0.0 * zt[turned])"),
        Edit(NB, "math.copysign(math.sqrt(zx * zx + zy * zy), zt)", "abs(math.sqrt(zx * zx + zy * zy) + 0.0 * zt)"),
    )),
    Mutant("coulomb_cap", "Coulomb cap at 1.5 mu K_n u instead of mu K_n u (both kernels, pair and wall)", (
        Edit(NP, "    limit = mu * fn_el\n", "    limit = 1.5 * mu * fn_el\n"),
        Edit(NB, "    limit = mu * fe\n", "    limit = 1.5 * mu * fe\n"),
    )),
    Mutant("coulomb_spring_reset", "a sliding contact's spring is not set back to the Coulomb cap (it keeps "
           "growing while the force is capped; both kernels, pair and wall)", (
        Edit(NP, "zs[slide] = (ft[slide] - gamma_t[slide] * vt[slide]) * (1.0 / ks if ks > 0 else 0.0)",
             "zs[slide] = zs[slide] + 0.0 * (1.0 / ks if ks > 0 else 0.0)"),
        Edit(NB, "        zs = (fts - gamma_t * vt) * inv_ks\n", "        zs = zs + 0.0 * inv_ks\n"),
    )),
    Mutant("lever_arm_pair", "disk-disk lever arm r instead of r - u/2 (both kernels)", (
        Edit(NP, "ai, aj = radii[i] - 0.5 * u, radii[j] - 0.5 * u", "ai, aj = radii[i] + 0.0 * u, radii[j] + 0.0 * u"),
        Edit(NB, "        ai = ri - 0.5 * u\n        aj = rj - 0.5 * u\n",
             "        ai = ri + 0.0 * u\n        aj = rj + 0.0 * u\n"),
    )),
    Mutant("lever_arm_wall", "disk-wall lever arm r instead of r - u/2 (both kernels)", (
        Edit(NP, "        a = radii[k] - 0.5 * uw\n", "        a = radii[k] + 0.0 * uw\n"),
        Edit(NB, "        a = w[_W_R + q] - 0.5 * u\n", "        a = w[_W_R + q] + 0.0 * u\n"),  # _wall_rows: all walls
    )),
    Mutant("wall_tangential_kinematics", "the disk's spin enters the wall slip with the wrong sign (both kernels)", (
        Edit(NP, "ddx, ddy = -(dq[k, 0] + rot * wtx), -(dq[k, 1] + rot * wty)",
             "ddx, ddy = -(dq[k, 0] - rot * wtx), -(dq[k, 1] - rot * wty)"),
        Edit(NB, "        ddx = -(w[_W_QX + q] + rot * wtx)\n        ddy = -(w[_W_QY + q] + rot * wty)\n",
             "        ddx = -(w[_W_QX + q] - rot * wtx)\n        ddy = -(w[_W_QY + q] - rot * wty)\n"),
    )),
    Mutant("segment_wall_corner", "a disk in a box's corner feels only one of its walls (both kernels)", (
        Edit(NP, "        np.subtract.at(force[:, 0], k, fw * wx)  # a disk in a corner is listed once per wall\n"
                 "        np.subtract.at(force[:, 1], k, fw * wy)\n",
             "        force[k, 0] -= fw * wx\n        force[k, 1] -= fw * wy\n"),
        Edit(NB, "            if s == nwall:\n",
             "            if s == nwall or not circle:\n"),  # the gather: the next disk after any slot
    )),
    Mutant("pair_rotation_sign", "the spins enter the disk-disk slip with the wrong sign (both kernels)", (
        Edit(NP, "    ddx = dq[j, 0] - dq[i, 0] - rot * tx\n", "    ddx = dq[j, 0] - dq[i, 0] + rot * tx\n"),
        Edit(NP, "    ddy = dq[j, 1] - dq[i, 1] - rot * ty\n", "    ddy = dq[j, 1] - dq[i, 1] + rot * ty\n"),
        Edit(NB, "        ddx = w[_G_QX + q] - rot * tx\n", "        ddx = w[_G_QX + q] + rot * tx\n"),
        Edit(NB, "        ddy = w[_G_QY + q] - rot * ty\n", "        ddy = w[_G_QY + q] + rot * ty\n"),
    )),
    Mutant("moment_of_inertia", "I = m r^2 instead of m r^2 / 2 in the integrators (shared by both kernels)", (
        Edit("jamkit/system.py", "([2.0 * inv_m] if self.frictional else [])",
             "([1.0 * inv_m] if self.frictional else [])"),
    )),
    Mutant("packing_inertia", "Packing.inertia = m r^2 instead of m r^2 / 2 (what the pymunk backend uses)", (
        Edit("jamkit/packing.py", "return 0.5 * self.masses * self.radii**2",
             "return 1.0 * self.masses * self.radii**2"),
    )),
    Mutant("p_star_units", "P* = P_a instead of P_a / K_n", (
        Edit("jamkit/measure.py", "        p_star = p_wall / p.law.kn\n", "        p_star = p_wall\n"),
    )),
    Mutant("rattler_rule", "frictionless rattlers: fewer than 2 contacts instead of fewer than d + 1 = 3", (
        Edit("jamkit/measure.py", "need = 2 if p.law.frictional else 3", "need = 2 if p.law.frictional else 2"),
    )),
    Mutant("union_area_clipping", "the union area is not clipped to the container", (
        Edit("jamkit/boundaries/circle.py", "        if d + r > R:  # part of circle i lies outside",
             "        if False:  # part of circle i lies outside"),
    )),
    Mutant("k_star_stencil", "K* (runs and theory-check) with second-order one-sided ends instead of first-order", (
        Edit("jamkit/measure.py", "return np.gradient(p_star, x, edge_order=1)",
             "return np.gradient(p_star, x, edge_order=2)"),
    )),
    Mutant("stress_tangential_sign", "the tangential contact force enters the stress tensor with the wrong sign", (
        Edit("jamkit/measure.py", "f_i = -c.fn[:, None] * c.normal + c.ft", "f_i = -c.fn[:, None] * c.normal - c.ft"),
    )),
    Mutant("pressure_sign", "P = +tr(T)/2 instead of -tr(T)/2 (Eq. 11)", (
        Edit("jamkit/measure.py", "return float(-0.5 * np.trace(T)) + 0.0", "return float(0.5 * np.trace(T)) + 0.0"),
    )),
    Mutant("kernel_minimum_image",
           "periodic separations wrapped with floor instead of the minimum image (both kernels)", (
        Edit(NP, "d = d - side * np.round(d / side)", "d = d - side * np.floor(d / side)"),
        Edit(NB, "dx -= side * np.round(dx / side)", "dx -= side * np.floor(dx / side)", count=2),
        Edit(NB, "dy -= side * np.round(dy / side)", "dy -= side * np.floor(dy / side)", count=2),
    )),
    Mutant("boundary_minimum_image", "PeriodicBox.displacement wraps with floor instead of the minimum image", (
        Edit("jamkit/boundaries/periodic.py", "return d - self.side * np.round(d / self.side)",
             "return d - self.side * np.floor(d / self.side)"),
    )),
    Mutant("eq21_inputs", "theory-check feeds <U>^2 where Eq. 21 needs <U^2>", (
        Edit("jamkit/theory_check.py",
             'formulas.p_star_eq21(z, rho, cols["u_mean"], cols["u2_mean"], cols["d2_over_r2"])',
             'formulas.p_star_eq21(z, rho, cols["u_mean"], cols["u_mean"] ** 2, cols["d2_over_r2"])'),
    )),
    Mutant("time_step_bound", "the stability check accepts dt up to 4 / omega_max instead of 2 / omega_max", (
        Edit("jamkit/stability.py", "return 2.0 / om if om > 0 else math.inf",
             "return 4.0 / om if om > 0 else math.inf"),
    )),
    Mutant("time_step_block_bound", "the per-disk block bound counts each pair row once, not twice (it can "
           "then fall below omega_max and pass an unstable step)", (
        Edit("jamkit/stability.py",
             "        return 2.0 * k * np.bincount(both, np.concatenate([values, sign * values]), n) / m\n",
             "        return 1.0 * k * np.bincount(both, np.concatenate([values, sign * values]), n) / m\n"),
        Edit("jamkit/stability.py", "        an[k] = 2.0 * kn / masses[k]\n", "        an[k] = 1.0 * kn / masses[k]\n"),
        Edit("jamkit/stability.py", "        bs[k] = 2.0 * ks / masses[k]\n", "        bs[k] = 1.0 * ks / masses[k]\n"),
    )),
    Mutant("gershgorin_one_side", "the block-Gershgorin row sums drop the off-diagonal term on the j side of "
           "each pair (the bound can then fall below omega_max on some numberings)", (
        Edit("jamkit/stability.py", "        as_j[j] += inv_m[j] + cross\n", "        as_j[j] += inv_m[j]\n"),
    )),
    Mutant("cell_stencil", "the cell list's half stencil skips the neighbour cell (gx + 1, gy - 1) (pairs are "
           "missed)", (
        Edit("jamkit/cells.py", "ranges[1, 0] = start[(gx + 1) * ny + max(gy - 1, 0)]",
             "ranges[1, 0] = start[(gx + 1) * ny + gy]"),
    )),
    Mutant("fire_loop_uphill", "the compiled FIRE loop keeps the velocities on an uphill step (the Python "
           "loop zeroes them)", (
        Edit(NB, "            vel[:] = 0.0\n", "            vel[:] = 1.0 * vel\n"),
    )),
    Mutant("chunk_cross_terms", "the two-chunk force kernels drop the x component of the forces that chunk 0 "
           "leaves for chunk 1's disks (the pairs that cross the split)", (
        Edit(NB, "            force[cross_j[q], col] += cross_f[q, col]\n",
             "            force[cross_j[q], col] += (col > 0) * cross_f[q, col]\n"),
    )),
    Mutant("near_wall_skin", "the wall's Verlet list keeps only the disks within 0.4 skin of a wall (a disk "
           "moves up to half a skin before a rebuild)", (
        Edit("jamkit/neighbors.py",
             "    index = (boundary.wall_contacts(pos, radii, skin) if contacts is None else contacts).index\n",
             "    index = (boundary.wall_contacts(pos, radii, 0.4 * skin) if contacts is None else contacts).index\n"),
    )),
    Mutant("listed_wall_skin", "a rebuild finds the wall contacts it shares with the wall's list and the step "
           "bounds within 0.4 skin (a disk moves up to half a skin before a rebuild)", (
        Edit("jamkit/system.py", "self.wall_listed = self.boundary.wall_contacts(self.pos, self.radii, self.skin)\n",
             "self.wall_listed = self.boundary.wall_contacts(self.pos, self.radii, 0.4 * self.skin)\n"),
    )),
    Mutant("listed_wall_stale", "the step bounds read the rebuild's wall contacts after the disks have moved "
           "(stale normals, disks that entered the skin missing)", (
        Edit("jamkit/system.py",
             "        return self.wall_listed if np.array_equal(self.pos, self.listed_at) else None\n",
             "        return self.wall_listed\n"),
    )),
    Mutant("reorder_spring_sign", "a spring whose pair swaps order under a renumbering keeps its zeta (it must "
           "flip: zeta is j's surface relative to i's)", (
        Edit("jamkit/packing.py", "vecs = np.where(swap[:, None], -self.spring_vectors, self.spring_vectors)",
             "vecs = np.where(swap[:, None], self.spring_vectors, self.spring_vectors)"),
    )),
    Mutant("predictor_guard", "a prediction is accepted even when it raises the elastic energy", (
        Edit("jamkit/predict.py", "        if energy < energy0:\n", "        if True:\n"),
    )),
    Mutant("soft_product_rule", "a disk-segment contact takes the smaller elasticity instead of pymunk's "
           "product e_a e_b (the teaching Space's soft contacts, both kernels: the pair damping comes from here)", (
        Edit("jamkit/soft/engine.py", "    sz = pair_damping(sc.e[di] * sc.se[ss])",
             "    sz = pair_damping(np.minimum(sc.e[di], sc.se[ss]))"),
        Edit("jamkit/soft/engine.py", "pair_damping(np.outer(sc.e, sc.se)) if s_count",
             "pair_damping(np.minimum.outer(sc.e, sc.se)) if s_count"),
    )),
    Mutant("soft_placed_contacts", "bodies placed into each other are thrown apart by the full spring (no "
           "push-out cap: the compiled path)", (
        Edit("jamkit/soft/engine.py",
             "            flagged = {key for key in now if key not in open_keys or key in placed}",
             "            flagged = set()"),
    )),
    Mutant("soft_dashpot_velocity", "the compiled soft contacts' dashpots see the half-step velocity (the "
           "reference's see it advanced by h/2)", (
        Edit("jamkit/soft/kernel.py", "            ve[i, 0] = v[i, 0] + 0.5 * h * (F[i, 0] * inv_m[i] + gx)\n",
             "            ve[i, 0] = v[i, 0]\n"),
    )),
    Mutant("soft_frequency_rule", "the contact frequency uses the largest overlap as a fraction of 0.1 instead of "
           "the smallest radius (softer contacts than the rule says)", (
        Edit("jamkit/soft/rule.py", "    return v_scene / (contact.max_overlap * r_min)",
             "    return v_scene / (contact.max_overlap * max(r_min, 10 * r_min))"),
    )),
    Mutant("floor_metric", "the Krylov floor's mass metric scales the operator but not the start's "
           "displacement (b = -A dx instead of -A M^1/2 dx: the floor of a space no method explores)", (
        Edit("jamkit/relax/floor.py", "b = -(A @ (np.sqrt(m) * dx))", "b = -(A @ dx)"),
    )),
    Mutant("floor_rotation", "the Krylov floor's Givens rotation skips the previous rotation of its column "
           "(the residuals no longer are the minimal ones)", (
        Edit("jamkit/relax/floor.py", "            if k >= 1:\n                c, s = rotations[k - 1]\n",
             "            if k >= 99999:\n                c, s = rotations[k - 1]\n"),
    )),
    Mutant("floor_target", "the Krylov floor's stopping target divides by the heaviest disk's mass instead of the "
           "lightest (a smaller target, a larger floor: it flatters the claim)", (
        Edit("jamkit/relax/floor.py", "math.sqrt(per_disk * n_live / float(m.min()))",
             "math.sqrt(per_disk * n_live / float(m.max()))"),
    )),
    Mutant("newton_look_ahead_always", "a due Newton attempt is made whatever FIRE's fall over the look-ahead "
           "says (attempts where FIRE is about to finish)", (
        Edit("jamkit/relax/fire.py", "        return math.isfinite(left) and left > self.steps\n",
             "        return left > -1.0\n"),
    )),
    Mutant("newton_look_ahead_rise", "a due Newton attempt is made where FIRE's force ratio rose over the "
           "look-ahead (the contact set still changing)", (
        Edit("jamkit/relax/fire.py", "        return math.isfinite(left) and left > self.steps\n",
             "        return left > self.steps\n"),
    )),
    Mutant("newton_failed_forces", "after a failed Newton attempt FIRE carries on with the forces the attempt "
           "recomputed (they differ in the last bits from the chunked segment's)", (
        Edit("jamkit/relax/fire.py", "            ctl.entry = L.ENTRY_AFTER_KICK\n            ctl.stable, ctl.settle_k",
             "            force, stats = finish.force, finish.stats\n            ctl.entry = L.ENTRY_AFTER_KICK\n"
             "            ctl.stable, ctl.settle_k"),
    )),
    Mutant("floor_distance1_colouring", "the sticking stiffness moves disks that share a neighbour at once (a "
           "colouring that only separates neighbours): their columns mix", (
        Edit("jamkit/relax/floor.py", "    reach = (adj @ adj).tocsr()\n", "    reach = adj.tocsr()\n"),
    )),
    Mutant("floor_coulomb_cap", "the sticking stiffness keeps the Coulomb cap: a contact at its cap slides in "
           "one half of the difference", (
        Edit("jamkit/relax/floor.py", "    params[P_MU] = params[P_MUW] = _NO_SLIP\n",
             "    params[P_MU] = params[P_MU] + 0.0 * _NO_SLIP * params[P_MUW]\n"),
    )),
    Mutant("floor_symmetric_recurrence", "the frictional floor takes MINRES's three-term recurrence for the "
           "non-symmetric sticking stiffness", (
        Edit("jamkit/relax/floor.py", "symmetric=not frictional)", "symmetric=True or frictional)"),
    )),
)
