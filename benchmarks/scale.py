"""Cost per quasi-static state against N, side by side with LAMMPS when ``lmp`` is on the PATH (issue 13, 3-4).

One quasi-static state = the paper's step: a static packing at rho_V ~ 0.85 (``scenarios.dense``, circle
container, seed 0) whose wall radius is multiplied by 0.999 (``protocols.scale_container``, positions kept, as a
compression does), relaxed by ``jamkit.relax`` with every default (FIRE, tol = max |F| / mean |f_c| <= 1e-6,
numba kernel, the time-step check). ``--states`` successive shrinks per N; every one starts from a packing
relaxed by jamkit itself, so all are steady states. The chain is relaxed ``--rounds`` times (default 3;
once from N = 100000): the first round before LAMMPS's run at that N, the others after it, and each
state's time is its median over the rounds (the steps must be the same in every round). Why: this
shared machine's speed drifts by up to ~1.8x within minutes, and jamkit's chain of a second measured
once samples a single moment of LAMMPS's minutes. Per N the script prints the median CPU time
(``time.process_time``) and wall time per state, the median FIRE steps per state, the CPU time per FIRE
step over all the states (which, unlike the median state, does not depend on which states of the chain
rearrange: two versions whose chains differ by round-off compare on it), and bytes per disk: the
tracemalloc peak of the allocations made during one more relaxation of the same shrink, capped at
``MEM_STEPS`` steps (the arrays are all allocated in the first steps), divided by N (numba's own
allocations are not traced, so the process's peak RSS after each N is printed as well). Where the time
goes: the self wall time of the pair-list rebuilds, the time-step checks (Gershgorin estimate after every
rebuild, an eigenvalue solve when it binds) and the Newton finish, summed over the states; "fire" is the rest
(force kernel, integrator, stopping rule). The growth exponent is
the least-squares slope of log(CPU median) against log N, and pairwise between consecutive sizes.

LAMMPS (``/work/shared/peers/lammps``: ``in.relax``), for the sizes in ``--lammps-sizes``: its
``pack_circle_N.data`` where ``--lammps-data peers`` and the file exists, otherwise jamkit's own start
packing of that N and mu written by ``jamkit.io.write_lammps_data`` (``in.relax`` sets the wall radius to
sqrt(0.37 N / 0.85) itself, so the script first checks that the start's wall has that radius); run
serially in a temporary directory as its README documents (``-var tol 1e-4``: mean |F| / mean |f_c| <
1e-4, looser than jamkit's criterion). With jamkit's frictionless start the two codes relax the same
start and the same shrinks, so all ``--states`` relaxations count; otherwise (the peers' packing, relaxed
in another model, or a frictional start, whose tangential springs a data file does not carry) the first
relaxation is not steady and one more is run and dropped. The counted relaxations'
``Loop time`` (wall) and steps are the LAMMPS side, and its CPU time per relaxation is the Loop time
times the "% CPU use" LAMMPS prints after each run. Ratios LAMMPS / jamkit are given for the wall medians
and the CPU medians of the same run (on a loaded machine the CPU ratio is the fairer one), and in a second
table for the means over the states (a run's cost is the sum over its states).

    python benchmarks/scale.py                          # N = 2000, 5000, 20000; LAMMPS at each
    python benchmarks/scale.py --big                    # also N = 100000 (--big-states states, minutes each)
    python benchmarks/scale.py --sizes 2000 --states 2  # smoke run
    python benchmarks/scale.py --lammps-sizes 2000      # LAMMPS only at N = 2000 (--lammps-sizes none: off)
    python benchmarks/scale.py --mu 0.5 --sizes 2000    # frictional, both sides

Starts are cached in ``benchmarks/out/scale_start_n{N}_mu{mu}_seed{seed}.npz``. Building one relaxes a
loose start squeezed to rho_V 0.85 (``scenarios.loose`` + ``squeeze``, then ``jamkit.relax``) with the
time-step check off (``check_dt=False``: such a start rebuilds its pair list every few steps and the exact
bound per rebuild would cost more than all the states; the blow-up guard still stops an unstable run),
then once more with every default, so the start is a static state of the timed solver. Writes ``benchmarks/out/scale.json``
and ``benchmarks/out/scale.png``.
"""

from __future__ import annotations

import os

