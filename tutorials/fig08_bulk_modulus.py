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
# # Fig. 8 — the reduced bulk modulus $K^*$
#
# The bulk modulus measures how much the pressure rises when the area shrinks,
# $K = -A^*\,dP/dA^* = \rho_V\,dP/d\rho_V$ (Eq. 15). In reduced units and with the excess density
# as the variable (Eq. 30):
#
# $$K^* = (\rho_{VC} + \Delta\rho_V)\,\frac{dP^*}{d\Delta\rho_V}.$$
#
# We compute it the same way for every curve, by finite differences of $P^*(\Delta\rho_V)$
# (`jamkit.measure.bulk_modulus`; for the DEM run it is the `k_star` column of `states.csv`):
#
# * **non-affine (DEM)**: from $P_a$ of the relaxed packings;
# * **affine**: from the Eq. 21 pressure of the affine states (see Fig. 7 for why not from $P_a$);
# * **Eqs. 29 + 30**: from the Eq. 29 curve with the measured $Z$ and fitted $K_U$;
# * **Eq. 28**: affine without new contacts, in closed form,
#   $K^*_{AZ} = \frac{1}{8\pi} Z_C\frac{\langle D^2\rangle}{\langle r^2\rangle}\sqrt{\rho_{VC}\rho_V}$
#   (`jamkit.formulas.k_star_az`).
#
# The paper finds that $K^*$ starts from a finite value $K^*_C \approx 0.3$ at jamming and rises
# steeply; the affine $K^*$ is much larger than the non-affine one close to jamming.

# %%
import matplotlib.pyplot as plt
import numpy as np
from _common import D2_R2, PAPER, Row, affine_runs, at, curve, fit_ku, mean_of, nonaffine_runs, report, save

from jamkit import formulas
from jamkit.measure import bulk_modulus

# %%
nonaffine = nonaffine_runs(0.0)
affine = affine_runs("affine")
rho_vc, z_c, k_u = mean_of(nonaffine, "rho_vc"), mean_of(nonaffine, "z_c"), fit_ku(nonaffine)


def k_affine(run):
    """K* of an affine run from its Eq. 21 pressure (Eq. 20's <D^2>/<r^2>)."""
    s = run.s
    return bulk_modulus(s["rho_v"], formulas.p_star_eq21(s["z"], s["rho_v"], s["u_mean"], s["u2_mean"], D2_R2))


def k_eq29(run):
    """Eq. 30 applied to the Eq. 29 pressure of a run (measured Z, fitted K_U)."""
    s = run.s
    p29 = formulas.p_star_eq29(s["z"], run.rho_vc, s["delta_rho_v"], k_u, D2_R2)
    return bulk_modulus(s["rho_v"], np.where(run.jammed, p29, 0.0))


# %%
x, k_dem = curve(nonaffine, "k_star")
_, k_29 = curve(nonaffine, k_eq29)
xa, k_aff = curve(affine, k_affine)
grid = np.linspace(0, xa.max(), 200)
k_28 = formulas.k_star_az(z_c, rho_vc, rho_vc + grid, D2_R2)

fig, ax = plt.subplots(figsize=(5.5, 4))
ax.plot(x, k_dem, "ko-", ms=4, mfc="none", lw=0.8, label="non-affine (DEM)")
ax.plot(xa, k_aff, "r^-", ms=4, lw=0.8, label="affine")
ax.plot(x, k_29, "bx", ms=5, label="Eqs. 29 + 30")
ax.plot(grid, k_28, "k--", lw=1.2, label="Eq. 28: affine, no new contacts")
ax.axhline(PAPER["k_star_c"], color="grey", ls=":", lw=0.8)
ax.set(xlabel=r"$\Delta\rho_V$", ylabel=r"$K^* = K/K_n$", ylim=(0, None))
ax.legend()
ax.set_title(r"Fig. 8: reduced bulk modulus, $\mu = 0$")
save(fig, "fig08_bulk_modulus.png")

# %% [markdown]
# ## The numbers
#
# $K^*_C$ is read at the first jammed state (with several seeds: the smallest $\Delta\rho_V$ all seeds
# share). It is a one-sided difference over the first step, so it is the modulus about one step
# $d\rho_V$ above jamming, not exactly at it.

# %%
k_28_paper_zc = formulas.k_star_az(PAPER["z_c"], rho_vc, rho_vc + grid, D2_R2)
rows = [Row("K*_C: K* at the first jammed state", [r.s["k_star"][r.jammed][0] for r in nonaffine],
            PAPER["k_star_c"], f"Delta rho_V = {x[0]:.4f}",
            cause="a one-sided difference over the first step above jamming, where P* bends most; "
                  "finite-difference noise (seed spread); finite size"),
        Row("K* at jamming, affine", float(k_aff[0])),
        Row("K* at jamming, Eq. 28", float(k_28[0])),
        Row("K* DEM at the densest state / K*_C", float(k_dem[-1] / k_dem[0]), None,
            f"Delta rho_V = {x[-1]:.3f}"),
        Row("Eq. 28 with the paper's Z_C / with ours", float(k_28_paper_zc[0] / k_28[0]))]
for d in (0.1, 0.3):
    rows += [Row(f"K* DEM at Delta rho_V = {d}", at(x, k_dem, d)),
             Row(f"  Eqs. 29+30 at {d}", at(x, k_29, d)),
             Row(f"  affine at {d}", at(xa, k_aff, d)),
             Row(f"  Eq. 28 at {d}", at(grid, k_28, d))]
report("Fig. 8", rows)

# %% [markdown]
# ## What to look for
#
# * $K^*$ does not vanish at jamming: it jumps to a finite $K^*_C$ and then rises severalfold
#   over the range (the row "K* DEM at the densest state / K*_C"). Finite differences of a measured
#   curve are noisy; more seeds (size `paper`) smooth them.
# * **Eqs. 29 + 30** follow the DEM curve: the rise of $K^*$ comes mostly from the growth of $Z$,
#   since $\langle U\rangle$ is linear.
# * **Eq. 28** is almost flat, because it keeps $Z = Z_C$: new contacts are what stiffens the packing.
# * **Affine** $K^*$ starts far above the non-affine one: right after jamming $\langle U\rangle$ grows
#   about twice as fast under affine compression (Fig. 4). Relaxation makes the packing softer.
#
# **Compared with the paper.** The first row prints our $K^*_C$ next to the paper's 0.3 (README's
# results table: every size); the shapes and the order of the four curves are the paper's. Eq. 28
# uses the $Z_C$ of our bisected jamming packing (Fig. 5), which is below the paper's 3.79; the row
# "Eq. 28 with the paper's Z_C / with ours" says how much higher Eq. 28 would be with 3.79.
