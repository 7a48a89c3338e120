"""Pictures: files are written and are real images; bad input raises jamkit errors."""

from __future__ import annotations

import json
import sys

import numpy as np
import pytest

import jamkit
from jamkit.errors import InputError, RunDirectoryError
from jamkit.plot import draw_packing, plot_run, read_states
from jamkit.scenarios import dense, loose

PNG = b"\x89PNG\r\n\x1a\n"


def _is_png(path) -> bool:
    data = path.read_bytes()
    return len(data) > 1000 and data[:8] == PNG


@pytest.mark.parametrize("boundary", ["circle", "periodic"])
@pytest.mark.parametrize("mu", [0.0, 0.5])
def test_draw_packing_writes_png(tmp_path, boundary, mu):
    p = dense(40, 0.88, seed=1, mu=mu, boundary=boundary, kernel="numpy")
    out = draw_packing(p, tmp_path / f"{boundary}_{mu}.png")
    assert out == tmp_path / f"{boundary}_{mu}.png" and _is_png(out)


def test_draw_packing_options_and_formats(tmp_path):
    p = dense(30, 0.86, seed=2, kernel="numpy")
    plain = draw_packing(p, tmp_path / "plain.png", forces=False, rattlers=False, title="plain")
    assert _is_png(plain)
    svg = draw_packing(p, tmp_path / "sub" / "p.svg", dpi=72)
    assert svg.read_text().lstrip().startswith("<?xml")
    # No contacts at all (loose start): still a picture.
    assert _is_png(draw_packing(loose(20, seed=1), tmp_path / "loose.png"))


def test_draw_packing_bad_input(tmp_path):
    p = loose(10, seed=1)
    with pytest.raises(InputError, match="suffix"):
        draw_packing(p, tmp_path / "p.unknown")
    with pytest.raises(InputError, match="Packing"):
        draw_packing(np.zeros((3, 2)), tmp_path / "p.png")
    assert not list(tmp_path.iterdir())


def test_draw_does_not_touch_pyplot(tmp_path):
    draw_packing(loose(10, seed=1), tmp_path / "p.png")
    plot_run(_write_run(tmp_path / "run"))
    if "matplotlib.pyplot" in sys.modules:
        assert sys.modules["matplotlib.pyplot"].get_fignums() == []


def test_periodic_images_of_a_corner_disk():
    pos = np.array([[0.2, 0.3], [2.0, 2.0], [3.9, 2.0]])
    idx, centres, _ = jamkit.PeriodicBox(side=4.0).images(pos, np.array([0.5, 0.5, 0.5]))
    assert sorted(idx.tolist()) == [0, 0, 0, 0, 1, 2, 2]
    corner = centres[idx == 0]
    assert {tuple(np.round(c, 6)) for c in corner} == {(0.2, 0.3), (4.2, 0.3), (0.2, 4.3), (4.2, 4.3)}
    assert np.allclose(centres[idx == 2], [[3.9, 2.0], [-0.1, 2.0]])


# --- plot_run --------------------------------------------------------------------------------------

HEADER = "index,rho_v,delta_rho_v,z,z_no_rattlers,p_star,u_mean,u2_mean,k_star,relax_reason"


def _write_run(d, header=HEADER, k_star=True, meta=None):
    d.mkdir(parents=True, exist_ok=True)
    rows = [header]
    rho_vc = 0.83
    for i, rho in enumerate(np.linspace(0.80, 0.95, 8)):
        dr = rho - rho_vc
        jam = dr >= 0
        u = 0.345 * dr if jam else 0.0
        vals = dict(index=i, rho_v=rho, delta_rho_v=dr, z=3.79 + 4 * np.sqrt(max(dr, 0)) if jam else 2.1,
                    z_no_rattlers="" if not jam else 4.0 + 3 * dr, p_star=0.1 * dr if jam else 0.0, u_mean=u,
                    u2_mean=u * u, k_star=(0.3 + dr if jam else 0.0) if k_star else "", relax_reason="converged")
        rows.append(",".join(str(vals.get(k.strip(), "")) for k in header.split(",")))
    (d / "states.csv").write_text("\n".join(rows) + "\n")
    if meta is not None:
        (d / "run.json").write_text(meta if isinstance(meta, str) else json.dumps(meta))
    return d


def test_plot_run_writes_run_png_with_title(tmp_path):
    d = _write_run(tmp_path / "run", meta={"params": {"n": 500, "mu": 0.1, "protocol": "nonaffine"},
                                           "jamming": {"rho_vc": 0.83}})
    out = plot_run(d)
    assert out == d / "run.png" and _is_png(out)


