"""Movies and the live view: files with the right number of frames, one force scale per movie, clear
errors for missing writers; the live view runs headless and updates a notebook display in place."""

from __future__ import annotations

import functools
import os
import socket
import stat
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


@functools.lru_cache(maxsize=1)
def _squeezed() -> tuple:
    p = dense(20, 0.86, seed=1, kernel="numpy")
    return tuple(squeeze_to(p, rho) for rho in (0.86, 0.88, 0.90))


def _frames():
    # One packing squeezed in three steps (no relaxation needed for a picture): forces grow with rho_V.
    return list(_squeezed())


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
    for name in ("draw_on_axes", "picture"):
        real = getattr(anim, name)
        monkeypatch.setattr(anim, name, lambda *a, _real=real, **kw: seen.append(kw["force_scale"]) or _real(*a, **kw))
    animate_packings(frames, tmp_path / "m.html", progress=False)
    densest = jamkit.contacts(frames[-1])
    assert len(seen) >= 3 and seen == [pytest.approx(max(densest.fn.max(), densest.wall_fn.max(initial=0)))] * len(seen)
    assert movie_scales(frames[::-1]).force == seen[0]  # the densest, not the last


# --- a movie's frames (issue 24): honest colours, the same pictures as from scratch, one figure ------

def _unjammed(p):
    """``p`` spread out affinely by 10 % in length: no contacts, every disk a rattler by the rule."""
    from jamkit.protocols import scale_container

    q = scale_container(p, 1.1, rescale_positions=True)
    assert jamkit.contacts(q).n_contacts == 0 and jamkit.rattlers(q).all()
    return q


def _movie(frames):
    """A movie's frames with the P*, Z curves (x: rho_V)."""
    from jamkit.animate import Curves

    rho = np.array([p.rho_v for p in frames])
    m = [jamkit.measure(p) for p in frames]
    return Curves(rho, np.array([v["p_star"] for v in m]), np.array([v["z"] for v in m]), rho, r"$\rho_V$")


def _html_frames(path) -> list[np.ndarray]:
    """The RGBA pixels of every frame embedded in an HTML movie."""
    import base64
    import io
    import re

    from matplotlib.image import imread

    text = path.read_text()
    data = re.findall(r'"data:image/png;base64,(.*?)"', text, flags=re.S)
    return [imread(io.BytesIO(base64.b64decode(d.replace("\\\n", "")))) for d in data]


def test_frame_0_below_jamming_shows_the_species_of_its_legend(tmp_path, monkeypatch):
    """Frame 0 of a compression movie is unjammed: the disks carry the species colours the legend shows
    (they were all rattler grey), read from the face colours of the drawn disks."""
    from matplotlib import animation

    frames = [_unjammed(_frames()[0])] + _frames()
    seen = []
    real = animation.HTMLWriter.grab_frame

    def grab(self, **kw):
        ax = self.fig.axes[0]
        leg = ax.get_legend()
        seen.append((ax.collections[0].get_facecolors().copy(),
                     {t.get_text(): np.asarray(h.get_facecolor()) for t, h in zip(leg.get_texts(), leg.get_patches())}))
        return real(self, **kw)

    monkeypatch.setattr(animation.HTMLWriter, "grab_frame", grab)
    animate_packings(frames, tmp_path / "m.html", progress=False, curves=_movie(frames))
    faces, legend = seen[0]
    small = frames[0].radii == frames[0].radii.min()
    np.testing.assert_allclose(faces[small], np.tile(legend["small, r = 0.5"], (small.sum(), 1)))
    np.testing.assert_allclose(faces[~small], np.tile(legend["big, r = 0.7"], ((~small).sum(), 1)))


@pytest.mark.parametrize("color, rc_layout", [("species", False), ("pressure", True)])
def test_movie_frames_are_the_pictures_drawn_from_scratch(tmp_path, color, rc_layout):
    """Each frame of a movie (one figure, artists updated, the unchanging part kept as an image) has the
    pixels of a figure on which that frame's packing is drawn from scratch by draw_on_axes and rendered
    in full. The frames include an unjammed one and a change of legend, and with 'pressure' a colour bar;
    that movie is made under rcParams that ask every figure for constrained layout (as the tutorials set
    them), which savefig would reapply to the figure whose unchanging artists are hidden."""
    import matplotlib as mpl

    from jamkit.animate import MovieFigure

    frames = [_unjammed(_frames()[0])] + _frames()
    curves = _movie(frames)
    with mpl.rc_context({"figure.constrained_layout.use": rc_layout}):
        out = animate_packings(frames, tmp_path / "m.html", progress=False, curves=curves, color=color, dpi=40)
    movie = _html_frames(out)
    assert len(movie) == len(frames)
    for k in (1, 3):  # the first jammed frame (its legend changes) and the last, both drawn by updates
        ref = MovieFigure(frames, curves=curves, color=color, dpi=40, start=k)
        ref.lay_out()
        ref.fig.canvas.draw()
        pixels = np.asarray(ref.fig.canvas.buffer_rgba(), dtype=float) / 255
        assert movie[k].shape == pixels.shape
        assert np.abs(movie[k] - pixels).max() < 1e-6, f"frame {k} differs from its picture drawn from scratch"
    assert np.abs(movie[1] - movie[2]).max() > 0.1  # the frames are not all one picture


