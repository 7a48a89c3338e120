"""The paper's printed equations 5-31, as data.

Each entry keeps the LaTeX as it appears in the paper text, and a transcription of every printed
right-hand side into sympy syntax, separated into the parts printed with "=" (``exact``) and the parts
printed with "~" (``approx``). Nothing here is derived and nothing here is corrected: a misprint is
transcribed as printed, so that :mod:`theory.compare` can find it.

Transcription conventions: ``Cm(g)`` is the contact average <g> (over disk-disk contacts), ``Pm(g)``
the particle average (over disks); a sum over contacts is written N_C Cm(.). Eq. 24's differential
relation is transcribed as printed, du/(D-u) = d rho_V / (2 rho_V).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import sympy as sp
from sympy.parsing.sympy_parser import parse_expr, rationalize, standard_transformations

from . import notation as n


@dataclass(frozen=True)
class Approx:
    """A right-hand side printed with "~".

    ``small``/``order``: the printed form claims to match the exact expression to this order in the
    named small quantity (series comparison). With ``small=None`` the "~" stands for the stated
    modelling approximations and the form is compared exactly against the derivation made under those
    approximations. ``rounded``: printed numbers that are rounded results, as {placeholder: value}
    (the placeholder appears in ``rhs``); each must match the derived value within ``digits``.
    """

    rhs: str
    small: str | None = None
    order: int = 1
    rounded: tuple[tuple[str, str], ...] = ()
    digits: float | None = None
    why: str = ""


@dataclass(frozen=True)
class Printed:
    number: str
    latex: str
    exact: tuple[str, ...] = ()
    approx: tuple[Approx, ...] = ()


def _namespace():
    ns = {name: obj for name, obj in vars(n).items() if isinstance(obj, sp.Symbol)}
    ns.update(p_r=n.p_r, p_R=n.p_R, p_rr=n.p_rr)
    ns.update(
        Cm=n.ContactMean,
        Pm=n.ParticleMean,
        sqrt=sp.sqrt,
        pi=sp.pi,
        Abs=sp.Abs,
        DiracDelta=sp.DiracDelta,
        Derivative=sp.Derivative,
        P=sp.Function("P"),
        Pstar=sp.Function("P^*"),
    )
    # Eq. 10: vectors of one contacting pair.
    ns.update(
        f_vec=sp.Matrix(sp.symbols("f_1 f_2", real=True)),
        x_alpha=sp.Matrix(sp.symbols("x_alpha1 x_alpha2", real=True)),
        x_alphabar=sp.Matrix(sp.symbols("x_alphabar1 x_alphabar2", real=True)),
        x_C=sp.Matrix(sp.symbols("x_C1 x_C2", real=True)),
        outer=lambda a, b: a * b.T,
    )
    return ns


PRINTED: tuple[Printed, ...] = (
    Printed("5", r"\rho_V = \frac{A}{A^*} = \frac{N_B r_B^2 + N_S r_S^2}{R^2}",
            exact=("A/A_star", "(N_B*r_B**2 + N_S*r_S**2)/R**2")),
    Printed("6", r"\varphi = \rho_V - \frac{A_{overlap}}{A^*}", exact=("rho_v - A_overlap/A_star",)),
    Printed("7", r"Z = \frac{1}{N} \sum_{\alpha=1}^N Z_{\alpha} \approx \frac{2N_C}{N}",
            exact=("Z_alpha_sum/N",),
            approx=(Approx("2*N_C/N", small="N_W", order=0, why="wall contacts counted in Z_alpha"),)),
    Printed("8", r"\rho_{NC} = \frac{N_C}{A^*} = \frac{Z\rho_V}{2\langle A_G \rangle}",
            exact=("N_C/A_star", "Z*rho_v/(2*A_G)")),
    Printed("9", r"P_a = \frac{f_{tot}}{2\pi R}", exact=("f_tot/(2*pi*R)",)),
    Printed("10", r"\mathbf{T} = \frac{1}{A^*} \sum_{\alpha=1}^N \sum_{\bar{\alpha}=\bar{1}}^{\bar{N}_{\alpha}}"
            r" \mathbf{f}^{\alpha\bar{\alpha}} (\mathbf{x}_C^{\alpha\bar{\alpha}} - \mathbf{x}^{\alpha})"
            r" \approx \frac{1}{A^*} \sum_{\{\alpha\bar{\alpha}\}} \mathbf{f}^{\alpha\bar{\alpha}}"
            r" \mathbf{x}^{\alpha\bar{\alpha}}",
            # Contribution of one disk-disk pair to A* T: both members of the pair in the double sum.
            exact=("outer(f_vec, x_C - x_alpha) + outer(-f_vec, x_C - x_alphabar)",),
            approx=(Approx("outer(f_vec, x_alphabar - x_alpha)", why="contacts with the boundary ignored"),)),
    Printed("11", r"P_b = \left| \frac{1}{2} tr(\mathbf{T}) \right|", exact=("Abs(tr_T/2)",)),
    Printed("12", r"P = \frac{1}{2A^*} \sum_{\{\alpha\bar{\alpha}\}} f_n^{\alpha\bar{\alpha}} x^{\alpha\bar{\alpha}}"
            r" = \frac{1}{2}\rho_{NC} \left[\frac{1}{N_C} \sum_{\{\alpha\bar{\alpha}\}} f_n^{\alpha\bar{\alpha}}"
            r" (r^{\alpha} + r^{\bar{\alpha}} - u^{\alpha\bar{\alpha}}) \right]",
            exact=("N_C*Cm(f_n*x)/(2*A_star)", "rho_nc/2*Cm(f_n*(r1 + r2 - u))")),
    Printed("13", r"P = \frac{1}{2}\rho_{NC} \langle (D - u)f_n \rangle", exact=("rho_nc/2*Cm((D - u)*f_n)",)),
    Printed("14", r"dA^* = \frac{-A^* d\rho_V}{\rho_V}", exact=("-A_star/rho_v",)),
    Printed("15", r"K = -A^* \frac{dP}{dA^*} = \rho_V \frac{dP}{d\rho_V}",
            exact=("-A_star*Derivative(P(A/A_star), A_star)", "rho_v*Derivative(P(rho_v), rho_v)")),
    Printed("16", r"P^* = \frac{1}{4\pi} Z \rho_V \frac{\langle D^2(U - U^2) \rangle}{\langle r^2 \rangle}",
            exact=("Z*rho_v*Cm(D**2*(U - U**2))/(4*pi*Pm(r**2))",)),
    Printed("17", r"p_r(r) = k_B \delta(r - r_B) + k_S \delta(r - r_S)",
            exact=("k_B*DiracDelta(r - r_B) + k_S*DiracDelta(r - r_S)",)),
    Printed("18", r"p_{rr}(r_1, r_2) = p_r(r_1)p_r(r_2)", exact=("p_r(r1)*p_r(r2)",)),
    Printed("19", r"p_R(D) = \iiint \delta(D - r_1 - r_2) p_{rr}(r_1, r_2) dr_1 dr_2 = k_B^2 \delta(D - 2r_B)"
            r" + 2k_B k_S \delta(D - r_B - r_S) + k_S^2 \delta(D - 2r_S)",
            exact=("k_B**2*DiracDelta(D - 2*r_B) + 2*k_B*k_S*DiracDelta(D - r_B - r_S)"
                   " + k_S**2*DiracDelta(D - 2*r_S)",)),
    Printed("20", r"\frac{\langle D^2 \rangle}{\langle r^2 \rangle} = \frac{4\lambda^2 k_B^2 + 2(\lambda + 1)^2"
            r" k_B k_S + 4k_S^2}{\lambda^2 k_B + k_S}",
            exact=("(4*lam**2*k_B**2 + 2*(lam + 1)**2*k_B*k_S + 4*k_S**2)/(lam**2*k_B + k_S)",)),
    Printed("21", r"P^* = \frac{1}{4\pi} \frac{\langle D^2 \rangle}{\langle r^2 \rangle} Z \rho_V \langle U - U^2 \rangle",
            exact=("Cm(D**2)/Pm(r**2)*Z*rho_v*Cm(U - U**2)/(4*pi)",)),
    Printed("22", r"\lambda = \sqrt{1 - \frac{\rho_V}{\rho_V + d\rho_V}} \approx 1 - \frac{d\rho_V}{2\rho_V}",
            exact=("sqrt(1 - rho_v/(rho_v + d_rho_v))",),
            approx=(Approx("1 - d_rho_v/(2*rho_v)", small="d_rho_v", order=1, why="small step d rho_V"),)),
    Printed("23", r"u + du = D - \lambda x", exact=("D - stretch*x",)),
    Printed("24", r"\frac{du}{D - u} = \frac{d\rho_V}{2\rho_V}", exact=("d_rho_v/(2*rho_v)",)),
    Printed("25", r"u = D - (D - u_0) \sqrt{\frac{\rho_{V0}}{\rho_V}}", exact=("D - (D - u0)*sqrt(rho_v0/rho_v)",)),
    Printed("26", r"u = (1 - \sqrt{\frac{\rho_{VC}}{\rho_V}})D", exact=("(1 - sqrt(rho_vc/rho_v))*D",)),
    Printed("27", r"P_{AZ}^* = \frac{1}{4\pi} Z_C \frac{\langle D^2 \rangle}{\langle r^2 \rangle} \sqrt{\rho_{VC}}"
            r" (\sqrt{\rho_V} - \sqrt{\rho_{VC}})",
            exact=("Z_C*Cm(D**2)/Pm(r**2)*sqrt(rho_vc)*(sqrt(rho_v) - sqrt(rho_vc))/(4*pi)",)),
    Printed("28", r"K_{AZ}^* = \frac{1}{8\pi} Z_C \frac{\langle D^2 \rangle}{\langle r^2 \rangle} \sqrt{\rho_{VC} \rho_V}",
            exact=("Z_C*Cm(D**2)/Pm(r**2)*sqrt(rho_vc*rho_v)/(8*pi)",)),
    Printed("29", r"P^* \approx \frac{1}{4\pi} \frac{\langle D^2 \rangle}{\langle r^2 \rangle} K_U (1 - K_U \Delta\rho_V)"
            r" (\rho_{VC} + \Delta\rho_V) Z \Delta\rho_V",
            approx=(Approx("Cm(D**2)/Pm(r**2)*K_U*(1 - K_U*delta_rho_v)*(rho_vc + delta_rho_v)*Z*delta_rho_v/(4*pi)",
                           why="<U> = K_U Delta rho_V and <U^2> ~ <U>^2"),)),
    Printed("30", r"K^* = (\rho_V C + \Delta\rho_V) \frac{dP^*}{d\Delta\rho_V}",
            exact=("(rho_vc + delta_rho_v)*Derivative(Pstar(delta_rho_v), delta_rho_v)",)),
    Printed("31", r"P^*(\Delta\rho_V, \mu) \approx 0.108(1 - 0.345\Delta\rho_V)(0.831 + \Delta\rho_V)\Delta\rho_V"
            r" Z(\Delta\rho_V, \mu)",
            # 0.345 and 0.831 are the fitted inputs K_U, rho_VC; 0.108 is a rounded result.
            approx=(Approx("c*(1 - 0.345*delta_rho_v)*(0.831 + delta_rho_v)*delta_rho_v*Z",
                           rounded=(("c", "0.108"),), digits=0.0005,
                           why="prefactor rounded to three digits"),)),
)


def parse(text: str):
    """Parse one transcription (decimals read as exact rationals, so 0.345 is 69/200)."""
    return parse_expr(text, local_dict=_namespace(), transformations=standard_transformations + (rationalize,))


@lru_cache(maxsize=None)
def printed(number) -> Printed:
    for entry in PRINTED:
        if entry.number == str(number):
            return entry
    raise KeyError(f"no printed form for Eq. {number}")
