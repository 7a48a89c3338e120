"""``jamkit reproduce``: the paper, reproduced, in one report.

Runs every figure tutorial (``tutorials/fig*.py``) at one size, all of them with one output directory,
so they share their compression runs (``tutorials/_common.py`` caches each run under
``DIR/runs/<size>/`` and reuses or resumes it), and writes ``DIR/report.md``: the figures and one table
of every quantity the paper states a value for — the paper's value, jamkit's mean ± seed spread, the
deviation and its measured cause.

Resumable at two levels: a tutorial that finished is recorded in ``DIR/done/<script>.json`` (written
atomically) and not rerun; a tutorial killed mid-way is rerun, and its compression runs resume from
their last committed state. Each tutorial's output goes to ``DIR/logs/<script>.log``.

The tutorials are the one place that computes the numbers: each tutorial's table is written by
``_common.report`` to ``DIR/results/<size>/fig<NN>.json``; this module only collects those tables.
"""

from __future__ import annotations

import ast
import datetime
import json
import math
import os
import re
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, NamedTuple

from .errors import InputError, JamkitError
from .io import atomic_write_text, check_writable

__all__ = ["TUTORIALS", "Reproduction", "TableRow", "reproduce", "tutorial_sizes", "figure_scripts",
           "paper_rows", "format_report", "ReportColumn", "read_report", "results_table", "replace_block",
           "RESULTS_ROWS", "RESULTS_BLOCK"]

#: The tutorials of a source checkout (jamkit/ and tutorials/ side by side).
TUTORIALS = Path(__file__).resolve().parent.parent / "tutorials"

#: The record that locks an output directory to one size.
_RECORD = "reproduce.json"


class TableRow(NamedTuple):
    """One line of the report's table: a quantity the paper gives a value for.

    >>> TableRow("Fig. 2", "K_U (mu=0)", 0.345, 0.3265, 0.0003, 2, "finite size").deviation
    -0.0536
    """

    figure: str
    quantity: str
    paper: float
    mean: float | None
    spread: float | None   # sample standard deviation over seeds (ddof = 1); None with one seed
    n_seeds: int
    cause: str

    @property
    def deviation(self) -> float | None:
        """Relative deviation (jamkit mean - paper) / paper; None without a finite mean."""
        if self.mean is None or not math.isfinite(self.mean) or self.paper == 0:
            return None
        return (self.mean - self.paper) / self.paper


@dataclass
class Reproduction:
    """What ``reproduce`` did: the report, per tutorial its wall-clock seconds (in the session that ran
    it), and the tutorials this call ran (the others had finished earlier)."""

    out: Path
    size: str
    report: Path
    seconds: dict[str, float] = field(default_factory=dict)
    ran: list[str] = field(default_factory=list)


def tutorial_sizes(tutorials: Path = TUTORIALS) -> tuple[str, ...]:
    """The sizes the tutorials know: the keys of ``SIZES`` in ``tutorials/_common.py`` (read, not
    imported, so that its one source stays there and importing it has no side effects here)."""
    common = tutorials / "_common.py"
    if not common.is_file():
        raise InputError(f"jamkit reproduce needs the tutorials of a source checkout; {common} is missing. "
                         "Run it from a clone of jamkit (pip install -e .).")
    for node in ast.parse(common.read_text(encoding="utf-8")).body:
        if isinstance(node, ast.Assign) and any(getattr(t, "id", None) == "SIZES" for t in node.targets):
            return tuple(k.value for k in node.value.keys)
    raise InputError(f"{common} has no SIZES table; it is not jamkit's tutorial helper.")


def figure_scripts(tutorials: Path = TUTORIALS) -> list[Path]:
    """Every figure tutorial, in figure order (``fig02_...py``, ..., ``fig12_...py``)."""
    return sorted(tutorials.glob("fig[0-9]*.py"))


def _commit(where: Path) -> str:
    """The git commit of the checkout (with '+dirty' for uncommitted changes), or 'unknown'."""
    try:
        head = subprocess.run(["git", "rev-parse", "HEAD"], cwd=where, capture_output=True, text=True,
                              timeout=10, check=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=where,
                               capture_output=True, text=True, timeout=10, check=True).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    return head + ("+dirty" if dirty else "")


