"""The classroom page of a run: one self-contained HTML file a teacher opens in any browser.

:func:`view_html` turns a run directory (:mod:`jamkit.runs`) into one HTML string: the data of every
saved state (``packings/state_XXXXX.npz``), the curves of ``states.csv``, a style sheet and a plain
JavaScript player, all inline, so the file needs no network, no server and no library. The page draws,
on an inline ``<canvas>``, the packing of the selected state (disks by species, rattlers in a pale
tint of their species colour with a dashed outline, the container, the force network) and, beside
it, the run's P*(Δρ_V) and Z(Δρ_V) curves with a cursor at the selected state; one
``<input type="range">`` selects the state, *play* and *pause* run through them, and the state's ρ_V,
Δρ_V, Z and P* are shown as text. :func:`write_view` writes the page atomically.

Units: lengths in small-disk diameters d_S, forces in K_n d_S (a force divided by the run's K_n), P*
= P / K_n. Force lines are :func:`jamkit.plot.force_widths` wide (d_S) on ONE reference force for the
whole run, the largest contact force of all its saved states: a line twice as thick carries twice the
force, in any two states, and the scale bar below the packing is that force.

The numbers shown are the state's row of ``states.csv`` (the run's own record, on which its curves are
drawn; a row whose ρ_V is not the packing's is refused), or, for a state without a row, measured on the
packing drawn (:func:`jamkit.measure.measure`; Δρ_V then "–"). A run whose states.csv has no Δρ_V yet
shows "–" and draws its curves against ρ_V.
"""

from __future__ import annotations

import html
import json
import math
import os
import re
from pathlib import Path

import numpy as np

from .errors import InputError, RunDirectoryError
from .io import atomic_write_text, load_packing
from .measure import contacts, measure, rattlers
from .packing import Packing
from .runs import read_states

__all__ = ["COLOURS", "PACKING_SCRIPT", "PAGE_STYLE", "frame_data", "outline_path", "state_text",
           "view_data", "view_html", "write_view"]

#: Decimals kept for lengths in the page's data (d_S): 1e-4 d_S is far below a pixel at any size a
#: screen shows (an N = 2000 state then takes ~170 kB of the page: 21 states, 3.6 MB).
LENGTH_DECIMALS = 4

#: Fill colours of the disks, by kind: 0 small, 1 big, 2 small rattler, 3 big rattler (a pale tint of
#: its species colour, so that species stay readable where every disk is a rattler, e.g. below jamming);
#: ``force`` the force lines, ``cursor`` the marker on the curves.
COLOURS = {"small": "#6baed6", "big": "#fd8d3c", "small_rattler": "#deebf7", "big_rattler": "#fee6ce",
           "force": "#b2182b", "cursor": "#d62728", "outline": "#000000"}

_STATE_FILE = re.compile(r"state_(\d+)\.npz$")


def outline_path(packing: Packing) -> str:
    """The container of ``packing`` as SVG path data in d_S (``M``/``L``/``C``/``Z`` commands): the
    boundary's own region (:meth:`~jamkit.boundary.Boundary.clip_path`), a circle as four cubic Béziers,
    a periodic box as its square. A canvas reads it with ``new Path2D(d)``.

    >>> import jamkit
    >>> p = jamkit.Packing([[0.0, 0.0]], [0.5], boundary=jamkit.PeriodicBox(side=2.0))
    >>> outline_path(p)
    'M 0 0 L 2 0 L 2 2 L 0 2 Z'
    """
    from matplotlib.path import Path as MplPath
    from matplotlib.transforms import IdentityTransform

    patch = packing.boundary.clip_path(IdentityTransform())
    path = patch.get_path().transformed(patch.get_patch_transform())
    letter = {MplPath.MOVETO: "M", MplPath.LINETO: "L", MplPath.CURVE3: "Q", MplPath.CURVE4: "C"}
    parts = []
    for vertices, code in path.iter_segments(simplify=False, curves=True):
        if code == MplPath.CLOSEPOLY:
            parts.append("Z")
            continue
        numbers = " ".join(_num(v) for v in np.asarray(vertices, float).ravel())
        parts.append(f"{letter[code]} {numbers}")
    return " ".join(parts)


