"""No import circle among jamkit's modules (issue 10: lbfgs.py used to import relax.py, which imported it back).

The static check reads every ``import`` in jamkit/ with :mod:`ast` -- at module level and inside
functions, where a deferred import only hides a circle until the function runs, and the literal
``importlib.import_module("jamkit....")`` calls -- and looks for a strongly connected component of
the graph of modules. Imports under ``if TYPE_CHECKING:`` are for annotations only and are skipped.
``from . import x`` is an edge to the submodule x when there is one, else to the package's face.
The runtime check imports every module in a fresh interpreter, in sorted and in reverse order.
"""

from __future__ import annotations

import ast
import functools
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PACKAGE = ROOT / "jamkit"

#: Known circles, each broken here by one named edge (importer, imported) that another slice of issue 10
#: removes; the test also fails once an edge below no longer exists, so that the list only shrinks.
#: Empty since issue 10: the last two (the kernels reading their params layout from their package face)
#: went with jamkit/kernels/layout.py.
KNOWN_EDGES: dict[tuple[str, str], str] = {}


def module_files(package: Path = PACKAGE) -> dict[str, tuple[Path, bool]]:
    """Dotted module name -> (file, is a package face) for every .py file under ``package``."""
    out = {}
    for f in sorted(package.rglob("*.py")):
        parts = list(f.relative_to(package.parent).with_suffix("").parts)
        face = parts[-1] == "__init__"
        out[".".join(parts[:-1] if face else parts)] = (f, face)
    return out


@functools.lru_cache(maxsize=None)
def _parse(path: Path) -> ast.Module:
    return ast.parse(path.read_text(), str(path))


def _runtime_nodes(tree: ast.AST):
    """Every node of ``tree`` except those under ``if TYPE_CHECKING:``."""
    stack = [tree]
    while stack:
        node = stack.pop()
        yield node
        for child in ast.iter_child_nodes(node):
            test = child.test if isinstance(child, ast.If) else None
            if isinstance(test, ast.Name) and test.id == "TYPE_CHECKING":
                stack.extend(child.orelse)
                continue
            stack.append(child)


def import_edges(modules: dict[str, tuple[Path, bool]]) -> dict[str, set[str]]:
    """Module -> the jamkit modules it imports (anywhere in its file)."""
    graph = {}
    for name, (path, face) in modules.items():
        package = name if face else name.rpartition(".")[0]
        targets = set()
        for node in _runtime_nodes(_parse(path)):
            if isinstance(node, ast.ImportFrom):
                base = package.split(".")[: len(package.split(".")) - max(node.level - 1, 0)] if node.level else []
                mod = ".".join(base + ([node.module] if node.module else []))
                for alias in node.names:
                    sub = f"{mod}.{alias.name}"
                    targets.add(sub if sub in modules else mod)
            elif isinstance(node, ast.Import):
                targets.update(alias.name for alias in node.names)
            elif (isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute)
                  and node.func.attr == "import_module" and node.args
                  and isinstance(node.args[0], ast.Constant) and isinstance(node.args[0].value, str)):
                targets.add(node.args[0].value)
        graph[name] = {t for t in targets if t in modules and t != name}
    return graph


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan's algorithm, iterative)."""
    index, low, on_stack, stack, found = {}, {}, set(), [], []
    for root in sorted(graph):
        if root in index:
            continue
        work = [(root, iter(sorted(graph[root])))]
        index[root] = low[root] = len(index)
        stack.append(root)
        on_stack.add(root)
        while work:
            v, children = work[-1]
            w = next(children, None)
            if w is not None:
                if w not in index:
                    index[w] = low[w] = len(index)
                    stack.append(w)
                    on_stack.add(w)
                    work.append((w, iter(sorted(graph[w]))))
                elif w in on_stack:
                    low[v] = min(low[v], index[w])
                continue
            work.pop()
            if work:
                low[work[-1][0]] = min(low[work[-1][0]], low[v])
            if low[v] == index[v]:
                comp = []
                while True:
                    w = stack.pop()
                    on_stack.discard(w)
                    comp.append(w)
                    if w == v:
                        break
                if len(comp) > 1:
                    found.append(sorted(comp))
    return found


def _describe(graph, comp) -> str:
    edges = [f"{a} -> {b}" for a in comp for b in sorted(graph[a]) if b in comp]
    return "circle among " + ", ".join(comp) + ": " + "; ".join(edges)


def test_the_cycle_finder_finds_a_planted_circle_and_nothing_in_a_tree():
    """The finder itself: a three-module circle is found, a diamond (shared dependency) is not."""
    assert cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    assert cycles({"a": {"b", "c"}, "b": {"d"}, "c": {"d"}, "d": set()}) == []


