"""The command line's option checks and shared options: each argument type refuses a bad value with one
sentence before any work is done, and each bound carries its reason.

Every argument type raises :class:`argparse.ArgumentTypeError`, which :class:`Parser` prints as one line
``jamkit: error: <command>: <sentence>`` with exit status 2 (:data:`EXIT_USER_ERROR`). Lengths in d_S,
forces in K_n d_S, as everywhere in jamkit.
"""

from __future__ import annotations

import argparse
import inspect
import math

from ..errors import InputError

__all__ = ["EXIT_USER_ERROR", "MAX_STEPS", "MAX_SEEDS", "MAX_WORKERS", "FPS_RANGE", "FORCE_SCALE_RANGE", "Parser",
           "HelpFormatter", "number", "positive_number", "disk_count", "seed", "count", "steps", "seed_count",
           "workers", "fps", "force_scale", "port", "output_file", "output_dir", "add_format_option",
           "library_default", "run_default"]

#: The exit status of every user error (bad option, bad input, unreadable file, numerical blow-up).
EXIT_USER_ERROR = 2

#: Bounds of the count, rate and scale options that no library call checks before the work starts,
#: each with its reason (the run options' bounds live in RunParams: MAX_RUN_STATES).
MAX_STEPS = 2**62  # the compiled kernels count steps in 64-bit integers
MAX_SEEDS = 10_000
MAX_WORKERS = 61  # the largest process pool Windows allows (concurrent.futures)
FPS_RANGE = (0.01, 100.0)  # GIF frame delays: whole hundredths of a second, at most 655.35 s
FORCE_SCALE_RANGE = (1e-12, 1e3)  # K_n d_S


# --- argument types: each refuses a bad value with one sentence, before any work is done ----------

def number(text: str) -> float:
    """A finite float (``nan`` and ``inf`` are refused).

    >>> number("0.5")
    0.5
    """
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number.") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"{text!r} is not a finite number.")
    return value


def positive_number(text: str) -> float:
    """A finite float > 0."""
    value = number(text)
    if value <= 0:
        raise argparse.ArgumentTypeError(f"{text!r} must be a positive number.")
    return value


def _integer(text: str, what: str, minimum: int) -> int:
    """A base-10 integer >= ``minimum``; ``what`` names it in the refusal."""
    try:
        value = int(text, 10)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{what} must be an integer >= {minimum}, got {text!r}.") from None
    if value < minimum:
        raise argparse.ArgumentTypeError(f"{what} must be an integer >= {minimum}, got {value}.")
    return value


def disk_count(text: str) -> int:
    """N: a positive integer whose run fits in the available memory (checked before allocating)."""
    from ..packing import require_memory

    try:
        value = int(text, 10)
    except ValueError:
        value = None
    if value is None or value <= 0:
        raise argparse.ArgumentTypeError(f"the number of disks N must be a positive integer, got {text!r}.")
    try:
        require_memory(value)
    except InputError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
    return value


def seed(text: str) -> int:
    """A random seed: any non-negative integer (numpy seeds any, however large)."""
    return _integer(text, "a seed", 0)


def count(text: str) -> int:
    """A count: an integer >= 1."""
    return _integer(text, "a count", 1)


def _bounded_count(text: str, what: str, maximum: int, reason: str) -> int:
    """An integer in [1, ``maximum``]; above it the refusal gives ``reason``."""
    value = _integer(text, what, 1)
    if value > maximum:
        raise argparse.ArgumentTypeError(f"{what} must be at most {maximum}, got {value}: {reason}.")
    return value


def steps(text: str) -> int:
    """A step limit in [1, :data:`MAX_STEPS`]."""
    return _bounded_count(text, "a step limit", MAX_STEPS, "the compiled kernels count steps in 64-bit integers")


def seed_count(text: str) -> int:
    """The number of seeds of an ensemble, in [1, :data:`MAX_SEEDS`]."""
    return _bounded_count(text, "the number of seeds", MAX_SEEDS, "each seed is a run directory of its own, "
                          "and more runs than that in one ensemble directory is a mistyped option")


def workers(text: str) -> int:
    """The number of worker processes, in [1, :data:`MAX_WORKERS`]."""
    return _bounded_count(text, "the number of workers", MAX_WORKERS, "a process pool holds at most 61 worker "
                          "processes on Windows, and more single-threaded workers than cores only share them")


