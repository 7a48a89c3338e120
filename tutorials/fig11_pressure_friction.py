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
import numpy as np
from _common import Row, at, curve, friction_runs, mu_colours, per_seed, report, save

from jamkit import formulas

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
def ratio_eq31(d):
    """Eq. 31 over the DEM pressure at Delta rho_V = d, of the runs ``rs`` (one seed or several)."""
    def ratio(rs):
        x, p = curve(rs, "p_star")
        return at(*curve(rs, eq31), d) / at(x, p, d)
    return ratio


NEAR = ("low near jamming for the reasons of Eq. 29 (Fig. 7 prints its factors: branch vs wall pressure, "
        "K_U Delta rho_V vs <U>, Eq. 20 vs measured <D^2>/<r^2>); Eq. 31 takes the paper's K_U and rho_VC")
#: Where a run's ratio near jamming comes out above 1 (smoke size, one seed: mu = 10), "low" would be wrong.
NEAR_ABOVE = ("above 1 here: near jamming P* is steep in Delta rho_V, and Eq. 31 takes the paper's "
              "frictionless K_U and rho_VC for every mu")
FAR = ("Eq. 31 takes the frictionless K_U = 0.345 and rho_VC = 0.831 for every mu, and <U> of large mu is "
       "a little lower far from jamming (Fig. 9)")
rows, low, high = [], [], []
for mu, rs in runs.items():
    r01, r04 = per_seed(rs, ratio_eq31(0.1)), per_seed(rs, ratio_eq31(0.4))
    low.append(float(np.mean(r01)))
    high.append(float(np.mean(r04)))
    rows += [Row(f"mu = {mu:g}: P* DEM at Delta rho_V = 0.1", per_seed(rs, lambda r1: at(*curve(r1, "p_star"), 0.1))),
             Row(f"mu = {mu:g}: Eq. 31 / DEM at 0.1", r01, 1.0, cause=NEAR if np.mean(r01) < 1 else NEAR_ABOVE),
             Row(f"mu = {mu:g}: P* DEM at Delta rho_V = 0.4", per_seed(rs, lambda r1: at(*curve(r1, "p_star"), 0.4))),
             Row(f"mu = {mu:g}: Eq. 31 / DEM at 0.4", r04, 1.0, cause=FAR)]
rows += [Row("Eq. 31 / DEM at 0.1, range over mu", min(low), None, f"to {max(low):.3f}"),
         Row("Eq. 31 / DEM at 0.4, range over mu", min(high), None, f"to {max(high):.3f}")]
report("Fig. 11", rows)

# %% [markdown]
# ## What to look for
#
# * At fixed $\Delta\rho_V$ the pressure decreases with $\mu$, as the contact number does (Fig. 10).
# * Eq. 31 follows the DEM points of every $\mu$: the last two rows print the range of "Eq. 31 / DEM"
#   over $\mu$ at $\Delta\rho_V = 0.1$ and 0.4. It is low near jamming and over-estimates most at
#   large $\Delta\rho_V$ and large $\mu$ — the paper sees the same and blames the assumption
#   $\langle U\rangle \approx K_U\Delta\rho_V$ with the frictionless $K_U$: Fig. 9 shows
#   $\langle U\rangle$ of large $\mu$ a little lower there.
# * Eq. 31 uses the paper's constants ($K_U = 0.345$, $\rho_{VC} = 0.831$), not our fits; near jamming
#   it is low for the same reasons as Eq. 29 in Fig. 7.
#
# **Compared with the paper.** The paper finds "most of the simulation data very close to the
# prediction of Eq. 31 except for large $\Delta\rho_V$ and large $\mu$"; our rows "Eq. 31 / DEM" show
# where, for this size (README's results table: every size).
