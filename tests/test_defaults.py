"""One source per default and per choice list (issue 10, item 3), and one run-directory class for resume.

The command line's ``choices=`` must be the registries the library validates against (not copies), its
defaults the library's (constants, RunParams, the signature of the function the command calls), and
every function parameter with a conventional name (tol, method, protocol, boundary, size_ratio,
big_fraction) must default to its constant. Each test names the duplicate it would have caught.
"""

from __future__ import annotations

import argparse
import importlib
import inspect
import pkgutil
from dataclasses import asdict, fields
from pathlib import Path

import pytest

import jamkit
from jamkit import constants as C
from jamkit.boundary import BOUNDARIES
from jamkit.cli import build_parser, main
from jamkit.errors import InputError, RunDirectoryError
from jamkit.io import EXPORT_FORMATS, READ_FORMATS
from jamkit.io.xyz import POS_COLUMNS
from jamkit.kernels import KERNELS, get_kernel
from jamkit.law import LinearContact
from jamkit.protocols import PROTOCOLS
from jamkit.relax import METHODS, relax
from jamkit.report import format_number
from jamkit.runs import RunDirectory, RunParams
from jamkit.scenarios import random_loose_packing, random_overlapping_packing

ROOT = Path(__file__).resolve().parents[1]


def _commands() -> dict[str, argparse.ArgumentParser]:
    ap = build_parser()
    sub = next(a for a in ap._actions if isinstance(a, argparse._SubParsersAction))
    return dict(sub.choices)


COMMANDS = _commands()

#: Option dest -> the registry its choices must be (the same object the validators read).
REGISTRIES = {"boundary": tuple(BOUNDARIES), "method": METHODS, "kernel": KERNELS, "protocol": PROTOCOLS,
              "format": READ_FORMATS, "input_format": READ_FORMATS}
#: Choice lists with no library registry yet, each with its reason.
#: Options whose choices come from a registry other than the one their dest names.
UNREGISTERED = {
    ("export", "format"): EXPORT_FORMATS,  # jamkit.io's writers, not its readers (READ_FORMATS)
    ("export", "pos_columns"): POS_COLUMNS,  # the XYZ writer's own table of pos widths
}


def _options():
    for name, parser in COMMANDS.items():
        for action in parser._actions:
            if action.option_strings and not isinstance(action, argparse._HelpAction):
                yield name, parser, action


def test_every_choices_list_is_a_registry():
    """Defect caught: ``--boundary choices=["circle", "periodic"]`` typed out in the CLI, or a registry
    option (--method, --kernel, ...) left without choices (refused only after the work began)."""
    seen = set()
    for name, _, action in _options():
        if (name, action.dest) in UNREGISTERED:
            assert tuple(action.choices) == UNREGISTERED[name, action.dest]
            continue
        if action.dest in REGISTRIES:
            assert action.choices is not None, f"{name} --{action.dest} has no choices"
            assert tuple(action.choices) == tuple(REGISTRIES[action.dest]), (name, action.dest)
            seen.add(action.dest)
        else:
            assert action.choices is None, f"{name} --{action.dest}: choices {action.choices} from no registry"
    assert seen == set(REGISTRIES)


@pytest.mark.parametrize("module,name,dest", [
    ("jamkit.relax", "METHODS", "method"), ("jamkit.kernels", "KERNELS", "kernel"),
    ("jamkit.protocols", "PROTOCOLS", "protocol"), ("jamkit.io", "READ_FORMATS", "format"),
    ("jamkit.boundary", "BOUNDARIES", "boundary"),
])
def test_choices_follow_the_registry(monkeypatch, module, name, dest):
    """A name added to a registry appears in every matching option of a freshly built parser. Defect
    caught: a choices list copied from the registry (equal today, stale after the next addition)."""
    mod = importlib.import_module(module)
    registry = getattr(mod, name)
    extra = (*(registry() if callable(registry) else registry), "zz-new")
    monkeypatch.setattr(mod, name, (lambda: extra) if callable(registry) else extra)
    options = [(cmd, a) for cmd, parser in _commands().items() for a in parser._actions
               if a.dest == dest and (cmd, dest) not in UNREGISTERED]
    assert options
    for cmd, action in options:
        assert "zz-new" in action.choices, f"{cmd} --{dest} does not read {module}.{name}"


