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
# # Fig. 11 — pressure with friction, and the paper's Eq. 31
#
# If $\langle U\rangle \approx K_U\Delta\rho_V$ for every $\mu$ (Fig. 9) and
# $\rho_{VC}(\mu) \approx \rho_{VC}(0)$, Eq. 29 with the paper's numbers ($K_U = 0.345$,
# $\rho_{VC} = 0.831$, $\langle D^2\rangle/\langle r^2\rangle = 3.95$) becomes Eq. 31:
#
# $$P^*(\Delta\rho_V, \mu) \approx 0.108\,(1 - 0.345\Delta\rho_V)(0.831 + \Delta\rho_V)\,\Delta\rho_V\,
#   Z(\Delta\rho_V, \mu),$$
#
# so all the friction dependence of the pressure is carried by the contact number $Z(\Delta\rho_V,\mu)$
# of Fig. 10. We evaluate it (`jamkit.formulas.p_star_eq31`) with each run's measured $Z$ and compare
# with the DEM pressure $P_a/K_n$.

# %%
import matplotlib.pyplot as plt

from jamkit import formulas

from _common import at, curve, friction_runs, mu_colours, report, save

# %%
runs = friction_runs()
colours = mu_colours(runs)


def eq31(run):
    return formulas.p_star_eq31(run.s["z"], run.s["delta_rho_v"])


# %%
fig, ax = plt.subplots(figsize=(5.5, 4))
for mu, rs in runs.items():
    x, p = curve(rs, "p_star")
    _, p31 = curve(rs, eq31)
    ax.plot(x, p, "o", ms=3.5, mfc="none", color=colours[mu], label=rf"DEM, $\mu = {mu:g}$")
    ax.plot(x, p31, "-", lw=1.2, color=colours[mu])
ax.plot([], [], "k-", lw=1.2, label="Eq. 31 with measured $Z$")
ax.set(xlabel=r"$\Delta\rho_V$", ylabel=r"$P^*$")
ax.legend()
ax.set_title(r"Fig. 11: reduced pressure for several $\mu$")
save(fig, "fig11_pressure_friction.png")

# %% [markdown]
# ## The numbers

# %%
rows = []
for mu, rs in runs.items():
    x, p = curve(rs, "p_star")
    _, p31 = curve(rs, eq31)
    rows += [(f"mu = {mu:g}: P* DEM at Delta rho_V = 0.1", at(x, p, 0.1), None),
             ("          Eq. 31 / DEM at 0.1", at(x, p31, 0.1) / at(x, p, 0.1), 1.0),
             ("          P* DEM at Delta rho_V = 0.4", at(x, p, 0.4), None),
             ("          Eq. 31 / DEM at 0.4", at(x, p31, 0.4) / at(x, p, 0.4), 1.0)]
report("Fig. 11", rows)

# %% [markdown]
# ## What to look for
#
# * At fixed $\Delta\rho_V$ the pressure decreases with $\mu$, as the contact number does (Fig. 10).
# * Eq. 31 follows the DEM points of every $\mu$, within about 10–15 % (for 500 disks: 5–13 % low at
#   $\Delta\rho_V = 0.1$, 0–11 % high at 0.4). It over-estimates most at large $\Delta\rho_V$ and large
#   $\mu$ — the paper sees the same and blames the assumption $\langle U\rangle \approx K_U\Delta\rho_V$
#   with the frictionless $K_U$: Fig. 9 shows $\langle U\rangle$ of large $\mu$ a little lower there.
# * Eq. 31 uses the paper's constants ($K_U = 0.345$, $\rho_{VC} = 0.831$), not our fits; near jamming
#   it is low for the same reasons as Eq. 29 in Fig. 7.
#
# **Compared with the paper.** The paper finds "most of the simulation data very close to the
# prediction of Eq. 31 except for large $\Delta\rho_V$ and large $\mu$"; with 2000 disks we find
# Eq. 31 9–16 % low at $\Delta\rho_V = 0.1$ and within 5 % at 0.4, the largest excess at $\mu = 10$.
