"""Peak memory per disk of one relaxation step of the pipeline (loose start, squeeze, FIRE, measure).

The result bounds jamkit.packing.BYTES_PER_DISK, the estimate that refuses absurd N before allocating.
Run:  python benchmarks/memory_per_disk.py 20000 80000
Prints N, peak RSS before and after, and the growth per disk in bytes. (Peak RSS is monotone within a
process, so sizes must be given in increasing order; a warm-up at N = 500 compiles the kernels first.)
"""

import os

for _name in ("OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "OMP_NUM_THREADS"):
    os.environ[_name] = "1"  # before numpy is imported: threaded BLAS on 2 shared cores is much slower

import resource  # noqa: E402
import sys  # noqa: E402
from pathlib import Path  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _machine import print_machine  # noqa: E402

from jamkit.measure import measure  # noqa: E402
from jamkit.protocols import squeeze_to  # noqa: E402
from jamkit.relax import relax  # noqa: E402
from jamkit.scenarios import loose  # noqa: E402


def peak_rss_bytes() -> int:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024  # Linux reports KiB


def one_state(n: int) -> None:
    q, _ = relax(squeeze_to(loose(n, 1), 0.86), max_steps=300, on_limit="flag")
    measure(q)


if __name__ == "__main__":
    print_machine()
    one_state(500)
    for n in sorted(int(a) for a in sys.argv[1:] or ["20000", "80000"]):
        before = peak_rss_bytes()
        one_state(n)
        after = peak_rss_bytes()
        print(f"N = {n:7d}  peak RSS {before / 2**20:7.1f} -> {after / 2**20:7.1f} MiB  "
              f"{(after - before) / n:7.0f} bytes/disk", flush=True)
