"""Named tolerances and defaults, with units, in one place: the library's signatures, RunParams and the
command line's options all read their defaults here (tests/test_defaults.py holds them to it).

Units (see README): small-disk diameter d_S = 1 (r_S = 0.5), areal mass density 1 (m = pi r^2),
time unit t0 = sqrt(m_S / K_n) with m_S the smallest disk mass.
"""

from __future__ import annotations

#: Default equilibrium tolerance: max |net force| (and |torque|/r) over the mean contact force.
DEFAULT_TOL = 1e-6

#: Volume density rho_V of the random loose start (no overlaps) that compressions begin from: below
#: the placement limit jamkit.scenarios.RSA_LIMIT = 0.5 with room to spare (random sequential addition
#: slows sharply near it), and far below jamming (rho_VC ~ 0.84), so the start is unjammed.
LOOSE_RHO = 0.4
#: Default relaxation method (a name of jamkit.relax.METHODS), compression protocol (of
#: jamkit.protocols.PROTOCOLS) and boundary (of jamkit.boundary.BOUNDARIES): FIRE relaxes
#: frictionless and frictional packings alike (L-BFGS needs mu = 0; damped dynamics is the paper's DEM process);
#: nonaffine compression in a circular wall is the paper's set-up.
DEFAULT_METHOD = "fire"
DEFAULT_PROTOCOL = "nonaffine"
DEFAULT_BOUNDARY = "circle"
#: Default compression step in rho_V (RunParams.d_rho, Space.compress_to): the paper's resolution of
#: its curves away from jamming.
D_RHO = 0.005
#: A compression run's defaults (RunParams, hence `jamkit compress` and `jamkit ensemble`): N disks, and a
#: range of rho_V from below jamming for every mu (frictional packings jam near 0.72-0.77, frictionless near
#: 0.81-0.83 at these N) to Delta rho_V ~ 0.4 above it.
RUN_N = 500
RUN_RHO_START = 0.70
RUN_RHO_END = 1.2
#: Width in rho_V to which a run's jamming bracket is bisected (RunParams.jamming_precision,
#: find_jamming_point's precision); JAMMING_MAX_HALVINGS (jamkit.protocols) may stop it earlier.
JAMMING_PRECISION = 1e-4
#: A run with at least this many disks bisects its jamming bracket on a second thread as soon as the
#: bracket is known, while its compression goes on (jamkit.runs.background; same bits as in line). At
#: N = 2000 the bisection is ~5 s of the paper run's ~22; below ~500 disks it is under a second and the
#: two threads would mostly contend for the GIL in the Python between compiled loops.
JAMMING_BACKGROUND_MIN_DISKS = 500
#: `jamkit demo`: a compression small enough for about a minute on a laptop (most of it numba's first
#: compilation), through jamming to Delta rho_V ~ 0.3.
DEMO_N = 300
DEMO_SEED = 1
DEMO_RHO_START = 0.70
DEMO_RHO_END = 1.10
DEMO_D_RHO = 0.01
#: The paper's mixture: big-to-small radius ratio lambda = r_B / r_S and number fraction k_B of big disks.
SIZE_RATIO = 1.4
BIG_FRACTION = 0.5
#: Default density rho_V of a random overlapping start (the fixed-density quench): above jamming
#: (rho_VC ~ 0.84), so that its relaxation ends jammed.
OVERLAP_RHO = 0.9

