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
# # Scaling near jamming in a periodic box
#
# The paper compresses disks in a circular container. The classic study of the jamming transition,
# O'Hern, Silbert, Liu and Nagel, *Phys. Rev. E* **68**, 011306 (2003), uses a periodic box instead
# (no wall, no wall-ordered layer) and finds, for frictionless disks with harmonic (linear) springs,
#
# $$P \propto \Delta\phi^{\,1}, \qquad Z - Z_{\rm iso} \propto \Delta\phi^{\,1/2},$$
#
# where $\Delta\phi = \phi - \phi_J$ is the distance from the jamming packing fraction (in a periodic
# box $\rho_V = \phi$ exactly) and $Z_{\rm iso}$ is the isostatic contact number. Both laws hold
# over many decades, from $\Delta\phi \sim 10^{-6}$ up, so they need **log-spaced** steps: a fixed
# step of $10^{-3}$ would put every state beyond the interesting region.
#
# The recipe (jamkit's `RunParams(log_steps=K)` / `jamkit compress --log-steps K`):
#
# 1. a random loose start is brought to $\rho_V = 0.80$ and then compressed and decompressed until
#    its pressure is $P^* = 10^{-7}$ within a factor 2 (`jamkit.protocols.jam_at_pressure`, O'Hern's
#    "pressure-targeted" jamming packing);
# 2. from there the box is shrunk to $\Delta\phi = 10^{-6}, \dots$ with $K$ states per decade, each
#    relaxed to static equilibrium;
# 3. $\phi_J$ of each seed is where the straight line through its first three jammed states,
#    $P^* = a(\phi - \phi_J)$, reaches zero (`jamkit.protocols.extrapolate_jamming`): the
#    pressure-targeted packing itself sits a little above $\phi_J$, by $P^*/a$ (printed below).
#
# For $N'$ non-rattlers in a periodic box a rigid packing needs $2(N'-1)+1$ contacts (two coordinates
# per disk minus the two global translations, plus one), so $Z_{\rm iso} = 4 - 2/N'$ for the
# non-rattler contact number. Once $\Delta\phi\,N'^2 \lesssim 1$ the excess contacts come one at a
# time (Goodrich, Liu and Nagel, *PRL* **109**, 095704 (2012)); we fit $Z - Z_{\rm iso}$ only above
# that crossover.

# %%
import matplotlib.pyplot as plt
import numpy as np
from _common import SIZE, cached_run, save

from jamkit.constants import ZERO_PRESSURE
from jamkit.protocols import P_TARGET, extrapolate_jamming
from jamkit.runs import RunParams

#: Per size: disks, seeds, log-spaced states per decade. Every run covers Delta phi = 1e-6 .. ~0.1.
SCALING = {
    "smoke": dict(n=64, seeds=(0, 1, 2), per_decade=2),
    "small": dict(n=256, seeds=(0, 1, 2, 3), per_decade=3),
    "paper": dict(n=1024, seeds=tuple(range(8)), per_decade=4),
}[SIZE]
RHO_START, RHO_END = 0.80, 0.94

# %%
runs = [cached_run(RunParams(n=SCALING["n"], seed=s, boundary="periodic", rho_start=RHO_START, rho_end=RHO_END,
                             d_rho=0.005, log_steps=SCALING["per_decade"]), f"scaling_periodic_seed{s}")
        for s in SCALING["seeds"]]

# %% [markdown]
# For each seed: $\phi_J$ by extrapolation, then $\Delta\phi$, $P^*$ and $Z - Z_{\rm iso}$ of every
# state above it.

# %%
def seed_curves(run):
    s = run.s
    phi_j = extrapolate_jamming(s["rho_v"], s["p_star"])
    n_prime = run.params["n"] - s["n_rattlers"]
    above = s["rho_v"] > phi_j
    return dict(phi_j=phi_j, p_start=float(s["p_star"][0]), start_gap=float(s["rho_v"][0] - phi_j),
                u_first=float(s["u_mean"][1]),
                dphi=s["rho_v"][above] - phi_j,
                p=s["p_star"][above], dz=(s["z_no_rattlers"] - (4 - 2 / n_prime))[above],
                n_prime=n_prime[above])


def power_law(x, y):
    """Exponent and prefactor of y = c x^b, least squares in log-log over the points with y > 0."""
    ok = y > 0
    b, log_c = np.polyfit(np.log10(x[ok]), np.log10(y[ok]), 1)
    return float(b), float(10 ** log_c)


curves = [seed_curves(r) for r in runs]
# Jammed states only: a rearrangement can leave a state just above phi_J unjammed (P* = 0).
p_fits = [power_law(c["dphi"], np.where(c["p"] > ZERO_PRESSURE, c["p"], 0.0)) for c in curves]


def z_fit(c, crossover=1.0):
    """Z - Z_iso = c dphi^b over the states with Z > Z_iso and dphi N'^2 > ``crossover``."""
    ok = (c["dz"] > 0) & (c["dphi"] * c["n_prime"] ** 2 > crossover)
    return power_law(c["dphi"][ok], c["dz"][ok]) if ok.sum() >= 3 else (np.nan, np.nan)