def test_plot_run_custom_out_no_k_star_and_rho_axis(tmp_path):
    d = _write_run(tmp_path / "a", k_star=False, meta={"n": 100, "mu": 0})
    assert _is_png(plot_run(d, tmp_path / "fig.png"))
    # Without delta_rho_v the x axis falls back to rho_V.
    d2 = _write_run(tmp_path / "b", header="rho_v,z,p_star,u_mean")
    assert plot_run(d2, tmp_path / "b.pdf").read_bytes()[:4] == b"%PDF"


def test_read_states_is_nan_tolerant(tmp_path):
    f = tmp_path / "states.csv"
    f.write_text("rho_v,p_star,relax_reason\n0.8,,converged\n0.9,None,force floor\n1.0,0.05,x\n")
    cols = read_states(f)
    assert cols["rho_v"].tolist() == [0.8, 0.9, 1.0]
    assert np.isnan(cols["p_star"][:2]).all() and cols["p_star"][2] == 0.05
    assert np.isnan(cols["relax_reason"]).all()


def test_plot_run_errors(tmp_path):
    with pytest.raises(RunDirectoryError, match="does not exist"):
        plot_run(tmp_path / "missing")
    (tmp_path / "empty").mkdir()
    with pytest.raises(RunDirectoryError, match="no states.csv"):
        plot_run(tmp_path / "empty")
    d = tmp_path / "nocols"
    d.mkdir()
    (d / "states.csv").write_text("rho_v,z\n0.8,4\n")
    with pytest.raises(RunDirectoryError, match="p_star, u_mean"):
        plot_run(d)
    (d / "states.csv").write_text("")
    with pytest.raises(RunDirectoryError, match="empty"):
        plot_run(d)
    (d / "states.csv").write_text("rho_v,z,p_star,u_mean\n")
    with pytest.raises(RunDirectoryError, match="no rows"):
        plot_run(d)
    bad = _write_run(tmp_path / "badjson", meta="{not json")
    with pytest.raises(RunDirectoryError, match="not valid JSON"):
        plot_run(bad)
    with pytest.raises(InputError, match="suffix"):
        plot_run(_write_run(tmp_path / "ok"), tmp_path / "fig.xyz")
    assert not (tmp_path / "badjson" / "run.png").exists()


def test_errors_are_jamkit_errors():
    assert issubclass(RunDirectoryError, jamkit.JamkitError)


# --- drawing on an Axes: artists, one force scale, legend, width cap -----------------------------

def _axes():
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure()
    FigureCanvasAgg(fig)
    return fig.add_subplot()


def _bar_widths(drawing) -> np.ndarray:
    """Widths (d_S) of the force quadrilaterals: the distance between their two long sides."""
    return np.array([np.hypot(*(path.vertices[0] - path.vertices[3])) for path in drawing.forces.get_paths()])


@pytest.mark.parametrize("boundary", ["circle", "periodic"])
def test_draw_on_axes_draws_one_artist_per_disk_and_contact(boundary):
    from jamkit.plot import draw_on_axes

    p = dense(40, 0.9, seed=3, boundary=boundary, kernel="numpy")
    c = jamkit.contacts(p)
    ax = _axes()
    d = draw_on_axes(ax, p, angles=np.zeros(p.n))
    ax.figure.canvas.draw()  # renders under Agg
    if boundary == "circle":
        assert len(d.disks.get_offsets()) == p.n
        assert len(d.forces.get_paths()) == c.n_contacts + c.wall_index.size
    else:  # images of edge disks, and edge-crossing contacts drawn from both ends
        assert len(d.disks.get_offsets()) >= p.n and len(d.forces.get_paths()) >= c.n_contacts
    assert len(d.angles.get_segments()) == p.n
    labels = [t.get_text() for t in d.legend.get_texts()]
    assert labels[:2] == ["small, r = 0.5", "big, r = 0.7"] and any("force" in t for t in labels)
    assert d.scale_bar is not None and d.force_scale == pytest.approx(max(c.fn.max(), c.wall_fn.max(initial=0)))