#: The force floor of a relaxation, the criterion for packings without a force scale. Where the packing
#: has one (jammed: the mean contact force f_bar > 0 converges), the criterion is relative, max |F| <=
#: tol f_bar. Below jamming f_bar -> 0 with the overlaps and the ratio is undefined; a packing then counts
#: as relaxed once its largest residual force reaches round-off: positions of magnitude L (the box side
#: or the container radius, d_S) carry an error ~ eps L, so each contact force carries ~ K_n eps L and a
#: disk's net force the sum of z such errors. Measured at the exact minimum (Newton-converged, periodic
#: N = 128, P* = 1e-7): max |F| = 1.6 eps L K_n. The floor is
#:
#:     floor = min(FORCE_FLOOR, FORCE_FLOOR_ROUNDOFF * eps * L) * K_n,
#:
#: 10x that round-off, so it is reachable, and far below the tol f_bar of any packing with P* >~ 1e-8
#: (f_bar ~ 1.2 P* K_n d_S: 1.2e-14 K_n at tol 1e-6 and P* = 1e-8, against 16 eps L = 1.1e-13 at L = 30;
#: at P* = 1e-7 the relative criterion decides up to L ~ 30, N ~ 700). FORCE_FLOOR (units K_n d_S) is the
#: old absolute floor, kept as an upper bound: 1e-11 is ~100x the round-off of positions of order 50.
FORCE_FLOOR = 1e-11
FORCE_FLOOR_ROUNDOFF = 16.0

#: Which overlaps are force-bearing contacts (jamkit.measure.contact_cut). With u_mean the mean overlap
#: above round-off (u > CONTACT_ROUNDOFF eps L), a packing has a force scale when u_mean > ZERO_PRESSURE
#: d_S (f_bar ~ 1.2 P* K_n d_S, measured: so P* >~ 1e-8, the jammed side), and then the cut is
#:
#:     u_cut = max(CONTACT_ROUNDOFF * eps * L, min(CONTACT_OVERLAP, CONTACT_FORCE_FRACTION * u_mean));
#:
#: without one (unjammed) it is CONTACT_OVERLAP.
#: * CONTACT_OVERLAP (d_S): the absolute cut where forces are large, and below jamming. Jammed packings
#:   near jamming (delta rho_V ~ 1e-4) have <u> ~ 3e-5 d_S and a force distribution flat near zero, so
#:   this drops a fraction ~ 1e-9 / 3e-5 ~ 3e-5 of real contacts. Unjammed leftovers of the force floor
#:   sit far below it (measured <= 700 eps L ~ 4e-12 d_S, frictional; <= 50 eps L frictionless).
#: * As P* -> 0 a fixed cut drops real contacts (at P* = 1e-8, <u> ~ 1e-8: a tenth of them; the cause of
#:   the hypostatic N = 1024 packing of issue 9), so the cut follows the force scale:
#:   CONTACT_FORCE_FRACTION = 1e-4 is 100x the default tol, above the contact force a relaxation to tol
#:   can leave on a one-contact rattler (<= tol f_bar), and drops a fraction <~ 1e-4 of real contacts
#:   (weak forces are rarer still: P(f) ~ f^theta with theta > 0 near jamming).
#: * CONTACT_ROUNDOFF: overlaps below 160 eps L (1.1e-12 d_S at L = 30, 10x the force floor's length
#:   16 eps L) are round-off and never count.
CONTACT_OVERLAP = 1e-9
CONTACT_FORCE_FRACTION = 1e-4
CONTACT_ROUNDOFF = 160.0

#: Reduced pressure P* below which a relaxed state counts as unjammed ("zero pressure"). A relaxed
#: unjammed state carries overlaps at the force floor (P* <~ 1e-12 with the round-off floor, and 0
#: once contact_cut drops its leftovers); the first jammed states of a run with d rho_V >= 1e-4 have
#: <U> ~ 3e-5 and P* ~ 1e-5. 1e-8 sits between with decades of margin on either side.
ZERO_PRESSURE = 1e-8

#: Verlet skin, in units of d_S (0.2 r_S). Pairs closer than r_i + r_j + SKIN are listed; the list is
#: rebuilt once some disk has moved more than SKIN / 2 since the last build.
SKIN = 0.1

#: Relaxations of packings with at least this many disks run with the disks numbered along a Morton
#: curve (jamkit.system, System.for_relaxation), smaller ones in the packing's own order. Below it the
#: arrays fit in cache and the sort gains nothing measurable (benchmarks/reorder.py).
REORDER_MIN_N = 20_000

