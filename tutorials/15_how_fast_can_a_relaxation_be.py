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
# # How fast can a relaxation be?
#
# Every state of the paper's compression is a static packing: the container shrinks by a little and
# the disks are moved until every force balances, $\max_i |F_i| \le 10^{-6}\,\bar f$ ($\bar f$ the mean
# contact force). jamkit does that with FIRE, which takes about a thousand steps per 0.1 % shrink of
# 2000 disks near jamming (measured by `python benchmarks/step_floor.py`, see benchmarks/README.md).
# Would a cleverer method need only a couple of hundred?
#
# Close to the static state $x^*$ the force is linear, $F(x) \approx -H\,(x - x^*)$, with $H$ the
# Hessian of the elastic energy. A method that only moves the disks along forces it has computed
# (scaled by the masses: gradient descent, heavy ball, conjugate gradients, FIRE) has, after $k$ force
# evaluations, its disks somewhere in
#
# $$x_0 + \mathrm{span}\{M^{-1}F_0,\ (M^{-1}H)\,M^{-1}F_0,\ \dots,\ (M^{-1}H)^{k-1}M^{-1}F_0\},$$
#
# a *Krylov space*. The smallest force anywhere in that space can be computed exactly (it is the
# MINRES residual of the linear problem), so there is a **floor**: the fewest force evaluations after
# which *any* such method could meet the stopping rule (`jamkit.relax.floor.krylov_floor`). How high is
# it? For a spectrum spread from $\lambda_{\min}$ to $\lambda_{\max}$, roughly
# $\tfrac12\sqrt{\lambda_{\max}/\lambda_{\min}}\,\ln(2 r_0/r_{\rm target})$: the soft modes of a packing
# near jamming ($\lambda_{\min} \to 0$) make every such method slow, whatever its parameters.
#
# The floor is proven for one fixed start, on the linearised problem, in the two metrics of
# `krylov_floor` (forces scaled by $M^{-1}$, or not). It does not cover a method that remembers earlier
# shrinks (a predictor, soft modes recycled), another scaling (a preconditioner; FIRE with two masses
# mixes the two metrics), the real shrink whose contacts open and close, or a method that solves with
# $H$.
#
# Below: one 0.1 % shrink at several densities. For each, FIRE's largest force after $k$ steps, the
# floor's bound on it, and FIRE on the *same shrink made linear* (started a thousand times closer to
# $x^*$, with a thousand times smaller tolerance: the same reduction of the force, but no contact opens
# or closes on the way).

# %%
import matplotlib.pyplot as plt
import numpy as np
from _common import SIZE, save

import jamkit
from jamkit import scenarios
from jamkit.constants import DEFAULT_TOL
from jamkit.protocols import scale_container
from jamkit.relax.floor import krylov_floor

#: Per size: disks and the densities of the static starts (rho_VC ~ 0.83 for these packings).
FLOOR = {
    "smoke": dict(n=120, rhos=(0.85, 1.2)),
    "small": dict(n=500, rhos=(0.85, 1.0, 1.2)),
    "paper": dict(n=2000, rhos=(0.85, 1.0, 1.2, 1.6)),
}[SIZE]
SHRINK = 0.999  # the 0.1 % radius shrink of one quasi-static step
LINEAR = 1e-3   # how much closer to x* the linear version starts (and how much smaller its tolerance)


# %%
def residual_history(start, steps, tol):
    """FIRE's max |F| / fbar after k steps, for k on a grid up to ``steps`` (FIRE is deterministic, so
    stopping it after k steps gives the state of the full relaxation at step k)."""
    ks = np.unique(np.geomspace(1, steps, 40).astype(int))
    return ks, np.array([jamkit.relax(start, tol=tol, max_steps=int(k), on_limit="flag")[1].residual for k in ks])