def _lock_size(out: Path, size: str) -> None:
    """Refuse a directory that holds a reproduction at another size (its figures would be mixed)."""
    record = out / _RECORD
    if record.is_file():
        old = json.loads(record.read_text()).get("size")
        if old != size:
            raise InputError(f"{out} holds a reproduction at size {old!r}; give --out a new directory for "
                             f"size {size!r}.")
    else:
        out.mkdir(parents=True, exist_ok=True)
        atomic_write_text(record, json.dumps({"size": size}) + "\n")


def _run_script(script: Path, out: Path, size: str, progress: Callable[[str], None]) -> list[str]:
    """Run one tutorial as a subprocess into ``out``; return the figures it wrote. Its output goes to
    ``out/logs/<script>.log``; the lines saying which run it makes are echoed as progress."""
    env = dict(os.environ, JAMKIT_TUTORIAL_SIZE=size, JAMKIT_TUTORIAL_OUT=str(out), MPLBACKEND="Agg")
    # The subprocess must import this jamkit, not another one on the path.
    root = str(Path(__file__).resolve().parent.parent)
    env["PYTHONPATH"] = os.pathsep.join([root] + [p for p in env.get("PYTHONPATH", "").split(os.pathsep) if p])
    log = out / "logs" / f"{script.stem}.log"
    log.parent.mkdir(parents=True, exist_ok=True)
    figures, tail = [], []
    with open(log, "w", encoding="utf-8") as fh:
        proc = subprocess.Popen([sys.executable, str(script)], cwd=out, env=env, stdout=subprocess.PIPE,
                                stderr=subprocess.STDOUT, text=True, bufsize=1)
        try:
            for line in proc.stdout:
                fh.write(line)
                fh.flush()
                tail = (tail + [line.rstrip()])[-5:]
                if line.startswith(("[run]", "[warning]", "[cache] resuming")):
                    progress(f"    {line.rstrip()}")
                elif line.startswith("[figure] "):
                    figures.append(Path(line[len("[figure] "):].strip()).name)
            rc = proc.wait()
        finally:
            # Interrupted (Ctrl-C): stop the tutorial too, so that a rerun does not meet it still
            # holding its run directory's lock. Its finished states are on disk and resume.
            if proc.poll() is None:
                proc.kill()
                proc.wait()
    if rc != 0:
        last = next((t for t in reversed(tail) if t.strip()), "no output")
        raise JamkitError(f"tutorial {script.name} failed (exit status {rc}): {last.strip()} -- its whole output "
                          f"is in {log}; run the same command again to rerun only what is missing.")
    return figures


def paper_rows(results: list[dict]) -> list[TableRow]:
    """The rows of every tutorial table (``_common.report``'s JSON) that carry a paper value. A number
    that several figures print from the same runs (same quantity... same mean, same paper value) is one
    row naming all of them."""
    rows: list[TableRow] = []
    seen: dict[tuple, int] = {}
    for table in results:
        for r in table["rows"]:
            if r.get("paper") is None:
                continue
            row = TableRow(table["title"], r["quantity"], float(r["paper"]), r["mean"], r["spread"],
                           len(r["values"]), r.get("cause", ""))
            key = (row.paper, _rounded(row.mean), _rounded(row.spread), row.n_seeds)
            if key in seen and row.mean is not None and math.isfinite(row.mean):
                i = seen[key]
                rows[i] = rows[i]._replace(figure=f"{rows[i].figure}, {table['title'].split()[-1]}",
                                           cause=rows[i].cause or row.cause)
            else:
                seen.setdefault(key, len(rows))
                rows.append(row)
    return rows


def _rounded(v: float | None) -> float | None:
    """Equal up to round-off (the same number printed by two tutorials from the same runs)."""
    return None if v is None else round(v, 12)


def _deviation(r: TableRow) -> str:
    """Relative to the paper's value; absolute where the paper's value is 0."""
    if r.mean is None or not math.isfinite(r.mean):
        return "–"
    if r.paper == 0:
        return f"{r.mean - r.paper:+.2g} (absolute)"
    return f"{100 * r.deviation:+.1f} %"


def _num(v: float | None, fmt: str = ".4g") -> str:
    return "–" if v is None or not math.isfinite(v) else format(v, fmt)


def _figure_key(title: str) -> tuple:
    word, _, num = title.partition(" ")
    return (word, int(num.strip(".")) if num.strip(".").isdigit() else 0, title)