def _num(v: float) -> str:
    """A length for the page: LENGTH_DECIMALS decimals, no trailing zeros ('-0' as '0')."""
    text = f"{round(float(v), LENGTH_DECIMALS):.{LENGTH_DECIMALS}f}".rstrip("0").rstrip(".")
    return "0" if text in ("-0", "") else text


def _rounded(a) -> list[float]:
    return [float(x) for x in np.round(np.asarray(a, float), LENGTH_DECIMALS)]


def frame_data(packing: Packing, force_scale: float) -> dict:
    """One packing as the page draws it (JSON-ready; lengths in d_S, forces in K_n d_S).

    ``x``, ``y``, ``r``: every disk and, in a periodic box, the images that cross the box edges
    (:meth:`~jamkit.boundary.Boundary.images`); ``kind`` per drawn disk: 0 small, 1 big, 2 small
    rattler, 3 big rattler (:func:`jamkit.measure.rattlers`; a disk is small when its radius is the
    smallest). ``lines``: one ``[x0, y0, x1, y1, width]`` per force line, a disk-disk contact from
    centre to centre (across a periodic edge from each end), a wall contact from the centre to the
    contact point at r - u/2; width = :func:`jamkit.plot.force_widths` of |f_n| / K_n against
    ``force_scale`` (K_n d_S). ``outline``: :func:`outline_path`; ``clip``: whether the disks are drawn
    clipped to it (periodic images); ``periodic``: the outline is no wall (drawn dashed).

    >>> import jamkit
    >>> w = jamkit.CircularWall(radius=1.3)
    >>> p = jamkit.Packing([[-0.45, 0], [0.45, 0]], [0.5, 0.7], boundary=w, law=jamkit.LinearContact(kn=1e4))
    >>> f = frame_data(p, force_scale=0.3)
    >>> f["kind"], [round(v, 4) for v in f["lines"][0]]  # one contact each: both disks are rattlers
    ([2, 3], [-0.45, 0.0, 0.45, 0.0, 0.1])
    """
    from .plot import force_widths  # matplotlib: imported when a page is built, not with the command line

    if not isinstance(packing, Packing):
        raise InputError(f"frame_data needs a jamkit.Packing, got {type(packing).__name__}.")
    if not (isinstance(force_scale, (int, float)) and math.isfinite(force_scale) and force_scale > 0):
        raise InputError(f"force_scale is a reference force in K_n d_S and must be positive, got {force_scale!r}.")
    p = packing
    pos, r, b = p.positions, p.radii, p.boundary
    c = contacts(p)
    small = r <= r.min() * (1 + 1e-9)
    kind = np.where(small, 0, 1) + 2 * rattlers(p, c)
    images = b.images(pos, r)
    i, j = c.pairs[:, 0], c.pairs[:, 1]
    a_pts, b_pts, fs = [pos[i]], [pos[i] + c.branch], [c.fn]
    # Across a periodic edge the line from i leaves the box: draw the one from j as well (clipped).
    cross = np.any(np.abs(pos[i] + c.branch - pos[j]) > 1e-9 * b.size, axis=1)
    if cross.any():
        a_pts.append(pos[j[cross]])
        b_pts.append(pos[j[cross]] - c.branch[cross])
        fs.append(c.fn[cross])
    k = c.wall_index
    a_pts.append(pos[k])
    b_pts.append(pos[k] + (r[k] - 0.5 * c.wall_u)[:, None] * c.wall_normal)
    fs.append(c.wall_fn)
    f = np.concatenate(fs) / p.law.kn
    carry = f > 0
    seg = np.column_stack((np.concatenate(a_pts), np.concatenate(b_pts)))[carry]
    width = force_widths(f[carry], float(force_scale))
    lines = np.column_stack((np.round(seg, LENGTH_DECIMALS), np.round(width, 5)))
    return {"x": _rounded(images.centres[:, 0]), "y": _rounded(images.centres[:, 1]), "r": _rounded(r[images.index]),
            "kind": [int(v) for v in kind[images.index]], "lines": lines.tolist(), "outline": outline_path(p),
            "clip": bool(images.clip), "periodic": bool(b.cell().periodic)}


