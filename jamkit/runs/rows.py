"""The rows of states.csv and timings.csv: one per compression state, and the columns derived from the
whole curve (delta_rho_v, k_star, unjammed), recomputed at every write."""

from __future__ import annotations

import math
import warnings

import numpy as np

from ..measure import bulk_modulus, is_jammed
from ..protocols import PressureDropWarning
from ..records import STATE_COLUMNS

__all__ = ["state_rows", "derive", "unjammed_reasons", "warn_unjammed", "first_jammed"]


def state_rows(st) -> tuple[dict, dict]:
    """The states.csv row and the timings.csv row of a :class:`jamkit.protocols.CompressionState`
    (measures in reduced units; ``relax_residual`` None when not finite; seconds of wall time)."""
    m, rep = st.measures, st.relax_report
    row = {k: m.get(k) for k in STATE_COLUMNS if k in m}
    row.update(index=st.index, d_rho=float(st.d_rho),
               relax_steps=rep.steps if rep else 0, relax_residual=float(rep.residual) if rep else None,
               relax_reason=rep.reason if rep else "none")
    if isinstance(row.get("relax_residual"), float) and not math.isfinite(row["relax_residual"]):
        row["relax_residual"] = None
    return row, {"index": st.index, "wall_seconds": float(st.wall_seconds)}


def derive(rows: list[dict], rho_vc: float | None) -> None:
    """Fill the derived columns in place: delta_rho_v = rho_V - rho_VC (None without ``rho_vc``),
    k_star = rho_V dP*/drho_V (Eq. 30, :func:`jamkit.measure.bulk_modulus`) and unjammed
    (:func:`unjammed_reasons`)."""
    rho = np.array([r["rho_v"] for r in rows])
    ps = np.array([r["p_star"] for r in rows])
    k = bulk_modulus(rho, ps) if len(rows) else []
    for r, kk in zip(rows, k):
        r["k_star"] = float(kk)
        r["delta_rho_v"] = None if rho_vc is None else float(r["rho_v"] - rho_vc)
    for r, why in zip(rows, unjammed_reasons(rows)):
        r["unjammed"] = why


def unjammed_reasons(rows: list[dict]) -> list[str | None]:
    """Per row, why the state has left the jammed branch, or None: a state whose P* is zero (not
    jammed, :func:`jamkit.measure.is_jammed`) after an earlier jammed state (the latest is named).
    Such a state is recorded as it is and marked; its delta_rho_v is still measured from the run's
    jamming point, which it has left (the mark says so; the jamming point is not re-found)."""
    out, jammed_at = [], None
    for r in rows:
        if is_jammed(r["p_star"]):
            jammed_at = r["index"]
            out.append(None)
        elif jammed_at is not None:
            out.append(f"P* = {r['p_star']:.3g} (zero: not above ZERO_PRESSURE) after the jammed state {jammed_at}; "
                       "the packing has left the jamming point that delta_rho_v is measured from")
        else:
            out.append(None)
    return out


def warn_unjammed(rows: list[dict], before: int) -> None:
    """Warn (:class:`PressureDropWarning`) once per run, when the first unjammed state is among
    ``rows[before:]`` (just recorded)."""
    marked = [k for k, r in enumerate(rows) if r.get("unjammed")]
    if marked and marked[0] >= before:
        r = rows[marked[0]]
        warnings.warn(f"state {r['index']} (rho_V = {r['rho_v']:.6g}) unjammed: {r['unjammed']}; it is marked in "
                      "the unjammed column of states.csv.", PressureDropWarning, stacklevel=3)


def first_jammed(rows: list[dict]) -> int | None:
    """The position in ``rows`` of the first state with P* > ZERO_PRESSURE, or None."""
    for i, r in enumerate(rows):
        if is_jammed(r["p_star"]):
            return i
    return None