def against_floor(ax, start, steps, floor, fire_label, floor_label, style="C0-"):
    """FIRE's max |F| / fbar step by step from ``start`` on ``ax``, the floor's bound beside it and the
    stopping rule."""
    k, r = residual_history(start, steps, DEFAULT_TOL)
    ax.semilogy(k, r, style, label=fire_label)
    ax.semilogy(np.arange(len(floor.ratio_bound)), floor.ratio_bound, "k-", lw=1.5, label=floor_label)
    ax.axhline(DEFAULT_TOL, color="tab:red", ls=":", label="stopping rule, 1e-6")
    ax.set_xlabel("force evaluations (FIRE steps)")


shrinks = []
for rho in FLOOR["rhos"]:
    begin = scale_container(scenarios.dense(FLOOR["n"], rho, seed=0), SHRINK)
    static, rep = jamkit.relax(begin)
    floor = krylov_floor(begin, static)
    near = begin.replace(positions=static.positions + LINEAR * (begin.positions - static.positions))
    _, lin = jamkit.relax(near, tol=DEFAULT_TOL * LINEAR)
    shrinks.append(dict(rho=rho, begin=begin, near=near, fire=rep.steps, linear=lin.steps, floor=floor))

print(f"One 0.1 % shrink of N = {FLOOR['n']} frictionless disks, relaxed to max |F| <= 1e-6 fbar")
print(f"  {'rho_V':>6} {'FIRE':>6} {'FIRE, linear':>13} {'floor':>6} {'FIRE / floor':>13} {'linear / floor':>15}")
for s in shrinks:
    s["ratio"], s["linear_ratio"] = s["fire"] / s["floor"].steps, s["linear"] / s["floor"].steps
    print(f"  {s['rho']:6.2f} {s['fire']:6d} {s['linear']:13d} {s['floor'].steps:6d} {s['ratio']:13.2f} "
          f"{s['linear_ratio']:15.2f}")
linear_ratios = [s["linear_ratio"] for s in shrinks]
real_ratios = [s["ratio"] for s in shrinks]
print(f"FIRE / floor on the linear problem: {min(linear_ratios):.2f} to {max(linear_ratios):.2f}; "
      f"on the real shrink: {min(real_ratios):.2f} to {max(real_ratios):.2f}")

# %% [markdown]
# The left panel follows the loosest packing. No method of the floor's class (from this start, on the
# linear problem) can end up below the black curve,
# so none can stop before it crosses the tolerance. (The curve bounds the root-mean-square force per
# disk, and the largest force is at least that: at the start, when the wall pushes only the outer ring
# of disks, the largest force sits far above it.) FIRE on the linear problem (dashed) runs parallel to
# it, slower by the factor printed above ("FIRE / floor on the linear problem"): that is what a method
# pays for not knowing $H$. The real shrink (solid) starts
# the same way and then falls behind: contacts open and close while the packing settles into its new
# state, and every change alters $H$ under the method's feet. The right panel shows the three counts
# against density: the floor is highest near jamming, where the soft modes are softest.

# %%
fig, (ax, bx) = plt.subplots(1, 2, figsize=(10, 4))
s = shrinks[0]
against_floor(ax, s["begin"], s["fire"], s["floor"], "FIRE, the real shrink",
              "floor: no Krylov method below (linear problem)")
kl, rl = residual_history(s["near"], s["linear"], DEFAULT_TOL * LINEAR)
ax.semilogy(kl, rl / LINEAR, "C0--", label="FIRE, the same shrink made linear (x 1/1e-3)")
ax.set_ylabel(r"max $|F|$ / $\bar f$")
ax.set_title(fr"$\rho_V$ = {s['rho']:g}, N = {FLOOR['n']}", fontsize=10)
ax.legend(fontsize=8)
rhos = [s["rho"] for s in shrinks]
bx.plot(rhos, [s["fire"] for s in shrinks], "C0o-", label="FIRE")
bx.plot(rhos, [s["linear"] for s in shrinks], "C0s--", label="FIRE, linear")
bx.plot(rhos, [s["floor"].steps for s in shrinks], "ko-", label="floor")
bx.set_yscale("log")
bx.set_xlabel(r"$\rho_V$ of the static start")
bx.set_ylabel("force evaluations per 0.1 % shrink")
bx.legend(fontsize=8)
save(fig, "15_how_fast_can_a_relaxation_be.png")

