"""Section 3 of the paper (Eqs. 5-31), rebuilt from premises with sympy.

Each ``eqNN()`` returns a :class:`~theory.core.Derivation`. Derivations compute their right-hand
side from earlier results (never by quoting the paper); when a tidier presentation is wanted,
:func:`_tidy` swaps in a hand-written form only after checking it equals the computed one, so a
mistake in the presentation raises instead of slipping through. The printed forms live separately in
:mod:`theory.printed`; the two meet only in :mod:`theory.compare`.

All pressures and moduli are 2D (force per length); reduced quantities P* = P/K_n, K* = K/K_n and the
reduced overlap U = u/D are dimensionless.
"""

from __future__ import annotations

from functools import lru_cache

import sympy as sp

from . import notation as n
from .core import Check, Derivation, Step
from .notation import ContactMean as Cm
from .notation import ParticleMean as Pm

#: Paper's fitted constants (section 4), as exact decimals so that generated code is exact too.
K_U_PAPER = sp.Rational("0.345")  # slope of <U> = K_U Delta rho_V, mu = 0
RHO_VC_PAPER = sp.Rational("0.831")  # critical volume density, mu = 0
SIZE_RATIO_PAPER = sp.Rational(7, 5)  # lambda = 1.4
BIG_FRACTION_PAPER = sp.Rational(1, 2)  # k_B = k_S = 0.5

#: <D^2>_c / <r^2>_p as it enters Eqs. 21, 27-29.
G = Cm(n.D**2) / Pm(n.r**2)

#: Unknown reduced pressure as a function, for Eqs. 15 and 30.
P_of = sp.Function("P")
P_star_of = sp.Function("P^*")


def _tidy(computed, neat, subs=None):
    """Return ``neat`` after checking it equals ``computed`` (optionally after ``subs``)."""
    subs = subs or {}
    if not n.is_zero(sp.sympify(computed).subs(subs) - sp.sympify(neat).subs(subs)):
        raise AssertionError(f"presentation {neat} differs from computed {computed}")
    return neat


def _vec2(angle):
    return sp.Matrix([sp.cos(angle), sp.sin(angle)])


# --------------------------------------------------------------------------------------- 3.1 ---


# Derivations call each other (Eq. 21 builds on Eq. 16, ...): each builder is cached, so that each
# record is built once.
@lru_cache(maxsize=None)
def eq05() -> Derivation:
    """Eq. 5 [identity; dimensionless]: volume density rho_V = total disk area / container area, for a
    bidisperse set in a circle.
    """
    area_disks = sp.pi * (n.N_B * n.r_B**2 + n.N_S * n.r_S**2)
    area_box = sp.pi * n.R**2
    subs = {n.A: area_disks, n.A_star: area_box}
    rhs = sp.simplify((n.A / n.A_star).subs(subs))
    return Derivation(
        "5",
        "volume density rho_V = total disk area / container area, for a bidisperse set in a circle",
        "identity",
        n.rho_v,
        rhs,
        premises=("definition of rho_V", "A = pi (N_B r_B^2 + N_S r_S^2)", "A* = pi R^2"),
        steps=(
            Step("definition", sp.Eq(n.rho_v, n.A / n.A_star)),
            Step("disk and container areas", sp.Eq(n.A / n.A_star, area_disks / area_box)),
            Step("pi cancels", sp.Eq(n.rho_v, rhs)),
        ),
        substitutions=subs,
    )


@lru_cache(maxsize=None)
def eq06() -> Derivation:
    """Eq. 6 [definition; dimensionless]: volume fraction phi = rho_V minus the intersection area per
    container area.
    """
    rhs = n.rho_v - n.A_overlap / n.A_star
    return Derivation(
        "6",
        "volume fraction phi = rho_V minus the intersection area per container area",
        "definition",
        n.phi,
        rhs,
        premises=("definition of phi",),
        checks=(
            Check("phi = rho_V when there is no intersection (so phi_C = rho_VC)",
                  rhs.subs(n.A_overlap, 0) == n.rho_v),
            Check("phi <= rho_V because A_overlap >= 0", bool((rhs - n.rho_v).is_nonpositive)),
        ),
    )


def _handshake_sample():
    """Sum of contact numbers on a fixed small contact graph: each disk-disk contact counts twice."""
    pairs = [(0, 1), (1, 2), (2, 3), (3, 0), (1, 3), (3, 4)]
    walls = [0, 2, 4]  # disks touching the container
    counts = [0] * 5
    for a, b in pairs:
        counts[a] += 1
        counts[b] += 1
    for a in walls:
        counts[a] += 1
    return sum(counts), len(pairs), len(walls)