def state_text(rho_v: float, delta_rho_v: float | None, z: float, p_star: float) -> dict[str, str]:
    """The numbers of a state as the page prints them: ρ_V to 5 decimals, Δρ_V to 4 significant digits
    ('–' when the run has no jamming point yet), Z to 3 decimals, P* = P / K_n to 4 significant digits.

    >>> state_text(0.84, 0.0125, 4.05, 1.23456e-3)
    {'rho_v': '0.84000', 'delta_rho_v': '0.0125', 'z': '4.050', 'p_star': '1.235e-03'}
    >>> state_text(0.8, None, 0.0, 0.0)["delta_rho_v"]
    '–'
    """
    delta = "–" if delta_rho_v is None or not math.isfinite(delta_rho_v) else f"{delta_rho_v:.4g}"
    return {"rho_v": f"{rho_v:.5f}", "delta_rho_v": delta, "z": f"{z:.3f}", "p_star": f"{p_star:.3e}"}


def _state_files(rundir: Path) -> list[tuple[int, Path]]:
    if not rundir.is_dir():
        raise RunDirectoryError(f"run directory {str(rundir)!r} does not exist; pass a directory that "
                                "'jamkit compress' wrote.")
    files = sorted((int(m.group(1)), f) for f in (rundir / "packings").glob("state_*.npz")
                   if (m := _STATE_FILE.search(f.name)))
    if not files:
        raise RunDirectoryError(f"{str(rundir)!r} holds no saved states (packings/state_XXXXX.npz); is it a "
                                "jamkit run directory, and has the run recorded a state yet?")
    return files


def _read_csv(rundir: Path) -> dict[str, np.ndarray] | None:
    """The run's states.csv columns (None without the file); refuses one without rho_v, p_star or z."""
    states = rundir / "states.csv"
    if not states.is_file():
        return None
    cols = read_states(states)
    if not all(k in cols for k in ("index", "rho_v", "p_star", "z")):
        raise RunDirectoryError(f"{str(states)!r} lacks index, rho_v, p_star or z; it was not written by jamkit.")
    return cols


def _curves(cols: dict[str, np.ndarray] | None) -> dict:
    """The run's P* and Z against Δρ_V (ρ_V when the run has no Δρ_V yet), finite rows sorted by x."""
    if cols is None:
        return {"x": [], "p_star": [], "z": [], "xlabel": "ρ_V"}
    delta = cols.get("delta_rho_v")
    have = delta is not None and bool(np.any(np.isfinite(delta)))
    x = delta if have else cols["rho_v"]
    ok = np.isfinite(x) & np.isfinite(cols["p_star"]) & np.isfinite(cols["z"])
    order = np.argsort(x[ok], kind="stable")
    return {"x": [float(v) for v in x[ok][order]], "p_star": [float(v) for v in cols["p_star"][ok][order]],
            "z": [float(v) for v in cols["z"][ok][order]], "xlabel": "Δρ_V" if have else "ρ_V"}


