"""How a :class:`jamkit.Space` steps with the soft contacts: the Space as arrays, the rule, the step.

:class:`SoftStepping` is the part of the Space that turns its disks, scenery and container into a
:class:`jamkit.soft.engine.Scene`, chooses the contact frequency and the substeps by
:mod:`jamkit.soft.rule`, runs :func:`jamkit.soft.engine.advance`, writes the result back and hands
what the contacts did to the collision callbacks. Units: the scene's own.
"""

from __future__ import annotations

import numpy as np

from ..bodies import Body, Circle
from ..boundary import KERNEL_CIRCLE
from ..errors import InputError, InstabilityError
from ..events import ContactEvents
from . import engine as soft_engine
from .rule import contact_frequency, push_speed, scene_speed, substeps

__all__ = ["SoftStepping"]


class SoftStepping:
    """Soft-contact stepping of a :class:`jamkit.Space` (a mixin: the Space holds the state)."""

    __slots__ = ()

    def _soft_scene(self) -> soft_engine.Scene:
        """The Space as the arrays of :mod:`jamkit.soft.engine` (copies; the step writes them back)."""
        n = self.n
        if n:
            p = self._packing
            shapes = [b._shape for b in self._bodies]
            mass = np.array([b.mass for b in self._bodies])
            moment = np.array([b.moment for b in self._bodies])
            disks = dict(x=np.array(p.positions, float), v=(np.zeros((n, 2)) if p.velocities is None
                                                            else np.array(p.velocities, float)),
                         w=np.array(self._spins, float), th=np.array(self._angles, float), r=np.array(p.radii),
                         inv_m=1.0 / mass, inv_i=1.0 / moment, e=np.array([c.elasticity for c in shapes]),
                         mu=np.array([c.friction for c in shapes]), sensor=np.array([bool(c.sensor) for c in shapes]))
        else:
            z2, z1 = np.zeros((0, 2)), np.zeros(0)
            disks = dict(x=z2, v=z2.copy(), w=z1, th=z1.copy(), r=z1.copy(), inv_m=z1.copy(), inv_i=z1.copy(),
                         e=z1.copy(), mu=z1.copy(), sensor=np.zeros(0, bool))
        sc = self._scenery
        ends = [(s._offset, s._offset) if isinstance(s, Circle) else (s._a, s._b) for s in sc]
        moving = [s.body._body_type == Body.KINEMATIC for s in sc]
        scenery = dict(
            la=np.array([a for a, _ in ends], float).reshape(-1, 2),
            lb=np.array([b for _, b in ends], float).reshape(-1, 2),
            rad=np.array([s.radius for s in sc], float), se=np.array([s.elasticity for s in sc], float),
            smu=np.array([s.friction for s in sc], float), ssensor=np.array([bool(s.sensor) for s in sc], bool),
            sc=np.array([s.body._position for s in sc], float).reshape(-1, 2),
            sphi=np.array([s.body._angle for s in sc], float),
            sv=np.array([s.body._velocity if k else (0.0, 0.0) for s, k in zip(sc, moving)], float).reshape(-1, 2),
            sw=np.array([s.body._angular_velocity if k else 0.0 for s, k in zip(sc, moving)], float))
        return soft_engine.Scene(**disks, **scenery, wall=self._soft_container(),
                                 period=self._boundary.period or 0.0)

    def _soft_container(self) -> tuple:
        """The container as the soft contacts see it: (R, elasticity, friction, sensor) of a circular
        wall, R = inf for none (the plane's is an infinite circle; a periodic box has no wall)."""
        kb = self._boundary.kernel_args
        code, size = kb.code, kb.size
        if not self._boundary.has_wall:
            return (np.inf, 0.0, 0.0)
        if code != KERNEL_CIRCLE:
            raise InputError(f"the soft contacts know circular containers only, not a {self._boundary.kind!r} "
                             "boundary; build its walls from Segment scenery on space.static_body, or step with "
                             "the paper's law (law=jamkit.LinearContact(...)).")
        return (size, self.wall.elasticity, self.wall.friction, self.wall.sensor)

    def _extent(self, sc: soft_engine.Scene) -> float:
        """H: how far the scene reaches along gravity (disks, scenery, container), for the free-fall speed."""
        g = self._gravity
        norm = float(np.hypot(*g))
        if norm == 0.0:
            return 0.0
        pts = [sc.x + sc.r[:, None] * g / norm, sc.x - sc.r[:, None] * g / norm]
        if sc.rad.size:
            a, b, _ = soft_engine.capsule_points(0.0, sc.la, sc.lb, sc.sc, sc.sphi, sc.sv, sc.sw)
            pts += [a, b]
        if np.isfinite(sc.wall[0]):
            pts.append(np.array([g, -g]) * sc.wall[0] / norm)
        h = np.concatenate(pts) @ (g / norm)
        return float(h.max() - h.min()) if h.size else 0.0

    def _step_soft(self, dt: float, n_steps: int) -> ContactEvents:
        """``step`` with the soft contacts: substeps under the rule of :mod:`jamkit.soft.rule`."""
        # the contacts open before this call (touching at the end of the last step), and those placed
        # (bodies put into each other) that have not come apart: engine keys, read before _begin
        # reports what is there now
        live = [k for k in self._open_arbiters | self._placed if self._valid_key(k)]
        open_keys = frozenset(self._engine_key(k) for k in live if k in self._open_arbiters)
        placed = frozenset(self._engine_key(k) for k in live if k in self._placed)
        if self.n:
            self._begin()
        sc = self._soft_scene()
        total = dt * n_steps
        for k, b in enumerate(self._bodies):  # applied forces act as impulses F dt (pymunk's v += F/m dt)
            if b._force.any() or b._torque:
                sc.v[k] += b._force * total * sc.inv_m[k]
                sc.w[k] += b._torque * total * sc.inv_i[k]
            b._force, b._torque = np.zeros(2), 0.0
        if self.n:
            r_min = float(sc.r.min())
            speed = scene_speed(np.hypot(sc.v[:, 0], sc.v[:, 1]), self._gravity, self._extent(sc),
                                sc.kinematic_speed, dt, r_min)
            self._omega = max(self._omega, contact_frequency(speed, r_min, self._contact))
            n_sub, h = substeps(total, self._omega, self._contact)
            sc.v_push = push_speed(self._gravity, r_min, dt)
            disabled = self._pre_solve()
            res = soft_engine.advance(sc, n_sub, h, self._omega, self._gravity, self._damping ** (0.5 * h),
                                      kernel=self.kernel or "numba", disabled=disabled,
                                      open_keys=open_keys if self._stepped else None, placed=placed)
            self._placed = {self._space_key(k) for k in res.placed}
            self._stepped = True
            if not np.all(np.isfinite(sc.x)) or not np.all(np.isfinite(sc.v)):
                raise InstabilityError(f"the soft contacts blew up (omega_c = {self._omega:.4g}, substep {h:.3g}); "
                                       "this is a bug, please report the scene.")
            try:
                q = self._packing.replace(positions=sc.x, velocities=sc.v)
            except InputError as exc:
                raise InstabilityError(f"a disk left the container during the step ({exc})") from None
            self._spins, self._angles = sc.w, sc.th
        for b in self._kinematic:
            if b._body_type == Body.KINEMATIC:
                b._position = b._position + b._velocity * total
                b._angle += b._angular_velocity * total
        self.time += total
        if not self.n:
            self._run_deferred()
            return ContactEvents.none()
        self._packing = self._seen = q
        events = self.handlers.update(q)
        self._dispatch_soft(res, post_solve=True)
        return events