@lru_cache(maxsize=None)
def eq07() -> Derivation:
    """Eq. 7 [identity; dimensionless]: average contact number Z = (1/N) sum_alpha Z_alpha ~ 2 N_C / N.
    """
    total, n_c, n_w = _handshake_sample()
    rhs = (2 * n.N_C + n.N_W) / n.N
    return Derivation(
        "7",
        "average contact number Z = (1/N) sum_alpha Z_alpha ~ 2 N_C / N",
        "identity",
        n.Z,
        rhs,
        premises=("Z_alpha counts every body touching disk alpha (disks and container)",),
        assumptions=(),
        steps=(
            Step("each disk-disk contact adds 1 to Z_alpha of both disks, each wall contact adds 1 "
                 "to one disk: sum_alpha Z_alpha = 2 N_C + N_W", sp.Eq(n.Z_alpha_sum, 2 * n.N_C + n.N_W)),
            Step("divide by N", sp.Eq(n.Z, rhs)),
        ),
        checks=(Check(f"sample graph: sum Z_alpha = {total} = 2*{n_c} + {n_w}", total == 2 * n_c + n_w),),
        substitutions={n.Z_alpha_sum: 2 * n.N_C + n.N_W},
        notes=("'~ 2N_C/N' is exact when Z_alpha counts disk-disk contacts only (N_W = 0), e.g. in a "
               "periodic box; with a wall it neglects N_W/N, an O(boundary/bulk) term. Rattlers are "
               "included either way.",),
    )


@lru_cache(maxsize=None)
def eq08() -> Derivation:
    """Eq. 8 [identity; 1/area]: contact number density rho_NC = N_C / A* = Z rho_V / (2 <A_G>)."""
    subs = {n.Z: 2 * n.N_C / n.N, n.rho_v: n.A / n.A_star, n.A_G: n.A / n.N}
    rhs = n.N_C / n.A_star
    return Derivation(
        "8",
        "contact number density rho_NC = N_C / A* = Z rho_V / (2 <A_G>)",
        "identity",
        n.rho_nc,
        rhs,
        premises=("Eq. 7 in its form Z = 2 N_C/N", "Eq. 5: rho_V = A/A*", "<A_G> = A/N"),
        steps=(
            Step("substitute Z, rho_V and <A_G>",
                 sp.Eq(n.Z * n.rho_v / (2 * n.A_G), sp.simplify((n.Z * n.rho_v / (2 * n.A_G)).subs(subs)))),
        ),
        substitutions=subs,
        notes=("Exact with Z = 2N_C/N (rattlers included, wall contacts excluded).",),
    )


# --------------------------------------------------------------------------------------- 3.2 ---


@lru_cache(maxsize=None)
def eq09() -> Derivation:
    """Eq. 9 [definition; force/length]: wall pressure P_a = total normal wall force / container
    perimeter.
    """
    angle = sp.Symbol("varphi_w", real=True)
    perimeter = sp.integrate(n.R, (angle, 0, 2 * sp.pi))
    return Derivation(
        "9",
        "wall pressure P_a = total normal wall force / container perimeter",
        "definition",
        n.P_a,
        n.f_tot / perimeter,
        premises=("2D pressure is force per unit length of boundary",),
        checks=(Check("perimeter of the circular container = 2 pi R", perimeter == 2 * sp.pi * n.R),),
    )


def _pair_vectors():
    """Symbolic 2D pair: centres, contact point (Eq. 2), arbitrary force on alpha and its reaction."""
    xa = sp.Matrix(sp.symbols("x_alpha1 x_alpha2", real=True))
    f = sp.Matrix(sp.symbols("f_1 f_2", real=True))
    normal = _vec2(n.theta)
    xb = xa + n.x * normal  # Eq. 1: |x^{alpha alphabar}| = x
    xc = xa + (n.r1 - n.u / 2) * normal  # Eq. 2
    return xa, xb, xc, f, normal


@lru_cache(maxsize=None)
def eq10() -> Derivation:
    """Eq. 10 [identity; force x length (per pair)]: stress tensor: sum over disks of f (x_C - x_alpha)
    ~ sum over contacts of f x^{alpha alphabar}.
    """
    xa, xb, xc, f, normal = _pair_vectors()
    contact_point_form = f * (xc - xa).T + (-f) * (xc - xb).T  # both members of the pair (Newton 3)
    branch_form = sp.simplify(contact_point_form)
    T_pair = sp.Symbol("T_pair")
    # Printed forms name the partner centre and the contact point; express them by Eqs. 1 and 2.
    xb_sym = sp.symbols("x_alphabar1 x_alphabar2", real=True)
    xc_sym = sp.symbols("x_C1 x_C2", real=True)
    subs = {**dict(zip(xb_sym, xb)), **dict(zip(xc_sym, xc))}
    return Derivation(
        "10",
        "stress tensor: sum over disks of f (x_C - x_alpha) ~ sum over contacts of f x^{alpha alphabar}",
        "identity",
        T_pair,
        sp.ImmutableMatrix(_tidy(branch_form, f * (xb - xa).T)),
        premises=("Eq. 2 (contact point)", "Newton's third law: f^{alphabar alpha} = -f^{alpha alphabar}"),
        steps=(
            Step("one disk-disk contact appears twice in the double sum",
                 sp.Eq(T_pair, sp.ImmutableMatrix(contact_point_form), evaluate=False)),
            Step("the contact point cancels: only the branch vector x^{alpha alphabar} = x n remains",
                 sp.Eq(T_pair, sp.ImmutableMatrix(branch_form), evaluate=False)),
        ),
        substitutions=subs,
        notes=("The pair reduction is exact for every disk-disk contact and for any contact point, "
               "so the '~' only drops the disk-wall terms f (x_C - x_alpha), which have no partner "
               "disk. This is an O(boundary/bulk) difference, not an approximation per contact.",
               "Typographical: the inner sum runs to N-bar_alpha; it should be Z_alpha (the contacts "
               "of disk alpha).",),
    )


