"""The loop that joins a protocol (:mod:`jamkit.protocols`) to a run directory (:mod:`jamkit.runs.store`):
start or resume a run, commit each state, find the jamming point, finish.

See :mod:`jamkit.runs` for the life of a run. A resume goes on from the last committed state when the
run's protocol says its compression is memoryless there (:meth:`jamkit.protocols.Protocol.resumes_from_any_state`),
else it replays the path from the start, checking every recomputed state against the record.
"""

from __future__ import annotations

import json
import time
from collections.abc import Mapping
from dataclasses import asdict, dataclass
from pathlib import Path

from .. import constants
from ..errors import InputError, JamkitError, RunDirectoryError
from ..io import save_packing
from ..packing import Packing
from ..protocols import Protocol, compress, protocol_of, refine_jamming
from .background import Background, use_background
from .faults import Faults
from .params import RunParams, load_start, start_record
from .rows import derive, first_jammed, state_rows, warn_unjammed
from .store import Checkpoint, RunDirectory, RunResult

__all__ = ["run_compression", "END_RTOL"]

#: A state counts as the last one when its rho_V is within this relative distance of rho_end
#: (compress lands on rho_end exactly up to round-off of the stretch ratios).
END_RTOL = 1e-12


def run_compression(out: str | Path, par: RunParams | None = None, *, resume: bool | str = False,
                    given: Mapping | None = None, progress: bool = False, faults: Faults | None = None) -> RunResult:
    """Run (or resume) a compression into run directory ``out``; see :mod:`jamkit.runs`.

    ``resume=False`` starts a new run (``out`` must not exist or be empty); ``True`` continues the run in
    ``out`` with its own parameters (``par`` must be None or equal to them); ``"auto"`` starts, resumes,
    or returns a complete run with parameters ``par`` as it is. A ``--from`` start is given by
    ``par.from_packing`` (see :func:`jamkit.runs.params_from_packing`). ``given``: on resume, some run
    parameters (field name -> value, e.g. the options typed with ``--resume``) that must equal the run's
    own (:meth:`RunDirectory.check_resume`). ``faults``: the test seam (:mod:`jamkit.runs.faults`).
    """
    d = Path(out)
    if resume not in (False, True, "auto"):
        raise InputError(f"resume must be False, True or 'auto', got {resume!r}.")
    if resume == "auto":
        resume = (d / "run.json").is_file()
    if resume:
        rd = RunDirectory.open(d, faults)
        try:
            rd.check_resume({**(asdict(par) if par is not None else {}), **(given or {})})
        except BaseException:
            rd.close()
            raise
        par = rd.params
        if rd.status == "complete":
            with rd:
                return rd.result()
        start = None  # loaded by _run if no state was committed yet
    else:
        par = par or RunParams()
        start = load_start(par)
        if start is not None and not par.rho_end > start.rho_v:
            raise InputError(f"rho_end = {par.rho_end!r} must exceed the start packing's rho_V = {start.rho_v:.6g}.")
        record = start_record(par.from_packing, start, (par.kn, par.mu)) if start is not None else None
        rd = RunDirectory.create(d, par, record, faults)
    with rd:
        try:
            return _run(rd, par, start, progress)
        except BaseException as exc:
            if not rd.committed and rd.checkpoint() is None and not resume:
                rd.discard()
            elif isinstance(exc, JamkitError):
                rd.fail(exc)
            raise


def _start_packing(proto: Protocol, par: RunParams, start: Packing | None) -> tuple[Packing, float]:
    """The packing the recorded compression starts from (the protocol's start), and the seconds it took."""
    t = time.perf_counter()
    p = proto.start(par, start if start is not None else load_start(par))
    return p, time.perf_counter() - t


@dataclass
class _Session:
    """One process's part of a run: its number (0 = first, k = k-th resume), when it began (perf_counter
    seconds), the compression seconds of the sessions before, whether to show a progress bar, and the
    jamming bisection running in the background since the bracket became known (None: not started)."""

    number: int
    began: float
    elapsed_before: float
    progress: bool
    jamming: Background | None = None


