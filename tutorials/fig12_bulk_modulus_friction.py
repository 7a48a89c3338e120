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
# # Fig. 12 — bulk modulus with friction
#
# The reduced bulk modulus $K^* = (\rho_{VC} + \Delta\rho_V)\,dP^*/d\Delta\rho_V$ (Eq. 30) of each
# frictional run, from finite differences of its DEM pressure curve (the `k_star` column of the
# run's `states.csv`, computed by `jamkit.measure.bulk_modulus`).
#
# Since the slope of $P^*(\Delta\rho_V)$ decreases with $\mu$ (Fig. 11), so must $K^*$; the paper
# traces the decrease back to the smaller contact number of frictional packings (Fig. 10).

# %%
import matplotlib.pyplot as plt
from _common import PAPER, Row, at, curve, friction_runs, mu_colours, per_seed, report, save

# %%
runs = friction_runs()
colours = mu_colours(runs)

# %%
fig, ax = plt.subplots(figsize=(5.5, 4))
for mu, rs in runs.items():
    x, k = curve(rs, "k_star")
    ax.plot(x, k, "o-", ms=3, lw=0.8, color=colours[mu], label=rf"$\mu = {mu:g}$")
ax.axhline(PAPER["k_star_c"], color="grey", ls=":", lw=0.8)
ax.set(xlabel=r"$\Delta\rho_V$", ylabel=r"$K^* = K/K_n$", ylim=(0, None))
ax.legend()
ax.set_title(r"Fig. 12: reduced bulk modulus for several $\mu$")
save(fig, "fig12_bulk_modulus_friction.png")

# %% [markdown]
# ## The numbers
#
# $K^*$ at the first jammed state (one step above $\rho_{VC}$), and further up.

# %%
rows = []
for mu, rs in runs.items():
    x, k = curve(rs, "k_star")
    rows.append(Row(f"mu = {mu:g}: K* at the first jammed state", [r.s["k_star"][r.jammed][0] for r in rs],
                    PAPER["k_star_c"] if mu == 0 else None, f"Delta rho_V = {x[0]:.4f}",
                    cause="a one-sided difference over the first step above jamming; finite-difference "
                          "noise; finite size" if mu == 0 else ""))
    for d in (0.1, 0.4):
        rows.append(Row(f"mu = {mu:g}: K* at Delta rho_V = {d}",
                        per_seed(rs, lambda r1, d=d: at(*curve(r1, "k_star"), d))))
report("Fig. 12", rows)

# %% [markdown]
# ## What to look for
#
# * At every $\Delta\rho_V$ the frictional packings are softer than the frictionless one, and
#   $K^*$ decreases with $\mu$ — mostly between $\mu = 0$ and $\mu \approx 0.5$, like $Z$.
# * Finite differences amplify the noise of $P^*$; the curves are rough at small $N$ and smooth out
#   with more seeds and disks (size `paper`).
# * Friction also changes $K^*$ at jamming: frictional packings jam with fewer contacts, so their
#   modulus near $\rho_{VC}$ is lower.
#
# **Compared with the paper.** As in the paper, $K^*(\Delta\rho_V, \mu)$ decreases with $\mu$ at fixed
# $\Delta\rho_V$: compare the rows "K* at Delta rho_V = 0.1" of $\mu = 0$ and $\mu = 10$.
