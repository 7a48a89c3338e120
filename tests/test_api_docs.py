"""The API reference command (docs/build_api.py, pdoc): every public module gets a page, Sphinx roles
become links. Skipped when pdoc is not installed (pip install -e .[docs])."""

import importlib.util
import sys
from pathlib import Path

import pytest

DOCS = Path(__file__).resolve().parents[1] / "docs"


def _builder():
    spec = importlib.util.spec_from_file_location("build_api", DOCS / "build_api.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_sphinx_roles_become_pdoc_links():
    # Defect: ':func:`x`' shown as text in the reference (pdoc's reST conversion keeps Sphinx roles).
    conv = _builder()._sphinx_roles_to_markdown
    assert conv("see :func:`run_ensemble` and :data:`~jamkit.plot.COLOR_MODES`") == \
        "see `run_ensemble` and `jamkit.plot.COLOR_MODES`"
    assert conv(":class:`RunParams`, :math:`P^*`") == "`RunParams`, $P^*$"


@pytest.mark.slow  # ~12 s: pdoc renders ~35 pages
def test_api_reference_has_a_page_per_public_module(tmp_path, monkeypatch):
    # Defect: `pdoc jamkit` alone follows jamkit.__all__ and documents 3 modules of 35.
    pytest.importorskip("pdoc")
    builder = _builder()
    monkeypatch.setattr(sys, "argv", ["build_api.py"])
    index = builder.build(tmp_path / "api")
    assert index.is_file()
    pages = {p.relative_to(tmp_path / "api").as_posix() for p in (tmp_path / "api").rglob("*.html")}
    for name in ("jamkit/ensemble.html", "jamkit/plot.html", "jamkit/runs.html", "jamkit/kernels/numpy_ref.html"):
        assert name in pages, sorted(pages)
    html = (tmp_path / "api" / "jamkit" / "ensemble.html").read_text()
    assert "JAMKIT_SCHEDULER" in html and 'href="runs.html#params_from_packing"' in html
