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
# # 14 — Pour and squeeze: watch a packing jam
#
# A classroom version of the paper's experiment, written the way a pymunk user would write it:
# bodies and circles added to a `Space`, gravity, air drag (`space.damping`), and `on_collision`
# callbacks that count the contacts. We pour bidisperse disks into the circular container, let
# them settle into a pile, switch gravity off and squeeze the container until the pile jams.
#
# | pymunk | jamkit |
# |---|---|
# | `pymunk.Space()` | `jamkit.Space(boundary=jamkit.CircularWall(radius=R))` — the container is the boundary |
# | `pymunk.Body(mass, moment)`, `pymunk.Circle(body, r)` | `jamkit.Body()`, `jamkit.Circle(body, r)` (mass π r², moment m r²/2 by default) |
# | `space.add(body, circle)` | the same |
# | `space.gravity`, `space.damping` | the same (damping: fraction of velocity kept per time unit) |
# | `space.on_collision(begin=f, separate=g)` | the same, `f(arbiter, space, data)` |
# | `space.step(dt)` | the same; contacts are soft springs (overlap u, force K_n u) |
# | `space.debug_draw(DrawOptions(ax))` | `space.debug_draw(ax)`; `jamkit.live.LiveView(space)` redraws in place |
#
# Units: small-disk diameter d_S = 1, disk mass π r², contact stiffness K_n = 1, so the time unit is
# t0 = sqrt(m_S / K_n) ≈ 0.89. See `docs/pymunk.md` for every difference.

# %%
import matplotlib.pyplot as plt
import numpy as np
from _common import CFG, OUT, SIZE, save

import jamkit
from jamkit.animate import Curves, animate_packings
from jamkit.live import LiveView
from jamkit.plot import draw_packing, max_force

# %% [markdown]
# ## Build the scene, pymunk style
#
# Half small disks (r = 0.5), half big ones (r = 0.7), in random order, on a jittered grid in the
# upper half of a container sized so that the disks fill 40 % of it ($\rho_V = 0.4$). The contacts
# lose energy at each bounce (restitution e = 0.3).

# %%
n = CFG["n_watch"]
rng = np.random.default_rng(7)
radii = jamkit.bidisperse_radii(n, seed=7)
R = float(np.sqrt(np.sum(radii**2) / 0.4))  # rho_V = sum r^2 / R^2 = 0.4
pitch = 1.5  # grid spacing, > the big diameter 1.4: no overlaps at the start
xs = np.arange(-R, R, pitch)
grid = np.array([(x, y) for y in np.arange(R - 1.0, -R, -pitch) for x in xs
                 if np.hypot(x, y) < R - 0.8])[:n]
grid += rng.uniform(-0.04, 0.04, grid.shape)

space = jamkit.Space(boundary=jamkit.CircularWall(radius=R), law=jamkit.LinearContact.with_restitution(0.3))
for (x, y), r in zip(grid, radii):
    body = jamkit.Body()
    body.position = (x, y)
    space.add(body, jamkit.Circle(body, r))
space.gravity = (0.0, -0.01)
space.damping = 0.9
print(space, f"container radius R = {R:.2f} d_S")

# %% [markdown]
# ## Count contacts with `on_collision`
#
# `begin` runs when two shapes start to overlap, `separate` when they stop; the two always come in
# pairs, so a set of touching pairs stays exact. Contacts with the container have `space.wall` as the
# second shape.

# %%
touching = set()
history = {"begin": 0, "separate": 0}


def begin(arbiter, space, data):
    touching.add(arbiter.shapes)
    history["begin"] += 1


def separate(arbiter, space, data):
    touching.discard(arbiter.shapes)
    history["separate"] += 1


space.on_collision(begin=begin, separate=separate)

# %% [markdown]
# ## Pour
#
# `LiveView` redraws the space in place in a notebook while it steps (in a script it draws
# off-screen). The force lines keep the scale of the first frame with contacts, so they thicken as
# the pile grows.

# %%
dt, steps_per_frame = 0.1, 40  # dt well below the stable bound 2/omega_max ~ 1 t0 of a soft contact
frames = 30 if SIZE == "smoke" else 60
view = LiveView(space)
t, n_touch, kinetic = [], [], []
for _frame in range(frames):
    space.step(dt, steps_per_frame)
    view.update()
    v = space.packing.velocities
    t.append(space.time)
    n_touch.append(len(touching))
    kinetic.append(0.5 * float(np.sum(space.packing.masses * np.sum(v**2, axis=1))))
