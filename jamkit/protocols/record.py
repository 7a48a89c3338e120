"""A run's jamming point, typed: :class:`RunJamming` (its kind a :class:`JammingKind`) and, for a
refined point, :class:`Refinement`; :meth:`RunJamming.as_record` is what run.json's ``jamming`` holds.

The kinds (see :class:`JammingKind`): REFINED (the run's own bracket bisected), BRACKETED (refinement
off: the bracket's midpoint, so that every jammed state has Delta rho_V > 0), AT_OR_BELOW_START (the
start is jammed: rho_VC is None and ``rho_vc_upper_bound`` the start's rho_V), AFFINE_START (the affine
protocols start at a jamming packing found beforehand), PRESSURE_TARGETED and GIVEN_START (a log-steps
run starts at its jamming packing: :func:`jamkit.protocols.jam_at_pressure`'s, or the ``--from`` one).
"""

from __future__ import annotations

from dataclasses import dataclass

from ..measure import is_jammed
from .jamming import JammingKind, JammingPoint, extrapolate_contact_number, extrapolate_jamming

__all__ = ["RunJamming", "Refinement", "STOP_NOTES", "Z_C_NOTE"]

#: What run.json says for each reason the bisection stopped (JammingPoint.stopped).
STOP_NOTES = {
    "converged_width": "the bracket reached jamming_precision",
    "trial_not_converged": "a trial did not reach equilibrium within its step limit, so neither end could move "
                           "to it (n_unconverged); the bracket is wider than jamming_precision",
    "step_budget": "the trial budget (JAMMING_MAX_HALVINGS halvings of the run's own bracket) was spent before "
                   "the bracket reached jamming_precision",
}
#: Which of the three Z_C readings of a refined point matches the paper's definition.
Z_C_NOTE = ("z_c is refined_packing's (packings/jamming.npz, P* = p_star). The paper's Z_C ~ 3.79 (mu = 0) is "
            "the contact number at the jamming point itself (Fig. 5, the Z_C of its fit Z = Z_C + Z_C "
            "sqrt(Delta rho_V)); the paper does not say at which P* it read it. The reading that "
            "matches that definition is extrapolated_p_star_to_0 (the line Z = Z_C + b sqrt(P*) through "
            "the three jammed states of lowest P*); the other two are read at a finite P* above it.")


@dataclass(frozen=True)
class Refinement:
    """What the bisection of a run's own bracket adds to its jamming point: the trial counts, why it
    stopped (one of :data:`jamkit.protocols.STOP_REASONS`), the final ``bracket`` (rho_V), rho_VC
    extrapolated along P* = a (rho_V - rho_VC) through every jammed state (the trials' and the run's;
    None with fewer than two), Z_C read three ways and the notes that qualify them."""

    n_relaxations: int
    n_unconverged: int
    jammed_trials: int
    stopped: str
    bracket: tuple[float, float]
    rho_vc_extrapolated: float | None
    z_c_readings: dict
    notes: tuple[str, ...] = ()

    @classmethod
    def of(cls, jp: JammingPoint, rows: list[dict], fj: int, mu: float) -> "Refinement":
        """From the search's point ``jp``, the run's rows (``fj``: the first jammed one) and its friction."""
        lo, hi = jp.bracket
        jammed_rows = [(r["rho_v"], r["p_star"], r["z"]) for r in rows[fj:] if is_jammed(r["p_star"])]
        points = dict((float(rho), float(ps)) for rho, ps in jp.jammed_points)
        points.update((float(rho), float(ps)) for rho, ps, _ in jammed_rows)
        rho_x = extrapolate_jamming(list(points), list(points.values())) if len(points) >= 2 else None
        zs = [(jp.p_star, jp.z_c)] + [(ps, z) for rho, ps, z in jammed_rows if rho != jp.rho_packing]
        readings = {"first_jammed_state": rows[fj]["z"], "refined_packing": jp.z_c,
                    "extrapolated_p_star_to_0": extrapolate_contact_number(*zip(*zs))}
        notes = []
        if not jp.jammed_trials > 0 and mu > 0:
            notes.append("no trial below the run's first jammed state jammed: the refinement is uninformative "
                         "here; the jamming point is the first jammed state's path-dependent onset (rho_VC only "
                         "bounded by the bracket, whose upper end is that state)")
        if rho_x is None:
            notes.append("rho_vc_extrapolated is null: fewer than two jammed densities, or P* does not rise with "
                         "rho_V")
        elif not lo <= rho_x <= hi:
            notes.append(f"rho_vc_extrapolated = {rho_x:.8g} lies outside the bracket [{lo:.8g}, {hi:.8g}]: P* is "
                         "not linear in rho_V through the first jammed states (contacts still form there), so the "
                         "bracket's midpoint, not the line, is the jamming point")
        return cls(jp.n_relaxations, jp.n_unconverged, jp.jammed_trials, jp.stopped, (float(lo), float(hi)), rho_x,
                   readings, tuple(notes))

    def as_record(self) -> dict:
        """The refinement's keys of run.json's ``jamming``."""
        lo, hi = self.bracket
        rho_x = self.rho_vc_extrapolated
        record = {
            "n_relaxations": self.n_relaxations, "n_unconverged": self.n_unconverged,
            "jammed_trials": self.jammed_trials, "bracket_width": float(hi - lo), "stopped": self.stopped,
            "stopped_because": STOP_NOTES[self.stopped], "trial_below_first_jammed_jammed": self.jammed_trials > 0,
            "rho_vc_extrapolated": rho_x,
            "rho_vc_extrapolated_in_bracket": None if rho_x is None else bool(lo <= rho_x <= hi),
            "z_c_readings": dict(self.z_c_readings), "z_c_note": Z_C_NOTE,
        }
        if self.notes:
            record["jamming_notes"] = list(self.notes)
        return record


