"""RunParams: everything that determines a compression run, validated from one table (:data:`FIELD_RULES`).

Every field has one row: how a value is checked (type as well as range: a hand-edited run.json
arrives here as-is) and whether a run whose value is set away from the default may resume from any
recorded state (``memoryless``; see :meth:`jamkit.protocols.Protocol.resumes_from_any_state`). A new
field without a row is refused when the module is imported, so the resume rule cannot forget one.
Rules between fields (rho_end above rho_start, log steps only with the non-affine protocol, the
number of states a run may make, the memory N needs) follow the table (:data:`CROSS_RULES`).
"""

from __future__ import annotations

import hashlib
import math
import os
from collections.abc import Callable
from dataclasses import dataclass, fields
from pathlib import Path

from ..boundary import BOUNDARIES
from ..constants import (
    BIG_FRACTION,
    D_RHO,
    DEFAULT_BOUNDARY,
    DEFAULT_METHOD,
    DEFAULT_PROTOCOL,
    DEFAULT_TOL,
    JAMMING_PRECISION,
    RUN_N,
    RUN_RHO_END,
    RUN_RHO_START,
    SIZE_RATIO,
)
from ..errors import InputError
from ..io import load_packing
from ..kernels import KERNELS
from ..packing import Packing, require_memory
from ..protocols import LOG_STEP_START, MAX_RUN_STATES, PROTOCOLS
from ..relax import METHODS

__all__ = ["RunParams", "params_from_packing", "start_record", "load_start", "FIELD_RULES", "MAX_RUN_STATES",
           "FieldRule"]


@dataclass(frozen=True)
class RunParams:
    """Everything that determines a compression run (units: lengths d_S, K_n force per length).

    ``n`` disks (``big_fraction`` of them of radius ``size_ratio`` x r_S), friction ``mu``, normal
    stiffness ``kn``; the ``boundary`` and ``protocol`` names (:data:`jamkit.boundary.BOUNDARIES`,
    :data:`jamkit.protocols.PROTOCOLS`); rho_V from ``rho_start`` to ``rho_end`` in steps ``d_rho``
    (``adaptive``: :func:`jamkit.protocols.compress`'s adaptive rule; ``log_steps`` K > 0: K log-spaced
    states per decade of Delta rho_V); the relaxation ``method``, ``kernel`` and force tolerance
    ``tol`` (units K_n d_S); a packing file every ``save_every`` states; the jamming refinement
    (``refine_jamming`` to ``jamming_precision`` in rho_V); a ``from_packing`` start file, and
    ``stepwise_start`` (the paper's stepwise path to rho_start instead of one squeeze).
    Invalid values raise :class:`InputError` (:data:`FIELD_RULES`, :data:`CROSS_RULES`).
    """

    n: int = RUN_N
    size_ratio: float = SIZE_RATIO
    big_fraction: float = BIG_FRACTION
    mu: float = 0.0
    seed: int = 0
    kn: float = 1.0
    boundary: str = DEFAULT_BOUNDARY
    protocol: str = DEFAULT_PROTOCOL
    rho_start: float = RUN_RHO_START
    rho_end: float = RUN_RHO_END
    d_rho: float = D_RHO
    adaptive: bool = False
    rescale_positions: bool = False
    method: str = DEFAULT_METHOD
    kernel: str | None = None
    tol: float = DEFAULT_TOL
    save_every: int = 1
    refine_jamming: bool = True
    jamming_precision: float = JAMMING_PRECISION
    from_packing: str | None = None
    stepwise_start: bool = False
    log_steps: int = 0

    def __post_init__(self) -> None:
        for f in fields(self):
            problem = FIELD_RULES[f.name].check(f.name, getattr(self, f.name))
            if problem:
                raise InputError(problem)
        for rule in CROSS_RULES:
            rule(self)

    def stateful_options(self) -> tuple[str, ...]:
        """The fields set away from their defaults whose row in :data:`FIELD_RULES` is not memoryless
        (a compression with them carries state the checkpoint does not hold)."""
        return tuple(f.name for f in fields(self)
                     if not FIELD_RULES[f.name].memoryless and getattr(self, f.name) != f.default)


# --- the table -----------------------------------------------------------------------------------------

def _is_number(v) -> bool:
    return not isinstance(v, bool) and isinstance(v, (int, float)) and math.isfinite(v)


def _is_integer(v) -> bool:
    return not isinstance(v, bool) and isinstance(v, int)