def format_report(results: list[dict], *, size: str, command: str, commit: str, version: str,
                  seconds: dict[str, float], figures: dict[str, list[str]], date: str | None = None) -> str:
    """The markdown of ``report.md``: provenance (``commit``: the commits the tutorials ran at; '+dirty'
    marks uncommitted changes; ``date``: the day the report was written, ISO), the one table, then every
    figure with its printout."""
    results = sorted(results, key=lambda t: _figure_key(t["title"]))
    cfg = results[0] if results else {"n": "?", "d_rho": "?", "seeds": []}
    n_seeds = len(cfg["seeds"])
    total = sum(seconds.values())
    lines = [
        "# jamkit reproduces *Aspects of bulk properties of amorphous jammed disks under isotropic compression*",
        "",
        f"Size `{size}`: N = {cfg['n']} disks, dρ_V = {cfg['d_rho']}, {n_seeds} seed{'s' * (n_seeds != 1)} "
        f"(seeds {', '.join(map(str, cfg['seeds']))}).",
        "",
        f"Made by `{command}` with jamkit {version}{f' on {date}' if date else ''}; the tutorials ran at "
        f"commit `{commit}` and took "
        f"{total / 60:.1f} min of wall time in the sessions that ran them (per tutorial at the end).",
        "",
        "## Against the paper",
        "",
        "jamkit: the mean over seeds ± the sample standard deviation between seeds (n − 1 in the "
        "denominator; none with one seed). Deviation: (jamkit − paper) / paper (absolute where the paper "
        "says 0). Figures that print the same number from the same runs share a row. Fig. 7's rows "
        "after 'Eq. 29 / DEM' are the measured factors of that deviation (their product is printed in "
        "its block below). Where the cause column "
        "says *finite size*, the deviation shrinks from size smoke to paper (see the sizes side by side "
        "in tutorials/README.md).",
        "",
        "| figure | quantity | paper | jamkit | deviation | cause |",
        "|---|---|---|---|---|---|",
    ]
    for r in paper_rows(results):
        ours = _num(r.mean) + ("" if r.spread is None else f" ± {_num(r.spread, '.2g')}")
        lines.append(f"| {r.figure} | {r.quantity} | {r.paper:g} | {ours} | {_deviation(r)} | {r.cause or '–'} |")
    lines += ["", "## The figures", ""]
    for t in results:
        lines += [f"### {t['title']}", ""]
        lines += [f"![{t['title']}]({name})" for name in figures.get(t["title"], [])]
        lines += ["", "```", *(_printed_row(r) for r in t["rows"]), "```", ""]
    lines += ["## Time", "", "| tutorial | seconds |", "|---|---|"]
    lines += [f"| {k} | {v:.0f} |" for k, v in seconds.items()]
    return "\n".join(lines) + "\n"


def _printed_row(r: dict) -> str:
    ours = _num(r["mean"]) + ("" if r["spread"] is None else f" +- {_num(r['spread'], '.2g')}")
    paper = "" if r["paper"] is None else f"   (paper {r['paper']:g})"
    note = f"   {r['note']}" if r.get("note") else ""
    return f"{r['quantity']}: {ours}{paper}{note}"


def reproduce(out: str | os.PathLike, size: str, *, command: str | None = None, tutorials: Path = TUTORIALS,
              progress: Callable[[str], None] = print) -> Reproduction:
    """Run every figure tutorial at ``size`` into ``out`` (sharing their runs) and write
    ``out/report.md``. Tutorials already finished in ``out`` are not rerun.

    Raises InputError for an unknown size, a directory of another size or a missing tutorials
    directory; JamkitError naming the log when a tutorial fails.
    """
    from . import __version__

    sizes = tutorial_sizes(tutorials)
    if size not in sizes:
        raise InputError(f"unknown size {size!r}; choose one of {', '.join(sizes)}.")
    out = check_writable(out, directory=True)
    out = Path(out).resolve()
    _lock_size(out, size)
    scripts = figure_scripts(tutorials)
    if not scripts:
        raise InputError(f"no figure tutorials (fig*.py) in {tutorials}.")
    seconds: dict[str, float] = {}
    ran: list[str] = []
    commits: set[str] = set()
    figures_by_script: dict[str, list[str]] = {}
    for i, script in enumerate(scripts, 1):
        done = out / "done" / f"{script.stem}.json"
        if done.is_file():
            rec = json.loads(done.read_text())
            progress(f"[{i}/{len(scripts)}] {script.stem}: finished earlier")
        else:
            progress(f"[{i}/{len(scripts)}] {script.stem}: running (log: {out / 'logs' / (script.stem + '.log')})")
            t = time.perf_counter()
            figs = _run_script(script, out, size, progress)
            rec = {"script": script.name, "size": size, "seconds": time.perf_counter() - t, "figures": figs,
                   "commit": _commit(tutorials), "jamkit_version": __version__}
            done.parent.mkdir(exist_ok=True)
            atomic_write_text(done, json.dumps(rec, indent=1) + "\n")
            progress(f"[{i}/{len(scripts)}] {script.stem}: done in {rec['seconds']:.1f} s")
            ran.append(script.stem)
        seconds[script.stem] = rec["seconds"]
        commits.add(rec.get("commit", "unknown"))
        figures_by_script[script.stem] = rec["figures"]
    results_dir = out / "results" / size
    results = [json.loads(p.read_text()) for p in sorted(results_dir.glob("*.json"))]
    # A table's figures: those its script wrote (scripts and tables share the figure number).
    figures = {}
    for t in results:
        key = f"fig{_figure_key(t['title'])[1]:02d}"
        figures[t["title"]] = [f for stem, fs in figures_by_script.items() if stem.startswith(key) for f in fs]
    text = format_report(results, size=size, command=command or f"jamkit reproduce --size {size} --out {out}",
                         commit=", ".join(sorted(commits)), version=__version__, seconds=seconds, figures=figures,
                         date=datetime.datetime.now(datetime.timezone.utc).date().isoformat())
    report = out / "report.md"
    atomic_write_text(report, text)
    progress(f"report: {report}")
    return Reproduction(out, size, report, seconds, ran)