@dataclass(frozen=True)
class RunJamming:
    """A run's jamming point: its ``kind``, rho_VC (None when only bounded), Z_C with and without
    rattlers and P* (dimensionless, at the packing the kind names), a ``note`` for the kinds a start
    defines; ``rho_vc_upper_bound`` (AT_OR_BELOW_START); ``rho_packing``, the run's ``bracket`` (rho_V)
    and ``bracket_states`` (indices), and the ``refinement`` (REFINED)."""

    kind: JammingKind
    rho_vc: float | None
    z_c: float | None
    z_c_no_rattlers: float | None
    p_star: float | None
    note: str | None = None
    rho_vc_upper_bound: float | None = None
    rho_packing: float | None = None
    bracket: tuple[float, float] | None = None
    bracket_states: tuple[int, int] | None = None
    refinement: Refinement | None = None

    @classmethod
    def at_start(cls, kind: JammingKind, row: dict, note: str) -> "RunJamming":
        """A jamming point that is the run's start state ``row`` (AFFINE_START, PRESSURE_TARGETED, GIVEN_START)."""
        return cls(kind, row["rho_v"], row["z"], row["z_no_rattlers"], row["p_star"], note)

    @classmethod
    def start_jammed(cls, row: dict, note: str) -> "RunJamming":
        """AT_OR_BELOW_START: the start ``row`` is jammed, so rho_VC is only known to be <= its rho_V."""
        return cls(JammingKind.AT_OR_BELOW_START, None, None, None, row["p_star"], note,
                   rho_vc_upper_bound=row["rho_v"])

    @classmethod
    def from_bracket(cls, rows: list[dict], fj: int, states: tuple[int, int]) -> "RunJamming":
        """BRACKETED: the midpoint of the run's bracket (rows ``fj - 1`` and ``fj``); Z_C and P* of row ``fj``."""
        lo, r = rows[fj - 1], rows[fj]
        return cls(JammingKind.BRACKETED, 0.5 * (lo["rho_v"] + r["rho_v"]), r["z"], r["z_no_rattlers"], r["p_star"],
                   rho_packing=r["rho_v"], bracket=(lo["rho_v"], r["rho_v"]), bracket_states=tuple(states))

    @classmethod
    def refined(cls, jp: JammingPoint, rows: list[dict], fj: int, states: tuple[int, int],
                mu: float) -> "RunJamming":
        """REFINED: the search's point ``jp`` inside the run's bracket (``states``), with its :class:`Refinement`."""
        return cls(JammingKind.REFINED, jp.rho_vc, jp.z_c, jp.z_c_no_rattlers, jp.p_star, rho_packing=jp.rho_packing,
                   bracket=jp.bracket, bracket_states=tuple(states), refinement=Refinement.of(jp, rows, fj, mu))

    def as_record(self) -> dict:
        """run.json's ``jamming``: the keys this kind has, the kind by its name."""
        kind = self.kind
        if kind is JammingKind.AT_OR_BELOW_START:
            return {"kind": kind.value, "rho_vc": None, "rho_vc_upper_bound": self.rho_vc_upper_bound,
                    "p_star_start": self.p_star, "z_c": None, "z_c_no_rattlers": None, "note": self.note}
        record = {"kind": kind.value, "rho_vc": self.rho_vc, "z_c": self.z_c, "z_c_no_rattlers": self.z_c_no_rattlers,
                  "p_star": self.p_star}
        if self.bracket is None:
            return {**record, "note": self.note}
        record.update(rho_packing=self.rho_packing, bracket=list(self.bracket),
                      bracket_states=list(self.bracket_states))
        if self.refinement is not None:
            record.update(self.refinement.as_record())
        return record
