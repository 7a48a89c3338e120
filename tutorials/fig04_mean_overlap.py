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
# # Fig. 4 — the average reduced overlap $\langle U\rangle$: non-affine versus affine compression
#
# $\langle U\rangle$ is the key input of the pressure formula (Eq. 21). Fig. 4 compares three ways
# of compressing the frictionless packing beyond its jamming point $\rho_{VC}$:
#
# 1. **Non-affine** (the DEM simulation): shrink the wall, let the disks relax. Disks rearrange,
#    and the paper finds a straight line, $\langle U\rangle = K_U\,\Delta\rho_V$ with
#    $K_U \approx 0.345$.
# 2. **Affine**: start from the jamming packing and scale all positions with the wall,
#    $\mathbf x \to \lambda \mathbf x$, without relaxation. New contacts form where disks happen
#    to come close.
# 3. **Affine without new contacts**: the same, but only the contacts present at jamming count.
#    Every overlap then follows Eq. 26,
#    $$\langle U\rangle = 1 - \sqrt{\rho_{VC}/\rho_V} = 1 - \sqrt{\rho_{VC}/(\rho_{VC}+\Delta\rho_V)},$$
#    (`jamkit.formulas.affine_fixed_reduced_overlap`). We draw the formula and, as a check, the
#    simulated protocol (`protocol="affine-fixed"`).
#
# The affine runs start from each seed's jamming packing, `rundir/packings/jamming.npz`.

# %%
import matplotlib.pyplot as plt
import numpy as np
from _common import PAPER, Row, affine_runs, curve, fit_ku, mean_of, nonaffine_runs, per_seed, report, save

from jamkit import formulas

# %%
nonaffine = nonaffine_runs(0.0)
affine = affine_runs("affine")
fixed = affine_runs("affine-fixed")
rho_vc = mean_of(nonaffine, "rho_vc")
k_u = fit_ku(nonaffine)

# %%
fig, ax = plt.subplots(figsize=(5.5, 4))
x, u = curve(nonaffine, "u_mean")
ax.plot(x, u, "ko", ms=4, mfc="none", label="non-affine (DEM)")
ax.plot(x, k_u * x, "k-", lw=1.2, label=rf"fit $K_U\Delta\rho_V$, $K_U = {k_u:.3f}$")
xa, ua = curve(affine, "u_mean")
ax.plot(xa, ua, "b*", ms=5, label="affine")
xf, uf = curve(fixed, "u_mean")
ax.plot(xf, uf, ".", color="tab:cyan", ms=3, label="affine, no new contacts (simulated)")
grid = np.linspace(0, xa.max(), 200)
ax.plot(grid, formulas.affine_fixed_reduced_overlap(rho_vc, rho_vc + grid), "b:", lw=1.5,
        label="Eq. 26: affine, no new contacts")
ax.set(xlabel=r"$\Delta\rho_V$", ylabel=r"$\langle U\rangle$")
ax.legend()
ax.set_title(r"Fig. 4: $\langle U\rangle$ versus $\Delta\rho_V$, $\mu = 0$")
save(fig, "fig04_mean_overlap.png")

# %% [markdown]
# ## The numbers
#
# Besides $K_U$ over the whole range we fit the *initial* slope, over $\Delta\rho_V \le 0.05$, of each
# curve: this slope is what makes the bulk modulus at jamming differ between the protocols (Fig. 8).

# %%
eq26 = formulas.affine_fixed_reduced_overlap(rho_vc, rho_vc + grid)
near = grid <= 0.05


def initial_slope(rs):
    return fit_ku(rs, max_delta=0.05)


slope_na, slope_aff = per_seed(nonaffine, initial_slope), per_seed(affine, initial_slope)
report("Fig. 4", [
    Row("K_U (non-affine, whole range)", per_seed(nonaffine, fit_ku), PAPER["k_u"],
        cause="finite size: the disks next to the wall are compressed differently; K_U grows with N"),
    Row("initial slope, non-affine", slope_na),
    Row("initial slope, affine", slope_aff),
    Row("initial slope, affine / non-affine", [a / b for a, b in zip(slope_aff, slope_na)]),
    Row("initial slope, Eq. 26", float(np.dot(grid[near], eq26[near]) / np.dot(grid[near], grid[near]))),
    Row("max |simulated - Eq. 26|, no new contacts",
        float(np.max(np.abs(uf - formulas.affine_fixed_reduced_overlap(rho_vc, rho_vc + xf))))),
])

# %% [markdown]
# ## What to look for
#
# * The DEM points lie on a straight line through the origin: the fit $K_U\Delta\rho_V$ describes
#   them over the whole range.
# * Both affine curves lie **above** the non-affine one: without relaxation the overlaps grow
#   faster. Relaxation lets the packing find a lower-energy arrangement, with smaller overlaps
#   spread over more contacts (Fig. 5). Near jamming the affine slope is well above the
#   non-affine one (the row "initial slope, affine / non-affine").
# * The simulated "no new contacts" protocol sits on Eq. 26 (up to the tiny overlaps already present
#   at the jamming packing); letting new contacts form ('affine') lowers $\langle U\rangle$ only a
#   little, because the new contacts start with zero overlap.
#
# **Compared with the paper.** The row "K_U (non-affine, whole range)" prints our $K_U$ next to the
# paper's 0.345 (README's results table: every size). It grows with $N$, as the disks next to the
# wall, which are compressed differently, weigh less. The DEM points bend slightly: the row "initial
# slope, non-affine" is above the global fit.
