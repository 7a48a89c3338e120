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
# # 16 — A pymunk scene at pymunk's scale: why soft disks need no tuning
#
# If you know pymunk, you can write a jamkit scene without learning anything new:
# `import jamkit as pymunk` and pymunk's own numbers (pixels, masses of 10, g = 900 px/s², a step of
# 1/60 s). This tutorial builds a small hopper from static segments, pours balls into it, and looks
# at what makes that work with *soft* disks, the kind of contact the paper's jamming physics needs.
#
# The paper's law is a spring, $f_n = K_n u$. With $K_n = 1$ a ball of mass 10 hitting the floor at
# 1000 px/s would sink by $v\sqrt{m/K_n} \approx 3000$ px: it would fall through. The Space picks the
# spring from the scene instead, as Box2D v3 does: a **contact frequency** $\omega_c$ from the fastest
# speed the scene can reach and the smallest radius, and each pair's stiffness $k = m_\text{eff}\,\omega_c^2$
# from its masses (`docs/pymunk.md` derives the rule).

# %%
import matplotlib.pyplot as plt
import numpy as np
from _common import SIZE, save

import jamkit as pymunk
import jamkit.matplotlib_util
from jamkit.soft.rule import SoftContact

N_BALLS = {"smoke": 12, "small": 30, "paper": 60}[SIZE]
SECONDS = {"smoke": 2.5, "small": 5.0, "paper": 8.0}[SIZE]
R, MASS, G, DT = 12.0, 10.0, 900.0, 1 / 60

# %% [markdown]
# ## The scene: a hopper of four static segments
#
# Segments are pymunk's rounded lines; they hang on the Space's `static_body`. Each shape has its own
# `elasticity` and `friction`, and a contact takes the products of its two shapes' values (pymunk's rule).

# %%
space = pymunk.Space()
space.gravity = (0.0, -G)
walls = [((-150, 300), (-25, 120)), ((150, 300), (25, 120)),   # the funnel
         ((-150, 0), (150, 0)), ((-150, 0), (-150, 120)), ((150, 0), (150, 120))]   # the bin below
for a, b in walls:
    seg = pymunk.Segment(space.static_body, a, b, 2.0)
    seg.elasticity, seg.friction = 0.5, 0.6
    space.add(seg)

rng = np.random.default_rng(4)
for k in range(N_BALLS):
    body = pymunk.Body(MASS, pymunk.moment_for_circle(MASS, 0, R, (0, 0)))
    body.position = (rng.uniform(-100, 100), 330 + 2.2 * R * k)
    ball = pymunk.Circle(body, R * rng.uniform(1.0, 1.4))   # the paper's size ratio, 1 to 1.4
    ball.elasticity, ball.friction = 0.5, 0.6
    space.add(body, ball)
print(f"{space.n} balls and {len(space.shapes) - space.n} static segments")

# %% [markdown]
# ## Watching the contacts
#
# The callbacks are pymunk's. A bounce is shorter than a frame, so jamkit reports the contacts that
# touched at any of the step's substeps: `begin` and `separate` of one bounce can come in the same
# step. `arbiter.total_impulse` is what the contact gave during the step.

# %%
hits = {"balls": 0, "walls": 0}
strongest = [0.0]


def begin(arbiter, space, data):
    kind = "walls" if isinstance(arbiter.shapes[1], pymunk.Segment) else "balls"
    hits[kind] += 1
    strongest[0] = max(strongest[0], arbiter.total_impulse.length)


space.on_collision(begin=begin)
heights, times = [], []
for _ in range(int(SECONDS / DT)):
    space.step(DT)
    heights.append(float(np.mean(space.packing.positions[:, 1])))
    times.append(space.time)
print(f"after {space.time:.1f} s: {hits['walls']} hits on the walls, {hits['balls']} between balls, "
      f"the strongest impulse {strongest[0]:.0f} (mass x px/s)")

# %% [markdown]
# ## What the rule chose
#
# The numbers below are read off the Space: the contact frequency it chose, the substeps of one
# 1/60 s frame, and the deepest overlap that frequency allows at the speed it was built for
# (2 % of the smallest radius). A resting ball sinks by only $g/\omega_c^2$.

# %%
omega = space.contact_frequency
substeps = int(np.ceil(DT * omega * SoftContact().steps_per_contact / np.pi))
r_min = float(space.packing.radii.min())
x = space.packing.positions
d = np.hypot(*(x[:, None] - x[None, :]).transpose(2, 0, 1))
overlap = space.packing.radii[:, None] + space.packing.radii[None, :] - d
np.fill_diagonal(overlap, -np.inf)
print(f"omega_c = {omega:.0f} rad/s, {substeps} substeps per frame")
print(f"design overlap = {SoftContact().max_overlap * r_min:.3f} px; rest sink g / omega_c^2 = {G / omega**2:.2e} px")
print(f"deepest ball-ball overlap now: {max(overlap.max(), 0.0):.4f} px "
      f"({max(overlap.max(), 0.0) / r_min:.2%} of the smallest radius)")
print(f"fastest ball now: {np.hypot(*space.packing.velocities.T).max():.1f} px/s")

# %% [markdown]
# ## Did the funnel jam?
#
# The funnel's neck is 50 px wide, about two ball diameters. Balls that are still in the funnel when
# the pour has stopped (above the neck, y > 120 px, and at rest) are held by an **arch**: a chain of
# contacts from one wall to the other that carries the weight above it, the hopper's version of the
# jammed packings of the paper.

# %%
y = space.packing.positions[:, 1]
in_funnel = int(np.sum(y > 120))
print(f"{in_funnel} of {space.n} balls held in the funnel, {space.n - in_funnel} in the bin")

# %% [markdown]
# ## The picture
#
# `space.debug_draw(jamkit.matplotlib_util.DrawOptions(ax))` draws through pymunk-style drawing options
# (pymunk's own `pymunk.pygame_util.DrawOptions` works too).

# %%
fig, (ax, ax2) = plt.subplots(1, 2, figsize=(10, 4.2), gridspec_kw={"width_ratios": [1.1, 1]})
space.debug_draw(jamkit.matplotlib_util.DrawOptions(ax))
ax.set_aspect("equal")
ax.set(xlim=(-170, 170), ylim=(-10, 340), title=f"{space.n} balls after {space.time:.1f} s", xlabel="px",
       ylabel="px")
ax2.plot(times, heights)
ax2.set(xlabel="time (s)", ylabel="mean ball height (px)", title="pouring into the bin")
save(fig, "16_pymunk_scene.png")

# %% [markdown]
# ## Try it
#
# * Change `seg.elasticity` and watch the pour take longer to settle.
# * Give the bin a moving floor: a `pymunk.Body(body_type=pymunk.Body.KINEMATIC)` with a velocity,
#   carrying a `Segment`.
# * Compare with pymunk itself: replace `import jamkit as pymunk` by `import pymunk` (pymunk has no
#   `space.packing`; read `body.position` instead). `benchmarks/pymunk_side_by_side.py` lists what
#   still differs, measured.
