"""The machine a benchmark ran on: platform, CPU, cores, load, library versions, thread settings.

Benchmarks on this project run on a shared 2-core machine, so every number they print is quoted with
this description (and the load average at start and end). Import it *after* setting the BLAS thread
variables and *before* or after numpy, as you like: this module itself imports numpy, scipy and numba
only inside :func:`machine_info`, so importing it never fixes the BLAS thread count by accident.

    >>> info = machine_info()
    >>> sorted(info)[:3]
    ['blas_threads', 'cpu_model', 'git_commit']
    >>> print(describe(info))      # doctest: +SKIP
"""

from __future__ import annotations

import os
import platform
import subprocess
import sys
from pathlib import Path

__all__ = ["OUT", "THREAD_VARS", "describe", "machine_info", "print_machine", "single_thread_env"]

#: Where benchmarks write their tables, charts and cached starts: benchmarks/out (gitignored), or the
#: directory in JAMKIT_BENCH_OUT (the smoke test of tests/test_benchmarks_run.py points it at a temporary
#: directory, so a test run never overwrites the results of a real one).
OUT = Path(os.environ.get("JAMKIT_BENCH_OUT") or Path(__file__).resolve().parent / "out")

#: Environment variables that must be "1" before numpy is imported: threaded OpenBLAS on 2 shared cores
#: made NumPy/scipy up to 7x slower (PERFORMANCE-NOTES.md).
THREAD_VARS = ("OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "OMP_NUM_THREADS")


def single_thread_env() -> None:
    """Set the BLAS/OpenMP thread variables to 1 (effective only if numpy is not imported yet)."""
    for name in THREAD_VARS:
        os.environ[name] = "1"


def _cpu_model() -> str:
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as fh:
            for line in fh:
                if line.lower().startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def _version(module: str) -> str:
    try:
        mod = __import__(module)
        return str(getattr(mod, "__version__", "?"))
    except Exception:  # noqa: BLE001 - a missing library is reported, not fatal
        return "not installed"


def _git(repo: Path) -> tuple[str, bool | None]:
    try:
        head = subprocess.run(["git", "-C", str(repo), "rev-parse", "--short", "HEAD"], capture_output=True,
                              text=True, timeout=5, check=False).stdout.strip()
        dirty = subprocess.run(["git", "-C", str(repo), "status", "--porcelain", "--untracked-files=no"],
                               capture_output=True, text=True, timeout=5, check=False).stdout.strip() != ""
        return head or "unknown", dirty
    except Exception:  # noqa: BLE001
        return "unknown", None


def machine_info() -> dict:
    """A JSON-ready dict describing the machine and the software stack right now."""
    try:
        load = [round(x, 2) for x in os.getloadavg()]
    except OSError:
        load = None
    try:
        usable = len(os.sched_getaffinity(0))
    except AttributeError:
        usable = os.cpu_count()
    blas_already = "numpy" in sys.modules
    commit, dirty = _git(Path(__file__).resolve().parent.parent)
    return {
        "platform": platform.platform(),
        "cpu_model": _cpu_model(),
        "logical_cores": os.cpu_count(),
        "usable_cores": usable,
        "load_average": load,
        "python": platform.python_version(),
        "numpy": _version("numpy"),
        "scipy": _version("scipy"),
        "numba": _version("numba"),
        "jamkit": _version("jamkit"),
        "git_commit": commit,
        "git_dirty": dirty,
        "blas_threads": {name: os.environ.get(name) for name in THREAD_VARS},
        "numpy_imported_before_machine_info": blas_already,
    }


def describe(info: dict | None = None) -> str:
    """A few human-readable lines for the top of a benchmark's output."""
    info = machine_info() if info is None else info
    load = info["load_average"]
    threads = ", ".join(f"{k}={v}" for k, v in info["blas_threads"].items())
    dirty = " (+ uncommitted changes)" if info["git_dirty"] else ""
    return "\n".join([
        f"machine : {info['platform']}",
        f"cpu     : {info['cpu_model']}, {info['logical_cores']} logical cores ({info['usable_cores']} usable)",
        f"load    : {load if load is None else ' '.join(f'{x:.2f}' for x in load)} (1, 5, 15 min)",
        (f"software: python {info['python']}, numpy {info['numpy']}, scipy {info['scipy']}, "
         f"numba {info['numba']}, jamkit {info['jamkit']} @ {info['git_commit']}{dirty}"),
        f"threads : {threads}",
    ])


def print_machine(info: dict | None = None) -> dict:
    """Print :func:`describe` and return the info dict (to store in a benchmark's JSON)."""
    info = machine_info() if info is None else info
    print(describe(info), flush=True)
    return info


if __name__ == "__main__":
    single_thread_env()
    print_machine()
