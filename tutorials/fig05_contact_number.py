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
from _common import PAPER, Row, affine_runs, at, curve, mean_of, nonaffine_runs, per_seed, pooled, report, save

# %%
nonaffine = nonaffine_runs(0.0)
affine = affine_runs("affine")
z_c = mean_of(nonaffine, "z_c")

# %% [markdown]
# The fit: with $g = 1 + \sqrt{\Delta\rho_V}$ the model is $Z = Z_C\, g$, and least squares gives
# $Z_C = \sum Z g / \sum g^2$.

# %%
def fit_z_c(rs):
    dx, z_all = pooled(rs, "z")
    g = 1 + np.sqrt(dx[dx < 0.26])
    return float(np.dot(z_all[dx < 0.26], g) / np.dot(g, g))


z_c_fit = fit_z_c(nonaffine)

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
STEEP = ("Z is steep at jamming: Z_C depends on how close to rho_VC it is read (compare the rows); "
         "wall contacts are not counted; finite size")
report("Fig. 5", [
    Row("Z_C at the jamming packing (with rattlers)", [r.z_c for r in nonaffine], PAPER["z_c"], cause=STEEP),
    Row("Z_C without rattlers", [r.jamming["z_c_no_rattlers"] for r in nonaffine], None,
        "isostatic value: 4 (minus wall and finite-N effects)"),
    Row("Z_C fitted, Delta rho_V < 0.26", per_seed(nonaffine, fit_z_c), PAPER["z_c"], cause=STEEP),
    Row("Z at the first jammed state", [r.s["z"][r.jammed][0] for r in nonaffine], PAPER["z_c"],
        f"Delta rho_V = {x[0]:.4f}", cause=STEEP),
    Row("Z at Delta rho_V = 0.2, non-affine", per_seed(nonaffine, lambda rs: at(*curve(rs, "z"), 0.2))),
    Row("Z at Delta rho_V = 0.2, affine", per_seed(affine, lambda rs: at(*curve(rs, "z"), 0.2))),
    Row("Z at the densest state", [r.s["z"][-1] for r in nonaffine], None,
        f"Delta rho_V = {x[-1]:.3f}; Z_S = 6"),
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
# **Compared with the paper.** The first jammed state, one step $d\rho_V$ above jamming (the row
# "Z at the first jammed state"), is close to the paper's $Z_C \approx 3.79$. The bisected jamming
# packing, within $10^{-4}$ of $\rho_{VC}$, has a clearly lower $Z$ (the row "Z_C at the jamming
# packing"; without rattlers it is closer to the isostatic 4 minus the wall's share), and the
# square-root fit ("Z_C fitted") lies between them: $Z$ is so steep at jamming that "$Z_C$" depends
# on how close to $\rho_{VC}$ one looks. The bisected and the fitted $Z_C$ rise towards the paper's
# value as $N$ grows (README's results table). $Z$ at the densest state (last row) is below the saturation value 6.
