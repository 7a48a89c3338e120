"""``jamkit reproduce``: one table against the paper, resumable, one-line errors; and tutorial prose
that states no number the code does not print.

The fast tests drive :func:`jamkit.reproduce.reproduce` with tiny stand-in figure tutorials (a few
lines each, using the real ``tutorials/_common.py``), so they check the bookkeeping in seconds; the slow
test runs the real tutorials at smoke size through the command line.
"""

from __future__ import annotations

import re
import shutil
from pathlib import Path

import pytest

from jamkit.cli import main
from jamkit.errors import InputError, JamkitError
from jamkit.reproduce import TUTORIALS, figure_scripts, reproduce, tutorial_sizes

_HEADER = "import sys\nfrom pathlib import Path\nfrom _common import OUT, Row, report\n"


def _tutorials(tmp_path: Path, scripts: dict[str, str]) -> Path:
    """A tutorials directory: the real _common.py beside stand-in figure scripts."""
    d = tmp_path / "tutorials"
    d.mkdir()
    shutil.copy(TUTORIALS / "_common.py", d / "_common.py")
    for name, body in scripts.items():
        (d / name).write_text(_HEADER + body)
    return d


def _count_runs(name: str) -> str:
    """Script lines that append one line to OUT/<name>.count each time the script runs."""
    return f"with open(OUT / '{name}.count', 'a') as f:\n    f.write('x\\n')\n"


def _runs(out: Path, name: str) -> int:
    p = out / f"{name}.count"
    return len(p.read_text().splitlines()) if p.is_file() else 0


def test_one_table_with_mean_seed_spread_deviation_and_cause(tmp_path):
    # Two seeds give 1.0 and 3.0 against a paper value of 2.5: mean 2, sample standard deviation
    # sqrt(((1-2)^2 + (3-2)^2) / (2-1)) = sqrt(2) = 1.4, deviation (2 - 2.5)/2.5 = -20.0 %.
    # Fig. 3 prints the same number again (one row naming both figures) and a row without a paper
    # value (not in the table), and an indented row that continues the one above it.
    tut = _tutorials(tmp_path, {
        "fig02_a.py": "report('Fig. 2', [Row('x', [1.0, 3.0], 2.5, cause='the wall')])\n",
        "fig03_b.py": "report('Fig. 3', [Row('x again', [1.0, 3.0], 2.5), Row('y', 7.0),\n"
                      "                  Row('P at 0.1', 5.0), Row('  ratio', 0.9, 1.0)])\n",
    })
    res = reproduce(tmp_path / "out", "smoke", tutorials=tut, progress=lambda line: None)
    text = res.report.read_text()
    table = [line for line in text.splitlines() if line.startswith("| Fig.")]
    assert table == ["| Fig. 2, 3 | x | 2.5 | 2 ± 1.4 | -20.0 % | the wall |",
                     "| Fig. 3 | P at 0.1: ratio | 1 | 0.9 | -10.0 % | – |"]
    assert "y: 7" in text  # in the figure's printout, not the table
    assert res.ran == ["fig02_a", "fig03_b"]


def test_a_killed_reproduction_reruns_only_what_is_missing(tmp_path):
    # fig03 fails until a flag file exists (a crash, or a kill, mid-way): the error names its log in
    # one sentence, fig02's finished record stays, and the rerun runs fig03 alone.
    flag = tmp_path / "fixed"
    tut = _tutorials(tmp_path, {
        "fig02_a.py": _count_runs("fig02") + "report('Fig. 2', [Row('x', 1.0, 1.0)])\n",
        "fig03_b.py": _count_runs("fig03") + f"if not Path({str(flag)!r}).exists():\n"
                      "    sys.exit('fig03 needs the flag')\nreport('Fig. 3', [Row('z', 2.0, 2.0)])\n",
    })
    out = tmp_path / "out"
    with pytest.raises(JamkitError, match=r"fig03_b\.py failed \(exit status 1\): fig03 needs the flag") as exc:
        reproduce(out, "smoke", tutorials=tut, progress=lambda line: None)
    assert "\n" not in str(exc.value) and str(out / "logs" / "fig03_b.log") in str(exc.value)
    assert not (out / "report.md").exists()
    flag.touch()
    res = reproduce(out, "smoke", tutorials=tut, progress=lambda line: None)
    assert (_runs(out, "fig02"), _runs(out, "fig03")) == (1, 2)
    assert res.ran == ["fig03_b"] and set(res.seconds) == {"fig02_a", "fig03_b"}
    assert "| Fig. 3 | z | 2 | 2 | +0.0 % |" in res.report.read_text()