@lru_cache(maxsize=None)
def eq11() -> Derivation:
    """Eq. 11 [definition; force/length]: stress-tensor pressure P_b = |tr(T)/2| (2D: trace over the
    dimension).
    """
    p_iso = sp.Symbol("p", positive=True)
    T_iso = -p_iso * sp.eye(2)
    return Derivation(
        "11",
        "stress-tensor pressure P_b = |tr(T)/2| (2D: trace over the dimension)",
        "definition",
        n.P_b,
        sp.Abs(sp.Symbol("tr_T") / 2),
        premises=("definition of pressure as minus the mean normal stress",),
        checks=(Check("an isotropic compressive stress -p I gives P_b = p",
                      sp.Abs(T_iso.trace() / 2) == p_iso),),
    )


@lru_cache(maxsize=None)
def eq12() -> Derivation:
    """Eq. 12 [derivation; force/length]: P = (1/2A*) sum f_n x = (1/2) rho_NC <f_n (r^alpha +
    r^alphabar - u)>.
    """
    normal = _vec2(n.theta)
    tangent = _vec2(n.theta + sp.pi / 2)
    force = -n.f_n * normal + n.f_s * tangent  # repulsion along -n, friction along t (Eq. 3, 4)
    trace = sp.simplify((force * (n.x * normal).T).trace())
    computed = sp.Abs(n.N_C * Cm(trace) / (2 * n.A_star))
    computed = n.expand_means(computed)
    sum_form = n.N_C * Cm(n.f_n * n.x) / (2 * n.A_star)
    rhs = n.rho_nc / 2 * Cm(n.f_n * (n.r1 + n.r2 - n.u))
    subs = {n.x: n.r1 + n.r2 - n.u, n.rho_nc: n.N_C / n.A_star}
    _tidy(computed, sum_form)
    return Derivation(
        "12",
        "P = (1/2A*) sum f_n x = (1/2) rho_NC <f_n (r^alpha + r^alphabar - u)>",
        "derivation",
        n.P,
        _tidy(sum_form, rhs, subs),
        premises=("Eq. 10 (branch form)", "Eq. 11", "Eq. 1: x = r^alpha + r^alphabar - u",
                  "Eq. 8: rho_NC = N_C/A*", "sum over contacts = N_C <.>_c"),
        steps=(
            Step("trace of f x^{alpha alphabar} for f = -f_n n + f_s t: the tangential part is "
                 "orthogonal to the branch vector", sp.Eq(sp.Symbol("tr(f x)"), trace)),
            Step("Eq. 11 with Eq. 10, f_n >= 0", sp.Eq(n.P, sum_form)),
            Step("Eq. 1 and rho_NC = N_C/A*", sp.Eq(n.P, rhs)),
        ),
        substitutions=subs,
        notes=("This is the branch-vector pressure: disk-disk contacts only.",),
    )


@lru_cache(maxsize=None)
def eq13() -> Derivation:
    """Eq. 13 [derivation; force/length]: P = (1/2) rho_NC <(D - u) f_n> with D = r^alpha + r^alphabar.
    """
    rhs = (eq12().rhs).subs(n.r1 + n.r2 - n.u, n.D - n.u)
    rhs = _tidy(rhs, n.rho_nc / 2 * Cm((n.D - n.u) * n.f_n))
    return Derivation(
        "13",
        "P = (1/2) rho_NC <(D - u) f_n> with D = r^alpha + r^alphabar",
        "derivation",
        n.P,
        rhs,
        premises=("Eq. 12", "D = r^alpha + r^alphabar"),
        steps=(Step("name the radii sum D", sp.Eq(n.P, rhs)),),
    )


@lru_cache(maxsize=None)
def eq14() -> Derivation:
    """Eq. 14 [identity; area]: dA* = -A* d rho_V / rho_V (at fixed disk area A)."""
    a_star_of_rho = n.A / n.rho_v
    derivative = sp.diff(a_star_of_rho, n.rho_v)
    subs = {n.A: n.rho_v * n.A_star}
    dA_drho = sp.Symbol("dA_star_drho_v")
    return Derivation(
        "14",
        "dA* = -A* d rho_V / rho_V (at fixed disk area A)",
        "identity",
        dA_drho,
        _tidy(derivative, -n.A_star / n.rho_v, subs),
        premises=("Eq. 5: rho_V A* = A", "A constant (radii fixed)"),
        steps=(
            Step("A* = A / rho_V", sp.Eq(n.A_star, a_star_of_rho)),
            Step("differentiate", sp.Eq(dA_drho, derivative)),
            Step("A = rho_V A*", sp.Eq(dA_drho, -n.A_star / n.rho_v)),
        ),
        substitutions=subs,
    )


