"""The command line documents itself: every option of every command has a help text that states its
default, compress's defaults come from RunParams, and ``python -m jamkit`` works."""

from __future__ import annotations

import argparse
import subprocess
import sys
from dataclasses import fields

import pytest

from jamkit.cli import build_parser
from jamkit.runs import RunParams


def _commands():
    ap = build_parser()
    sub = next(a for a in ap._actions if isinstance(a, argparse._SubParsersAction))
    return sub.choices


COMMANDS = _commands()


@pytest.mark.parametrize("name", sorted(COMMANDS))
def test_every_option_has_help_with_its_default(name):
    parser = COMMANDS[name]
    text = parser.format_help()
    for action in parser._actions:
        if isinstance(action, argparse._HelpAction):
            continue
        label = action.option_strings[0] if action.option_strings else action.dest
        assert action.help and len(action.help) > 10, f"{name} {label} has no help text"
        shown = parser._get_formatter()._expand_help(action) if action.help else ""
        if action.option_strings and not (action.default is None or action.default is False
                                          or action.default == argparse.SUPPRESS):
            assert str(action.default) in shown, f"{name} {label}: default {action.default!r} not in its help"
        if action.default is None and action.option_strings and not action.required and action.nargs != 0:
            assert "default" in shown, f"{name} {label}: help must say what happens when it is not given"
    assert "(default: None)" not in text


@pytest.mark.parametrize("name", ["compress", "ensemble"])
def test_run_options_show_the_run_params_defaults(name):
    """One source: the defaults in the help are RunParams' own (a changed default changes the help)."""
    parser = COMMANDS[name]
    defaults = {f.name: f.default for f in fields(RunParams)}
    checked = 0
    for action in parser._actions:
        want = defaults.get(action.dest)
        if action.option_strings and action.dest != "n" and want is not None and not isinstance(want, bool):
            assert f"(default {want})" in action.help, (action.dest, action.help)
            checked += 1
    assert checked >= 8
    text = parser.format_help()
    for value in ("0.7", "1.2", "0.005"):  # the paper's range and step, as issue 12 asks
        assert value in text


def test_python_dash_m_jamkit():
    r = subprocess.run([sys.executable, "-m", "jamkit", "--help"], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0 and "usage: jamkit" in r.stdout and "compress" in r.stdout
    r = subprocess.run([sys.executable, "-m", "jamkit", "compress", "--help"], capture_output=True, text=True,
                       timeout=120)
    assert r.returncode == 0 and "--rho-start" in r.stdout


def _choices(parser: argparse.ArgumentParser, dest: str) -> tuple:
    return tuple(next(a for a in parser._actions if a.dest == dest).choices)


def test_the_boundary_help_describes_each_registered_boundary(monkeypatch):
    """--boundary's help names every boundary of the registry by its class's description, so that a new
    boundary needs no edit of the command line (its choices follow the registry: tests/test_defaults.py).
    Defect caught: a help text written by hand (it would not name the new boundary)."""
    from jamkit.boundaries import BOUNDARIES, SegmentBox

    class Hopper(SegmentBox):
        kind, description = "hopper", "hopper of flat walls"

    monkeypatch.setitem(BOUNDARIES, "hopper", Hopper)
    sub = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction)).choices
    for name in ("init", "compress", "ensemble"):
        assert _choices(sub[name], "boundary") == tuple(BOUNDARIES), name
        assert "or hopper of flat walls" in " ".join(sub[name].format_help().split()), name


def test_the_command_line_modules_read_in_an_hour():
    """Issue 22's house rules for jamkit/cli/: no module over 600 lines, no function over 100 (the
    handlers and builders well under: 60), and a docstring on every public function and class."""
    import ast
    from pathlib import Path

    import jamkit.cli

    bad = []
    for path in sorted(Path(jamkit.cli.__file__).parent.glob("*.py")):
        text = path.read_text(encoding="utf-8")
        if len(text.splitlines()) > 600:
            bad.append(f"{path.name}: {len(text.splitlines())} lines")
        for node in ast.walk(ast.parse(text)):
            if isinstance(node, (ast.FunctionDef, ast.ClassDef)):
                length = node.end_lineno - node.lineno + 1
                if isinstance(node, ast.FunctionDef) and length > 60:
                    bad.append(f"{path.name}:{node.name} is {length} lines")
                if not node.name.startswith("_") and not ast.get_docstring(node):
                    bad.append(f"{path.name}:{node.name} has no docstring")
    assert not bad, "; ".join(bad)
