"""Kinematic (animated) rigid bodies: a declared motion moves a body's boundary samples (and, through
``KinematicBodies.dynamic``, the dynamic bodies of boundary/dynamic.py are posed and output with them).

A body's motion is a list of phases (scene key ``animation``). Each phase moves the body rigidly
about its ``center``, a point fixed in the body (default: the body's translation):

* ``twist``      the center moves with constant velocity u, the body turns at constant rate w about
                 ``axis`` through the center: x(tau) = c0 + u tau + Rot(axis, w tau) (x0 - c0);
* ``circle``     the center moves on a circle about the line (``circleCenter``, ``axis``) with the
                 given ``period``, the orientation is kept (a stirring stick);
* ``keyframes``  piecewise linear translation of the center and angle about ``axis``.

Poses are closed-form in time (no integration drift): the pose at t is the composition of every
finished phase's end pose with the current phase's pose. The velocity of a body point x is
v = u + w x (x - c(t)): exact for the twist and circle, the keyframe segment's slope for keyframes.
Samples keep their Akinci volumes (computed once, per body, at rest).
"""
from __future__ import annotations

import math

import numpy as np
import quadrants as qd

from .. import backend
from ..geometry.sampling import rotation_matrix

vec3 = qd.types.vector(3, qd.f32)
mat3 = qd.types.matrix(3, 3, qd.f32)


class MotionError(ValueError):
    """A declared motion that cannot be followed (e.g. a circle radius that does not match)."""


class Pose:
    """x_world = R x_rest + t; with the center c (world), its velocity u and the angular velocity w."""

    __slots__ = ("R", "t", "c", "u", "w")

    def __init__(self, R, t, c, u, w):
        self.R, self.t, self.c, self.u, self.w = R, t, c, u, w

    def apply(self, x: np.ndarray) -> np.ndarray:
        return np.asarray(x) @ self.R.T + self.t

    def velocity(self, x: np.ndarray) -> np.ndarray:
        """Velocity of the body points now at world positions x."""
        return self.u + np.cross(self.w, np.asarray(x) - self.c)