def _run(rd: RunDirectory, par: RunParams, start: Packing | None, progress: bool) -> RunResult:
    proto = protocol_of(par)
    timings = dict(rd.meta.get("timings") or {})
    ck = rd.checkpoint()
    number = 0 if ck is None else max((t.get("session", 0) for t in ck.timings), default=-1) + 1
    if ck is None:
        p, timings["start_seconds"] = _start_packing(proto, par, start)
        rd.record_timings(timings)
        ck = Checkpoint(p, [], [])
    session = _Session(number, time.perf_counter(), ck.elapsed, progress)
    fresh, replay = not ck.rows, None
    if not fresh and not _is_last(ck.rows[-1]["rho_v"], par) and not proto.resumes_from_any_state(par):
        # The compression carries state of its own that the checkpoint does not hold: recompute the
        # path from the start, checking it against the recorded states, and go on from there.
        replay = Checkpoint(ck.packing, ck.rows, ck.timings)
        ck = Checkpoint(_start_packing(proto, par, None)[0], [], [], elapsed=ck.elapsed, digests=ck.digests)
        fresh = True
    elif ck.lower is not None:
        _bisect_early(par, ck, session)  # resumed after the bracket was committed
    if fresh or not _is_last(ck.rows[-1]["rho_v"], par):
        _compress_into(rd, par, proto, ck, fresh, session, replay)
    timings["compression_seconds"] = ck.elapsed  # summed over sessions
    jamming = _jamming(rd, par, ck, timings, session, proto)
    rd.finish(jamming, timings, ck.rows, _kernel_name(par.kernel), ck.digests)
    return RunResult(ck.rows, jamming, timings, rd.path, ck.timings)


def _is_last(rho_v: float, par: RunParams) -> bool:
    return rho_v >= par.rho_end * (1 - END_RTOL)


def _same_row(row: dict, recorded: dict) -> bool:
    """``row`` equals the recorded one in every column it has (derived columns aside), NaN == NaN."""
    keys = sorted(row)
    return json.dumps([row[k] for k in keys]) == json.dumps([recorded.get(k) for k in keys])


def _states(par: RunParams, proto: Protocol, ck: Checkpoint, fresh: bool):
    """The compression from the checkpoint's state to rho_end (its first state, when not ``fresh``, is
    the checkpoint's own and already recorded: skipped)."""
    fj = first_jammed(ck.rows)
    states = compress(
        ck.packing, par.rho_end, par.d_rho, protocol=proto, adaptive=par.adaptive,
        rescale_positions=par.rescale_positions, method=par.method, tol=par.tol, kernel=par.kernel,
        start_index=ck.rows[-1]["index"] if ck.rows else 0,
        rho_first_jammed=None if fj is None else ck.rows[fj]["rho_v"], relax_start=fresh,
        log_steps=par.log_steps or None, rho_jamming=ck.rows[0]["rho_v"] if ck.rows else None,
    )
    if not fresh:
        next(states)
    return states


def _compress_into(rd: RunDirectory, par: RunParams, proto: Protocol, ck: Checkpoint, fresh: bool,
                   session: _Session, replay: Checkpoint | None = None) -> None:
    """Compress from the checkpoint's state to rho_end, committing every state into ``ck`` and ``rd``.
    With ``replay`` (the recorded checkpoint), ``ck`` is the start and the states already recorded are
    recomputed, checked and kept with their original timings, not committed again."""
    p0 = ck.packing
    bar = _progress(par, p0.rho_v, session.progress)
    for st in _states(par, proto, ck, fresh):
        prev = ck.packing
        replaying = replay is not None and len(ck.rows) < len(replay.rows)
        _append(rd, ck, st, session.number, replay if replaying else None)
        fj = first_jammed(ck.rows)
        if fj is not None and fj == len(ck.rows) - 1 and fj > 0:
            # The first jammed state: keep the bracket (last unjammed, first jammed) with the checkpoint.
            ck.bracket, ck.lower, ck.upper = (ck.rows[fj - 1]["index"], st.index), prev, st.packing
            ck.save_file(rd.path / "packings" / "bracket_lower.npz", prev)
            ck.save_file(rd.path / "packings" / "bracket_upper.npz", st.packing)
            _bisect_early(par, ck, session)
        ck.packing = st.packing
        derive(ck.rows, None if fj is None else ck.rows[fj]["rho_v"])
        if not replaying:
            warn_unjammed(ck.rows, len(ck.rows) - 1)
        ck.elapsed = session.elapsed_before + time.perf_counter() - session.began
        if not replaying:
            rd.commit(ck, st.index % par.save_every == 0 or _is_last(st.rho_v, par))
        if bar is not None:
            bar.update(max(round((st.rho_v - p0.rho_v) * 1e4) - bar.n, 0))
            bar.set_postfix_str(f"rho_V={st.rho_v:.4f} Z={st.measures['z']:.3f} P*={st.measures['p_star']:.3e}")
    if bar is not None:
        bar.close()