def real(low: float = -math.inf, *, strict: bool = False, high: float = math.inf) -> Callable:
    """A finite number >= ``low`` (> with ``strict``) and <= ``high``."""
    def check(name: str, v) -> str | None:
        # The checks' order fixes which sentence a value gets: type first, then range.
        if not _is_number(v):
            return f"{name} must be a finite number, got {v!r}."
        if high < math.inf and not low <= v <= high:
            return f"{name} must be in [{low:g}, {high:g}], got {v!r}."
        if v < low or (strict and v == low):
            return f"{name} must be {'>' if strict else '>='} {low:g}, got {v!r}."
        return None
    return check


def bounded(says: str, low: float, *, strict: bool = False) -> Callable:
    """A finite number >= ``low`` (> with ``strict``); any other value is refused with ``says``."""
    def check(name: str, v) -> str | None:
        ok = _is_number(v) and (v > low if strict else v >= low)
        return None if ok else f"{says}, got {v!r}."
    return check


def integer(low: int, says: str | None = None) -> Callable:
    """An int (not a bool) >= ``low``; refused with ``says`` when given, else a sentence naming the field."""
    def check(name: str, v) -> str | None:
        if _is_integer(v) and v >= low:
            return None
        return f"{says or f'{name} must be an integer >= {low}'}, got {v!r}."
    return check


def choice(options: Callable[[], tuple]) -> Callable:
    """One of the names ``options()`` returns (read when checked: the registries are the lists)."""
    def check(name: str, v) -> str | None:
        names = options()
        return None if v in names else f"{name} must be one of {', '.join(map(repr, names))}, got {v!r}."
    return check


def flag(name: str, v) -> str | None:
    """True or False."""
    return None if isinstance(v, bool) else f"{name} must be true or false, got {v!r}."


def file_name(name: str, v) -> str | None:
    """None or a string (the path of a packing file)."""
    return None if v is None or isinstance(v, str) else f"{name} must be a file name, got {v!r}."


@dataclass(frozen=True)
class FieldRule:
    """How one RunParams field is checked (``check(name, value)``: None when valid, else the sentence
    to raise) and whether it is ``memoryless``: a compression with the field set away from its default
    goes on from any recorded state exactly as it would have (False: it is replayed on resume)."""

    check: Callable[[str, object], str | None]
    memoryless: bool = True


#: Field name -> its rule; one row per RunParams field (checked at import).
FIELD_RULES: dict[str, FieldRule] = {
    "n": FieldRule(integer(1, "N must be a positive integer")),
    "size_ratio": FieldRule(real(1.0)),
    "big_fraction": FieldRule(real(0.0, high=1.0)),
    "mu": FieldRule(bounded("friction coefficient mu must be >= 0", 0.0)),
    "seed": FieldRule(integer(0)),
    "kn": FieldRule(bounded("K_n must be > 0", 0.0, strict=True)),
    "boundary": FieldRule(choice(lambda: tuple(BOUNDARIES))),
    "protocol": FieldRule(choice(lambda: tuple(PROTOCOLS))),
    "rho_start": FieldRule(real(0.0, strict=True)),
    "rho_end": FieldRule(real()),
    "d_rho": FieldRule(real(0.0, strict=True)),
    "adaptive": FieldRule(flag),
    "rescale_positions": FieldRule(flag),
    "method": FieldRule(choice(lambda: tuple(METHODS))),
    "kernel": FieldRule(choice(lambda: (None, *KERNELS))),
    "tol": FieldRule(real(0.0, strict=True)),
    "save_every": FieldRule(integer(1)),
    "refine_jamming": FieldRule(flag),
    "jamming_precision": FieldRule(real(0.0, strict=True)),
    "from_packing": FieldRule(file_name),
    "stepwise_start": FieldRule(flag),
    # A log grid is replayed on resume: it has not been shown to go on from any state as it would have.
    "log_steps": FieldRule(integer(0, "log_steps (points per decade, 0 = off) must be an integer >= 0"),
                           memoryless=False),
}
if set(FIELD_RULES) != {f.name for f in fields(RunParams)}:  # pragma: no cover - a developer's slip
    raise ImportError("jamkit.runs.params.FIELD_RULES must hold one row per RunParams field.")


def _memory(par: RunParams) -> None:
    require_memory(par.n, "a compression run")


def _range(par: RunParams) -> None:
    if not par.rho_end > par.rho_start:
        raise InputError(f"rho_end ({par.rho_end}) must be larger than rho_start ({par.rho_start}).")


def _log_steps_alone(par: RunParams) -> None:
    if par.log_steps and (par.adaptive or not PROTOCOLS[par.protocol].takes_log_steps):
        raise InputError("log_steps works with the nonaffine protocol and without adaptive steps.")


