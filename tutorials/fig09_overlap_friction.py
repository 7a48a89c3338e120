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
from _common import PAPER, Row, at, curve, fit_ku, friction_runs, mu_colours, per_seed, report, save

# %%
runs = friction_runs()
colours = mu_colours(runs)

# %%
fig, ax = plt.subplots(figsize=(5.5, 4))
for mu, rs in runs.items():
    x, u = curve(rs, "u_mean")
    ax.plot(x, u, "o-", ms=3, lw=0.8, color=colours[mu], label=rf"$\mu = {mu:g}$")
grid = np.linspace(0, max(curve(rs, "u_mean")[0].max() for rs in runs.values()), 50)
ax.plot(grid, PAPER["k_u"] * grid, "k--", lw=1, label=rf"${PAPER['k_u']}\,\Delta\rho_V$ (paper's $K_U$)")
ax.set(xlabel=r"$\Delta\rho_V$", ylabel=r"$\langle U\rangle$")
ax.legend()
ax.set_title(r"Fig. 9: $\langle U\rangle$ for several $\mu$")
save(fig, "fig09_overlap_friction.png")

# %% [markdown]
# ## The numbers

# %%
WALL = ("finite size: the container wall leaves gaps next to it and its weight falls with N; with "
        "friction, jamming also depends on the compression path")
paper_rho_vc = {0.0: PAPER["rho_vc_0"], 10.0: PAPER["rho_vc_10"]}
rows, k_u = [], {}
for mu, rs in runs.items():
    k_u[mu] = per_seed(rs, fit_ku)
    rows += [Row(f"mu = {mu:g}: rho_VC", [r.rho_vc for r in rs], paper_rho_vc.get(mu),
                 cause=WALL if mu in paper_rho_vc else ""),
             Row(f"mu = {mu:g}: K_U", k_u[mu], PAPER["k_u"] if mu == 0 else None,
                 cause="finite size: the disks next to the wall are compressed differently" if mu == 0 else ""),
             Row(f"mu = {mu:g}: <U> at Delta rho_V = 0.2", per_seed(rs, lambda r1: at(*curve(r1, "u_mean"), 0.2)))]
means = [float(np.mean(v)) for v in k_u.values()]
rows.append(Row("K_U: largest / smallest over mu", max(means) / min(means), None,
                "1 = no change with mu"))
report("Fig. 9", rows)

# %% [markdown]
# ## What to look for
#
# * The curves for different $\mu$ nearly coincide: at the same *excess* density the disks overlap
#   about equally, whatever the friction. (At the same $\rho_V$ they do not, because $\rho_{VC}$
#   moves with $\mu$: Fig. 2.)
# * The differences that remain are largest far from jamming and for large $\mu$; this is where the
#   paper's Eq. 31 departs from the DEM pressure (Fig. 11).
# * $\rho_{VC}$ falls quickly between $\mu = 0$ and $\mu \approx 0.5$ and then saturates (the rows
#   "rho_VC" of the table): once friction can hold every contact, more friction changes nothing.
#
# **Compared with the paper.** The paper finds that $\langle U\rangle$ "changes by a very small amount"
# with $\mu$. So do we: the fitted $K_U$ rows differ little between $\mu = 0$ and 10; the last row
# prints the largest over the smallest.