def test_same_force_same_width_on_a_fixed_scale():
    """Frame A: one contact of overlap 0.05; frame B: the same contact plus one of overlap 0.2. With one
    reference force for both, the shared contact has the same width in both frames; per-picture scaling
    (the largest force at full width) would draw it 4x thinner in B."""
    from jamkit.plot import FORCE_REF_WIDTH, draw_on_axes

    box = jamkit.PeriodicBox(side=20.0)
    a = jamkit.Packing([[5.0, 5.0], [5.95, 5.0]], [0.5, 0.5], boundary=box)
    b = jamkit.Packing([[5.0, 5.0], [5.95, 5.0], [10.0, 10.0], [10.8, 10.0]], [0.5] * 4, boundary=box)
    ref = 0.2  # the largest force of the densest frame, K_n u = 0.2
    wa = _bar_widths(draw_on_axes(_axes(), a, force_scale=ref))
    wb = _bar_widths(draw_on_axes(_axes(), b, force_scale=ref))
    assert wa[0] == pytest.approx(wb[0], rel=1e-12)
    assert wa[0] == pytest.approx(FORCE_REF_WIDTH * 0.05 / ref, rel=1e-9)
    assert wb[1] == pytest.approx(FORCE_REF_WIDTH, rel=1e-9)
    # Without a fixed scale each picture scales to its own largest force: the widths differ.
    free_a = _bar_widths(draw_on_axes(_axes(), a))
    assert free_a[0] == pytest.approx(FORCE_REF_WIDTH) and free_a[0] > 3 * wb[0]


def test_force_lines_do_not_cover_most_of_the_disks_at_rho_1_1():
    """At rho_V = 1.1, even with a reference force far below the forces present (every width at its
    cap), the force bars cover less than half of the disk area: sum of width x length over sum of pi r^2
    (an upper bound on the covered fraction, overlaps between bars counted twice)."""
    from jamkit.plot import draw_on_axes

    p = dense(60, 1.1, seed=2, kernel="numpy")
    c = jamkit.contacts(p)
    for ref in (None, 1e-6 * c.fn.max()):
        d = draw_on_axes(_axes(), p, force_scale=ref)
        area = 0.0
        for path in d.forces.get_paths():
            v = path.vertices
            area += np.hypot(*(v[0] - v[3])) * np.hypot(*(v[1] - v[0]))
        assert area / p.disk_area < 0.5


def test_draw_on_axes_colour_by_pressure_and_bad_input():
    from jamkit.plot import disk_pressure, draw_on_axes

    p = dense(30, 0.95, seed=1, kernel="numpy")
    ax = _axes()
    d = draw_on_axes(ax, p, color="pressure", rattlers=False)
    assert len(ax.figure.axes) == 2  # the colour bar
    pd = disk_pressure(p)
    from matplotlib import colormaps

    face = d.disks.get_facecolors()
    # The colour range runs from 0 to the largest disk pressure: the most pressed disk gets its top.
    np.testing.assert_allclose(face[np.argmax(pd)], colormaps["viridis"](1.0))
    np.testing.assert_allclose(face[np.argmin(pd)], colormaps["viridis"](pd.min() / pd.max()))
    with pytest.raises(InputError, match="colouring"):
        draw_on_axes(_axes(), p, color="rainbow")
    with pytest.raises(InputError, match="force_scale"):
        draw_on_axes(_axes(), p, force_scale=-1.0)


def test_disk_pressure_sums_to_the_contact_stress_pressure():
    """Area-weighted, the per-disk pressures add up to the stress pressure of Eq. 10 (exact form, wall
    contacts included): sum_a A_a p_a = A* P_stress = -A* tr(T) / 2 (T < 0 in compression). Drawing the
    lever as r instead of r - u/2 would miss by sum f u."""
    from jamkit.plot import disk_pressure

    p = dense(40, 0.95, seed=4, kernel="numpy")
    tensor = jamkit.stress_tensor(p)
    total = float(np.sum(np.pi * p.radii**2 * disk_pressure(p)))
    assert total == pytest.approx(-0.5 * np.trace(tensor) * p.boundary.area, rel=1e-10)


def test_draw_packing_fixed_force_scale_and_pressure(tmp_path):
    p = dense(30, 0.9, seed=2, kernel="numpy")
    assert _is_png(draw_packing(p, tmp_path / "a.png", force_scale=0.01, color="pressure"))