z_fits = [z_fit(c) for c in curves]


def mean_err(values):
    """Seed mean and its standard error (NaN with a single seed)."""
    v = np.asarray([x for x in values if np.isfinite(x)])
    return float(v.mean()), float(v.std(ddof=1) / np.sqrt(v.size)) if v.size > 1 else float("nan")


phi_j, phi_j_err = mean_err([c["phi_j"] for c in curves])
b_p, b_p_err = mean_err([f[0] for f in p_fits])
b_z, b_z_err = mean_err([f[0] for f in z_fits])
print(f"N = {SCALING['n']}, {len(runs)} seeds, {SCALING['per_decade']} states per decade")
print(f"phi_J = {phi_j:.5f} +- {phi_j_err:.5f}  (O'Hern et al. 2003: 0.842 for N -> infinity)")
print("start pressures P* =", ", ".join(f"{c['p_start']:.2g}" for c in curves), f" (target {P_TARGET:g})")
print(f"the pressure-targeted packings sit {np.mean([c['start_gap'] for c in curves]):.2g} above phi_J (mean)")
print(f"P ~ dphi^b:          b = {b_p:.3f} +- {b_p_err:.3f}  (O'Hern et al. 2003: 1)")
print(f"Z - Z_iso ~ dphi^b:  b = {b_z:.3f} +- {b_z_err:.3f}  (O'Hern et al. 2003: 1/2)")
b_z100, b_z100_err = mean_err([z_fit(c, 100.0)[0] for c in curves])
print(f"  the same over dphi N'^2 > 100 only: b = {b_z100:.3f} +- {b_z100_err:.3f}")

# %%
fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(10, 4))
for c in curves:
    ax1.loglog(c["dphi"], c["p"], "o", ms=3, alpha=0.6)
    ok = c["dz"] > 0
    ax2.loglog(c["dphi"][ok], c["dz"][ok], "o", ms=3, alpha=0.6)
grid = np.logspace(-6, -1, 50)
c_p = np.exp(np.mean([np.log(f[1]) for f in p_fits]))
ax1.loglog(grid, c_p * grid ** b_p, "k-", lw=1, label=rf"fit: $b = {b_p:.2f} \pm {b_p_err:.2f}$")
ax1.loglog(grid, c_p * 1e-2 ** b_p * (grid / 1e-2), "r--", lw=1, label=r"O'Hern et al.: $P \propto \Delta\phi$")
ax1.set(xlabel=r"$\Delta\phi$", ylabel=r"$P^* = P/K_n$", title="pressure")
ax1.legend()
ok_z = [f for f in z_fits if np.isfinite(f[0])]
if ok_z:
    c_z = np.exp(np.mean([np.log(f[1]) for f in ok_z]))
    ax2.loglog(grid, c_z * grid ** b_z, "k-", lw=1, label=rf"fit: $b = {b_z:.2f} \pm {b_z_err:.2f}$")
    ax2.loglog(grid, c_z * 1e-2 ** b_z * (grid / 1e-2) ** 0.5, "r--", lw=1,
               label=r"O'Hern et al.: $\Delta\phi^{1/2}$ (through the fit at $10^{-2}$)")
ax2.axvline(1 / SCALING["n"] ** 2, color="grey", ls=":", lw=0.8)
ax2.set(xlabel=r"$\Delta\phi$", ylabel=r"$Z - Z_{\rm iso}$ (non-rattlers, $Z_{\rm iso} = 4 - 2/N'$)",
        title="excess contacts")
ax2.legend()
fig.suptitle(f"Periodic box, frictionless, N = {SCALING['n']}, {len(runs)} seeds")
save(fig, "13_scaling_near_jamming.png")

# %% [markdown]
# ## What to look for
#
# * The pressure exponent is 1 to within a few per cent: with linear springs the pressure of one
#   contact network grows linearly with compression, and new contacts change the slope only a little.
#   Now and then a state sits well below the line: a rearrangement (the compression found a softer
#   network, `pressure fell` in jamkit's flags), occasionally even unjammed; those with P* = 0 are left
#   out of the fit.
# * The contact exponent is near 1/2 above the dotted line $\Delta\phi = 1/N^2$; below it $Z - Z_{\rm iso}$
#   moves in steps of $2/N'$, one contact at a time, and with small $N$ (the smoke size) the fit has only
#   a few points: its error bar says how far to trust it.
# * The contact exponent comes out somewhat above 1/2 at these sizes. Near the crossover
#   $\Delta\phi \sim 1/N'^2$ the excess is a handful of contacts (often none, and those states are left
#   out of the log fit), and the curve joins the square-root law only gradually; the second fit, far
#   above the crossover, shows how much of the difference that is.
# * $\phi_J$ varies from seed to seed by about $N^{-1/2}$ (O'Hern et al.'s finite-size width) around
#   the large-N value 0.842.
#
# The numbers printed above are computed in the cell that prints them; the figure is
# `13_scaling_near_jamming.png`.