def test_a_directory_keeps_its_size_and_unknown_sizes_are_refused(tmp_path):
    tut = _tutorials(tmp_path, {"fig02_a.py": "report('Fig. 2', [Row('x', 1.0, 1.0)])\n"})
    out = tmp_path / "out"
    reproduce(out, "smoke", tutorials=tut, progress=lambda line: None)
    with pytest.raises(InputError, match="holds a reproduction at size 'smoke'"):
        reproduce(out, "small", tutorials=tut, progress=lambda line: None)
    with pytest.raises(InputError, match="unknown size 'huge'; choose one of smoke, small, paper"):
        reproduce(tmp_path / "other", "huge", tutorials=tut)


def test_sizes_and_scripts_are_the_tutorials_own():
    assert tutorial_sizes() == ("smoke", "small", "paper")
    names = [p.name for p in figure_scripts()]
    assert names[0].startswith("fig02") and names[-1].startswith("fig12") and len(names) == 11


def test_cli_bad_size_is_one_line_and_exit_2(tmp_path, capsys):
    assert main(["reproduce", "--size", "huge", "--out", str(tmp_path / "r")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "unknown size 'huge'" in err and "Traceback" not in err


def test_cli_interrupt_says_how_to_go_on(tmp_path, capsys, monkeypatch):
    import jamkit.reproduce

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(jamkit.reproduce, "reproduce", interrupted)
    assert main(["reproduce", "--size", "smoke", "--out", str(tmp_path / "r")]) == 130
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "run the same command again" in err and "--resume" not in err


# --- tutorial prose -----------------------------------------------------------------------------------

#: The figure tutorials whose prose item 5 of issue 14 covers (fig03 and fig07 were done before).
PROSE = ("fig02", "fig04", "fig05", "fig06", "fig08", "fig09", "fig10", "fig11", "fig12")


def _numbers(text: str) -> set[str]:
    return set(re.findall(r"(?<![\w.])\d+\.\d+(?![\d])", text))


@pytest.mark.parametrize("fig", PROSE)
def test_prose_states_no_number_the_code_does_not_hold(fig):
    """A decimal number in a markdown cell must be a parameter or a paper value that the script's code
    or _common.py holds (``PAPER``, ``SIZES``, a read-out point like Delta rho_V = 0.2), never a result
    typed in by hand: results are printed rows that the prose names."""
    (script,) = TUTORIALS.glob(f"{fig}_*.py")
    cells = script.read_text(encoding="utf-8").split("\n# %%")[1:]
    prose = "\n".join(c for c in cells if c.startswith(" [markdown]"))
    code = "\n".join(c for c in cells if not c.startswith(" [markdown]"))
    held = code + (TUTORIALS / "_common.py").read_text(encoding="utf-8")
    # Eq. 31's printed prefactor 0.108 = (1/4pi) * 3.95 * ... is the paper's, quoted with its equation.
    quoted = {"0.108"}
    stray = sorted(n for n in _numbers(prose) - quoted if n not in _numbers(held))
    assert not stray, f"{script.name}: prose states {stray}; print them in a row and name the row instead"


# --- the real thing -----------------------------------------------------------------------------------

@pytest.mark.slow
def test_reproduce_smoke_end_to_end(tmp_path, capsys):
    out = tmp_path / "smoke"
    assert main(["reproduce", "--size", "smoke", "--out", str(out)]) == 0
    text = (out / "report.md").read_text()
    # The paper's values are in the table, each with a finite jamkit number beside it.
    for quantity, paper in (("rho_VC(mu=0)", "0.831"), ("rho_VC(mu=10)", "0.756"), ("K_U (mu=0)", "0.345"),
                            ("Z_C at the jamming packing (with rattlers)", "3.79"),
                            ("K*_C: K* at the first jammed state", "0.3")):
        row = next(line for line in text.splitlines() if f"| {quantity} | {paper} |" in line)
        assert re.search(rf"\| {re.escape(paper)} \| \d\.\d+ \| [+-]\d+\.\d %", row), row
    for png in re.findall(r"\]\((fig\d\d_\w+\.png)\)", text):
        assert (out / png).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert len(re.findall(r"!\[Fig", text)) == 11
    # The runs are shared: the frictionless mu = 0 run is made once, by fig02, and reused after.
    logs = "".join(p.read_text() for p in sorted((out / "logs").glob("*.log")))
    assert logs.count("[run] nonaffine_mu0_seed0") == 1
    capsys.readouterr()
    assert main(["reproduce", "--size", "smoke", "--out", str(out)]) == 0
    assert "0 of 11 tutorials ran now" in capsys.readouterr().out