def test_same_force_same_colour_on_a_fixed_scale():
    """Colour by force (issue 11 item 4): frames A and B of test_same_force_same_width share a contact of
    force 0.05; B also has one of 0.2. On one scale (f_ref = 0.2) the shared contact has one colour in
    both frames, and B's stronger contact a different one. Per-picture colour ranges (0 to the picture's
    own largest force) would give the shared contact the top colour in A and a pale one in B."""
    from matplotlib import colormaps

    from jamkit.plot import FORCE_COLORMAP, draw_on_axes

    box = jamkit.PeriodicBox(side=20.0)
    a = jamkit.Packing([[5.0, 5.0], [5.95, 5.0]], [0.5, 0.5], boundary=box)
    b = jamkit.Packing([[5.0, 5.0], [5.95, 5.0], [10.0, 10.0], [10.8, 10.0]], [0.5] * 4, boundary=box)
    da = draw_on_axes(_axes(), a, force_scale=0.2, color="force")
    db = draw_on_axes(_axes(), b, force_scale=0.2, color="force")
    ca, cb = da.forces.get_facecolors(), db.forces.get_facecolors()
    np.testing.assert_array_equal(ca[0], cb[0])
    assert np.abs(cb[1] - cb[0]).max() > 0.1  # 0.05 and 0.2 are told apart (cmap steps ~ 1/256 apart)
    # The reference force is the top of the scale, also for the scale bar; a weaker force sits below it.
    cmap = colormaps[FORCE_COLORMAP]
    np.testing.assert_allclose(cb[1], cmap(1.0))
    np.testing.assert_allclose(db.scale_bar.get_facecolors()[0], cmap(1.0))
    assert not np.allclose(ca[0], cmap(1.0))
    assert len(da.disks.axes.figure.axes) == 2  # the force colour bar
    assert db.colors.norm.vmax == 0.2
    # Without a fixed scale each picture's own largest force takes the top colour.
    free_a = draw_on_axes(_axes(), a, color="force").forces.get_facecolors()
    np.testing.assert_allclose(free_a[0], cmap(1.0))


def test_cli_draw_colour_by_force(tmp_path, capsys):
    from jamkit.cli import main
    from jamkit.io import save_packing

    f = tmp_path / "p.npz"
    save_packing(dense(30, 0.9, seed=2, kernel="numpy"), f)
    assert main(["draw", str(f), "--color", "force", "--force-scale", "0.01", "--out", str(tmp_path / "p.png")]) == 0
    assert _is_png(tmp_path / "p.png")


def _two_run_ensemble(d, slopes=(1.0, 3.0)):
    """An ensemble directory of two synthetic runs with P* = s * Delta rho_V and Z = 4 + 10 s Delta rho_V
    (a spread of Z unlike that of P*, so that a band drawn from the wrong column shows)."""
    from jamkit.ensemble import _write_table, average_runs

    x = np.linspace(0.0, 0.1, 11)
    runs = []
    for k, s in enumerate(slopes):
        r = d / f"seed_{k:04d}"
        r.mkdir(parents=True)
        rows = ["rho_v,delta_rho_v,z,z_no_rattlers,p_star,k_star,u_mean,u2_mean,cor_du"]
        rows += [f"{0.8 + v},{v},{4 + 10 * s * v},{4 + 10 * s * v},{s * v},,{0.1 * s * v},{0.01 * s * v},"
                 for v in x]
        (r / "states.csv").write_text("\n".join(rows) + "\n")
        runs.append(r)
    _write_table(d / "ensemble.csv", average_runs(runs, grid_step=0.01))
    (d / "ensemble.json").write_text(json.dumps({"n_runs": 2, "curves_n": 2, "params": {"n": 36, "mu": 0.0},
                                                 "rho_vc_mean": 0.8, "rho_vc_sem": 0.001}))
    return x


