"""Command line: ``python -m theory report [--brief]`` and ``python -m theory codegen [--check]``."""

from __future__ import annotations

import argparse
import sys


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m theory", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    report = sub.add_parser("report", help="derived vs printed, per equation 5-31, plus our 3D extension")
    report.add_argument("--brief", action="store_true", help="omit the derivation steps")
    codegen = sub.add_parser("codegen", help="write jamkit/formulas.py from the derivations")
    codegen.add_argument("--check", action="store_true",
                         help="do not write; exit 1 if jamkit/formulas.py differs from a fresh generation")
    codegen.add_argument("--path", default=None,
                         help="file to write or check (default: jamkit/formulas.py of this repository)")
    args = parser.parse_args(argv)

    if args.command == "report":
        from .report import render

        sys.stdout.write(render(steps=not args.brief))
        return 0
    from pathlib import Path

    from . import codegen as cg

    path = Path(args.path) if args.path else cg.OUTPUT
    if args.check:
        ok, message = cg.check(path)
        print(message, file=sys.stdout if ok else sys.stderr)
        return 0 if ok else 1
    print(f"wrote {cg.write(path)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
