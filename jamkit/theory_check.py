"""Theory against simulation: the paper's pressure and modulus formulas applied to measured states.

No sympy here: the formulas come from the generated :mod:`jamkit.formulas`, the K* stencil from
:func:`jamkit.measure.pressure_slope` (the one the runs use).

Input: a mapping of equal-length 1-D arrays, one entry per state, with the columns of the solver's
``states.csv`` (:data:`REQUIRED_KEYS`). All pressures are reduced (divided by K_n):

* ``p_wall`` = P_a/K_n (Eq. 9; all-NaN in a periodic box), ``p_stress`` = exact stress-form P/K_n
  including wall contacts, ``p_stress_branch`` = branch-vector P_b/K_n over disk-disk contacts
  (Eqs. 10-11), ``p_star`` = p_wall (or p_stress in a periodic box);
* ``z`` = 2 N_C / N (disk-disk contacts, rattlers included), ``u_mean`` = <U>, ``u2_mean`` = <U^2>
  over disk-disk contacts, ``d2_over_r2`` = <D^2>_contacts / <r^2>_disks, ``d2u_over_r2`` =
  <D^2 (U - U^2)>_contacts / <r^2>_disks, ``k_star`` = K* from finite differences of P*(Delta rho_V).

What must agree, and how well:

* **Eq. 16 vs p_stress_branch: to round-off.** With z = 2N_C/N (rattlers included), <r^2> over all
  disks and rho_V = (disk area)/(container area), Eq. 16 is an algebraic rewriting of the branch-vector
  pressure (1/2A*) sum K_n u (D - u). A relative difference above ~1e-12 means the inputs are
  inconsistent (e.g. z without rattlers, or a different area), not that the theory is off.
* **Eq. 21: approximate.** It assumes D and U independent (<D^2 U> = <D^2><U>, ...). With the measured
  d2_over_r2 the error is only that correlation; with Eq. 20's value it also carries the product-
  distribution hypothesis of Eq. 18 (contacts over-sample big disks).
* **Eq. 29: approximate.** On top of Eq. 21 it assumes <U> = K_U Delta rho_V (linear) and
  <U^2> ~ <U>^2 (which over-estimates P*, since Var U >= 0). It uses Eq. 20's <D^2>/<r^2>, as the
  paper does. Defined for Delta rho_V >= 0 only (NaN below jamming).
* **p_wall vs p_stress_branch: approximate.** The branch form ignores the wall contacts (the "~" of
  Eq. 10); the difference is O(boundary/bulk), shrinking with N. p_stress (exact stress form with wall
  contacts) is the one that should match p_wall in mechanical equilibrium.
* **K* by Eq. 30 on the Eq. 29 curve vs k_star: approximate** (inherits Eq. 29's assumptions, plus
  finite-difference error; the stencil is :func:`jamkit.measure.pressure_slope`, the one the runs use
  for k_star, so at the end states both sides carry the same first-order end error).

Relative differences are (predicted - reference)/|reference|; 0 when both are 0, +-inf when only the
reference is 0, NaN when either is NaN.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping

import numpy as np

from . import formulas, report
from .constants import BIG_FRACTION, SIZE_RATIO
from .errors import InputError, RunDirectoryError
from .measure import pressure_slope

__all__ = ["REQUIRED_KEYS", "compare_states", "fit_k_u", "format_table", "relative_difference", "check_run"]

REQUIRED_KEYS = (
    "rho_v",
    "delta_rho_v",
    "z",
    "p_wall",
    "p_stress",
    "p_stress_branch",
    "p_star",
    "u_mean",
    "u2_mean",
    "d2_over_r2",
    "d2u_over_r2",
    "k_star",
)

#: Tolerance on delta_rho_v == rho_v - rho_vc: both come from the same solver, so they agree to
#: round-off of quantities of order 1; 1e-9 leaves room for values printed with ~10 digits in a csv.
DELTA_CONSISTENCY = 1e-9

DEFAULT_COLUMNS = (
    "delta_rho_v",
    "z",
    "p_star",
    "p_stress_branch",
    "rel_eq16_vs_branch",
    "p_eq21",
    "rel_eq21_vs_p_star",
    "p_eq29",
    "rel_eq29_vs_p_star",
    "rel_p_wall_vs_branch",
    "k_star",
    "k_eq30_eq29",
    "rel_k_eq30_eq29_vs_k_star",
)


def _columns(states) -> dict[str, np.ndarray]:
    """Validate ``states`` and return float copies of the required columns."""
    if not isinstance(states, Mapping) and not hasattr(states, "keys"):
        raise ValueError("states must be a mapping of column name -> 1-D array (e.g. a dict or the "
                         "columns of states.csv)")
    missing = [k for k in REQUIRED_KEYS if k not in states.keys()]
    if missing:
        raise ValueError(f"states is missing the columns {missing}; required: {list(REQUIRED_KEYS)}")
    cols = {}
    for key in REQUIRED_KEYS:
        try:
            arr = np.array(states[key], dtype=float)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"column {key!r} must be numeric: {exc}") from None
        if arr.ndim != 1:
            raise ValueError(f"column {key!r} must be 1-D (one value per state), got shape {arr.shape}")
        cols[key] = arr
    lengths = {k: len(v) for k, v in cols.items()}
    if len(set(lengths.values())) != 1:
        raise ValueError(f"all columns must have the same length (one entry per state), got {lengths}")
    if next(iter(lengths.values())) == 0:
        raise ValueError("states has no rows: nothing to compare")
    return cols


def _positive_scalar(name, value):
    try:
        value = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number, got {value!r}") from None
    if not (math.isfinite(value) and value > 0):
        raise ValueError(f"{name} must be finite and > 0, got {value}")
    return value


def fit_k_u(delta_rho_v, u_mean) -> float:
    """K_U of <U> = K_U Delta rho_V: least squares through the origin over jammed states.

    Uses the states with delta_rho_v > 0 and finite u_mean: K_U = sum(x y) / sum(x^2).
    """
    x = np.asarray(delta_rho_v, dtype=float)
    y = np.asarray(u_mean, dtype=float)
    if x.shape != y.shape or x.ndim != 1:
        raise ValueError(f"delta_rho_v and u_mean must be 1-D of equal length, got {x.shape} and {y.shape}")
    mask = np.isfinite(x) & np.isfinite(y) & (x > 0)
    if not mask.any():
        raise ValueError("cannot fit K_U: no jammed state (delta_rho_v > 0 with finite u_mean); "
                         "pass k_u explicitly")
    x, y = x[mask], y[mask]
    return float(np.dot(x, y) / np.dot(x, x))


def relative_difference(predicted, reference):
    """(predicted - reference)/|reference|, elementwise; 0 if both are 0, +-inf if only reference is."""
    p = np.asarray(predicted, dtype=float)
    r = np.asarray(reference, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        out = (p - r) / np.abs(r)
    both_zero = (p == 0) & (r == 0)
    only_ref_zero = (r == 0) & (p != 0) & np.isfinite(p)
    out = np.where(both_zero, 0.0, out)
    out = np.where(only_ref_zero, np.copysign(np.inf, p), out)
    return out


def _k_from_eq29(delta, p29, rho_vc):
    """Eq. 30 on the Eq. 29 curve: (rho_VC + Delta rho_V) dP*/dDelta rho_V over the jammed states."""
    k = np.full_like(delta, np.nan)
    jammed = np.flatnonzero((delta > 0) & np.isfinite(p29))
    if jammed.size < 2:  # a slope needs two points; too few states is not an error
        return k
    order = jammed[np.argsort(delta[jammed], kind="stable")]
    x = delta[order]
    if np.any(np.diff(x) <= 0):
        raise ValueError("delta_rho_v has repeated values among jammed states; finite differences need "
                         "distinct abscissae (average repeated states first)")
    slope = pressure_slope(x, p29[order])  # the same stencil as the runs' k_star
    k[order] = formulas.k_star_eq30(rho_vc, x, slope)
    return k


def compare_states(states, *, size_ratio, big_fraction, rho_vc, k_u=None) -> list[dict]:
    """Per-state predictions of P* (Eqs. 16, 21, 29) and K* (Eq. 30 on Eq. 29) against measurements.

    Parameters
    ----------
    states : mapping of 1-D arrays with the keys :data:`REQUIRED_KEYS` (one entry per state).
    size_ratio, big_fraction : lambda = r_B/r_S and k_B, for Eq. 20's <D^2>/<r^2>.
    rho_vc : critical volume density; delta_rho_v must equal rho_v - rho_vc.
    k_u : slope of <U> = K_U Delta rho_V; fitted with :func:`fit_k_u` when None.

    Returns
    -------
    list of dicts, one per state in input order: the inputs, the predictions ``p_eq16``, ``p_eq21``
    (measured d2_over_r2), ``p_eq21_eq20`` (Eq. 20's value), ``p_eq29``, ``k_eq30_eq29``, their
    relative differences ``rel_<prediction>_vs_p_star`` / ``_vs_branch`` (and ``_vs_k_star``), the
    wall-vs-branch differences, and the constants used (``k_u``, ``d2_over_r2_eq20``).
    """
    cols = _columns(states)
    size_ratio = _positive_scalar("size_ratio", size_ratio)
    rho_vc = _positive_scalar("rho_vc", rho_vc)
    try:
        big_fraction = float(big_fraction)
    except (TypeError, ValueError):
        raise ValueError(f"big_fraction must be a number, got {big_fraction!r}") from None
    if not 0.0 <= big_fraction <= 1.0:
        raise ValueError(f"big_fraction is the number fraction k_B of big disks, in [0, 1]; got {big_fraction}")

    rho, delta = cols["rho_v"], cols["delta_rho_v"]
    mismatch = np.nanmax(np.abs(rho - delta - rho_vc)) if np.isfinite(rho - delta).any() else 0.0
    if mismatch > DELTA_CONSISTENCY * max(1.0, rho_vc):
        raise ValueError(f"delta_rho_v is not rho_v - rho_vc (largest mismatch {mismatch:.3g}); pass the "
                         "rho_vc that was used to compute delta_rho_v")
    if k_u is None:
        k_u = fit_k_u(delta, cols["u_mean"])
    else:
        try:
            k_u = float(k_u)
        except (TypeError, ValueError):
            raise ValueError(f"k_u must be a number or None, got {k_u!r}") from None
        if not math.isfinite(k_u):
            raise ValueError(f"k_u must be finite, got {k_u}")

    g20 = float(formulas.d2_over_r2(size_ratio, big_fraction))
    z = cols["z"]
    with np.errstate(invalid="ignore"):
        pred = {
            "p_eq16": formulas.p_star_eq16(z, rho, cols["d2u_over_r2"]),
            "p_eq21": formulas.p_star_eq21(z, rho, cols["u_mean"], cols["u2_mean"], cols["d2_over_r2"]),
            "p_eq21_eq20": formulas.p_star_eq21(z, rho, cols["u_mean"], cols["u2_mean"], g20),
            "p_eq29": np.where(delta >= 0, formulas.p_star_eq29(z, rho_vc, delta, k_u, g20), np.nan),
        }
    pred["k_eq30_eq29"] = _k_from_eq29(delta, pred["p_eq29"], rho_vc)

    rel = {}
    for name in ("p_eq16", "p_eq21", "p_eq21_eq20", "p_eq29"):
        short = name[2:]
        rel[f"rel_{short}_vs_p_star"] = relative_difference(pred[name], cols["p_star"])
        rel[f"rel_{short}_vs_branch"] = relative_difference(pred[name], cols["p_stress_branch"])
    rel["rel_p_wall_vs_branch"] = relative_difference(cols["p_wall"], cols["p_stress_branch"])
    rel["rel_p_stress_vs_branch"] = relative_difference(cols["p_stress"], cols["p_stress_branch"])
    rel["rel_p_star_vs_branch"] = relative_difference(cols["p_star"], cols["p_stress_branch"])
    rel["rel_k_eq30_eq29_vs_k_star"] = relative_difference(pred["k_eq30_eq29"], cols["k_star"])

    table = {**cols, **pred, **rel}
    n_states = len(rho)
    rows = []
    for i in range(n_states):
        row = {key: float(values[i]) for key, values in table.items()}
        row["k_u"] = float(k_u)
        row["d2_over_r2_eq20"] = g20
        rows.append(row)
    return rows


def format_table(rows, columns=DEFAULT_COLUMNS) -> str:
    """Fixed-width text table of ``rows`` (from :func:`compare_states`) for the given columns."""
    rows = list(rows)
    missing = sorted({c for c in columns for r in rows if c not in r})
    if missing:
        raise InputError(f"rows lack the columns {missing}; pass rows from compare_states or other columns.")
    lines = [report.format_table(rows, columns, digits=5)]
    if rows:
        lines.append(f"K_U = {rows[0]['k_u']:.6g}, <D^2>/<r^2> (Eq. 20) = {rows[0]['d2_over_r2_eq20']:.6g}")
    return "\n".join(lines) + "\n"


def check_run(rundir, as_json: bool = False) -> str:
    """``jamkit theory-check RUNDIR``: :func:`compare_states` on a run directory, as a table or JSON.

    Reads ``states.csv`` (pressures divided by the run's K_n to make them reduced) and ``run.json``
    (size ratio, fraction of big disks, and rho_VC from the jamming search).
    """
    from pathlib import Path

    from .runs import read_states

    d = Path(rundir)
    try:
        meta = json.loads((d / "run.json").read_text())
    except (OSError, ValueError):
        raise RunDirectoryError(f"{str(d)!r} is not a jamkit run directory (no readable run.json).") from None
    jam = meta.get("jamming")
    if not jam:
        raise RunDirectoryError(f"run {str(d)!r} has no jamming point (it did not jam, or is unfinished); "
                                "the theory is written in terms of rho_VC.")
    par = meta.get("params", {})
    cols = read_states(d)
    kn = float(par.get("kn", 1.0))
    for key in ("p_wall", "p_stress", "p_stress_branch"):
        cols[key] = cols[key] / kn
    rows = compare_states(cols, size_ratio=float(par.get("size_ratio", SIZE_RATIO)),
                          big_fraction=float(par.get("big_fraction", BIG_FRACTION)), rho_vc=float(jam["rho_vc"]))
    if as_json:
        return report.json_text(rows)
    return format_table(rows)
