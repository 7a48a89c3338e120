"""Pictures: files are written and are real images; bad input raises jamkit errors."""

from __future__ import annotations

import json
import sys

import numpy as np
import pytest

import jamkit
from jamkit.errors import InputError, RunDirectoryError
from jamkit.plot import _periodic_images, draw_packing, plot_run, read_states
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
    idx, centres = _periodic_images(pos, np.array([0.5, 0.5, 0.5]), 4.0)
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