def test_plot_ensemble_band_is_the_standard_error_of_the_mean(tmp_path):
    """For two runs the mean +- 1 sem (std with ddof = 1 over sqrt(2)) runs exactly from one run's curve
    to the other's: P* = 1 x and 3 x give the band [x, 3x]; the spread band is +- std = sqrt(2) x. A
    sem band of +- std (sqrt 2 wider), or of another column's sem, misses those edges."""
    from jamkit.plot import _ensemble_figure

    x = _two_run_ensemble(tmp_path)
    fig = _ensemble_figure(tmp_path)
    ax = fig.axes[0]
    assert ax.get_ylabel() == "$P^* = P/K_n$"
    (band,) = [c for c in ax.collections if c.get_label() == "± 1 sem"]
    v = band.get_paths()[0].vertices
    for xi in x[1:-1]:
        ys = v[np.isclose(v[:, 0], xi, atol=1e-12), 1]
        assert ys.min() == pytest.approx(1.0 * xi, abs=1e-12) and ys.max() == pytest.approx(3.0 * xi, abs=1e-12)
    # The runs' own spread: std (ddof = 1) of {x, 3x} is sqrt(2) x around the mean 2x.
    (spread,) = [c for c in ax.collections if c.get_label() == "± 1 std (runs)"]
    v = spread.get_paths()[0].vertices
    for xi in x[1:-1]:
        ys = v[np.isclose(v[:, 0], xi, atol=1e-12), 1]
        assert ys.min() == pytest.approx((2 - np.sqrt(2)) * xi, abs=1e-12)
        assert ys.max() == pytest.approx((2 + np.sqrt(2)) * xi, abs=1e-12)
    (mean,) = [ln for ln in ax.get_lines() if ln.get_label().endswith("mean")]
    np.testing.assert_allclose(mean.get_ydata(), 2.0 * mean.get_xdata(), atol=1e-12)
    assert "ensemble of 2 of 2 runs" in fig._suptitle.get_text()
    assert len(fig.axes) == 3  # K* is empty in these runs: no empty panel


def test_cli_plot_of_an_ensemble_directory(tmp_path, capsys):
    from jamkit.cli import main

    _two_run_ensemble(tmp_path)
    assert main(["plot", str(tmp_path)]) == 0
    assert _is_png(tmp_path / "ensemble.png") and "ensemble.png" in capsys.readouterr().out
    (tmp_path / "ensemble.csv").unlink()
    assert main(["plot", str(tmp_path)]) == 2
    assert "no ensemble.csv" in capsys.readouterr().err


# --- honest colours (issue 24): the legend names only colours the picture has ----------------------

def _legend_entries(drawing) -> list[tuple[str, np.ndarray]]:
    """(label, RGBA face) of each legend entry drawn with a visible patch."""
    leg = drawing.legend
    out = []
    for text, patch in zip(leg.get_texts(), leg.get_patches()):
        face = np.asarray(patch.get_facecolor())
        if face[3] > 0:
            out.append((text.get_text(), face))
    return out


def _has_colour(faces: np.ndarray, rgba: np.ndarray) -> bool:
    return bool(np.any(np.all(np.isclose(faces, rgba, atol=1e-9), axis=1)))


@pytest.mark.parametrize("state", ["below jamming", "jammed"])
@pytest.mark.parametrize("color", ["species", "force"])
def test_every_legend_colour_is_on_some_disk_or_line(state, color):
    """A class reads the legend against the picture: each colour it shows must be a colour some disk
    (or force line) has. Below jamming every disk is a rattler by the rule; painting them all grey
    while the legend shows the species colours broke this."""
    from jamkit.plot import draw_on_axes

    p = loose(30, seed=2) if state == "below jamming" else dense(60, 0.84, seed=3, kernel="numpy")
    d = draw_on_axes(_axes(), p, color=color)
    faces = d.disks.get_facecolors()
    lines = d.forces.get_facecolors() if d.forces is not None else np.zeros((0, 4))
    entries = _legend_entries(d)
    assert entries
    for label, rgba in entries:
        assert _has_colour(faces, rgba) or _has_colour(lines, rgba), f"legend colour of {label!r} is on nothing"


def test_below_jamming_disks_show_their_species():
    """No force-bearing network: the rattler rule marks every disk, which says nothing; the disks keep the
    species colours of the legend, and the legend says why none is grey."""
    from jamkit.plot import draw_on_axes

    p = loose(30, seed=2)
    assert jamkit.rattlers(p).all()  # the case of frame 0 of a compression movie
    d = draw_on_axes(_axes(), p)
    faces = d.disks.get_facecolors()
    colour = dict(_legend_entries(d))
    small = p.radii == p.radii.min()
    np.testing.assert_allclose(faces[small], np.tile(colour["small, r = 0.5"], (small.sum(), 1)))
    np.testing.assert_allclose(faces[~small], np.tile(colour["big, r = 0.7"], ((~small).sum(), 1)))
    from jamkit.plot import NO_NETWORK_NOTE

    assert NO_NETWORK_NOTE in [t.get_text() for t in d.legend.get_texts()]


def test_jammed_rattlers_are_grey_and_the_legend_says_so():
    from jamkit.plot import draw_on_axes

    p = dense(60, 0.84, seed=3, kernel="numpy")  # jammed, with 3 rattlers
    rat = jamkit.rattlers(p)
    assert 0 < rat.sum() < p.n
    d = draw_on_axes(_axes(), p)
    faces = d.disks.get_facecolors()
    (grey,) = [rgba for label, rgba in _legend_entries(d) if label.startswith("rattler")]
    assert all(_has_colour(faces[k:k + 1], grey) == bool(rat[k]) for k in range(p.n))


