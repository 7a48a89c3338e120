"""OURS, NOT THE PAPER'S: counterparts of Eqs. 13, 16, 20-22, 25-28 for bidisperse spheres.

Everything is derived once in d dimensions and then specialised; specialising to d = 2 must give back
the paper's 2D derivations (tested), which is the main check on the 3D results.

Premises (d dimensions, linear law f_n = K_n u):

* virial pressure P = |tr T| / d with T = (1/V*) sum_contacts f x^{ab}; the tangential force is
  orthogonal to the branch vector, so P = (1/d) rho_NC <(D - u) f_n>;
* contact number density rho_NC = Z rho_V / (2 <V_G>), <V_G> = c_d <r^d> (c_2 = pi, c_3 = 4 pi / 3);
* rho_V = sum of particle volumes / V*, so V* is proportional to 1/rho_V and the linear stretch ratio
  is (rho_V / (rho_V + d rho_V))^(1/d).

Reduced pressure. In 3D, P/K_n has units 1/length (K_n is force/length, P force/area). We define

    P* = P <r>^(d-2) / K_n,      K* = K <r>^(d-2) / K_n,

with <r> the number-mean particle radius. Reasons: (i) at d = 2 it is exactly the paper's P/K_n;
(ii) it singles out no species (d_S or r_B would be arbitrary for a mixture) and is invariant under
relabelling big/small; (iii) the radius factors combine into one dimensionless moment ratio
G_3 = <r><D^2>/<r^3>, the 3D counterpart of Eq. 20's <D^2>/<r^2>, so that
P* = (1/8 pi) Z rho_V G_3 <U - U^2> has the structure of Eq. 21; for monodisperse particles both
G_2 and G_3 equal 4. A pressure measured by a solver must be multiplied by <r>/K_n to compare.
"""

from __future__ import annotations

from functools import lru_cache

import sympy as sp

from . import derivations as two_d
from . import notation as n
from .core import Check, Derivation, Step
from .notation import ContactMean as Cm
from .notation import ParticleMean as Pm

dim = sp.Symbol("d", positive=True, integer=True)
V_star = sp.Symbol("V_star", positive=True)  # container volume
V_G = sp.Symbol("V_G", positive=True)  # mean particle volume <V_G>

#: 3D geometric factor <r><D^2>/<r^3> (argument name of generated code).
geometric_factor = sp.Symbol("geometric_factor", positive=True)
#: <r><D^2 (U - U^2)>/<r^3> (argument name of generated code).
d2u_r_over_r3 = sp.Symbol("d2u_r_over_r3", real=True)

OURS = "ours (3D extension, not in the paper)"


def ball_volume_coefficient(d=dim):
    """c_d with V = c_d r^d: pi^(d/2) / Gamma(d/2 + 1)."""
    return sp.pi ** (d / 2) / sp.gamma(d / 2 + 1)


def _tidy(computed, neat):
    return two_d._tidy(computed, neat)


def _in_dimension(expr, d):
    return sp.simplify(expr.subs(dim, d))


# ------------------------------------------------------------------------------ d dimensions ---


@lru_cache(maxsize=None)
def pressure_general():
    """P = (1/d) rho_NC <(D - u) f_n>, from the trace of f x^{ab} with f = -f_n n + tangential."""
    return n.rho_nc / dim * Cm((n.D - n.u) * n.f_n)


def _trace_3d():
    """tr(f x n) in 3D for a normal n(theta, phi) and an arbitrary tangential force."""
    th, ph = sp.symbols("theta phi", real=True)
    a, b = sp.symbols("f_t1 f_t2", real=True)
    normal = sp.Matrix([sp.sin(th) * sp.cos(ph), sp.sin(th) * sp.sin(ph), sp.cos(th)])
    t1 = sp.Matrix([sp.cos(th) * sp.cos(ph), sp.cos(th) * sp.sin(ph), -sp.sin(th)])
    t2 = sp.Matrix([-sp.sin(ph), sp.cos(ph), 0])
    force = -n.f_n * normal + a * t1 + b * t2
    return sp.simplify((force * (n.x * normal).T).trace())