def quaternion(R: np.ndarray) -> np.ndarray:
    """The unit quaternion (w, x, y, z), w >= 0, of a rotation matrix (Shepperd's method)."""
    R = np.asarray(R, float)
    tr = np.trace(R)
    k = int(np.argmax([tr, R[0, 0], R[1, 1], R[2, 2]]))
    if k == 0:
        s = 2.0 * np.sqrt(1.0 + tr)
        q = [0.25 * s, (R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s]
    else:
        i, j, m = [(0, 1, 2), (1, 2, 0), (2, 0, 1)][k - 1]
        s = 2.0 * np.sqrt(1.0 + R[i, i] - R[j, j] - R[m, m])
        q = [0.0] * 4
        q[0] = (R[m, j] - R[j, m]) / s
        q[1 + i] = 0.25 * s
        q[1 + j] = (R[j, i] + R[i, j]) / s
        q[1 + m] = (R[m, i] + R[i, m]) / s
    q = np.asarray(q) / np.linalg.norm(q)
    return q if q[0] >= 0 else -q


def _unit(a) -> np.ndarray:
    a = np.asarray(a, dtype=np.float64)
    return a / np.linalg.norm(a)


class Motion:
    """The declared motion of one body (an ``Animation`` block), evaluated in closed form."""

    def __init__(self, animation, default_center, where: str = "animation"):
        self.center0 = np.asarray(animation.center if animation.center is not None else default_center, float)
        self.phases = list(animation.phases)
        self.where = where
        # start time, and the pose (R, t) at the start, of every phase
        self.starts: list[float] = []
        self.start_pose: list[tuple[np.ndarray, np.ndarray]] = []
        t0, R, t = 0.0, np.eye(3), np.zeros(3)
        for k, ph in enumerate(self.phases):
            self.starts.append(t0)
            self.start_pose.append((R, t))
            self._phase_state(ph, 0.0, R @ self.center0 + t, k)      # raises MotionError for a bad phase
            if k == len(self.phases) - 1:
                break
            dur = self._duration(ph)
            Rp, tp = self._phase_transform(ph, dur, R @ self.center0 + t, k)
            R, t = Rp @ R, Rp @ t + tp
            t0 += dur
        self.end = t0 + (self._duration(self.phases[-1]) or math.inf)

    @staticmethod
    def _duration(ph) -> float | None:
        if ph.duration is not None:
            return float(ph.duration)
        if ph.type == "keyframes":
            return float(ph.keyframes[-1]["time"])
        return None

    def _keyframe_state(self, ph, tau: float):
        """(displacement, angle, their rates) of a keyframe phase at local time tau."""
        keys = ph.keyframes
        times = np.array([float(k["time"]) for k in keys])
        tr = np.array([k.get("translation", [0.0, 0.0, 0.0]) for k in keys], dtype=float)
        ang = np.array([float(k.get("angle", 0.0)) for k in keys])
        if tau >= times[-1]:
            return tr[-1], ang[-1], np.zeros(3), 0.0
        s = int(np.searchsorted(times, tau, side="right")) - 1
        s = max(s, 0)
        span = times[s + 1] - times[s]
        f = (tau - times[s]) / span
        d = tr[s] + f * (tr[s + 1] - tr[s])
        a = ang[s] + f * (ang[s + 1] - ang[s])
        return d, a, (tr[s + 1] - tr[s]) / span, (ang[s + 1] - ang[s]) / span

    def _phase_state(self, ph, tau: float, c0: np.ndarray, k: int):
        """Within phase k at local time tau, for a center starting at c0: (Rrel, c, u, w)."""
        axis = _unit(ph.axis)
        if ph.type == "twist":
            u = np.asarray(ph.velocity, float)
            w = ph.angularVelocity * axis
            return rotation_matrix(axis, ph.angularVelocity * tau), c0 + u * tau, u, w
        if ph.type == "circle":
            C = np.asarray(ph.circleCenter, float)
            rel = c0 - C
            rel -= axis * rel.dot(axis)
            rad = float(np.linalg.norm(rel))
            if ph.radius is not None and abs(rad - ph.radius) > 0.01 * ph.radius + 1e-9:
                raise MotionError(f"{self.where}.phases.{k}.radius: the body's center is {rad:.6g} m from the circle's "
                                  f"axis at the start of the phase, not {ph.radius:g} m")
            rate = 2.0 * math.pi / ph.period
            Rc = rotation_matrix(axis, rate * tau)
            c = c0 + (Rc @ rel - rel)
            u = rate * np.cross(axis, Rc @ rel)
            return np.eye(3), c, u, np.zeros(3)
        d, a, dd, da = self._keyframe_state(ph, tau)
        return rotation_matrix(axis, a), c0 + d, dd, da * axis

    def _phase_transform(self, ph, tau: float, c0: np.ndarray, k: int):
        """The rigid map x -> Rrel x + t of phase k over local time tau (x at the phase start)."""
        Rrel, c, _, _ = self._phase_state(ph, tau, c0, k)
        return Rrel, c - Rrel @ c0

    def pose(self, time: float) -> Pose:
        k = int(np.searchsorted(self.starts, time, side="right")) - 1
        k = max(k, 0)
        ph = self.phases[k]
        R0, t0 = self.start_pose[k]
        c0 = R0 @ self.center0 + t0
        dur = self._duration(ph)
        tau = time - self.starts[k]
        if dur is not None and tau >= dur:           # after the last finite phase: at rest
            Rrel, c, _, _ = self._phase_state(ph, dur, c0, k)
            u, w = np.zeros(3), np.zeros(3)
        else:
            Rrel, c, u, w = self._phase_state(ph, tau, c0, k)
        R = Rrel @ R0
        t = Rrel @ (t0 - c0) + c
        return Pose(R, t, c, u, w)


@qd.kernel
def _kernel_move(start: qd.i32, count: qd.i32, x0: qd.template(), R: mat3, t: vec3, c: vec3, u: vec3, w: vec3,
                 x: qd.template(), v: qd.template()):
    for k in range(start, start + count):
        p = R @ x0[k] + t
        x[k] = p
        v[k] = u + w.cross(p - c)


@qd.kernel
def _kernel_max_speed(n: qd.i32, v: qd.template()) -> qd.f32:
    most = 0.0
    for k in range(n):
        qd.atomic_max(most, v[k].norm())
    return most


class KinematicBodies:
    """The animated bodies of a scene: their sample ranges in the boundary set, motions and meshes."""

    def __init__(self, boundary, bodies: list[tuple[int, int, int, Motion]], meshes, placements=None):
        """bodies: (body index, first sample, sample count, motion); placements: every RigidBodies entry's
        reference point (its translation) and placed orientation (a rotation matrix), for body_states."""
        self.boundary = boundary
        self.bodies = bodies
        self.meshes = meshes
        self.placements = list(placements or [])
        self.max_speed = 0.0
        self.dynamic = None                          # the dynamic bodies (boundary/dynamic.py), set by build
        self._no_reaction = None                     # placeholders for reaction_args without dynamic bodies
        if boundary.n:
            b = boundary.set
            b.set_numpy("x0", b.numpy("x"))         # rest positions (the pose at t = 0 is the identity)

    def __bool__(self) -> bool:
        return bool(self.bodies) or self.dynamic is not None

    def reaction_args(self) -> tuple:
        """What a fluid-boundary pair kernel needs to give its reaction to the dynamic bodies: 1, every
        sample's dynamic-body index (-1: none), the bodies' centres of mass and their fixed-point load sums
        (dynamic.DynamicBodies); without dynamic bodies, 0 and placeholders the kernel never reads."""
        if self.dynamic is not None:
            return 1, self.dynamic.dyn, self.dynamic.centers, self.dynamic.loads
        if self._no_reaction is None:
            self._no_reaction = (backend.field(qd.i32, 1, self), backend.field(qd.f32, 1, self, dim=3),
                                 backend.field(qd.i64, 6, self))
        return (0, *self._no_reaction)

    def _pose(self, time: float):
        b = self.boundary.set
        for _, start, count, motion in self.bodies:
            p = motion.pose(time)
            _kernel_move(start, count, b["x0"], mat3(p.R.tolist()), vec3(*p.t), vec3(*p.c), vec3(*p.u),
                         vec3(*p.w), b["x"], b["v"])

    def _rebuild(self):
        b = self.boundary.set
        self.boundary.grid.build(self.boundary.n, b["x"])
        self.max_speed = float(_kernel_max_speed(self.boundary.n, b["v"]))

    def move(self, time: float):
        """Place every animated body's samples at ``time`` with their velocities (dynamic bodies where
        they are); rebuild the grid."""
        if not self:
            return
        self._pose(time)
        if self.dynamic is not None:
            self.dynamic.place()
        self._rebuild()

    def advance(self, sim, time: float):
        """The step's body motion: animated bodies to their pose at ``time`` (= t + dt), dynamic bodies
        advanced by MuJoCo under the fluid's loads of this step; then the grid."""
        if not self:
            return
        self._pose(time)
        if self.dynamic is not None:
            self.dynamic.advance(sim)
        self._rebuild()

    def body_states(self, time: float) -> list[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]]:
        """For every body of the scene (RigidBodies order): its reference point [m], orientation as a unit
        quaternion (w, x, y, z), the velocity of its reference point [m/s] and its angular velocity
        [rad/s] at ``time``; static bodies as placed, at rest."""
        out = [(np.asarray(c, float), quaternion(R), np.zeros(3), np.zeros(3)) for c, R in self.placements]
        for i, _, _, motion in self.bodies:
            if i >= len(out):
                continue
            c0, R0 = self.placements[i]
            p = motion.pose(time)
            x = p.apply(np.asarray(c0, float))
            out[i] = (x, quaternion(p.R @ R0), p.velocity(x), np.asarray(p.w, float))
        for i in (self.dynamic.dynamic if self.dynamic is not None else ()):
            out[i] = self.dynamic.state_of(i)
        return out

    def posed_meshes(self, time: float):
        """Every body's triangles at ``time`` (static bodies as built)."""
        out = list(self.meshes)
        for i, _, _, motion in self.bodies:
            v, f = self.meshes[i]
            out[i] = (motion.pose(time).apply(v), f)
        for i in (self.dynamic.dynamic if self.dynamic is not None else ()):
            R, t = self.dynamic.rigid_map(i)
            v, f = self.meshes[i]
            out[i] = (v @ R.T + t, f)
        return out
