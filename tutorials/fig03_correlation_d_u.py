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
# # Fig. 3 — are the radii sum $D$ and the reduced overlap $U$ independent?
#
# For the linear contact law the pressure is an exact average over contacts (Eq. 16):
#
# $$P^* = \frac{1}{4\pi}\, Z\,\rho_V\, \frac{\langle D^2 (U - U^2)\rangle}{\langle r^2\rangle}.$$
#
# The paper's theory (Eq. 21) factorises the average, $\langle D^2(U-U^2)\rangle =
# \langle D^2\rangle\langle U - U^2\rangle$, which is true when $D = r^\alpha + r^{\bar\alpha}$ and
# $U = u/D$ are independent random variables. Fig. 3 tests this with Pearson's correlation
# coefficient over the contacts of each jammed packing,
#
# $$\mathrm{Cor}(D,U) = \frac{\sum (D - \langle D\rangle)(U - \langle U\rangle)}
#   {\sqrt{\sum (D - \langle D\rangle)^2}\,\sqrt{\sum (U - \langle U\rangle)^2}},$$
#
# measured by `jamkit.measure` as `cor_du`. The paper finds it very close to zero over the whole
# range of $\Delta\rho_V$.
#
# A second ingredient of Eq. 21 is $\langle D^2\rangle/\langle r^2\rangle$. Eq. 20 computes it
# assuming that the two radii at a contact are drawn independently from the mixture (Eq. 18): 3.95.
# We print the measured value next to it.

# %%
import matplotlib.pyplot as plt
import numpy as np
from _common import D2_R2, PAPER, curve, nonaffine_runs, pooled, report, save

# %%
runs = nonaffine_runs(0.0)
x, cor = curve(runs, "cor_du")

# %%
fig, ax = plt.subplots(figsize=(5, 3.6))
ax.plot(x, cor, "ko-", ms=3, lw=1, label="non-affine compression")
ax.axhline(0.0, color="grey", lw=0.8)
ax.set(xlabel=r"$\Delta\rho_V$", ylabel=r"Cor$(D, U)$", ylim=(-0.5, 0.5))
ax.legend()
ax.set_title(r"Fig. 3: correlation of $D$ and $U$, $\mu = 0$")
save(fig, "fig03_correlation_d_u.png")

# %% [markdown]
# ## The numbers

# %%
_, cor_all = pooled(runs, "cor_du")
_, d2 = pooled(runs, "d2_over_r2")
report("Fig. 3", [
    ("mean Cor(D,U) over jammed states", float(np.nanmean(cor_all)), 0.0, "paper: 'very close to zero'"),
    ("largest |Cor(D,U)|", float(np.nanmax(np.abs(cor_all))), None),
    ("<D^2>/<r^2> measured (mean)", float(np.nanmean(d2)), PAPER["d2_over_r2"]),
    ("<D^2>/<r^2> Eq. 20", D2_R2, PAPER["d2_over_r2"]),
    ("measured / Eq. 20 - 1", float(np.nanmean(d2)) / D2_R2 - 1, None, "contacts over-sample big disks"),
])

# %% [markdown]
# ## What to look for
#
# * $\mathrm{Cor}(D,U)$ stays small at every density (the table prints its mean and its largest
#   magnitude at this size): the size of a contact says little about how much it is compressed, so
#   the factorisation behind Eq. 21 is a good one.
# * Where it is *negative* (at the larger sizes), the reason is that contacts between two big disks
#   (large $D$) have about the same overlap $u$ as others, hence a smaller $U = u/D$.
# * Right at jamming the contacts are few and the estimate is noisy; small systems scatter more.
# * The measured $\langle D^2\rangle/\langle r^2\rangle$ lies above Eq. 20's value (the table's
#   "measured / Eq. 20 - 1" row): big disks have more neighbours than small ones, so contacts
#   over-sample big disks, which Eq. 18 ignores. Eq. 29 (Fig. 7) uses Eq. 20's value, as the paper does.
#
# **Compared with the paper.** The paper calls $\mathrm{Cor}(D,U)$ "very close to zero"; the table
# prints ours at the size you ran (small, but not zero state by state: see its largest magnitude), and
# small systems scatter more from state to state. The measured $\langle D^2\rangle/\langle r^2\rangle$ is printed against
# Eq. 20's value; run `JAMKIT_TUTORIAL_SIZE=paper` for the paper's size.
