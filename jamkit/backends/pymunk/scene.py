"""A jamkit scene rebuilt as a pymunk ``Space`` (Chipmunk2D, an impulse-based rigid-body engine).

**Scene.** Disk k is a dynamic body with mass :math:`m = \\pi r^2` and moment :math:`I = m r^2/2` (the
same as :class:`jamkit.Packing`) carrying a ``Circle`` of the same radius. The circular container is
the ring of kinematic segments of :mod:`jamkit.backends.pymunk.ring` (one body per segment, so that the
ring can shrink: :meth:`PymunkScene.set_wall_speed`).

**Material.** pymunk combines the two shapes of a contact by *multiplying* their ``friction`` and
``elasticity``; each disk gets :math:`\\sqrt{\\mu}` and :math:`\\sqrt{e}` so that a disk pair has
friction mu and restitution e, and the wall segments :math:`\\mu_w/\\sqrt{\\mu}` and
:math:`\\sqrt{e}`, so that a disk-wall pair has the wall's mu_w (``CircularWall.mu``, default the disks').

**Space settings.** gravity 0; sleeping off (``sleep_time_threshold = inf``); ``collision_slop``
(overlap left uncorrected), ``collision_bias`` (fraction of overlap left after one time unit: 1 turns the
correction off), ``iterations`` (solver sweeps per step) and ``damping`` (velocity fraction kept per time
unit) are parameters of :class:`PymunkScene`; what each does to a packing is measured in docs/pymunk.md.

**Units.** Lengths in d_S, masses m = pi r^2. pymunk has no stiffness, hence no t0; times and velocities
are in whatever unit the caller's velocities use.

**Bulk I/O.** Positions, velocities, spins and contacts are read, and velocities and spins written
(:meth:`PymunkScene.set_velocities`), with ``pymunk.batch``: one C loop over the bodies or arbiters,
into or out of a buffer numpy views. ``python benchmarks/pymunk_io.py`` (2-core shared machine, best of
7): reading x, v and spins at N = 500 takes 0.07 ms against 0.79 ms body by body, at N = 5000 0.50 ms
against 28 ms; writing v and spins 0.10 against 0.58 ms and 0.81 against 26 ms.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pymunk
import pymunk.batch as _batch

from ...boundary import CircularWall
from ...errors import InputError
from ...packing import Packing
from .ring import WALL_THICKNESS, ring_area, ring_radius, segments_for

__all__ = ["WALL", "PymunkContacts", "PymunkEvents", "PymunkScene"]

#: Index that stands for the container wall in contact pairs and events.
WALL = -1

#: Wall segments share a collision group: shapes of one non-zero group never collide with each other.
_WALL_FILTER = pymunk.ShapeFilter(group=1)

_BF = _batch.BodyFields
_AF = _batch.ArbiterFields
_ARB_INTS = _AF.BODY_A_ID | _AF.BODY_B_ID | _AF.CONTACT_COUNT
_ARB_FLOATS = _AF.TOTAL_IMPULSE | _AF.NORMAL | _AF.POINT_A_1 | _AF.POINT_B_1 | _AF.DISTANCE_1
# Float layout per arbiter, in the order pymunk writes the fields: impulse (2), normal (2),
# point A (2), point B (2), distance (1).
_NF = 9


@dataclass(frozen=True)
class PymunkContacts:
    """Contacts as pymunk sees them, in jamkit's conventions (:class:`jamkit.measure.Contacts`).

    Disk-disk: ``pairs`` (M, 2) i < j sorted by i*N + j, overlap ``u`` = -distance of pymunk's contact
    point (d_S), unit ``normal`` from i to j, contact point ``point`` (midpoint of the two surface
    points, = x_i + (r_i - u/2) n, Eq. 2), ``impulse`` the normal impulse of the last step.
    Disk-wall: ``wall_index`` (K,) sorted, ``wall_u``, outward ``wall_normal``, ``wall_point``,
    ``wall_impulse``.
    """

    pairs: np.ndarray
    u: np.ndarray
    normal: np.ndarray
    point: np.ndarray
    impulse: np.ndarray
    wall_index: np.ndarray
    wall_u: np.ndarray
    wall_normal: np.ndarray
    wall_point: np.ndarray
    wall_impulse: np.ndarray

    @property
    def n_contacts(self) -> int:
        """Number of disk-disk contacts."""
        return int(self.pairs.shape[0])

    def deepest_wall(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """One wall contact per disk, its deepest: (disk indices (K,), depths (K,), normals (K, 2)).

        A disk pressed into the ring overlaps the neighbouring chords too (their lines pass within its
        depth); the deepest chord is the nearest, the one the circle comparison is about."""
        if self.wall_index.size == 0:
            return self.wall_index, self.wall_u, self.wall_normal
        order = np.lexsort((-self.wall_u, self.wall_index))
        k = self.wall_index[order]
        first = np.ones(k.shape[0], bool)
        first[1:] = k[1:] != k[:-1]
        sel = order[first]
        return self.wall_index[sel], self.wall_u[sel], self.wall_normal[sel]


@dataclass
class PymunkEvents:
    """Contacts that began and ended (pymunk ``begin`` / ``separate`` callbacks), in call order.

    Each entry is a pair (i, j) with i < j, or (i, -1) for disk i and the wall (:data:`WALL`). pymunk
    calls ``separate`` on the step after the shapes stop overlapping, and always pairs it with an
    earlier ``begin``.
    """

    began: list = field(default_factory=list)
    ended: list = field(default_factory=list)

    def clear(self) -> None:
        """Forget the recorded begin and separate events."""
        self.began.clear()
        self.ended.clear()

    def as_contact_events(self):
        """The same events as a :class:`jamkit.events.ContactEvents` (net change: a contact that began
        and ended within the recorded interval is dropped)."""
        from ...events import ContactEvents

        began, ended = set(self.began), set(self.ended)
        b, e = began - ended, ended - began

        def pairs(s):
            return sorted((i, j) for i, j in s if j != WALL)

        def wall(s):
            return sorted(i for i, j in s if j == WALL)

        return ContactEvents(began=np.array(pairs(b), np.int64).reshape(-1, 2),
                             ended=np.array(pairs(e), np.int64).reshape(-1, 2),
                             wall_began=np.array(wall(b), np.int64), wall_ended=np.array(wall(e), np.int64))


class PymunkScene:
    """A :class:`jamkit.Packing` rebuilt as a pymunk ``Space`` (the ring: :mod:`jamkit.backends.pymunk.ring`).

    Parameters
    ----------
    packing : the disks (positions, radii, velocities, spins) and their container; a
        :class:`~jamkit.CircularWall` becomes the segment ring, a periodic box is refused (pymunk has
        no periodic boundaries) unless ``open_space``.
    restitution : normal restitution e of every contact (pymunk elasticity of the pair), 0..1.
    mu : friction of disk pairs; default the packing's ``law.mu``. The wall uses ``CircularWall.mu``
        when set.
    n_segments : ring segments; default :func:`segments_for` (R, :data:`RING_TOLERANCE`).
    iterations, collision_slop, collision_bias, damping : pymunk Space settings (docs/pymunk.md).
    open_space : no container at all (isolated collisions).
    events : record begin/separate callbacks into :attr:`events`.

    >>> import jamkit
    >>> p = jamkit.Packing([[0.0, 0.0], [0.99, 0.0]], [0.5, 0.5], boundary=jamkit.CircularWall(radius=3.0))
    >>> scene = PymunkScene(p)
    >>> c = scene.contacts()
    >>> c.pairs.tolist(), round(float(c.u[0]), 12), (c.normal[0].round(12) + 0.0).tolist()
    ([[0, 1]], 0.01, [1.0, 0.0])
    """

    def __init__(self, packing: Packing, *, restitution: float = 0.0, mu: float | None = None,
                 n_segments: int | None = None, iterations: int = 10, collision_slop: float = 0.0,
                 collision_bias: float | None = None, damping: float = 1.0, open_space: bool = False,
                 events: bool = False, wall_thickness: float = WALL_THICKNESS):
        if not isinstance(packing, Packing):
            raise InputError("PymunkScene needs a jamkit.Packing.")
        e = float(restitution)
        if not 0.0 <= e <= 1.0:
            raise InputError(f"restitution must be in [0, 1], got {restitution!r}.")
        mu = packing.law.mu if mu is None else float(mu)
        if not (math.isfinite(mu) and mu >= 0):
            raise InputError(f"friction mu must be >= 0, got {mu!r}.")
        if not isinstance(iterations, (int, np.integer)) or iterations < 1:
            raise InputError(f"iterations must be a positive integer, got {iterations!r}.")
        if not (math.isfinite(collision_slop) and collision_slop >= 0):
            raise InputError(f"collision_slop must be >= 0, got {collision_slop!r}.")
        if collision_bias is not None and not (0.0 <= collision_bias <= 1.0):
            raise InputError(f"collision_bias must be in [0, 1], got {collision_bias!r}.")
        if not 0.0 < damping <= 1.0:
            raise InputError(f"damping (velocity fraction kept per time unit) must be in (0, 1], got {damping!r}.")
        R = None if open_space else ring_radius(packing, "a PymunkScene (or open_space=True for isolated disks)")
        self.packing = packing
        self.restitution, self.mu = e, mu
        self.n = packing.n
        space = pymunk.Space()
        space.gravity = (0.0, 0.0)
        space.sleep_time_threshold = math.inf
        space.iterations = int(iterations)
        space.collision_slop = float(collision_slop)
        if collision_bias is not None:
            space.collision_bias = float(collision_bias)
        space.damping = float(damping)
        self.space = space
        self.radii = packing.radii.copy()
        masses, inertia = packing.masses, packing.inertia
        vel = packing.velocities
        spins = packing.spins
        fr, el = math.sqrt(mu), math.sqrt(e)
        self.bodies, self.shapes = [], []
        index: dict = {}
        for k in range(self.n):
            body = pymunk.Body(float(masses[k]), float(inertia[k]))
            body.position = (float(packing.positions[k, 0]), float(packing.positions[k, 1]))
            if vel is not None:
                body.velocity = (float(vel[k, 0]), float(vel[k, 1]))
            if spins is not None:
                body.angular_velocity = float(spins[k])
            shape = pymunk.Circle(body, float(self.radii[k]))
            shape.friction, shape.elasticity = fr, el
            space.add(body, shape)
            self.bodies.append(body)
            self.shapes.append(shape)
            index[body.id] = k
        self.wall_bodies, self.wall_shapes = [], []
        self.n_segments = 0
        self.wall_thickness = float(wall_thickness)
        if R is not None:
            mu_w = packing.boundary.mu if packing.boundary.mu is not None else mu
            if mu_w > 0 and mu == 0:
                raise InputError("a frictional wall with frictionless disks cannot be built in pymunk "
                                 "(pair friction is the product of the two shapes' values).")
            fw = mu_w / fr if mu_w > 0 else 0.0
            n = segments_for(R) if n_segments is None else int(n_segments)
            if n < 3:
                raise InputError(f"n_segments must be >= 3, got {n_segments!r}.")
            self.n_segments = n
            s = self.wall_thickness
            half = 1.02 * (R + s) * math.tan(math.pi / n)  # 2 % longer: corners stay closed as the ring shrinks
            ang = 2.0 * math.pi * np.arange(n) / n
            self._wall_dirs = np.column_stack((np.cos(ang), np.sin(ang)))
            for k in range(n):
                c, sn = self._wall_dirs[k]
                body = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
                body.position = (float((R + s) * c), float((R + s) * sn))
                a, b = (float(half * sn), float(-half * c)), (float(-half * sn), float(half * c))
                seg = pymunk.Segment(body, a, b, s)
                seg.friction, seg.elasticity = fw, el
                seg.filter = _WALL_FILTER  # neighbouring segments overlap; they must not collide
                space.add(body, seg)
                self.wall_bodies.append(body)
                self.wall_shapes.append(seg)
                index[body.id] = WALL
        ids = np.array(sorted(index), dtype=np.uintp)
        self._ids = ids
        self._id_index = np.array([index[int(i)] for i in ids], dtype=np.int64)
        self._shape_index = {sh: k for k, sh in enumerate(self.shapes)}
        for sh in self.wall_shapes:
            self._shape_index[sh] = WALL
        self._buf = _batch.Buffer()
        self.events = PymunkEvents()
        if events:
            space.on_collision(begin=self._begin, separate=self._separate)
        self.time = 0.0
        self.wall_speed = 0.0
        self._dirty = True

    # --- events -------------------------------------------------------------------------------
    def _pair(self, arbiter) -> tuple[int, int]:
        a, b = arbiter.shapes
        i, j = self._shape_index[a], self._shape_index[b]
        if i == WALL or (j != WALL and j < i):
            i, j = j, i
        return (j, i) if i == WALL else (i, j)

    def _begin(self, arbiter, space, data) -> None:
        self.events.began.append(self._pair(arbiter))

    def _separate(self, arbiter, space, data) -> None:
        self.events.ended.append(self._pair(arbiter))

    # --- bulk reads and writes ----------------------------------------------------------------
    def _read_all(self, fields, width: int) -> tuple[np.ndarray, np.ndarray]:
        """Every body in pymunk's iteration order: its disk index (or WALL) (B,) and values (B, width)."""
        buf = self._buf
        buf.clear()
        _batch.get_space_bodies(self.space, _BF.BODY_ID | fields, buf)
        ids = np.frombuffer(buf.int_buf(), dtype=np.uintp)
        vals = np.frombuffer(buf.float_buf(), dtype=np.float64).reshape(-1, width).copy()
        return self._id_index[np.searchsorted(self._ids, ids)], vals

    def _write_all(self, fields, vals: np.ndarray) -> None:
        """Write (B, width) values to every body, in the order :meth:`_read_all` returns them."""
        buf = _batch.Buffer()  # a fresh one: it borrows our array, which a reused buffer would grow
        buf.set_float_buf(np.ascontiguousarray(vals, dtype=np.float64).reshape(-1))
        _batch.set_space_bodies(self.space, fields, buf)

    def _bodies(self, fields, width: int) -> np.ndarray:
        idx, vals = self._read_all(fields, width)
        disk = idx >= 0
        out = np.empty((self.n, width))
        out[idx[disk]] = vals[disk]
        return out

    def set_velocities(self, velocities=None, spins=None) -> None:
        """Set the disks' velocities (N, 2) and/or spins (N,) in one bulk write (``None``: keep them);
        the wall keeps its own."""
        fields = _BF.VELOCITY | _BF.ANGULAR_VELOCITY
        idx, vals = self._read_all(fields, 3)
        disk = idx >= 0
        for name, new, cols, width in (("velocities", velocities, slice(0, 2), 2), ("spins", spins, slice(2, 3), 1)):
            if new is None:
                continue
            a = np.asarray(new, dtype=float)
            if a.size != self.n * width or not np.all(np.isfinite(a)):
                raise InputError(f"{name} must be {self.n * width} finite numbers ({self.n} disks), got shape "
                                 f"{a.shape}.")
            vals[disk, cols] = a.reshape(self.n, width)[idx[disk]]
        self._write_all(fields, vals)

    @property
    def positions(self) -> np.ndarray:
        """(N, 2) disk centres (d_S)."""
        return self._bodies(_BF.POSITION, 2)

    @property
    def velocities(self) -> np.ndarray:
        """(N, 2) disk velocities."""
        return self._bodies(_BF.VELOCITY, 2)

    @property
    def spins(self) -> np.ndarray:
        """(N,) disk angular velocities."""
        return self._bodies(_BF.ANGULAR_VELOCITY, 1)[:, 0]

    def state(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Positions (N, 2), velocities (N, 2) and spins (N,) in one bulk read."""
        out = self._bodies(_BF.POSITION | _BF.VELOCITY | _BF.ANGULAR_VELOCITY, 5)
        return out[:, :2].copy(), out[:, 2:4].copy(), out[:, 4].copy()

    # --- the wall -----------------------------------------------------------------------------
    @property
    def apothem(self) -> float:
        """Inner radius h of the ring (distance from the centre to the segments' inner surface), d_S."""
        if not self.wall_bodies:
            raise InputError("this scene has no wall.")
        p = self.wall_bodies[0].position
        return math.hypot(p.x, p.y) - self.wall_thickness

    @property
    def area(self) -> float:
        """Container area, the n-gon :func:`ring_area` (d_S^2)."""
        return ring_area(self.apothem, self.n_segments)

    @property
    def rho_v(self) -> float:
        """Volume density :math:`\\rho_V = \\sum \\pi r^2 / A^*` with the polygon area (Eq. 5)."""
        return self.packing.disk_area / self.area

    def set_wall_speed(self, speed: float) -> None:
        """Move every segment towards the centre at ``speed`` (negative: outwards), d_S per time unit."""
        if not self.wall_bodies:
            raise InputError("this scene has no wall.")
        self.wall_speed = float(speed)
        for body, (c, s) in zip(self.wall_bodies, self._wall_dirs):
            body.velocity = (float(-speed * c), float(-speed * s))

    def wall_gaps(self, positions: np.ndarray | None = None) -> np.ndarray:
        """(N,) gap between each disk and the polygon's inner surface, :math:`\\min_k (h - x\\cdot\\hat n_k) - r`
        (negative: overlap); exact for a convex polygon, evaluated on the two nearest chords."""
        pos = self.positions if positions is None else positions
        n = self.n_segments
        theta = np.arctan2(pos[:, 1], pos[:, 0])
        k0 = np.floor(theta * n / (2 * np.pi)).astype(np.int64)
        best = np.full(pos.shape[0], -np.inf)
        for k in (k0, k0 + 1):
            a = 2 * np.pi * (k % n) / n
            best = np.maximum(best, pos[:, 0] * np.cos(a) + pos[:, 1] * np.sin(a))
        return self.apothem - best - self.radii

    # --- contacts -----------------------------------------------------------------------------
    def contacts(self) -> PymunkContacts:
        """The touching pairs, depths, normals and points as pymunk's collision detection finds them at
        the current positions, with the normal impulses of the last step (zero before any step).

        pymunk moves bodies *before* it detects collisions, so after a step the arbiters hold the contacts
        of exactly the current positions. Before the first step a collision pass that moves nothing is
        run first (:meth:`_probe`).
        """
        if self._dirty:
            self._probe()
        return self._read_arbiters()

    def _read_arbiters(self) -> PymunkContacts:
        buf = self._buf
        buf.clear()
        _batch.get_space_arbiters(self.space, _ARB_INTS | _ARB_FLOATS, buf)
        ints = np.frombuffer(buf.int_buf(), dtype=np.uintp).reshape(-1, 3)
        fl = np.frombuffer(buf.float_buf(), dtype=np.float64).reshape(-1, _NF)
        live = ints[:, 2] > 0  # cached arbiters of pairs that no longer touch report 0 points
        ints, fl = ints[live], fl[live]
        a, b = self._lookup(ints[:, 0]), self._lookup(ints[:, 1])
        imp, nrm, pa, pb, dist = fl[:, 0:2], fl[:, 2:4], fl[:, 4:6], fl[:, 6:8], fl[:, 8]
        jn = np.abs(np.einsum("ij,ij->i", imp, nrm))
        point = 0.5 * (pa + pb)
        disk = (a >= 0) & (b >= 0)
        # disk-disk: order i < j, normal from i to j (pymunk's points from body A to body B)
        ad, bd, nd = a[disk], b[disk], nrm[disk]
        flip = ad > bd
        i, j = np.where(flip, bd, ad), np.where(flip, ad, bd)
        nd = np.where(flip[:, None], -nd, nd)
        order = np.argsort(i * self.n + j, kind="stable")
        pairs = np.column_stack((i, j))[order].astype(np.int64).reshape(-1, 2)
        # disk-wall: normal outward, from the disk to the wall
        wall = ((a >= 0) & (b == WALL)) | ((a == WALL) & (b >= 0))
        aw, bw, nw = a[wall], b[wall], nrm[wall]
        disk_is_b = aw == WALL
        k = np.where(disk_is_b, bw, aw)
        nw = np.where(disk_is_b[:, None], -nw, nw)
        worder = np.argsort(k, kind="stable")
        return PymunkContacts(
            pairs=pairs, u=-dist[disk][order], normal=nd[order].reshape(-1, 2), point=point[disk][order].reshape(-1, 2),
            impulse=jn[disk][order], wall_index=k[worder].astype(np.int64), wall_u=-dist[wall][worder],
            wall_normal=nw[worder].reshape(-1, 2), wall_point=point[wall][worder].reshape(-1, 2),
            wall_impulse=jn[wall][worder],
        )

    def _lookup(self, ids: np.ndarray) -> np.ndarray:
        """Disk index (or WALL) of pymunk body ids; -2 for bodies the scene did not build."""
        pos = np.minimum(np.searchsorted(self._ids, ids), self._ids.shape[0] - 1)
        return np.where(self._ids[pos] == ids, self._id_index[pos], -2)

    def _probe(self) -> None:
        """One collision pass that moves nothing.

        All velocities are set to zero and the overlap correction off, then the space steps by 1e-300:
        the position update x += (v + v_bias) dt leaves every coordinate unchanged to the last bit,
        collisions are detected at these positions and the solver applies no impulse (every relative
        velocity and bias velocity is 0). Velocities and the correction are restored afterwards. The
        next step warm-starts from the probe's cached impulses scaled by dt / 1e-300; they are exactly
        0, so the trajectory is bit-identical to one without a probe (tested).
        """
        fields = _BF.VELOCITY | _BF.ANGULAR_VELOCITY
        _, saved = self._read_all(fields, 3)
        self._write_all(fields, np.zeros_like(saved))
        bias = self.space.collision_bias
        self.space.collision_bias = 1.0
        self.space.step(1e-300)
        self.space.collision_bias = bias
        self._write_all(fields, saved)
        self._dirty = False

    # --- stepping -----------------------------------------------------------------------------
    def step(self, dt: float, n_steps: int = 1) -> None:
        """Advance ``n_steps`` steps of ``dt`` (events, if recorded, accumulate in :attr:`events`)."""
        if not (math.isfinite(dt) and dt > 0):
            raise InputError(f"time step dt must be > 0, got {dt!r}.")
        for _ in range(int(n_steps)):
            self.space.step(dt)
        self.time += dt * int(n_steps)
        self._dirty = False

    def to_packing(self, at_rest: bool = False) -> Packing:
        """The current state as a :class:`jamkit.Packing`; the container becomes the CircularWall of radius
        equal to the ring's apothem (tangent to every chord at its midpoint)."""
        pos, vel, w = self.state()
        bnd = self.packing.boundary
        if self.wall_bodies:
            bnd = CircularWall(radius=self.apothem, kn=bnd.kn, mu=bnd.mu)
        if at_rest:
            vel, w = None, None
        law = self.packing.law
        return Packing(pos, self.radii, boundary=bnd, law=law, velocities=vel,
                       spins=w if law.frictional else None)
