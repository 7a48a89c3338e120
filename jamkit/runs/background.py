"""One computation run on a second thread while the caller goes on: the run's jamming bisection, started
as soon as the run's bracket is known and collected when the compression is done.

Why a thread and not a process: the bisection is four relaxations of the run's own packings, nearly all
of their time in compiled loops that release the GIL (``nogil=True``), so a thread uses the machine's
second core without pickling packings or importing jamkit again (~1.5 s) in a child. Nothing is shared
but the inputs, which neither side writes: the result is the same bits as the call made in line
(tests/test_background_jamming.py).
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from typing import Generic, TypeVar

from ..kernels.threads import beside, usable_cores, waiting

__all__ = ["Background", "use_background"]

T = TypeVar("T")


def use_background(n_disks: int, min_disks: int) -> bool:
    """Whether a background computation pays: this process may run on >= 2 cores and the packing has at
    least ``min_disks`` disks (below that the bisection takes well under a second and two threads would
    only contend for the GIL in the Python between the compiled loops)."""
    return usable_cores() >= 2 and n_disks >= min_disks


class Background(Generic[T]):
    """``fn()`` started at once on a daemon thread (a kill or Ctrl-C of the run does not wait for it).

    :meth:`result` waits for it and returns its value, or raises what it raised, in the caller's thread,
    just as the call made in line would have; ``seconds`` is the wall time ``fn`` itself took.
    """

    def __init__(self, fn: Callable[[], T], name: str = "jamkit-background"):
        self._value: T | None = None
        self._error: BaseException | None = None
        self.seconds = 0.0
        self._thread = threading.Thread(target=self._work, args=(fn,), name=name, daemon=True)
        self._thread.start()

    def _work(self, fn: Callable[[], T]) -> None:
        t = time.perf_counter()
        try:
            with beside():  # one numba thread here and in the caller's relaxations, until it waits
                self._value = fn()
        except BaseException as exc:  # handed to the caller by result()
            self._error = exc
        self.seconds = time.perf_counter() - t

    def done(self) -> bool:
        """True once ``fn`` has returned or raised."""
        return not self._thread.is_alive()

    def result(self) -> T:
        """``fn``'s value, after waiting for it; re-raises its exception here."""
        with waiting():  # the caller computes nothing meanwhile: the job may use every numba thread
            while self._thread.is_alive():  # in slices: Ctrl-C is seen even when the kernel hands SIGINT to
                self._thread.join(0.5)  # the job's thread (Python only flags it for this one; jamkit lab)
        if self._error is not None:
            raise self._error
        return self._value  # type: ignore[return-value]