@lru_cache(maxsize=None)
def reduced_pressure_general():
    """P* = P <r>^(d-2)/K_n = Z rho_V <r>^(d-2) <D^2 (U - U^2)> / (2 d c_d <r^d>)."""
    p = pressure_general().subs(n.f_n, n.K_n * n.u).subs(n.u, n.U * n.D)
    rho_nc = n.Z * n.rho_v / (2 * ball_volume_coefficient() * Pm(n.r**dim))
    return n.expand_means(p.subs(n.rho_nc, rho_nc) * Pm(n.r) ** (dim - 2) / n.K_n)


@lru_cache(maxsize=None)
def stretch_general():
    volume = sp.Symbol("V_particles", positive=True)
    size = (volume / n.rho_v) ** (1 / dim)  # linear size of the container, V* = V / rho_V
    return sp.simplify(size.subs(n.rho_v, n.rho_v + n.d_rho_v) / size)


@lru_cache(maxsize=None)
def affine_overlap_general():
    """dsolve of du/d rho_V = (D - u)/(d rho_V) with u(rho_V0) = u0."""
    rate = sp.limit((1 - stretch_general()) / n.d_rho_v, n.d_rho_v, 0)  # du/((D - u) d rho_V)
    u_of = sp.Function("u")
    ode = sp.Eq(u_of(n.rho_v).diff(n.rho_v), rate * (n.D - u_of(n.rho_v)))
    return sp.dsolve(ode, u_of(n.rho_v), ics={u_of(n.rho_v0): n.u0}).rhs, ode, rate


# ------------------------------------------------------------------------------------ 3D ---


def _g3_from_moments():
    """<r><D^2>/<r^3> from Eq. 19's p_R (dimension-free) and Eq. 17's p_r."""
    p_D = two_d.eq19().rhs
    p_r = two_d.eq17().rhs

    def moment(var, k, density):
        return sp.integrate(var**k * density, (var, -sp.oo, sp.oo)) / sp.integrate(density, (var, -sp.oo, sp.oo))

    ratio = moment(n.r, 1, p_r) * moment(n.D, 2, p_D) / moment(n.r, 3, p_r)
    return sp.simplify(ratio.subs(n.r_B, n.lam * n.r_S).subs(n.k_S, 1 - n.k_B))


@lru_cache(maxsize=None)
def sphere_eq13() -> Derivation:
    trace = _trace_3d()
    rhs = _in_dimension(pressure_general(), 3)
    return Derivation(
        "3D-13", f"sphere pressure P = (1/3) rho_NC <(D - u) f_n> [{OURS}]", "derivation", n.P, rhs,
        premises=("3D virial stress T = (1/V*) sum f x^{ab}", "P = |tr T|/3", "Eq. 1"),
        steps=(Step("tr(f x^{ab}) for f = -f_n n + two tangential components", sp.Eq(sp.Symbol("tr(f x)"), trace)),
               Step("P = (1/3V*) sum f_n (D - u)", sp.Eq(n.P, rhs))),
        checks=(Check("tangential components drop out of the trace", trace == -n.f_n * n.x),),
    )


@lru_cache(maxsize=None)
def sphere_eq16() -> Derivation:
    computed = _in_dimension(reduced_pressure_general(), 3)
    rhs = _tidy(computed, n.Z * n.rho_v * Pm(n.r) * Cm(n.D**2 * (n.U - n.U**2)) / (8 * sp.pi * Pm(n.r**3)))
    return Derivation(
        "3D-16", f"sphere reduced pressure P* = P<r>/K_n = (1/8pi) Z rho_V <r><D^2(U-U^2)>/<r^3> [{OURS}]",
        "derivation", n.P_star, rhs,
        premises=("3D-13", "rho_NC = Z rho_V/(2<V_G>), <V_G> = (4/3) pi <r^3>", "f_n = K_n u", "U = u/D",
                  "P* = P <r>/K_n (our reduction, see module docstring)"),
        steps=(Step("general d: P <r>^(d-2)/K_n", sp.Eq(n.P_star, reduced_pressure_general())),
               Step("d = 3", sp.Eq(n.P_star, rhs))),
        notes=("Like Eq. 16 an identity: it equals the branch-vector pressure times <r>/K_n to round-off.",),
    )