@lru_cache(maxsize=None)
def eq15() -> Derivation:
    """Eq. 15 [identity; force/length]: bulk modulus K = -A* dP/dA* = rho_V dP/d rho_V."""
    definition = -n.A_star * sp.diff(P_of(n.A / n.A_star), n.A_star)
    computed = definition.subs(n.A, n.rho_v * n.A_star).doit()
    rhs = _tidy(computed, n.rho_v * sp.Derivative(P_of(n.rho_v), n.rho_v))
    return Derivation(
        "15",
        "bulk modulus K = -A* dP/dA* = rho_V dP/d rho_V",
        "identity",
        n.K,
        rhs,
        premises=("definition K = -A* dP/dA*", "Eq. 14 (P depends on A* through rho_V = A/A*)"),
        steps=(
            Step("chain rule with rho_V = A/A*", sp.Eq(n.K, definition)),
            Step("A = rho_V A*", sp.Eq(n.K, rhs)),
        ),
        substitutions={n.A: n.rho_v * n.A_star},
    )


# --------------------------------------------------------------------------------------- 3.3 ---


@lru_cache(maxsize=None)
def eq16() -> Derivation:
    """Eq. 16 [derivation; dimensionless (P/K_n)]: P* = (1/4 pi) Z rho_V <D^2 (U - U^2)> / <r^2>."""
    p = eq13().rhs
    p_linear = p.subs(n.f_n, n.K_n * n.u)  # linear contact law
    p_reduced = p_linear.subs(n.u, n.U * n.D)  # U = u / D
    mean_area = sp.pi * Pm(n.r**2)
    rho_nc_eq8 = n.Z * n.rho_v / (2 * mean_area)
    p_star = n.expand_means(p_reduced.subs(n.rho_nc, rho_nc_eq8) / n.K_n)
    rhs = _tidy(p_star, n.Z * n.rho_v * Cm(n.D**2 * (n.U - n.U**2)) / (4 * sp.pi * Pm(n.r**2)))
    return Derivation(
        "16",
        "P* = (1/4 pi) Z rho_V <D^2 (U - U^2)> / <r^2>",
        "derivation",
        n.P_star,
        rhs,
        premises=("Eq. 13", "Eq. 8: rho_NC = Z rho_V / (2 <A_G>)", "<A_G> = pi <r^2>",
                  "linear contact law f_n = K_n u", "U = u/D", "P* = P/K_n"),
        steps=(
            Step("Eq. 13 with f_n = K_n u", sp.Eq(n.P, p_linear)),
            Step("u = U D", sp.Eq(n.P, p_reduced)),
            Step("Eq. 8 with <A_G> = pi <r^2>, divide by K_n", sp.Eq(n.P_star, p_star)),
        ),
        notes=("An identity for any packing: with Z = 2N_C/N (rattlers included), <r^2> over all disks "
               "and <.>_c over disk-disk contacts it equals the branch-vector pressure of Eqs. 10-11 "
               "to round-off. No statistical hypothesis is involved.",),
    )


def _radius_density(var):
    return n.k_B * sp.DiracDelta(var - n.r_B) + n.k_S * sp.DiracDelta(var - n.r_S)


@lru_cache(maxsize=None)
def eq17() -> Derivation:
    """Eq. 17 [definition; 1/length]: bidisperse radius distribution p_r(r) = k_B delta(r - r_B) + k_S
    delta(r - r_S).
    """
    rhs = _radius_density(n.r)
    norm = sp.integrate(rhs, (n.r, -sp.oo, sp.oo))
    return Derivation(
        "17",
        "bidisperse radius distribution p_r(r) = k_B delta(r - r_B) + k_S delta(r - r_S)",
        "definition",
        n.p_r(n.r),
        rhs,
        premises=("N_B big and N_S small disks, k_B = N_B/N, k_S = N_S/N",),
        checks=(Check("normalised: integral of p_r = k_B + k_S = 1", sp.simplify(norm.subs(n.k_S, 1 - n.k_B)) == 1),),
    )


@lru_cache(maxsize=None)
def eq18() -> Derivation:
    """Eq. 18 [assumption; 1/length^2]: the two radii of a contacting pair are independent, each
    distributed as p_r.
    """
    return Derivation(
        "18",
        "the two radii of a contacting pair are independent, each distributed as p_r",
        "assumption",
        n.p_rr(n.r1, n.r2),
        n.p_r(n.r1) * n.p_r(n.r2),
        premises=("random initial configuration",),
        assumptions=("product distribution of contacting radii",),
        notes=("Not derivable. In a real packing a big disk has more contacts than a small one (longer "
               "perimeter), so the ends of contacts over-sample big radii relative to k_B; the measured "
               "<D^2>/<r^2> (jamkit.theory_check) tests how large the effect is.",),
    )


@lru_cache(maxsize=None)
def eq19() -> Derivation:
    """Eq. 19 [derivation; 1/length]: distribution of the radii sum D of a contact (three delta peaks).
    """
    integrand = sp.DiracDelta(n.D - n.r1 - n.r2) * _radius_density(n.r1) * _radius_density(n.r2)
    inner = sp.integrate(sp.expand(integrand), (n.r1, -sp.oo, sp.oo))
    rhs = sp.expand(sp.integrate(sp.expand(inner), (n.r2, -sp.oo, sp.oo)))
    # The same sum done directly over the discrete product distribution, as a cross-check.
    support = ((n.r_B, n.k_B), (n.r_S, n.k_S))
    direct = sum(pa * pb * sp.DiracDelta(n.D - a - b) for a, pa in support for b, pb in support)
    norm = sp.integrate(rhs, (n.D, -sp.oo, sp.oo))
    return Derivation(
        "19",
        "distribution of the radii sum D of a contact (three delta peaks)",
        "derivation",
        n.p_R(n.D),
        rhs,
        premises=("Eq. 17", "Eq. 18"),
        assumptions=("product distribution of contacting radii (Eq. 18)",),
        steps=(
            Step("p_R(D) = double integral of delta(D - r1 - r2) p_r(r1) p_r(r2)", sp.Eq(n.p_R(n.D), rhs)),
        ),
        checks=(
            Check("equals the direct sum over the discrete product distribution", n.is_zero(rhs - direct)),
            Check("normalised: (k_B + k_S)^2 = 1", sp.simplify(norm.subs(n.k_S, 1 - n.k_B)) == 1),
        ),
        notes=("Typographical: the paper writes a triple integral sign over the two variables r1, r2.",),
    )


