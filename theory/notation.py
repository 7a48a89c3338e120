"""Notation shared by every derivation: sympy symbols, their LaTeX names, and averages.

Symbols carry the paper's meaning (section 3). Their sympy *names* are valid Python identifiers so
that the same symbols can be printed as code; their LaTeX spellings live in :data:`LATEX_NAMES`.

Two kinds of average appear in the paper and are kept apart here because mixing them is the easiest
way to lose a factor: :class:`ContactMean` ``<.>_c`` averages over the N_C disk-disk contacts
(D, u, U, f_n are contact variables) and :class:`ParticleMean` ``<.>_p`` averages over the N disks
(r is a particle variable). The paper writes both as plain angle brackets.
"""

from __future__ import annotations

import sympy as sp


def _positive(name: str) -> sp.Symbol:
    return sp.Symbol(name, positive=True)


def _real(name: str) -> sp.Symbol:
    return sp.Symbol(name, real=True)


# --- densities and compression -------------------------------------------------------------------
rho_v = _positive("rho_v")  # volume density rho_V (Eq. 5), dimensionless
rho_vc = _positive("rho_vc")  # critical volume density rho_VC at jamming
rho_v0 = _positive("rho_v0")  # initial volume density of an affine run (Eq. 25)
d_rho_v = _positive("d_rho_v")  # increment d rho_V of one compression step (Eq. 22)
delta_rho_v = _real("delta_rho_v")  # excess volume density Delta rho_V = rho_V - rho_VC (may be < 0)
phi = _positive("phi")  # volume fraction (Eq. 6)
stretch = _positive("stretch")  # stretch ratio R_new / R (the paper calls it lambda too, Eq. 22)

# --- populations, radii, areas -------------------------------------------------------------------
N = _positive("N")  # number of disks
N_B = _positive("N_B")  # big disks
N_S = _positive("N_S")  # small disks
N_C = _positive("N_C")  # disk-disk contacts
N_W = sp.Symbol("N_W", nonnegative=True)  # disk-wall contacts
r = _positive("r")  # radius of a disk (particle variable)
r_B = _positive("r_B")  # big radius
r_S = _positive("r_S")  # small radius
r1 = _positive("r1")  # radius of one disk of a contacting pair
r2 = _positive("r2")  # radius of the other disk of the pair
lam = _positive("lam")  # size ratio lambda = r_B / r_S
k_B = _positive("k_B")  # number fraction of big disks
k_S = _positive("k_S")  # number fraction of small disks
A = _positive("A")  # total area of the disks
A_star = _positive("A_star")  # area of the container
A_overlap = sp.Symbol("A_overlap", nonnegative=True)  # total area of disk-disk intersections
R = _positive("R")  # container radius

# --- contacts ------------------------------------------------------------------------------------
Z = _positive("Z")  # average contact number (Eq. 7)
Z_C = _positive("Z_C")  # Z at jamming
Z_alpha_sum = _positive("Z_alpha_sum")  # sum over disks of their contact numbers
D = _positive("D")  # radii sum of a contact, D = r1 + r2
u = _positive("u")  # normal overlap of a contact (Eq. 1)
u0 = sp.Symbol("u0", nonnegative=True)  # initial overlap of an affine run (Eq. 25)
du = _real("du")  # overlap increment of one affine step (Eq. 23)
U = _positive("U")  # reduced overlap U = u / D
x = _positive("x")  # centre distance of a contact (Eq. 1)
f_n = _positive("f_n")  # magnitude of the normal force
f_s = _real("f_s")  # signed tangential force (any sign, Coulomb-capped)
theta = _real("theta")  # direction of the contact normal
rho_nc = _positive("rho_nc")  # contact number density (Eq. 8)
A_G = _positive("A_G")  # mean disk area <A_G>

# --- forces, pressure, moduli --------------------------------------------------------------------
K_n = _positive("K_n")  # normal stiffness (N/m)
K_U = _positive("K_U")  # slope of <U> = K_U Delta rho_V (section 4)
P = _positive("P")  # pressure
P_a = _positive("P_a")  # wall pressure (Eq. 9)
P_b = _positive("P_b")  # stress-tensor pressure (Eq. 11)
P_star = _positive("P_star")  # reduced pressure P / K_n
P_star_az = _positive("P_star_az")  # reduced pressure, affine compression without new contacts
K = _positive("K")  # bulk modulus
K_star = _positive("K_star")  # reduced bulk modulus K / K_n
K_star_az = _positive("K_star_az")
f_tot = _positive("f_tot")  # total normal force on the container
p_r = sp.Function("p_r")  # probability density of r (Eq. 17)
p_R = sp.Function("p_R")  # probability density of D (Eq. 19)
p_rr = sp.Function("p_rr")  # joint density of the two radii of a contact (Eq. 18)

#: Measured-quantity symbols used only as arguments of generated code.
d2_over_r2 = _positive("d2_over_r2")  # <D^2>_c / <r^2>_p
d2u_over_r2 = _real("d2u_over_r2")  # <D^2 (U - U^2)>_c / <r^2>_p
u_mean = _real("u_mean")  # <U>_c
u2_mean = sp.Symbol("u2_mean", nonnegative=True)  # <U^2>_c