for _name in ("OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "OMP_NUM_THREADS"):
    os.environ[_name] = "1"  # before numpy is imported: threaded BLAS on 2 shared cores is much slower

import argparse  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402
import re  # noqa: E402
import resource  # noqa: E402
import shutil  # noqa: E402
import statistics  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
import tracemalloc  # noqa: E402
from dataclasses import asdict, dataclass  # noqa: E402
from pathlib import Path  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
import importlib  # noqa: E402

import _machine  # noqa: E402
import numpy as np  # noqa: E402

import jamkit  # noqa: E402
from jamkit import scenarios  # noqa: E402
from jamkit.io import load_packing, save_packing, write_lammps_data  # noqa: E402
from jamkit.protocols import scale_container, squeeze_to  # noqa: E402

# importlib: the package re-exports the function jamkit.relax, which shadows the submodule attribute.
_steplimit = importlib.import_module("jamkit.relax.steplimit")
_fire = importlib.import_module("jamkit.relax.fire")
_system = importlib.import_module("jamkit.system")

OUT = _machine.OUT
LAMMPS_DIR = Path("/work/shared/peers/lammps")
RHO_V = 0.85            # the density of the LAMMPS packings
SHRINK = 0.999          # 0.1 % radius shrink per state, the paper's quasi-static step
LAMMPS_TOL = 1.0e-4     # in.relax's documented criterion (mean ratio)
MEM_STEPS = 200         # steps of the tracemalloc run: every work array exists after the first rebuild
BIG = 100_000           # sizes from here on run --big-states states (a state takes minutes)
LAMMPS_MAX_N = 20_000   # default LAMMPS sizes: serial LAMMPS needs minutes per state at 20000


@dataclass
class JamkitRow:
    n: int
    mu: float
    states: int
    cpu_s: float          # median CPU seconds per state
    wall_s: float         # median wall seconds per state
    split: dict           # summed self wall seconds over the states: rebuild, dt_check, newton, fire (the rest)
    steps: float          # median FIRE steps per state
    rebuilds: float       # median pair-list rebuilds per state (each one re-checks the time step)
    newton: float         # median Newton-finish iterations per state
    bytes_per_disk: float  # tracemalloc peak / N (Python and numpy allocations; numba's NRT is not traced)
    peak_rss_mib: float   # peak RSS of the process after this N (monotone: includes smaller N and the start)
    cpu_all: list         # per state: the median over the rounds
    wall_all: list
    steps_all: list
    rounds: int           # relaxations of the chain (one before LAMMPS's run at this N, the rest after)
    wall_rounds: list     # per round, per state wall seconds


@dataclass
class LammpsRow:
    n: int
    mu: float
    states: int           # steady states (first relaxation dropped)
    wall_s: float         # median Loop time per steady state
    steps: float          # median steps per steady state
    wall_all: list
    steps_all: list
    first_wall_s: float   # the first relaxation (dropped unless it is paired with jamkit's state 1)
    process_cpu_s: float  # CPU seconds of the whole lmp process (all states, setup included)
    data: str             # where the data file came from
    cpu_s: float          # median CPU seconds per counted state: Loop time x LAMMPS's "% CPU use"
    cpu_all: list


SPLIT = ("rebuild", "dt_check", "newton")


class SelfTimes:
    """Self wall time of a few jamkit functions, patched in this process only (jamkit is not modified):
    the pair-list rebuild, the exact time-step bound (eigenvalue solve, once per pair list) and the Gershgorin
    estimate, and the Newton finish. Nested calls are subtracted from their caller, so the parts add up."""

    def __init__(self):
        self.t = dict.fromkeys(SPLIT, 0.0)
        self._stack: list[list] = []
        self._saved: list = []

    def _wrap(self, name, fn):
        def timed(*args, **kwargs):
            t0 = time.perf_counter()
            self._stack.append([name, 0.0])
            try:
                return fn(*args, **kwargs)
            finally:
                inner = self._stack.pop()[1]
                elapsed = time.perf_counter() - t0
                self.t[name] += elapsed - inner
                if self._stack:
                    self._stack[-1][1] += elapsed
        return timed

    def __enter__(self):
        for obj, attr, name in ((_system.System, "rebuild", "rebuild"), (_steplimit, "stable_bound", "dt_check"),
                                (_steplimit, "block_gershgorin_omega", "dt_check"),
                                (_fire, "newton_finish", "newton")):
            self._saved.append((obj, attr, getattr(obj, attr)))
            setattr(obj, attr, self._wrap(name, getattr(obj, attr)))
        return self

    def __exit__(self, *exc):
        for obj, attr, old in reversed(self._saved):
            setattr(obj, attr, old)
        return False


def start_packing(n: int, mu: float, seed: int):
    """The cached static packing at RHO_V (built once: loose start, squeezed, relaxed; see the docstring)."""
    f = OUT / f"scale_start_n{n}_mu{mu:g}_seed{seed}.npz"
    OUT.mkdir(parents=True, exist_ok=True)
    if f.exists():
        return load_packing(f)
    t = time.perf_counter()
    p, _ = jamkit.relax(squeeze_to(scenarios.loose(n, seed, mu=mu), RHO_V), check_dt=False)
    p, _ = jamkit.relax(p)
    save_packing(p, f)
    print(f"  built the start at N = {n} in {time.perf_counter() - t:.1f} s -> {f.name}", flush=True)
    return p


def bytes_per_disk(start, n: int) -> float:
    """tracemalloc peak of the allocations made by a relaxation of ``start`` (capped at MEM_STEPS), per disk."""
    tracemalloc.start()
    try:
        jamkit.relax(start, max_steps=MEM_STEPS, on_limit="flag")
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    return peak / n


@dataclass
class Chain:
    """One relaxation of a chain of ``states`` shrinks from the cached start: per state CPU and wall
    seconds, FIRE steps, rebuilds, Newton iterations; the summed self times (SelfTimes) and the last state."""

    cpu: list
    wall: list
    steps: list
    rebuilds: list
    newton: list
    split: dict
    last: object


def jamkit_chain(n: int, mu: float, seed: int, states: int, round_no: int) -> Chain:
    p = start_packing(n, mu, seed)
    cpu, wall, steps, rebuilds, newton = [], [], [], [], []
    timer = SelfTimes()
    for k in range(states):
        begin = scale_container(p, SHRINK)
        with timer:
            t_cpu, t_wall = time.process_time(), time.perf_counter()
            p, rep = jamkit.relax(begin)
            wall.append(time.perf_counter() - t_wall)
            cpu.append(time.process_time() - t_cpu)
        steps.append(rep.steps)
        rebuilds.append(rep.n_rebuilds)
        newton.append(rep.newton_iterations)
        print(f"  jamkit N={n} round {round_no} state {k + 1}: {rep.steps} steps, {rep.n_rebuilds} rebuilds, "
              f"{rep.newton_iterations} Newton iterations, "
              f"CPU {cpu[-1]:.3f} s, wall {wall[-1]:.3f} s", flush=True)
    return Chain(cpu, wall, steps, rebuilds, newton, dict(timer.t), p)


def jamkit_row(n: int, mu: float, chains: list[Chain]) -> JamkitRow:
    """The row of ``chains``, the same chain relaxed once per round: per state the median over the rounds of
    its CPU and wall time (FIRE is deterministic: every round must take the same steps)."""
    first = chains[0]
    for c in chains[1:]:
        if c.steps != first.steps:
            raise RuntimeError(f"N = {n}: a round took other FIRE steps ({c.steps}) than the first "
                               f"({first.steps}); the relaxations are not deterministic, so rounds do not compare.")
    states = len(first.steps)
    cpu = [statistics.median(c.cpu[k] for c in chains) for k in range(states)]
    wall = [statistics.median(c.wall[k] for c in chains) for k in range(states)]
    bpd = bytes_per_disk(scale_container(first.last, SHRINK), n)
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024  # Linux reports KiB
    # The split of the round whose total wall time is the median one (a split is a sum within one round).
    mid = sorted(chains, key=lambda c: sum(c.wall))[len(chains) // 2]
    split = {k: round(v, 4) for k, v in mid.split.items()}
    split["fire"] = round(sum(mid.wall) - sum(mid.split.values()), 4)
    if len(chains) > 1:
        print(f"  jamkit N={n} wall s per state, median of {len(chains)} rounds: "
              + ", ".join(f"{w:.3f}" for w in wall), flush=True)
    print(f"  jamkit N={n} split of {sum(mid.wall):.2f} s over {states} states (the median round): "
          + ", ".join(f"{k} {v / sum(mid.wall):.0%}" for k, v in split.items()), flush=True)
    return JamkitRow(n, mu, states, statistics.median(cpu), statistics.median(wall), split,
                     statistics.median(first.steps), statistics.median(first.rebuilds),
                     statistics.median(first.newton), bpd, rss, cpu, wall, first.steps, len(chains),
                     [c.wall for c in chains])


_LOOP = re.compile(r"^Loop time of ([0-9.eE+-]+) on \d+ procs for (\d+) steps")
_CPU_USE = re.compile(r"^([0-9.]+)% CPU use")  # printed after each run: CPU / wall of that run


def lammps_row(lmp: str, n: int, mu: float, seed: int, states: int, source: str) -> LammpsRow:
    """Run in.relax in a temporary directory on pack_circle_{n}.data: the peers' file (source 'peers', when
    it exists) or jamkit's start packing written by jamkit.io.write_lammps_data."""
    peers = LAMMPS_DIR / f"pack_circle_{n}.data"
    with tempfile.TemporaryDirectory(prefix="jamkit-lmp-") as tmp:
        shutil.copy(LAMMPS_DIR / "in.relax", tmp)
        if source == "peers" and peers.exists():
            shutil.copy(peers, tmp)
            origin = f"peers' {peers.name}"
        else:
            p = start_packing(n, mu, seed)
            radius = math.sqrt(0.37 * n / RHO_V)  # what in.relax sets (variable R0), whatever the file says
            if not math.isclose(p.boundary.radius, radius, rel_tol=1e-9):
                raise RuntimeError(f"jamkit's start at N = {n} has wall radius {p.boundary.radius!r}, in.relax "
                                   f"assumes {radius!r}: the two runs would not start from the same state.")
            write_lammps_data(p, Path(tmp) / peers.name)
            origin = "jamkit's start (write_lammps_data)"
        # The first relaxation is steady, and the same start and shrink as jamkit's state 1, only when the
        # file holds jamkit's static state of the same potential: frictionless (the data file carries no
        # tangential springs, so a frictional start loses its loaded springs) and not the peers' packing.
        keep_first = origin.startswith("jamkit") and mu == 0.0
        runs = states if keep_first else states + 1
        cmd = [lmp, "-in", "in.relax", "-var", "N", str(n), "-var", "mu", repr(mu), "-var", "nshrink",
               str(runs), "-var", "tol", repr(LAMMPS_TOL), "-log", "log", "-screen", "none"]
        print(f"  LAMMPS N={n} on {origin}: {' '.join(cmd)}", flush=True)
        proc = subprocess.Popen(cmd, cwd=tmp)
        _, status, usage = os.wait4(proc.pid, 0)
        proc.returncode = os.waitstatus_to_exitcode(status)
        log = (Path(tmp) / "log").read_text(errors="replace") if (Path(tmp) / "log").exists() else ""
    if proc.returncode != 0:
        raise RuntimeError(f"lmp exited with {proc.returncode} at N = {n}; the end of its log:\n{log[-2000:]}")
    loops = [(float(m.group(1)), int(m.group(2))) for m in map(_LOOP.match, log.splitlines()) if m]
    use = [float(m.group(1)) / 100.0 for m in map(_CPU_USE.match, log.splitlines()) if m]
    if len(loops) != runs:
        raise RuntimeError(f"expected {runs} 'Loop time' lines from lmp at N = {n}, found {len(loops)}.")
    for line in log.splitlines():
        if line.startswith("RELAX_RESULT"):
            print(f"    {line}", flush=True)
    counted = slice(0, None) if keep_first else slice(1, None)
    steady = loops[counted]
    cpu = [t * u for (t, _), u in zip(steady, use[counted])] if len(use) == len(loops) else []
    wall = [t for t, _ in steady]
    steps = [s for _, s in steady]
    return LammpsRow(n, mu, len(steady), statistics.median(wall), statistics.median(steps), wall, steps,
                     loops[0][0], usage.ru_utime + usage.ru_stime, origin,
                     statistics.median(cpu) if cpu else math.nan, cpu)


def growth_exponent(ns, costs) -> float:
    """Least-squares slope of log(cost) against log(N): cost ~ N^slope."""
    if len(ns) < 2:
        return math.nan
    return float(np.polyfit(np.log(ns), np.log(costs), 1)[0])


def chart(rows: list[JamkitRow], lrows: list[LammpsRow], exponent: float, path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4.2))
    ns = np.array([r.n for r in rows], float)
    ax.loglog(ns, [r.cpu_s for r in rows], "o-", label="jamkit CPU s / state (FIRE, tol 1e-6)")
    ax.loglog(ns, [r.wall_s for r in rows], "o:", mfc="none", label="jamkit wall s / state")
    if len(rows) >= 2 and math.isfinite(exponent):
        c = np.exp(np.polyfit(np.log(ns), np.log([r.cpu_s for r in rows]), 1)[1])
        grid = np.geomspace(ns.min(), ns.max(), 20)
        ax.loglog(grid, c * grid**exponent, "k--", lw=0.8, label=f"fit N^{exponent:.2f}")
    if lrows:
        ax.loglog([r.n for r in lrows], [r.wall_s for r in lrows], "s", color="C3",
                  label="LAMMPS wall s / state (tol mean 1e-4)")
        cpu = [(r.n, r.cpu_s) for r in lrows if math.isfinite(r.cpu_s)]
        if cpu:
            ax.loglog(*zip(*cpu), "s", mfc="none", color="C3", label="LAMMPS CPU s / state")
    ax.set_xlabel("N (disks)")
    ax.set_ylabel("seconds per 0.1 % shrink state")
    ax.set_title("cost per quasi-static state, rho_V 0.85, circle")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def write_json(info: dict, rows: list, lrows: list, end_load=None) -> None:
    ns = [r.n for r in rows]
    (OUT / "scale.json").write_text(json.dumps({
        "machine": info, "load_average_end": end_load, "rho_v": RHO_V, "shrink": SHRINK,
        "lammps_tol": LAMMPS_TOL, "growth_exponent_cpu": growth_exponent(ns, [r.cpu_s for r in rows]),
        "jamkit": [asdict(r) for r in rows], "lammps": [asdict(r) for r in lrows]}, indent=1))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[2000, 5000, 20000])
    ap.add_argument("--big", action="store_true", help="also N = 100000")
    ap.add_argument("--states", type=int, default=5, help="successive shrinks per N (median over them)")
    ap.add_argument("--big-states", type=int, default=2, help="states at N >= BIG (minutes each)")
    ap.add_argument("--rounds", type=int, default=3,
                    help="relaxations of jamkit's chain per N (1 before LAMMPS, the rest after; 1 at N >= BIG): "
                         "per state the median over them")
    ap.add_argument("--mu", type=float, default=0.0)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--lammps-sizes", nargs="+", default=None,
                    help=f"N for the LAMMPS side (default: every size <= {LAMMPS_MAX_N}; 'none' to skip)")
    ap.add_argument("--lammps-data", choices=("peers", "jamkit"), default="peers",
                    help="data files: the peers' pack_circle_N.data where it exists, or always jamkit's start")
    a = ap.parse_args()
    if a.states < 1 or a.big_states < 1 or a.rounds < 1:
        ap.error("--states, --big-states and --rounds must be at least 1.")
    sizes = sorted(set(a.sizes + ([BIG] if a.big else [])))
    OUT.mkdir(parents=True, exist_ok=True)
    info = _machine.print_machine()

    lmp = shutil.which("lmp")
    if a.lammps_sizes is None:
        lsizes = [n for n in sizes if n <= LAMMPS_MAX_N]
    elif a.lammps_sizes == ["none"]:
        lsizes = []
    else:
        lsizes = [int(x) for x in a.lammps_sizes]
    if lmp is None:
        print("LAMMPS: no lmp on the PATH, side by side skipped", flush=True)
        lsizes = []
    elif lsizes:
        print(f"LAMMPS ({lmp}): in.relax, mu = {a.mu:g}, {a.states} steady states per N in {lsizes}", flush=True)

    print(f"jamkit: 0.1 % shrinks at rho_V {RHO_V}, mu = {a.mu:g}, {a.states} states per N "
          f"({a.big_states} from N = {BIG})", flush=True)
    warm = scale_container(start_packing(sizes[0], a.mu, a.seed), SHRINK)
    jamkit.relax(warm)  # a whole untimed relaxation: every numba path (rebuild, finish) compiled first
    rows: list[JamkitRow] = []
    lrows: list[LammpsRow] = []
    # Size by size, LAMMPS beside jamkit, the JSON rewritten after each: the largest sizes come last and
    # take longest, and an interrupted run keeps what it measured.
    # jamkit's chain: --rounds times (once at N >= BIG), the first before LAMMPS (why: the docstring).
    for n in sizes:
        states, rounds = (a.big_states, 1) if n >= BIG else (a.states, a.rounds)
        chains = [jamkit_chain(n, a.mu, a.seed, states, 1)]
        if n in lsizes:
            lrows.append(lammps_row(lmp, n, a.mu, a.seed, a.states, a.lammps_data))
        chains += [jamkit_chain(n, a.mu, a.seed, states, k) for k in range(2, rounds + 1)]
        rows.append(jamkit_row(n, a.mu, chains))
        write_json(info, rows, lrows)
        chart(rows, lrows, growth_exponent([r.n for r in rows], [r.cpu_s for r in rows]), OUT / "scale.png")
    for n in sorted(set(lsizes) - set(sizes)):  # LAMMPS-only sizes
        lrows.append(lammps_row(lmp, n, a.mu, a.seed, a.states, a.lammps_data))

    exponent = growth_exponent([r.n for r in rows], [r.cpu_s for r in rows])
    by_n = {r.n: r for r in lrows}
    print()
    # Per step (all states' CPU over all their steps): unlike the median state, it does not depend on which
    # states of the chain rearrange, so it compares two versions whose chains differ by round-off.
    print("| N | jamkit CPU s/state | wall s/state | FIRE steps | CPU ms/step | rebuilds | Newton its | bytes/disk | "
          "peak RSS MiB | LAMMPS wall s/state (steps) | CPU s/state | LAMMPS/jamkit wall | CPU |")
    print("|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    for r in rows:
        lr = by_n.get(r.n)
        lam = f"{lr.wall_s:.3g} ({lr.steps:.0f}) | {lr.cpu_s:.3g}" if lr else "- | -"
        ratio = f"{lr.wall_s / r.wall_s:.1f}x | {lr.cpu_s / r.cpu_s:.1f}x" if lr else "- | -"
        per_step = 1e3 * sum(r.cpu_all) / max(sum(r.steps_all), 1)
        print(f"| {r.n} | {r.cpu_s:.3g} | {r.wall_s:.3g} | {r.steps:.0f} | {per_step:.3g} | {r.rebuilds:.0f} | "
              f"{r.newton:.0f} | {r.bytes_per_disk:.0f} | {r.peak_rss_mib:.0f} | {lam} | {ratio} |")
    print()
    # Means over the states: a run's cost is the sum over its states, so the ratio of means is the one a
    # run sees (a chain's costly states, where contacts rearrange, weigh in; the medians above skip them).
    print("| N | jamkit CPU s/state, mean | wall, mean | LAMMPS wall s/state, mean (steps) | CPU, mean | "
          "LAMMPS/jamkit wall, means | CPU, means |")
    print("|---:|---:|---:|---:|---:|---:|---:|")
    for r in rows:
        lr = by_n.get(r.n)
        cpu, wall = statistics.mean(r.cpu_all), statistics.mean(r.wall_all)
        if lr:
            lcpu = statistics.mean(lr.cpu_all) if lr.cpu_all else math.nan
            lam = f"{statistics.mean(lr.wall_all):.3g} ({statistics.mean(lr.steps_all):.0f}) | {lcpu:.3g}"
            ratio = f"{statistics.mean(lr.wall_all) / wall:.1f}x | {lcpu / cpu:.1f}x"
        else:
            lam, ratio = "- | -", "- | -"
        print(f"| {r.n} | {cpu:.3g} | {wall:.3g} | {lam} | {ratio} |")
    print()
    pairs = [f"{p.n}->{q.n}: N^{growth_exponent([p.n, q.n], [p.cpu_s, q.cpu_s]):.2f}"
             for p, q in zip(rows, rows[1:])]
    print(f"growth of the CPU cost per state: N^{exponent:.2f} (least squares over {len(rows)} sizes)"
          + (f"; pairwise {', '.join(pairs)}" if pairs else ""))
    ns = [r.n for r in rows]
    # Wall time is the cost a user waits for; from THREADS_MIN_N a state runs on two threads, whose CPU
    # time counts twice, so the wall exponents are the ones to compare across that threshold.
    print(f"growth of the mean CPU cost per state: N^{growth_exponent(ns, [statistics.mean(r.cpu_all) for r in rows]):.2f}"
          f"; of the wall time per state: N^{growth_exponent(ns, [r.wall_s for r in rows]):.2f} (medians), "
          f"N^{growth_exponent(ns, [statistics.mean(r.wall_all) for r in rows]):.2f} (means)")
    if len(lrows) >= 2:
        print(f"LAMMPS wall per state: N^{growth_exponent([r.n for r in lrows], [r.wall_s for r in lrows]):.2f}")
    end_load = _machine.machine_info()["load_average"]
    print(f"load at the end: {end_load}", flush=True)

    chart(rows, lrows, exponent, OUT / "scale.png")
    write_json(info, rows, lrows, end_load)
    print(f"wrote {OUT / 'scale.json'} and {OUT / 'scale.png'}")


if __name__ == "__main__":
    main()