def _in_range(text: str, what: str, bounds: tuple[float, float], reason: str) -> float:
    """A positive float in ``bounds`` (closed); outside them the refusal gives ``reason``."""
    value = positive_number(text)
    lo, hi = bounds
    if not lo <= value <= hi:
        raise argparse.ArgumentTypeError(f"{what} must lie in [{lo:g}, {hi:g}], got {text}: {reason}.")
    return value


def fps(text: str) -> float:
    """Frames per second of a movie, in :data:`FPS_RANGE`."""
    return _in_range(text, "fps", FPS_RANGE, "a GIF stores each frame's delay in whole hundredths of a second "
                     "(at most 655.35 s), so above 100 frames per second the delay rounds to 0, which viewers "
                     "replace by their own")


def force_scale(text: str) -> float:
    """A picture's reference force in K_n d_S, in :data:`FORCE_SCALE_RANGE`."""
    return _in_range(text, "the force scale", FORCE_SCALE_RANGE,
                     "lines are drawn 0.1 d_S wide at this force, so below 1e-12 K_n d_S (the round-off of "
                     "float64 positions) every contact is drawn at the widest and above 1e3 (700 times the "
                     "largest normal force two disks can exert, 1.4 K_n d_S) every line is thinner than 1e-4 d_S")


def port(text: str) -> int:
    """A TCP port, 0 to 65535 (0: the system picks a free one)."""
    value = _integer(text, "a port", 0)
    if value > 65535:
        raise argparse.ArgumentTypeError(f"a port must be an integer from 0 to 65535, got {value}.")
    return value


def _writable(text: str, directory: bool) -> str:
    """``text`` when a file (or directory) can be written there (:func:`jamkit.io.check_writable`)."""
    from ..io import check_writable

    try:
        check_writable(text, directory=directory)
    except InputError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
    return text


def output_file(text: str) -> str:
    """A file path that can be written (its directory exists or can be made, it is no directory)."""
    return _writable(text, directory=False)


def output_dir(text: str) -> str:
    """A directory path that can be written."""
    return _writable(text, directory=True)


# --- the parser and its help ------------------------------------------------------------------------

class Parser(argparse.ArgumentParser):
    """argparse with one-line errors: ``jamkit: error: <command>: <sentence>`` and exit status 2."""

    def error(self, message: str):  # noqa: D401 - argparse's hook
        """Print the one-line error and exit with :data:`EXIT_USER_ERROR`."""
        message = " ".join(message.split())
        self.exit(EXIT_USER_ERROR, f"jamkit: error: {self.prog}: {message} (see {self.prog} --help)\n")


class HelpFormatter(argparse.ArgumentDefaultsHelpFormatter):
    """Append "(default: X)" to an option's help unless it has none worth saying (None, False) or
    already says it."""

    def _get_help_string(self, action):
        text = action.help or ""
        if ("default" in text or action.default is None or action.default is False
                or action.default == argparse.SUPPRESS or not action.option_strings):
            return text
        return super()._get_help_string(action)


def add_format_option(s: argparse.ArgumentParser, flag: str = "--format") -> None:
    """The packing-file format option (``--format`` or ``--input-format``), choices from
    :data:`jamkit.io.READ_FORMATS`."""
    from ..io import READ_FORMATS

    s.add_argument(flag, choices=READ_FORMATS, default=None, dest=flag.lstrip("-").replace("-", "_"),
                   help="format of the packing file (default: from its extension: .npz; .xyz/.extxyz "
                        "extended XYZ; .data/.lmp/.lammps LAMMPS data). For a file without jamkit's "
                        "record, ':circle' reads the container as the circle inscribed in the box and "
                        "':periodic' as the periodic box itself")


def library_default(func, name: str):
    """The default of parameter ``name`` of the library function ``func``: the one source of an option's
    default where the command calls that function.

    >>> library_default(lambda fps=4.0: None, "fps")
    4.0
    """
    return inspect.signature(func).parameters[name].default


def run_default(name: str):
    """RunParams' default for ``name``: the one source of compress's and ensemble's defaults."""
    from dataclasses import fields

    from ..runs import RunParams

    return {f.name: f.default for f in fields(RunParams)}[name]
