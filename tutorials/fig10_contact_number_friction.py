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
from _common import PAPER, Row, at, curve, friction_runs, mu_colours, per_seed, report, save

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
    rows += [Row(f"mu = {mu:g}: Z_C (with rattlers)", [r.z_c for r in rs], PAPER["z_c"] if mu == 0 else None,
                 cause="Z is steep at jamming (Fig. 5: Z_C depends on how close to rho_VC it is read); wall "
                       "contacts are not counted; finite size" if mu == 0 else ""),
             Row(f"mu = {mu:g}: Z_C without rattlers", [r.jamming["z_c_no_rattlers"] for r in rs])]
    for d in (0.2, 0.4):
        rows.append(Row(f"mu = {mu:g}: Z at Delta rho_V = {d}",
                        per_seed(rs, lambda r1, d=d: at(*curve(r1, "z"), d))))
report("Fig. 10", rows)

# %% [markdown]
# ## What to look for
#
# * At every $\Delta\rho_V$, $Z$ decreases with $\mu$, most between $\mu = 0$ and $\mu \approx 0.5$.
# * Without rattlers, $Z_C$ moves from near the isostatic 4 ($\mu = 0$) towards the isostatic 3
#   (large $\mu$), less the share of the wall contacts, which Z does not count (the rows "Z_C without
#   rattlers"). With rattlers it is lower, because frictional packings jam with more disks that carry
#   no load.
# * All curves rise steeply just after jamming and keep growing slowly far from it.
#
# **Compared with the paper.** As in the paper, $Z(\Delta\rho_V, \mu)$ "presents obvious decrease"
# with $\mu$: compare the rows "Z at Delta rho_V = 0.2" of $\mu = 0$ and $\mu = 10$.
