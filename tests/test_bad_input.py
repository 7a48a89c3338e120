"""Bad input through the command line: every case exits 2 with one sentence on stderr, no traceback,
and leaves nothing behind in its output location.

Each case is an argv with placeholders: ``{good}`` a valid packing file, ``{bad:NAME}`` one of the
malformed files built by :func:`_bad_files`, ``{run:NAME}`` one of the fabricated run directories, and
``{out}`` a directory that starts empty and must still be empty afterwards (``{blocker}`` is a plain
file inside it, created for the cases that need something standing in the way). Cases run in-process
(``jamkit.cli.main``) for speed; two run through a real ``python -m jamkit`` for the exit status.
"""

from __future__ import annotations

import json
import subprocess
import sys
import zipfile
from dataclasses import asdict

import numpy as np
import pytest

import jamkit
from jamkit.cli import main
from jamkit.io import packing_arrays
from jamkit.runs import STATE_COLUMNS, RunParams

LONG_NAME = "x" * 300  # longer than any file system's 255-byte name limit


def _good_packing(mu: float = 0.0) -> jamkit.Packing:
    return jamkit.random_loose_packing(30, 0.4, law=jamkit.LinearContact(mu=mu), seed=3)


def _npz(path, **arrays) -> None:
    np.savez(path, **arrays)


