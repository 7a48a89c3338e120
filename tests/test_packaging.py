"""Packaging: a static type checker sees jamkit from an editable install (PEP 561, PEP 660).

``pip install -e .`` with setuptools' default (lenient) editable mode puts an import hook in
site-packages for a flat layout, which the interpreter runs and mypy cannot follow ("Cannot find
implementation or library stub"). pyproject's ``package-dir = {"" = "."}`` makes it a static path in a
``.pth`` file instead. The test installs a copy of the project, editable, into a fresh virtual
environment and runs mypy on a three-line script against that environment's interpreter.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import venv
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent

SCRIPT = "import jamkit\n\nreveal_type(jamkit.load_packing)\n"


@pytest.mark.slow  # a virtual environment, an isolated build of the editable wheel and a mypy run: ~40 s
def test_mypy_sees_jamkit_from_an_editable_install(tmp_path):
    # Defect (issue 25): mypy reported 'Cannot find implementation or library stub for module named
    # "jamkit"' after pip install -e . (the import-hook editable mode).
    pytest.importorskip("mypy")
    project = tmp_path / "project"
    project.mkdir()
    for name in ("pyproject.toml", "README.md", "LICENSE"):
        shutil.copy(ROOT / name, project / name)
    for package in ("jamkit", "theory"):
        shutil.copytree(ROOT / package, project / package, ignore=shutil.ignore_patterns("__pycache__"))
    # No PYTHONPATH: the interpreters must find jamkit through the install alone.
    clean = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    env = tmp_path / "env"
    venv.create(env, with_pip=True)
    python = env / ("Scripts" if sys.platform == "win32" else "bin") / "python"
    done = subprocess.run([str(python), "-m", "pip", "install", "--quiet", "--no-deps", "-e", str(project)],
                          capture_output=True, text=True, timeout=600, env=clean)
    assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-2000:]
    work = tmp_path / "work"  # a directory that holds no jamkit: only the install can provide it
    work.mkdir()
    (work / "script.py").write_text(SCRIPT)
    done = subprocess.run([sys.executable, "-m", "mypy", "--no-incremental", "--python-executable", str(python),
                           "script.py"], cwd=work, capture_output=True, text=True, timeout=600, env=clean)
    assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-2000:]
    assert "jamkit.packing.Packing" in done.stdout  # the signature mypy read from the installed package
