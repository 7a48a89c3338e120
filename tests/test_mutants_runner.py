"""tests/mutants.py counts a kill only when a check fails: its pytest plugin, run on a few stand-in
tests, records assertions, expected errors that did not come, doctest mismatches and crashes apart, and
stops at the first assertion; and a suite that hangs past the timeout is 'timed out'. Every mutant of the
table still applies to the sources (an edit of the code a mutant guards fails here, in the fast suite, not
only in CI's mutation step)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

from tests.mutant_table import MUTANTS
from tests.mutants import RECORD_ENV, _check_applies, _run_suite, classify

ROOT = Path(__file__).resolve().parents[1]

_TESTS = {
    "test_a_crash.py": "def test_crash():\n    {}['missing']\n",
    "test_b_raises.py": "import pytest\n\ndef test_expected_error_not_raised():\n"
                        "    with pytest.raises(ValueError):\n        pass\n",
    "test_c_assert.py": "def test_assertion():\n    assert 1 + 1 == 3\n\ndef test_after():\n    pass\n",
    "test_d_never.py": "def test_never_reached():\n    assert False\n",
}


def _pytest(tmp_path: Path, files: dict[str, str], *args: str) -> tuple[int, list[dict]]:
    tmp_path.mkdir(exist_ok=True)
    for name, body in files.items():
        (tmp_path / name).write_text(body)
    record = tmp_path / "record.jsonl"
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]))
    env[RECORD_ENV] = str(record)
    proc = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "tests.mutants", "-p", "no:cacheprovider",
                           "--rootdir", str(tmp_path), "-c", os.devnull, *args, *sorted(files)], cwd=tmp_path, env=env,
                          capture_output=True, text=True, timeout=120)
    records = [json.loads(line) for line in record.read_text().splitlines()] if record.is_file() else []
    return proc.returncode, records


def test_a_crash_is_not_a_kill_and_the_first_check_that_fails_is(tmp_path):
    rc, records = _pytest(tmp_path, _TESTS)
    assert rc == 1
    assert [(r["test"].split("::")[1], r["kind"]) for r in records] == [
        ("test_crash", "crash"), ("test_expected_error_not_raised", "assertion")]
    status = classify(rc, "", records, 1.0)
    assert (status.status, status.crashes) == ("killed", 1)
    assert status.killer.endswith("::test_expected_error_not_raised")
    # Only crashes (the records as they stood after the crash, the plugin having gone on past it): crashed.
    assert classify(1, "", records[:1], 1.0).status == "crashed"


def test_a_doctest_mismatch_is_a_kill_and_a_syntax_error_is_broken(tmp_path):
    doc = {"mod_doc.py": 'def f():\n    """\n    >>> 1 + 1\n    3\n    """\n'}
    rc, records = _pytest(tmp_path / "doc", doc, "--doctest-modules")
    assert rc == 1 and [r["kind"] for r in records] == ["assertion"]
    rc, records = _pytest(tmp_path / "broken", {"test_f_syntax.py": "def test(:\n"})
    assert classify(rc, "", records, 1.0).status == "BROKEN"


def test_a_hang_is_timed_out(tmp_path):
    tree = tmp_path / "tree"
    (tree / "tests").mkdir(parents=True)
    (tree / "tests" / "test_hang.py").write_text("import time\n\ndef test_hang():\n    time.sleep(60)\n")
    (tree / "jamkit").mkdir()
    for name in ("mutants.py", "mutant_table.py"):  # the plugin and the table it imports
        (tree / "tests" / name).write_text((ROOT / "tests" / name).read_text())
    rc, out, records, seconds = _run_suite(tree, tmp_path / "cache", timeout=3.0)
    assert rc is None and seconds < 30
    assert classify(rc, out, records, seconds).status == "timed out"


def _fake_tree(root: Path, tests: dict[str, str]) -> Path:
    """A tree the runner can copy: the plugin and its table, an empty jamkit/ and the given test files."""
    (root / "tests").mkdir(parents=True)
    (root / "jamkit").mkdir()
    for name in ("mutants.py", "mutant_table.py"):
        (root / "tests" / name).write_text((ROOT / "tests" / name).read_text())
    for name, body in tests.items():
        (root / "tests" / name).write_text(body)
    return root


def test_the_confirmation_fails_when_a_deciding_test_fails_without_a_mutant(tmp_path):
    """--suite-passed replaces the baseline by this: a test that 'killed' a mutant but fails on the
    unmutated copy too must fail the confirmation, named; the other deciding tests run beside it."""
    from tests.mutants import run_confirmation

    base = _fake_tree(tmp_path / "base", {"test_fine.py": "def test_fine():\n    pass\n",
                                          "test_broken.py": "def test_broken():\n    assert 1 == 2\n"})
    (tmp_path / "slot").mkdir()
    o = run_confirmation(base, tmp_path / "slot", ["tests/test_fine.py::test_fine",
                                                    "tests/test_broken.py::test_broken"], timeout=120)
    assert (o.status, o.killer) == ("failed", "tests/test_broken.py::test_broken")


def test_mutants_run_in_parallel_slots_and_each_gets_its_verdict(tmp_path, monkeypatch):
    """--jobs 2: every mutant gets its own verdict, two at once, never two in one slot (their copies of
    the tree and numba caches would collide)."""
    import threading
    import time as _time

    import tests.mutants as runner

    busy, seen, lock = set(), [], threading.Lock()

    def fake_run_mutant(m, base, work, timeout):
        with lock:
            assert work not in busy, f"two mutants in {work}"
            busy.add(work)
            seen.append(len(busy))
        _time.sleep(0.05)
        with lock:
            busy.discard(work)
        return runner.Outcome("killed", f"{work.name}::{m.name}", 0, 0.05)

    monkeypatch.setattr(runner, "run_mutant", fake_run_mutant)
    chosen = list(runner.MUTANTS[:6])
    results = runner._run_all(chosen, tmp_path, tmp_path, 1.0, jobs=2)
    assert sorted(results) == sorted(m.name for m in chosen)
    assert all(o.killer.endswith(name) for name, o in results.items())
    assert max(seen) == 2


def test_every_mutant_applies_to_the_sources():
    """Each anchor occurs in its file exactly as often as its edit expects (what the runner checks before
    it plants anything): an anchor that no longer matches means the guarded code changed, and the mutant
    is to be updated, not dropped."""
    problems = [p for m in MUTANTS for p in _check_applies(m, ROOT)]
    assert not problems, "\n".join(problems)
