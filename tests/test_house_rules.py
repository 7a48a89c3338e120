"""Issue 22's house rules, for the whole package: a house that reads in an hour.

* no hand-written module over 600 lines (``formulas.py`` is generated; ``kernels/numba_fast.py`` holds
  the compiled kernels *and* the compiled FIRE segment that calls them, because numba's on-disk cache is
  invalidated per file: a compiled caller in another file would keep running a stale copy of a kernel
  that changed);
* no function over 100 lines outside the compiled kernels (``kernels/numba_fast.py``, ``soft/kernel.py``:
  a numba loop is one function so that it compiles to one loop);
* a docstring on every public module-level function and class and on every public method and property
  of a public class (inherited docstrings count: a boundary's ``area`` is documented on ``Boundary``).

Defect caught: a module grown past the limit, a new public name without a word of documentation.
"""

from __future__ import annotations

import ast
import importlib
import inspect
import pkgutil
from pathlib import Path

import jamkit

PACKAGE = Path(jamkit.__file__).parent
MAX_MODULE_LINES = 600
MAX_FUNCTION_LINES = 100
GENERATED = {"formulas.py"}
COMPILED_KERNELS = {"kernels/numba_fast.py", "soft/kernel.py"}
LONG_BY_REASON = {"kernels/numba_fast.py"}  # see the module docstring
MAX_NUMBA_FAST_LINES = 1050  # the exempt module's own limit (1018 lines + some room; see the test)


def _sources():
    for path in sorted(PACKAGE.rglob("*.py")):
        rel = path.relative_to(PACKAGE).as_posix()
        if rel not in GENERATED:
            yield rel, path.read_text(encoding="utf-8")


def test_no_module_over_600_lines():
    long = [f"{rel}: {len(text.splitlines())} lines" for rel, text in _sources()
            if len(text.splitlines()) > MAX_MODULE_LINES and rel not in LONG_BY_REASON]
    assert not long, "split these by idea: " + "; ".join(long)


def test_the_compiled_kernels_module_stays_under_its_own_limit():
    """numba_fast.py is exempt from 600 lines but not unbounded: 697 lines when the limit was set at 750 (issue 27
    re-wrote its frictional law in place instead of beside a copy), 879 when it was raised to 900 for the
    two-chunk segment (both pair loops, the kick and the drift became inlined loops over a range that the
    serial and the chunked kernels both call: no law was copied), 972 when it was raised to 1000 for the
    frictional pair loop in three passes (gather, the law as a SIMD loop, scatter: the one loop they replaced
    is gone, the law is still written once; the file cannot be split, numba's cache is per file), 1018 when it
    was raised to 1050 for the walls in passes (the circle's geometry and the frictional wall law as SIMD loops
    over rows, as the pairs'; the per-contact wall functions they replaced are gone, each law is written once).
    Defect caught: a kernel variant added beside the one it varies, the contact law copied again."""
    lines = len((PACKAGE / "kernels" / "numba_fast.py").read_text(encoding="utf-8").splitlines())
    assert lines <= MAX_NUMBA_FAST_LINES, f"kernels/numba_fast.py has {lines} lines: change a kernel, do not copy it"


def test_no_function_over_100_lines_outside_the_compiled_kernels():
    long = []
    for rel, text in _sources():
        if rel in COMPILED_KERNELS:
            continue
        for node in ast.walk(ast.parse(text)):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                length = node.end_lineno - node.lineno + 1
                if length > MAX_FUNCTION_LINES:
                    long.append(f"{rel}:{node.name} ({length} lines)")
    assert not long, "split these: " + "; ".join(long)


def _public_modules():
    for info in pkgutil.walk_packages(jamkit.__path__, "jamkit."):
        if info.name == "jamkit.formulas" or any(p.startswith("_") for p in info.name.split(".")[1:]):
            continue
        try:
            yield importlib.import_module(info.name)
        except ImportError:  # an optional extra that is not installed (the pymunk backend)
            continue


def _undocumented_members(cls) -> list[str]:
    out = []
    for name, member in vars(cls).items():
        if name.startswith("_"):
            continue
        if isinstance(member, property):
            inherited = [b.__dict__[name] for b in cls.__mro__[1:] if isinstance(b.__dict__.get(name), property)]
            if not (member.__doc__ or any(p.__doc__ for p in inherited)):
                out.append(name)
        elif inspect.isfunction(member) or isinstance(member, (classmethod, staticmethod)):
            if not inspect.getdoc(getattr(cls, name)):
                out.append(name)
    return out


def test_every_public_name_has_a_docstring():
    missing = []
    for module in _public_modules():
        for name, obj in vars(module).items():
            if name.startswith("_") or getattr(obj, "__module__", None) != module.__name__:
                continue
            if inspect.isclass(obj) or inspect.isfunction(obj):
                if not inspect.getdoc(obj):
                    missing.append(f"{module.__name__}.{name}")
                if inspect.isclass(obj):
                    missing += [f"{module.__name__}.{name}.{m}" for m in _undocumented_members(obj)]
    assert not missing, "document these: " + ", ".join(missing)
