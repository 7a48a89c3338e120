"""The classroom page's builder (jamkit.view), without a browser: what goes into the one HTML file.

Run directories here are built by hand (packings saved where a run saves them, states.csv written out),
so every number the page must show is known from the geometry: overlaps u = r_i + r_j - d give forces
K_n u, a disk pressed into the wall by u gives K_n u on the wall, P* = sum f_wall / (2 pi R K_n).
The browser half (the page actually running) is tests/test_browser.py.
"""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import numpy as np
import pytest

import jamkit
from jamkit.cli import main
from jamkit.errors import InputError, RunDirectoryError
from jamkit.plot import FORCE_REF_WIDTH
from jamkit.scenarios import dense
from jamkit.view import frame_data, outline_path, view_data, view_html, write_view

R = 2.0


def _wall_pair(u: float, kn: float = 1.0) -> jamkit.Packing:
    """Two small disks on the x axis, each pressed into the circular wall (radius R) by ``u``; no pair contact."""
    x = R - 0.5 + u
    return jamkit.Packing([[-x, 0.0], [x, 0.0]], [0.5, 0.5], boundary=jamkit.CircularWall(radius=R),
                          law=jamkit.LinearContact(kn=kn))


def _pair(u: float, kn: float = 1.0, radius: float = 3.0) -> jamkit.Packing:
    """A small and a big disk overlapping by ``u`` in the middle of a large circle (no wall contact)."""
    d = 0.5 + 0.7 - u
    return jamkit.Packing([[-d / 2, 0.0], [d / 2, 0.0]], [0.5, 0.7], boundary=jamkit.CircularWall(radius=radius),
                          law=jamkit.LinearContact(kn=kn))


def _rundir(d: Path, packings, csv_rows: list[str] | None = None, indices=None) -> Path:
    for k, p in zip(indices or range(len(packings)), packings):
        jamkit.save_packing(p, d / "packings" / f"state_{k:05d}.npz")
    if csv_rows is not None:
        (d / "states.csv").write_text("index,rho_v,delta_rho_v,z,p_star\n" + "".join(r + "\n" for r in csv_rows))
    return d


def _page_data(page: str) -> dict:
    m = re.search(r'<script type="application/json" id="jamkit-data">(.*?)</script>', page, re.S)
    assert m, "the page has no inline data block"
    return json.loads(m.group(1))


def test_the_page_is_one_file_that_needs_no_network(tmp_path):
    # Defect: a CDN <script src=...>, a linked style sheet or an image fetched from a URL.
    page = view_html(_rundir(tmp_path, [_pair(0.1), _pair(0.2)]))
    assert "http:" not in page and "https:" not in page and "//cdn" not in page
    assert not re.search(r"<(script|img|iframe|link)[^>]*\b(src|href)=", page, re.I)
    assert page.count("<script") == 2 and page.count("</script>") == 2  # the data block and the player
    assert '<input id="state" type="range" min="0" max="1"' in page
    assert 'id="play"' in page and 'id="pause"' in page and "<canvas" in page


def test_states_are_the_saved_files_in_index_order(tmp_path):
    # Defect: states in directory order or sorted as text (state_10 before state_9), or one left out.
    packings = [_pair(u) for u in (0.05, 0.1, 0.15)]
    d = _rundir(tmp_path, packings, indices=[12, 3, 7])
    data = view_data(d)
    assert [s["index"] for s in data["states"]] == [3, 7, 12]
    # state 3 is the second packing saved (u = 0.1): its one force line carries K_n u, checked by width
    assert [s["frame"]["lines"][0][4] for s in data["states"]] == pytest.approx(
        [FORCE_REF_WIDTH * u / 0.15 for u in (0.1, 0.15, 0.05)], abs=1e-5)


