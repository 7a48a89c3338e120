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
from _common import CFG, OUT, SIZE, save

import jamkit
from jamkit.measure import contacts, rattlers
from jamkit.plot import draw_packing, max_force
from jamkit.scenarios import loose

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
# than three contacts) grey, and each contact as a red bar whose width is proportional to its
# normal force. Each picture scales the bars to its own largest force, drawn 0.1 d_S wide; the
# scale bar under the picture says how much force that is. Compare the first jammed state with the
# final one (the cell prints both scales): the same width stands for a much smaller force. To put
# several pictures on one scale, pass `force_scale=` (the movie of tutorial 14 does, for all its
# frames); on the scale of the final state the first jammed network would be invisible, so little
# force does it carry.

# %%
OUT.mkdir(parents=True, exist_ok=True)
for label in ("just below jamming", "first jammed", "final"):
    p = snapshots[label]
    name = "00_packing_" + label.replace(" ", "_") + ".png"
    draw_packing(p, OUT / name, title=f"{label}: rho_V = {p.rho_v:.4f}", dpi=90)
    print(f"force scale of {label!r}: {max_force(p):.2g} K_n d_S")
    print(f"[figure] {OUT / name}")

# %%
print(f"\nN = {n}: jamming between rho_V = {rho[jam - 1]:.4f} and {rho[jam]:.4f}; "
      f"{n_began[jam]} contacts began in that one step.")
print(f"Z at the first jammed state = {z[jam]:.2f}, at rho_V = {rho[-1]:.2f}: Z = {z[-1]:.2f}")
print(f"contacts that began after jamming: {n_began[jam + 1:].sum()}, ended: {n_ended[jam + 1:].sum()}")

# %% [markdown]
# ## Jammed, then unjammed again?
#
# Look closely at the top panel. In the default size ('small': N = 150, steps of 0.005) the open
# contacts go **289 → 0 → 295** at ρ_V = 0.805 → 0.810 → 0.815: the packing jams, *unjams* when it
# is squeezed further, and jams again one step later. A class will ask how squeezing can take the
# contacts away. It is not a counting bug; the cell below checks the three facts that explain it
# (in the smallest size the run may not unjam at all; then it says so):
#
# 1. **The state at 0.805 is really jammed**: it is static, carries a pressure, and its
#    non-rattler disks have a few contacts *more* than the 2N' − 1 that make N' frictionless disks
#    rigid in a circular container (2 degrees of freedom per disk, minus the free rotation of the
#    whole packing). But it is barely rigid: its pressure is small and its overlaps are of order
#    1e-3 d_S.
# 2. **The next step is a big kick for such a fragile state**: the wall moves in by tens of times the
#    mean overlap in one go (the paper's non-affine protocol keeps the disks where they are and moves
#    only the wall). The outer disks are pushed deep into their neighbours, and the relaxation has to
#    absorb that.
# 3. **Where the relaxation ends depends on how it walks.** FIRE, jamkit's default, is an
#    inertial minimiser: the disks gather speed downhill and can coast over low ridges of the energy
#    landscape. Here they coast into a configuration with no overlap at all — at ρ_V = 0.810 the
#    disks *can* still be arranged without touching; the 0.805 packing had jammed in one of the
#    arrangements that happen to lock early. L-BFGS, which takes no inertia along, relaxes the same
#    step into the nearby jammed minimum.
#
# So the jamming density of a finite packing is not a single number fixed by ρ_V: it depends on the
# path (here the step size and the minimiser), and near jamming both jammed and unjammed
# configurations exist at the same density. That is why the paper defines ρ_VC per packing and
# averages its curves at equal Δρ_V = ρ_V − ρ_VC, and why jamkit locates ρ_VC by recompressing
# the last unjammed state in ever smaller steps (`find_jamming_point`).

# %%
unjams = [k for k in range(jam, len(states) - 2) if n_contacts[k] > 0 and n_contacts[k + 1] == 0]
if not unjams:
    print(f"size {SIZE!r}: this run never unjams after jamming (at size 'small' it does, once).")
for k in unjams[:1]:
    path = (k, k + 1, k + 2)
    print("open contacts " + " -> ".join(str(n_contacts[i]) for i in path) + " at rho_V = "
          + " -> ".join(f"{rho[i]:.3f}" for i in path))
    fragile = states[k].packing
    c = contacts(fragile)
    rat = rattlers(fragile, c)
    n_live = int((~rat).sum())
    n_live_contacts = int(np.sum(~rat[c.pairs[:, 0]] & ~rat[c.pairs[:, 1]]) + np.sum(~rat[c.wall_index]))
    print(f"1. at rho_V = {rho[k]:.3f}: P* = {states[k].measures['p_star']:.1e}; {n_live_contacts} contacts between "
          f"the {n_live} non-rattlers, {n_live_contacts - (2 * n_live - 1)} more than 2N' - 1 = {2 * n_live - 1}")
    wall_step = fragile.boundary.radius - states[k + 1].packing.boundary.radius
    print(f"2. the next step moves the wall in by {wall_step:.4f} d_S = {wall_step / c.u.mean():.0f} x the mean "
          f"overlap {c.u.mean():.1e} d_S")
    for method in ("fire", "lbfgs"):
        redo = list(jamkit.compress(fragile, rho[k + 1], rho[k + 1] - rho[k], method=method))[-1]
        m = redo.measures
        print(f"3. the same step relaxed by {method:5s}: {m['n_contacts'] + m['n_wall_contacts']:3d} contacts, "
              f"P* = {m['p_star']:.1e}")

# %% [markdown]
# ## What to look for
#
# * **Nothing, then everything.** Below jamming the relaxation always finds room: the disks move
#   apart and no contact survives. At jamming a whole network of contacts appears in a single step,
#   and the packing can bear a pressure. This is the jamming transition that Fig. 2 shows in $P^*$.
#   Near jamming the network is fragile and can give way again, as above.
# * **Contacts keep changing above jamming.** Each step adds contacts, but some also end: the
#   relaxation rearranges the disks (non-affine motion). Fig. 4 and Fig. 5 compare this with an
#   affine compression, where the disks are not allowed to rearrange.
# * **Rattlers.** In the first jammed picture some disks are grey: they sit in cages of the network
#   without carrying force. They are counted in $Z$ (the paper's choice, Eq. 7).
#
# Try it: change the seed, `n`, or the step `d_rho`; register a `static` handler and print
# `event.report.steps` to see how long each relaxation takes; compress with `method="lbfgs"` and see
# whether the packing still unjams. Tutorial 14 pours a pile under gravity and makes a movie of it
# jamming.