@lru_cache(maxsize=None)
def sphere_eq20() -> Derivation:
    computed = _g3_from_moments()
    rhs = _tidy(computed, (n.lam * n.k_B + 1 - n.k_B)
                * (4 * n.lam**2 * n.k_B**2 + 2 * (n.lam + 1)**2 * n.k_B * (1 - n.k_B) + 4 * (1 - n.k_B)**2)
                / (n.lam**3 * n.k_B + 1 - n.k_B))
    value = rhs.subs({n.lam: two_d.SIZE_RATIO_PAPER, n.k_B: two_d.BIG_FRACTION_PAPER})
    return Derivation(
        "3D-20", f"sphere geometric factor G_3 = <r><D^2>/<r^3> for a bidisperse mixture [{OURS}]",
        "derivation", Pm(n.r) * Cm(n.D**2) / Pm(n.r**3), rhs,
        premises=("Eq. 19 (p_R does not depend on the dimension)", "Eq. 17", "lambda = r_B/r_S", "k_S = 1 - k_B"),
        assumptions=("product distribution of contacting radii (Eq. 18)",),
        steps=(Step("moments of p_r and p_R", sp.Eq(sp.Symbol("G_3"), rhs)),
               Step("lambda = 1.4, k_B = 0.5", sp.Eq(sp.Symbol("G_3"), value))),
        checks=(Check("monodisperse (lambda = 1) gives 4, as in 2D", sp.simplify(rhs.subs(n.lam, 1)) == 4),),
        notes=("<D^2>/<r^2> itself (Eq. 20) is the same in 3D; G_3 is what enters the 3D pressure.",),
    )


@lru_cache(maxsize=None)
def sphere_eq21() -> Derivation:
    split = n.split_independent(sphere_eq16().rhs, {n.D}, {n.U})
    G3 = Pm(n.r) * Cm(n.D**2) / Pm(n.r**3)
    rhs = _tidy(split, G3 * n.Z * n.rho_v * Cm(n.U - n.U**2) / (8 * sp.pi))
    return Derivation(
        "3D-21", f"P* = (1/8pi) G_3 Z rho_V <U - U^2> [{OURS}]", "derivation", n.P_star, rhs,
        premises=("3D-16",), assumptions=("D and U independent",),
        steps=(Step("<D^2(U-U^2)> = <D^2><U-U^2>", sp.Eq(n.P_star, rhs)),),
    )


@lru_cache(maxsize=None)
def sphere_eq22() -> Derivation:
    computed = _in_dimension(stretch_general(), 3)
    rhs = _tidy(computed, (n.rho_v / (n.rho_v + n.d_rho_v)) ** sp.Rational(1, 3))
    return Derivation(
        "3D-22", f"sphere stretch ratio (rho_V/(rho_V + d rho_V))^(1/3) [{OURS}]", "derivation", n.stretch, rhs,
        premises=("V* = V/rho_V", "linear size proportional to V*^(1/3)"),
        steps=(Step("ratio of linear sizes", sp.Eq(n.stretch, rhs)),
               Step("first order", sp.Eq(n.stretch, sp.series(rhs, n.d_rho_v, 0, 2).removeO()))),
    )


@lru_cache(maxsize=None)
def sphere_eq25() -> Derivation:
    general, ode, rate = affine_overlap_general()
    computed = _in_dimension(general, 3)
    rhs = _tidy(computed, n.D - (n.D - n.u0) * (n.rho_v0 / n.rho_v) ** sp.Rational(1, 3))
    return Derivation(
        "3D-25", f"sphere overlap, affine without new contacts: u = D - (D - u0)(rho_V0/rho_V)^(1/3) [{OURS}]",
        "derivation", n.u, rhs,
        premises=("3D-22", "Eq. 23 (dimension-free)"), assumptions=("no contact lost or created",),
        steps=(Step("du/((D-u) d rho_V) in d dimensions", sp.Eq(sp.Symbol("rate"), rate)),
               Step("ODE", ode), Step("dsolve, d = 3", sp.Eq(n.u, rhs))),
    )


@lru_cache(maxsize=None)
def sphere_eq26() -> Derivation:
    computed = sphere_eq25().rhs.subs({n.rho_v0: n.rho_vc, n.u0: 0})
    rhs = _tidy(computed, (1 - (n.rho_vc / n.rho_v) ** sp.Rational(1, 3)) * n.D)
    return Derivation(
        "3D-26", f"sphere overlap from jamming: u = (1 - (rho_VC/rho_V)^(1/3)) D [{OURS}]", "derivation", n.u, rhs,
        premises=("3D-25", "u0 = 0 at rho_VC"), assumptions=("no new contacts",),
        steps=(Step("rho_V0 = rho_VC, u0 = 0", sp.Eq(n.u, rhs)),),
    )