def test_every_keeps_every_kth_saved_state(tmp_path):
    # Defect: every ignored, or counting from the second state.
    d = _rundir(tmp_path, [_pair(u) for u in (0.02, 0.04, 0.06, 0.08, 0.1)], indices=[0, 2, 4, 6, 8])
    assert [s["index"] for s in view_data(d, every=2)["states"]] == [0, 4, 8]
    assert 'max="1"' in view_html(d, every=3)  # states 0 and 6
    with pytest.raises(InputError):
        view_data(d, every=0)


@pytest.mark.parametrize("kn", [1.0, 1e4])
def test_one_absolute_force_scale_for_the_whole_run_in_kn_ds(tmp_path, kn):
    # Defects: each state on its own largest force (both lines would be FORCE_REF_WIDTH wide); the scale
    # stated in absolute force units (K_n u = 2000 for K_n = 1e4) instead of K_n d_S.
    data = view_data(_rundir(tmp_path, [_pair(0.1, kn), _pair(0.2, kn)]))
    assert data["force_scale"] == pytest.approx(0.2)  # the densest state's force, K_n u / K_n = u
    widths = [s["frame"]["lines"][0][4] for s in data["states"]]
    assert widths == pytest.approx([FORCE_REF_WIDTH / 2, FORCE_REF_WIDTH], abs=1e-5)
    assert "|f| = 0.2 K<sub>n</sub> d<sub>S</sub>" in view_html(tmp_path)


def test_wall_contacts_are_force_lines_to_the_contact_point(tmp_path):
    # Defect: wall forces left out of the network (or drawn to the centre of the container).
    f = view_data(_rundir(tmp_path, [_wall_pair(0.1)]))["states"][0]["frame"]
    ends = sorted(round(abs(line[2]), 4) for line in f["lines"])
    assert ends == [R + 0.05, R + 0.05]  # the middle of the overlap: r - u/2 from the centre (Eq. 2)


def test_rattlers_are_distinct_and_keep_their_species(tmp_path):
    # Defect: every rattler one grey (below jamming, where all disks are rattlers, no species would show),
    # or rattlers not marked at all.
    lone = jamkit.Packing([[-1.0, 0.0], [1.0, 0.0]], [0.5, 0.7], boundary=jamkit.CircularWall(radius=3.0))
    assert frame_data(lone, 1.0)["kind"] == [2, 3]  # all rattlers (no contact), both species still seen
    p = dense(40, 0.82, seed=1, kernel="numpy")  # a jammed packing with a few rattlers
    rat, big = jamkit.rattlers(p), p.radii > p.radii.min()
    assert 0 < rat.sum() < p.n and big.any() and (~big & ~rat).any()  # the premise: all kinds but one occur
    assert frame_data(p, 1.0)["kind"] == (big + 2 * rat).tolist()


def test_the_numbers_shown_are_the_runs_record_of_each_state(tmp_path):
    # Defects: the numbers of another state's row (rows looked up by position, not by index), Delta
    # rho_V dropped. The rows' P* and Z are the run's (an affine run's P* is its stress pressure), not
    # re-measured, so that text, cursor and curve agree.
    rows = ["3,0.125,0.025,4.5,0.0123", "0,0.125,-0.5,1.25,0.0"]
    d = _rundir(tmp_path, [_wall_pair(0.1), _wall_pair(0.05)], rows, indices=[3, 0])
    states = view_data(d)["states"]
    assert [s["text"] for s in states] == [
        {"rho_v": "0.12500", "delta_rho_v": "-0.5", "z": "1.250", "p_star": "0.000e+00"},
        {"rho_v": "0.12500", "delta_rho_v": "0.025", "z": "4.500", "p_star": "1.230e-02"}]


def test_a_state_without_a_row_is_measured_on_its_packing(tmp_path):
    # Two disks pressed into the wall by u: rho_V = 2 pi 0.25 / (pi R^2), Z = 0 (no disk-disk contact),
    # P* = 2 K_n u / (2 pi R K_n). Defects: P* not reduced by K_n, the wall force left out.
    d = _rundir(tmp_path, [_wall_pair(0.1, kn=50.0), _wall_pair(0.05, kn=50.0)], ["0,0.125,0.025,0.0,0.0159"])
    late = view_data(d)["states"][1]
    assert late["text"] == {"rho_v": "0.12500", "delta_rho_v": "–", "z": "0.000",
                            "p_star": f"{2 * 0.05 / (2 * math.pi * R):.3e}"}