@lru_cache(maxsize=None)
def eq20() -> Derivation:
    """Eq. 20 [derivation; dimensionless]: <D^2>/<r^2> for bidisperse disks as a function of size ratio
    lambda and k_B.
    """
    p_D = eq19().rhs
    p_r = eq17().rhs
    mean_D2 = sp.integrate(n.D**2 * p_D, (n.D, -sp.oo, sp.oo)) / sp.integrate(p_D, (n.D, -sp.oo, sp.oo))
    mean_r2 = sp.integrate(n.r**2 * p_r, (n.r, -sp.oo, sp.oo)) / sp.integrate(p_r, (n.r, -sp.oo, sp.oo))
    mean_r = sp.integrate(n.r * p_r, (n.r, -sp.oo, sp.oo)) / sp.integrate(p_r, (n.r, -sp.oo, sp.oo))
    ratio = (mean_D2 / mean_r2).subs(n.r_B, n.lam * n.r_S)  # lambda = r_B / r_S
    normalised = sp.factor(sp.simplify(ratio.subs(n.k_S, 1 - n.k_B)))
    rhs = _tidy(normalised, (4 * n.lam**2 * n.k_B**2 + 2 * (n.lam + 1)**2 * n.k_B * (1 - n.k_B)
                             + 4 * (1 - n.k_B)**2) / (n.lam**2 * n.k_B + 1 - n.k_B))
    value = rhs.subs({n.lam: SIZE_RATIO_PAPER, n.k_B: BIG_FRACTION_PAPER})
    moments = sp.simplify((mean_D2 - 2 * mean_r2 - 2 * mean_r**2).subs(n.k_S, 1 - n.k_B))
    return Derivation(
        "20",
        "<D^2>/<r^2> for bidisperse disks as a function of size ratio lambda and k_B",
        "derivation",
        G,
        rhs,
        premises=("Eq. 19 (second moment of p_R)", "Eq. 17 (second moment of p_r)", "lambda = r_B/r_S",
                  "k_S = 1 - k_B"),
        assumptions=("product distribution of contacting radii (Eq. 18)",),
        steps=(
            Step("<D^2> = integral D^2 p_R(D) dD / integral p_R", sp.Eq(Cm(n.D**2), sp.factor(mean_D2))),
            Step("<r^2> = integral r^2 p_r(r) dr / integral p_r", sp.Eq(Pm(n.r**2), sp.factor(mean_r2))),
            Step("ratio with r_B = lambda r_S (r_S cancels) and k_S = 1 - k_B", sp.Eq(G, rhs)),
            Step("lambda = 1.4, k_B = 0.5", sp.Eq(G, value)),
        ),
        checks=(
            Check("<D^2> = 2<r^2> + 2<r>^2 (independent radii), so the ratio is 2 + 2<r>^2/<r^2>",
                  moments == 0),
            Check(f"lambda = 1.4, k_B = 0.5 gives {value} = {sp.N(value, 6)}, i.e. 3.95 as quoted",
                  round(float(value), 2) == 3.95),
        ),
        substitutions={n.k_S: 1 - n.k_B},
        notes=("The formula does not depend on the dimension: it is the same for bidisperse spheres.",),
    )


@lru_cache(maxsize=None)
def eq21() -> Derivation:
    """Eq. 21 [derivation; dimensionless (P/K_n)]: P* = (1/4 pi) (<D^2>/<r^2>) Z rho_V <U - U^2>."""
    p16 = eq16().rhs
    split = n.split_independent(p16, {n.D}, {n.U})
    rhs = _tidy(split, G * n.Z * n.rho_v * Cm(n.U - n.U**2) / (4 * sp.pi))
    return Derivation(
        "21",
        "P* = (1/4 pi) (<D^2>/<r^2>) Z rho_V <U - U^2>",
        "derivation",
        n.P_star,
        rhs,
        premises=("Eq. 16",),
        assumptions=("D and U are independent random variables over contacts",),
        steps=(Step("<D^2 (U - U^2)> = <D^2> <U - U^2>", sp.Eq(n.P_star, split)),),
        notes=("Approximate: exact only if D and U are uncorrelated in the sense <D^2 U> = <D^2><U> and "
               "<D^2 U^2> = <D^2><U^2>. The paper's Fig. 3 checks Cor(D, U) ~ 0, which is necessary "
               "but weaker.",),
    )


