"""CHOLMOD for ``newton_factor.py``: jamkit's own CHOLMOD step (:mod:`jamkit.newton`, NEWTON_FACTOR =
'cholmod', the extra ``jamkit[cholmod]``: scikit-sparse 0.4.x built on Debian's libsuitesparse-dev).

The step lives in jamkit now (``jamkit.newton._cholmod_step``: H + sigma I factored, refined, checked off
the soft modes, SuperLU the fallback); this module only names the pieces the benchmark times. The earlier
``sksparse_minimal`` wheel is not used: it corrupts the heap (benchmarks/README.md, issue 27).
"""

from __future__ import annotations

from contextlib import contextmanager

from jamkit import constants as C
from jamkit import newton

AVAILABLE = newton.cholmod_available()


def factor(H):
    """CHOLMOD's factor of H + sigma I (jamkit.newton._cholmod_factor); raises CholmodError where refused."""
    return newton._cholmod_factor(H)[0]


def refused() -> tuple[type[BaseException], ...]:
    """The exceptions by which CHOLMOD refuses a matrix."""
    return (newton._cholmod.CholmodError,) if AVAILABLE else ()


def step(H, b):
    """CHOLMOD's accepted step (2N,), or None where jamkit's finish would take SuperLU's."""
    return newton._cholmod_step(H, b)


@contextmanager
def only(solver: str):
    """Within: jamkit's Newton steps by ``solver`` ('cholmod': SuperLU only where CHOLMOD's step is
    refused; 'superlu': SuperLU alone), by NEWTON_FACTOR."""
    saved = C.NEWTON_FACTOR
    C.NEWTON_FACTOR = solver
    try:
        yield
    finally:
        C.NEWTON_FACTOR = saved