def test_a_row_of_another_run_is_refused(tmp_path):
    # Defect: a states.csv from another run silently shown beside these packings.
    d = _rundir(tmp_path, [_wall_pair(0.1)], ["0,0.7,0.02,4.0,0.01"])
    with pytest.raises(RunDirectoryError, match="different runs"):
        view_data(d)


def test_curves_come_from_states_csv_sorted_and_finite(tmp_path):
    # Defect: NaN rows (an unjammed start without Delta rho_V) passed to the page, or unsorted x.
    rows = ["0,0.80,,0,0", "1,0.86,0.02,4.1,0.002", "2,0.83,-0.01,0,0"]
    data = view_data(_rundir(tmp_path, [_pair(0.1)], rows, indices=[5]))
    assert data["curves"] == {"x": [-0.01, 0.02], "p_star": [0.0, 0.002], "z": [0.0, 4.1], "xlabel": "Δρ_V"}
    no_delta = view_data(_rundir(tmp_path / "b", [_pair(0.1)], ["0,0.80,,0,0", "1,0.78,,0,0"], indices=[5]))
    assert no_delta["curves"]["x"] == [0.78, 0.80] and no_delta["curves"]["xlabel"] == "ρ_V"
    assert no_delta["states"][0]["text"]["delta_rho_v"] == "–"


def test_outline_is_the_boundary_itself():
    # Defect: the unit circle (patch transform not applied) or a square where the container is a circle.
    for radius in (2.0, 7.5):
        p = jamkit.Packing([[0.0, 0.0]], [0.5], boundary=jamkit.CircularWall(radius=radius))
        numbers = [float(v) for v in re.findall(r"-?\d+(?:\.\d+)?", outline_path(p))]
        pts = np.array(numbers).reshape(-1, 2)
        ends = pts[[0, *range(3, len(pts), 3)]]  # M x y, then each C has two control points and an end point
        assert np.hypot(ends[:, 0], ends[:, 1]) == pytest.approx(radius, abs=1e-4)
        assert len(ends) >= 5


def test_periodic_images_and_lines_across_the_edge():
    # Defect: a disk crossing the box edge drawn once (half of it missing), a contact across the edge
    # drawn once from one end only (it would leave the box).
    p = jamkit.Packing([[0.2, 2.0], [3.9, 2.0]], [0.5, 0.5], boundary=jamkit.PeriodicBox(side=4.0))
    f = frame_data(p, 1.0)
    assert sorted(f["x"]) == pytest.approx([-0.1, 0.2, 3.9, 4.2])
    assert f["clip"] and f["periodic"]
    assert len(f["lines"]) == 2
    for x0, _, x1, _, _ in f["lines"]:
        assert abs(x1 - x0) == pytest.approx(0.3, abs=1e-4)


def test_text_from_the_run_cannot_end_the_script(tmp_path):
    # Defect: json.dumps alone: a run directory named "<!--<script>..." puts the HTML parser of the data
    # block into its escaped state (the page's script never runs); "</script>" would close it early.
    d = tmp_path / "a<!--<script>x"
    page = view_html(_rundir(d, [_pair(0.1)]))
    block = re.search(r'id="jamkit-data">(.*?)</script>', page, re.S).group(1)
    assert "<" not in block
    assert "<title>a&lt;!--&lt;script&gt;x" in page
    assert _page_data(page)["title"].startswith("a<!--<script>x")


