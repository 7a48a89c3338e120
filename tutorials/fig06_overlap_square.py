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
# # Fig. 6 — can $\langle U^2\rangle$ be replaced by $\langle U\rangle^2$?
#
# Eq. 21 needs two averages over contacts, $\langle U\rangle$ and $\langle U^2\rangle$:
#
# $$P^* = \frac{1}{4\pi}\frac{\langle D^2\rangle}{\langle r^2\rangle}\, Z\,\rho_V\,
#   \big(\langle U\rangle - \langle U^2\rangle\big).$$
#
# To turn it into a formula in $\Delta\rho_V$ alone (Eq. 29) the paper replaces $\langle U^2\rangle$
# by $\langle U\rangle^2$ and then $\langle U\rangle$ by $K_U\Delta\rho_V$. The replacement is not
# exact: $\langle U^2\rangle - \langle U\rangle^2 = \mathrm{Var}(U) \ge 0$. Two facts make it harmless:
#
# * $\langle U^2\rangle$ itself is small next to $\langle U\rangle$ (overlaps are a few per cent of
#   the diameter), so any error in it is a small correction to $\langle U - U^2\rangle$;
# * the figure shows the two curves close to each other over the whole range.

# %%
import matplotlib.pyplot as plt
import numpy as np
from _common import Row, at, curve, nonaffine_runs, report, save

# %%
runs = nonaffine_runs(0.0)
x, u2 = curve(runs, "u2_mean")
_, u_sq = curve(runs, lambda r: r.s["u_mean"] ** 2)
_, u = curve(runs, "u_mean")

# %%
fig, (ax, ax_r) = plt.subplots(1, 2, figsize=(9, 3.6))
ax.plot(x, u2, "ko", ms=4, mfc="none", label=r"$\langle U^2\rangle$")
ax.plot(x, u_sq, "r^", ms=4, mfc="none", label=r"$\langle U\rangle^2$")
ax.set(xlabel=r"$\Delta\rho_V$", ylabel="reduced overlap squared")
ax.legend()
ax_r.plot(x, u2 / u_sq, "k.-", lw=1, label=r"$\langle U^2\rangle / \langle U\rangle^2$")
ax_r.plot(x, u2 / u, "b.-", lw=1, label=r"$\langle U^2\rangle / \langle U\rangle$")
ax_r.axhline(1.0, color="grey", lw=0.8)
ax_r.set(xlabel=r"$\Delta\rho_V$", ylabel="ratio", yscale="log")
ax_r.legend()
fig.suptitle(r"Fig. 6: $\langle U^2\rangle$ and $\langle U\rangle^2$, $\mu = 0$")
save(fig, "fig06_overlap_square.png")

# %% [markdown]
# ## The numbers
#
# The error that the replacement makes in $\langle U - U^2\rangle$ is
# $(\langle U^2\rangle - \langle U\rangle^2)/(\langle U\rangle - \langle U^2\rangle)$; we print it
# at a few densities.

# %%
err = (u2 - u_sq) / (u - u2)
rows = []
for d in (0.05, 0.2, 0.4):
    rows += [Row(f"<U^2>/<U>^2 at Delta rho_V = {d}", at(x, u2 / u_sq, d)),
             Row(f"relative error in <U - U^2> at {d}", at(x, err, d))]
rows += [Row("largest <U^2>/<U>", float(np.max(u2 / u))),
         Row("largest relative error in <U - U^2>", float(np.max(np.abs(err))))]
report("Fig. 6", rows)

# %% [markdown]
# ## What to look for
#
# * On a linear scale the two curves are hard to tell apart; the ratio panel shows
#   $\langle U^2\rangle$ is larger, most near jamming (the rows "<U^2>/<U>^2" fall from 0.05 to 0.4).
#   Near jamming the overlap distribution is broad (many contacts carry almost no force, a few carry
#   a lot), so $\mathrm{Var}(U)$ is comparable to $\langle U\rangle^2$.
# * That does not matter for the pressure: $\langle U^2\rangle/\langle U\rangle$ (blue) stays small
#   (the row "largest <U^2>/<U>"), so replacing $\langle U^2\rangle$ by $\langle U\rangle^2$ changes
#   $\langle U - U^2\rangle$ by a few per cent at most (the row "largest relative error").
#   The replacement slightly *over*-estimates $P^*$, because $\mathrm{Var}(U) > 0$.