@lru_cache(maxsize=None)
def eq22() -> Derivation:
    """Eq. 22 [derivation; dimensionless]: stretch ratio R_new/R of the container radius that raises
    rho_V to rho_V + d rho_V.
    """
    radius = sp.solve(sp.Eq(n.rho_v, n.A / (sp.pi * n.R**2)), n.R)
    (radius,) = [s for s in radius if s.is_positive]
    new_radius = radius.subs(n.rho_v, n.rho_v + n.d_rho_v)
    ratio = sp.simplify(new_radius / radius)
    rhs = _tidy(ratio, sp.sqrt(n.rho_v / (n.rho_v + n.d_rho_v)))
    first_order = sp.series(rhs, n.d_rho_v, 0, 2).removeO()
    return Derivation(
        "22",
        "stretch ratio R_new/R of the container radius that raises rho_V to rho_V + d rho_V",
        "derivation",
        n.stretch,
        rhs,
        premises=("rho_V = A / (pi R^2) (Eq. 5)", "disk area A constant"),
        steps=(
            Step("solve rho_V = A/(pi R^2) for R", sp.Eq(n.R, radius)),
            Step("ratio of the radii at rho_V + d rho_V and rho_V", sp.Eq(n.stretch, rhs)),
            Step("first order in d rho_V", sp.Eq(n.stretch, first_order)),
        ),
        notes=("The paper calls the stretch ratio lambda, the same letter as the size ratio r_B/r_S; "
               "jamkit uses stretch_ratio and size_ratio.",),
    )


@lru_cache(maxsize=None)
def eq23() -> Derivation:
    """Eq. 23 [identity; length]: overlap after one affine step x -> lambda x at fixed radii: u + du =
    D - lambda x.
    """
    rhs = n.D - n.stretch * n.x
    du = sp.expand(rhs - n.u).subs(n.x, n.D - n.u)
    return Derivation(
        "23",
        "overlap after one affine step x -> lambda x at fixed radii: u + du = D - lambda x",
        "identity",
        sp.Symbol("u_new"),
        rhs,
        premises=("Eq. 1", "affine map x -> lambda x of all centres", "radii unchanged"),
        steps=(
            Step("Eq. 1 for the stretched pair", sp.Eq(sp.Symbol("u_new"), rhs)),
            Step("with x = D - u the increment is du = (1 - lambda)(D - u)", sp.Eq(n.du, sp.factor(du))),
        ),
    )


@lru_cache(maxsize=None)
def eq24() -> Derivation:
    """Eq. 24 [derivation; dimensionless]: affine compression: du/(D - u) = d rho_V / (2 rho_V)."""
    stretch = eq22().rhs
    relative = 1 - stretch  # du / (D - u) from Eq. 23
    series = sp.series(relative, n.d_rho_v, 0, 2)
    rate = sp.limit(relative / n.d_rho_v, n.d_rho_v, 0)
    lhs = sp.Symbol("du/(D - u)")
    return Derivation(
        "24",
        "affine compression: du/(D - u) = d rho_V / (2 rho_V)",
        "derivation",
        lhs,
        rate * n.d_rho_v,
        premises=("Eq. 23: du = (1 - lambda)(D - u)", "Eq. 22 (derived stretch ratio)"),
        steps=(
            Step("finite step: du/(D - u) = 1 - lambda", sp.Eq(lhs, relative)),
            Step("expand in d rho_V", sp.Eq(lhs, series)),
            Step("keep the differential (first-order) part", sp.Eq(lhs, rate * n.d_rho_v)),
        ),
        notes=("A differential relation is exactly the first-order part of the finite step, so "
               "'agrees' here is exact in the limit d rho_V -> 0.",),
    )


def _affine_ode(dimension=2):
    """du/d rho_V = (D - u) / (d rho_V): Eq. 24 (d = 2) written as an ODE for u(rho_V)."""
    u_of = sp.Function("u")
    return u_of, sp.Eq(u_of(n.rho_v).diff(n.rho_v), (n.D - u_of(n.rho_v)) / (dimension * n.rho_v))


@lru_cache(maxsize=None)
def eq25() -> Derivation:
    """Eq. 25 [derivation; length]: overlap under affine compression without new contacts: u = D - (D -
    u0) sqrt(rho_V0/rho_V).
    """
    u_of, ode = _affine_ode(2)
    solution = sp.dsolve(ode, u_of(n.rho_v), ics={u_of(n.rho_v0): n.u0})
    satisfied, _ = sp.checkodesol(ode, solution)
    rhs = _tidy(solution.rhs, n.D - (n.D - n.u0) * sp.sqrt(n.rho_v0 / n.rho_v))
    return Derivation(
        "25",
        "overlap under affine compression without new contacts: u = D - (D - u0) sqrt(rho_V0/rho_V)",
        "derivation",
        n.u,
        rhs,
        premises=("Eq. 24 as du/d rho_V = (D - u)/(2 rho_V)", "u(rho_V0) = u0"),
        assumptions=("the contact persists (no contact is lost or created) along the path",),
        steps=(
            Step("ODE", ode),
            Step("sympy dsolve with u(rho_V0) = u0", solution),
        ),
        checks=(Check("dsolve's solution satisfies the ODE (checkodesol)", bool(satisfied)),),
    )


