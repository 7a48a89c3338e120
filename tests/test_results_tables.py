"""Every results table in the prose is produced by a command, and a test fails when it drifts.

The results table of tutorials/README.md is a marker block that ``docs/update_results_table.py`` writes
from the stored reports ``docs/reproduce-<size>/report.md`` (each written by ``jamkit reproduce``); any
other results table carries a ``<!-- measured: COMMAND at commit C on DATE -->`` line. The slow test
reruns the smoke reproduction and holds the stored smoke report to it.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from jamkit.errors import InputError
from jamkit.reproduce import (
    RESULTS_BLOCK,
    RESULTS_ROWS,
    TUTORIALS,
    block_body,
    read_report,
    replace_block,
    reproduce,
    results_table,
)

ROOT = Path(__file__).resolve().parents[1]
SIZES = ("smoke", "small", "paper")
README = TUTORIALS / "README.md"


def _stored(size: str) -> str:
    return (ROOT / "docs" / f"reproduce-{size}" / "report.md").read_text(encoding="utf-8")


def _rows(body: str) -> dict[str, list[str]]:
    """The table's rows by label: its cells split on '|' (independent of results_table's code)."""
    out = {}
    for line in body.splitlines():
        if line.startswith("| ") and not line.startswith("| quantity"):
            cells = [c.strip() for c in line.strip().strip("|").split("|")]
            out[cells[0]] = cells[1:]
    return out


def test_the_results_table_holds_the_stored_reports_numbers():
    body = block_body(README.read_text(encoding="utf-8"), RESULTS_BLOCK)
    assert body == results_table([read_report(_stored(s)) for s in SIZES]), \
        "tutorials/README.md's results table is stale: run python docs/update_results_table.py"
    # The same, cell by cell, from the reports' own table lines (a row per quantity: "| fig | q | paper |
    # jamkit | ..."), so that a table written by a wrong results_table fails too.
    rows = _rows(body)
    assert set(rows) == {label for label, _ in RESULTS_ROWS}
    for col, size in enumerate(SIZES):
        report = _stored(size)
        for label, quantities in RESULTS_ROWS:
            values = []
            for q in quantities:
                line = next(ln for ln in report.splitlines() if ln.startswith("| Fig.") and f"| {q} |" in ln)
                values.append(line.split("|")[4].strip())
            assert rows[label][col] == " / ".join(values), (size, label)
    for size in SIZES:  # each column says where it came from
        assert re.search(rf"^{size}: `jamkit reproduce --size {size} [^`]*` at commit `[0-9a-f]{{40}}", body, re.M)


def _tables(text: str) -> list[tuple[int, list[str]]]:
    """Every markdown table of ``text``: (index of its header line, its lines)."""
    lines, found, i = text.splitlines(), [], 0
    while i < len(lines):
        if lines[i].startswith("|") and i + 1 < len(lines) and lines[i + 1].startswith("|---"):
            j = i
            while j < len(lines) and lines[j].startswith("|"):
                j += 1
            found.append((i, lines[i:j]))
            i = j
        else:
            i += 1
    return found


_MEASURED = re.compile(r"^<!-- measured: .+ at commit [0-9a-f]{7,40} on \d{4}-\d{2}-\d{2} -->$")


@pytest.mark.parametrize("doc", ["README.md", "tutorials/README.md", "docs/pymunk.md"])
def test_every_results_table_is_written_by_its_command_or_says_where_it_came_from(doc):
    """A results table (a measured mean ± spread in a cell, or a column of the paper's values) is inside
    a marker block that a command writes, or right below a line naming the command, commit and date."""
    text = (ROOT / doc).read_text(encoding="utf-8")
    lines = text.splitlines()
    blocks = [(m.start(), m.end()) for m in re.finditer(r"<!-- BEGIN [\w-]+.*?<!-- END [\w-]+ -->", text, re.S)]
    for start, table in _tables(text):
        if not any(re.search(r"\d ± \d", row) for row in table) and "paper" not in table[0].lower():
            continue
        offset = len("\n".join(lines[:start]))
        in_block = any(a <= offset <= b for a, b in blocks)
        assert in_block or (start > 0 and _MEASURED.match(lines[start - 1])), \
            f"{doc}: the table at line {start + 1} ({table[0][:60]}...) is typed by hand without its command"


def test_a_report_is_read_or_refused():
    col = read_report(_stored("smoke"))
    assert (col.size, col.n, col.seeds) == ("smoke", 120, 1)
    with pytest.raises(InputError, match="not a report.md written by jamkit reproduce"):
        read_report("| a | b |\n|---|---|\n| 1 | 2 |\n")
    with pytest.raises(InputError, match="has no row 'nothing'"):
        results_table([col], rows=(("x", ("nothing",)),))
    with pytest.raises(InputError, match="expected one block"):
        replace_block("no markers here", RESULTS_BLOCK, "x")


# --- tutorial 15's prose --------------------------------------------------------------------------

def test_tutorial_15_prose_quotes_no_ratio_it_does_not_print():
    """Its prose once said FIRE was "about twice as slow" as the floor while its cells printed 2.3-2.8:
    a ratio belongs to a printed line, which the prose names."""
    script = TUTORIALS / "15_how_fast_can_a_relaxation_be.py"
    cells = script.read_text(encoding="utf-8").split("\n# %%")[1:]
    prose = "\n".join(c for c in cells if c.startswith(" [markdown]")).lower()
    code = "\n".join(c for c in cells if not c.startswith(" [markdown]"))
    for phrase in ("twice", "factor of about", "times slower", "half as"):
        assert phrase not in prose, f"tutorial 15's prose says {phrase!r}: print the ratio and name the line"
    for name in ("FIRE / floor on the linear problem",):
        assert name.lower() in prose and name in code  # the prose names a line the code prints


# --- the real thing -------------------------------------------------------------------------------

def _means(report: str) -> dict[str, str]:
    return {q: v.split("±")[0].strip() for q, v in read_report(report).values.items()}


def _last_digit(printed: str) -> float:
    """One unit of the last printed digit of a number printed with ':.4g' (e.g. '0.8069' -> 1e-4)."""
    mantissa, _, exp = printed.lower().partition("e")
    decimals = len(mantissa.split(".")[1]) if "." in mantissa else 0
    return 10.0 ** (-decimals + (int(exp) if exp else 0))


@pytest.mark.slow
def test_the_stored_smoke_report_is_what_the_smoke_reproduction_prints(tmp_path):
    """Tolerance, fixed before any rerun: the runs are deterministic on one machine (same inputs and
    seed, bit-identical results), so every printed mean must come back to one unit of its last printed
    digit (the ':.4g' rounding of two equal numbers can differ by one unit at most... of equal numbers
    by none; one unit leaves room for a different BLAS summation order on another machine)."""
    fresh = reproduce(tmp_path / "smoke", "smoke", progress=lambda line: None).report.read_text(encoding="utf-8")
    stored, now = _means(_stored("smoke")), _means(fresh)
    assert set(stored) == set(now)
    drift = {q: (stored[q], now[q]) for q in stored
             if abs(float(stored[q]) - float(now[q])) > _last_digit(stored[q]) * (1 + 1e-9)}
    assert not drift, f"the smoke report in docs/reproduce-smoke/ is stale: {drift}; copy the new one there"


def test_every_benchmark_table_says_where_it_came_from():
    """benchmarks/README.md is all measurements: each of its tables (but the index of scripts) sits right
    below a line naming the command, commit and date it came from."""
    text = (ROOT / "benchmarks" / "README.md").read_text(encoding="utf-8")
    lines = text.splitlines()
    tables = [(start, table) for start, table in _tables(text) if not table[0].startswith("| script")]
    assert len(tables) >= 10  # the measured tables of the waves so far
    for start, table in tables:
        assert start > 0 and _MEASURED.match(lines[start - 1]), \
            f"benchmarks/README.md: the table at line {start + 1} ({table[0][:60]}...) has no measured: line"