def sphere_affine_reduced_overlap():
    return sp.simplify(sphere_eq26().rhs / n.D)


@lru_cache(maxsize=None)
def sphere_eq27() -> Derivation:
    U_A = sphere_affine_reduced_overlap()
    computed = n.expand_means(sphere_eq16().rhs.subs(n.U, U_A)).subs(n.Z, n.Z_C)
    G3 = Pm(n.r) * Cm(n.D**2) / Pm(n.r**3)
    c, rho = n.rho_vc ** sp.Rational(1, 3), n.rho_v ** sp.Rational(1, 3)
    rhs = _tidy(computed, G3 * n.Z_C * c * rho * (rho - c) / (8 * sp.pi))
    return Derivation(
        "3D-27", f"sphere P*_AZ = (1/8pi) Z_C G_3 (rho_VC rho_V)^(1/3) (rho_V^(1/3) - rho_VC^(1/3)) [{OURS}]",
        "derivation", n.P_star_az, rhs,
        premises=("3D-16", "3D-26", "Z = Z_C"), assumptions=("no new contacts", "affine from jamming"),
        steps=(Step("U of every contact", sp.Eq(n.U, U_A)), Step("3D-16 with U = U_A", sp.Eq(n.P_star_az, rhs))),
    )


@lru_cache(maxsize=None)
def sphere_eq28() -> Derivation:
    p = sphere_eq27().rhs
    computed = sp.simplify(n.rho_v * sp.diff(p, n.rho_v))
    G3 = Pm(n.r) * Cm(n.D**2) / Pm(n.r**3)
    c, rho = n.rho_vc ** sp.Rational(1, 3), n.rho_v ** sp.Rational(1, 3)
    rhs = _tidy(computed, G3 * n.Z_C * c * rho * (2 * rho - c) / (24 * sp.pi))
    at_jamming = sp.simplify(rhs.subs(n.rho_v, n.rho_vc))
    return Derivation(
        "3D-28", f"sphere K*_AZ = (1/24pi) Z_C G_3 (rho_VC rho_V)^(1/3) (2 rho_V^(1/3) - rho_VC^(1/3)) [{OURS}]",
        "derivation", n.K_star_az, rhs,
        premises=("3D-27", "K = -V* dP/dV* = rho_V dP/d rho_V (as Eq. 15, any dimension)", "K* = K<r>/K_n"),
        assumptions=("no new contacts",),
        steps=(Step("K* = rho_V dP*/d rho_V", sp.Eq(n.K_star_az, rhs)),
               Step("at rho_V = rho_VC", sp.Eq(n.K_star_az, at_jamming))),
        notes=("In 2D rho_V U(1-U) = sqrt(rho_VC rho_V) - rho_VC; its constant part drops out of "
               "rho_V dP*/d rho_V, leaving the pure power of Eq. 28. In 3D rho_V U(1-U) = "
               "(rho_VC rho_V^2)^(1/3) - (rho_VC^2 rho_V)^(1/3) has no constant part, so K*_AZ is a "
               "sum of two powers.",),
    )


#: Paper's 2D result each general-d derivation must reproduce at d = 2: (label, general, 2D expression).
def two_dimensional_limits():
    """Pairs (what, general-d expression at d=2, paper-derived 2D expression) that must coincide."""
    u_general, _, _ = affine_overlap_general()
    return (
        ("pressure (Eq. 13)", _in_dimension(pressure_general(), 2), two_d.eq13().rhs),
        ("reduced pressure (Eq. 16)", _in_dimension(reduced_pressure_general(), 2), two_d.eq16().rhs),
        ("stretch ratio (Eq. 22)", _in_dimension(stretch_general(), 2), two_d.eq22().rhs),
        ("affine overlap (Eq. 25)", _in_dimension(u_general, 2), two_d.eq25().rhs),
    )


@lru_cache(maxsize=None)
def all_sphere_derivations() -> dict[str, Derivation]:
    items = (sphere_eq13(), sphere_eq16(), sphere_eq20(), sphere_eq21(), sphere_eq22(), sphere_eq25(),
             sphere_eq26(), sphere_eq27(), sphere_eq28())
    return {d.number: d for d in items}
