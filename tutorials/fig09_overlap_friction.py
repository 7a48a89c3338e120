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
# # Fig. 9 — the average reduced overlap with friction
#
# Now the contacts also carry a tangential force: a spring $K_s = 0.5K_n$ on the accumulated
# tangential displacement, capped by Coulomb's law at $\mu f_n$ (Eq. 4). We repeat the non-affine
# compression for several friction coefficients $\mu$, starting each run at $\rho_V = 0.62$ because
# frictional packings jam well below 0.8.
#
# Each run is plotted against its own excess density $\Delta\rho_V = \rho_V - \rho_{VC}(\mu)$.
# The paper finds that $\langle U\rangle(\Delta\rho_V,\mu)$ hardly depends on $\mu$, so that the
# frictionless fit $\langle U\rangle \approx K_U\Delta\rho_V$ with $K_U = 0.345$ can be used for every
# $\mu$ — the assumption behind Eq. 31 (Fig. 11).

# %%
import matplotlib.pyplot as plt
import numpy as np

from _common import PAPER, at, curve, fit_ku, friction_runs, mean_of, mu_colours, report, save

# %%
runs = friction_runs()
colours = mu_colours(runs)

# %%
fig, ax = plt.subplots(figsize=(5.5, 4))
for mu, rs in runs.items():
    x, u = curve(rs, "u_mean")
    ax.plot(x, u, "o-", ms=3, lw=0.8, color=colours[mu], label=rf"$\mu = {mu:g}$")
grid = np.linspace(0, max(curve(rs, "u_mean")[0].max() for rs in runs.values()), 50)
ax.plot(grid, PAPER["k_u"] * grid, "k--", lw=1, label=r"$0.345\,\Delta\rho_V$ (paper's $K_U$)")
ax.set(xlabel=r"$\Delta\rho_V$", ylabel=r"$\langle U\rangle$")
ax.legend()
ax.set_title(r"Fig. 9: $\langle U\rangle$ for several $\mu$")
save(fig, "fig09_overlap_friction.png")

# %% [markdown]
# ## The numbers

# %%
rows = []
for mu, rs in runs.items():
    x, u = curve(rs, "u_mean")
    rows += [(f"mu = {mu:g}: rho_VC", mean_of(rs, "rho_vc"), PAPER["rho_vc_0"] if mu == 0 else
              (PAPER["rho_vc_10"] if mu == 10 else None)),
             ("          K_U", fit_ku(rs), PAPER["k_u"] if mu == 0 else None),
             ("          <U> at Delta rho_V = 0.2", at(x, u, 0.2), None)]
report("Fig. 9", rows)

# %% [markdown]
# ## What to look for
#
# * The curves for different $\mu$ nearly coincide: at the same *excess* density the disks overlap
#   about equally, whatever the friction. (At the same $\rho_V$ they do not, because $\rho_{VC}$
#   moves with $\mu$: Fig. 2.)
# * The differences that remain are largest far from jamming and for large $\mu$; this is where the
#   paper's Eq. 31 departs from the DEM pressure (Fig. 11).
# * $\rho_{VC}$ falls quickly between $\mu = 0$ and $\mu \approx 0.5$ and then saturates: once
#   friction can hold every contact, more friction changes nothing.
#
# **Compared with the paper.** The paper finds that $\langle U\rangle$ "changes by a very small amount"
# with $\mu$. So do we: the fitted $K_U$ stays between 0.32 and 0.34 for 500 disks and between 0.34
# and 0.35 for 2000, for every $\mu$ from 0 to 10.
