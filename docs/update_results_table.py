"""Write the results table of tutorials/README.md from the stored reproduction reports.

    python docs/update_results_table.py            # rewrite the table from docs/reproduce-*/report.md
    python docs/update_results_table.py --check    # exit 1 when the table differs from the reports

The table sits between ``<!-- BEGIN reproduce-results ... -->`` and ``<!-- END reproduce-results -->``;
each column is copied from one ``docs/reproduce-<size>/report.md`` (written by ``jamkit reproduce
--size <size>``), whose command, commit and date are printed under the table. To refresh a column::

    jamkit reproduce --size smoke --out /tmp/r && cp /tmp/r/report.md /tmp/r/*.png docs/reproduce-smoke/
    python docs/update_results_table.py

``tests/test_results_tables.py`` fails when the table and the reports disagree.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from jamkit.reproduce import RESULTS_BLOCK, read_report, replace_block, results_table  # noqa: E402

#: The columns of the table, in order: sizes whose report is stored in docs/reproduce-<size>/.
SIZES = ("smoke", "small", "paper")
README = ROOT / "tutorials" / "README.md"


def table() -> str:
    """The table as the stored reports give it."""
    return results_table([read_report((ROOT / "docs" / f"reproduce-{s}" / "report.md").read_text(encoding="utf-8"))
                          for s in SIZES])


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true", help="only compare; exit 1 when the table is stale")
    args = ap.parse_args(argv)
    text = README.read_text(encoding="utf-8")
    new = replace_block(text, RESULTS_BLOCK, table())
    if args.check:
        if new != text:
            print(f"{README}: the results table differs from docs/reproduce-*/report.md; run "
                  "python docs/update_results_table.py", file=sys.stderr)
            return 1
        return 0
    if new != text:
        README.write_text(new, encoding="utf-8")
        print(f"rewrote the results table in {README}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