def test_registries_are_what_the_validators_accept():
    """Each registered name works, and a name outside the registry is refused by the library's own
    validator: the registry is the validator's list, not a description of it."""
    p = random_loose_packing(6, 0.3, seed=1)
    for name in KERNELS:
        assert get_kernel(name).NAME == name
    for name in METHODS:
        relax(p, method=name, kernel="numpy", max_steps=50, on_limit="flag")
    for name in tuple(BOUNDARIES):
        assert random_loose_packing(6, 0.3, boundary=name, seed=1).boundary.kind == name
    for field, names in (("boundary", tuple(BOUNDARIES)), ("method", METHODS), ("protocol", PROTOCOLS),
                         ("kernel", KERNELS)):
        for value in names:
            RunParams(**{field: value})
        with pytest.raises(InputError, match=f"{field} must be one of"):
            RunParams(**{field: "no-such-name"})
    with pytest.raises(InputError, match="boundary must be one of 'circle', 'periodic'"):
        random_loose_packing(6, 0.3, boundary="square")
    with pytest.raises(InputError, match="unknown kernel"):
        jamkit.Space(kernel="cuda")


@pytest.mark.parametrize("name", ["compress", "ensemble"])
def test_run_options_leave_the_defaults_to_run_params(name):
    """compress and ensemble pass only the options a user typed, so RunParams decides every default.
    Defect caught: ``--tol default=1e-6`` on compress (a second copy of RunParams.tol)."""
    params = {f.name: f.default for f in fields(RunParams)}
    checked = 0
    for _, _, action in (o for o in _options() if o[0] == name):
        if action.dest in params and action.dest != "seed":
            assert action.default in (None, False), (name, action.dest, action.default)
            checked += 1
    assert checked >= 14
    # ... and the parsed options build exactly RunParams' defaults.
    from jamkit.cli import _params_from_args

    args = COMMANDS[name].parse_args(["--n", "12", "--out", "x"])
    assert RunParams(**_params_from_args(args)) == RunParams(n=12)


def _defaults(command: str) -> dict:
    return {a.dest: a.default for a in COMMANDS[command]._actions if a.option_strings}


def _signature_default(func, name: str):
    return inspect.signature(func).parameters[name].default


def test_command_defaults_are_the_library_defaults():
    """Defect caught: init's --rho 0.4 beside scene's 0.3; relax's --tol or --method typed out; a command's
    literal default drifting from the function it calls."""
    from jamkit.animate import animate_run
    from jamkit.crosscheck import run_crosscheck
    from jamkit.ensemble import run_ensemble
    from jamkit.plot import draw_packing

    law = LinearContact()
    init = _defaults("init")
    assert init["rho"] == C.LOOSE_RHO == _signature_default(random_loose_packing, "rho_v")
    assert (init["boundary"], init["mu"], init["kn"]) == (C.DEFAULT_BOUNDARY, law.mu, law.kn)
    assert init["seed"] == _signature_default(random_loose_packing, "seed")
    rel = _defaults("relax")
    for key in ("tol", "method", "max_steps"):
        assert rel[key] == _signature_default(relax, key), key
    assert (rel["tol"], rel["method"]) == (C.DEFAULT_TOL, C.DEFAULT_METHOD)
    assert _defaults("ensemble")["workers"] == _signature_default(run_ensemble, "workers")
    assert _defaults("demo")["mu"] == RunParams().mu  # demo builds RunParams from its options
    anim = _defaults("animate")
    for key in ("fps", "every", "color", "force_scale"):
        assert anim[key] == _signature_default(animate_run, key), key
    draw = _defaults("draw")
    for key in ("color", "force_scale"):
        assert draw[key] == _signature_default(draw_packing, key), key
    cc = _defaults("crosscheck")
    for key in ("n", "seeds", "mu"):
        assert cc[key] == _signature_default(run_crosscheck, key), key