def _numbers(index: int, p: Packing, cols: dict[str, np.ndarray] | None, where: Path) -> dict:
    """ρ_V, Δρ_V, Z, P* of saved state ``index``: its states.csv row (the run's own record, which its
    curves and protocol define: the affine protocols' P* is the stress pressure), else measured on the
    packing (Δρ_V then unknown). A row whose ρ_V is not the packing's is refused: the files disagree."""
    rows = [] if cols is None else np.flatnonzero(cols["index"] == index)
    if len(rows) == 0:
        m = measure(p)
        return {"rho_v": float(m["rho_v"]), "delta_rho_v": None, "z": float(m["z"]), "p_star": float(m["p_star"])}
    k = int(rows[-1])
    if not math.isclose(cols["rho_v"][k], p.rho_v, rel_tol=1e-9):
        raise RunDirectoryError(f"states.csv of {str(where)!r} gives rho_V = {cols['rho_v'][k]!r} for state {index}, "
                                f"but packings/state_{index:05d}.npz has {p.rho_v!r}: the files are from different "
                                "runs; rewrite them with jamkit compress --resume.")
    delta = cols["delta_rho_v"][k] if "delta_rho_v" in cols else math.nan
    return {"rho_v": float(cols["rho_v"][k]), "delta_rho_v": float(delta) if math.isfinite(delta) else None,
            "z": float(cols["z"][k]), "p_star": float(cols["p_star"][k])}


def view_data(rundir: str | os.PathLike, *, every: int = 1) -> dict:
    """Everything the page shows, JSON-ready: ``states`` (one per saved state, in index order: its
    ``index``, :func:`frame_data` drawing, raw numbers ``rho_v``, ``delta_rho_v`` (None without a
    jamming point), ``z``, ``p_star`` and their :func:`state_text`), ``curves`` (x = Δρ_V or ρ_V,
    P*, Z of states.csv), ``force_scale`` (K_n d_S, one for the run: its largest contact force),
    ``limits`` (lo, hi in d_S: the largest container), the drawing constants and a ``title``.

    ``every`` = K keeps every K-th saved state (the first, the K+1-th, ...; a page of an N = 2000 run
    grows by ~170 kB per state). Raises :class:`~jamkit.errors.RunDirectoryError` when ``rundir`` is no
    run directory or holds no saved state.
    """
    from .plot import FORCE_MAX_WIDTH, FORCE_REF_WIDTH, max_force

    if isinstance(every, bool) or not isinstance(every, int) or every < 1:
        raise InputError(f"every must be a positive integer (keep every K-th saved state), got {every!r}.")
    rundir = Path(rundir)
    files = _state_files(rundir)[::every]
    packings = [load_packing(f) for _, f in files]
    cols = _read_csv(rundir)
    kns = {p.law.kn for p in packings}
    if len(kns) != 1:
        raise RunDirectoryError(f"the states of {str(rundir)!r} have different K_n ({sorted(kns)}); one run has one.")
    # One reference force for every state: the largest of the run (K_n d_S), so no line is wider than
    # the scale bar says unless it is the run's strongest; 1 when nothing carries force.
    force_scale = max(max_force(p) for p in packings) or 1.0  # max_force is already in K_n d_S
    limits = [float(min(p.boundary.cell().lo for p in packings)), float(max(p.boundary.cell().hi for p in packings))]
    states = []
    for (index, _), p in zip(files, packings):
        num = _numbers(index, p, cols, rundir)
        states.append({"index": index, **num, "text": state_text(**num), "frame": frame_data(p, force_scale)})
    p0 = packings[0]
    delta = None if cols is None else cols.get("delta_rho_v")
    known = delta is not None and bool(np.isfinite(delta).any())
    rho_vc = float(np.median((cols["rho_v"] - delta)[np.isfinite(delta)])) if known else None  # for the title
    radii = np.concatenate([p.radii for p in packings])
    title = (f"{rundir.resolve().name}: N = {p0.n}, μ = {p0.law.mu:g}, K_n = {p0.law.kn:g}, "
             f"{p0.boundary.kind} boundary" + ("" if rho_vc is None else f", ρ_VC = {rho_vc:.5f}"))
    return {"title": title, "states": states, "curves": _curves(cols), "force_scale": force_scale,
            "limits": limits, "ref_width": FORCE_REF_WIDTH,
            "max_width": FORCE_MAX_WIDTH, "colours": COLOURS,
            "radii": [float(radii.min()), float(radii.max())]}