@lru_cache(maxsize=None)
def eq26() -> Derivation:
    """Eq. 26 [derivation; length]: from the jamming point (u0 = 0 at rho_VC): u = (1 -
    sqrt(rho_VC/rho_V)) D.
    """
    computed = eq25().rhs.subs({n.rho_v0: n.rho_vc, n.u0: 0})
    rhs = _tidy(computed, (1 - sp.sqrt(n.rho_vc / n.rho_v)) * n.D)
    return Derivation(
        "26",
        "from the jamming point (u0 = 0 at rho_VC): u = (1 - sqrt(rho_VC/rho_V)) D",
        "derivation",
        n.u,
        rhs,
        premises=("Eq. 25", "u0 = 0 at rho_V0 = rho_VC (contacts just touch at jamming)"),
        assumptions=("no new contacts after jamming",),
        steps=(Step("rho_V0 = rho_VC, u0 = 0", sp.Eq(n.u, rhs)),),
        notes=("Every contact then has the same reduced overlap U_A = 1 - sqrt(rho_VC/rho_V); the text "
               "under Fig. 4 states exactly this as <U>.",),
    )


def affine_reduced_overlap():
    """U_A(rho_V) = u/D of Eq. 26: the same for every contact."""
    return sp.simplify(eq26().rhs / n.D)


@lru_cache(maxsize=None)
def eq27() -> Derivation:
    """Eq. 27 [derivation; dimensionless (P/K_n)]: reduced pressure for affine compression without new
    contacts.
    """
    U_A = affine_reduced_overlap()
    p16 = eq16().rhs
    # Every contact has U = U_A, so <D^2 (U - U^2)> = <D^2> (U_A - U_A^2) with no independence needed.
    p16_affine = n.expand_means(p16.subs(n.U, U_A)).subs(n.Z, n.Z_C)
    rhs = _tidy(p16_affine, G * n.Z_C * sp.sqrt(n.rho_vc) * (sp.sqrt(n.rho_v) - sp.sqrt(n.rho_vc)) / (4 * sp.pi))
    via21 = n.expand_means(eq21().rhs).subs({Cm(n.U): U_A, Cm(n.U**2): U_A**2, n.Z: n.Z_C})
    return Derivation(
        "27",
        "reduced pressure for affine compression without new contacts",
        "derivation",
        n.P_star_az,
        rhs,
        premises=("Eq. 16", "Eq. 26: U = 1 - sqrt(rho_VC/rho_V) for every contact", "Z = Z_C"),
        assumptions=("no new contacts (Z = Z_C)", "affine compression from the jamming configuration"),
        steps=(
            Step("reduced overlap of every contact", sp.Eq(n.U, U_A)),
            Step("Eq. 16 with U = U_A and Z = Z_C", sp.Eq(n.P_star_az, p16_affine)),
            Step("simplify", sp.Eq(n.P_star_az, rhs)),
        ),
        checks=(Check("the paper's route via Eq. 21 gives the same expression", n.is_zero(via21 - rhs)),),
        notes=("Because U is the same for every contact, Eq. 27 follows from Eq. 16 alone: the "
               "independence hypothesis of Eq. 21 is not needed.",),
    )


@lru_cache(maxsize=None)
def eq28() -> Derivation:
    """Eq. 28 [derivation; dimensionless (K/K_n)]: reduced bulk modulus for affine compression without
    new contacts.
    """
    p = eq27().rhs
    computed = sp.simplify(n.rho_v * sp.diff(p, n.rho_v))
    rhs = _tidy(computed, G * n.Z_C * sp.sqrt(n.rho_vc * n.rho_v) / (8 * sp.pi))
    return Derivation(
        "28",
        "reduced bulk modulus for affine compression without new contacts",
        "derivation",
        n.K_star_az,
        rhs,
        premises=("Eq. 27", "Eq. 15 reduced: K* = rho_V dP*/d rho_V"),
        assumptions=("no new contacts (Z = Z_C)",),
        steps=(Step("K* = rho_V dP*_AZ/d rho_V", sp.Eq(n.K_star_az, computed)),),
        checks=(Check("the constant -sqrt(rho_VC) rho_VC term of P*_AZ drops out (d/d rho_V of a constant)",
                      sp.diff(sp.expand(p).coeff(sp.sqrt(n.rho_v), 0), n.rho_v) == 0),),
    )


@lru_cache(maxsize=None)
def eq29() -> Derivation:
    """Eq. 29 [derivation; dimensionless (P/K_n)]: P* with linear mean overlap <U> = K_U Delta rho_V
    and <U^2> ~ <U>^2.
    """
    p21 = n.expand_means(eq21().rhs)
    mean_U = n.K_U * n.delta_rho_v
    computed = p21.subs({Cm(n.U**2): Cm(n.U)**2}).subs({Cm(n.U): mean_U}).subs(n.rho_v, n.rho_vc + n.delta_rho_v)
    rhs = _tidy(computed, G * n.K_U * (1 - n.K_U * n.delta_rho_v) * (n.rho_vc + n.delta_rho_v)
                * n.Z * n.delta_rho_v / (4 * sp.pi))
    return Derivation(
        "29",
        "P* with linear mean overlap <U> = K_U Delta rho_V and <U^2> ~ <U>^2",
        "derivation",
        n.P_star,
        rhs,
        premises=("Eq. 21", "rho_V = rho_VC + Delta rho_V"),
        assumptions=("D and U independent (Eq. 21)", "<U> = K_U Delta rho_V (fit, section 4)",
                     "<U^2> ~ <U>^2 (narrow overlap distribution, Fig. 6)"),
        steps=(
            Step("<U^2> -> <U>^2", sp.Eq(n.P_star, p21.subs({Cm(n.U**2): Cm(n.U)**2}))),
            Step("<U> = K_U Delta rho_V, rho_V = rho_VC + Delta rho_V", sp.Eq(n.P_star, rhs)),
        ),
        notes=("<U^2> >= <U>^2 always (variance >= 0), so replacing <U^2> by <U>^2 over-estimates "
               "<U - U^2> and hence P* by (1/4pi)(<D^2>/<r^2>) Z rho_V Var(U).",),
    )


