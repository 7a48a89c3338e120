"""The layout of the float vector ``params`` that every force kernel reads (built by
:func:`jamkit.kernels.kernel_params`), and the boundary codes in it. Its own module so that the kernels
read it without importing their package's face (which loads them)."""

from __future__ import annotations

from ..boundaries.base import KERNEL_CIRCLE, KERNEL_PERIODIC, KERNEL_SEGMENTS

#: Indices into params: the law (K_n, K_s, mu, the normal and tangential damping coefficients), the
#: wall's law, the boundary's kernel code and its size (R, L or the box's inradius); from P_WALLS on, a
#: box's flat walls as (n_x, n_y, c) triples (none for the circle and the periodic box).
P_KN, P_KS, P_MU, P_XIN, P_XIT, P_KNW, P_KSW, P_MUW, P_KIND, P_SIZE, P_WALLS = range(11)
KIND_CIRCLE, KIND_PERIODIC, KIND_SEGMENTS = KERNEL_CIRCLE, KERNEL_PERIODIC, KERNEL_SEGMENTS  # Boundary.kernel_args

# --- FIRE's step segment (numpy_ref.fire_segment, numba_fast.fire_segment) --------------------------
#: Event codes: why a segment handed the run back to the driver (jamkit.relax.fire). STOP: the stopping rule
#: holds after a kick; LIMIT: the step limit; NEWTON: a Newton finish is due (step >= next_newton and
#: residual <= NEWTON_SWITCH; with the settled trigger, the contact count unchanged for K steps and residual
#: <= NEWTON_SETTLED_SWITCH); PENDING: the step wants to grow past dt_max while the sharp stability bound
#: is pending; REBUILD: the disks moved half a skin since the last pair list; GUARD: the blow-up guard's
#: cheap test failed (energy or overlap above its limit, or NaN).
STOP, LIMIT, NEWTON, PENDING, REBUILD, GUARD = range(6)
#: Where a segment resumes: the top of a step, after a kick whose Newton attempt failed, after the pending
#: bound was resolved, or after the driver rebuilt the pair list and computed the forces (judged then by
#: the guard's cheap test before the step counts).
ENTRY_TOP, ENTRY_AFTER_KICK, ENTRY_AFTER_RESOLVE, ENTRY_AFTER_FORCES = range(4)
#: Slots of the float control vector ``ctl`` (read and written by a segment): the step dt, the mixing
#: alpha, the largest step dt_max (absolute time), tol, the force floor (K_n d_S), NEWTON_SWITCH, the
#: guard's energy and overlap limits, the rebuild threshold (skin / 2)^2 and FIRE's FIRE_F_INC, FIRE_F_DEC,
#: FIRE_ALPHA0, FIRE_F_ALPHA (jamkit.constants); then the settled trigger's ratio NEWTON_SETTLED_SWITCH and
#: the smallest step an uphill step may shrink to, dt_min (absolute time; 0 for FIRE, FIRE 2.0's 0.02 dt0).
(C_DT, C_ALPHA, C_DT_MAX, C_TOL, C_FLOOR, C_SWITCH, C_E_LIMIT, C_U_LIMIT, C_REBUILD_D2, C_F_INC, C_F_DEC,
 C_ALPHA0, C_F_ALPHA, C_SETTLED_SWITCH, C_DT_MIN, C_SIZE) = range(16)
#: Slots of the integer control vector ``ictl``: the step, FIRE's count of downhill steps npos, max_steps,
#: the step of the next Newton attempt, the pending flag (0/1), the entry point, FIRE_N_MIN; then the settled
#: trigger's K (steps the contact count must stay unchanged; 0: the newton_spacing schedule instead), the
#: steps since the contact count last changed, and that count; then FIRE 2.0's half step back on an uphill
#: step (0/1), its delay (steps from the start during which an uphill step neither shrinks dt nor restarts
#: alpha; 0 for FIRE) and the count of half steps back taken (each one force evaluation more than the step
#: count says); last the number of chunks the compiled segment splits the disks into (1: serial; 2: two
#: chunks on numba's threads, jamkit.kernels.numba_fast.fire_segment; the Python segment is always serial).
(I_STEP, I_NPOS, I_MAX_STEPS, I_NEXT_NEWTON, I_PENDING, I_ENTRY, I_N_MIN, I_SETTLE_K, I_STABLE, I_LAST_NCONT,
 I_BACKSTEP, I_DELAY, I_N_BACK, I_CHUNKS, I_SIZE) = range(15)
#: Slots of ``carry`` (written by a segment, read back at ENTRY_AFTER_KICK): the last kick's power F.v,
#: |v|^2, |F|^2 and its largest squared residual force.
K_POWER, K_V2, K_F2, K_MAX_F2, K_SIZE = range(5)