# --- the results table of tutorials/README.md, written from the stored reports -------------------------

#: The rows of the results table in tutorials/README.md: a label and the report quantities it shows
#: (several quantities: their values joined by " / ").
RESULTS_ROWS: tuple[tuple[str, tuple[str, ...]], ...] = (
    ("ρ_VC(μ = 0)", ("rho_VC(mu=0)",)),
    ("ρ_VC(μ = 10)", ("rho_VC(mu=10)",)),
    ("Z at the first jammed state", ("Z at the first jammed state",)),
    ("Z_C at the jamming packing / square-root fit",
     ("Z_C at the jamming packing (with rattlers)", "Z_C fitted, Delta rho_V < 0.26")),
    ("K_U (μ = 0)", ("K_U (mu=0)",)),
    ("K*_C (first jammed state)", ("K*_C: K* at the first jammed state",)),
    ("⟨D²⟩/⟨r²⟩ measured / Eq. 20", ("<D^2>/<r^2> measured (mean)", "<D^2>/<r^2> Eq. 20")),
    ("Cor(D, U), mean over jammed states", ("mean Cor(D,U) over jammed states",)),
    ("Eq. 29 / DEM P* at Δρ_V = 0.1 / 0.3",
     ("P* DEM at Delta rho_V = 0.1: Eq. 29 / DEM", "P* DEM at Delta rho_V = 0.3: Eq. 29 / DEM")),
)

#: The marker block in tutorials/README.md that :func:`results_table` fills.
RESULTS_BLOCK = "reproduce-results"

_REPORT_ROW = re.compile(r"^\| (?P<figure>Fig\.[^|]*) \| (?P<quantity>[^|]+) \| (?P<paper>[^|]+) \| (?P<ours>[^|]+) \|",
                         re.M)
_REPORT_SIZE = re.compile(r"^Size `(?P<size>\w+)`: N = (?P<n>\d+) disks, dρ_V = (?P<d_rho>[\d.]+), "
                          r"(?P<seeds>\d+) seeds?", re.M)
_REPORT_MADE = re.compile(r"^Made by `(?P<command>[^`]+)` with jamkit \S+?(?: on (?P<date>[\d-]+))?; the tutorials "
                          r"ran at\s+commit `(?P<commit>[^`]+)`", re.M)


class ReportColumn(NamedTuple):
    """What :func:`read_report` takes from a ``report.md``: its size, N, seeds, the command and commit
    (and date, when the report states one) it came from, and per quantity the printed paper value and
    jamkit's printed mean (± seed spread), as text: the table copies them, it never rounds again.

    >>> text = ("Size `smoke`: N = 120 disks, dρ_V = 0.02, 1 seed (seeds 0).\\n\\n"
    ...         "Made by `jamkit reproduce --size smoke --out r` with jamkit 0.1.0 on 2026-12-23; the tutorials "
    ...         "ran at commit `abc` and took 0.5 min\\n\\n"
    ...         "| Fig. 2, 9 | rho_VC(mu=0) | 0.831 | 0.8069 | -2.9 % | x |\\n")
    >>> col = read_report(text)
    >>> col.size, col.n, col.values["rho_VC(mu=0)"], col.paper["rho_VC(mu=0)"], col.date
    ('smoke', 120, '0.8069', '0.831', '2026-12-23')
    """

    size: str
    n: int
    seeds: int
    command: str
    commit: str
    date: str | None
    values: dict[str, str]
    paper: dict[str, str]


