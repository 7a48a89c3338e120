"""Run every tutorial script (tutorials/*.py) as a subprocess: it exits cleanly, writes its figures and prints
no warning.

Skipped unless JAMKIT_TUTORIAL_SIZE is set; CI runs them in their smallest size:

    JAMKIT_TUTORIAL_SIZE=smoke python -m pytest tests/test_tutorials.py -q

All tutorials of one session share one output directory, so the compression runs that several
figures need (the mu = 0 run for Figs. 2-8, one run per mu for Figs. 9-12) are made once and reused,
as they are when a student runs the scripts one after the other.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
import time
from pathlib import Path

import pytest

TUTORIALS = Path(__file__).resolve().parent.parent / "tutorials"
SIZE = os.environ.get("JAMKIT_TUTORIAL_SIZE", "")

pytestmark = pytest.mark.skipif(
    not SIZE,
    reason="tutorial scripts run only when JAMKIT_TUTORIAL_SIZE is set: "
           "JAMKIT_TUTORIAL_SIZE=smoke python -m pytest tests/test_tutorials.py -q",
)

#: Each tutorial script and the figures it must write into JAMKIT_TUTORIAL_OUT.
EXPECTED = {
    "00_watch_contacts_form.py": ["00_contacts_forming.png", "00_packing_just_below_jamming.png",
                                  "00_packing_first_jammed.png", "00_packing_final.png"],
    "14_pour_and_squeeze.py": ["14_pouring.png", "14_poured.png", "14_squeezed.png", "14_squeeze.gif"],
    "fig02_pressure_and_overlap.py": ["fig02_pressure_and_overlap.png"],
    "fig03_correlation_d_u.py": ["fig03_correlation_d_u.png"],
    "fig04_mean_overlap.py": ["fig04_mean_overlap.png"],
    "fig05_contact_number.py": ["fig05_contact_number.png"],
    "fig06_overlap_square.py": ["fig06_overlap_square.png"],
    "fig07_pressure_theory.py": ["fig07_pressure_theory.png"],
    "fig08_bulk_modulus.py": ["fig08_bulk_modulus.png"],
    "fig09_overlap_friction.py": ["fig09_overlap_friction.png"],
    "fig10_contact_number_friction.py": ["fig10_contact_number_friction.png"],
    "fig11_pressure_friction.py": ["fig11_pressure_friction.png"],
    "fig12_bulk_modulus_friction.py": ["fig12_bulk_modulus_friction.png"],
    "13_scaling_near_jamming.py": ["13_scaling_near_jamming.png"],
    "15_how_fast_can_a_relaxation_be.py": ["15_how_fast_can_a_relaxation_be.png", "15_how_fast_with_friction.png"],
    "16_pymunk_scenes.py": ["16_pymunk_scene.png"],
}

#: File signatures of the outputs.
MAGIC = {".png": b"\x89PNG\r\n\x1a\n", ".gif": b"GIF89a"}

#: Generous per-script limit in smoke size (each takes seconds); none for the larger sizes.
SMOKE_TIMEOUT = 300


#: A printed warning, as Python's warnings module writes one ("file:line: SomeWarning: text").
WARNING_LINE = re.compile(r"^.*:\d+: \w*Warning: .*$", re.M)


def warnings_printed(output: str) -> list[str]:
    """The warning lines in a tutorial's output. A tutorial prints none (issue 24): a warning the class
    sees either has its cause fixed or is explained in the tutorial's text, and then caught there."""
    return WARNING_LINE.findall(output)


def test_warnings_printed_finds_a_python_warning():
    out = ("frames: 100%|##########| 7/7\n/x/jamkit/space.py:730: PressureDropWarning: state 40: relaxation did "
           "not converge\n  for state in compress(p, rho_v):\n")
    assert warnings_printed(out) == ["/x/jamkit/space.py:730: PressureDropWarning: state 40: relaxation did not "
                                     "converge"]
    assert warnings_printed("a Warning: in prose, without a file and line\n") == []


@pytest.fixture(scope="module")
def out_dir(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("tutorial_out")


def test_every_tutorial_is_listed():
    scripts = {p.name for p in TUTORIALS.glob("*.py") if not p.name.startswith("_")}
    assert scripts == set(EXPECTED), "update EXPECTED in tests/test_tutorials.py to the tutorial scripts"


@pytest.mark.parametrize("script", sorted(EXPECTED))
def test_script_is_jupytext_percent(script):
    text = (TUTORIALS / script).read_text(encoding="utf-8")
    assert "format_name: percent" in text.split("# ---", 2)[1], "missing the jupytext percent header"
    assert "\n# %% [markdown]\n" in text and "\n# %%\n" in text
    # Every line of a markdown cell is a comment, or jupytext would read it as code.
    for cell in text.split("\n# %%")[1:]:
        if cell.startswith(" [markdown]"):
            body = [line for line in cell.splitlines()[1:] if line.strip()]
            assert all(line.startswith("#") for line in body), f"uncommented line in a markdown cell:\n{cell}"
    try:
        import jupytext
    except ImportError:
        return
    nb = jupytext.reads(text, fmt="py:percent")
    kinds = {c.cell_type for c in nb.cells}
    assert kinds == {"markdown", "code"}


@pytest.mark.parametrize("script", sorted(EXPECTED))
def test_tutorial_runs(script, out_dir):
    env = dict(os.environ, JAMKIT_TUTORIAL_SIZE=SIZE, JAMKIT_TUTORIAL_OUT=str(out_dir), MPLBACKEND="Agg")
    t = time.perf_counter()
    proc = subprocess.run([sys.executable, str(TUTORIALS / script)], cwd=out_dir, env=env,
                          capture_output=True, text=True,
                          timeout=SMOKE_TIMEOUT if SIZE == "smoke" else None)
    seconds = time.perf_counter() - t
    assert proc.returncode == 0, f"{script} failed after {seconds:.1f} s:\n{proc.stdout}\n{proc.stderr}"
    printed = warnings_printed(proc.stdout + proc.stderr)
    assert not printed, f"{script} prints warnings to the class:\n" + "\n".join(printed)
    missing = [name for name in EXPECTED[script] if not (out_dir / name).is_file()]
    assert not missing, f"{script} did not write {missing}"
    for name in EXPECTED[script]:
        magic = MAGIC[Path(name).suffix]
        assert (out_dir / name).read_bytes()[:len(magic)] == magic, f"{name} is not a {Path(name).suffix} file"
    print(f"{script}: {seconds:.1f} s")
