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
