"""Files and the operating system (issue 25): special files are refused and left alone, inputs that are
not regular files are refused before they are opened (a FIFO never blocks), outputs get the umask's
permissions, a trailing slash names a directory, and jamkit imports and draws where fcntl does not exist.

Tests that feed a FIFO to a reader guard it with :func:`_fifo_guard`: should the reader open the FIFO
(the defect), a helper thread opens the other end after a few seconds and closes it, so the reader sees
an empty file and the test fails instead of hanging the suite.
"""

from __future__ import annotations

import json
import os
import socket
import stat
import subprocess
import sys
import textwrap
import threading
from contextlib import contextmanager
from pathlib import Path

import pytest

import jamkit
from jamkit.cli import main as _main
from jamkit.errors import InputError
from jamkit.io import atomic_write_bytes, load_packing, save_packing, write_xyz
from jamkit.runs import RunParams, run_compression

ROOT = Path(__file__).resolve().parent.parent
TINY_RUN = RunParams(n=20, seed=2, rho_start=0.70, rho_end=0.80, d_rho=0.05, kernel="numpy", refine_jamming=False)


def _packing() -> jamkit.Packing:
    return jamkit.random_loose_packing(30, 0.4, seed=3)


@pytest.fixture()
def good(tmp_path) -> Path:
    f = tmp_path / "good.npz"
    save_packing(_packing(), f)
    return f


