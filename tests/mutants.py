"""Mutation check: plant known physics defects and require the fast suite to fail for every one.

Run from the repository root::

    python -m tests.mutants            # every mutant
    python -m tests.mutants lever_arm  # only the named ones
    python -m tests.mutants --list     # the table of mutants and their anchors
    python -m tests.mutants --timeout 600   # seconds per mutant (default: from the baseline run)
    python -m tests.mutants --jobs 2        # two mutants at a time (each in its own copy)
    python -m tests.mutants --suite-passed 130   # the fast suite just passed in 130 s: no baseline run

Each mutant is a list of exact text replacements (an *anchor* snippet and its defective version) in
jamkit's sources, applied to every kernel where the defect applies. For each mutant the repository is
copied to a temporary directory (the real files are never edited), the replacements are applied there
and pytest runs in the copy, physics tests first. numba recompiles because the copy has its own sources
and ``__pycache__``, and a mutant of a kernel its own ``NUMBA_CACHE_DIR`` (see :func:`run_mutant`).

First a **baseline**: the unmutated copy must pass the whole fast suite (a failing or flaky test would
otherwise "kill" mutants); its time sets the per-mutant timeout (``2 x baseline + 120 s`` unless
``--timeout`` is given). With ``--suite-passed SECONDS`` (what ``.ci/run`` passes: its previous step ran
the whole fast suite on this tree, and ``set -e`` stops CI if it failed) the baseline is not run again;
its job is done after the mutants instead, where it matters: every test that decided a mutant (the
killer, or the first crash) is run on an unmutated copy, in the runner's order, and must pass there;
if one fails the run fails ("CONFIRM FAILED"), so a test that fails without a mutant (broken, or broken
only in the copy) still cannot count as a kill. The timeout is then ``2 x SECONDS + 120 s``. Then per
mutant, one status:

- ``killed``: a test failed on an *assertion* (``assert``, ``pytest.approx``, numpy's ``assert_*``, a
  doctest's expected output, or an expected-error check: ``pytest.raises``/``pytest.warns`` that did not
  see its error, ``pytest.fail``). The run stops at the first such failure; that test is printed.
- ``crashed``: tests failed only by raising some other exception (a TypeError, a numba typing error, an
  unexpected JamkitError, ...): the suite noticed the defect but no check caught it. The run goes on past
  crashes (up to ``MAX_CRASHES``) looking for an assertion; the first crashing test is printed.
- ``timed out``: the suite did not finish within the timeout (a hang is caught: the suite never passes);
  reported apart from the kills.
- ``SURVIVED``: the suite passed with the defect planted.

With ``--jobs J`` J mutants run at once, each in its own slot (``work/slot-K``: its copy of the tree and
its shared numba cache), so the verdicts are those of J serial runners; on 2 cores, 2 is the useful number.

The runner fails (exit status 1) when the baseline (or the confirmation) fails, when an anchor does not
occur in the source exactly as often as expected ("mutant X did not apply": the code it guards was edited; update the
anchor, do not drop the mutant), when a mutant survives, or when it is "killed" only by a collection or
import error (BROKEN: the mutant is broken, not caught). Crashed and timed-out mutants are counted and
printed separately; they do not fail the run.

This module is also the pytest plugin (``-p tests.mutants``) that classifies each failure: with
``JAMKIT_MUTANT_RECORD`` set, it writes one JSON line per failed test to that file and stops the session
at the first assertion failure.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import NamedTuple

from tests.mutant_table import MUTANTS, Edit, Mutant  # noqa: F401  (the table; re-exported)

ROOT = Path(__file__).resolve().parents[1]

#: Tests that guard the physics directly, run first so that pytest -x stops early.
PHYSICS_FIRST = (
    "tests/test_cells.py",  # the pair list: a pair it misses crashes the physics tests below before they assert
    "tests/test_physics_friction.py",
    "tests/test_physics_objectivity.py",
    "tests/test_exact_cases.py",
    "tests/test_conservation.py",
    "tests/test_measure.py",
    "tests/test_union_area.py",
    "tests/test_theory_check.py",
    "tests/test_theory_vs_run.py",
    "tests/test_kernels.py",
    "tests/test_near_wall.py",
    "tests/test_segment_box.py",
    "tests/test_time_step_bound.py",
    "tests/test_fire_loop.py",
    "tests/test_disk_order.py",
    "tests/test_krylov_floor.py",
    "tests/test_frictional_floor.py",
    "tests/test_soft_contacts.py",
    "tests/test_pymunk_scenes.py",
)

_IGNORE = shutil.ignore_patterns(".git", "__pycache__", "*.pyc", ".ci-venv", ".venv", ".pytest_cache",
                                 ".hypothesis", "out", "*.egg-info", "build", "dist")


def IGNORE(directory: str, names: list[str]) -> set[str]:
    """What a copy of the tree leaves out: caches, builds and run directories (runs/), but not the
    package jamkit/runs/."""
    skip = set(_IGNORE(directory, names))
    if "runs" in names and Path(directory).name != "jamkit":
        skip.add("runs")
    return skip


def _check_applies(m: Mutant, root: Path) -> list[str]:
    """Problems with ``m``'s anchors in the sources under ``root`` (empty when it applies)."""
    errors = []
    for e in m.edits:
        f = root / e.path
        text = f.read_text() if f.exists() else ""
        found = text.count(e.old)
        if found != e.count:
            errors.append(f"mutant {m.name} did not apply: {e.path} holds {found} (expected {e.count}) "
                          f"copies of the anchor {e.old.strip()!r}")
    return errors