def _json_for_script(data: dict) -> str:
    """JSON safe inside a <script> element: no NaN (JSON has none) and no '<' (no '</script>')."""
    return json.dumps(data, allow_nan=False, ensure_ascii=False, separators=(",", ":")).replace("<", "\\u003c")


#: The style sheet of the view and lab pages.
PAGE_STYLE = """
body { font-family: system-ui, sans-serif; margin: 1em; color: #222; background: #fff; }
h1 { font-size: 1.2em; font-weight: 600; }
.row { display: flex; flex-wrap: wrap; gap: 1em; align-items: flex-start; }
canvas { border: 1px solid #ccc; background: #fff; }
.numbers { font-size: 1.05em; margin: 0.5em 0; }
.numbers span.value { font-family: ui-monospace, monospace; margin-right: 1.2em; }
.controls { margin: 0.5em 0; display: flex; gap: 0.6em; align-items: center; }
.controls input[type=range] { width: 28em; }
.legend { font-size: 0.9em; margin: 0.4em 0; }
.swatch { display: inline-block; width: 0.9em; height: 0.9em; border: 1px solid #404040; border-radius: 50%;
          vertical-align: middle; margin: 0 0.25em 0 0.8em; }
.swatch.rattler { border-style: dashed; }
.bar { display: inline-block; width: 2.5em; height: 0.3em; vertical-align: middle; margin: 0 0.3em 0 0.8em; }
.error { color: #b00020; font-weight: 600; }
""".strip()

