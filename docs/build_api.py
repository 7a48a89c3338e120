"""Build jamkit's API reference (HTML) from its docstrings with pdoc.

    pip install -e .[docs] && python docs/build_api.py        # writes docs/api/index.html

Every public module is documented, not only the names ``jamkit/__init__.py`` re-exports (pdoc follows
a package's ``__all__``, which lists functions, not submodules). Docstrings are reStructuredText with
LaTeX formulas, rendered by MathJax (loaded from a CDN when the page is opened). A module whose
optional dependency is missing (e.g. ``jamkit.backends.pymunk`` without pymunk) is left out, with a
line saying so. The output is generated: do not commit it.
"""

from __future__ import annotations

import argparse
import importlib
import pkgutil
import re
import sys
import warnings
from pathlib import Path

DEFAULT_OUT = Path(__file__).resolve().parent / "api"


def public_modules() -> list[str]:
    """pdoc's module specs: ``jamkit`` and every submodule whose dotted name has no part starting with
    an underscore; one that does not import here (an optional dependency missing) as ``!name``."""
    import jamkit
    from jamkit.errors import JamkitError

    names = [m.name for m in pkgutil.walk_packages(jamkit.__path__, "jamkit.", onerror=lambda name: None)]
    found = ["jamkit"]
    for name in sorted(n for n in names if not any(part.startswith("_") for part in n.split("."))):
        try:
            importlib.import_module(name)
        except (ImportError, JamkitError) as exc:  # jamkit says which optional dependency is missing
            print(f"left out {name}: {exc}", file=sys.stderr)
            found.append("!" + name)  # pdoc's exclusion: it would otherwise walk into it from its package
        else:
            found.append(name)
    return found


#: Sphinx cross-reference roles (``:func:`x```, ``:data:`~a.b```) that pdoc's reStructuredText
#: conversion leaves as text: made inline code, which pdoc links to the named object.
_ROLE = re.compile(r":(?:func|meth|class|data|attr|mod|obj|exc):`~?([^`]+)`")
#: ``:math:`x``` -> ``$x$``, the inline delimiters of pdoc's MathJax.
_MATH = re.compile(r":math:`([^`]+)`")


def _sphinx_roles_to_markdown(text: str) -> str:
    """``:func:`jamkit.plot.draw_on_axes``` -> ```jamkit.plot.draw_on_axes``` and ``:math:`x``` -> ``$x$``.

    >>> _sphinx_roles_to_markdown(":func:`~jamkit.runs.read_states` of :math:`x^2`")
    '`jamkit.runs.read_states` of $x^2$'
    """
    return _MATH.sub(r"$\1$", _ROLE.sub(r"`\1`", text))


def build(out: Path = DEFAULT_OUT) -> Path:
    """Write the reference into ``out``; return its index.html."""
    try:
        import pdoc
        import pdoc.docstrings
        import pdoc.render
    except ImportError:
        raise SystemExit("the API reference needs pdoc: pip install -e .[docs]") from None
    specs = public_modules()
    for name in (s[1:] for s in specs if s.startswith("!")):  # said once above; no traceback per page
        warnings.filterwarnings("ignore", message=f".*{re.escape(name)}")
    # Type names imported for annotations only (``from __future__ import annotations``) and packages
    # reached twice (``jamkit.relax`` is a function and a package) are not worth a warning each.
    warnings.filterwarnings("ignore", message="Error parsing type annotation")
    warnings.filterwarnings("ignore", message="The module specification")
    rst = pdoc.docstrings.rst
    pdoc.docstrings.rst = lambda contents, source_file: rst(_sphinx_roles_to_markdown(contents), source_file)
    pdoc.render.configure(docformat="restructuredtext", math=True)
    pdoc.pdoc(*specs, output_directory=Path(out))
    return Path(out) / "index.html"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("-o", "--out", type=Path, default=DEFAULT_OUT, help=f"output directory (default {DEFAULT_OUT})")
    index = build(ap.parse_args(argv).out)
    print(f"wrote {index}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