def _apply(m: Mutant, root: Path) -> None:
    for e in m.edits:
        f = root / e.path
        f.write_text(f.read_text().replace(e.old, e.new))


def _test_order(root: Path) -> list[str]:
    first = [t for t in PHYSICS_FIRST if (root / t).exists()]
    rest = sorted(str(p.relative_to(root)) for p in (root / "tests").glob("test_*.py"))
    return first + [t for t in rest if t not in first] + ["jamkit"]


_FAILED = re.compile(r"^(FAILED|ERROR) (\S+)", re.M)

#: The environment variable naming the plugin's record file (one JSON line per failed test).
RECORD_ENV = "JAMKIT_MUTANT_RECORD"
#: A mutant whose first MAX_CRASHES failures are all crashes is reported as crashed (the run stops there).
MAX_CRASHES = 5


def _is_assertion(excinfo) -> bool:
    """Did a check fail (an assertion, an expected error or warning not raised, a doctest's output)?"""
    import doctest

    import pytest

    checks = (AssertionError, pytest.fail.Exception, doctest.DocTestFailure)
    try:
        from _pytest.doctest import MultipleDoctestFailures
    except ImportError:  # pragma: no cover - other pytest versions
        pass
    else:
        checks += (MultipleDoctestFailures,)
    return bool(excinfo.errisinstance(checks))


def pytest_exception_interact(node, call, report):
    """pytest hook (plugin mode): record each failing test as an assertion or a crash; stop the session at
    the first assertion, or after MAX_CRASHES crashes."""
    record = os.environ.get(RECORD_ENV)
    if not record or call.excinfo is None:
        return
    import pytest

    if isinstance(report, pytest.CollectReport):
        kind = "collection"  # an import or syntax error: the mutant is broken, not caught
    else:
        kind = "assertion" if _is_assertion(call.excinfo) else "crash"
    with open(record, "a", encoding="utf-8") as fh:
        fh.write(json.dumps({"test": report.nodeid, "kind": kind, "error": call.excinfo.typename}) + "\n")
    session = node.session
    crashes = getattr(session, "_jamkit_crashes", 0) + (kind == "crash")
    session._jamkit_crashes = crashes
    if kind == "assertion":
        session.shouldfail = f"mutant killed by {report.nodeid}"
    elif crashes >= MAX_CRASHES:
        session.shouldfail = f"{crashes} crashes and no assertion failure"


class Outcome(NamedTuple):
    """One run of the suite: ``status`` (killed, crashed, timed out, SURVIVED, BROKEN, NOT APPLIED,
    passed, failed), the test that decided it (or a reason), the crashes seen and the wall-clock seconds."""

    status: str
    killer: str
    crashes: int
    seconds: float


def _prepare(base: Path, work: Path, cache_name: str) -> tuple[Path, Path]:
    tree = work / "tree"
    shutil.rmtree(tree, ignore_errors=True)
    shutil.copytree(base, tree, ignore=IGNORE)
    return tree, work / cache_name


#: Process groups of the suites running now (one per slot), killed if the runner is interrupted.
_LIVE: set[int] = set()
_LIVE_LOCK = threading.Lock()


def _kill_live() -> None:
    with _LIVE_LOCK:
        for pgid in list(_LIVE):
            try:
                os.killpg(pgid, signal.SIGKILL)
            except ProcessLookupError:
                pass
        _LIVE.clear()


