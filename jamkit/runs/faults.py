"""The run's fault-injection seam: named points in a run's life where a test may stop the process.

A run calls ``faults.at(point)`` at each of :data:`POINTS`; the default hook (:data:`NO_FAULTS`) does
nothing. The kill-and-resume tests pass a :class:`KillAt` to :func:`jamkit.runs.run_compression`
(``faults=``) or :func:`install` it for a whole process (a CLI started by a test, an ensemble whose
workers receive the installed hook as an argument), so that a SIGKILL lands at a chosen point: a run
must then resume to the same bytes as a run never killed (tests/test_kill_resume.py).
"""

from __future__ import annotations

import os
import signal
from dataclasses import dataclass, field

from ..errors import InputError

__all__ = ["POINTS", "Faults", "NO_FAULTS", "KillAt", "install", "installed"]

#: The points a run passes: 'start' (run.json written, no state yet), 'checkpoint' (a checkpoint renamed,
#: states.csv not yet updated), 'append' (inside a commit that appends to states.csv rather than rewriting
#: it: the file cut to its unchanged rows, the new ones not yet written), 'commit' (a state fully written),
#: 'refined' (the jamming point computed, run.json not yet complete).
POINTS = ("start", "checkpoint", "append", "commit", "refined")


class Faults:
    """A hook called at each point of :data:`POINTS`; this base class does nothing (no faults)."""

    def at(self, point: str) -> None:
        """Called when the run passes ``point`` (one of :data:`POINTS`)."""
        return None


#: The hook of a run that nobody tests.
NO_FAULTS = Faults()


@dataclass
class KillAt(Faults):
    """SIGKILL this process at the k-th pass through a point: ``passes`` maps point -> k (counted from 1,
    per hook object). With ``token`` (a file name) only the first process to create that file dies (to
    kill one ensemble worker once).

    >>> KillAt.parse("commit:2,refined").passes
    {'commit': 2, 'refined': 1}
    """

    passes: dict[str, int]
    token: str | None = None
    seen: dict[str, int] = field(default_factory=dict)

    def __post_init__(self) -> None:
        unknown = sorted(set(self.passes) - set(POINTS))
        if unknown:
            raise InputError(f"unknown kill point {unknown[0]!r}; choose among {', '.join(POINTS)}.")

    @classmethod
    def parse(cls, spec: str, token: str | None = None) -> "KillAt":
        """From ``'point:k,point:k'`` (k defaults to 1)."""
        passes = {}
        for item in spec.split(","):
            point, _, k = item.partition(":")
            passes[point] = int(k or 1)
        return cls(passes, token)

    def at(self, point: str) -> None:
        """Count the pass; kill the process when it is the chosen one (and the token, if any, is ours)."""
        self.seen[point] = self.seen.get(point, 0) + 1
        if self.passes.get(point) != self.seen[point]:
            return
        if self.token:
            try:
                os.close(os.open(self.token, os.O_CREAT | os.O_EXCL | os.O_WRONLY))
            except FileExistsError:
                return
        os.kill(os.getpid(), signal.SIGKILL)


_installed: list[Faults] = [NO_FAULTS]


def install(faults: Faults | None) -> Faults:
    """Make ``faults`` (None: :data:`NO_FAULTS`) the hook of every run in this process that is not given
    one; return the hook it replaces (to put it back)."""
    previous = _installed[0]
    _installed[0] = NO_FAULTS if faults is None else faults
    return previous


def installed() -> Faults:
    """The hook :func:`install` set (:data:`NO_FAULTS` unless a test set one)."""
    return _installed[0]
