"""Committing a state cheaply (issue 27): the tables appended, the packing file fsynced after the commit.

What must hold: after every commit states.csv, timings.csv and SHA256SUMS are exactly what the
checkpoint (the commit) says, byte for byte, whether a commit appended, rewrote the changed last row or
rewrote the whole file; a process killed inside an append (a table cut short, or a row torn) leaves
tables that the next resume repairs from the checkpoint before anything reads them; each state's packing
file is fsynced before the next checkpoint and before the run is complete, and the one file a crash of
the machine can lose meanwhile (the checkpoint's own state's) is restored from the checkpoint by the
resume, while any other lost file is still refused. The end-to-end SIGKILL trials inside an append are
in tests/test_kill_resume.py ('append:k').
"""

from __future__ import annotations

import json
import os
import threading
import time
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from jamkit.io import digests_text
from jamkit.io.tables import CsvLines, GrowingFile, csv_text
from jamkit.records import STATE_COLUMNS, TIMING_COLUMNS
from jamkit.runs import RunDirectory, RunParams, run_compression
from jamkit.runs.faults import Faults, KillAt

# N = 40, 7 states, jams between states 3 and 4 (tests/test_kill_resume.py's run): commits 2-4 append,
# commit 5 (the first jammed state: every delta_rho_v changes) rewrites states.csv whole, 6-7 rewrite
# the last row (its k_star) and append.
RUN = RunParams(n=40, seed=2, rho_start=0.72, rho_end=0.84, d_rho=0.02, kernel="numpy")


def _tables_match_checkpoint(d) -> None:
    ck = RunDirectory(d, {}).checkpoint()
    assert (d / "states.csv").read_bytes() == csv_text(STATE_COLUMNS, ck.rows).encode()
    assert (d / "timings.csv").read_bytes() == csv_text(TIMING_COLUMNS, ck.timings).encode()
    assert (d / "packings" / "SHA256SUMS").read_text() == digests_text(ck.digests)


class _CheckEachCommit(Faults):
    """At every commit, the tables on disk must be the checkpoint's; counts the appends."""

    def __init__(self, d):
        self.d, self.appends, self.commits = d, 0, 0

    def at(self, point):
        if point == "append":
            self.appends += 1
        if point == "commit":
            self.commits += 1
            _tables_match_checkpoint(self.d)


class _Killed(BaseException):
    """Stands in for SIGKILL in-process: nothing catches it, so the run stops where it was."""


class _RaiseAt(KillAt):
    def at(self, point):
        self.seen[point] = self.seen.get(point, 0) + 1
        if self.passes.get(point) == self.seen[point]:
            raise _Killed(point)


def test_after_every_commit_the_tables_are_the_checkpoints(tmp_path):
    # Defects: the changed last row (k_star) not rewritten before the append; an append at the wrong
    # offset; SHA256SUMS or timings.csv not updated when only appended to.
    d = tmp_path / "r"
    hook = _CheckEachCommit(d)
    res = run_compression(d, RUN, faults=hook)
    assert hook.commits == len(res.rows) == 7
    assert hook.appends == 5  # the tables were appended to, not only rewritten (else this test is moot)


def _torn(d):
    """A row cut in the middle at the end of states.csv and timings.csv, as a kill inside write(2) or a
    crash of the machine leaves it."""
    with open(d / "states.csv", "ab") as fh:
        fh.write(b"3,0.78000000")
    with open(d / "timings.csv", "ab") as fh:
        fh.write(b"3,0.0")