def _run_suite(tree: Path, cache: Path, timeout: float | None,
               tests: list[str] | None = None) -> tuple[int | None, str, list[dict], float]:
    """pytest over the copy ``tree`` with the classifying plugin (``tests``: node ids to run instead of the
    whole suite): (return code or None on timeout, output, records, seconds)."""
    record = tree.parent / "record.jsonl"
    record.unlink(missing_ok=True)
    env = dict(os.environ, PYTHONPATH=str(tree), NUMBA_CACHE_DIR=str(cache), PYTHONDONTWRITEBYTECODE="1",
               OPENBLAS_NUM_THREADS="1", MKL_NUM_THREADS="1", OMP_NUM_THREADS="1", MPLBACKEND="Agg")
    env[RECORD_ENV] = str(record)
    cmd = [sys.executable, "-m", "pytest", "-q", "-rfE", "--no-header", "-p", "tests.mutants",
           *(tests if tests is not None else _test_order(tree))]
    t = time.perf_counter()
    # Own process group, so that a timeout or an interrupted runner does not leave a pytest behind.
    proc = subprocess.Popen(cmd, cwd=tree, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            text=True, start_new_session=True)
    with _LIVE_LOCK:
        _LIVE.add(proc.pid)
    try:
        out, _ = proc.communicate(timeout=timeout)
        rc = proc.returncode
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        out, _ = proc.communicate()
        rc = None
    except BaseException:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
        raise
    finally:
        with _LIVE_LOCK:
            _LIVE.discard(proc.pid)
    dt = time.perf_counter() - t
    records = ([json.loads(line) for line in record.read_text(encoding="utf-8").splitlines() if line.strip()]
               if record.is_file() else [])
    return rc, out, records, dt


def classify(rc: int | None, out: str, records: list[dict], seconds: float) -> Outcome:
    """The status of a mutant from its suite run (see the module docstring).

    >>> classify(1, "", [{"test": "t::a", "kind": "crash"}, {"test": "t::b", "kind": "assertion"}], 2.0)
    Outcome(status='killed', killer='t::b', crashes=1, seconds=2.0)
    >>> classify(1, "", [{"test": "t::a", "kind": "crash"}], 2.0).status
    'crashed'
    >>> classify(None, "", [], 9.0).status, classify(0, "", [], 9.0).status
    ('timed out', 'SURVIVED')
    """
    crashes = [r["test"] for r in records if r["kind"] == "crash"]
    kills = [r["test"] for r in records if r["kind"] == "assertion"]
    broken = [r["test"] for r in records if r["kind"] == "collection"]
    if broken:
        return Outcome("BROKEN", f"collection error in {broken[0]}", len(crashes), seconds)
    if rc is None:
        return Outcome("timed out", kills[0] if kills else "-", len(crashes), seconds)
    if kills:
        return Outcome("killed", kills[0], len(crashes), seconds)
    if crashes:
        return Outcome("crashed", crashes[0], len(crashes), seconds)
    if rc == 0:
        return Outcome("SURVIVED", "-", 0, seconds)
    hits = _FAILED.findall(out)
    if hits and hits[0][0] == "ERROR" and "::" not in hits[0][1]:
        return Outcome("BROKEN", f"collection error in {hits[0][1]}", 0, seconds)
    last = out.strip().splitlines()[-1] if out.strip() else f"pytest exit {rc}"
    return Outcome("BROKEN", last, 0, seconds)


def run_baseline(base: Path, work: Path, timeout: float | None = None) -> Outcome:
    """The unmutated suite on a copy of ``base``: 'passed' or 'failed' (with the first failing test, or
    'timed out' after ``timeout`` seconds). It also warms the shared numba cache that the mutants which
    leave the kernels alone reuse."""
    tree, cache = _prepare(base, work, "numba-shared")
    rc, out, records, dt = _run_suite(tree, cache, timeout)
    if rc is None:
        shutil.rmtree(tree, ignore_errors=True)
        return Outcome("failed", "timed out", 0, dt)
    shutil.rmtree(tree, ignore_errors=True)
    if rc == 0 and not records:
        return Outcome("passed", "-", 0, dt)
    first = records[0]["test"] if records else (out.strip().splitlines()[-1] if out.strip() else f"exit {rc}")
    return Outcome("failed", first, 0, dt)