def _state_count(par: RunParams) -> None:
    """Refuse a d_rho or log_steps that would make more than MAX_RUN_STATES states (an upper estimate:
    log-spaced states run from LOG_STEP_START above a jamming density that is > 0)."""
    if par.log_steps:
        decades = max(math.log10(par.rho_end / LOG_STEP_START), 0.0)
        count, what = par.log_steps * decades, (f"log_steps = {par.log_steps} states per decade over up to "
                                                f"{decades:.1f} decades of Delta rho_V")
        fix = f"use at most {int(MAX_RUN_STATES / max(decades, 1.0))} per decade"
    else:
        count = (par.rho_end - par.rho_start) / par.d_rho
        what = f"d_rho = {par.d_rho!r} from rho_start = {par.rho_start!r} to rho_end = {par.rho_end!r}"
        fix = f"use d_rho >= {(par.rho_end - par.rho_start) / MAX_RUN_STATES:.3g}"
    if count > MAX_RUN_STATES:
        raise InputError(f"{what} would make about {count:.3g} states, more than the {MAX_RUN_STATES} a run may "
                         f"hold (each is a relaxation and a packing file); {fix}.")


#: Rules between fields, in order, after every field passed its own row.
CROSS_RULES: tuple[Callable[[RunParams], None], ...] = (_memory, _range, _log_steps_alone, _state_count)


# --- a start from a packing file -------------------------------------------------------------------------

def params_from_packing(path: str | os.PathLike, **overrides) -> RunParams:
    """RunParams for a compression that starts from the packing file ``path`` (``--from``).

    N, the boundary kind, the start density rho_start, the size ratio and big fraction, K_n and mu are
    the file's; ``overrides`` may change mu and K_n (the law is then replaced for the run, and run.json
    records both) and every protocol option, but not what the file fixes (N, boundary, rho_start).
    """
    p = load_packing(path)
    fixed = _start_fields(p)
    clash = [k for k in ("n", "boundary", "rho_start", "size_ratio", "big_fraction")
             if k in overrides and overrides[k] != fixed[k]]
    if clash:
        raise InputError(f"--from {str(path)!r} fixes {', '.join(clash)} (the file has "
                         + ", ".join(f"{k} = {fixed[k]!r}" for k in clash) + "); drop those options.")
    # The absolute path: a resume from another working directory must find the same file.
    values = {**fixed, "mu": p.law.mu, "kn": p.law.kn, **overrides, "from_packing": str(Path(path).resolve())}
    return RunParams(**values)


def _start_fields(p: Packing) -> dict:
    """The RunParams fields a start packing fixes."""
    small = float(p.radii.min())
    big = p.radii > small * (1 + 1e-9)
    return dict(n=p.n, boundary=p.boundary.kind, rho_start=float(p.rho_v),
                size_ratio=float(p.radii.max() / small), big_fraction=float(big.mean()))


def start_record(path: str, p: Packing, run_law: tuple[float, float]) -> dict:
    """What run.json says about a ``--from`` start: the file (path, sha256) and its N, boundary and law
    (``run_law``: the run's (K_n, mu); ``law_replaced`` says whether they differ from the file's)."""
    law = p.law
    return {
        "file": str(Path(path).resolve()), "sha256": hashlib.sha256(Path(path).read_bytes()).hexdigest(),
        "n": p.n, "rho_v": float(p.rho_v), "boundary": {"kind": p.boundary.kind, "size": float(p.boundary.size)},
        "law": {"kn": law.kn, "mu": law.mu, "ks_ratio": law.ks_ratio, "normal_damping": law.normal_damping,
                "tangential_damping": law.tangential_damping},
        "law_replaced": run_law != (law.kn, law.mu),
    }


def load_start(par: RunParams) -> Packing | None:
    """The ``--from`` packing, checked against ``par`` (which must carry the file's N, boundary, rho_start;
    :func:`params_from_packing` builds such params); None without ``from_packing``."""
    if not par.from_packing:
        return None
    p = load_packing(par.from_packing)
    fixed = _start_fields(p)
    bad = [k for k in ("n", "boundary") if getattr(par, k) != fixed[k]]
    if not math.isclose(par.rho_start, fixed["rho_start"], rel_tol=1e-12):
        bad.append("rho_start")
    if bad:
        raise InputError(f"the start packing {par.from_packing!r} has " + ", ".join(f"{k} = {fixed[k]!r}" for k in bad)
                         + " but the run parameters say " + ", ".join(f"{k} = {getattr(par, k)!r}" for k in bad)
                         + "; build them with jamkit.runs.params_from_packing.")
    return p