@pytest.fixture(scope="module")
def rundir(tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp("run") / "r"
    run_compression(d, TINY_RUN, progress=False)
    return d


@contextmanager
def _fifo_guard(path: Path, seconds: float = 5.0):
    """Yield a dict whose 'opened' becomes True if something opened the FIFO ``path`` for reading and
    had to be released (by opening and closing its write end) after ``seconds``."""
    state = {"opened": False}
    done = threading.Event()

    def release():
        if done.wait(seconds):
            return
        try:
            fd = os.open(path, os.O_WRONLY | os.O_NONBLOCK)  # succeeds only while a reader is blocked
        except OSError:
            return
        state["opened"] = True
        os.close(fd)

    t = threading.Thread(target=release, daemon=True)
    t.start()
    try:
        yield state
    finally:
        done.set()
        t.join()


def main(argv: list[str]) -> int:
    """The CLI's exit status, whether the refusal came while parsing (SystemExit) or from the command."""
    try:
        return _main(argv)
    except SystemExit as exc:
        return exc.code


def _one_error_line(capsys) -> str:
    err = capsys.readouterr().err
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1 and "Traceback" not in err, err
    return lines[0]


# --- outputs: special files are refused and left as they are ----------------------------------------

def _special(tmp_path: Path, kind: str) -> Path:
    f = tmp_path / f"target_{kind}.xyz"
    if kind == "fifo":
        os.mkfifo(f)
    elif kind == "socket":
        s = socket.socket(socket.AF_UNIX)
        s.bind(str(f))
        s.close()
    elif kind == "directory":
        f.mkdir()
    return f


@pytest.mark.parametrize("kind", ["fifo", "socket", "directory"])
def test_api_write_onto_a_special_file_is_refused_and_left_as_it_was(tmp_path, kind):
    # Defect: the atomic rename lands on whatever the path is (a FIFO or socket becomes a regular file).
    target = _special(tmp_path, kind)
    mode = os.lstat(target).st_mode
    for write in (lambda: atomic_write_bytes(target, b"x"), lambda: write_xyz(_packing(), target),
                  lambda: save_packing(_packing(), target)):
        with pytest.raises(InputError, match="not a regular file|is a directory"):
            write()
        assert stat.S_IFMT(os.lstat(target).st_mode) == stat.S_IFMT(mode)
    assert sorted(p.name for p in tmp_path.iterdir()) == [target.name]  # no temporary file left


@pytest.mark.parametrize("kind", ["fifo", "socket"])
def test_cli_export_onto_a_special_file_is_refused(tmp_path, good, capsys, kind):
    target = _special(tmp_path, kind)
    assert main(["export", str(good), "--out", str(target)]) == 2
    line = _one_error_line(capsys)
    assert ("FIFO" if kind == "fifo" else "socket") in line and "not a regular file" in line
    assert not stat.S_ISREG(os.lstat(target).st_mode)


def test_a_device_behind_a_symlink_is_not_replaced(tmp_path, good, capsys):
    # /dev/null itself is never at risk: the symlink to it is the output path, and it must stay a symlink.
    link = tmp_path / "null.xyz"
    link.symlink_to("/dev/null")
    assert main(["export", str(good), "--out", str(link)]) == 2
    assert "character device" in _one_error_line(capsys)
    assert link.is_symlink() and stat.S_ISCHR(os.stat(link).st_mode)


def test_trailing_slash_means_a_directory(tmp_path, good, rundir, capsys):
    # Defect: `export RUN/sub/` ignored the slash and wrote a file named sub.
    for src in (good, rundir):
        out = tmp_path / "sub"
        assert main(["export", str(src), "--out", f"{out}/"]) == 2
        assert "names a directory" in _one_error_line(capsys)
        assert not out.exists()
    with pytest.raises(InputError, match="names a directory"):
        save_packing(_packing(), f"{tmp_path / 'p.npz'}/")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["good.npz"]


# --- inputs: checked to be regular files before they are opened -------------------------------------

@pytest.mark.parametrize("argv", [["measure", "{f}.npz"], ["measure", "{f}.xyz"], ["draw", "{f}.npz"],
                                  ["export", "{f}.npz", "--out", "{d}/o.xyz"],
                                  ["relax", "{f}.lmp", "--out", "{d}/o.npz"],
                                  ["compress", "--from", "{f}.npz", "--out", "{d}/run"]])
def test_a_fifo_as_input_is_refused_at_once(tmp_path, capsys, argv):
    # Defect: the reader opens the FIFO and blocks until something writes into it (for ever).
    name = [a for a in argv if a.startswith("{f}")][0].replace("{f}", str(tmp_path / "pipe"))
    os.mkfifo(name)
    argv = [a.replace("{f}", str(tmp_path / "pipe")).replace("{d}", str(tmp_path)) for a in argv]
    with _fifo_guard(Path(name)) as guard:
        rc = main(argv)
    assert not guard["opened"], "the FIFO was opened (it would have blocked for ever)"
    assert rc == 2
    assert "FIFO" in _one_error_line(capsys)
    assert sorted(p.name for p in tmp_path.iterdir()) == [Path(name).name]


def test_api_readers_refuse_a_fifo(tmp_path):
    from jamkit.io import read_lammps_data, read_xyz_frames
    from jamkit.runs import read_states

    for name, read in (("a.npz", load_packing), ("b.xyz", read_xyz_frames), ("c.data", read_lammps_data),
                       ("states.csv", read_states)):
        f = tmp_path / name
        os.mkfifo(f)
        with _fifo_guard(f) as guard, pytest.raises(InputError, match="FIFO"):
            read(f)
        assert not guard["opened"], name


def test_a_device_symlink_is_refused_for_what_it_is(tmp_path, capsys):
    # Defect: a /dev/zero symlink named .xyz was refused as "does not exist".
    link = tmp_path / "zero.xyz"
    link.symlink_to("/dev/zero")
    assert main(["measure", str(link)]) == 2
    line = _one_error_line(capsys)
    assert "character device" in line and "does not exist" not in line
    dangling = tmp_path / "gone.npz"
    dangling.symlink_to(tmp_path / "nowhere.npz")
    with pytest.raises(InputError, match="symbolic link to a file that does not exist"):
        load_packing(dangling)


# --- permissions: the umask's, not mkstemp's 0600 ------------------------------------------------------

@pytest.fixture()
def umask():
    old = os.umask(0o022)
    yield lambda m: os.umask(m)
    os.umask(old)


def _mode(f: Path) -> int:
    return stat.S_IMODE(os.stat(f).st_mode)


@pytest.mark.parametrize("mask", [0o022, 0o027, 0o002])
def test_outputs_get_the_umask_permissions(tmp_path, umask, mask):
    # Defect: every file is 0600 (mkstemp's mode), whatever the umask.
    umask(mask)
    p = _packing()
    save_packing(p, tmp_path / "p.npz")
    write_xyz(p, tmp_path / "p.xyz")
    jamkit.io.write_lammps_data(p, tmp_path / "p.data")
    from jamkit.plot import draw_packing

    draw_packing(p, tmp_path / "p.png")
    with open(tmp_path / "reference", "w"):  # what open() gives a new file under this umask
        pass
    want = _mode(tmp_path / "reference")
    assert want == 0o666 & ~mask
    for name in ("p.npz", "p.xyz", "p.data", "p.png"):
        assert _mode(tmp_path / name) == want, name


def test_run_directory_files_get_the_umask_permissions(tmp_path, umask):
    umask(0o022)
    d = tmp_path / "r"
    run_compression(d, TINY_RUN, progress=False)
    files = [f for f in d.rglob("*") if f.is_file()]
    assert {"states.csv", "timings.csv", "run.json", "checkpoint.npz"} <= {f.name for f in files}
    assert {f.name: _mode(f) for f in files} == {f.name: 0o644 for f in files}


def test_cli_movie_gets_the_umask_mode(rundir, tmp_path, umask):
    umask(0o022)
    assert main(["animate", str(rundir), "--out", str(tmp_path / "m.gif")]) == 0
    assert _mode(tmp_path / "m.gif") == 0o644


def test_replacing_a_private_file_gives_the_umask_mode(tmp_path, umask):
    umask(0o022)
    f = tmp_path / "p.xyz"
    f.write_text("old")
    f.chmod(0o600)
    write_xyz(_packing(), f)
    assert _mode(f) == 0o644


# --- no fcntl: jamkit imports and draws, and locks with msvcrt where that exists ---------------------

def _run_python(code: str) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": str(ROOT), "MPLBACKEND": "Agg"}
    return subprocess.run([sys.executable, "-c", textwrap.dedent(code)], capture_output=True, text=True,
                          env=env, cwd=ROOT, timeout=120)


@pytest.fixture(scope="module")
def without_fcntl(tmp_path_factory) -> dict:
    """One interpreter without fcntl (as on Windows) for both checks below, each in its own try block so
    that one's failure is reported as its own: (1) import the command line, plot, animate, ensemble and
    space modules and draw a packing; (2) the run lock through a stand-in msvcrt.locking (holding locks
    per file as Windows does): a second lock refused, a released one taken again."""
    d = tmp_path_factory.mktemp("no_fcntl")
    out = d / "p.png"
    r = _run_python(f"""
        import json, os, sys, traceback, types
        sys.modules["fcntl"] = None  # import fcntl now raises ImportError, as on Windows
        result = {{}}
        try:
            import jamkit, jamkit.cli, jamkit.plot, jamkit.animate, jamkit.ensemble, jamkit.space
            p = jamkit.random_loose_packing(30, 0.4, seed=3)
            jamkit.plot.draw_packing(p, {str(out)!r})
            result["draw"] = "ok"
        except Exception:
            result["draw"] = traceback.format_exc()
        lines = []
        try:
            from jamkit.errors import RunDirectoryError
            from jamkit.runs import acquire_lock  # imported first: the standard library asks for msvcrt to tell Windows
            held = {{}}
            def locking(fd, mode, nbytes):
                key = os.fstat(fd).st_ino
                if mode == fake.LK_NBLCK:
                    if key in held and held[key] != fd:
                        raise OSError(13, "Permission denied")
                    held[key] = fd
            fake = types.SimpleNamespace(LK_NBLCK=2, LK_UNLCK=0, locking=locking)
            sys.modules["msvcrt"] = fake
            path = {str(d / "x.lock")!r}
            fd = acquire_lock(path, "busy")
            try:
                acquire_lock(path, "busy")
            except RunDirectoryError as exc:
                lines.append(f"refused: {{exc}}")
            os.close(fd); held.clear()
            os.close(acquire_lock(path, "busy"))
            lines.append("ok")
        except Exception:
            lines.append(traceback.format_exc())
        result["lock"] = lines
        print(json.dumps(result))
        """)
    assert r.returncode == 0, r.stderr
    return {**json.loads(r.stdout.strip().splitlines()[-1]), "png": out}


def test_import_and_draw_without_fcntl(without_fcntl):
    # Defect: runs.py imported fcntl at the top and plot imports runs, so draw failed on Windows.
    assert without_fcntl["draw"] == "ok", without_fcntl["draw"]
    assert without_fcntl["png"].stat().st_size > 0


def test_lock_falls_back_to_msvcrt(without_fcntl):
    # Without fcntl, a second lock on the same file is refused through msvcrt.locking (a stand-in module
    # here, holding locks per file like Windows does) and a released lock can be taken again.
    assert without_fcntl["lock"] == ["refused: busy", "ok"], without_fcntl["lock"]


def test_no_top_level_unix_only_import():
    # The static half of the check: no module of jamkit imports fcntl (or termios, pwd, grp, resource)
    # at module level.
    import ast

    unix_only = {"fcntl", "termios", "pwd", "grp", "resource"}
    for f in (ROOT / "jamkit").rglob("*.py"):
        for node in ast.parse(f.read_text()).body:
            names = ({a.name.split(".")[0] for a in node.names} if isinstance(node, ast.Import)
                     else {node.module.split(".")[0]} if isinstance(node, ast.ImportFrom) and node.module else set())
            assert not names & unix_only, f"{f.relative_to(ROOT)} imports {names & unix_only} at the top"


# --- run-directory integrity: every packing file's sha256 is recorded and checked by every reader ------

def _copy_run(rundir: Path, dest: Path) -> Path:
    import shutil

    shutil.copytree(rundir, dest)
    return dest


READERS = {
    "export": lambda d, o: ["export", str(d), "--out", str(o / "t.xyz")],
    "animate": lambda d, o: ["animate", str(d), "--out", str(o / "m.gif")],
    "plot": lambda d, o: ["plot", str(d), "--out", str(o / "p.png")],
    "measure": lambda d, o: ["measure", str(d)],
    "resume": lambda d, o: ["compress", "--resume", "--out", str(d), "--quiet"],
}


def test_the_record_is_what_sha256sum_reads(rundir, tmp_path):
    # An independent reader of the record: coreutils' sha256sum checks every file the run lists.
    import shutil

    if shutil.which("sha256sum") is None:
        pytest.skip("sha256sum is not installed")
    d = _copy_run(rundir, tmp_path / "moved")  # a copy elsewhere verifies: the names are relative
    listed = (d / "packings" / "SHA256SUMS").read_text().split()[1::2]
    saved = sorted(f.name for f in (d / "packings").glob("*.npz"))
    assert listed == saved and "state_00000.npz" in listed
    r = subprocess.run(["sha256sum", "--check", "--strict", "SHA256SUMS"], cwd=d / "packings",
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr
    for reader, argv in READERS.items():
        out = tmp_path / f"out_{reader}"
        out.mkdir()
        assert main(argv(d, out)) == 0, reader


# A resume writes uncommitted state files again, so it lets a foreign state_*.npz be (it overwrites it).
@pytest.mark.parametrize(("reader", "damage"), [(r, d) for d in ("swapped", "missing", "foreign") for r in READERS
                                                if (r, d) != ("resume", "foreign")])
def test_a_swapped_packing_is_named_by_every_reader(rundir, tmp_path, capsys, reader, damage):
    # Defect: a run directory whose state file was replaced by another valid packing (N = 60 instead of
    # the run's N = 20) went into animate and export without a word.
    d = _copy_run(rundir, tmp_path / "r")
    state = d / "packings" / "state_00001.npz"
    if damage == "swapped":
        save_packing(jamkit.random_loose_packing(60, 0.4, seed=9), state)
        named = "state 1 (packings/state_00001.npz) is not the file the run wrote"
    elif damage == "missing":
        state.unlink()
        named = "state 1 (packings/state_00001.npz) is missing"
    else:
        save_packing(jamkit.random_loose_packing(60, 0.4, seed=9), d / "packings" / "state_00007.npz")
        named = "state 7 (packings/state_00007.npz) is not in the run's record"
    out = tmp_path / "out"
    out.mkdir()
    capsys.readouterr()
    assert main(READERS[reader](d, out)) == 2
    assert named in _one_error_line(capsys)
    assert list(out.iterdir()) == []


def test_api_readers_verify_the_run(rundir, tmp_path):
    from jamkit.errors import RunDirectoryError
    from jamkit.io import export_run
    from jamkit.runs import read_states

    d = _copy_run(rundir, tmp_path / "r")
    save_packing(jamkit.random_loose_packing(60, 0.4, seed=9), d / "packings" / "state_00002.npz")
    for call in (lambda: read_states(d), lambda: export_run(d, tmp_path / "t.xyz"),
                 lambda: run_compression(d, resume=True)):
        with pytest.raises(RunDirectoryError, match=r"state 2 \(packings/state_00002.npz\)"):
            call()


# --- bounds that need a packing or a run ------------------------------------------------------------

@pytest.mark.parametrize("dtype", ["float16", "float32"])
def test_narrow_floats_are_refused_with_their_loss(dtype):
    # Defect: float16 positions were widened silently, about 1e-3 d_S off. The stated loss must bound the
    # rounding the caller's numbers already suffered (measured here against the float64 originals).
    import re

    import numpy as np

    p = _packing()
    narrow = p.positions.astype(dtype)
    with pytest.raises(InputError, match=f"positions are {dtype} numbers") as info:
        jamkit.Packing(narrow, p.radii, boundary=p.boundary)
    stated = float(re.search(r"rounded by up to ([0-9.e+-]+)", str(info.value)).group(1))
    actual = float(np.abs(narrow.astype(float) - p.positions).max())
    assert actual <= stated * 1.05 and stated <= 4 * actual  # the stated bound holds and is not vacuous
    jamkit.Packing(np.asarray(narrow, dtype=float), p.radii, boundary=p.boundary)  # the advice works


def test_every_that_leaves_one_frame_is_refused(rundir, tmp_path, capsys):
    saved = len(list((rundir / "packings").glob("state_*.npz")))
    assert saved == 3
    assert main(["animate", str(rundir), "--every", str(saved), "--out", str(tmp_path / "m.gif")]) == 2
    assert "a movie of one frame; use --every 2 or less" in _one_error_line(capsys)
    assert list(tmp_path.iterdir()) == []