def run_mutant(m: Mutant, base: Path, work: Path, timeout: float | None = None) -> Outcome:
    """Run the suite on a copy of ``base`` with ``m`` planted, for at most ``timeout`` seconds.

    Every mutant runs in a fresh copy at the same path, ``work/tree``. numba's cache is keyed by that
    path and each source file's time stamp, which the copy keeps, so mutants that leave the kernels
    alone share one warm cache (``work/numba-shared``); a mutant that edits a kernel gets a cache of its
    own, so that it is compiled from its own source and cannot leave stale machine code behind.
    """
    touches_kernels = any(e.path.startswith("jamkit/kernels/") for e in m.edits)
    tree, cache = _prepare(base, work, f"numba-{m.name}" if touches_kernels else "numba-shared")
    if touches_kernels and (work / "numba-shared").is_dir():
        # The other compiled modules (cells, stability, soft contacts) call nothing in jamkit/kernels/, so
        # their machine code is reused; the kernels' entries (cache folders kernels_<hash of the path>)
        # are left out and compiled from the mutated source. Were that assumption to break, the stale
        # code would be the unmutated kernel: the mutant would survive and fail the run, not pass it.
        shutil.rmtree(cache, ignore_errors=True)
        shutil.copytree(work / "numba-shared", cache,
                        ignore=lambda d, names: [n for n in names if n.startswith("kernels_")])
    problems = _check_applies(m, tree)
    if problems:
        shutil.rmtree(tree, ignore_errors=True)
        return Outcome("NOT APPLIED", problems[0], 0, 0.0)
    _apply(m, tree)
    rc, out, records, dt = _run_suite(tree, cache, timeout)
    shutil.rmtree(tree, ignore_errors=True)
    if touches_kernels:
        shutil.rmtree(cache, ignore_errors=True)
    return classify(rc, out, records, dt)


#: Statuses that fail the check (the others are kills, or reported apart: crashed, timed out).
FAILING = ("SURVIVED", "BROKEN", "NOT APPLIED")


def run_confirmation(base: Path, work: Path, tests: list[str], timeout: float | None) -> Outcome:
    """The tests that decided mutants, on an unmutated copy of ``base``, in the runner's order: 'passed',
    or 'failed' with the first one that failed (it would have "killed" a mutant without catching it)."""
    tree, cache = _prepare(base, work, "numba-shared")
    order = {path: k for k, path in enumerate(_test_order(tree))}
    ordered = sorted(set(tests), key=lambda t: (order.get(t.split("::")[0], len(order)), t))
    rc, out, records, dt = _run_suite(tree, cache, timeout, ordered)
    shutil.rmtree(tree, ignore_errors=True)
    if rc == 0 and not records:
        return Outcome("passed", "-", 0, dt)
    first = records[0]["test"] if records else (out.strip().splitlines()[-1] if out.strip() else f"exit {rc}")
    return Outcome("failed", first, 0, dt)


def _run_all(chosen: list[Mutant], base: Path, tmp: Path, timeout: float, jobs: int) -> dict[str, Outcome]:
    """Every mutant in ``chosen``, ``jobs`` at a time, each slot in its own folder ``tmp/slot-K`` (slot 0
    is where the baseline ran, so its numba cache is warm); prints each verdict as it comes."""
    free = list(range(jobs))
    lock = threading.Lock()
    results: dict[str, Outcome] = {}

    def one(m: Mutant) -> None:
        with lock:
            slot = free.pop(0)
        try:
            o = run_mutant(m, base, tmp / f"slot-{slot}", timeout)
        finally:
            with lock:
                free.append(slot)
        note = f"  (after {o.crashes} crash{'es' * (o.crashes != 1)})" if o.status == "killed" and o.crashes else ""
        with lock:
            results[m.name] = o
            print(f"{m.name:28s} {o.status:11s} {o.seconds:7.1f}  {o.killer}{note}", flush=True)

    for k in range(jobs):
        (tmp / f"slot-{k}").mkdir(exist_ok=True)
    with ThreadPoolExecutor(max_workers=jobs) as pool:
        for fut in [pool.submit(one, m) for m in chosen]:
            fut.result()
    return results


def _positive(text: str) -> float:
    value = float(text)
    if not value > 0:
        raise argparse.ArgumentTypeError(f"must be a positive number of seconds, got {text}")
    return value


def _parse(argv: list[str] | None) -> argparse.Namespace:
    ap = argparse.ArgumentParser(prog="python -m tests.mutants", description=__doc__.splitlines()[0])
    ap.add_argument("names", nargs="*", help="run only these mutants")
    ap.add_argument("--list", action="store_true", help="print the mutants and their anchors, run nothing")
    ap.add_argument("--timeout", type=_positive, default=None,
                    help="seconds per mutant before it counts as timed out (default: 2 x the baseline + 120 s)")
    ap.add_argument("--jobs", type=int, choices=range(1, 9), default=1, metavar="J",
                    help="mutants run at once, each in its own copy (1-8, default 1)")
    ap.add_argument("--suite-passed", type=_positive, default=None, metavar="SECONDS",
                    help="the whole fast suite has just passed on this tree in SECONDS: skip the baseline run, "
                         "confirm the deciding tests afterwards instead (see the module docstring)")
    return ap.parse_args(argv)