#: Random variables of a contact and of a particle: everything else is constant inside an average.
CONTACT_VARIABLES = frozenset({D, u, U, x, f_n, f_s, r1, r2})
PARTICLE_VARIABLES = frozenset({r})

LATEX_NAMES = {
    rho_v: r"\rho_V",
    rho_vc: r"\rho_{VC}",
    rho_v0: r"\rho_{V0}",
    d_rho_v: r"d\rho_V",
    delta_rho_v: r"\Delta\rho_V",
    phi: r"\varphi",
    stretch: r"\lambda_{\mathrm{stretch}}",
    lam: r"\lambda",
    A_star: r"A^*",
    A_overlap: r"A_{\mathrm{overlap}}",
    Z_alpha_sum: r"\sum_\alpha Z_\alpha",
    rho_nc: r"\rho_{NC}",
    A_G: r"\langle A_G\rangle",
    u0: r"u_0",
    du: r"du",
    theta: r"\theta",
    P_a: r"P_a",
    P_b: r"P_b",
    P_star: r"P^*",
    P_star_az: r"P^*_{AZ}",
    K_star: r"K^*",
    K_star_az: r"K^*_{AZ}",
    f_tot: r"f_{\mathrm{tot}}",
    d2_over_r2: r"\frac{\langle D^2\rangle}{\langle r^2\rangle}",
    d2u_over_r2: r"\frac{\langle D^2(U-U^2)\rangle}{\langle r^2\rangle}",
    u_mean: r"\langle U\rangle",
    u2_mean: r"\langle U^2\rangle",
}


class _Mean(sp.Function):
    """Unevaluated average of its single argument; linearity is applied by :func:`expand_means`."""

    nargs = 1
    _tag = ""

    def _sympystr(self, printer):
        return f"<{printer.doprint(self.args[0])}>_{self._tag}"

    def _latex(self, printer):
        return rf"\left\langle {printer.doprint(self.args[0])} \right\rangle_{{{self._tag}}}"

    # The mean of a positive (real, ...) variable is positive (real, ...).
    def _eval_is_positive(self):
        return self.args[0].is_positive

    def _eval_is_nonnegative(self):
        return self.args[0].is_nonnegative

    def _eval_is_real(self):
        return self.args[0].is_real

    def _eval_derivative(self, s):
        # An average over contacts does not depend on rho_V unless its argument does.
        inner = self.args[0].diff(s)
        return type(self)(inner) if inner != 0 else sp.S.Zero


class ContactMean(_Mean):
    """``<g>_c``: average of ``g`` over the N_C disk-disk contacts."""

    _tag = "c"


class ParticleMean(_Mean):
    """``<g>_p``: average of ``g`` over the N disks (rattlers included)."""

    _tag = "p"


_RANDOM = {ContactMean: CONTACT_VARIABLES, ParticleMean: PARTICLE_VARIABLES}


def _linear(cls, arg):
    """Split ``<sum_i c_i g_i>`` into ``sum_i c_i <g_i>`` with the c_i free of random variables."""
    random = _RANDOM[cls]
    total = sp.S.Zero
    for term in sp.Add.make_args(sp.expand(arg)):
        const, rand = term.as_independent(*random, as_Add=False)
        total += const * (cls(rand) if rand != 1 else sp.S.One)
    return total


def expand_means(expr):
    """Apply linearity to every average in ``expr`` (constants out, sums split).

    This is the canonical form in which two expressions containing averages are compared.
    """
    for cls in (ContactMean, ParticleMean):
        expr = expr.replace(lambda e, c=cls: isinstance(e, c), lambda e, c=cls: _linear(c, e.args[0]))
    return expr


def split_independent(expr, group_a, group_b):
    """Replace ``<g(a) h(b)>_c`` by ``<g(a)>_c <h(b)>_c``: the independence hypothesis of Eq. 21.

    ``group_a`` and ``group_b`` are disjoint sets of contact variables assumed independent. Raises
    ValueError if a product mixes the groups in one factor (independence cannot split it).
    """
    group_a, group_b = set(group_a), set(group_b)

    def split(mean):
        result = sp.S.Zero
        for term in sp.Add.make_args(sp.expand(mean.args[0])):
            part_a, part_b = sp.S.One, sp.S.One
            for factor in sp.Mul.make_args(term):
                syms = factor.free_symbols & CONTACT_VARIABLES
                if syms <= group_a:
                    part_a *= factor
                elif syms <= group_b:
                    part_b *= factor
                else:
                    raise ValueError(f"factor {factor} mixes independent groups; cannot split")
            result += _linear(ContactMean, part_a) * _linear(ContactMean, part_b)
        return result

    return expr.replace(lambda e: isinstance(e, ContactMean), split)


def latex(expr, extra=None) -> str:
    """LaTeX of ``expr`` with the paper's symbol spellings (plus ``extra`` {symbol: latex})."""
    return sp.latex(expr, symbol_names={**LATEX_NAMES, **(extra or {})})


def is_zero(expr) -> bool:
    """True when ``expr`` simplifies to zero once averages are in canonical (linear) form."""
    expr = sp.sympify(expr)
    if isinstance(expr, sp.MatrixBase):
        return all(is_zero(e) for e in expr)
    expr = expand_means(expr.doit())
    return sp.simplify(expr) == 0