poured = space.packing
c = space.contacts
print(f"after t = {space.time:.0f}: {len(touching)} contacts counted by on_collision ({history['begin']} began, "
      f"{history['separate']} ended); jamkit.measure counts {c.n_contacts} disk-disk + {c.wall_index.size} wall; "
      f"kinetic energy {kinetic[-1]:.2e}")

# %%
fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(6, 4.5), sharex=True)
ax1.plot(t, n_touch, "k.-")
ax1.set(ylabel="contacts (on_collision)")
ax2.semilogy(t, kinetic, "k.-")
ax2.set(xlabel="time (K_n = 1, m = π r²; t0 = 0.89)", ylabel=r"kinetic energy / $K_n d_S^2$")
fig.suptitle("pouring under gravity")
save(fig, "14_pouring.png")

# %% [markdown]
# ## Squeeze
#
# Gravity off; now the container shrinks in steps of $d\rho_V$ and the disks are relaxed to static
# equilibrium after each step (`space.compress_to`, the paper's protocol). The relaxation removes the
# weight's overlaps first, so the loose pile carries no force until it jams.
#
# The squeeze uses the paper's contact law: the same springs, without the dashpots that made the pour
# lose energy at each bounce. A static packing is at rest, where a dashpot exerts no force, so they
# change no state; but on the way FIRE (the relaxation, which speeds disks up while the forces point
# their way) fights them. Far from jamming that costs little, but just below jamming, where the last
# overlaps must leave through a nearly rigid pile, a relaxation with the dashpots did not reach
# equilibrium in 400 000 steps; without them every step takes about a thousand or fewer. So the
# poured pile goes into a new `Space` with `jamkit.LinearContact()` (no gravity there), and our
# `on_collision` callbacks with it.

# %%
space = jamkit.Space(poured.replace(law=jamkit.LinearContact()))
touching.clear()
space.on_collision(begin=begin, separate=separate)
states = space.compress_to(0.9, d_rho=CFG["d_rho_watch"])
rho = np.array([s.rho_v for s in states])
p_star = np.array([s.measures["p_star"] for s in states])
z = np.array([s.measures["z"] for s in states])
jam = int(np.argmax(p_star > jamkit.constants.ZERO_PRESSURE))
print(f"jammed at rho_V = {rho[jam]:.4f} (Z = {z[jam]:.2f}); at rho_V = {rho[-1]:.2f}: Z = {z[-1]:.2f}, "
      f"P* = {p_star[-1]:.3g}; on_collision counts {len(touching)} touching pairs (wall included), jamkit.measure "
      f"{states[-1].measures['n_contacts']} disk-disk + {states[-1].measures['n_wall_contacts']} wall contacts")

# %% [markdown]
# ## The movie
#
# One frame per state, beside the $P^*$ and $Z$ curves. Every frame has the same force scale (the
# largest force of the densest frame is drawn 0.1 d_S wide, the scale bar says how much that is), so
# the force chains that appear at jamming start thin and thicken as the pressure grows. Open the GIF
# in a browser or a slide.

# %%
every = 2 if SIZE == "smoke" else 1
frames = [s.packing for s in states[jam - 3:][::every]] if jam >= 3 else [s.packing for s in states[::every]]
frame_rho = np.array([p.rho_v for p in frames])
movie = animate_packings(frames, OUT / "14_squeeze.gif", fps=4,
                         curves=Curves(rho - rho[jam], p_star, z, frame_rho - rho[jam]), dpi=60)
print(f"[movie] {movie} ({len(frames)} frames)")
ref = max_force(states[-1].packing)
# Same force scale for both pictures; the rattler rule (< 3 contacts) is for static packings without
# gravity, so the poured pile is drawn without it.
for label, p, rattlers in (("poured", poured, False), ("squeezed", states[-1].packing, True)):
    draw_packing(p, OUT / f"14_{label}.png", force_scale=ref, dpi=80, rattlers=rattlers,
                 title=f"{label}: rho_V = {p.rho_v:.3f}")
    print(f"[figure] {OUT / f'14_{label}.png'}")

# %% [markdown]
# ## What to look for
#
# * **Pouring** makes a pile whose contacts are held by gravity: the weight of the disks above
#   presses the lower ones together. Switch gravity off and relax, and those contacts open: a pile at
#   $\rho_V = 0.4$ is far from jammed.
# * **Jamming** happens in one step of the squeeze: a contact network spanning the container appears,
#   and $P^*$ jumps from zero. On the fixed force scale the first jammed frame shows thin lines: the
#   packing is barely rigid.
# * **Try it**: change `space.damping`, the restitution, or pour from higher up; register a
#   `post_solve` callback and sum `arbiter.force` to get the force the pile exerts on the wall.