@lru_cache(maxsize=None)
def eq30() -> Derivation:
    """Eq. 30 [derivation; dimensionless (K/K_n)]: K* = (rho_VC + Delta rho_V) dP*/d Delta rho_V."""
    k15 = n.rho_v * sp.diff(P_star_of(n.rho_v - n.rho_vc), n.rho_v)  # P* as a function of Delta rho_V
    computed = k15.subs(n.rho_v, n.rho_vc + n.delta_rho_v).doit()
    rhs = _tidy(computed, (n.rho_vc + n.delta_rho_v) * sp.Derivative(P_star_of(n.delta_rho_v), n.delta_rho_v))
    return Derivation(
        "30",
        "K* = (rho_VC + Delta rho_V) dP*/d Delta rho_V",
        "derivation",
        n.K_star,
        rhs,
        premises=("Eq. 15 reduced: K* = rho_V dP*/d rho_V", "Delta rho_V = rho_V - rho_VC, rho_VC fixed"),
        steps=(Step("chain rule, d Delta rho_V = d rho_V", sp.Eq(n.K_star, rhs)),),
        notes=("The paper introduces Eq. 30 with 'considering the formula (28)'; the relation used is "
               "Eq. 15 (K* = rho_V dP*/d rho_V, restated after Eq. 21). Eq. 28 is its application to "
               "Eq. 27 only. A cross-reference slip; the formula is right.",
               "The text reads '(rho_V C + Delta rho_V)': rho_VC split by typesetting; read rho_VC.",),
    )


def paper_d2_over_r2():
    """Eq. 20 at the paper's lambda = 1.4, k_B = 0.5, exactly (146/37)."""
    return eq20().rhs.subs({n.lam: SIZE_RATIO_PAPER, n.k_B: BIG_FRACTION_PAPER})


@lru_cache(maxsize=None)
def eq31() -> Derivation:
    """Eq. 31 [derivation; dimensionless (P/K_n)]: Eq. 29 with the paper's numbers: K_U = 0.345, rho_VC
    = 0.831, <D^2>/<r^2> from Eq. 20.
    """
    value = paper_d2_over_r2()
    p29 = eq29().rhs.subs(Cm(n.D**2), n.d2_over_r2 * Pm(n.r**2))
    rhs = p29.subs({n.d2_over_r2: value, n.K_U: K_U_PAPER, n.rho_vc: RHO_VC_PAPER})
    prefactor = value * K_U_PAPER / (4 * sp.pi)
    rounded = sp.Rational("3.95") * K_U_PAPER / (4 * sp.pi)
    return Derivation(
        "31",
        "Eq. 29 with the paper's numbers: K_U = 0.345, rho_VC = 0.831, <D^2>/<r^2> from Eq. 20",
        "derivation",
        n.P_star,
        rhs,
        premises=("Eq. 29", "Eq. 20 at lambda = 1.4, k_B = 0.5", "K_U = 0.345, rho_VC = 0.831 (fits)"),
        assumptions=eq29().assumptions + ("rho_VC(mu) ~ rho_VC(0) and K_U independent of mu",),
        steps=(
            Step("prefactor (1/4 pi) (<D^2>/<r^2>) K_U", sp.Eq(sp.Symbol("c"), prefactor)),
            Step("numerically", sp.Eq(sp.Symbol("c"), sp.N(prefactor, 6))),
            Step("with the rounded 3.95 instead", sp.Eq(sp.Symbol("c"), sp.N(rounded, 6))),
        ),
        checks=(Check("both prefactors round to 0.108",
                      round(float(prefactor), 3) == 0.108 == round(float(rounded), 3)),),
    )


#: The derivation builders of section 3, in equation order (Eqs. 5-31).
BUILDERS = (
    eq05, eq06, eq07, eq08, eq09, eq10, eq11, eq12, eq13, eq14, eq15, eq16, eq17, eq18, eq19, eq20, eq21,
    eq22, eq23, eq24, eq25, eq26, eq27, eq28, eq29, eq30, eq31,
)


@lru_cache(maxsize=None)
def all_derivations() -> dict[str, Derivation]:
    """Every equation of section 3, keyed by its number as a string, in order."""
    return {d.number: d for d in (b() for b in BUILDERS)}


def derivation(number) -> Derivation:
    """The derivation of one equation (``16`` or ``"16"``)."""
    return all_derivations()[str(number)]
