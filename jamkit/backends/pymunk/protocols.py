"""Protocols run in pymunk: hard-disk compression to jamming (:func:`compress_to_jamming`).

pymunk's disks are hard (no contact stiffness): a compression by the moving ring jams where the wall is
blocked, the soft solver's zero-pressure limit. See docs/pymunk.md for the protocol's measured
sensitivity to its settings. Lengths in d_S; times in the unit of the scene's velocities.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ...boundary import CircularWall
from ...errors import InputError
from ...packing import Packing
from .analytics import touching
from .ring import ring_radius, segments_for
from .scene import PymunkContacts, PymunkScene

__all__ = ["HardJamming", "compress_to_jamming"]


@dataclass(frozen=True)
class HardJamming:
    """The jamming point of a hard-disk compression in pymunk (:func:`compress_to_jamming`).

    ``rho_v`` : volume density sum(pi r^2) / A* with the polygon area A* when the wall was blocked.
    ``z``, ``z_no_rattlers``, ``rattler_fraction``, ``n_wall_contacts`` : contact numbers (Eq. 7) with
        "touching" = gap below ``gap_tol`` (d_S), overlaps included; rattlers by jamkit's rule.
    ``mean_overlap``, ``max_overlap`` : residual overlaps of the disk-disk contacts (d_S).
    ``pressure`` : wall impulse per time and length at detection (pymunk units; not P*).
    ``packing`` : the state at jamming as a :class:`jamkit.Packing` (CircularWall of radius = apothem).
    ``sim_time``, ``steps``, ``wall_seconds`` : simulated time, pymunk steps, wall-clock seconds.
    ``z_by_tol`` : {gap_tol: (z, z_no_rattlers, rattler_fraction)} for a decade ladder of tolerances.
    """

    rho_v: float
    z: float
    z_no_rattlers: float
    rattler_fraction: float
    n_wall_contacts: int
    mean_overlap: float
    max_overlap: float
    pressure: float
    gap_tol: float
    packing: Packing
    sim_time: float
    steps: int
    wall_seconds: float
    z_by_tol: dict


def _z_numbers(scene: PymunkScene, frictional: bool, gap_tol: float, positions: np.ndarray):
    from ...measure import Contacts, rattlers

    pairs, gap, w, wgap = touching(scene, gap_tol, positions)
    m, k = pairs.shape[0], w.shape[0]
    z0 = np.zeros(m)
    # Only the contact lists matter to jamkit's rattler rule; forces and geometry are left at zero.
    c = Contacts(pairs=pairs, u=-gap, normal=np.zeros((m, 2)), branch=np.zeros((m, 2)), D=z0, fn=z0,
                 ft=np.zeros((m, 2)), wall_index=w, wall_u=-wgap, wall_normal=np.zeros((k, 2)),
                 wall_fn=np.zeros(k), wall_ft=np.zeros((k, 2)))
    n = scene.n
    ghost = Packing(positions, scene.radii, boundary=CircularWall(radius=1e9),
                    law=_law(frictional))
    rat = rattlers(ghost, c)
    nr = int(rat.sum())
    keep = ~rat[pairs[:, 0]] & ~rat[pairs[:, 1]]
    z = 2.0 * m / n
    znr = 2.0 * int(keep.sum()) / (n - nr) if n > nr else 0.0
    return z, znr, nr / n, k


def _law(frictional: bool):
    """A law for the rattler rule, which only asks whether the contacts are frictional (< 2 or < 3)."""
    from ...law import LinearContact

    return LinearContact(mu=0.5 if frictional else 0.0)


def _overlap_stats(c: PymunkContacts) -> tuple[float, float]:
    u = c.u[c.u > 0]
    return (float(u.mean()) if u.size else 0.0), (float(u.max()) if u.size else 0.0)


def compress_to_jamming(
    packing: Packing,
    *,
    mu: float | None = None,
    wall_speed: float = 0.001,
    fast_speed: float = 0.005,
    dt: float = 0.02,
    iterations: int = 20,
    damping: float = 0.1,
    bias_time: float = 10.0,
    overlap_threshold: float = 1e-4,
    gap_tol: float = 1e-4,
    rho_fast: float = 0.70,
    backtrack: float = 0.01,
    n_segments: int | None = None,
    max_rho: float = 0.95,
    space_options: dict | None = None,
    progress=None,
) -> HardJamming:
    """Compress hard disks in pymunk by moving the ring inwards until the wall is blocked.

    Protocol (speeds in d_S per time unit, times in the unit of the scene):

    1. *Approach*: the ring moves in at 0.05 with pymunk's default overlap correction up to
       ``rho_fast`` (far below jamming: a dense liquid), then stops for 10 time units.
    2. *Compression*: the overlap correction is made weak (``collision_bias`` = exp(-1/bias_time): an
       overlap decays over ``bias_time``, so the frictionless correction moves disks at ~u/bias_time,
       far slower than the wall), and the ring moves in at ``fast_speed``, with perfectly inelastic
       contacts (e = 0), friction ``mu`` on disk pairs and disk-wall, and ``damping`` (velocity fraction
       kept per time unit). Every 0.005 in rho_V the state is saved.
    3. The wall is *blocked* when the mean overlap of the disk-disk contacts exceeds
       ``overlap_threshold``: below jamming the disks make way and the solver keeps overlaps at its
       error level (~2e-5 d_S at these settings); at jamming the wall drives into a rigid network.
    4. *Slow pass*: back to the saved state at least ``backtrack`` below the blocking density, settle
       for 10 time units, and compress again at ``wall_speed``; its blocking density is rho_J.

    ``space_options`` sets further ``pymunk.Space`` attributes on every scene (e.g.
    ``{"collision_slop": 0.1}`` or ``{"sleep_time_threshold": 1.0}``, to measure their effect); the
    compression phase's ``collision_bias`` can be overridden the same way.

    The ring has ``n_segments`` (default :func:`segments_for` (R0, 1e-4)). Tunnelling needs a disk to
    move r + s >= 0.55 d_S in one step; the wall moves ``fast_speed * dt`` = 1e-4 d_S per step.
    Contact numbers are measured on the state at blocking with "touching" = gap < ``gap_tol``.
    """
    import time as _time

    R0 = ring_radius(packing, "compress_to_jamming")
    for name, v in (("wall_speed", wall_speed), ("fast_speed", fast_speed), ("dt", dt),
                    ("bias_time", bias_time), ("overlap_threshold", overlap_threshold), ("gap_tol", gap_tol)):
        if not (math.isfinite(v) and v > 0):
            raise InputError(f"{name} must be > 0, got {v!r}.")
    t_start = _time.perf_counter()
    mu = packing.law.mu if mu is None else float(mu)
    n_seg = segments_for(R0) if n_segments is None else int(n_segments)
    settings = dict(mu=mu, restitution=0.0, iterations=iterations, damping=damping, n_segments=n_seg)
    passes = _Passes(dt=dt, overlap_threshold=overlap_threshold, weak=math.exp(-1.0 / bias_time),
                     space_options=space_options or {}, progress=progress)

    scene = PymunkScene(packing, **settings)
    for key, value in passes.space_options.items():
        if key != "collision_bias":
            setattr(scene.space, key, value)
    if scene.rho_v < rho_fast:
        passes.run(scene, 0.05, rho_fast, chunk_len=0.005, check=False)
        passes.settle(scene)
    passes.configure(scene)
    blocked, c, saves = passes.run(scene, fast_speed, max_rho)
    if not blocked:
        raise InputError(f"the packing did not jam below rho_V = {max_rho}.")
    rho_block = scene.rho_v
    if wall_speed < fast_speed:
        start = [s for s in saves if s[0] <= rho_block - backtrack]
        if start:
            scene = passes.configure(PymunkScene(start[-1][1], **settings))
            passes.settle(scene)
            blocked, c, _ = passes.run(scene, wall_speed, max_rho)
            if not blocked:
                raise InputError(f"the slow pass did not jam below rho_V = {max_rho}.")
    return _hard_jamming(scene, c, passes, mu > 0, gap_tol, _time.perf_counter() - t_start)


@dataclass
class _Passes:
    """The moves of :func:`compress_to_jamming` on a scene, with the steps and time they took: ``dt`` the
    pymunk step, ``overlap_threshold`` the blocking rule (d_S), ``weak`` the compression phase's
    collision_bias, ``space_options`` further pymunk.Space settings, ``progress`` a callable of rho_V."""

    dt: float
    overlap_threshold: float
    weak: float
    space_options: dict
    progress: object = None
    steps: int = 0
    time: float = 0.0

    def _advance(self, scene: PymunkScene, n: int) -> None:
        scene.step(self.dt, n)
        self.steps += n
        self.time += n * self.dt

    def run(self, scene: PymunkScene, speed: float, until_rho: float, chunk_len: float = 0.0005,
            check: bool = True):
        """Move the wall at ``speed`` until blocked or rho_V >= until_rho; return (blocked, contacts,
        saves), saves = [(rho_V, packing)] every 0.005 in rho_V."""
        scene.set_wall_speed(speed)
        k = max(1, int(round(chunk_len / (speed * self.dt))))
        saves = []
        next_save = scene.rho_v + 0.005
        while True:
            self._advance(scene, k)
            c = scene.contacts()
            rho = scene.rho_v
            if check and _overlap_stats(c)[0] > self.overlap_threshold:
                scene.set_wall_speed(0.0)
                return True, c, saves
            if rho >= until_rho:
                scene.set_wall_speed(0.0)
                return False, c, saves
            if rho >= next_save:
                saves.append((rho, scene.to_packing()))
                next_save = rho + 0.005
            if self.progress is not None:
                self.progress(rho)

    def settle(self, scene: PymunkScene, t: float = 10.0) -> None:
        """Hold the wall still for ``t`` time units."""
        scene.set_wall_speed(0.0)
        self._advance(scene, int(round(t / self.dt)))

    def configure(self, scene: PymunkScene) -> PymunkScene:
        """The compression phase's settings: the weak overlap correction, then ``space_options`` (a
        ``collision_bias`` given there replaces the weak one)."""
        scene.space.collision_bias = self.weak
        for key, value in self.space_options.items():
            if not hasattr(scene.space, key):
                raise InputError(f"pymunk.Space has no setting {key!r}.")
            setattr(scene.space, key, value)
        return scene


def _hard_jamming(scene: PymunkScene, c: PymunkContacts, passes: _Passes, frictional: bool, gap_tol: float,
                  seconds: float) -> HardJamming:
    """The :class:`HardJamming` record of the scene at blocking (contacts ``c`` of its last step)."""
    pos = scene.positions
    mean_u, max_u = _overlap_stats(c)
    perimeter = 2 * scene.n_segments * scene.apothem * math.tan(math.pi / scene.n_segments)
    pressure = float(c.wall_impulse.sum() / passes.dt / perimeter)
    ladder = {}
    for tol in (1e-6, 1e-5, 1e-4, 1e-3, 1e-2):
        z, znr, fr, _ = _z_numbers(scene, frictional, tol, pos)
        ladder[tol] = (z, znr, fr)
    z, znr, fr, nw = _z_numbers(scene, frictional, gap_tol, pos)
    return HardJamming(
        rho_v=scene.rho_v, z=z, z_no_rattlers=znr, rattler_fraction=fr, n_wall_contacts=nw,
        mean_overlap=mean_u, max_overlap=max_u, pressure=pressure, gap_tol=gap_tol,
        packing=scene.to_packing(at_rest=True), sim_time=passes.time, steps=passes.steps,
        wall_seconds=seconds, z_by_tol=ladder,
    )