# --- labels in the scene's own units (issue 24) ------------------------------------------------------

def _two_disks(kn=1.0, scale=1.0, wall=False):
    """Two small disks overlapping by 0.1 d_S (d_S = scale), in a periodic box (or a wall that touches
    neither): the largest force is K_n u = 0.1 K_n d_S."""
    boundary = jamkit.CircularWall(radius=3.0 * scale) if wall else jamkit.PeriodicBox(side=10.0 * scale)
    c = 0.0 if wall else 5.0 * scale
    return jamkit.Packing([[c - 0.45 * scale, c], [c + 0.45 * scale, c]], [0.5 * scale, 0.5 * scale],
                          boundary=boundary, law=jamkit.LinearContact(kn=kn))


def _scale_label(ax) -> str:
    (text,) = [t.get_text() for t in ax.texts if t.get_text().startswith("|f|")]
    return text


def test_force_label_is_reduced_and_states_k_n():
    """The same geometry with K_n = 1 and K_n = 1e4: the scale bar reads 0.1 K_n d_S in both (not
    1e+03 K_n d_S), and says which K_n; widths and force colours are the same picture."""
    import re

    from jamkit.plot import draw_on_axes

    labels, bars, colours = [], [], []
    for kn in (1.0, 1e4):
        ax = _axes()
        d = draw_on_axes(ax, _two_disks(kn), color="force")
        labels.append(_scale_label(ax))
        bars.append(np.array([path.vertices for path in d.forces.get_paths()]))
        colours.append(d.forces.get_facecolors())
        assert d.force_scale == pytest.approx(0.1, rel=1e-9)
    values = [float(re.match(r"\|f\| = ([0-9.e+-]+) \$K_n d_S\$", s).group(1)) for s in labels]
    assert values == [pytest.approx(0.1, rel=1e-9)] * 2
    assert "$K_n$ = 1 (" in labels[0]
    assert "$K_n$ = 1e+04" in labels[1]
    np.testing.assert_allclose(bars[0], bars[1], rtol=1e-12)
    np.testing.assert_allclose(colours[0], colours[1], rtol=1e-12)


@pytest.mark.parametrize("color", ["species", "pressure"])
def test_pictures_do_not_depend_on_k_n(color):
    """Pressure colours too: disk pressure over K_n is the same for any K_n (wall contacts included), on
    a movie's fixed colour range (pressure_scale, a pressure over K_n) as on a picture's own."""
    from jamkit.plot import disk_pressure, draw_on_axes

    p1 = dense(30, 0.95, seed=1, kernel="numpy")
    p2 = p1.replace(law=jamkit.LinearContact(kn=1e4))
    kw = dict(color=color, pressure_scale=float(disk_pressure(p1).max()) if color == "pressure" else None)
    d1, d2 = draw_on_axes(_axes(), p1, **kw), draw_on_axes(_axes(), p2, **kw)
    np.testing.assert_allclose(d1.disks.get_facecolors(), d2.disks.get_facecolors(), atol=1e-12)
    np.testing.assert_allclose([q.vertices for q in d1.forces.get_paths()],
                               [q.vertices for q in d2.forces.get_paths()], rtol=1e-10, atol=1e-12)
    assert d1.force_scale == pytest.approx(d2.force_scale, rel=1e-10)


def test_lengths_in_the_scene_unit_of_d_s():
    """A scene twice as large (d_S = 2): the same reduced force label, line widths twice as wide (in
    d_S), and axis labels that say what d_S is instead of claiming the unit is d_S."""
    from jamkit.plot import draw_on_axes

    ax1, ax2 = _axes(), _axes()
    d1 = draw_on_axes(ax1, _two_disks(wall=True))
    d2 = draw_on_axes(ax2, _two_disks(scale=2.0, wall=True))
    assert _scale_label(ax1).split(",")[0] == _scale_label(ax2).split(",")[0] == "|f| = 0.1 $K_n d_S$"
    np.testing.assert_allclose(_bar_widths(d2), 2 * _bar_widths(d1), rtol=1e-12)
    assert ax1.get_xlabel() == "$x$ / $d_S$"
    assert "d_S$ = 2" in ax2.get_xlabel() and "d_S$ = 2" in _scale_label(ax2)
