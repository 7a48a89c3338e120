"""Text tables that grow by rows (a run's states.csv, timings.csv and packings/SHA256SUMS): appended in
place when the rows already on disk are unchanged, instead of rewritten whole at every state.

A run used to replace each table atomically at every state, a cost growing as the square of the number
of states (1.0 s of the 161-state paper run). :class:`GrowingFile` remembers the lines it wrote and, for
the next version of the table, writes only what changed:

* nothing, when the lines are the same;
* the new lines at the end (``append``), when the lines on disk are a prefix of the new ones;
* from the first changed line on (``tail``, the file truncated there first), when only the last
  ``tail_lines`` lines on disk changed (states.csv's last row: its k_star is a one-sided difference
  until the next state makes it a central one, :func:`jamkit.measure.pressure_slope`);
* the whole file, atomically (temporary file + rename, :func:`jamkit.io.atomic_write_bytes`),
  otherwise: the first write of a process, a changed header or earlier rows (delta_rho_v once the
  first jammed state is known), fewer lines than before, or after a failed write.

None of these writes is fsynced: the tables are derived from the run's checkpoint, which is, and a
process that resumes rewrites them whole from it (:meth:`jamkit.runs.RunDirectory.open`). An append or
a tail rewrite is not atomic: a process killed inside one leaves a table cut at a row or inside one,
which that resume repairs (tests/test_runs_append.py kills a run there).

:class:`CsvLines` formats rows as CSV lines, each row formatted once and reused while its values are
unchanged; joined, they are byte for byte :func:`csv_text`.
"""

from __future__ import annotations

import csv
import io as _io
import operator
import os
from collections.abc import Callable, Sequence
from pathlib import Path

from .files import atomic_write_bytes

__all__ = ["GrowingFile", "CsvLines", "csv_text", "csv_cell"]


def csv_cell(v) -> str:
    """A table cell: floats by repr (they read back bit for bit), None as an empty cell."""
    if v is None:
        return ""
    if isinstance(v, float):
        return repr(v)
    return str(v)


def csv_text(columns: Sequence[str], rows: list[dict]) -> str:
    """The CSV text of ``rows`` (dicts) under the header ``columns``, one line per row, "\\n" endings.

    >>> csv_text(["a", "b"], [{"a": 0.1, "b": None}, {"a": 2, "b": "x, y"}])
    'a,b\\n0.1,\\n2,"x, y"\\n'
    """
    buf = _io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(columns)
    for r in rows:
        w.writerow([csv_cell(r.get(k)) for k in columns])
    return buf.getvalue()


class CsvLines:
    """The lines (UTF-8 bytes, "\\n" endings) of :func:`csv_text` for ``columns``, header first, with each
    row formatted only when its values differ from those it had at the previous call (rows are matched
    by position; a run's rows change only in their derived columns, and rarely).

    >>> lines = CsvLines(["a", "b"])
    >>> b"".join(lines.lines([{"a": 0.1, "b": None}])) == csv_text(["a", "b"], [{"a": 0.1}]).encode()
    True
    """

    def __init__(self, columns: Sequence[str]):
        self.columns = tuple(columns)
        self._header = csv_text(self.columns, []).encode("utf-8")
        self._rows: list[tuple[tuple, bytes]] = []  # per position: (the row's values, its line)
        self._buf = _io.StringIO()
        self._writer = csv.writer(self._buf, lineterminator="\n")
        get = operator.itemgetter(*self.columns)
        self._get = get if len(self.columns) > 1 else (lambda row: (get(row),))

    def _line(self, values: tuple) -> bytes:
        self._buf.seek(0)
        self._buf.truncate()
        self._writer.writerow([csv_cell(v) for v in values])
        return self._buf.getvalue().encode("utf-8")

    def _values(self, row: dict) -> tuple:
        try:
            return self._get(row)  # one C call: most of the cost of a row that did not change
        except KeyError:  # a row without some column: an empty cell
            return tuple(row.get(k) for k in self.columns)

    def lines(self, rows: list[dict]) -> list[bytes]:
        """The header line and one line per row of ``rows``."""
        memo = self._rows
        del memo[len(rows):]
        out = [self._header]
        for i, r in enumerate(rows):
            values = self._values(r)
            if i < len(memo) and memo[i][0] == values:
                out.append(memo[i][1])
                continue
            line = self._line(values)
            if i < len(memo):
                memo[i] = (values, line)
            else:
                memo.append((values, line))
            out.append(line)
        return out


class GrowingFile:
    """A text file rewritten version after version, of which only the changed end is written (see the
    module's docstring for the rules). ``tail_lines``: how many of the last lines on disk may change
    before the whole file is rewritten instead.

    :meth:`write` returns what it did: ``"same"``, ``"append"``, ``"tail"`` or ``"whole"``.
    """

    def __init__(self, path: str | os.PathLike, tail_lines: int = 1):
        self.path = Path(path)
        self.tail_lines = tail_lines
        self._lines: list[bytes] | None = None  # what this object last wrote, as it is on disk; None: unknown

    def forget(self) -> None:
        """Stop trusting what was written: the next :meth:`write` rewrites the whole file."""
        self._lines = None

    def _plan(self, lines: list[bytes]) -> tuple[str, int]:
        """('same' | 'append' | 'tail' | 'whole', the number of leading lines kept on disk)."""
        old = self._lines
        if old is None or len(lines) < len(old):
            return "whole", 0
        keep = 0
        for a, b in zip(old, lines):
            if a != b:
                break
            keep += 1
        if keep == len(old):
            return ("same" if len(lines) == len(old) else "append"), keep
        if keep == 0 or keep < len(old) - self.tail_lines:
            return "whole", 0
        return "tail", keep

    def write(self, lines: list[bytes], before_append: Callable[[], None] | None = None) -> str:
        """Make the file hold ``b"".join(lines)``. ``before_append`` (the run's fault seam) is called in an
        append or a tail rewrite after the file was cut to its kept lines and before the new ones are
        written: the window in which a killed process leaves the table short."""
        how, keep = self._plan(lines)
        if how == "same":
            return how
        self._lines = None  # until this write has succeeded
        if how == "whole":
            atomic_write_bytes(self.path, b"".join(lines), fsync=False)
        else:
            try:
                fh = open(self.path, "r+b")
            except FileNotFoundError:  # removed behind our back: write it whole
                atomic_write_bytes(self.path, b"".join(lines), fsync=False)
                how = "whole"
            else:
                with fh:
                    fh.seek(sum(map(len, lines[:keep])))
                    fh.truncate()
                    if before_append is not None:
                        before_append()
                    fh.write(b"".join(lines[keep:]))
        self._lines = list(lines)
        return how