#: Plain JavaScript shared by the view and lab pages: ``drawPacking(canvas, frame, limits, style)``
#: draws a :func:`frame_data` frame in the square ``limits`` (d_S) with ``style`` = {colours, ref_width,
#: force_scale}, and ``drawCurve(canvas, xs, ys, cx, cy, xlabel, ylabel, colours)`` a curve with a
#: cursor at (cx, cy).
PACKING_SCRIPT = r"""
"use strict";
var KIND_COLOUR = ["small", "big", "small_rattler", "big_rattler"];
function drawPacking(canvas, frame, limits, style) {
  var ctx = canvas.getContext("2d");
  var W = canvas.width, H = canvas.height;
  ctx.setTransform(1, 0, 0, 1, 0, 0);
  ctx.fillStyle = "#ffffff";
  ctx.fillRect(0, 0, W, H);
  var lo = limits[0], hi = limits[1], span = hi - lo;
  var margin = 0.03 * span, barRoom = 0.08 * span;
  var s = Math.min(W / (span + 2 * margin), H / (span + 2 * margin + barRoom));
  // data (d_S, y up) -> pixels (y down)
  ctx.setTransform(s, 0, 0, -s, (margin - lo) * s, (hi + margin) * s);
  var outline = new Path2D(frame.outline);
  var colours = style.colours, k, kind;
  ctx.save();
  if (frame.clip) { ctx.clip(outline); }
  // one path per kind of disk, filled and stroked once: a few draw calls whatever N
  ctx.lineWidth = Math.min(0.8 / s, 0.03);  // at most 0.8 px, and at most 3 % of d_S when disks are small
  ctx.strokeStyle = "#404040";
  for (kind = 0; kind < 4; kind++) {
    ctx.beginPath();
    for (k = 0; k < frame.x.length; k++) {
      if (frame.kind[k] !== kind) { continue; }
      ctx.moveTo(frame.x[k] + frame.r[k], frame.y[k]);
      ctx.arc(frame.x[k], frame.y[k], frame.r[k], 0, 2 * Math.PI);
    }
    ctx.fillStyle = colours[KIND_COLOUR[kind]];
    ctx.fill();
    ctx.setLineDash(kind >= 2 ? [3 / s, 2 / s] : []);
    ctx.stroke();
  }
  ctx.restore();
  // force lines as filled bars of their own width (d_S), all in one path
  ctx.save();
  ctx.clip(outline);
  ctx.setLineDash([]);
  ctx.beginPath();
  for (k = 0; k < frame.lines.length; k++) {
    var l = frame.lines[k], dx = l[2] - l[0], dy = l[3] - l[1], len = Math.sqrt(dx * dx + dy * dy);
    if (!(len > 0)) { continue; }
    var tx = -dy / len * 0.5 * l[4], ty = dx / len * 0.5 * l[4];
    ctx.moveTo(l[0] + tx, l[1] + ty);
    ctx.lineTo(l[2] + tx, l[3] + ty);
    ctx.lineTo(l[2] - tx, l[3] - ty);
    ctx.lineTo(l[0] - tx, l[1] - ty);
    ctx.closePath();
  }
  ctx.fillStyle = colours.force;
  ctx.fill();
  ctx.restore();
  ctx.lineWidth = 1.5 / s;
  ctx.strokeStyle = colours.outline;
  ctx.setLineDash(frame.periodic ? [6 / s, 4 / s] : []);
  ctx.stroke(outline);
  ctx.setLineDash([]);
  // the force scale bar: a line of the reference force, below the container
  var y = lo - margin - 0.5 * barRoom;
  ctx.beginPath();
  ctx.strokeStyle = colours.force;
  ctx.lineWidth = style.ref_width;
  ctx.moveTo(lo, y);
  ctx.lineTo(lo + 0.15 * span, y);
  ctx.stroke();
  ctx.setTransform(1, 0, 0, 1, 0, 0);
  ctx.fillStyle = "#222222";
  ctx.font = "12px sans-serif";
  ctx.textBaseline = "middle";
  ctx.fillText("|f| = " + style.force_scale.toPrecision(3) + " K_n d_S",
               (margin + 0.17 * span) * s, (hi + margin - y) * s);
}
function niceTicks(lo, hi, count) {
  if (!(hi > lo)) { return [lo]; }
  var raw = (hi - lo) / count, mag = Math.pow(10, Math.floor(Math.log10(raw))), f = raw / mag;
  var step = (f < 1.5 ? 1 : f < 3 ? 2 : f < 7 ? 5 : 10) * mag, out = [];
  for (var t = Math.ceil(lo / step) * step; t <= hi + 1e-9 * step; t += step) { out.push(t); }
  return out;
}
function tickLabel(t) {
  var a = Math.abs(t);
  if (a === 0 || a < 1e-12) { return "0"; }
  return (a >= 1e-2 && a < 1e4) ? String(Number(t.toPrecision(3))) : t.toExponential(1);
}
function drawCurve(canvas, xs, ys, cx, cy, xlabel, ylabel, colours) {
  var ctx = canvas.getContext("2d");
  var W = canvas.width, H = canvas.height, L = 62, R = 12, T = 12, B = 38;
  ctx.setTransform(1, 0, 0, 1, 0, 0);
  ctx.fillStyle = "#ffffff";
  ctx.fillRect(0, 0, W, H);
  var all_x = xs.concat(isFinite(cx) ? [cx] : []), all_y = ys.concat(isFinite(cy) ? [cy] : []);
  if (all_x.length === 0) { return; }
  var x0 = Math.min.apply(null, all_x), x1 = Math.max.apply(null, all_x);
  var y0 = Math.min.apply(null, all_y), y1 = Math.max.apply(null, all_y);
  if (x1 === x0) { x0 -= 0.5; x1 += 0.5; }
  if (y1 === y0) { y0 -= 0.5; y1 += 0.5; }
  var px = function (x) { return L + (x - x0) / (x1 - x0) * (W - L - R); };
  var py = function (y) { return H - B - (y - y0) / (y1 - y0) * (H - T - B); };
  ctx.strokeStyle = "#888888";
  ctx.lineWidth = 1;
  ctx.strokeRect(L, T, W - L - R, H - T - B);
  ctx.fillStyle = "#222222";
  ctx.font = "11px sans-serif";
  ctx.textAlign = "center";
  ctx.textBaseline = "top";
  niceTicks(x0, x1, 4).forEach(function (t) { ctx.fillText(tickLabel(t), px(t), H - B + 4); });
  ctx.fillText(xlabel, L + (W - L - R) / 2, H - 16);
  ctx.textAlign = "right";
  ctx.textBaseline = "middle";
  niceTicks(y0, y1, 4).forEach(function (t) { ctx.fillText(tickLabel(t), L - 4, py(t)); });
  ctx.save();
  ctx.translate(12, T + (H - T - B) / 2);
  ctx.rotate(-Math.PI / 2);
  ctx.textAlign = "center";
  ctx.fillText(ylabel, 0, 0);
  ctx.restore();
  ctx.strokeStyle = "#000000";
  ctx.beginPath();
  for (var k = 0; k < xs.length; k++) {
    if (k === 0) { ctx.moveTo(px(xs[k]), py(ys[k])); } else { ctx.lineTo(px(xs[k]), py(ys[k])); }
  }
  ctx.stroke();
  ctx.fillStyle = "#000000";
  for (k = 0; k < xs.length; k++) { ctx.fillRect(px(xs[k]) - 1.5, py(ys[k]) - 1.5, 3, 3); }
  if (isFinite(cx) && isFinite(cy)) {
    ctx.strokeStyle = colours.cursor;
    ctx.globalAlpha = 0.4;
    ctx.beginPath();
    ctx.moveTo(px(cx), T);
    ctx.lineTo(px(cx), H - B);
    ctx.stroke();
    ctx.globalAlpha = 1;
    ctx.fillStyle = colours.cursor;
    ctx.beginPath();
    ctx.arc(px(cx), py(cy), 5, 0, 2 * Math.PI);
    ctx.fill();
  }
}
"""

