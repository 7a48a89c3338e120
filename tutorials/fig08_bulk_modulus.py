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

from jamkit import formulas
from jamkit.measure import bulk_modulus

from _common import (D2_R2, PAPER, affine_runs, at, curve, fit_ku, mean_of, nonaffine_runs, report,
                     save)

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
rows = [("K*_C: K* at the first jammed state", float(k_dem[0]), PAPER["k_star_c"], f"Delta rho_V = {x[0]:.4f}"),
        ("K* at jamming, affine", float(k_aff[0]), None),
        ("K* at jamming, Eq. 28", float(k_28[0]), None)]
for d in (0.1, 0.3):
    rows += [(f"K* DEM at Delta rho_V = {d}", at(x, k_dem, d), None),
             (f"  Eqs. 29+30 at {d}", at(x, k_29, d), None),
             (f"  affine at {d}", at(xa, k_aff, d), None),
             (f"  Eq. 28 at {d}", at(grid, k_28, d), None)]
report("Fig. 8", rows)

# %% [markdown]
# ## What to look for
#
# * $K^*$ does not vanish at jamming: it jumps to a finite $K^*_C$ and then rises about threefold
#   over the range. Finite differences of a measured curve are noisy; more seeds (size `paper`)
#   smooth them.
# * **Eqs. 29 + 30** follow the DEM curve: the rise of $K^*$ comes mostly from the growth of $Z$,
#   since $\langle U\rangle$ is linear.
# * **Eq. 28** is almost flat, because it keeps $Z = Z_C$: new contacts are what stiffens the packing.
# * **Affine** $K^*$ starts far above the non-affine one: right after jamming $\langle U\rangle$ grows
#   about twice as fast under affine compression (Fig. 4). Relaxation makes the packing softer.
#
# **Compared with the paper.** Our $K^*_C$ is 0.29 (120 disks), 0.33 (500) and 0.28 (2000), against
# the paper's 0.3; the shapes and the order of the four curves are the paper's. Eq. 28 uses the $Z_C$
# of our bisected jamming packing (3.57 for 500 disks, Fig. 5); with the paper's 3.79 it would be 6 %
# higher.