@pytest.mark.parametrize("kill, tear", [("append:3", False), ("append:5", False), ("commit:3", True)])
def test_a_kill_inside_an_append_is_repaired_on_resume(tmp_path, kill, tear):
    # Defect: the resume trusts the tables on disk (skips their rewrite from the checkpoint), so a table
    # cut short or with a torn last row is read by plot/animate, and appended to, as it is.
    d = tmp_path / "r"
    with pytest.raises(_Killed):
        run_compression(d, RUN, faults=_RaiseAt.parse(kill))
    if tear:
        _torn(d)
    else:  # killed between cutting states.csv to its unchanged rows and writing the new ones
        ck = RunDirectory(d, {}).checkpoint()
        assert (d / "states.csv").read_bytes() != csv_text(STATE_COLUMNS, ck.rows).encode()
    RunDirectory.open(d).close()
    _tables_match_checkpoint(d)
    res = run_compression(d, None, resume=True, faults=_CheckEachCommit(d))
    assert len(res.rows) == 7


# --- the writers themselves ------------------------------------------------------------------------

_line = st.binary(max_size=6).map(lambda b: b.replace(b"\n", b"") + b"\n")


@settings(max_examples=80, deadline=None)
@given(st.lists(st.tuples(st.integers(0, 3), st.lists(_line, max_size=4)), min_size=1, max_size=8),
       st.integers(0, 3))
def test_a_growing_file_always_holds_its_last_version(tmp_path_factory, edits, tail):
    # Defect: a kept-line count or an offset off by one; a changed tail left as it was; a shrinking
    # table appended to. Each version is the last one with its last ``cut`` lines replaced by others.
    f = tmp_path_factory.mktemp("g") / "t.csv"
    g = GrowingFile(f, tail_lines=tail)
    lines: list[bytes] = []
    for cut, new in edits:
        lines = lines[: max(len(lines) - cut, 0)] + new
        g.write(lines)
        assert f.read_bytes() == b"".join(lines)


def test_a_growing_file_appends_rewrites_its_tail_or_the_whole(tmp_path):
    f = tmp_path / "t.csv"
    g = GrowingFile(f)
    calls = []
    assert g.write([b"h\n", b"1\n"], lambda: calls.append("cut")) == "whole"
    assert g.write([b"h\n", b"1\n", b"2\n"], lambda: calls.append("cut")) == "append"
    assert g.write([b"h\n", b"1\n", b"2'\n", b"3\n"]) == "tail"
    assert g.write([b"h\n", b"1'\n", b"2'\n", b"3\n"]) == "whole"
    assert g.write([b"h\n", b"1'\n", b"2'\n", b"3\n"]) == "same"
    assert calls == ["cut"] and f.read_bytes() == b"h\n1'\n2'\n3\n"


_cell = st.one_of(st.none(), st.floats(allow_nan=True), st.integers(-10**6, 10**6),
                  st.text(alphabet='ab,"\n x', max_size=5))
_rows = st.lists(st.fixed_dictionaries({"a": _cell, "b": _cell, "c": _cell}), max_size=5)


@settings(max_examples=60, deadline=None)
@given(st.lists(_rows, min_size=1, max_size=5))
def test_csv_lines_are_csv_text_as_rows_change_in_place(versions):
    # Defect: a row's cached line reused after its values changed (derived columns change in place).
    lines = CsvLines(["a", "b", "c"])
    rows: list[dict] = []
    for new in versions:
        rows[:] = rows[: len(new)]
        for i, r in enumerate(new):  # change the existing dicts in place, as derive() does
            if i < len(rows):
                rows[i].update(r)
            else:
                rows.append(dict(r))
        assert b"".join(lines.lines(rows)) == csv_text(["a", "b", "c"], rows).encode()


@settings(max_examples=60, deadline=None)
@given(st.lists(_rows, min_size=1, max_size=5))
def test_the_checkpoints_rows_json_is_json_dumps(versions):
    # Defect: a row's cached JSON reused after it changed; a separator other than json.dumps's.
    from jamkit.runs.store import _RowsJson

    enc = _RowsJson()
    rows: list[dict] = []
    for new in versions:
        rows[:] = rows[: len(new)]
        for i, r in enumerate(new):
            if i < len(rows):
                rows[i].update(r)
            else:
                rows.append(dict(r))
        text = enc.dumps(rows)
        assert text == json.dumps(rows, allow_nan=True)