def main(argv: list[str] | None = None) -> int:
    try:
        args = _parse(argv)
    except SystemExit as exc:  # argparse's own message is printed; 2 on bad input
        return int(exc.code or 0)
    chosen = [m for m in MUTANTS if not args.names or m.name in args.names]
    unknown = set(args.names) - {m.name for m in MUTANTS}
    if unknown:
        print(f"unknown mutant(s): {', '.join(sorted(unknown))}", file=sys.stderr)
        return 2
    if args.list:
        for m in chosen:
            print(f"{m.name}: {m.defect}")
            for e in m.edits:
                times = f" (x{e.count})" if e.count != 1 else ""
                print(f"    {e.path}: {e.old.strip()!r} -> {e.new.strip()!r}{times}")
        return 0
    problems = [p for m in chosen for p in _check_applies(m, ROOT)]
    if problems:
        print("\n".join(problems), file=sys.stderr)
        return 1
    start = time.perf_counter()
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(1))  # unwind: clean up the copies and the children
    with tempfile.TemporaryDirectory(prefix="jamkit-mutants-") as tmp_name:
        tmp = Path(tmp_name)
        # A snapshot of the sources as they are now: edits made while the runner works do not leak in.
        base = tmp / "_base"
        shutil.copytree(ROOT, base, ignore=IGNORE)
        (tmp / "slot-0").mkdir()
        if args.suite_passed is None:
            print("baseline: the fast suite without a mutant ...", flush=True)
            baseline = run_baseline(base, tmp / "slot-0")
            if baseline.status != "passed":
                print(f"FAIL: the baseline does not pass ({baseline.killer}, {baseline.seconds:.0f} s); fix the "
                      "suite first: a failing or flaky test would kill mutants.", file=sys.stderr)
                return 1
            suite_seconds, what = baseline.seconds, "baseline passed in"
        else:
            suite_seconds, what = args.suite_passed, "no baseline: the fast suite passed in"
        timeout = args.timeout if args.timeout is not None else 2 * suite_seconds + 120.0
        print(f"{what} {suite_seconds:.0f} s; timeout per mutant {timeout:.0f} s; {args.jobs} at a time")
        print(f"{'mutant':28s} {'status':11s} {'seconds':>7s}  decided by")
        try:
            results = _run_all(chosen, base, tmp, timeout, args.jobs)
        finally:
            _kill_live()
        confirmed = None
        deciders = [o.killer for o in results.values() if o.status in ("killed", "crashed", "timed out")
                    and o.killer != "-"]
        if args.suite_passed is not None and deciders:
            confirmed = run_confirmation(base, tmp / "slot-0", deciders, timeout)
            print(f"confirmation: the {len(set(deciders))} deciding tests without a mutant {confirmed.status} "
                  f"({confirmed.seconds:.0f} s)", flush=True)
        timed_out = any(o.status == "timed out" for o in results.values())
        if args.suite_passed is not None and timed_out and (confirmed is None or confirmed.status == "passed"):
            # A suite that hangs in the copy without any mutant would time every mutant out: the baseline
            # run, skipped above, is owed after all.
            print("a mutant timed out: the unmutated suite once, with the same timeout ...", flush=True)
            confirmed = run_baseline(base, tmp / "slot-0", timeout)
    return _summary(chosen, results, confirmed, time.perf_counter() - start)


def _summary(chosen: list[Mutant], results: dict[str, Outcome], confirmed: Outcome | None, seconds: float) -> int:
    counts: dict[str, int] = {}
    for o in results.values():
        counts[o.status] = counts.get(o.status, 0) + 1
    summary = ", ".join(f"{counts.get(k, 0)} {k.lower()}" for k in ("killed", "crashed", "timed out", *FAILING))
    print(f"{len(chosen)} mutants: {summary}; {seconds:.0f} s in all")
    if counts.get("crashed") or counts.get("timed out"):
        print("note: a crashed or timed-out mutant was noticed by the suite but caught by no check; add a test "
              "that asserts what it breaks.", file=sys.stderr)
    failed = sum(counts.get(k, 0) for k in FAILING)
    if failed:
        print("FAIL: every planted defect must make the fast suite fail.", file=sys.stderr)
    if confirmed is not None and confirmed.status != "passed":
        print(f"CONFIRM FAILED: without a mutant the suite fails too ({confirmed.killer}), so the verdicts it "
              "decided prove nothing; fix that first.", file=sys.stderr)
        failed += 1
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
