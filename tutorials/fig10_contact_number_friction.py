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
# # Fig. 10 — the contact number with friction
#
# A frictionless disk needs three contacts to be held in place; with friction two can do, since
# tangential forces balance the torque. Frictional packings therefore jam with fewer contacts: the
# isostatic count drops from $Z = 4$ (frictionless, $2d$) towards $Z = 3$ ($d + 1$) for large $\mu$.
#
# Fig. 10 shows $Z$ (rattlers included, Eq. 7) against $\Delta\rho_V$ for several $\mu$. The paper
# finds a clear decrease of $Z$ with $\mu$ at fixed $\Delta\rho_V$ — and since the overlaps hardly
# depend on $\mu$ (Fig. 9), Eq. 21 predicts that the pressure decreases with $\mu$ through $Z$ alone.

# %%
import matplotlib.pyplot as plt
import numpy as np

from _common import PAPER, at, curve, friction_runs, mean_of, mu_colours, report, save

# %%
runs = friction_runs()
colours = mu_colours(runs)

# %%
fig, ax = plt.subplots(figsize=(5.5, 4))
for mu, rs in runs.items():
    x, z = curve(rs, "z")
    ax.plot(x, z, "o-", ms=3, lw=0.8, color=colours[mu], label=rf"$\mu = {mu:g}$")
ax.set(xlabel=r"$\Delta\rho_V$", ylabel=r"$Z$ (rattlers included)")
ax.legend()
ax.set_title(r"Fig. 10: contact number for several $\mu$")
save(fig, "fig10_contact_number_friction.png")

# %% [markdown]
# ## The numbers
#
# $Z_C$ from the bisected jamming packing (with and without rattlers), and $Z$ further up.

# %%
rows = []
for mu, rs in runs.items():
    x, z = curve(rs, "z")
    zc_nr = float(np.mean([r.jamming["z_c_no_rattlers"] for r in rs]))
    rows += [(f"mu = {mu:g}: Z_C (with rattlers)", mean_of(rs, "z_c"), PAPER["z_c"] if mu == 0 else None),
             ("          Z_C without rattlers", zc_nr, None),
             ("          Z at Delta rho_V = 0.2", at(x, z, 0.2), None),
             ("          Z at Delta rho_V = 0.4", at(x, z, 0.4), None)]
report("Fig. 10", rows)

# %% [markdown]
# ## What to look for
#
# * At every $\Delta\rho_V$, $Z$ decreases with $\mu$, most between $\mu = 0$ and $\mu \approx 0.5$.
# * Without rattlers, $Z_C$ moves from about 3.7 ($\mu = 0$) to about 2.9 (large $\mu$) for 500
#   disks (3.9 to 3.0 for 2000): the isostatic 4 and 3, less the share of the wall contacts, which
#   Z does not count. With
#   rattlers it is lower, because frictional packings jam with more disks that carry no load.
# * All curves rise steeply just after jamming and keep growing slowly far from it.
#
# **Compared with the paper.** As in the paper, $Z(\Delta\rho_V, \mu)$ "presents obvious decrease"
# with $\mu$: at $\Delta\rho_V = 0.2$ we find $Z \approx 5.2$ for $\mu = 0$ and 4.2 for $\mu = 10$
# (500 disks; 5.4 and 4.5 for 2000).