def _append(rd: RunDirectory, ck: Checkpoint, st, session: int, replay: Checkpoint | None) -> None:
    """Append the state ``st``'s rows to ``ck``; while replaying, the recorded rows instead, after checking
    that the recomputed state reproduces them."""
    row, timing = state_rows(st)
    if replay is None:
        ck.rows.append(row)
        ck.timings.append({**timing, "session": session})
        return
    recorded = replay.rows[len(ck.rows)]
    if not _same_row(row, recorded):
        raise RunDirectoryError(f"resuming {str(rd.path)!r} did not reproduce its recorded state "
                                f"{recorded.get('index')} (another jamkit version or machine?); "
                                "start the run afresh in a new --out.")
    ck.rows.append(recorded)
    ck.timings.append(replay.timings[len(ck.rows) - 1])


def _bisect(par: RunParams, lower: Packing, upper: Packing):
    """The bisection of the run's jamming bracket (its last unjammed and first jammed packings)."""
    return refine_jamming(lower, upper.rho_v, upper, precision=par.jamming_precision, method=par.method,
                          tol=par.tol, kernel=par.kernel, rescale_positions=par.rescale_positions)


def _bisect_early(par: RunParams, ck: Checkpoint, session: _Session) -> None:
    """Start the bisection on a second thread now that the bracket is known, when the run will refine it and
    the machine has a core to spare (constants.JAMMING_BACKGROUND_MIN_DISKS). Its inputs are the two bracket
    packings, which nothing writes afterwards (a new state is a new Packing), so the result is the same."""
    if session.jamming is None and par.refine_jamming and ck.lower is not None \
            and use_background(ck.lower.n, constants.JAMMING_BACKGROUND_MIN_DISKS):
        lower, upper = ck.lower, ck.upper
        session.jamming = Background(lambda: _bisect(par, lower, upper), name="jamkit-jamming")


def _jamming(rd: RunDirectory, par: RunParams, ck: Checkpoint, timings: dict, session: _Session,
             proto: Protocol) -> dict | None:
    """The run's jamming point (the protocol's :class:`jamkit.protocols.RunJamming`) as run.json records
    it, or None when the run has no states or never jammed. A refinement saves packings/jamming.npz and
    its seconds (``timings["jamming_seconds"]``: the bisection's own, wherever it ran); it is the one
    started in the background (:func:`_bisect_early`) when there is one."""
    if not ck.rows:
        return None

    def refine():
        if session.jamming is not None:
            jp, seconds = session.jamming.result(), session.jamming.seconds
        else:
            t = time.perf_counter()
            jp = _bisect(par, ck.lower, ck.upper)
            seconds = time.perf_counter() - t
        rd.faults.at("refined")
        save_packing(jp.packing, rd.path / "packings" / "jamming.npz")
        timings["jamming_seconds"] = seconds
        return jp

    jamming = proto.jamming(par, ck.rows, ck.bracket, refine)
    return None if jamming is None else jamming.as_record()


def _progress(par: RunParams, rho0: float, enabled: bool):
    if not enabled:
        return None
    from tqdm import tqdm

    # Progress counts rho_V in units of 1e-4 (integers: no float round-off past 100 %).
    bar = tqdm(total=round((par.rho_end - rho0) * 1e4), desc=f"compress N={par.n} mu={par.mu}",
               bar_format="{desc}: {percentage:3.0f}%|{bar}| {elapsed}<{remaining} {postfix}", leave=True,
               mininterval=0.5)
    return bar


def _kernel_name(kernel: str | None) -> str:
    from ..kernels import get_kernel
    return get_kernel(kernel).NAME
