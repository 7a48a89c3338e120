"""Run directories: a compression written state by state, atomically, resumable after a kill.

Layout of a run directory (one :class:`RunDirectory` owns it)::

    run.json        parameters, start packing (N, boundary, law), jamkit version, status, jamming point
    run.lock        advisory lock (flock on POSIX, msvcrt.locking on Windows): one writer at a time
    checkpoint.npz  the commit point: the last finished state's packing, every row so far, the timings,
                    and, once the run has jammed, the jamming bracket's two packings (springs included)
    states.csv      one row per static state (columns STATE_COLUMNS), appended per state and rewritten
                    whole from the checkpoint by a resume (jamkit.io.tables.GrowingFile);
                    deterministic: same parameters -> same bytes, killed and resumed or not
    timings.csv     wall-clock seconds per state (TIMING_COLUMNS); the only file that measures time
    packings/       state_XXXXX.npz every ``save_every`` states and the last; bracket_lower/upper.npz;
                    jamming.npz (the refined jamming packing); SHA256SUMS, the sha256 of each of these
                    files as the run wrote it (kept in the checkpoint; names relative to packings/)

The life of a run is a small state machine: *created* (run.json, status "running", written only after
every option has been validated; a start that fails before its first state leaves nothing behind) ->
*states committed* one by one (each by one atomic rename of checkpoint.npz) -> *finished* (jamming
point refined from the bracket stored in the checkpoint, status "complete"). With N >= 500 disks and a
second core the refinement (a bisection) starts on a second thread as soon as the bracket is known and
runs beside the rest of the compression (:mod:`~jamkit.runs.background`; the same bytes either way).
``--resume`` re-enters the machine wherever a kill left it: before the first state, between states,
after the last state, or during the refinement, and ends with the same states.csv and jamming point as
a run never killed.

Derived columns are recomputed from the whole curve at every write: ``delta_rho_v`` = rho_V - rho_VC
(the first jammed state's rho_V while running; the refined rho_VC at the end; empty when the start is
already jammed, since rho_VC is then only known to lie at or below the start) and ``k_star`` (Eq. 30,
see :func:`jamkit.measure.bulk_modulus`).

The package: :mod:`~jamkit.runs.params` (RunParams, validated from a table), :mod:`~jamkit.runs.store`
(RunDirectory, the checkpoint, the CSV tables, digests; :mod:`~jamkit.runs.lock` the lock,
:mod:`~jamkit.runs.rows` the rows and derived columns, :mod:`~jamkit.runs.faults` the test seam) and
:mod:`~jamkit.runs.driver` (a protocol of :mod:`jamkit.protocols` joined to a store). Reading states.csv
lives below all of them, in :mod:`jamkit.records` (re-exported here as :func:`read_states`).
"""

from ..records import STATE_COLUMNS, TIMING_COLUMNS, read_states
from .driver import run_compression
from .faults import KillAt
from .lock import acquire_lock
from .params import MAX_RUN_STATES, RunParams, params_from_packing
from .store import Checkpoint, RunDirectory, RunResult

__all__ = ["RunParams", "RunDirectory", "RunResult", "run_compression", "params_from_packing", "read_states",
           "STATE_COLUMNS", "TIMING_COLUMNS", "acquire_lock", "MAX_RUN_STATES", "Checkpoint", "KillAt"]