def test_write_view_replaces_the_file_whole(tmp_path):
    d = _rundir(tmp_path / "run", [_pair(0.1)])
    out = tmp_path / "page.html"
    out.write_text("old")
    assert write_view(d, out) == out
    assert out.read_text().startswith("<!DOCTYPE html>")
    assert sorted(x.name for x in tmp_path.iterdir()) == ["page.html", "run"]  # no temporary file left
    assert write_view(d).name == "view.html"


@pytest.mark.parametrize("case", ["missing", "empty", "not_a_run"])
def test_not_a_run_directory_is_refused(tmp_path, case):
    d = tmp_path / "d"
    if case != "missing":
        d.mkdir()
    if case == "not_a_run":
        (d / "packings").mkdir()
        (d / "packings" / "notes.txt").write_text("x")
    with pytest.raises(RunDirectoryError):
        view_data(d)


def _cli_case(tmp_path, capsys, argv):
    out = tmp_path / "out"
    out.mkdir(exist_ok=True)
    argv = [a.replace("{out}", str(out)) for a in argv]
    try:
        code = main(argv)
    except SystemExit as exc:  # argparse's refusals
        code = exc.code
    err = capsys.readouterr().err
    return code, err, sorted(out.iterdir())


def _bad_runs(tmp_path) -> dict[str, Path]:
    good = _rundir(tmp_path / "good", [_pair(0.1)], [f"0,{0.74 / 9!r},-0.7,1.0,0.001"])
    cut = _rundir(tmp_path / "cut", [_pair(0.1)])
    (cut / "states.csv").write_text("index,rho_v,delta_rho_v,z,p_star\n0,0.8,0.01,1.0,0.0")
    broken = _rundir(tmp_path / "broken", [_pair(0.1)])
    (broken / "packings" / "state_00001.npz").write_bytes(b"not a zip file")
    empty = tmp_path / "empty"
    empty.mkdir()
    return {"good": good, "cut": cut, "broken": broken, "empty": empty}


CLI_CASES = {
    "missing directory": ["view", "{run:missing}", "--out", "{out}/p.html"],
    "no saved states": ["view", "{run:empty}", "--out", "{out}/p.html"],
    "states.csv cut mid-row": ["view", "{run:cut}", "--out", "{out}/p.html"],
    "damaged state file": ["view", "{run:broken}", "--out", "{out}/p.html"],
    "out is a directory": ["view", "{run:good}", "--out", "{out}"],
    "fps zero": ["view", "{run:good}", "--out", "{out}/p.html", "--fps", "0"],
    "fps not a number": ["view", "{run:good}", "--out", "{out}/p.html", "--fps", "fast"],
    "every zero": ["view", "{run:good}", "--out", "{out}/p.html", "--every", "0"],
    "lab port too large": ["lab", "--port", "70000"],
    "lab port negative": ["lab", "--port", "-1"],
    "lab unknown kernel": ["lab", "--kernel", "gpu"],
    "lab host unknown": ["lab", "--host", "no-such-host.invalid"],
}


@pytest.mark.parametrize("argv", CLI_CASES.values(), ids=CLI_CASES.keys())
def test_bad_input_on_the_command_line_is_one_line_and_exit_2(tmp_path, capsys, argv):
    runs = _bad_runs(tmp_path)
    argv = [re.sub(r"\{run:(\w+)\}", lambda m: str(runs.get(m.group(1), tmp_path / "missing")), a) for a in argv]
    code, err, left = _cli_case(tmp_path, capsys, argv)
    assert code == 2, err
    assert err.startswith("jamkit: error: ") and err.count("\n") == 1 and "Traceback" not in err, err
    assert left == []


def test_the_view_command_writes_the_page(tmp_path, capsys):
    runs = _bad_runs(tmp_path)
    code, _, left = _cli_case(tmp_path, capsys, ["view", str(runs["good"]), "--out", "{out}/p.html"])
    assert code == 0 and [x.name for x in left] == ["p.html"]
    assert _page_data(left[0].read_text())["states"][0]["text"]["delta_rho_v"] == "-0.7"
