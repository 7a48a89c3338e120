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
# # Fig. 2 — pressure and overlap through the jamming transition
#
# We compress a random, loose packing of bidisperse soft disks (50:50, radius ratio 1.4) in a
# circular container: shrink the wall a little, relax to static equilibrium, record, repeat. This is
# the paper's *non-affine* compression, run by `jamkit.runs.run_compression`.
#
# Two quantities are plotted against the volume density $\rho_V = A/A^*$ (Eq. 5):
#
# * the reduced pressure $P^* = P_a/K_n$, from the total wall force, $P_a = f_{tot}/2\pi R$ (Eq. 9);
# * the average reduced overlap $\langle U\rangle$, $U = u/D$ over all disk–disk contacts.
#
# Below the **critical volume density** $\rho_{VC}$ the disks can always move apart: the relaxed
# packing has no overlaps and $P^* = 0$. At $\rho_{VC}$ a rigid contact network spans the container
# and both quantities start to grow. Friction lets a looser network carry load, so $\rho_{VC}$
# drops with the friction coefficient $\mu$: the paper finds $\rho_{VC}(0) \approx 0.831$ (random
# close packing) and $\rho_{VC}(10) \approx 0.756$ (random loose packing).
#
# Set `JAMKIT_TUTORIAL_SIZE=smoke|small|paper` to choose the system size (see `_common.py`).

# %%
import matplotlib.pyplot as plt
from _common import CFG, PAPER, Row, at, curve, fit_ku, mean_of, nonaffine_runs, per_seed, report, save

# %% [markdown]
# ## The runs
#
# One run per seed for $\mu = 0$ and for the largest $\mu$ of the size (10). They are cached in the
# output directory: the other tutorials reuse them.

# %%
mus = (0.0, max(CFG["mus"]))
runs = {mu: nonaffine_runs(mu) for mu in mus}
rho_vc = {mu: mean_of(runs[mu], "rho_vc") for mu in mus}

# %% [markdown]
# ## The figure
#
# Unjammed states are included here (the x axis is $\rho_V$ itself), so the kink at $\rho_{VC}$ is
# visible. Dashed lines mark each run's bisected $\rho_{VC}$.

# %%
fig, (ax_p, ax_u) = plt.subplots(1, 2, figsize=(9, 3.8))
for mu, colour in zip(mus, ("k", "tab:red")):
    for ax, key in ((ax_p, "p_star"), (ax_u, "u_mean")):
        x, y = curve(runs[mu], key, x="rho_v", jammed_only=False)
        ax.plot(x, y, "o-", ms=3, lw=1, color=colour, label=rf"$\mu = {mu:g}$")
        ax.axvline(rho_vc[mu], color=colour, ls="--", lw=0.8)
ax_p.set(xlabel=r"$\rho_V$", ylabel=r"$P^* = P_a/K_n$")
ax_u.set(xlabel=r"$\rho_V$", ylabel=r"$\langle U\rangle$")
ax_p.legend()
fig.suptitle(r"Fig. 2: $P^*$ and $\langle U\rangle$ versus $\rho_V$")
save(fig, "fig02_pressure_and_overlap.png")

# %% [markdown]
# ## The numbers
#
# Besides $\rho_{VC}$ we print the slope $K_U$ of a straight line $\langle U\rangle = K_U\,\Delta\rho_V$
# through the jammed states ($\Delta\rho_V = \rho_V - \rho_{VC}$): the paper notes that $\langle U\rangle$
# is nearly linear in $\Delta\rho_V$ for both $\mu$, while $P^*$ is not (Fig. 4 looks closer).

# %%
WALL = ("finite size: the container wall leaves gaps next to it, and its weight falls with N (compare "
        "the sizes in tutorials/README.md)")
rows = [Row("rho_VC(mu=0)", [r.rho_vc for r in runs[0.0]], PAPER["rho_vc_0"], cause=WALL),
        Row(f"rho_VC(mu={mus[1]:g})", [r.rho_vc for r in runs[mus[1]]],
            PAPER["rho_vc_10"] if mus[1] == 10 else None,
            cause=WALL + "; frictional jamming also depends on the compression path (step, relaxation)"),
        Row("K_U (mu=0)", per_seed(runs[0.0], fit_ku), PAPER["k_u"],
            cause="finite size: the disks next to the wall are compressed differently; K_U grows with N"),
        Row(f"K_U (mu={mus[1]:g})", per_seed(runs[mus[1]], fit_ku))]
for mu in mus:
    rows.append(Row(f"P* at Delta rho_V = 0.3 (mu={mu:g})",
                    per_seed(runs[mu], lambda rs: at(*curve(rs, "p_star"), 0.3))))
report("Fig. 2", rows)

# %% [markdown]
# ## What to look for
#
# * $P^*$ and $\langle U\rangle$ are zero up to $\rho_{VC}$ (jamkit calls a relaxed state unjammed when
#   $P^* \le 10^{-8}$; below jamming the relaxation leaves only round-off overlaps) and grow
#   continuously after it: in $P^*$, the jamming of soft disks is a continuous transition.
# * $\rho_{VC}(10) < \rho_{VC}(0)$: friction jams the packing earlier, with fewer contacts (Fig. 10).
# * Above jamming the $\mu = 10$ curve of $P^*$ rises more slowly, although $\langle U\rangle$ is
#   almost the same at the same $\Delta\rho_V$: friction lowers the pressure through the contact
#   number $Z$ (Eq. 21), not through the overlaps.
#
# **Compared with the paper.** The rows `rho_VC(mu=0)` and `rho_VC(mu=10)` above print our seed
# mean (± the spread between seeds) next to the paper's 0.831 and 0.756; the table "Results against
# the paper" in `tutorials/README.md` lists them for every size. Small packings jam lower, because the
# container wall leaves gaps next to it, and the wall's weight falls with $N$: $\rho_{VC}(0)$ rises
# towards the paper's value from `smoke` to `paper` size. Frictional jamming depends on the path as
# well: with friction, the jammed state and its density depend on how it was compressed (step size,
# relaxation), so $\rho_{VC}(10)$ differs more between protocols than $\rho_{VC}(0)$ does.
