"""One exception hierarchy for jamkit.

Every error a user can cause or meet derives from :class:`JamkitError`; its message is a sentence the
user can act on. The command line prints that sentence and exits with status 2, without a traceback.
"""

from __future__ import annotations


class JamkitError(Exception):
    """Base class of every error jamkit raises on purpose."""


class InputError(JamkitError, ValueError):
    """Bad input: a parameter out of range, an array of the wrong shape, an unreadable file."""


class InstabilityError(JamkitError):
    """The explicit integration blew up or would blow up (time step above the stable bound 2/omega_max)."""


class ConvergenceError(JamkitError):
    """A relaxation hit its step limit without reaching the equilibrium criterion."""


class RunDirectoryError(JamkitError):
    """A run directory cannot be created, resumed or read."""