# --- the state's packing file: fsynced after its commit, restored from the checkpoint if a crash lost it ----

@pytest.mark.skipif(not os.path.isdir("/proc/self/fd"), reason="names an fsynced descriptor through /proc")
def test_each_packing_file_is_fsynced_before_the_next_checkpoint_and_the_end(tmp_path, monkeypatch):
    # Defect: a state's packing file never fsynced, or fsynced only after the next checkpoint (which can
    # no longer restore it) or after run.json says "complete": a crash of the machine then leaves a
    # recorded file whose bytes never reached the disk, and the run cannot resume or be read.
    events, lock = [], threading.Lock()
    real_fsync, real_replace = os.fsync, os.replace

    def fsync(fd):
        name = os.readlink(f"/proc/self/fd/{fd}")
        if Path(name).name.startswith("state_"):
            time.sleep(0.25)  # a slow disk: longer than a state takes here, so an fsync not waited for is late
        real_fsync(fd)
        with lock:
            events.append(("fsync", name))

    def replace(src, dst):
        with lock:
            events.append(("replace", os.fspath(src), os.fspath(dst)))
        real_replace(src, dst)

    monkeypatch.setattr(os, "fsync", fsync)
    monkeypatch.setattr(os, "replace", replace)
    d = tmp_path / "r"
    res = run_compression(d, RUN)
    renames = [(i, e) for i, e in enumerate(events) if e[0] == "replace"]
    checkpoints = [(i, e) for i, e in renames if e[2].endswith("checkpoint.npz")]
    states = [(i, e) for i, e in renames if Path(e[2]).name.startswith("state_")]
    assert len(checkpoints) == len(states) == len(res.rows)
    last_meta = max(i for i, e in renames if e[2].endswith("run.json"))
    for k, (i_state, state) in enumerate(states):
        assert i_state < checkpoints[k][0]  # renamed before the checkpoint that records it
        deadline = checkpoints[k + 1][0] if k + 1 < len(checkpoints) else last_meta
        assert ("fsync", state[2]) in events[i_state:deadline], f"{state[2]} not fsynced in time"
    for i, ck in checkpoints:
        assert ("fsync", ck[1]) in events[:i]  # the commit itself: fsynced before its rename


@pytest.mark.parametrize("damage", ["missing", "empty"])
def test_a_packing_file_a_crash_lost_after_its_commit_is_restored_by_the_resume(tmp_path, damage):
    # Defect: the resume refuses (or keeps) the checkpoint's own state's packing file that a crash of the
    # machine lost before its fsync, though the checkpoint holds that packing.
    ref = tmp_path / "ref"
    run_compression(ref, RUN)
    d = tmp_path / "r"
    with pytest.raises(_Killed):
        run_compression(d, RUN, faults=_RaiseAt.parse("commit:3"))  # state 2 committed
    newest = d / "packings" / "state_00002.npz"
    newest.unlink() if damage == "missing" else newest.write_bytes(b"")
    run_compression(d, None, resume=True)
    for name in ("states.csv", "packings/SHA256SUMS", "packings/state_00002.npz"):
        assert (d / name).read_bytes() == (ref / name).read_bytes(), name


def test_an_earlier_packing_file_lost_is_still_refused(tmp_path):
    # Defect: the restore reaching past the checkpoint's own state: an earlier file, fsynced before that
    # checkpoint, cannot have been lost by a crash, so its loss is named, not papered over.
    from jamkit.errors import RunDirectoryError

    d = tmp_path / "r"
    with pytest.raises(_Killed):
        run_compression(d, RUN, faults=_RaiseAt.parse("commit:3"))
    (d / "packings" / "state_00001.npz").unlink()
    with pytest.raises(RunDirectoryError, match=r"state 1 \(packings/state_00001.npz\) is missing"):
        run_compression(d, None, resume=True)