def test_run_params_read_the_constants():
    par = RunParams()
    assert (par.tol, par.method, par.protocol, par.boundary, par.d_rho) == (
        C.DEFAULT_TOL, C.DEFAULT_METHOD, C.DEFAULT_PROTOCOL, C.DEFAULT_BOUNDARY, C.D_RHO)
    assert (par.size_ratio, par.big_fraction) == (C.SIZE_RATIO, C.BIG_FRACTION)
    assert C.DEFAULT_METHOD in METHODS and C.DEFAULT_PROTOCOL in PROTOCOLS
    assert C.DEFAULT_BOUNDARY in tuple(BOUNDARIES)


#: Parameters that share a conventional name but mean something else, with the reason.
OTHER_MEANING = {
    "jamkit.backends.pymunk.ring.segments_for:tol",  # a geometric tolerance of the wall polygon, d_S
    "jamkit.space.Space.__init__:boundary",  # a Boundary object (None: from the packing), not a name
}
CONVENTIONAL = {"tol": C.DEFAULT_TOL, "method": C.DEFAULT_METHOD, "protocol": C.DEFAULT_PROTOCOL,
                "boundary": C.DEFAULT_BOUNDARY, "size_ratio": C.SIZE_RATIO, "big_fraction": C.BIG_FRACTION}


def _functions():
    for info in pkgutil.walk_packages(jamkit.__path__, "jamkit."):
        if info.name.endswith("__main__"):
            continue
        mod = importlib.import_module(info.name)
        for name, obj in vars(mod).items():
            if getattr(obj, "__module__", None) != mod.__name__:
                continue
            if inspect.isfunction(obj):
                yield f"{mod.__name__}.{name}", obj
            elif inspect.isclass(obj):
                for k, v in vars(obj).items():
                    if inspect.isfunction(v):
                        yield f"{mod.__name__}.{name}.{k}", v


def test_every_conventional_parameter_defaults_to_its_constant():
    """Defect caught: ``tol: float = 1e-6`` in scenarios.dense, ``rho_v=0.3``-style literals for a
    default the constants hold; a new function typing ``method="fire"``."""
    checked = 0
    for qualname, func in _functions():
        for p in inspect.signature(func).parameters.values():
            if p.name in CONVENTIONAL and p.default is not inspect.Parameter.empty:
                if f"{qualname}:{p.name}" in OTHER_MEANING:
                    continue
                assert p.default == CONVENTIONAL[p.name], f"{qualname}({p.name}={p.default!r})"
                checked += 1
    assert checked >= 20
    for builder in (random_loose_packing, jamkit.scenarios.loose):
        assert _signature_default(builder, "rho_v") == C.LOOSE_RHO
    for builder in (random_overlapping_packing, jamkit.scenarios.overlapping):
        assert _signature_default(builder, "rho_v") == C.OVERLAP_RHO
    assert _signature_default(jamkit.Space.compress_to, "d_rho") == C.D_RHO


def test_wrappers_keep_the_defaults_of_what_they_wrap():
    """Space.relax and Space.compress_to pass their options on to jamkit.relax and protocols.compress:
    a parameter both have must default alike. Defect caught: ``max_steps=200_000`` in Space.relax
    drifting from relax's own limit."""
    from jamkit.protocols import compress

    for wrapper, wrapped in ((jamkit.Space.relax, relax), (jamkit.Space.compress_to, compress),
                             (jamkit.scenarios.loose, random_loose_packing),
                             (jamkit.scenarios.overlapping, random_overlapping_packing)):
        outer = inspect.signature(wrapper).parameters
        inner = inspect.signature(wrapped).parameters
        shared = [k for k in outer if k in inner and outer[k].default is not inspect.Parameter.empty
                  and inner[k].default is not inspect.Parameter.empty]
        assert len(shared) >= 2, wrapper
        for k in shared:
            assert outer[k].default == inner[k].default, f"{wrapper.__qualname__}({k}) vs {wrapped.__qualname__}"


