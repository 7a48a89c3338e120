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
# # Fig. 5 — the contact number $Z$ above jamming
#
# $Z = 2N_C/N$ (Eq. 7) counts the disk–disk contacts per disk, **rattlers included** (the paper's
# choice: it keeps Z consistent with the contact density of Eq. 8 used in Eq. 21). At the jamming
# point $Z = Z_C$; the paper finds $Z_C \approx 3.79$.
#
# Near jamming $Z$ grows like a square root of the excess density, the scaling law known from
# frictionless spheres:
#
# $$Z = Z_C + Z_C\sqrt{\Delta\rho_V},$$
#
# which the paper finds good for $\Delta\rho_V < 0.26$. Far from jamming $Z$ bends over towards
# a saturation value $Z_S = 6$ (a triangular lattice). Affine compression from the jamming packing
# creates fewer contacts than the non-affine one.
#
# We fit $Z_C$ in the formula above to our data with $\Delta\rho_V < 0.26$ (one free parameter,
# least squares) and compare it with the $Z$ of the bisected jamming packing (`run.json`).

# %%
import matplotlib.pyplot as plt
import numpy as np

from _common import PAPER, affine_runs, at, curve, mean_of, nonaffine_runs, pooled, report, save

# %%
nonaffine = nonaffine_runs(0.0)
affine = affine_runs("affine")
z_c = mean_of(nonaffine, "z_c")
z_c_norat = float(np.mean([r.jamming["z_c_no_rattlers"] for r in nonaffine]))

# %% [markdown]
# The fit: with $g = 1 + \sqrt{\Delta\rho_V}$ the model is $Z = Z_C\, g$, and least squares gives
# $Z_C = \sum Z g / \sum g^2$.

# %%
dx, z_all = pooled(nonaffine, "z")
g = 1 + np.sqrt(dx[dx < 0.26])
z_c_fit = float(np.dot(z_all[dx < 0.26], g) / np.dot(g, g))

# %%
fig, ax = plt.subplots(figsize=(5.5, 4))
x, z = curve(nonaffine, "z")
ax.plot(x, z, "ko", ms=4, mfc="none", label="non-affine (DEM)")
xa, za = curve(affine, "z")
ax.plot(xa, za, "b*", ms=5, label="affine")
grid = np.linspace(0, x.max(), 200)
ax.plot(grid, z_c_fit * (1 + np.sqrt(grid)), "k--", lw=1.2,
        label=rf"$Z_C + Z_C\sqrt{{\Delta\rho_V}}$, $Z_C = {z_c_fit:.2f}$")
ax.axvline(0.26, color="grey", ls=":", lw=0.8)
ax.axhline(6.0, color="grey", ls="-.", lw=0.8)
ax.set(xlabel=r"$\Delta\rho_V$", ylabel=r"$Z$ (rattlers included)")
ax.legend(loc="lower right")
ax.set_title(r"Fig. 5: contact number, $\mu = 0$")
save(fig, "fig05_contact_number.png")

# %% [markdown]
# ## The numbers

# %%
report("Fig. 5", [
    ("Z_C at the jamming packing (with rattlers)", z_c, PAPER["z_c"]),
    ("Z_C without rattlers", z_c_norat, None, "isostatic value: 4 (minus wall and finite-N effects)"),
    ("Z_C fitted, Delta rho_V < 0.26", z_c_fit, PAPER["z_c"]),
    ("Z at the first jammed state", float(z[0]), None, f"Delta rho_V = {x[0]:.4f}"),
    ("Z at Delta rho_V = 0.2, non-affine", at(x, z, 0.2), None),
    ("Z at Delta rho_V = 0.2, affine", at(xa, za, 0.2), None),
    ("Z at the densest state", float(z[-1]), None, f"Delta rho_V = {x[-1]:.3f}; Z_S = 6"),
])

# %% [markdown]
# ## What to look for
#
# * A jump-like rise right after jamming, then a slower growth: the square-root law follows the
#   DEM points up to about $\Delta\rho_V \approx 0.26$ and overshoots beyond it.
# * The affine curve lies well below the non-affine one: relaxation does not only reduce the
#   overlaps (Fig. 4), it closes gaps and creates contacts.
# * Z at jamming depends on how close to $\rho_{VC}$ it is measured: a few rattlers per hundred
#   disks join the network within $\Delta\rho_V \sim 10^{-3}$, raising $Z$ quickly.
#
# **Compared with the paper.** With 500 disks (`small`) the first jammed state, $\Delta\rho_V \approx
# 0.005$ above jamming, has $Z = 3.83$, close to the paper's $Z_C \approx 3.79$. The bisected jamming
# packing, within $10^{-4}$ of $\rho_{VC}$, has only $Z \approx 3.57$ (3.74 without rattlers: the
# isostatic 4 minus the wall's share), and the square-root fit gives $Z_C \approx 3.61$: $Z$ is so
# steep at jamming that "$Z_C$" depends on how close to $\rho_{VC}$ one looks. With 2000 disks
# (`paper`) the three values are 3.82, 3.70 and 3.75. $Z$ reaches 5.7 (500 disks) to 5.8 (2000)
# at $\Delta\rho_V \approx 0.47$.