# %% [markdown]
# What to take away:
#
# * The number of steps a relaxation needs is set by the packing (its softest modes and how many
#   contacts change), not only by the integrator. As long as the contacts do not change, FIRE needs
#   the printed "FIRE / floor on the linear problem" times the steps of the best any method of the floor's
#   class could do on the linear problem from the same start.
# * Beating the floor needs $H$ itself: Newton's method solves with it in one step per iteration, at the
#   price of a sparse factorisation (a few hundred FIRE steps' worth at N = 2000, benchmarks/README.md).
#   jamkit uses it to finish relaxations close to jamming, where FIRE is slowest (`jamkit.newton`).
# * `python benchmarks/step_floor.py` repeats this at N = 500 to 20000: the floor grows as
#   $N^{1/2}$ (the slowest elastic mode of a disk of radius $R \propto N^{1/2}$), FIRE on the real shrinks
#   faster, because larger packings rearrange more.

# %% [markdown]
# ## With friction
#
# A frictional contact is a normal spring and a tangential one, capped by Coulomb's $\mu K_n u$
# (Eqs. 1-4), and each disk gains a third degree of freedom, the arc $s = r\theta$ it has turned. The
# force is no longer the gradient of an energy, and the state carries the tangential springs, not the
# angles. But while no contact slides, it is again linear near the static state,
# $F \approx -K\,(q - q^*)$, with $K$ the *sticking stiffness* (`jamkit.relax.floor.sticking_stiffness`:
# the kernel's own forces differentiated with the Coulomb cap lifted). $K$ is slightly non-symmetric (a
# stressed spring turns with its contact), so the smallest force in the Krylov space is GMRES's, not
# MINRES's; `krylov_floor` computes it the same way for a frictional shrink, with the stopping rule
# bounding each disk's force and its torque $/\,r$.

# %%
rough = scale_container(scenarios.dense(FLOOR["n"], FLOOR["rhos"][0], seed=0, mu=0.5), SHRINK)
rough_static, rough_rep = jamkit.relax(rough)
rough_floor = krylov_floor(rough, rough_static)
print(f"One 0.1 % shrink of N = {FLOOR['n']} disks with mu = 0.5 at rho_V = {FLOOR['rhos'][0]:g}: "
      f"FIRE {rough_rep.steps} steps, floor {rough_floor.steps}, FIRE / floor {rough_rep.steps / rough_floor.steps:.2f}")

fig, ax = plt.subplots(figsize=(5.2, 4))
against_floor(ax, rough, rough_rep.steps, rough_floor, r"FIRE, $\mu$ = 0.5", "floor of the sticking stiffness",
              "C1-")
ax.set_ylabel(r"max $|F|$, $|\tau|/r$ / $\bar f$")
ax.set_title(fr"$\mu$ = 0.5, $\rho_V$ = {FLOOR['rhos'][0]:g}, N = {FLOOR['n']}", fontsize=10)
ax.legend(fontsize=8)
save(fig, "15_how_fast_with_friction.png")

# %% [markdown]
# A frictional packing at the same density is far stiffer than a frictionless one (it jammed at a
# lower density, $\rho_{VC}(\mu)$ falls with $\mu$), so its floor is lower, and only a few contacts
# change in a shrink. The line above prints FIRE's distance from its floor ("FIRE / floor");
# `python benchmarks/step_floor.py --mu 0.5` measures it at N = 2000 and 5000 (benchmarks/README.md).
# Beating the floor needs $K$ itself, and one sparse factorisation of $K$ costs more than FIRE's whole
# relaxation at N = 2000.