_VIEW_SCRIPT = r"""
(function () {
  var data = JSON.parse(document.getElementById("jamkit-data").textContent);
  var range = document.getElementById("state");
  var packing = document.getElementById("packing");
  var pCurve = document.getElementById("curve-p"), zCurve = document.getElementById("curve-z");
  var style = {colours: data.colours, ref_width: data.ref_width, force_scale: data.force_scale};
  var timer = null;
  function show(k) {
    var st = data.states[k];
    ["rho_v", "delta_rho_v", "z", "p_star"].forEach(function (key) {
      document.getElementById(key).textContent = st.text[key];
    });
    document.getElementById("state-index").textContent = String(st.index);
    document.getElementById("state-count").textContent = (k + 1) + " of " + data.states.length;
    drawPacking(packing, st.frame, data.limits, style);
    var cx = data.curves.xlabel === "Δρ_V" ? st.delta_rho_v : st.rho_v;
    if (cx === null) { cx = NaN; }
    drawCurve(pCurve, data.curves.x, data.curves.p_star, cx, st.p_star, data.curves.xlabel, "P* = P / K_n",
              data.colours);
    drawCurve(zCurve, data.curves.x, data.curves.z, cx, st.z, data.curves.xlabel, "Z", data.colours);
    document.body.setAttribute("data-shown", String(k));
  }
  function step() {
    var k = (Number(range.value) + 1) % data.states.length;
    range.value = String(k);
    show(k);
  }
  function pause() {
    if (timer !== null) { clearInterval(timer); timer = null; }
    document.getElementById("play").disabled = false;
    document.getElementById("pause").disabled = true;
  }
  range.addEventListener("input", function () { show(Number(range.value)); });
  document.getElementById("play").addEventListener("click", function () {
    if (timer === null) { timer = setInterval(step, 1000 / data.fps); }
    document.getElementById("play").disabled = true;
    document.getElementById("pause").disabled = false;
  });
  document.getElementById("pause").addEventListener("click", pause);
  pause();
  show(Number(range.value));
})();
"""

