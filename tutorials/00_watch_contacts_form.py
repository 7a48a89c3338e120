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
# # 00 — Watch contacts form as the container shrinks
#
# Before reproducing the paper's figures, let us watch one small packing jam.
#
# `jamkit.Space` is a teaching facade in the style of the pymunk physics engine: it holds a packing
# and lets us register **callbacks** that fire when something happens:
#
# | event | fires when | the handler gets |
# |---|---|---|
# | `contact_began` | contacts exist now that did not before | `event.pairs` (k, 2) disk pairs, `event.wall` disks touching the wall |
# | `contact_ended` | contacts that existed are gone | the same fields |
# | `static` | a relaxation reached mechanical equilibrium | `event.report` |
# | `jammed` | the first state with a finite pressure | `event.measures` |
#
# Events are computed Box2D-style, by comparing the contact lists before and after each call, so
# one compression step reports the *net* change of that step.
#
# `space.compress_to(rho_v, d_rho)` runs the paper's protocol: shrink the circular wall so that
# the volume density $\rho_V$ grows by $d\rho_V$, relax the disks to static equilibrium, repeat.
# A "contact" is a positive overlap $u = r_i + r_j - |x_j - x_i|$ (Eq. 1).

# %%
from collections import defaultdict

import matplotlib.pyplot as plt
import numpy as np

import jamkit
from jamkit.plot import draw_packing
from jamkit.scenarios import loose

from _common import CFG, OUT, save

# %% [markdown]
# ## A loose start
#
# `loose(n, seed)` places bidisperse disks (half small, $r_S = 0.5$; half big, $r_B = 0.7$) at random
# without overlaps, at $\rho_V = 0.4$ in a circular container.

# %%
n = CFG["n_watch"]
space = jamkit.Space(loose(n, seed=3))
print(space)

# %% [markdown]
# ## The handlers
#
# We only count: for every recorded state (keyed by its $\rho_V$), how many disk–disk and wall
# contacts began and ended. The `jammed` handler keeps the first jammed packing for a picture.

# %%
began = defaultdict(int)
ended = defaultdict(int)
snapshots = {}


@space.on("contact_began")
def on_began(event):
    began[round(event.packing.rho_v, 6)] += event.count


@space.on("contact_ended")
def on_ended(event):
    ended[round(event.packing.rho_v, 6)] += event.count


@space.on("jammed")
def on_jammed(event):
    m = event.measures
    print(f"jammed at rho_V = {event.packing.rho_v:.4f}: Z = {m['z']:.2f}, P* = {m['p_star']:.2e}, "
          f"{m['n_rattlers']} rattlers")
    snapshots["first jammed"] = event.packing


# %% [markdown]
# ## Compress
#
# Every state the compression records is also returned, with its measurements (`state.measures`,
# the keys of `jamkit.measure`).

# %%
states = space.compress_to(0.95, d_rho=CFG["d_rho_watch"])
rho = np.array([s.rho_v for s in states])
z = np.array([s.measures["z"] for s in states])
n_contacts = np.array([s.measures["n_contacts"] + s.measures["n_wall_contacts"] for s in states])
n_began = np.array([began.get(round(r, 6), 0) for r in rho])
n_ended = np.array([ended.get(round(r, 6), 0) for r in rho])
jam = int(np.argmax(n_contacts > 0))
snapshots["just below jamming"] = states[jam - 1].packing
snapshots["final"] = states[-1].packing
space.close()  # ends the open contacts (contact_ended for each of them)

# %%
fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(6, 5.5), sharex=True)
ax1.plot(rho, n_contacts, "k.-", lw=1, label="open contacts (disk–disk + wall)")
ax1.set(ylabel="contacts")
ax1.legend(loc="upper left")
w = 0.8 * CFG["d_rho_watch"]
ax2.bar(rho, n_began, width=w, color="tab:green", label="began in this step")
ax2.bar(rho, -n_ended, width=w, color="tab:red", label="ended in this step")
ax2.axhline(0, color="k", lw=0.6)
ax2.set(xlabel=r"$\rho_V$", ylabel="contact events", xlim=(rho[jam] - 0.1, rho[-1] + 0.01))
ax2.legend(loc="upper right")
for ax in (ax1, ax2):
    ax.axvline(rho[jam], color="grey", ls="--", lw=0.8)
fig.suptitle(f"{n} disks compressed in steps of d_rho = {CFG['d_rho_watch']}")
save(fig, "00_contacts_forming.png")

# %% [markdown]
# ## Pictures of the packing
#
# `jamkit.plot.draw_packing` draws small disks blue, big ones orange, rattlers (disks held by fewer
# than three contacts) grey, and each contact as a red line whose width is proportional to its
# normal force.

# %%
OUT.mkdir(parents=True, exist_ok=True)
for label in ("just below jamming", "first jammed", "final"):
    p = snapshots[label]
    name = "00_packing_" + label.replace(" ", "_") + ".png"
    with plt.rc_context({"axes.grid": False}):
        draw_packing(p, OUT / name, title=f"{label}: rho_V = {p.rho_v:.4f}", dpi=90)
    print(f"[figure] {OUT / name}")

# %%
print(f"\nN = {n}: jamming between rho_V = {rho[jam - 1]:.4f} and {rho[jam]:.4f}; "
      f"{n_began[jam]} contacts began in that one step.")
print(f"Z at the first jammed state = {z[jam]:.2f}, at rho_V = {rho[-1]:.2f}: Z = {z[-1]:.2f}")
print(f"contacts that began after jamming: {n_began[jam + 1:].sum()}, ended: {n_ended[jam + 1:].sum()}")

# %% [markdown]
# ## What to look for
#
# * **Nothing, then everything.** Below jamming the relaxation always finds room: the disks move
#   apart and no contact survives. At jamming a whole network of contacts appears in a single step,
#   and the packing can bear a pressure. This is the jamming transition that Fig. 2 shows in $P^*$.
# * **Contacts keep changing above jamming.** Each step adds contacts, but some also end: the
#   relaxation rearranges the disks (non-affine motion). Fig. 4 and Fig. 5 compare this with an
#   affine compression, where the disks are not allowed to rearrange.
# * **Rattlers.** In the first jammed picture some disks are grey: they sit in cages of the network
#   without carrying force. They are counted in $Z$ (the paper's choice, Eq. 7).
#
# Try it: change the seed, `n`, or the step `d_rho`; register a `static` handler and print
# `event.report.steps` to see how long each relaxation takes.
