"""Mutation check: plant known physics defects and require the fast suite to fail for every one.

Run from the repository root::

    python -m tests.mutants            # every mutant
    python -m tests.mutants lever_arm  # only the named ones
    python -m tests.mutants --list     # the table of mutants and their anchors
    python -m tests.mutants --timeout 600   # seconds per mutant (default: from the baseline run)

Each mutant is a list of exact text replacements (an *anchor* snippet and its defective version) in
jamkit's sources, applied to every kernel where the defect applies. For each mutant the repository is
copied to a temporary directory (the real files are never edited), the replacements are applied there
and pytest runs in the copy, physics tests first. numba recompiles because the copy has its own sources
and ``__pycache__``, and a mutant of a kernel its own ``NUMBA_CACHE_DIR`` (see :func:`run_mutant`).

First a **baseline**: the unmutated copy must pass the whole fast suite (a failing or flaky test would
otherwise "kill" mutants); its time sets the per-mutant timeout (``2 x baseline + 120 s`` unless
``--timeout`` is given). Then per mutant, one status:

- ``killed``: a test failed on an *assertion* (``assert``, ``pytest.approx``, numpy's ``assert_*``, a
  doctest's expected output, or an expected-error check: ``pytest.raises``/``pytest.warns`` that did not
  see its error, ``pytest.fail``). The run stops at the first such failure; that test is printed.
- ``crashed``: tests failed only by raising some other exception (a TypeError, a numba typing error, an
  unexpected JamkitError, ...): the suite noticed the defect but no check caught it. The run goes on past
  crashes (up to ``MAX_CRASHES``) looking for an assertion; the first crashing test is printed.
- ``timed out``: the suite did not finish within the timeout (a hang is caught: the suite never passes);
  reported apart from the kills.
- ``SURVIVED``: the suite passed with the defect planted.

The runner fails (exit status 1) when the baseline fails, when an anchor does not occur in the source
exactly as often as expected ("mutant X did not apply": the code it guards was edited; update the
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
import time
from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple

ROOT = Path(__file__).resolve().parents[1]

#: Tests that guard the physics directly, run first so that pytest -x stops early.
PHYSICS_FIRST = (
    "tests/test_physics_friction.py",
    "tests/test_physics_objectivity.py",
    "tests/test_exact_cases.py",
    "tests/test_conservation.py",
    "tests/test_measure.py",
    "tests/test_union_area.py",
    "tests/test_theory_check.py",
    "tests/test_theory_vs_run.py",
    "tests/test_kernels.py",
    "tests/test_segment_box.py",
    "tests/test_time_step_bound.py",
    "tests/test_fire_loop.py",
    "tests/test_disk_order.py",
    "tests/test_krylov_floor.py",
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


@dataclass(frozen=True)
class Edit:
    """Replace ``old`` by ``new`` in ``path``; ``old`` must occur exactly ``count`` times."""

    path: str
    old: str
    new: str
    count: int = 1


@dataclass(frozen=True)
class Mutant:
    name: str
    defect: str
    edits: tuple[Edit, ...]


NP, NB = "jamkit/kernels/numpy_ref.py", "jamkit/kernels/numba_fast.py"

MUTANTS: tuple[Mutant, ...] = (
    Mutant("spring_rotation", "tangential springs are not rotated onto the new tangent (both kernels)", (
        Edit(NP, "    return np.column_stack((px * s, py * s))", "    return zeta.copy()"),
        Edit(NB, "    zx = px * s\n    zy = py * s\n", "    zx = zx + 0.0 * s\n    zy = zy + 0.0 * s\n"),
    )),
    Mutant("coulomb_cap", "Coulomb cap at 1.5 mu K_n u instead of mu K_n u (both kernels, pair and wall)", (
        Edit(NP, "    limit = mu * fn_el\n", "    limit = 1.5 * mu * fn_el\n"),
        Edit(NB, "    limit = mu * fn_el\n", "    limit = 1.5 * mu * fn_el\n"),
    )),
    Mutant("lever_arm_pair", "disk-disk lever arm r instead of r - u/2 (both kernels)", (
        Edit(NP, "ai, aj = radii[i] - 0.5 * u, radii[j] - 0.5 * u", "ai, aj = radii[i] + 0.0 * u, radii[j] + 0.0 * u"),
        Edit(NB, "        ai = ri - 0.5 * u\n        aj = radii[j] - 0.5 * u\n",
             "        ai = ri + 0.0 * u\n        aj = radii[j] + 0.0 * u\n"),
    )),
    Mutant("lever_arm_wall", "disk-wall lever arm r instead of r - u/2 (both kernels)", (
        Edit(NP, "        a = radii[k] - 0.5 * uw\n", "        a = radii[k] + 0.0 * uw\n"),
        Edit(NB, "    a = radii[k] - 0.5 * u\n", "    a = radii[k] + 0.0 * u\n"),  # _wall_contact: circle and box
    )),
    Mutant("wall_tangential_kinematics", "the disk's spin enters the wall slip with the wrong sign (both kernels)", (
        Edit(NP, "ddx, ddy = -(dq[k, 0] + rot * wtx), -(dq[k, 1] + rot * wty)",
             "ddx, ddy = -(dq[k, 0] - rot * wtx), -(dq[k, 1] - rot * wty)"),
        Edit(NB, "    ddx = -(dq[k, 0] + rot * wtx)\n    ddy = -(dq[k, 1] + rot * wty)\n",
             "    ddx = -(dq[k, 0] - rot * wtx)\n    ddy = -(dq[k, 1] - rot * wty)\n"),
    )),
    Mutant("segment_wall_corner", "a disk in a box's corner feels only its first wall (both kernels)", (
        Edit(NP, "        np.subtract.at(force[:, 0], k, fw * wx)  # a disk in a corner is listed once per wall\n"
                 "        np.subtract.at(force[:, 1], k, fw * wy)\n",
             "        force[k, 0] -= fw * wx\n        force[k, 1] -= fw * wy\n"),
        Edit(NB, "                umax = u / (2.0 * rk)\n    return a, b, ncont, umax\n",
             "                umax = u / (2.0 * rk)\n            break\n    return a, b, ncont, umax\n"),
    )),
    Mutant("pair_rotation_sign", "the spins enter the disk-disk slip with the wrong sign (both kernels)", (
        Edit(NP, "    ddx = dq[j, 0] - dq[i, 0] - rot * tx\n", "    ddx = dq[j, 0] - dq[i, 0] + rot * tx\n"),
        Edit(NP, "    ddy = dq[j, 1] - dq[i, 1] - rot * ty\n", "    ddy = dq[j, 1] - dq[i, 1] + rot * ty\n"),
        Edit(NB, "        ddx = dq[j, 0] - dqix - rot * tx\n", "        ddx = dq[j, 0] - dqix + rot * tx\n"),
        Edit(NB, "        ddy = dq[j, 1] - dqiy - rot * ty\n", "        ddy = dq[j, 1] - dqiy + rot * ty\n"),
    )),
    Mutant("moment_of_inertia", "I = m r^2 instead of m r^2 / 2 in the integrators (shared by both kernels)", (
        Edit("jamkit/system.py", "([2.0 * inv_m] if self.frictional else [])",
             "([1.0 * inv_m] if self.frictional else [])"),
    )),
    Mutant("packing_inertia", "Packing.inertia = m r^2 instead of m r^2 / 2 (what the pymunk backend uses)", (
        Edit("jamkit/packing.py", "return 0.5 * self.masses * self.radii**2",
             "return 1.0 * self.masses * self.radii**2"),
    )),
    Mutant("p_star_units", "P* = P_a instead of P_a / K_n", (
        Edit("jamkit/measure.py", "        p_star = p_wall / p.law.kn\n", "        p_star = p_wall\n"),
    )),
    Mutant("rattler_rule", "frictionless rattlers: fewer than 2 contacts instead of fewer than d + 1 = 3", (
        Edit("jamkit/measure.py", "need = 2 if p.law.frictional else 3", "need = 2 if p.law.frictional else 2"),
    )),
    Mutant("union_area_clipping", "the union area is not clipped to the container", (
        Edit("jamkit/boundaries/circle.py", "        if d + r > R:  # part of circle i lies outside",
             "        if False:  # part of circle i lies outside"),
    )),
    Mutant("k_star_stencil", "K* (runs and theory-check) with second-order one-sided ends instead of first-order", (
        Edit("jamkit/measure.py", "return np.gradient(p_star, x, edge_order=1)",
             "return np.gradient(p_star, x, edge_order=2)"),
    )),
    Mutant("stress_tangential_sign", "the tangential contact force enters the stress tensor with the wrong sign", (
        Edit("jamkit/measure.py", "f_i = -c.fn[:, None] * c.normal + c.ft", "f_i = -c.fn[:, None] * c.normal - c.ft"),
    )),
    Mutant("pressure_sign", "P = +tr(T)/2 instead of -tr(T)/2 (Eq. 11)", (
        Edit("jamkit/measure.py", "return float(-0.5 * np.trace(T)) + 0.0", "return float(0.5 * np.trace(T)) + 0.0"),
    )),
    Mutant("kernel_minimum_image",
           "periodic separations wrapped with floor instead of the minimum image (both kernels)", (
        Edit(NP, "d = d - side * np.round(d / side)", "d = d - side * np.floor(d / side)"),
        Edit(NB, "dx -= side * np.round(dx / side)", "dx -= side * np.floor(dx / side)", count=2),
        Edit(NB, "dy -= side * np.round(dy / side)", "dy -= side * np.floor(dy / side)", count=2),
    )),
    Mutant("boundary_minimum_image", "PeriodicBox.displacement wraps with floor instead of the minimum image", (
        Edit("jamkit/boundaries/periodic.py", "return d - self.side * np.round(d / self.side)",
             "return d - self.side * np.floor(d / self.side)"),
    )),
    Mutant("eq21_inputs", "theory-check feeds <U>^2 where Eq. 21 needs <U^2>", (
        Edit("jamkit/theory_check.py",
             'formulas.p_star_eq21(z, rho, cols["u_mean"], cols["u2_mean"], cols["d2_over_r2"])',
             'formulas.p_star_eq21(z, rho, cols["u_mean"], cols["u_mean"] ** 2, cols["d2_over_r2"])'),
    )),
    Mutant("time_step_bound", "the stability check accepts dt up to 4 / omega_max instead of 2 / omega_max", (
        Edit("jamkit/stability.py", "return 2.0 / om if om > 0 else math.inf",
             "return 4.0 / om if om > 0 else math.inf"),
    )),
    Mutant("time_step_block_bound", "the per-disk block bound counts each pair row once, not twice (it can "
           "then fall below omega_max and pass an unstable step)", (
        Edit("jamkit/stability.py",
             "        return 2.0 * k * np.bincount(both, np.concatenate([values, sign * values]), n) / m\n",
             "        return 1.0 * k * np.bincount(both, np.concatenate([values, sign * values]), n) / m\n"),
        Edit("jamkit/stability.py", "            a = 2.0 * kn / masses[k]\n", "            a = 1.0 * kn / masses[k]\n"),
        Edit("jamkit/stability.py", "                b = 2.0 * ks / masses[k]\n",
             "                b = 1.0 * ks / masses[k]\n"),
    )),
    Mutant("gershgorin_one_side", "the block-Gershgorin row sums drop the off-diagonal term on the j side of "
           "each pair (the bound can then fall below omega_max on some numberings)", (
        Edit("jamkit/stability.py", "        as_j[j] += 1.0 / masses[j] + cross\n",
             "        as_j[j] += 1.0 / masses[j]\n"),
    )),
    Mutant("cell_stencil", "the cell list scans 2 x 3 neighbour cells instead of 3 x 3 (pairs are missed)", (
        Edit("jamkit/cells.py", "        for a in range(-1, 2):\n", "        for a in range(0, 2):\n"),
    )),
    Mutant("fire_loop_uphill", "the compiled FIRE loop keeps the velocities on an uphill step (the Python "
           "loop zeroes them)", (
        Edit(NB, "            vel[:] = 0.0\n", "            vel[:] = 1.0 * vel\n"),
    )),
    Mutant("reorder_spring_sign", "a spring whose pair swaps order under a renumbering keeps its zeta (it must "
           "flip: zeta is j's surface relative to i's)", (
        Edit("jamkit/packing.py", "vecs = np.where(swap[:, None], -self.spring_vectors, self.spring_vectors)",
             "vecs = np.where(swap[:, None], self.spring_vectors, self.spring_vectors)"),
    )),
    Mutant("predictor_guard", "a prediction is accepted even when it raises the elastic energy", (
        Edit("jamkit/predict.py", "        if energy < energy0:\n", "        if True:\n"),
    )),
    Mutant("soft_product_rule", "a disk-segment contact takes the smaller elasticity instead of pymunk's "
           "product e_a e_b (the teaching Space's soft contacts, both kernels: the pair damping comes from here)", (
        Edit("jamkit/soft/engine.py", "    sz = pair_damping(sc.e[di] * sc.se[ss])",
             "    sz = pair_damping(np.minimum(sc.e[di], sc.se[ss]))"),
        Edit("jamkit/soft/engine.py", "pair_damping(np.outer(sc.e, sc.se)) if s_count",
             "pair_damping(np.minimum.outer(sc.e, sc.se)) if s_count"),
    )),
    Mutant("soft_placed_contacts", "bodies placed into each other are thrown apart by the full spring (no "
           "push-out cap: the compiled path)", (
        Edit("jamkit/soft/engine.py",
             "            flagged = {key for key in now if key not in open_keys or key in placed}",
             "            flagged = set()"),
    )),
    Mutant("soft_dashpot_velocity", "the compiled soft contacts' dashpots see the half-step velocity (the "
           "reference's see it advanced by h/2)", (
        Edit("jamkit/soft/kernel.py", "            ve[i, 0] = v[i, 0] + 0.5 * h * (F[i, 0] * inv_m[i] + gx)\n",
             "            ve[i, 0] = v[i, 0]\n"),
    )),
    Mutant("soft_frequency_rule", "the contact frequency uses the largest overlap as a fraction of 0.1 instead of "
           "the smallest radius (softer contacts than the rule says)", (
        Edit("jamkit/soft/rule.py", "    return v_scene / (contact.max_overlap * r_min)",
             "    return v_scene / (contact.max_overlap * max(r_min, 10 * r_min))"),
    )),
    Mutant("floor_metric", "the Krylov floor's mass metric scales the operator but not the start's "
           "displacement (b = -A dx instead of -A M^1/2 dx: the floor of a space no method explores)", (
        Edit("jamkit/relax/floor.py", "b = -(A @ (np.sqrt(m) * dx))", "b = -(A @ dx)"),
    )),
    Mutant("floor_rotation", "the Krylov floor's Givens rotation skips the previous rotation of its column "
           "(the residuals no longer are the minimal ones)", (
        Edit("jamkit/relax/floor.py", "        if k >= 1:\n            c, s = rotations[k - 1]\n",
             "        if k >= 99999:\n            c, s = rotations[k - 1]\n"),
    )),
    Mutant("floor_target", "the Krylov floor's stopping target divides by the heaviest disk's mass instead of the "
           "lightest (a smaller target, a larger floor: it flatters the claim)", (
        Edit("jamkit/relax/floor.py", "math.sqrt(n_live / float(m.min()))", "math.sqrt(n_live / float(m.max()))"),
    )),
)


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


def _run_suite(tree: Path, cache: Path, timeout: float | None) -> tuple[int | None, str, list[dict], float]:
    """pytest over the copy ``tree`` with the classifying plugin: (return code or None on timeout, output,
    records, seconds)."""
    record = tree.parent / "record.jsonl"
    record.unlink(missing_ok=True)
    env = dict(os.environ, PYTHONPATH=str(tree), NUMBA_CACHE_DIR=str(cache), PYTHONDONTWRITEBYTECODE="1",
               OPENBLAS_NUM_THREADS="1", MKL_NUM_THREADS="1", OMP_NUM_THREADS="1", MPLBACKEND="Agg")
    env[RECORD_ENV] = str(record)
    cmd = [sys.executable, "-m", "pytest", "-q", "-rfE", "--no-header", "-p", "tests.mutants", *_test_order(tree)]
    t = time.perf_counter()
    # Own process group, so that a timeout or an interrupted runner does not leave a pytest behind.
    proc = subprocess.Popen(cmd, cwd=tree, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            text=True, start_new_session=True)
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


def run_baseline(base: Path, work: Path) -> Outcome:
    """The unmutated suite on a copy of ``base``: 'passed' or 'failed' (with the first failing test).
    It also warms the shared numba cache that the mutants which leave the kernels alone reuse."""
    tree, cache = _prepare(base, work, "numba-shared")
    rc, out, records, dt = _run_suite(tree, cache, None)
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


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m tests.mutants", description=__doc__.splitlines()[0])
    ap.add_argument("names", nargs="*", help="run only these mutants")
    ap.add_argument("--list", action="store_true", help="print the mutants and their anchors, run nothing")
    ap.add_argument("--timeout", type=float, default=None,
                    help="seconds per mutant before it counts as timed out (default: 2 x the baseline + 120 s)")
    args = ap.parse_args(argv)
    chosen = [m for m in MUTANTS if not args.names or m.name in args.names]
    unknown = set(args.names) - {m.name for m in MUTANTS}
    if unknown:
        print(f"unknown mutant(s): {', '.join(sorted(unknown))}", file=sys.stderr)
        return 2
    if args.timeout is not None and not args.timeout > 0:
        print(f"--timeout must be a positive number of seconds, got {args.timeout}", file=sys.stderr)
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
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(1))  # unwind: clean up the copies and the child
    counts: dict[str, int] = {}
    with tempfile.TemporaryDirectory(prefix="jamkit-mutants-") as tmp:
        # A snapshot of the sources as they are now: edits made while the runner works do not leak in.
        base = Path(tmp) / "_base"
        shutil.copytree(ROOT, base, ignore=IGNORE)
        print("baseline: the fast suite without a mutant ...", flush=True)
        baseline = run_baseline(base, Path(tmp))
        if baseline.status != "passed":
            print(f"FAIL: the baseline does not pass ({baseline.killer}, {baseline.seconds:.0f} s); fix the suite "
                  "first: a failing or flaky test would kill mutants.", file=sys.stderr)
            return 1
        timeout = args.timeout if args.timeout is not None else 2 * baseline.seconds + 120.0
        print(f"baseline passed in {baseline.seconds:.0f} s; timeout per mutant {timeout:.0f} s")
        print(f"{'mutant':28s} {'status':11s} {'seconds':>7s}  decided by")
        for m in chosen:
            o = run_mutant(m, base, Path(tmp), timeout)
            counts[o.status] = counts.get(o.status, 0) + 1
            note = f"  (after {o.crashes} crash{'es' * (o.crashes != 1)})" if o.status == "killed" and o.crashes else ""
            print(f"{m.name:28s} {o.status:11s} {o.seconds:7.1f}  {o.killer}{note}", flush=True)
    summary = ", ".join(f"{counts.get(k, 0)} {k.lower()}" for k in ("killed", "crashed", "timed out", *FAILING))
    print(f"{len(chosen)} mutants: {summary}; {time.perf_counter() - start:.0f} s with the baseline")
    if counts.get("crashed") or counts.get("timed out"):
        print("note: a crashed or timed-out mutant was noticed by the suite but caught by no check; add a test "
              "that asserts what it breaks.", file=sys.stderr)
    failed = sum(counts.get(k, 0) for k in FAILING)
    if failed:
        print("FAIL: every planted defect must make the fast suite fail.", file=sys.stderr)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