def test_version_has_one_source():
    """pyproject reads jamkit/_version.py; the package face and the files jamkit writes carry it."""
    from jamkit import _version

    tomllib = pytest.importorskip("tomllib")  # Python >= 3.11
    meta = tomllib.loads((ROOT / "pyproject.toml").read_text())
    assert "version" not in meta["project"] and "version" in meta["project"]["dynamic"]
    assert meta["tool"]["setuptools"]["dynamic"]["version"] == {"attr": "jamkit._version.__version__"}
    assert jamkit.__version__ is _version.__version__


# --- resume: one place decides whether a run may continue with the options given --------------------

def _created_run(tmp_path, **kw) -> Path:
    d = tmp_path / "run"
    with RunDirectory.create(d, RunParams(n=10, **kw)):
        pass
    return d


def test_check_resume_accepts_the_runs_own_parameters_and_names_every_clash(tmp_path, monkeypatch):
    start = tmp_path / "start.npz"
    jamkit.save_packing(random_loose_packing(10, 0.3, seed=1), start)
    d = _created_run(tmp_path, seed=3, tol=1e-7, from_packing=str(start.resolve()))
    with RunDirectory.open(d) as rd:
        rd.check_resume(asdict(rd.params))
        rd.check_resume({"seed": 3, "tol": 1e-7})
        monkeypatch.chdir(tmp_path)
        rd.check_resume({"from_packing": "start.npz"})  # a relative path names the same file
        with pytest.raises(RunDirectoryError, match=r"different parameters \(seed, mu\)"):
            rd.check_resume({"seed": 4, "tol": 1e-7, "mu": 0.5})
        with pytest.raises(RunDirectoryError, match=r"different parameters \(from_packing\)"):
            rd.check_resume({"from_packing": "other.npz"})
        with pytest.raises(RunDirectoryError, match=r"different parameters \(no_such_field\)"):
            rd.check_resume({"no_such_field": 1})


def test_cli_resume_with_a_different_option_is_refused_and_changes_nothing(tmp_path, capsys):
    """Defect caught: the CLI's --resume ignoring the options typed with it (or checking a copy of the
    rule that forgot a field)."""
    d = _created_run(tmp_path, seed=3)
    before = {p.name: p.read_bytes() for p in d.iterdir()}
    assert main(["compress", "--resume", "--quiet", "--seed", "4", "--tol", "1e-6", "--out", str(d)]) == 2
    err = capsys.readouterr().err
    assert "different parameters (seed)" in err and len(err.strip().splitlines()) == 1
    assert {p.name: p.read_bytes() for p in d.iterdir()} == before


# --- report: one table formatter, compatible with the cross-check's layout --------------------------

def test_format_number_keeps_what_a_reader_needs():
    assert format_number(float("nan")) == "nan" and format_number(float("-inf")) == "-inf"
    assert format_number(None) == "-" and format_number(None, none="") == ""
    assert format_number(1 / 3, digits=3) == "0.333" and format_number(12345678) == "12345678"
    assert format_number(True) == "True"  # not 1


def test_crosscheck_table_keeps_its_layout_on_the_shared_formatter():
    """jamkit.crosscheck.format_table is the generic table (align='left') over report.format_compact
    cells; its text, written out here by hand from the layout it had before the switch, is unchanged:
    left-aligned columns two blanks apart, trailing blanks stripped, '-' for a row reported but not
    compared, the summary line counting compared rows only."""
    from jamkit import crosscheck

    rows = [dict(check="demo", jamkit=1.0, pymunk=1.0, tolerance=0.1, passed=True, note=""),
            dict(check="a longer check", jamkit=2.5e-7, pymunk=None, tolerance=None, passed=None, note="why")]
    assert crosscheck.format_table(rows) == (
        "check           jamkit    pymunk  tolerance  passed  note\n"
        "--------------  --------  ------  ---------  ------  ----\n"
        "demo            1         1       0.1        yes\n"
        "a longer check  2.50e-07  -       -          -       why\n"
        "\n"
        "1 of 1 checks passed (1 rows reported, not compared)")