_VIEW_TEMPLATE = """<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<title>{title}</title>
<style>
{style}
</style>
</head>
<body>
<h1>{title}</h1>
<div class="controls">
  <button id="play" type="button">play</button>
  <button id="pause" type="button">pause</button>
  <input id="state" type="range" min="0" max="{last}" step="1" value="0" aria-label="state">
  <span>state <span id="state-index"></span> (<span id="state-count"></span>)</span>
</div>
<div class="numbers">
  ρ<sub>V</sub> = <span class="value" id="rho_v"></span>
  Δρ<sub>V</sub> = <span class="value" id="delta_rho_v"></span>
  Z = <span class="value" id="z"></span>
  P* = <span class="value" id="p_star"></span>
</div>
<div class="row">
  <div>
    <canvas id="packing" width="640" height="690"></canvas>
    <div class="legend">
      <span class="swatch" style="background:{c[small]}"></span>small, r = {r_small:g} d<sub>S</sub>
      <span class="swatch" style="background:{c[big]}"></span>big, r = {r_big:g} d<sub>S</sub>
      <span class="swatch rattler" style="background:{c[small_rattler]}"></span><span
        class="swatch rattler" style="background:{c[big_rattler]}"></span>rattlers (pale, dashed)
      <br><span class="bar" style="background:{c[force]}"></span>normal force, width ∝ |f| on one scale for
      the whole run: the bar below the packing is |f| = {force_scale:.3g} K<sub>n</sub> d<sub>S</sub>
      (widths capped at {cap:g}×)
    </div>
  </div>
  <div>
    <canvas id="curve-p" width="420" height="300"></canvas><br>
    <canvas id="curve-z" width="420" height="300"></canvas>
  </div>
</div>
<p class="legend">Units: lengths in small-disk diameters d<sub>S</sub>, forces in K<sub>n</sub> d<sub>S</sub>,
P* = P / K<sub>n</sub>; Δρ<sub>V</sub> = ρ<sub>V</sub> − ρ<sub>VC</sub>. Written by jamkit view.</p>
<script type="application/json" id="jamkit-data">{data}</script>
<script>
{packing_script}
{view_script}
</script>
</body>
</html>
"""


def view_html(rundir: str | os.PathLike, *, fps: float = 2.0, every: int = 1) -> str:
    """The classroom page of the run directory ``rundir`` as one self-contained HTML string (see the
    module docstring); ``fps`` states per second while playing, every ``every``-th saved state
    (:func:`view_data`).

    >>> import tempfile, pathlib, jamkit
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     d = pathlib.Path(tmp)
    ...     w = jamkit.CircularWall(radius=1.3)
    ...     jamkit.save_packing(jamkit.Packing([[-0.45, 0], [0.45, 0]], [0.5, 0.7], boundary=w),
    ...                         d / "packings" / "state_00000.npz")
    ...     page = view_html(d)
    >>> page.startswith("<!DOCTYPE html>"), 'type="range"' in page, "http" in page
    (True, True, False)
    """
    if not (isinstance(fps, (int, float)) and math.isfinite(fps) and fps > 0):
        raise InputError(f"fps must be a positive number of states per second, got {fps!r}.")
    data = view_data(rundir, every=every)
    data["fps"] = float(fps)
    cap = data["max_width"] / data["ref_width"]
    return _VIEW_TEMPLATE.format(title=html.escape(data["title"]), style=PAGE_STYLE, last=len(data["states"]) - 1,
                                 c=COLOURS, r_small=data["radii"][0], r_big=data["radii"][1],
                                 force_scale=data["force_scale"], cap=cap,
                                 data=_json_for_script(data), packing_script=PACKING_SCRIPT, view_script=_VIEW_SCRIPT)


def write_view(rundir: str | os.PathLike, out: str | os.PathLike | None = None, *, fps: float = 2.0,
               every: int = 1) -> Path:
    """Write :func:`view_html` of ``rundir`` to ``out`` (default ``rundir/view.html``) atomically (a
    temporary file renamed when complete: a reader never sees half a page); return the file."""
    page = view_html(rundir, fps=fps, every=every)
    out = Path(rundir) / "view.html" if out is None else Path(out)
    atomic_write_text(out, page)
    return out
