"""The ``jamkit`` command line: parsing, calling the library, printing. No physics lives here.

Every :class:`~jamkit.errors.JamkitError` (bad input, unreadable file, numerical blow-up, no
convergence) is printed as one line on stderr and exits with status 2, without a traceback; so are bad
options (checked while parsing, before any work: the argument types of :mod:`jamkit.cli.options`) and, as
a last resort, an ``OSError`` no check foresaw. Any other exception is a bug and keeps its traceback.

The package: :mod:`~jamkit.cli.options` (argument types, their bounds with reasons, the parser and its help
formatter), :mod:`~jamkit.cli.parsers` (one parser builder per command, choices from the registries),
:mod:`~jamkit.cli.commands` (the file and picture commands' handlers) and :mod:`~jamkit.cli.run_commands`
(compress, ensemble, demo, reproduce and their summaries). :func:`build_parser` joins each builder to its
handler in :data:`COMMANDS` order.
"""

from __future__ import annotations

import argparse
import sys

from .._version import __version__
from ..errors import JamkitError
from . import parsers as P
from .commands import (
    cmd_animate,
    cmd_crosscheck,
    cmd_draw,
    cmd_export,
    cmd_init,
    cmd_lab,
    cmd_measure,
    cmd_plot,
    cmd_relax,
    cmd_theory_check,
    cmd_view,
)
from .options import EXIT_USER_ERROR, HelpFormatter, Parser
from .run_commands import cmd_compress, cmd_demo, cmd_ensemble, cmd_reproduce, params_from_args

# The handlers are this module's names too: build_parser looks them up here, so that a test can replace one.
__all__ = ["main", "build_parser", "COMMANDS", "EXIT_USER_ERROR", "cmd_init", "cmd_relax", "cmd_measure",
           "cmd_compress", "cmd_ensemble", "cmd_plot", "cmd_draw", "cmd_animate", "cmd_view", "cmd_lab", "cmd_export",
           "cmd_theory_check", "cmd_crosscheck", "cmd_demo", "cmd_reproduce"]

#: The commands in ``jamkit --help`` order: (builder of :mod:`jamkit.cli.parsers`, name of its handler here).
#: The handler is looked up in this module when the parser is built, so that a test can replace one.
COMMANDS = ((P.add_init, "cmd_init"), (P.add_relax, "cmd_relax"), (P.add_measure, "cmd_measure"),
            (P.add_compress, "cmd_compress"), (P.add_ensemble, "cmd_ensemble"), (P.add_plot, "cmd_plot"),
            (P.add_draw, "cmd_draw"), (P.add_animate, "cmd_animate"), (P.add_view, "cmd_view"),
            (P.add_lab, "cmd_lab"), (P.add_export, "cmd_export"), (P.add_theory_check, "cmd_theory_check"),
            (P.add_crosscheck, "cmd_crosscheck"), (P.add_demo, "cmd_demo"), (P.add_reproduce, "cmd_reproduce"))

_params_from_args = params_from_args  # the tests' old name for the run options' RunParams keywords


def build_parser() -> argparse.ArgumentParser:
    """The ``jamkit`` parser: the root options (``--version``) and one sub-command per :data:`COMMANDS`
    entry, each with its handler as ``func``.

    >>> build_parser().parse_args(["measure", "p.npz"]).func.__name__
    'cmd_measure'
    """
    ap = Parser(prog="jamkit", description="Jammed soft-disk packings under isotropic compression. Units: "
                "small-disk diameter d_S = 1, areal mass density 1, time t0 = sqrt(m_S / K_n).",
                formatter_class=HelpFormatter)
    ap.add_argument("--version", action="version", version=f"jamkit {__version__}")
    sub = ap.add_subparsers(dest="command", required=True, metavar="COMMAND")
    here = sys.modules[__name__]
    for add, handler in COMMANDS:
        add(sub).set_defaults(func=getattr(here, handler))
    return ap


def main(argv: list[str] | None = None) -> int:
    """Run ``jamkit`` with ``argv`` (default: ``sys.argv[1:]``) and return the exit status: the handler's
    (0, or 1 where a cross-check or an ensemble run failed), 2 for a user error (one line on stderr),
    130 when interrupted."""
    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except JamkitError as exc:
        print(f"jamkit: error: {exc}", file=sys.stderr)
        return EXIT_USER_ERROR
    except KeyboardInterrupt:
        print("jamkit: interrupted; finished states are on disk (use --resume).", file=sys.stderr)
        return 130
    except OSError as exc:
        # Last resort for a file system refusal no check foresaw (disk full, a path vanishing meanwhile):
        # the user's environment, not a bug. Everything else is a bug and keeps its traceback.
        where = f" {exc.filename!r}" if exc.filename else ""
        print(f"jamkit: error: cannot access{where}: {exc.strerror or exc}.", file=sys.stderr)
        return EXIT_USER_ERROR