def read_report(text: str) -> ReportColumn:
    """Parse the table "Against the paper" of a ``report.md`` written by :func:`format_report`; raises
    InputError when ``text`` is not such a report."""
    size, made = _REPORT_SIZE.search(text), _REPORT_MADE.search(text)
    rows = list(_REPORT_ROW.finditer(text))
    if size is None or made is None or not rows:
        raise InputError("this is not a report.md written by jamkit reproduce (no size line, provenance line or "
                         "table): give the report.md of a `jamkit reproduce` output directory.")
    values = {m["quantity"].strip(): m["ours"].strip() for m in rows}
    paper = {m["quantity"].strip(): m["paper"].strip() for m in rows}
    return ReportColumn(size["size"], int(size["n"]), int(size["seeds"]), made["command"], made["commit"],
                        made["date"], values, paper)


def results_table(columns: list[ReportColumn], rows=RESULTS_ROWS) -> str:
    """The markdown results table: one column per report (its size, N and seeds), the paper's values, and
    below it where each column came from (command, commit, date). A quantity a report does not have is
    refused (InputError), never left blank.

    >>> col = ReportColumn("smoke", 120, 1, "jamkit reproduce --size smoke", "abc", None, {"x": "0.5"}, {"x": "1"})
    >>> print(results_table([col], rows=(("the x", ("x",)),)))
    | quantity | smoke (N = 120, 1 seed) | paper |
    |---|---|---|
    | the x | 0.5 | 1 |
    <BLANKLINE>
    smoke: `jamkit reproduce --size smoke` at commit `abc` (the report, older than its date line, records no date).
    """
    head = ["quantity"] + [f"{c.size} (N = {c.n}, {c.seeds} seed{'s' * (c.seeds != 1)})" for c in columns] + ["paper"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for label, quantities in rows:
        cells = []
        for c in columns:
            missing = [q for q in quantities if q not in c.values]
            if missing:
                raise InputError(f"the {c.size} report has no row {missing[0]!r}: rerun `jamkit reproduce --size "
                                 f"{c.size}` with this jamkit, or change RESULTS_ROWS.")
            cells.append(" / ".join(c.values[q] for q in quantities))
        papers = list(dict.fromkeys(columns[0].paper[q] for q in quantities)) if columns else []
        lines.append("| " + " | ".join([label, *cells, " / ".join(papers)]) + " |")
    lines.append("")
    for c in columns:
        when = f" on {c.date}" if c.date else " (the report, older than its date line, records no date)"
        lines.append(f"{c.size}: `{c.command}` at commit `{c.commit}`{when}.")
    return "\n".join(lines)


def replace_block(text: str, name: str, body: str) -> str:
    """``text`` with the lines between ``<!-- BEGIN name ... -->`` and ``<!-- END name -->`` replaced by
    ``body``; InputError when the markers are missing or repeated.

    >>> print(replace_block("a\\n<!-- BEGIN t: made by x -->\\nold\\n<!-- END t -->\\nb", "t", "new"))
    a
    <!-- BEGIN t: made by x -->
    new
    <!-- END t -->
    b
    """
    pattern = re.compile(rf"(^<!-- BEGIN {re.escape(name)}\b[^\n]*-->\n)(.*?)(^<!-- END {re.escape(name)} -->)",
                         re.M | re.S)
    found = pattern.findall(text)
    if len(found) != 1:
        raise InputError(f"expected one block <!-- BEGIN {name} ... --> ... <!-- END {name} -->, found {len(found)}.")
    return pattern.sub(lambda m: m.group(1) + body.rstrip("\n") + "\n" + m.group(3), text)


def block_body(text: str, name: str) -> str:
    """The lines inside the marker block ``name`` (see :func:`replace_block`)."""
    m = re.search(rf"^<!-- BEGIN {re.escape(name)}\b[^\n]*-->\n(.*?)^<!-- END {re.escape(name)} -->", text, re.M | re.S)
    if m is None:
        raise InputError(f"no block <!-- BEGIN {name} ... --> ... <!-- END {name} --> in the text.")
    return m.group(1).rstrip("\n")
