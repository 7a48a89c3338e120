"""The same scene in pymunk (Chipmunk2D), an impulse-based rigid-body engine, for cross-checks.

pymunk has no contact stiffness: contacts are velocity constraints solved by sequential impulses, and
overlaps are pushed out by a separate "bias" pseudo-velocity. So overlaps, forces and absolute pressures
are not comparable with jamkit's soft disks. What pymunk checks independently is *geometry* (which pairs
touch, where, along which normal, how deep), *collision outcomes* (restitution, Coulomb stick/slip) and
*hard-disk jamming* (the soft solver's zero-pressure limit). See ``docs/pymunk.md``.

**Scene.** Disk k is a dynamic body with mass :math:`m = \\pi r^2` and moment :math:`I = m r^2/2` (the
same as :class:`jamkit.Packing`) carrying a ``Circle`` of the same radius. The circular container of
radius R is a ring of ``n`` ``Segment`` shapes of radius (half-thickness) ``s``, each on its own
kinematic body so that the ring can shrink: segment k lies on the line :math:`x\\cdot\\hat n_k = h + s`
with :math:`\\hat n_k = (\\cos 2\\pi k/n, \\sin 2\\pi k/n)`, so its inner surface is the line
:math:`x\\cdot\\hat n_k = h`. The container is the regular n-gon of apothem (inner radius) ``h``; built from
a :class:`jamkit.CircularWall` it has h = R: the polygon touches the circle at the chord midpoints and
lies outside it elsewhere, by at most

.. math:: \\delta_\\mathrm{ring} = R\\,(1/\\cos(\\pi/n) - 1) \\approx R\\,\\pi^2/(2n^2)

at the corners. A disk at distance :math:`\\rho` from the centre, at angle :math:`\\delta \\le \\pi/n`
from the nearest chord normal, overlaps the circle by :math:`u = \\rho + r - R` and the segment by
:math:`u_\\mathrm{seg} = \\rho\\cos\\delta + r - R`, so :math:`0 \\le u - u_\\mathrm{seg} \\le
R(1 - \\cos(\\pi/n))` (:func:`ring_error`) and the normals differ by at most :math:`\\pi/n`. The default
``n`` keeps this below :data:`RING_TOLERANCE`; the geometry check uses :data:`GEOMETRY_RING_TOLERANCE`.
Polygon area :math:`A^* = n h^2 \\tan(\\pi/n)`.

**Material.** pymunk combines the two shapes of a contact by *multiplying* their ``friction`` and
``elasticity``; each disk gets :math:`\\sqrt{\\mu}` and :math:`\\sqrt{e}` so that a disk pair has
friction mu and restitution e, and the wall segments :math:`\\mu_w/\\sqrt{\\mu}` and
:math:`\\sqrt{e}`, so that a disk-wall pair has the wall's mu_w (``CircularWall.mu``, default the disks').

**Space settings.** gravity 0; sleeping off (``sleep_time_threshold = inf``); ``collision_slop``
(overlap left uncorrected), ``collision_bias`` (fraction of overlap left after one time unit: 1 turns the
correction off), ``iterations`` (solver sweeps per step) and ``damping`` (velocity fraction kept per time
unit) are parameters of :class:`PymunkScene`; what each does to a packing is measured in docs/pymunk.md.

**Units.** Lengths in d_S, masses m = pi r^2. pymunk has no stiffness, hence no t0; times and velocities
are in whatever unit the caller's velocities use (the two-disk collision results are dimensionless).

**Bulk reads.** Positions, velocities and contacts are read with ``pymunk.batch`` (one C loop over the
bodies or arbiters, into a buffer numpy views), 20-50 times faster than the per-body Python API
(measured: N = 500, 0.02 ms against 0.44 ms; N = 5000, 0.13 ms against 6.9 ms).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..boundary import CircularWall, PeriodicBox
from ..errors import InputError
from ..packing import Packing

try:
    import pymunk
    import pymunk.batch as _batch
    from pymunk._chipmunk_cffi import lib as _lib
except ImportError as _exc:  # pragma: no cover - exercised in a subprocess test
    raise InputError(
        "the pymunk backend needs pymunk >= 7, which is not installed: pip install jamkit[pymunk]"
    ) from _exc

__all__ = [
    "PymunkScene", "PymunkContacts", "PymunkEvents", "ring_error", "segments_for", "contact_geometry",
    "two_disk_collision", "RING_TOLERANCE", "WALL", "HardJamming", "compress_to_jamming", "WALL_THICKNESS",
    "ring_area", "touching", "GEOMETRY_RING_TOLERANCE",
]

#: Index that stands for the container wall in contact pairs and events.
WALL = -1

#: Largest polygon error R (1 - cos(pi/n)) of a scene's default ring, in d_S: 1e-4 d_S, the gap
#: tolerance of the jamming analysis and below the residual overlaps of a pymunk packing (~1e-4 d_S);
#: n ~ pi sqrt(R / 2e-4) segments (R = 21: 1020), each a kinematic body costing ~0.5 us per step.
RING_TOLERANCE = 1e-4

#: Polygon error of the ring used by the geometry cross-check (``contact_geometry(wall='ring')``):
#: 1e-6 d_S (R = 15: 8600 segments; only one collision pass is run).
GEOMETRY_RING_TOLERANCE = 1e-6

#: Half-thickness of the wall segments, in d_S. A disk tunnels through a segment only if it moves more
#: than r + s = 1 d_S or more in one step; nothing in jamkit's scenes comes close.
WALL_THICKNESS = 0.05

#: Wall segments share a collision group: shapes of one non-zero group never collide with each other.
_WALL_FILTER = pymunk.ShapeFilter(group=1)

_BF = _batch.BodyFields
_AF = _batch.ArbiterFields
_ARB_INTS = _AF.BODY_A_ID | _AF.BODY_B_ID | _AF.CONTACT_COUNT
_ARB_FLOATS = _AF.TOTAL_IMPULSE | _AF.NORMAL | _AF.POINT_A_1 | _AF.POINT_B_1 | _AF.DISTANCE_1
# Float layout per arbiter, in the order pymunk writes the fields: impulse (2), normal (2),
# point A (2), point B (2), distance (1).
_NF = 9


def ring_error(radius: float, n_segments: int) -> float:
    """Largest gap between a circle of radius R and a ring of n chords touching it at their midpoints,
    measured along a disk's radius: :math:`R(1 - \\cos(\\pi / n))` (units of R).

    >>> f"{ring_error(15.0, 2720):.2e}"
    '1.00e-05'
    """
    if n_segments < 3:
        raise InputError(f"a ring needs at least 3 segments, got {n_segments!r}.")
    return float(radius) * (1.0 - math.cos(math.pi / n_segments))


def segments_for(radius: float, tol: float = RING_TOLERANCE) -> int:
    """Fewest segments n >= 64 with :func:`ring_error` (R, n) <= ``tol``: n = ceil(pi / acos(1 - tol/R)).

    >>> segments_for(15.0, 1e-5)
    2721
    """
    radius, tol = float(radius), float(tol)
    if not (radius > 0 and tol > 0):
        raise InputError("segments_for needs a positive radius and tolerance.")
    if tol >= radius:
        return 64
    n = max(64, math.ceil(math.pi / math.acos(1.0 - tol / radius)))
    while ring_error(radius, n) > tol:  # guard the rounding of acos near 1
        n += 1
    return n


def ring_area(apothem: float, n_segments: int) -> float:
    """Area of the regular n-gon of apothem h: :math:`n h^2 \\tan(\\pi/n)` (the pymunk container)."""
    return n_segments * apothem**2 * math.tan(math.pi / n_segments)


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
        self.began.clear()
        self.ended.clear()

    def as_contact_events(self):
        """The same events as a :class:`jamkit.events.ContactEvents` (net change: a contact that began
        and ended within the recorded interval is dropped)."""
        from ..events import ContactEvents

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
    """A :class:`jamkit.Packing` rebuilt as a pymunk ``Space`` (see the module docstring for geometry).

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
        if isinstance(packing.boundary, PeriodicBox) and not open_space:
            raise InputError("pymunk has no periodic boundaries; use a CircularWall packing "
                             "(or open_space=True for isolated disks).")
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
        if isinstance(packing.boundary, CircularWall) and not open_space:
            R = packing.boundary.radius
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

    # --- bulk reads ---------------------------------------------------------------------------
    def _bodies(self, fields, width: int) -> tuple[np.ndarray, np.ndarray]:
        buf = self._buf
        buf.clear()
        _batch.get_space_bodies(self.space, _BF.BODY_ID | fields, buf)
        ids = np.frombuffer(buf.int_buf(), dtype=np.uintp)
        vals = np.frombuffer(buf.float_buf(), dtype=np.float64).reshape(-1, width)
        idx = self._id_index[np.searchsorted(self._ids, ids)]
        disk = idx >= 0
        out = np.empty((self.n, width))
        out[idx[disk]] = vals[disk]
        return out, vals[~disk]

    @property
    def positions(self) -> np.ndarray:
        """(N, 2) disk centres (d_S)."""
        return self._bodies(_BF.POSITION, 2)[0]

    @property
    def velocities(self) -> np.ndarray:
        """(N, 2) disk velocities."""
        return self._bodies(_BF.VELOCITY, 2)[0]

    @property
    def spins(self) -> np.ndarray:
        """(N,) disk angular velocities."""
        return self._bodies(_BF.ANGULAR_VELOCITY, 1)[0][:, 0]

    def state(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Positions (N, 2), velocities (N, 2) and spins (N,) in one bulk read."""
        out, _ = self._bodies(_BF.POSITION | _BF.VELOCITY | _BF.ANGULAR_VELOCITY, 5)
        return out[:, :2].copy(), out[:, 2:4].copy(), out[:, 4].copy()

    def kinetic_energy(self) -> float:
        """Translational plus rotational kinetic energy of the disks."""
        _, v, w = self.state()
        m = self.packing.masses
        return float(0.5 * np.sum(m * np.sum(v * v, axis=1)) + 0.5 * np.sum(self.packing.inertia * w * w))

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

    def set_apothem(self, h: float) -> None:
        """Place the ring at inner radius ``h`` (a jump, no wall velocity)."""
        if not self.wall_bodies:
            raise InputError("this scene has no wall.")
        d = float(h) + self.wall_thickness
        for body, (c, s) in zip(self.wall_bodies, self._wall_dirs):
            body.position = (float(d * c), float(d * s))
        self._dirty = True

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
        of exactly the current positions. Before the first step, or after the wall was moved by hand,
        a collision pass that moves nothing is run first (:meth:`_probe`).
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
        collisions are detected at these positions and the solver applies no impulse. Velocities and
        the correction are restored afterwards, and the stored previous time step is reset to 0 so
        that the next real step does not rescale the probe's (zero) warm-start impulses by dt / 1e-300.
        """
        saved = [(b.velocity, b.angular_velocity) for b in self.bodies]
        wall_v = [b.velocity for b in self.wall_bodies]
        for b in self.bodies + self.wall_bodies:
            b.velocity = (0.0, 0.0)
            b.angular_velocity = 0.0
        bias = self.space.collision_bias
        self.space.collision_bias = 1.0
        self.space.step(1e-300)
        self.space.collision_bias = bias
        _lib.cpSpaceSetCurrentTimeStep(self.space._space, 0.0)
        for b, (v, w) in zip(self.bodies, saved):
            b.velocity, b.angular_velocity = v, w
        for b, v in zip(self.wall_bodies, wall_v):
            b.velocity = v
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


def contact_geometry(packing: Packing, *, wall: str = "tangent", n_segments: int | None = None) -> PymunkContacts:
    """The contacts of a static configuration according to pymunk's collision detection.

    Disk-disk contacts come from a Space holding the disks (circle-circle test
    :math:`|x_j - x_i|^2 < (r_i + r_j)^2`, normal (x_j - x_i)/|x_j - x_i|, depth r_i + r_j - |x_j - x_i|).
    Disk-wall contacts against

    * ``wall='tangent'`` (exact): for every disk a segment tangent to the container circle at the disk's
      polar angle, i.e. the line :math:`x\\cdot\\hat x_k = R`; pymunk's distance from the disk to that
      line is exactly R - |x_k|, so its depth is jamkit's :math:`u = |x_k| + r_k - R` and its normal the
      radial direction. Contacts of a disk with another disk's tangent segment are discarded.
    * ``wall='ring'``: the scene's segment ring (the container pymunk simulates; default
      :data:`GEOMETRY_RING_TOLERANCE`), depths within :func:`ring_error` below jamkit's and normals within
      pi/n. A disk pressed into the ring also touches neighbouring chords: see
      :meth:`PymunkContacts.deepest_wall`.

    >>> import jamkit
    >>> p = jamkit.Packing([[0.0, 0.0], [2.4, 0.0]], [0.5, 0.7], boundary=jamkit.CircularWall(radius=3.0))
    >>> c = contact_geometry(p)
    >>> c.wall_index.tolist(), round(float(c.wall_u[0]), 12), c.wall_normal[0].round(12).tolist()
    ([1], 0.1, [1.0, 0.0])
    """
    if not isinstance(packing, Packing):
        raise InputError("contact_geometry needs a jamkit.Packing.")
    if not isinstance(packing.boundary, CircularWall):
        raise InputError("contact_geometry compares against pymunk, which has no periodic boundaries; "
                         "use a CircularWall packing.")
    if wall == "ring":
        n = segments_for(packing.boundary.radius, GEOMETRY_RING_TOLERANCE) if n_segments is None else n_segments
        return PymunkScene(packing, n_segments=n).contacts()
    if wall != "tangent":
        raise InputError(f"wall must be 'tangent' or 'ring', got {wall!r}.")
    scene = PymunkScene(packing, open_space=True)
    c = scene.contacts()
    R = packing.boundary.radius
    pos = packing.positions
    rr = np.hypot(pos[:, 0], pos[:, 1])
    holder = pymunk.Body(body_type=pymunk.Body.STATIC)
    widx, wu, wn, wp = [], [], [], []
    # Candidates: disks within 2 r of the wall (a farther disk cannot reach its tangent line). Each is
    # tested against its own tangent segment with pymunk's pairwise collision routine (the one the
    # space uses), so no disk meets another disk's segment.
    for k in np.flatnonzero(rr + 2 * packing.radii > R):
        cx, sx = (pos[k] / rr[k]) if rr[k] > 0 else (1.0, 0.0)
        half = 2.0 * float(packing.radii[k])
        seg = pymunk.Segment(holder, (float(R * cx - half * sx), float(R * sx + half * cx)),
                             (float(R * cx + half * sx), float(R * sx - half * cx)), 0.0)
        seg.cache_bb()
        # Shape.shapes_collide asserts a contact exists (pymunk 7.3); call Chipmunk's routine directly.
        cps = _lib.cpShapesCollide(scene.shapes[k]._shape, seg._shape)
        if cps.count > 0:
            pt = cps.points[0]
            widx.append(int(k))
            wu.append(-pt.distance)
            wn.append((cps.normal.x, cps.normal.y))
            wp.append((0.5 * (pt.pointA.x + pt.pointB.x), 0.5 * (pt.pointA.y + pt.pointB.y)))
    return PymunkContacts(
        pairs=c.pairs, u=c.u, normal=c.normal, point=c.point, impulse=c.impulse,
        wall_index=np.array(widx, np.int64), wall_u=np.array(wu, float),
        wall_normal=np.array(wn, float).reshape(-1, 2), wall_point=np.array(wp, float).reshape(-1, 2),
        wall_impulse=np.zeros(len(widx)),
    )


# --- hard-disk jamming ------------------------------------------------------------------------------

@dataclass(frozen=True)
class HardJamming:
    """The jamming point of a hard-disk compression in pymunk (:func:`compress_to_jamming`).

    ``rho_v`` : volume density sum(pi r^2) / A* with the polygon area A* when the wall was blocked.
    ``z``, ``z_no_rattlers``, ``rattler_fraction``, ``n_wall_contacts`` : contact numbers (Eq. 7) with
        "touching" = gap below ``gap_tol`` (d_S), overlaps included; rattlers by jamkit's rule.
    ``mean_overlap``, ``max_overlap`` : residual overlaps of the disk-disk contacts (d_S).
    ``pressure`` : wall impulse per time and length at detection (pymunk units; not P*).
    ``packing`` : the state at jamming as a :class:`jamkit.Packing` (CircularWall of radius = apothem).
    ``sim_time``, ``steps``, ``wall_seconds`` : simulated time, pymunk steps, CPU time.
    ``z_by_tol`` : {gap_tol: (z, z_no_rattlers)} for a decade ladder of tolerances.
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

    def as_dict(self) -> dict:
        return dict(rho_v=self.rho_v, z=self.z, z_no_rattlers=self.z_no_rattlers,
                    rattler_fraction=self.rattler_fraction, n_wall_contacts=self.n_wall_contacts,
                    mean_overlap=self.mean_overlap, max_overlap=self.max_overlap, pressure=self.pressure,
                    gap_tol=self.gap_tol, sim_time=self.sim_time, steps=self.steps,
                    wall_seconds=self.wall_seconds)


def touching(scene: "PymunkScene", gap_tol: float, positions: np.ndarray | None = None):
    """Contacts with gap below ``gap_tol`` (d_S): disk pairs (M, 2) i < j, their gaps, disk indices at
    the polygon wall and their gaps. Gaps are signed (negative: overlap)."""
    from ..neighbors import verlet_pairs

    pos = scene.positions if positions is None else positions
    r = scene.radii
    pairs = verlet_pairs(pos, r, CircularWall(radius=1e9), max(float(gap_tol), 0.0))
    d = pos[pairs[:, 1]] - pos[pairs[:, 0]]
    gap = np.hypot(d[:, 0], d[:, 1]) - r[pairs[:, 0]] - r[pairs[:, 1]]
    keep = gap < gap_tol
    wg = scene.wall_gaps(pos)
    w = np.flatnonzero(wg < gap_tol)
    return pairs[keep], gap[keep], w, wg[w]


def _z_numbers(scene: "PymunkScene", frictional: bool, gap_tol: float, positions: np.ndarray):
    from ..measure import Contacts, rattlers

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
    from ..law import LinearContact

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

    if not isinstance(packing, Packing) or not isinstance(packing.boundary, CircularWall):
        raise InputError("compress_to_jamming needs a jamkit.Packing in a CircularWall.")
    for name, v in (("wall_speed", wall_speed), ("fast_speed", fast_speed), ("dt", dt),
                    ("bias_time", bias_time), ("overlap_threshold", overlap_threshold), ("gap_tol", gap_tol)):
        if not (math.isfinite(v) and v > 0):
            raise InputError(f"{name} must be > 0, got {v!r}.")
    t_start = _time.perf_counter()
    mu = packing.law.mu if mu is None else float(mu)
    frictional = mu > 0
    n_seg = segments_for(packing.boundary.radius) if n_segments is None else int(n_segments)
    settings = dict(mu=mu, restitution=0.0, iterations=iterations, damping=damping, n_segments=n_seg)
    weak = math.exp(-1.0 / bias_time)
    counters = {"steps": 0, "time": 0.0}

    def run(scene, speed, until_rho, chunk_len=0.0005, check=True):
        """Move the wall at ``speed`` until blocked or rho_V >= until_rho; return (blocked, saves)."""
        scene.set_wall_speed(speed)
        k = max(1, int(round(chunk_len / (speed * dt))))
        saves = []
        next_save = scene.rho_v + 0.005
        while True:
            scene.step(dt, k)
            counters["steps"] += k
            counters["time"] += k * dt
            c = scene.contacts()
            rho = scene.rho_v
            if check and _overlap_stats(c)[0] > overlap_threshold:
                scene.set_wall_speed(0.0)
                return True, c, saves
            if rho >= until_rho:
                scene.set_wall_speed(0.0)
                return False, c, saves
            if rho >= next_save:
                saves.append((rho, scene.to_packing()))
                next_save = rho + 0.005
            if progress is not None:
                progress(rho)

    def settle(scene, t=10.0):
        scene.set_wall_speed(0.0)
        n = int(round(t / dt))
        scene.step(dt, n)
        counters["steps"] += n
        counters["time"] += n * dt

    def configure(scene, bias):
        scene.space.collision_bias = bias
        for key, value in (space_options or {}).items():
            if key == "collision_bias" and bias != weak:
                continue
            if not hasattr(scene.space, key):
                raise InputError(f"pymunk.Space has no setting {key!r}.")
            setattr(scene.space, key, value)
        return scene

    scene = PymunkScene(packing, **settings)
    for key, value in (space_options or {}).items():
        if key != "collision_bias":
            setattr(scene.space, key, value)
    if scene.rho_v < rho_fast:
        run(scene, 0.05, rho_fast, chunk_len=0.005, check=False)
        settle(scene)
    configure(scene, weak)
    blocked, c, saves = run(scene, fast_speed, max_rho)
    if not blocked:
        raise InputError(f"the packing did not jam below rho_V = {max_rho}.")
    rho_block = scene.rho_v
    if wall_speed < fast_speed:
        start = [s for s in saves if s[0] <= rho_block - backtrack]
        if start:
            scene = configure(PymunkScene(start[-1][1], **settings), weak)
            settle(scene)
            blocked, c, _ = run(scene, wall_speed, max_rho)
            if not blocked:
                raise InputError(f"the slow pass did not jam below rho_V = {max_rho}.")
    pos = scene.positions
    mean_u, max_u = _overlap_stats(c)
    perimeter = 2 * scene.n_segments * scene.apothem * math.tan(math.pi / scene.n_segments)
    pressure = float(c.wall_impulse.sum() / dt / perimeter)
    ladder = {}
    for tol in (1e-6, 1e-5, 1e-4, 1e-3, 1e-2):
        z, znr, fr, _ = _z_numbers(scene, frictional, tol, pos)
        ladder[tol] = (z, znr, fr)
    z, znr, fr, nw = _z_numbers(scene, frictional, gap_tol, pos)
    return HardJamming(
        rho_v=scene.rho_v, z=z, z_no_rattlers=znr, rattler_fraction=fr, n_wall_contacts=nw,
        mean_overlap=mean_u, max_overlap=max_u, pressure=pressure, gap_tol=gap_tol,
        packing=scene.to_packing(at_rest=True), sim_time=counters["time"], steps=counters["steps"],
        wall_seconds=_time.perf_counter() - t_start, z_by_tol=ladder,
    )


# --- two-disk collisions ----------------------------------------------------------------------------

def two_disk_collision(radii, velocities, spins=(0.0, 0.0), *, normal=(1.0, 0.0), restitution: float = 1.0,
                       mu: float = 0.0, dt: float = 1e-3, approach: float = 0.0, iterations: int = 10):
    """Collide two free disks in pymunk; return their velocities (2, 2) and spins (2,) afterwards.

    Disk 0 sits at the origin, disk 1 at distance r_0 + r_1 along ``normal`` at the moment of impact.
    ``approach`` = 0: the disks are placed so that after pymunk's first position update (which comes
    before collision detection) they overlap by |g_n| dt *exactly along* ``normal``; the impact is then
    resolved with the intended normal. ``approach`` > 0: they start that many time units before
    touching and fly in; pymunk then detects the contact only after they overlap, with a normal rotated
    by ~ |g_t| dt / (r_0 + r_1), so the outcome converges to the rigid result as O(dt).
    Units: lengths in d_S, masses pi r^2, any time unit.
    """
    import jamkit

    r = np.asarray(radii, float).reshape(2)
    v = np.asarray(velocities, float).reshape(2, 2)
    w = np.asarray(spins, float).reshape(2)
    n = np.asarray(normal, float)
    n = n / np.hypot(n[0], n[1])
    D = r[0] + r[1]
    g = v[1] - v[0]
    if np.dot(g, n) >= 0:
        raise InputError("the disks must approach: (v_1 - v_0) . n < 0.")
    if approach > 0:
        # straight flight back from the touching configuration
        x1 = D * n - g * approach
        x0 = np.zeros(2)
    else:
        # positions after the first position update must be (0, D n - |g_n| dt n)
        x0 = -v[0] * dt
        x1 = (D + np.dot(g, n) * dt) * n - v[1] * dt
    p = Packing(np.array([x0, x1]), r, boundary=CircularWall(radius=1e6), law=jamkit.LinearContact(mu=mu),
                velocities=v, spins=w if mu > 0 else None)
    scene = PymunkScene(p, restitution=restitution, mu=mu, open_space=True, iterations=iterations,
                        collision_slop=0.0)
    if mu == 0:
        for b, wk in zip(scene.bodies, w):
            b.angular_velocity = float(wk)
    steps = int(math.ceil(approach / dt)) + 20
    scene.step(dt, steps)
    _, vel, spin = scene.state()
    return vel, spin
