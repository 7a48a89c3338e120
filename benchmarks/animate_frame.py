"""Seconds per frame of a movie (``jamkit.animate.animate_packings``), the packing beside its P* and Z curves.

The frames are one dense packing (``jamkit.scenarios.dense``) squeezed affinely to densities from
rho_V = 0.84 to 0.95 (no relaxation: a picture needs none), written with the curves panel, the case of
``jamkit animate RUNDIR``. A frame's cost is everything the movie pays for it: the contacts, rattlers
and measures of its state, the drawing, and the encoding by the writer (GIF: pillow's palette
quantization, about 0.08 s of a 800 x 480 frame here; HTML: a PNG). Reported per writer, as medians
over ``--repeats``:

* ``per frame``: the marginal cost, (T(2K) - T(K)) / K for movies of K and 2K frames (K = ``--frames``),
  without what a movie pays once (figure, layout, the writer's set-up);
* ``whole movie``: T(2K) / 2K, all included;

wall clock and (in brackets) CPU time of this process, after one warm-up movie (numba compilation,
font cache). The machine is shared: CPU time is the steadier number. The script uses only the public
API, so the same file measures an older tree (``PYTHONPATH=OLD_TREE python benchmarks/animate_frame.py``).

    python benchmarks/animate_frame.py                     # N = 150 and 1000, K = 8, 3 repeats
    python benchmarks/animate_frame.py --sizes 150 --frames 20 --formats gif
"""

from __future__ import annotations

import os

for _name in ("OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "OMP_NUM_THREADS"):
    os.environ[_name] = "1"  # before numpy is imported: threaded BLAS on 2 shared cores is much slower
os.environ.setdefault("MPLBACKEND", "Agg")

import argparse  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
import numpy as np  # noqa: E402
from _machine import print_machine  # noqa: E402

import jamkit  # noqa: E402
from jamkit.animate import Curves, animate_packings  # noqa: E402
from jamkit.protocols import squeeze_to  # noqa: E402
from jamkit.scenarios import dense  # noqa: E402


def movie_frames(n: int, frames: int, seed: int = 1) -> tuple[list, Curves]:
    """``frames`` packings of ``n`` disks from rho_V = 0.84 to 0.95, and their P*, Z curves."""
    p = dense(n, 0.84, seed=seed)
    packings = [squeeze_to(p, rho) for rho in np.linspace(0.84, 0.95, frames)]
    rho = np.array([q.rho_v for q in packings])
    m = [jamkit.measure(q) for q in packings]
    x = rho - rho[0]
    return packings, Curves(x, np.array([v["p_star"] for v in m]), np.array([v["z"] for v in m]), x)


def _movie_seconds(packings, curves, out: Path, dpi: int) -> tuple[float, float]:
    t, c = time.perf_counter(), time.process_time()
    animate_packings(packings, out, curves=curves, progress=False, dpi=dpi)
    return time.perf_counter() - t, time.process_time() - c


def seconds_per_frame(n: int, k: int, suffix: str, repeats: int, dpi: int) -> dict:
    """Median marginal and whole-movie (wall, CPU) seconds per frame for movies of k and 2k frames."""
    long, curves = movie_frames(n, 2 * k)
    short = long[::2]
    short_curves = Curves(curves.x, curves.p_star, curves.z, curves.frame_x[::2])
    marginal, whole = [], []
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / f"m{suffix}"
        _movie_seconds(short[:2], Curves(curves.x, curves.p_star, curves.z, curves.frame_x[:4:2]), out, dpi)
        for _ in range(repeats):
            ts = _movie_seconds(short, short_curves, out, dpi)
            tl = _movie_seconds(long, curves, out, dpi)
            marginal.append([(b - a) / k for a, b in zip(ts, tl)])
            whole.append([b / (2 * k) for b in tl])
    med = lambda rows: tuple(statistics.median(r[i] for r in rows) for i in range(2))  # noqa: E731
    return {"per_frame": med(marginal), "whole": med(whole)}


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[150, 1000], help="numbers of disks N")
    ap.add_argument("--frames", type=int, default=8, help="K: movies of K and 2K frames are timed (default 8)")
    ap.add_argument("--repeats", type=int, default=3, help="pairs of movies timed per row (default 3)")
    ap.add_argument("--formats", nargs="+", default=["gif", "html"], choices=["gif", "html"],
                    help="movie files written (default gif html)")
    ap.add_argument("--dpi", type=int, default=80, help="dots per inch, animate's default 80")
    a = ap.parse_args(argv)
    print_machine()
    print(f"movies of {a.frames} and {2 * a.frames} frames with the P*/Z curves, dpi {a.dpi}, "
          f"median of {a.repeats}; seconds per frame, wall [cpu]")
    print(f"{'N':>6} {'file':>5} {'per frame':>22} {'whole movie':>22}")
    for n in a.sizes:
        for fmt in a.formats:
            r = seconds_per_frame(n, a.frames, "." + fmt, a.repeats, a.dpi)
            (pw, pc), (ww, wc) = r["per_frame"], r["whole"]
            print(f"{n:>6} {fmt:>5} {pw:>13.3f} [{pc:.3f}] {ww:>13.3f} [{wc:.3f}]", flush=True)


if __name__ == "__main__":
    main()
