"""Movies and the live view: files with the right number of frames, one force scale per movie, clear
errors for missing writers; the live view runs headless and updates a notebook display in place."""

from __future__ import annotations

import sys
import types

import numpy as np
import pytest

import jamkit
from jamkit.animate import animate_packings, animate_run, movie_scales
from jamkit.errors import InputError, RunDirectoryError
from jamkit.io import save_packing
from jamkit.live import LiveView
from jamkit.protocols import squeeze_to
from jamkit.scenarios import dense


def _frames():
    # One packing squeezed in three steps (no relaxation needed for a picture): forces grow with rho_V.
    p = dense(20, 0.86, seed=1, kernel="numpy")
    return [squeeze_to(p, rho) for rho in (0.86, 0.88, 0.90)]


def _gif_frames(path) -> int:
    from PIL import Image

    with Image.open(path) as im:
        return im.n_frames


def test_gif_has_one_frame_per_packing(tmp_path):
    pytest.importorskip("PIL")
    frames = _frames()
    out = animate_packings(frames, tmp_path / "m.gif", progress=False, dpi=40)
    assert out == tmp_path / "m.gif" and _gif_frames(out) == 3
    assert [f.name for f in tmp_path.iterdir()] == ["m.gif"]  # no temporary left behind


def test_html_movie_needs_no_external_tool(tmp_path):
    out = animate_packings(_frames(), tmp_path / "m.html", progress=False, titles=["a", "b", "c"])
    text = out.read_text()
    assert text.count("data:image/png;base64") == 3
    assert [f.name for f in tmp_path.iterdir()] == ["m.html"]


def test_movie_uses_the_densest_frame_force_for_every_frame(tmp_path, monkeypatch):
    """Every frame is drawn with one reference force, the largest force of the densest frame."""
    import jamkit.animate as anim

    frames = _frames()
    seen = []
    real = anim.draw_on_axes
    monkeypatch.setattr(anim, "draw_on_axes", lambda ax, p, **kw: seen.append(kw["force_scale"]) or real(ax, p, **kw))
    animate_packings(frames, tmp_path / "m.html", progress=False)
    densest = jamkit.contacts(frames[-1])
    assert seen == [pytest.approx(max(densest.fn.max(), densest.wall_fn.max(initial=0)))] * 3
    assert movie_scales(frames[::-1]).force == seen[0]  # the densest, not the last


def test_movie_errors(tmp_path, monkeypatch):
    frames = _frames()
    with pytest.raises(InputError, match="use one of"):
        animate_packings(frames, tmp_path / "m.avi", progress=False)
    with pytest.raises(InputError, match="Packing"):
        animate_packings([], tmp_path / "m.gif", progress=False)
    from matplotlib import animation

    monkeypatch.setattr(animation.writers, "is_available", lambda name: False)
    with pytest.raises(InputError, match="ffmpeg"):
        animate_packings(frames, tmp_path / "m.mp4", progress=False)
    with pytest.raises(InputError, match="pillow"):
        animate_packings(frames, tmp_path / "m.gif", progress=False)
    assert not list(tmp_path.iterdir())
    with pytest.raises(RunDirectoryError, match="does not exist"):
        animate_run(tmp_path / "nope")
    (tmp_path / "empty").mkdir()
    with pytest.raises(RunDirectoryError, match="no saved states"):
        animate_run(tmp_path / "empty")


def test_animate_run_with_curves(tmp_path):
    pytest.importorskip("PIL")
    d = tmp_path / "run"
    rows = ["index,rho_v,delta_rho_v,p_star,z"]
    for k, p in enumerate(_frames()):
        save_packing(p, d / "packings" / f"state_{k:05d}.npz")
        m = jamkit.measure(p)
        rows.append(f"{k},{p.rho_v},{p.rho_v - 0.86},{m['p_star']},{m['z']}")
    (d / "states.csv").write_text("\n".join(rows) + "\n")
    out = animate_run(d, every=2, progress=False)
    assert out == d / "run.gif" and _gif_frames(out) == 2


def test_live_view_headless_writes_frames_and_keeps_its_force_scale(tmp_path):
    space = jamkit.Space(dense(20, 0.9, seed=2, kernel="numpy"), kernel="numpy")
    view = LiveView(space, out_dir=tmp_path, figsize=(5, 4), dpi=40)
    first = view.update()
    space.step(0.05, n_steps=2)
    second = view.update()
    assert view.frames == 2 and sorted(f.name for f in tmp_path.iterdir()) == ["frame_00000.png", "frame_00001.png"]
    assert second.force_scale == first.force_scale  # fixed at the first frame with forces
    with pytest.raises(InputError, match="Space"):
        LiveView(object())


def test_live_view_updates_one_notebook_display_in_place(monkeypatch):
    """In a kernel the first frame is displayed with a display id and later frames update it."""
    calls = []

    class Handle:
        def update(self, obj):
            calls.append(("update", type(obj).__name__))

    fake_display = types.ModuleType("IPython.display")
    fake_display.Image = type("Image", (), {"__init__": lambda self, data: None})
    fake_display.display = lambda obj, display_id=False: calls.append(("display", display_id)) or Handle()
    monkeypatch.setitem(sys.modules, "IPython.display", fake_display)
    monkeypatch.setattr("jamkit.live.in_notebook", lambda: True)
    space = jamkit.Space(jamkit.Packing([[0, 0.0]], [0.5], boundary=jamkit.CircularWall(radius=2.0)))
    view = LiveView(space, figsize=(5, 4), dpi=40)
    view.run(0.1, n_frames=3)
    assert calls == [("display", True), ("update", "Image"), ("update", "Image")]
    assert np.isnan(view.last.force_scale)  # a lone disk carries no force


@pytest.mark.slow
def test_animate_run_on_a_real_run_directory(tmp_path):
    """A run written by jamkit.runs (N = 40, states saved every 2nd): one frame per saved state."""
    pytest.importorskip("PIL")
    from jamkit.runs import RunParams, run_compression

    d = tmp_path / "run"
    run_compression(d, RunParams(n=40, rho_start=0.75, rho_end=0.85, d_rho=0.01, save_every=2), progress=False)
    saved = sorted((d / "packings").glob("state_*.npz"))
    out = animate_run(d, progress=False, color="pressure", dpi=40)
    assert _gif_frames(out) == len(saved) >= 5
