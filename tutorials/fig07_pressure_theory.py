# ---
# jupyter:
#   jupytext:
#     text_representation:
#       extension: .py
#       format_name: percent
#       format_version: '1.3'
#   kernelspec:
#     display_name: Python 3
#     language: python
#     name: python3
# ---

# %% [markdown]
# # Fig. 7 — the reduced pressure $P^*$: simulation against theory
#
# Four curves of $P^*(\Delta\rho_V)$ for frictionless disks:
#
# * **Non-affine (DEM)**: $P_a/K_n$, the wall force per length (Eq. 9) of the relaxed packings.
# * **Eq. 29**: Eq. 21 with $\langle U\rangle = K_U\Delta\rho_V$ and $\langle U^2\rangle\approx\langle U\rangle^2$,
#   $$P^* \approx \frac{1}{4\pi}\frac{\langle D^2\rangle}{\langle r^2\rangle} K_U(1 - K_U\Delta\rho_V)
#     (\rho_{VC}+\Delta\rho_V)\, Z\,\Delta\rho_V,$$
#   fed with the **measured** $Z(\Delta\rho_V)$ (Fig. 5), our fitted $K_U$ (Fig. 4) and
#   $\langle D^2\rangle/\langle r^2\rangle = 3.95$ (Eq. 20) — `jamkit.formulas.p_star_eq29`.
# * **Affine compression**: the paper evaluates its pressure with Eq. 21 from the measured $Z_A$,
#   $\langle U\rangle_A$ and $\langle U^2\rangle_A$ of the affinely compressed packings
#   (`jamkit.formulas.p_star_eq21`). Why not the wall force? An affinely compressed packing is
#   *not* in mechanical equilibrium, so the wall force need not balance the stress inside: the run's
#   `p_star` column ($P_a$) differs from the pressure inside (the last row of each block of the table
#   prints $P_a$ over Eq. 21's pressure). We print both.
# * **Eq. 27**: affine compression without new contacts, $Z = Z_C$ and Eq. 26 for every overlap,
#   $P^*_{AZ} = \frac{1}{4\pi} Z_C \frac{\langle D^2\rangle}{\langle r^2\rangle}\sqrt{\rho_{VC}}
#   (\sqrt{\rho_V} - \sqrt{\rho_{VC}})$ — `jamkit.formulas.p_star_az`.
#
# Eq. 29 comes from the stress-tensor pressure $P_b$ (Eqs. 10–12), the DEM curve from the wall
# force $P_a$; their agreement is the paper's evidence that the two are equivalent at equilibrium.

# %%
import matplotlib.pyplot as plt
import numpy as np
from _common import D2_R2, PAPER, affine_runs, at, curve, fit_ku, mean_of, nonaffine_runs, report, save

from jamkit import formulas

# %%
nonaffine = nonaffine_runs(0.0)
affine = affine_runs("affine")
fixed = affine_runs("affine-fixed")
rho_vc, z_c, k_u = mean_of(nonaffine, "rho_vc"), mean_of(nonaffine, "z_c"), fit_ku(nonaffine)


def eq21(run):
    """Eq. 21 on a run's measured Z, <U>, <U^2>, with Eq. 20's <D^2>/<r^2> (as the paper)."""
    s = run.s
    return formulas.p_star_eq21(s["z"], s["rho_v"], s["u_mean"], s["u2_mean"], D2_R2)


def eq29(run):
    """Eq. 29 with the run's measured Z and the fitted K_U."""
    s = run.s
    return formulas.p_star_eq29(s["z"], run.rho_vc, s["delta_rho_v"], k_u, D2_R2)


# %%
x, p_dem = curve(nonaffine, "p_star")
_, p_29 = curve(nonaffine, eq29)
xa, p_aff = curve(affine, eq21)
xf, p_fixed = curve(fixed, eq21)
grid = np.linspace(0, xa.max(), 200)
p_27 = formulas.p_star_az(z_c, rho_vc, rho_vc + grid, D2_R2)

fig, ax = plt.subplots(figsize=(5.5, 4))
ax.plot(x, p_dem, "ko", ms=4, mfc="none", label=r"non-affine (DEM), $P_a$")
ax.plot(xa, p_aff, "r^", ms=4, label="affine (Eq. 21 on affine states)")
ax.plot(x, p_29, "bx", ms=5, label=rf"Eq. 29, measured $Z$, $K_U = {k_u:.3f}$")
ax.plot(grid, p_27, "k--", lw=1.2, label="Eq. 27: affine, no new contacts")
ax.plot(xf, p_fixed, ".", color="grey", ms=3, label="affine, no new contacts (simulated)")
ax.set(xlabel=r"$\Delta\rho_V$", ylabel=r"$P^*$")
ax.legend()
ax.set_title(r"Fig. 7: reduced pressure, $\mu = 0$")
save(fig, "fig07_pressure_theory.png")