def test_no_import_circle_among_jamkit_modules():
    graph = import_edges(module_files())
    for a, b in KNOWN_EDGES:
        assert b in graph.get(a, ()), f"the known edge {a} -> {b} is gone: remove it from KNOWN_EDGES"
        graph[a].discard(b)
    found = cycles(graph)
    assert not found, "; ".join(_describe(graph, c) for c in found)


def test_no_module_imports_a_private_name_of_another():
    """Issue 10: lbfgs imported relax's private _converged and _residual. Private names stay home."""
    bad = []
    for name, (path, _) in module_files().items():
        for node in ast.walk(_parse(path)):
            if isinstance(node, ast.ImportFrom) and (node.level or (node.module or "").startswith("jamkit")):
                if node.level == 1 and node.module is None:
                    continue  # `from . import _shim`: a package's private submodule is its own to import
                bad += [f"{name}: {alias.name}" for alias in node.names
                        if alias.name.startswith("_") and not alias.name.startswith("__")]
    assert not bad, "private names imported across modules: " + ", ".join(bad)


@pytest.mark.slow  # two interpreters importing numba, scipy and matplotlib: 3-11 s on the shared machine
def test_every_module_imports_in_a_fresh_interpreter_in_either_order():
    """A circle that only bites in some import order fails here (the package face always loads first, so
    this catches less than the static check above; it also proves that every module imports at all)."""
    names = sorted(n for n in module_files() if not n.endswith("__main__"))
    env = dict(os.environ, PYTHONPATH=str(ROOT), MPLBACKEND="Agg")
    code = "import importlib, sys\nfor n in sys.argv[1:]:\n    importlib.import_module(n)\n"
    procs = [subprocess.Popen([sys.executable, "-c", code, *order], env=env, stderr=subprocess.PIPE, text=True)
             for order in (names, names[::-1])]
    for proc in procs:
        _, err = proc.communicate(timeout=120)
        assert proc.returncode == 0, err[-2000:]


#: The README's layers (section "Layout"), in dependency order. A module may import from its own layer
#: and the layers before it; ALLOWED_UPWARD lists the one deferred exception the README names.
LAYERS = {
    "engine": ["constants", "_version", "errors", "boundaries", "boundaries.base", "boundaries.circle",
               "boundaries.periodic", "boundaries.segments", "boundary", "law", "packing", "kernels", "kernels.layout",
               "kernels.numpy_ref", "kernels.numba_fast", "kernels.stopping", "neighbors", "cells", "system",
               "stability"],
    "measures": ["measure", "formulas"],
    "solvers": ["relax", "relax.criterion", "relax.steplimit", "relax.fire", "relax.damped", "relax.lbfgs",
                "relax.outcome", "relax.methods", "relax.floor", "newton", "dynamics"],
    "protocols and scenes": ["predict", "protocols", "scenarios"],
    "teaching facade": ["space", "membership", "collisions", "bodies", "vec2d", "events", "soft", "soft.rule",
                        "soft.kernel", "soft.reference", "soft.engine", "soft.plane", "soft.stepping", "debug_draw",
                        "matplotlib_util", "pygame_util"],
    "I/O and runs": ["io", "runs", "ensemble", "report"],
    "analysis": ["plot", "live", "animate", "view", "lab", "theory_check", "reproduce", "backends", "backends.pymunk",
                 "backends.pymunk.ring", "backends.pymunk.scene", "backends.pymunk.analytics",
                 "backends.pymunk.protocols", "backends.pymunk._chipmunk", "crosscheck", "crosscheck.reference",
                 "crosscheck.tolerances"],
    "command line": ["cli", "__main__"],
}
ALLOWED_UPWARD = {("jamkit.space", "jamkit.plot")}  # Space.debug_draw, imported when called


def test_the_readme_layers_hold():
    """Every module is in one README layer and imports only from its own layer or earlier ones. Defect
    caught: a measurement importing a solver, an engine module importing the run machinery."""
    rank = {f"jamkit.{m}": k for k, mods in enumerate(LAYERS.values()) for m in mods}
    modules = module_files()
    assert set(modules) - {"jamkit"} == set(rank), "a module the README's layout does not place (or a stale one)"
    graph = import_edges(modules)
    bad = [f"{a} -> {b}" for a, targets in graph.items() if a in rank for b in targets
           if b in rank and rank[b] > rank[a] and (a, b) not in ALLOWED_UPWARD]
    assert not bad, "imports against the layering: " + ", ".join(sorted(bad))
