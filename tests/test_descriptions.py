"""Descriptions of the code that are true: the package docstring's layers are the ones
tests/test_imports.py holds; no comment or docstring cites a file outside the repository; the defaults
live in jamkit/constants.py and the command line, RunParams and compress take them from there; no
placeholder metadata in pyproject.toml and CITATION.cff."""

from __future__ import annotations

import ast
import inspect
import re
from pathlib import Path

import pytest
import yaml
from test_imports import LAYERS

import jamkit
from jamkit import constants as C
from jamkit.cli import build_parser, main
from jamkit.protocols import compress, find_jamming_point, refine_jamming
from jamkit.runs import RunParams

ROOT = Path(__file__).resolve().parents[1]


def _docstring_layers() -> dict[str, set[str]]:
    """The bullets '* **layer** -- ``module`` ...' of jamkit's docstring: layer -> the modules it names."""
    modules = {p.stem if p.suffix else p.name for p in (ROOT / "jamkit").iterdir()
               if p.suffix == ".py" or (p.is_dir() and (p / "__init__.py").exists())}
    out = {}
    for m in re.finditer(r"^\* \*\*(?P<layer>[^*]+)\*\* -- (?P<body>.*?)(?=^\* \*\*|^\S|\Z)", jamkit.__doc__,
                         re.M | re.S):
        named = set(re.findall(r"``(\w+)``", m["body"]))
        out[m["layer"]] = {n for n in named if n in modules}
    return out


def test_the_package_docstring_names_the_layers_the_import_test_holds():
    """help(jamkit) once put scenes below the solvers and protocols, which scenarios imports."""
    doc = _docstring_layers()
    assert list(doc) == list(LAYERS), "the layers of jamkit's docstring are not tests/test_imports.py's, in order"
    for layer, mods in LAYERS.items():
        tops = {m.split(".")[0] for m in mods} - {"_version"}
        assert doc[layer] == tops, (layer, sorted(doc[layer] ^ tops))
    assert "imports only from its own layer and the layers listed before it" in " ".join(jamkit.__doc__.split())


_OUTSIDE = ("../" + "shared", "/work/" + "shared", "PERFORMANCE" + "-NOTES")


@pytest.mark.parametrize("where", ["jamkit", "tutorials", "README.md", "CITATION.cff", "pyproject.toml"])
def test_nothing_cites_a_file_outside_the_repository(where):
    path = ROOT / where
    files = sorted(path.rglob("*.py")) + sorted(path.rglob("*.md")) if path.is_dir() else [path]
    bad = [f"{f.relative_to(ROOT)}:{i}" for f in files
           for i, line in enumerate(f.read_text(encoding="utf-8").splitlines(), 1) if any(s in line for s in _OUTSIDE)]
    assert not bad, f"cites a file that is not in the repository: {', '.join(bad)}"


# --- one source of defaults -----------------------------------------------------------------------

def _literal_defaults(node: ast.AST) -> list[str]:
    """Numeric literal defaults other than 0 and 1 (identities: no friction, the unit K_n, every state)."""
    values = []
    if isinstance(node, ast.ClassDef):
        values = [(s.target.id, s.value) for s in node.body if isinstance(s, ast.AnnAssign) and s.value is not None]
    elif isinstance(node, ast.FunctionDef):
        a = node.args
        pos = a.posonlyargs + a.args
        values = list(zip([x.arg for x in pos[len(pos) - len(a.defaults):]], a.defaults))
        values += [(x.arg, d) for x, d in zip(a.kwonlyargs, a.kw_defaults) if d is not None]
    return [name for name, v in values if isinstance(v, ast.Constant) and type(v.value) in (int, float)
            and v.value not in (0, 1)]


def _definition(module: str, name: str) -> ast.AST:
    tree = ast.parse((ROOT / "jamkit" / f"{module}.py").read_text(encoding="utf-8"))
    return next(n for n in ast.walk(tree) if isinstance(n, (ast.ClassDef, ast.FunctionDef)) and n.name == name)


@pytest.mark.parametrize("module, name", [("runs/params", "RunParams"), ("protocols/kinds", "compress"),
                                          ("protocols/jamming", "refine_jamming")])
def test_no_literal_default_outside_constants(module, name):
    bad = _literal_defaults(_definition(module, name))
    assert not bad, f"{module}.{name} has literal defaults {bad}: move them to jamkit/constants.py"


def test_run_params_and_compress_take_their_defaults_from_constants():
    p = RunParams()
    assert (p.n, p.rho_start, p.rho_end, p.d_rho, p.jamming_precision) == (
        C.RUN_N, C.RUN_RHO_START, C.RUN_RHO_END, C.D_RHO, C.JAMMING_PRECISION)
    sig = inspect.signature(compress).parameters
    assert (sig["d_rho"].default, sig["protocol"].default, sig["method"].default) == (
        C.D_RHO, C.DEFAULT_PROTOCOL, C.DEFAULT_METHOD)
    for f in (refine_jamming, find_jamming_point):
        assert inspect.signature(f).parameters["precision"].default == C.JAMMING_PRECISION


def test_jamkit_demo_takes_its_defaults_from_constants(monkeypatch, tmp_path):
    seen = {}

    def fake_run(out, par, **kwargs):
        seen["par"] = par
        raise KeyboardInterrupt  # stop before any work: only the parameters matter here

    import jamkit.runs

    monkeypatch.setattr(jamkit.runs, "run_compression", fake_run)
    args = build_parser().parse_args(["demo", "--out", str(tmp_path / "d")])
    assert (args.n, args.seed) == (C.DEMO_N, C.DEMO_SEED)
    with pytest.raises(KeyboardInterrupt):
        args.func(args)
    par = seen["par"]
    assert (par.n, par.seed, par.rho_start, par.rho_end, par.d_rho) == (
        C.DEMO_N, C.DEMO_SEED, C.DEMO_RHO_START, C.DEMO_RHO_END, C.DEMO_D_RHO)
    assert main  # the command line's entry point is the parser's


# --- metadata -------------------------------------------------------------------------------------

TITLE = "Aspects of bulk properties of amorphous jammed disks under isotropic compression"


def test_no_placeholder_metadata():
    text = (ROOT / "pyproject.toml").read_text(encoding="utf-8")
    assert "github.com/jamkit/jamkit" not in text and "example.com" not in text
    cff = yaml.safe_load((ROOT / "CITATION.cff").read_text(encoding="utf-8"))
    assert TITLE in " ".join(cff["message"].split())  # what is known of the paper: its title
    for ref in cff.get("references", []):  # a reference entry needs real authors; none are known
        for a in ref.get("authors", []):
            assert "not given" not in a.get("name", "") and "authors of the paper" not in a.get("name", "")
    assert "doi" not in cff and all("doi" not in r for r in cff.get("references", []))