def test_movie_figure_is_built_once(tmp_path, monkeypatch):
    """One Figure and one draw_on_axes for the whole movie; each frame updates the artists."""
    import jamkit.animate as anim

    counts = {"figures": 0, "drawings": 0}

    class CountedFigure(anim.Figure):
        def __init__(self, *a, **kw):
            counts["figures"] += 1
            super().__init__(*a, **kw)

    real = anim.draw_on_axes

    def counted(*a, **kw):
        counts["drawings"] += 1
        return real(*a, **kw)

    monkeypatch.setattr(anim, "Figure", CountedFigure)
    monkeypatch.setattr(anim, "draw_on_axes", counted)
    frames = _frames() + _frames()[::-1]
    out = animate_packings(frames, tmp_path / "m.html", progress=False, curves=_movie(frames), dpi=40)
    assert counts == {"figures": 1, "drawings": 1}
    assert len(_html_frames(out)) == len(frames)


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


@pytest.fixture()
def umask():
    old = os.umask(0o022)
    yield lambda m: os.umask(m)
    os.umask(old)


@pytest.mark.parametrize("name", ["m.gif", "m.html"])
def test_a_movie_from_python_gets_the_umask_mode(tmp_path, umask, name):
    # Defect (issue 25): animate_packings wrote into its own mkstemp file, so every movie was 0600.
    if name.endswith(".gif"):
        pytest.importorskip("PIL")
    umask(0o027)
    with open(tmp_path / "reference", "w"):  # what open() gives a new file under this umask
        pass
    out = animate_packings(_frames(), tmp_path / "sub" / name, progress=False, dpi=40)
    assert stat.S_IMODE(os.stat(out).st_mode) == stat.S_IMODE(os.stat(tmp_path / "reference").st_mode) == 0o640


def _special(tmp_path, kind):
    f = tmp_path / f"target_{kind}.gif"
    if kind == "fifo":
        os.mkfifo(f)
    elif kind == "socket":
        s = socket.socket(socket.AF_UNIX)
        s.bind(str(f))
        s.close()
    else:
        f.mkdir()
    return f


@pytest.mark.parametrize("kind", ["fifo", "socket", "directory"])
def test_a_movie_onto_a_special_file_is_refused_and_left_as_it_was(tmp_path, kind):
    # Defect (issue 25): the movie's rename landed on whatever the path was (a FIFO became a GIF).
    target = _special(tmp_path, kind)
    before = stat.S_IFMT(os.lstat(target).st_mode)
    with pytest.raises(InputError, match="not a regular file|is a directory"):
        animate_packings(_frames(), target, progress=False, dpi=40)
    assert stat.S_IFMT(os.lstat(target).st_mode) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == [target.name]  # no temporary file left


def test_a_movie_path_ending_in_a_slash_is_refused_and_a_failed_movie_leaves_nothing(tmp_path, monkeypatch):
    with pytest.raises(InputError, match="names a directory"):
        animate_packings(_frames(), str(tmp_path / "sub" / "m.gif") + "/", progress=False, dpi=40)
    from matplotlib import animation

    def fail(self, **kwargs):
        raise RuntimeError("the writer broke")

    monkeypatch.setattr(animation.HTMLWriter, "grab_frame", fail)
    with pytest.raises(RuntimeError, match="the writer broke"):
        animate_packings(_frames(), tmp_path / "new" / "m.html", progress=False, dpi=40)
    assert not list(tmp_path.iterdir())  # neither the movie, nor its temporary file, nor the directory made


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


def test_animate_run_names_a_swapped_packing_before_drawing(tmp_path):
    # Defect (issue 25): animate_run from Python checked the run's record only through states.csv, so a
    # run directory without it went into the movie with a swapped packing.
    d = tmp_path / "run"
    frames = _frames()
    for k, p in enumerate(frames):
        save_packing(p, d / "packings" / f"state_{k:05d}.npz")
    files = sorted((d / "packings").glob("state_*.npz"))
    (d / "packings" / jamkit.io.RUN_DIGESTS).write_text(
        jamkit.io.digests_text({f.name: jamkit.io.sha256_file(f) for f in files}))
    save_packing(dense(12, 0.86, seed=3, kernel="numpy"), files[1])  # another valid packing in its place
    with pytest.raises(RunDirectoryError, match=r"state 1 \(packings/state_00001.npz\)"):
        animate_run(d, out=tmp_path / "m.html", progress=False)
    assert not (tmp_path / "m.html").exists()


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