#: Relaxations of packings with at least this many disks run FIRE's compiled segment in two
#: chunks of disks on numba's threads (jamkit.kernels.numba_fast.fire_segment, ``I_CHUNKS`` = 2): the
#: crossover measured by benchmarks/threads.py. Not below REORDER_MIN_N: the chunks own contiguous index
#: ranges, which are compact in space only in Morton order (otherwise half the pairs cross). The bits
#: depend on the chunks, not on the threads: a run gives the same states with 1 or 2 threads.
THREADS_MIN_N = 20_000

#: FIRE parameters (Bitzek et al., PRL 97, 170201 (2006)); times in units of t0.
FIRE_DT0 = 0.05
#: Largest FIRE step, frictionless: 88 % of the tightest stable bound 2/omega_max we measured on N = 2000
#: packings up to rho_V = 1.6 (0.80 t0; 0.88 t0 near jamming). FIRE stalls from ~1.0 t0 on, and 0.5
#: t0 costs ~15 % more steps (benchmarks/kernels.py).
FIRE_DT_MAX = 0.7
#: Frictional scenes have the rotational degrees of freedom, whose tangential springs act through a
#: lever arm on a smaller inertia: 2/omega_max drops to 0.58-0.65 t0, so the cap is 0.5 t0.
FIRE_DT_MAX_FRICTIONAL = 0.5
#: Damped dynamics' default time step (velocity Verlet with dashpots and Cundall damping), units of t0.
DAMPED_DT = 0.3
#: Damped dynamics' default strengths (benchmarks/speed_vs_accuracy.py, N = 2000, tol 1e-6).
#: * CUNDALL_DAMPING (dimensionless, in [0, 1)): Cundall's local damping force -c |F| sign(v) per
#:   component. 0.7 is Cundall's own choice (PFC) and the fastest of 0.3 / 0.7 / 0.9 measured: 7.5k steps
#:   on a dense packing, 63k near jamming (0.3: 72k; 0.9: not in 100k); 0.3 under-damps and ends in
#:   another static state (P* off by 1e-2).
#: * VISCOUS_DAMPING_RATE (units 1/t0): global damping force -rate m v. 0.05 under-damps (6.1k steps, but
#:   another static state, P* off by 1e-2) and 2/t0 creeps (no 1e-6 in 100k steps); 0.5 lies between
#:   (33k steps on the dense packing): a safe default, not a fast one.
CUNDALL_DAMPING = 0.7
VISCOUS_DAMPING_RATE = 0.5
#: Default time steps are the caps above or STABILITY_SAFETY * 2/omega_max of the current pair list,
#: whichever is smaller (omega_max from jamkit.stability, re-evaluated at every pair-list rebuild). Why
#: 0.9: the bound is computed with the normals at the rebuild; until the next rebuild every disk moves
#: less than SKIN / 2, so a listed pair's normal turns by at most theta ~ SKIN / |x_ij| <= 0.1 / 0.8 ~
#: 0.12 rad. Each pair's term k b b^T of W then changes in norm by k |b|^2 sin(theta), so by Weyl's
#: inequality omega_max^2 moves by at most sin(theta) times W's block-Gershgorin row sum, which is
#: ~1.6-2 omega_max^2 in dense and random packings (2/omega_Gershgorin / (2/omega_max) = 0.70-0.74,
#: measured): at most ~20-24 % in omega_max^2 if every normal turned the worst way at once. 0.9 admits
#: 1/0.81 - 1 = 23 %; the realistic change is far smaller, and FIRE's uphill reset (dt halves when
#: F.v < 0) and the in-run guard back it up.
STABILITY_SAFETY = 0.9
#: The steps of an ordinary relaxation grow about as N^RELAX_STEPS_EXPONENT (benchmarks/scale.py, a 0.1 %
#: shrink of its starts: median 1431 steps at N = 2000, 7415 at 20000, 29 502 at 10^5). The limits
#: that must stay clear of ordinary relaxations scale with it: the bisection trials' step limit
#: (jamkit.protocols.trial_step_limit) and the spacing of Newton attempts (jamkit.relax.fire.newton_spacing).
RELAX_STEPS_EXPONENT = 0.65
#: Newton finish (jamkit.newton, frictionless FIRE only): tried once FIRE has taken newton_spacing(N)
#: steps and its residual is below NEWTON_SWITCH, then again every newton_spacing(N) steps if it did not
#: reach tol; newton_spacing(N) = NEWTON_AFTER_STEPS up to NEWTON_SPACING_N disks and grows as
#: N^RELAX_STEPS_EXPONENT above. An ordinary relaxation (a 0.1 % shrink at N = 2000: 400-1500 steps)
#: never reaches it and keeps FIRE's speed; the near-jamming ones that take 10^4-10^5 steps get the
#: finish. Below NEWTON_SWITCH the contact set of a relaxation has settled (FIRE's residual of 1e-2 f_bar
#: moves disks by ~1e-2 u), so Newton's quadratic convergence sets in. Why the growth: at N = 20000 an
#: ordinary shrink takes 5000-17 000 steps, so a fixed 3000 made it try Newton 1-4 times per state, and
#: all 11 logged attempts there failed (each factorisation ~0.2 s, ~300 FIRE steps; 2 s at 10^5).
NEWTON_AFTER_STEPS = 3000
NEWTON_SPACING_N = 2000
NEWTON_SWITCH = 1e-2
#: What a Newton attempt costs in FIRE steps of the same packing (jamkit.relax.fire.newton_attempt_steps):
#: NEWTON_ATTEMPT_STEPS up to NEWTON_SPACING_N disks, growing as N^NEWTON_ATTEMPT_EXPONENT above (one
#: iteration, the Hessian, its factorisation and two force calls, measured on 0.1 % shrinks of scale.py's
#: starts: 339 FIRE steps at N = 300, 287 at 2000, 425 at 5000, 762 at 20000; a failed one-iteration
#: attempt with its backtracking and the restore, 12.6 ms = 455 steps at 2000). Before a due attempt FIRE
#: runs that many steps more, and the attempt is made only if FIRE's force ratio fell over them and its
#: rate says that it would need more than as many again to reach tol: where FIRE is about to finish, an
#: attempt cannot pay even if it succeeds, and where the ratio rose the contact set is still changing
#: (benchmarks/README.md: every attempt of the paper run and of scale.py's chains failed, 2.7-3.7 % of
#: their time). 0 turns the look-ahead off (an attempt whenever one is due).
NEWTON_ATTEMPT_STEPS = 450
NEWTON_ATTEMPT_EXPONENT = 0.42
#: Newton iterations per attempt; quadratic convergence needs a handful, contact changes a few more.
NEWTON_MAX_ITER = 40
#: An attempt ends after this many accepted iterations in a row that do not halve the largest force: in
#: Newton's basin each iteration squares the residual (1e-2 -> 1e-4 -> 1e-8), so three iterations that do
#: not even halve it mean that the contact set is still changing under the steps. Measured on 0.1 %
#: shrinks at N = 2000-5000 and near-jamming searches (N = 256-1024): failed attempts crawled for 6-15
#: iterations at a force ratio of 0.9-1.0 each before they ended; one success near jamming was lost
#: (43 Newton iterations in all; FIRE finished that state itself, to residual 9.1e-7 <= tol). An
#: iteration that meets the stopping rule ends the attempt as a success first. See benchmarks/README.md.
NEWTON_STALL = 3
#: An attempt whose first step has to be backtracked below this fraction of the full Newton step ends at
#: once (the state is handed back to FIRE unchanged, as after any failed attempt). Such a step means that
#: the quadratic model overestimates the decrease of the largest force 32-fold or more: contacts open and
#: close within the step, and the iterations that follow crawl. Measured on 125 attempts (the pressure
#: searches of benchmarks/relax_steps.py, periodic N = 1024 near jamming, seeds 1-3; 0.1 % shrinks of
#: scale.py's starts at N = 2000, 5000, 20000; benchmarks/README.md): the 2 that succeeded began with a
#: step of 1 and of 1/16; 40 failed ones began below 1/32 and took 75 more iterations before they failed
#: (at N = 20000 an iteration costs ~0.25 s, ~400 FIRE steps). A failed attempt restores the state, so
#: the rule changes a trajectory only where it would end an attempt that was going to succeed.
NEWTON_FIRST_STEP = 2.0**-5
#: Step halvings of one Newton iteration before the attempt is given up (2^-20 ~ 1e-6 of the step).
NEWTON_BACKTRACKS = 20
#: Diagonal shift of the Newton system, units of K_n: far below the softest non-zero mode of a jammed
#: packing at P* = 1e-9 (~P* K_n) yet enough to make the exact zero modes (box translations, rotation
#: in the wall) solvable; F has no component along them, so they stay unexcited.
NEWTON_SHIFT = 1e-12
#: Largest relative residual |H dx - F| / |F| accepted from the Newton step's fast symmetric-mode solve
#: before the general solver is asked (jamkit.newton.newton_direction). Both solvers reach ~1e-15 on
#: these Hessians; 1e-8 leaves seven orders for ill-conditioning and still catches a pivot breakdown, whose
#: error is of order one.
NEWTON_SOLVE_RESIDUAL = 1e-8
#: When a Newton finish is tried (Fire(newton_trigger=...)): "schedule", after newton_spacing(N) FIRE steps
#: below NEWTON_SWITCH (the default); "settled", once the contact count (walls included) has stayed the
#: same for NEWTON_SETTLED_STEPS kicks in a row and the force ratio is below NEWTON_SETTLED_SWITCH. After a
#: failed settled attempt the count starts again from 0 and the K it must reach doubles, so a Newton that
#: keeps failing is tried at most log2(steps / K) times (benchmarks/newton_trigger.py, benchmarks/README.md).
NEWTON_TRIGGERS = ("schedule", "settled")
NEWTON_SETTLED_STEPS = 100
NEWTON_SETTLED_SWITCH = 1e-5
#: Who factors the Newton system (jamkit.newton.newton_direction): "superlu" (SciPy, the default) or
#: "cholmod" (the extra jamkit[cholmod], scikit-sparse; SuperLU where it is not installed or its step is
#: refused). CHOLMOD factors H + NEWTON_CHOLMOD_SHIFT max(diag H) I (~6e-9 K_n here: far below the soft
#: modes, ~P* K_n, above the rotation's |curvature| ~1e-12 K_n) and refines NEWTON_REFINE_STEPS times.
NEWTON_FACTORS = ("superlu", "cholmod")
NEWTON_FACTOR = "superlu"
NEWTON_CHOLMOD_SHIFT = 1e-9
NEWTON_REFINE_STEPS = 4
FIRE_N_MIN = 5
FIRE_F_INC = 1.1
FIRE_F_DEC = 0.5
FIRE_ALPHA0 = 0.1
FIRE_F_ALPHA = 0.99

#: Blow-up detection: a dissipative relaxation whose total energy grows by this factor has gone unstable.
ENERGY_BLOWUP_FACTOR = 100.0
#: Blow-up detection for damped dynamics, which is strictly dissipative: total energy above 1.5x its
#: start. Stable runs never exceed their start (benchmarks/speed_vs_accuracy.py); just below 2/omega_max
#: velocity Verlet heats the packing by 1.3-4.5x without diverging and would otherwise grind on.
DAMPED_ENERGY_GROWTH = 1.5
#: Blow-up detection: disks have passed through each other when the largest reduced overlap U = u / D
#: closes this fraction of its start's gap to full overlap, U > U_0 + MAX_REDUCED_OVERLAP (1 - U_0). The
#: guard judges the run, not the input: a random start may already hold U_0 ~ 0.95, and a dissipative
#: relaxation only ever lowers the largest overlap. For a start without overlaps the limit is U = 0.75
#: (the paper's densest states have <U> ~ 0.3).
MAX_REDUCED_OVERLAP = 0.75