# %% [markdown]
# ## The numbers
#
# Where does the gap between Eq. 29 and the DEM curve come from? Eq. 29 replaces three measured
# things by approximations, and we print each ratio: $P_b/P_a$ (Eq. 29 is built on $P_b$, which
# leaves out the wall contacts), $K_U\Delta\rho_V/\langle U\rangle$ (the straight-line fit) and
# $3.95/\langle D^2\rangle/\langle r^2\rangle_{measured}$ (Eq. 20). Their product is close to the
# Eq. 29 / DEM ratio.

# %%
_, p_branch = curve(nonaffine, "p_stress_branch")
_, u_dem = curve(nonaffine, "u_mean")
_, d2_dem = curve(nonaffine, "d2_over_r2")
_, p_aff_wall = curve(affine, "p_star")
rows = [("K_U (fit, used in Eq. 29)", k_u, PAPER["k_u"]),
        ("<D^2>/<r^2> (Eq. 20)", D2_R2, PAPER["d2_over_r2"])]
for d in (0.1, 0.3):
    dem = at(x, p_dem, d)
    rows += [(f"P* DEM at Delta rho_V = {d}", dem, None),
             ("  Eq. 29 / DEM", at(x, p_29, d) / dem, 1.0),
             ("  affine (Eq. 21) / DEM", at(xa, p_aff, d) / dem, None, "paper: 'very small' difference"),
             ("  Eq. 27 / DEM", at(grid, p_27, d) / dem, None),
             ("  P_b (branch) / P_a", at(x, p_branch, d) / dem, 1.0),
             ("  K_U Delta rho_V / <U>", k_u * d / at(x, u_dem, d), 1.0),
             ("  3.95 / measured <D^2>/<r^2>", D2_R2 / at(x, d2_dem, d), 1.0),
             ("  product of the three", at(x, p_branch, d) / dem * k_u * d / at(x, u_dem, d)
              * D2_R2 / at(x, d2_dem, d), None, "compare Eq. 29 / DEM"),
             ("  affine: wall P_a / Eq. 21", at(xa, p_aff_wall, d) / at(xa, p_aff, d), None,
              "no force balance in an affine state")]
report("Fig. 7", rows)

# %% [markdown]
# ## What to look for
#
# * **Eq. 29 follows the DEM curve** over the whole range, including the curvature near jamming,
#   which comes from $Z(\Delta\rho_V)$: the theory is only as good as the measured $Z$ it is given.
# * It lies somewhat low (the "Eq. 29 / DEM" rows at $\Delta\rho_V = 0.1$ and 0.3), and the printed
#   ratios say why: $P_b$ misses the wall's share of the stress ("P_b / P_a", a boundary share that
#   shrinks as the container grows), the straight line $K_U\Delta\rho_V$ is below the measured
#   $\langle U\rangle$ at small $\Delta\rho_V$ ("K_U Delta rho_V / <U>"), and Eq. 20's value is
#   below the measured $\langle D^2\rangle/\langle r^2\rangle$ (Fig. 3). The "product of the three"
#   row multiplies them, next to "Eq. 29 / DEM".
# * **Eq. 27 falls behind** as $\Delta\rho_V$ grows (its ratio to the DEM curve drops from the row
#   at 0.1 to the row at 0.3):
#   with $Z$ frozen at $Z_C$ the pressure grows only through the overlaps. The simulated "no new
#   contacts" protocol lies on it.
# * The **affine** curve is close to the DEM one: affine compression makes larger overlaps (Fig. 4)
#   on fewer contacts (Fig. 5), and the two effects nearly cancel in $Z\langle U\rangle$.
#
# **Compared with the paper.** The same picture: Eq. 29 "gives precise prediction" (ours is a few to
# ten per cent low, shrinking with $\Delta\rho_V$: the "Eq. 29 / DEM" rows at the size you ran), the
# affine pressure is close to the non-affine one ("affine (Eq. 21) / DEM"), and Eq. 27 departs at
# large $\Delta\rho_V$. Run `JAMKIT_TUTORIAL_SIZE=paper` for the paper's size.