def _bad_files(d) -> None:
    """Every malformed packing file of the suite, in directory ``d``."""
    p = _good_packing()
    good = packing_arrays(p)

    def variant(name, **changes):
        arrays = dict(good)
        for k, v in changes.items():
            if v is None:
                arrays.pop(k)
            else:
                arrays[k] = v
        _npz(d / f"{name}.npz", **arrays)

    pos, n = p.positions, p.n
    variant("vector_kn", kn=np.array([1.0, 2.0]))
    variant("string_kn", kn=np.array("stiff"))
    variant("string_positions", positions=pos.astype(str))
    variant("complex_positions", positions=pos + 1j * pos)
    variant("nan_positions", positions=np.where(np.arange(n)[:, None] == 3, np.nan, pos))
    variant("positions_3d", positions=np.column_stack((pos, np.zeros(n))))
    variant("outside", positions=np.where(np.arange(n)[:, None] == 0, [[1e3, 0.0]], pos))
    variant("one_point", positions=np.zeros((n, 2)))
    variant("coincident_pair", positions=np.vstack((pos[:1], pos[:1], pos[2:])))
    variant("integer_coincident", positions=np.zeros((n, 2), dtype=np.int64))
    variant("negative_radii", radii=-p.radii)
    variant("radii_mismatch", radii=p.radii[:-1])
    variant("no_radii", radii=None)
    variant("no_format", format=None)
    variant("wrong_format", format=np.array("something-else"))
    variant("hexagon", boundary_kind=np.array("hexagon"))
    variant("negative_size", boundary_size=np.array(-5.0))
    variant("negative_mu", mu=np.array(-0.5))
    variant("nan_kn", kn=np.array(np.nan))
    variant("frictional_bad_springs", mu=np.array(0.5), spins=np.zeros(n), spring_pairs=np.array([[0, 10**6]]),
            spring_vectors=np.zeros((1, 2)), wall_springs=np.zeros((n, 2)))
    variant("velocities_wrong_rows", velocities=np.zeros((n + 1, 2)))
    variant("float16_positions", positions=pos.astype(np.float16))
    variant("float32_radii", radii=p.radii.astype(np.float32))
    np.savez(d / "pickled.npz", positions=np.array([{"a": 1}], dtype=object))
    np.save(d / "single.npy", pos)
    (d / "single.npy").rename(d / "npy_renamed.npz")
    (d / "text.xyz").write_text("2\ncomment\nS 0 0 0\nS 1 0 0\n")
    (d / "text.npz").write_text("positions,radii\n0,0.5\n")
    (d / "empty.npz").write_bytes(b"")
    (d / "random_bytes.npz").write_bytes(bytes(np.random.default_rng(0).integers(0, 256, 4000, dtype=np.uint8)))
    jamkit.save_packing(p, d / "whole.npz")
    blob = (d / "whole.npz").read_bytes()
    (d / "truncated.npz").write_bytes(blob[: len(blob) // 2])
    with zipfile.ZipFile(d / "not_npy_inside.npz", "w") as zf:
        zf.writestr("positions.npy", b"definitely not an npy header")
    (d / "a_directory.npz").mkdir()


def _run_dirs(d) -> None:
    """Fabricated run directories: what a user's editor, a cut copy or a crash can leave."""
    header = ",".join(STATE_COLUMNS)
    row = ",".join("0.8" if c != "relax_reason" else "converged" for c in STATE_COLUMNS)
    meta = {"format": "jamkit-run", "params": asdict(RunParams(n=20)), "status": "complete",
            "jamming": {"rho_vc": 0.84, "z_c": 4.0, "z_c_no_rattlers": 4.0}, "timings": {}}

    def make(name, states=None, run=None):
        r = d / name
        r.mkdir()
        if states is not None:
            (r / "states.csv").write_text(states)
        if run is not None:
            (r / "run.json").write_text(run if isinstance(run, str) else json.dumps(run))
        return r

    make("cut_mid_row", header + "\n" + row + "\n" + row[: len(row) // 2], meta)
    make("cut_in_last_cell", header + "\n" + row + "\n" + row[:-2], meta)
    make("short_row", header + "\n" + row + "\n" + row[: len(row) // 2] + "\n", meta)
    make("header_only_cut", header[:40], meta)
    make("empty_states", "", meta)
    make("no_states", None, meta)
    make("bad_n", header + "\n", {**meta, "status": "running", "params": {**meta["params"], "n": "twenty"}})
    make("bad_seed", header + "\n", {**meta, "status": "running", "params": {**meta["params"], "seed": -4}})
    make("nan_tol", header + "\n", {**meta, "status": "running", "params": {**meta["params"], "tol": None}})
    make("unknown_param", header + "\n", {**meta, "status": "running", "params": {**meta["params"], "zeta": 1}})
    make("params_list", header + "\n", {**meta, "status": "running", "params": [1, 2]})
    make("not_json", header + "\n", "{ this is not json")
    r = make("checkpoint_without_rows", header + "\n", {**meta, "status": "running", "jamming": None})
    jamkit.save_packing(_good_packing(), r / "checkpoint.npz")


CASES = {
    # --- init: options ---
    "init n negative": ["init", "--n", "-5", "--out", "{out}/i.npz"],
    "init n zero": ["init", "--n", "0", "--out", "{out}/i.npz"],
    "init n fractional": ["init", "--n", "2.5", "--out", "{out}/i.npz"],
    "init n text": ["init", "--n", "many", "--out", "{out}/i.npz"],
    "init n 1e12": ["init", "--n", "1000000000000", "--out", "{out}/i.npz"],
    "init n ten million": ["init", "--n", "10000000", "--out", "{out}/i.npz"],
    "init n 1e15": ["init", "--n", "1000000000000000", "--out", "{out}/i.npz"],
    "init rho inf": ["init", "--n", "10", "--rho", "inf", "--out", "{out}/i.npz"],
    "init rho nan": ["init", "--n", "10", "--rho", "nan", "--out", "{out}/i.npz"],
    "init rho negative": ["init", "--n", "10", "--rho", "-0.1", "--out", "{out}/i.npz"],
    "init rho too dense": ["init", "--n", "100", "--rho", "0.8", "--out", "{out}/i.npz"],
    "init mu negative": ["init", "--n", "10", "--mu", "-1", "--out", "{out}/i.npz"],
    "init mu nan": ["init", "--n", "10", "--mu", "nan", "--out", "{out}/i.npz"],
    "init kn zero": ["init", "--n", "10", "--kn", "0", "--out", "{out}/i.npz"],
    "init kn inf": ["init", "--n", "10", "--kn", "inf", "--out", "{out}/i.npz"],
    "init seed negative": ["init", "--n", "10", "--seed", "-1", "--out", "{out}/i.npz"],
    "init seed fractional": ["init", "--n", "10", "--seed", "1.5", "--out", "{out}/i.npz"],
    "init boundary unknown": ["init", "--n", "10", "--boundary", "hexagon", "--out", "{out}/i.npz"],
    "init no out": ["init", "--n", "10"],
    "init unknown option": ["init", "--n", "10", "--frobnicate", "--out", "{out}/i.npz"],
    # --- init: output paths ---
    "init out is a directory": ["init", "--n", "10", "--out", "{out}"],
    "init out under a file": ["init", "--n", "10", "--out", "{blocker}/i.npz"],
    "init out name too long": ["init", "--n", "10", "--out", "{out}/" + LONG_NAME + ".npz"],
    "init out deep name too long": ["init", "--n", "10", "--out", "{out}/a/" + LONG_NAME + "/i.npz"],
    "init out not permitted": ["init", "--n", "10", "--out", "/sys/jamkit-test.npz"],
    "init out empty": ["init", "--n", "10", "--out", ""],
    # --- relax / measure / draw / export: malformed packing files ---
    "relax missing file": ["relax", "{out}/missing.npz", "--out", "{out}/r.npz"],
    "relax directory": ["relax", "{bad:a_directory}", "--out", "{out}/r.npz"],
    "relax vector kn": ["relax", "{bad:vector_kn}", "--out", "{out}/r.npz"],
    "relax string kn": ["relax", "{bad:string_kn}", "--out", "{out}/r.npz"],
    "relax string positions": ["relax", "{bad:string_positions}", "--out", "{out}/r.npz"],
    "relax complex positions": ["relax", "{bad:complex_positions}", "--out", "{out}/r.npz"],
    "relax nan positions": ["relax", "{bad:nan_positions}", "--out", "{out}/r.npz"],
    "relax 3d positions": ["relax", "{bad:positions_3d}", "--out", "{out}/r.npz"],
    "relax centre outside": ["relax", "{bad:outside}", "--out", "{out}/r.npz"],
    "relax all at one point": ["relax", "{bad:one_point}", "--out", "{out}/r.npz"],
    "relax coincident pair": ["relax", "{bad:coincident_pair}", "--out", "{out}/r.npz"],
    "relax integer coincident": ["relax", "{bad:integer_coincident}", "--out", "{out}/r.npz"],
    "relax negative radii": ["relax", "{bad:negative_radii}", "--out", "{out}/r.npz"],
    "relax radii mismatch": ["relax", "{bad:radii_mismatch}", "--out", "{out}/r.npz"],
    "relax no radii": ["relax", "{bad:no_radii}", "--out", "{out}/r.npz"],
    "relax no format": ["relax", "{bad:no_format}", "--out", "{out}/r.npz"],
    "relax wrong format": ["relax", "{bad:wrong_format}", "--out", "{out}/r.npz"],
    "relax unknown boundary": ["relax", "{bad:hexagon}", "--out", "{out}/r.npz"],
    "relax negative size": ["relax", "{bad:negative_size}", "--out", "{out}/r.npz"],
    "relax negative mu": ["relax", "{bad:negative_mu}", "--out", "{out}/r.npz"],
    "relax nan kn": ["relax", "{bad:nan_kn}", "--out", "{out}/r.npz"],
    "relax bad springs": ["relax", "{bad:frictional_bad_springs}", "--out", "{out}/r.npz"],
    "relax velocity rows": ["relax", "{bad:velocities_wrong_rows}", "--out", "{out}/r.npz"],
    "relax pickled": ["relax", "{bad:pickled}", "--out", "{out}/r.npz"],
    "relax npy renamed": ["relax", "{bad:npy_renamed}", "--out", "{out}/r.npz"],
    "relax text as npz": ["relax", "{bad:text}", "--out", "{out}/r.npz"],
    "relax empty file": ["relax", "{bad:empty}", "--out", "{out}/r.npz"],
    "relax random bytes": ["relax", "{bad:random_bytes}", "--out", "{out}/r.npz"],
    "relax truncated": ["relax", "{bad:truncated}", "--out", "{out}/r.npz"],
    "relax damaged member": ["relax", "{bad:not_npy_inside}", "--out", "{out}/r.npz"],
    # --- relax: options ---
    "relax squeeze zero": ["relax", "{good}", "--out", "{out}/r.npz", "--squeeze", "0"],
    "relax squeeze negative": ["relax", "{good}", "--out", "{out}/r.npz", "--squeeze", "-1"],
    "relax squeeze inf": ["relax", "{good}", "--out", "{out}/r.npz", "--squeeze", "inf"],
    "relax squeeze absurd": ["relax", "{good}", "--out", "{out}/r.npz", "--squeeze", "1e300"],
    "relax tol inf": ["relax", "{good}", "--out", "{out}/r.npz", "--tol", "inf"],
    "relax tol negative": ["relax", "{good}", "--out", "{out}/r.npz", "--tol", "-1"],
    "relax tol nan": ["relax", "{good}", "--out", "{out}/r.npz", "--tol", "nan"],
    "relax max steps zero": ["relax", "{good}", "--out", "{out}/r.npz", "--max-steps", "0"],
    "relax max steps text": ["relax", "{good}", "--out", "{out}/r.npz", "--max-steps", "lots"],
    "relax unknown method": ["relax", "{good}", "--out", "{out}/r.npz", "--method", "newton"],
    "relax unknown kernel": ["relax", "{good}", "--out", "{out}/r.npz", "--kernel", "cuda"],
    "relax out is a directory": ["relax", "{good}", "--out", "{out}"],
    "relax out under a file": ["relax", "{good}", "--out", "{blocker}/r.npz"],
    "measure text xyz": ["measure", "{bad:text.xyz}"],
    "measure pickled": ["measure", "{bad:pickled}"],
    "measure directory": ["measure", "{out}"],
    "measure centre outside": ["measure", "{bad:outside}"],
    "measure all at one point": ["measure", "{bad:one_point}"],
    "draw text": ["draw", "{bad:text}", "--out", "{out}/d.png"],
    "draw out is a directory": ["draw", "{good}", "--out", "{out}"],
    "export out is a directory": ["export", "{good}", "--out", "{out}"],
    "export unknown format": ["export", "{good}", "--format", "pdf", "--out", "{out}/e.pdf"],
    "export coincident": ["export", "{bad:coincident_pair}", "--out", "{out}/e.xyz"],
    # --- compress ---
    "compress n negative": ["compress", "--n", "-1", "--out", "{out}/run"],
    "compress n 1e12": ["compress", "--n", "1000000000000", "--out", "{out}/run"],
    "compress n ten million": ["compress", "--n", "10000000", "--out", "{out}/run"],
    "compress no n": ["compress", "--out", "{out}/run"],
    "compress seed negative": ["compress", "--n", "10", "--seed", "-1", "--out", "{out}/run"],
    "compress tol inf": ["compress", "--n", "10", "--tol", "inf", "--out", "{out}/run"],
    "compress tol zero": ["compress", "--n", "10", "--tol", "0", "--out", "{out}/run"],
    "compress rho end inf": ["compress", "--n", "10", "--rho-end", "inf", "--out", "{out}/run"],
    "compress rho start nan": ["compress", "--n", "10", "--rho-start", "nan", "--out", "{out}/run"],
    "compress d rho zero": ["compress", "--n", "10", "--d-rho", "0", "--out", "{out}/run"],
    "compress d rho negative": ["compress", "--n", "10", "--d-rho", "-0.01", "--out", "{out}/run"],
    "compress rho reversed": ["compress", "--n", "10", "--rho-start", "0.9", "--rho-end", "0.8", "--out", "{out}/run"],
    "compress save every zero": ["compress", "--n", "10", "--save-every", "0", "--out", "{out}/run"],
    "compress kn zero": ["compress", "--n", "10", "--kn", "0", "--out", "{out}/run"],
    "compress mu negative": ["compress", "--n", "10", "--mu", "-0.1", "--out", "{out}/run"],
    "compress unknown protocol": ["compress", "--n", "10", "--protocol", "zigzag", "--out", "{out}/run"],
    "compress out is a file": ["compress", "--n", "10", "--out", "{blocker}"],
    "compress out under a file": ["compress", "--n", "10", "--out", "{blocker}/run"],
    "compress out name too long": ["compress", "--n", "10", "--out", "{out}/" + LONG_NAME],
    "compress out not permitted": ["compress", "--n", "10", "--out", "/sys/jamkit-test-run"],
    "compress resume not a run": ["compress", "--resume", "--out", "{out}"],
    "compress resume not json": ["compress", "--resume", "--out", "{run:not_json}"],
    "compress resume n text": ["compress", "--resume", "--quiet", "--out", "{run:bad_n}"],
    "compress resume seed negative": ["compress", "--resume", "--quiet", "--out", "{run:bad_seed}"],
    "compress resume tol null": ["compress", "--resume", "--quiet", "--out", "{run:nan_tol}"],
    # --- ensemble / demo / crosscheck ---
    "ensemble seeds zero": ["ensemble", "--n", "10", "--seeds", "0", "--out", "{out}/ens"],
    "ensemble workers zero": ["ensemble", "--n", "10", "--workers", "0", "--out", "{out}/ens"],
    "ensemble first seed negative": ["ensemble", "--n", "10", "--first-seed", "-1", "--out", "{out}/ens"],
    "ensemble no n": ["ensemble", "--out", "{out}/ens"],
    "ensemble out is a file": ["ensemble", "--n", "10", "--out", "{blocker}"],
    "ensemble scheduler unknown": ["ensemble", "--n", "10", "--scheduler", "carrier-pigeon", "--out", "{out}/ens"],
    "demo n zero": ["demo", "--n", "0", "--out", "{out}/demo"],
    "demo seed negative": ["demo", "--seed", "-1", "--out", "{out}/demo"],
    "demo out is a file": ["demo", "--out", "{blocker}"],
    "crosscheck n zero": ["crosscheck", "--n", "0"],
    "crosscheck seeds zero": ["crosscheck", "--seeds", "0"],
    "crosscheck mu inf": ["crosscheck", "--mu", "inf"],
    # --- plot / theory-check: run directories ---
    "plot cut mid row": ["plot", "{run:cut_mid_row}", "--out", "{out}/p.png"],
    "plot cut in last cell": ["plot", "{run:cut_in_last_cell}", "--out", "{out}/p.png"],
    "plot short row": ["plot", "{run:short_row}", "--out", "{out}/p.png"],
    "plot header cut": ["plot", "{run:header_only_cut}", "--out", "{out}/p.png"],
    "plot empty states": ["plot", "{run:empty_states}", "--out", "{out}/p.png"],
    "plot no states": ["plot", "{run:no_states}", "--out", "{out}/p.png"],
    "plot out is a directory": ["plot", "{run:cut_mid_row}", "--out", "{out}"],
    "theory-check cut mid row": ["theory-check", "{run:cut_mid_row}"],
    "theory-check cut in last cell": ["theory-check", "{run:cut_in_last_cell}"],
    "theory-check short row": ["theory-check", "{run:short_row}"],
    "theory-check not a run": ["theory-check", "{out}"],
    # --- bounds on counts, rates and scales (issue 25); BOUND_REASONS holds what each must say ---
    "compress log-steps 1e9": ["compress", "--n", "10", "--log-steps", "1000000000", "--quiet", "--out", "{out}/r"],
    "compress d-rho 1e-300": ["compress", "--n", "10", "--d-rho", "1e-300", "--quiet", "--out", "{out}/r"],
    "ensemble log-steps 1e9": ["ensemble", "--n", "10", "--log-steps", "1000000000", "--out", "{out}/e"],
    "ensemble seeds 1e9": ["ensemble", "--n", "10", "--seeds", "1000000000", "--out", "{out}/e"],
    "ensemble workers 1e5": ["ensemble", "--n", "10", "--workers", "100000", "--out", "{out}/e"],
    "relax max-steps 1e20": ["relax", "{good}", "--max-steps", "100000000000000000000", "--out", "{out}/o.npz"],
    "draw force-scale 1e-300": ["draw", "{good}", "--force-scale", "1e-300", "--out", "{out}/d.png"],
    "draw force-scale 1e300": ["draw", "{good}", "--force-scale", "1e300", "--out", "{out}/d.png"],
    "animate fps 1e300": ["animate", "{out}", "--fps", "1e300", "--out", "{out}/m.gif"],
    "animate fps 1e-300": ["animate", "{out}", "--fps", "1e-300", "--out", "{out}/m.gif"],
    "animate force-scale 1e-300": ["animate", "{out}", "--force-scale", "1e-300", "--out", "{out}/m.gif"],
    "measure float16 positions": ["measure", "{bad:float16_positions}"],
    "measure float32 radii": ["measure", "{bad:float32_radii}"],
    # --- the top level ---
    "no command": [],
    "unknown command": ["squash", "--n", "10"],
}

#: Cases that only the run-directory state machine (branch rundir) can make clean: failed starts that
#: leave run.json behind, and run descriptions or checkpoints whose damage the resume path meets as a
#: TypeError or KeyError. Strict: once rundir is merged they pass, and the lead removes the mark.
RUNDIR_CASES = {
    "compress from missing": ["compress", "--from", "{out}/missing.npz", "--quiet", "--out", "{out}/run"],
    "compress from corrupt": ["compress", "--from", "{bad:truncated}", "--quiet", "--out", "{out}/run"],
    "compress from centre outside": ["compress", "--from", "{bad:outside}", "--quiet", "--out", "{out}/run"],
    "compress resume unknown param": ["compress", "--resume", "--quiet", "--out", "{run:unknown_param}"],
    "compress resume params list": ["compress", "--resume", "--quiet", "--out", "{run:params_list}"],
    "compress resume checkpoint without rows": ["compress", "--resume", "--quiet",
                                                "--out", "{run:checkpoint_without_rows}"],
}


#: The memory the suite pretends the machine has, so that the size cases give the same answers on a
#: laptop and on a large CI node: N = 10^7 disks need 38 GiB at BYTES_PER_DISK and are refused.
FAKE_AVAILABLE = 16 * 2**30


@pytest.fixture(autouse=True)
def _fixed_memory_and_a_tripwire(monkeypatch):
    """Fixed available memory, and a tripwire on random placement: a size that slipped through would
    otherwise spend an hour placing disks, so reaching placement with a huge N fails at once instead."""
    import jamkit.packing
    import jamkit.scenarios

    monkeypatch.setattr(jamkit.packing, "available_memory_bytes", lambda: FAKE_AVAILABLE)
    place = jamkit.scenarios._place

    def guarded(radii, *args):
        assert len(radii) <= 10**5, f"N = {len(radii)} reached random placement instead of being refused"
        return place(radii, *args)

    monkeypatch.setattr(jamkit.scenarios, "_place", guarded)


@pytest.mark.parametrize("available, n_max", [(2**30, 2**30 // 4096), (FAKE_AVAILABLE, FAKE_AVAILABLE // 4096)])
def test_memory_limit_boundary(monkeypatch, available, n_max):
    """N refused exactly when N * 4 KiB exceeds the available memory, before any allocation."""
    import jamkit.packing

    monkeypatch.setattr(jamkit.packing, "available_memory_bytes", lambda: available)
    jamkit.packing.require_memory(n_max)
    with pytest.raises(jamkit.InputError, match=f"at most N = {n_max}"):
        jamkit.packing.require_memory(n_max + 1)
    with pytest.raises(jamkit.InputError, match="GiB"):
        RunParams(n=n_max + 1)


@pytest.mark.parametrize("argv", [
    ["init", "--n", "10", "--rho", "inf", "--out", "i.npz"],
    ["init", "--n", "10", "--mu", "nan", "--out", "i.npz"],
    ["relax", "p.npz", "--out", "r.npz", "--tol", "inf"],
    ["relax", "p.npz", "--out", "r.npz", "--squeeze", "inf"],
    ["compress", "--n", "10", "--rho-end", "inf", "--out", "run"],
    ["compress", "--n", "10", "--d-rho", "nan", "--out", "run"],
    ["crosscheck", "--mu", "inf"],
    ["demo", "--mu=-inf"],
])
def test_non_finite_numbers_are_refused_while_parsing(argv, capsys):
    """Before any work is done: parsing alone refuses them (no command function runs). The library
    refuses most of them too; this holds the command line to its own promise."""
    from jamkit.cli import build_parser

    with pytest.raises(SystemExit) as exc:
        build_parser().parse_args(argv)
    assert exc.value.code == 2 and "finite" in capsys.readouterr().err


@pytest.fixture(scope="module")
def inputs(tmp_path_factory):
    d = tmp_path_factory.mktemp("inputs")
    bad, runs = d / "bad", d / "runs"
    bad.mkdir()
    runs.mkdir()
    _bad_files(bad)
    _run_dirs(runs)
    jamkit.save_packing(_good_packing(), d / "good.npz")
    return d


def _tree(d) -> dict:
    """Every path under ``d`` with its size and modification time: a snapshot to compare."""
    return {str(p.relative_to(d)): (p.is_dir(), p.stat().st_size, p.stat().st_mtime_ns) for p in d.rglob("*")}


def _expand(argv, inputs, out) -> list[str]:
    def one(arg: str) -> str:
        if arg.startswith("{bad:"):
            name = arg[5:-1]
            return str(inputs / "bad" / (name if "." in name else name + ".npz"))
        if arg.startswith("{run:"):
            return str(inputs / "runs" / arg[5:-1])
        return arg.format(good=inputs / "good.npz", out=out, blocker=out / "blocker")
    return [one(a) for a in argv]


def _call(argv) -> int:
    try:
        return main(argv)
    except SystemExit as exc:  # argparse's errors leave through SystemExit
        return exc.code


def _check_refused(argv, inputs, tmp_path, capsys) -> None:
    out = tmp_path / "out"
    out.mkdir()
    (out / "blocker").write_text("a file standing where a directory is wanted\n")
    before, inputs_before = _tree(out), _tree(inputs)
    code = _call(_expand(argv, inputs, out))
    captured = capsys.readouterr()
    err = captured.err.strip().splitlines()
    assert code == 2, (code, captured.err)
    assert len(err) == 1, f"stderr must be one line, got {len(err)}:\n{captured.err}"
    assert err[0].startswith("jamkit: error: ") and "Traceback" not in captured.err
    assert _tree(out) == before, "a refused command must leave nothing behind in its output location"
    assert _tree(inputs) == inputs_before, "a refused command must not touch its inputs"


@pytest.mark.parametrize("argv", CASES.values(), ids=CASES.keys())
def test_bad_input_is_refused_in_one_line(argv, inputs, tmp_path, capsys):
    _check_refused(argv, inputs, tmp_path, capsys)


#: The reason each bound states (issue 25: a bound without its reason is a riddle).
BOUND_REASONS = {
    "compress log-steps 1e9": "more than the 100000 a run may hold (each is a relaxation",
    "compress d-rho 1e-300": "use d_rho >= 5e-06",
    "ensemble log-steps 1e9": "use at most 16449 per decade",
    "ensemble seeds 1e9": "each seed is a run directory of its own",
    "ensemble workers 1e5": "at most 61 worker processes on Windows",
    "relax max-steps 1e20": "count steps in 64-bit integers",
    "draw force-scale 1e-300": "round-off of float64 positions",
    "draw force-scale 1e300": "every line is thinner than 1e-4 d_S",
    "animate fps 1e300": "whole hundredths of a second",
    "animate fps 1e-300": "at most 655.35 s",
    "animate force-scale 1e-300": "must lie in [1e-12, 1000]",
    "measure float16 positions": "positions are float16 numbers, which carry only 11 significant bits",
    "measure float32 radii": "radii are float32 numbers, which carry only 24 significant bits",
}


@pytest.mark.parametrize("case", BOUND_REASONS)
def test_bounds_say_why(case, inputs, tmp_path, capsys):
    # Defect: --log-steps 1e9 was a MemoryError traceback, --fps 1e300 a GIF with delays 0, float16 read silently.
    out = tmp_path / "out"
    out.mkdir()
    assert _call(_expand(CASES[case], inputs, out)) == 2
    assert BOUND_REASONS[case] in capsys.readouterr().err


@pytest.mark.parametrize("argv", RUNDIR_CASES.values(), ids=RUNDIR_CASES.keys())
def test_bad_input_needing_the_run_directory(argv, inputs, tmp_path, capsys):
    _check_refused(argv, inputs, tmp_path, capsys)


def test_the_suite_is_large_enough():
    assert len(CASES) + len(RUNDIR_CASES) >= 60
    assert len({tuple(v) for v in CASES.values()} | {tuple(v) for v in RUNDIR_CASES.values()}) == \
        len(CASES) + len(RUNDIR_CASES), "cases must be distinct"


@pytest.mark.parametrize("argv", [
    ["init", "--n", "10", "--seed", "-1", "--out", "{out}/i.npz"],   # argparse's path
    ["measure", "{bad:one_point}"],                                   # the library's path
])
def test_real_process_exit_status(argv, inputs, tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    r = subprocess.run([sys.executable, "-m", "jamkit", *_expand(argv, inputs, out)], capture_output=True,
                       text=True, timeout=120)
    assert r.returncode == 2, r.stderr
    assert len(r.stderr.strip().splitlines()) == 1 and "Traceback" not in r.stderr
    assert r.stdout == "" and not any(out.iterdir())


def test_an_internal_bug_keeps_its_traceback(monkeypatch):
    """main() turns user errors and OSError into one line, but a genuine bug must still surface."""
    import jamkit.cli as cli

    def broken(a):
        raise ZeroDivisionError("a planted bug")

    monkeypatch.setattr(cli, "cmd_measure", broken)
    with pytest.raises(ZeroDivisionError):
        main(["measure", "anything.npz"])


def test_oserror_is_one_line(monkeypatch, capsys):
    import jamkit.cli as cli

    def full_disk(a):
        raise OSError(28, "No space left on device", "/somewhere/state.npz")

    monkeypatch.setattr(cli, "cmd_measure", full_disk)
    assert main(["measure", "anything.npz"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["jamkit: error: cannot access '/somewhere/state.npz': No space left on device."]


def test_a_failed_atomic_write_leaves_nothing_behind(tmp_path):
    """The writer's own clean-up, behind the CLI's early checks: directories it created and its temporary
    file go when the final rename fails (here: a name too long, met only at the rename)."""
    from jamkit.io import atomic_write_bytes

    target = tmp_path / "new" / "deeper" / (LONG_NAME + ".npz")
    with pytest.raises(jamkit.InputError, match="cannot write"):
        atomic_write_bytes(target, b"data")
    assert list(tmp_path.iterdir()) == []
