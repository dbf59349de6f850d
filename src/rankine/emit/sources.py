"""Emitters and sinks: particle counts that grow and shrink during a run.

Emitters follow SPlisHSPlasH (Emitter.cpp): a box emitter (type 0) emits layers of width x height
particles at spacing 2r, a circle emitter (type 1) the lattice sites of a width x width layer inside
a circle of diameter width * 2r; the layer lies in the plane of the emitter's local y (height) and z
(width) axes, centred at its translation, and moves along its local x axis at ``velocity``. A layer
is due every 2r / velocity seconds from emitStartTime to emitEndTime; a layer due at t_k appears at
the end of the step that passes t_k, already advanced by (t - t_k) velocity, so the emitted volume
is width x height x (2r)^3 per layer, i.e. width 2r x height 2r x velocity x time. Particles in the
emitter's zone (2h deep, one particle diameter wider than the layer on every side, as in
SPlisHSPlasH) have their velocity set to the emission velocity after each step, so the pressure
solve cannot push fresh layers back into the emitter. An emitter pauses while the fluid holds
n_initial + maxEmitterParticles particles (the particle reserve, as in SPlisHSPlasH).

Sinks remove particles: inside any ``Sinks`` box, outside [emitterBoxMin, emitterBoxMax] when the
material has emitterReuseParticles, and outside the simulation domain. Removal compacts the
particle arrays (every persistent field together, order kept), so removed slots are reused by the
next emission. Emitted particles get the emitter's position and velocity, the fluid's mass, fresh
ids, and every other persistent field its declared initial value (FieldSpec.initial: e.g. the
Rankine refinement's omega_prev is set to the curl of the velocity at the particle's first step).
"""
from __future__ import annotations

import math

import numpy as np
import quadrants as qd

from .. import backend
from ..geometry.sampling import rotation_matrix

vec3 = qd.types.vector(3, qd.f32)
mat3 = qd.types.matrix(3, 3, qd.f32)
MAX_BOXES = 16


class Emitter:
    def __init__(self, block, r: float, h: float, where: str = "Emitters", reserve: int | None = None):
        self.d = 2.0 * r
        R = rotation_matrix(block.rotationAxis, block.rotationAngle)
        self.R = R
        self.direction = R[:, 0]
        self.velocity = block.velocity * self.direction
        if block.size is not None:
            width, height = (int(math.floor(v / self.d + 1e-6)) for v in block.size)
        else:
            width, height = int(math.floor(block.width)), int(math.floor(block.height))
        if width < 1 or (block.type == 0 and height < 1):
            raise ValueError(f"{where}: width and height must be at least one particle")
        per_layer = width * (height if block.type == 0 else width)
        if reserve is not None and per_layer > reserve:
            raise ValueError(f"{where}: a layer of {per_layer:,} particles is more than the material's particle "
                             f"reserve maxEmitterParticles ({reserve:,}); the emitter could never emit")
        self.x0 = np.asarray(block.translation, float)
        ax_h, ax_w = R[:, 1], R[:, 2]
        rows = height if block.type == 0 else width
        i, j = np.meshgrid(np.arange(width), np.arange(rows), indexing="ij")
        a = (i.ravel() - 0.5 * (width - 1)) * self.d          # along the width axis
        b = (j.ravel() - 0.5 * (rows - 1)) * self.d           # along the height axis
        if block.type == 1:
            inside = a * a + b * b <= (0.5 * width * self.d) ** 2
            a, b = a[inside], b[inside]
        self.layer = a[:, None] * ax_w + b[:, None] * ax_h
        self.start, self.end = float(block.emitStartTime), float(block.emitEndTime)
        self.period = self.d / block.velocity
        self.count = 0                       # layers due so far (emitted or skipped)
        # SPlisHSPlasH's emitter zone: 2h along the direction from x0 - h/2, layer size + 2d across
        margin = self.d
        if block.type == 0:
            across = np.array([height * self.d + 2 * margin, width * self.d + 2 * margin])
        else:
            across = np.full(2, width * self.d + 2 * margin)
        self.zone_center = self.x0 + 0.5 * h * self.direction
        self.zone_half = 0.5 * np.array([2 * h, across[0], across[1]])

    @property
    def next_time(self) -> float:
        """When the next layer is due (layer k at emitStartTime + k 2r / velocity, no summed drift)."""
        return self.start + self.count * self.period

    def due(self, t: float, room: int):
        """Positions and velocities of the layers due by time t that fit into ``room`` particles, or
        None; a due layer without room is skipped (the reserve is full), not emitted later."""
        eps = 1e-9 * self.period
        xs = []
        while self.next_time <= t + eps and self.next_time <= self.end + eps:
            if room >= len(self.layer):
                xs.append(self.layer + self.x0 + (t - self.next_time) * self.velocity)
                room -= len(self.layer)
            self.count += 1
        if not xs:
            return None
        x = np.concatenate(xs)
        return x, np.broadcast_to(self.velocity, x.shape).copy()

    def active(self, t: float) -> bool:
        return self.start <= t <= self.end


@qd.kernel
def _kernel_zone(n: qd.i32, x: qd.template(), v: qd.template(), c: vec3, RT: mat3, half: vec3, vel: vec3):
    for i in range(n):
        q = RT @ (x[i] - c)
        if abs(q[0]) <= half[0] and abs(q[1]) <= half[1] and abs(q[2]) <= half[2]:
            v[i] = vel


@qd.kernel
def _kernel_mark_keep(n: qd.i32, x: qd.template(), lo: vec3, hi: vec3, nbox: qd.i32, box_lo: qd.template(),
                      box_hi: qd.template(), keep_in: qd.i32, keep_lo: vec3, keep_hi: vec3,
                      keep: qd.template(), serial: qd.template()) -> qd.types.vector(2, qd.i32):
    """keep[i] = 0 for particles to remove; returns (removed, of them outside the domain)."""
    removed = 0
    outside = 0
    qd.loop_config(serialize=serial)
    for i in range(n):
        p = x[i]
        k = 1
        out = 0
        for c in qd.static(range(3)):
            if p[c] < lo[c] or p[c] > hi[c]:     # NaN compares false: kept, so the NaN check sees it
                out = 1
            if keep_in != 0 and (p[c] < keep_lo[c] or p[c] > keep_hi[c]):
                k = 0
        if out == 1:
            k = 0
        for s in range(nbox):
            inside = 1
            for c in qd.static(range(3)):
                if p[c] < box_lo[s][c] or p[c] > box_hi[s][c]:
                    inside = 0
            if inside == 1:
                k = 0
        keep[i] = k
        removed += 1 - k                         # loop reductions: per thread, then combined
        outside += out
    return qd.Vector([removed, outside])


class Sources:
    """The scene's emitters and sinks, applied after each step (pipeline stage ``emit``)."""

    def __init__(self, emitters: list[Emitter], sinks, reuse_box, domain, capacity: int):
        self.emitters = emitters
        self.capacity = int(capacity)        # most fluid particles alive at once
        self.n_emitted = 0
        self.n_removed = 0
        self.n_out_of_domain = 0
        if len(sinks) > MAX_BOXES:
            raise ValueError(f"Sinks: at most {MAX_BOXES} sink boxes are supported")
        self.nbox = len(sinks)
        self.box_lo = backend.field(qd.f32, MAX_BOXES, self, 3)
        self.box_hi = backend.field(qd.f32, MAX_BOXES, self, 3)
        if sinks:
            lo = np.zeros((MAX_BOXES, 3), np.float32)
            hi = np.zeros((MAX_BOXES, 3), np.float32)
            lo[: self.nbox] = [s.start for s in sinks]
            hi[: self.nbox] = [s.end for s in sinks]
            self.box_lo.from_numpy(lo)
            self.box_hi.from_numpy(hi)
        self.reuse_box = reuse_box
        self.domain = domain
        self.keep = None

    def drives(self) -> bool:
        """Whether fluid enters the scene or is taken out of it on purpose (emitters, sinks, a reuse box);
        the domain's removal of strays does not count."""
        return bool(self.emitters) or self.nbox > 0 or self.reuse_box is not None

    def remove(self, sim) -> int:
        f = sim.fluid
        if self.keep is None or self.keep.shape[0] < f.capacity:
            self.keep = backend.field(qd.i32, f.capacity, self)
        lo, hi = self.domain
        rb = self.reuse_box
        counts = _kernel_mark_keep(f.n, f["x"], vec3(*lo), vec3(*hi), self.nbox, self.box_lo, self.box_hi,
                                   int(rb is not None), vec3(*(rb[0] if rb else lo)), vec3(*(rb[1] if rb else hi)),
                                   self.keep, backend.serial(f.n))
        removed, out = int(counts[0]), int(counts[1])
        if removed:
            f.compact(self.keep)
            self.n_removed += removed
            self.n_out_of_domain += out
        return removed

    def emit(self, sim, t: float):
        f = sim.fluid
        for e in self.emitters:
            if e.active(t):
                _kernel_zone(f.n, f["x"], f["v"], vec3(*e.zone_center), mat3(e.R.T.tolist()),
                             vec3(*e.zone_half), vec3(*e.velocity))
            layer = e.due(t, self.capacity - f.n)
            if layer is None:
                continue
            x, v = layer
            k = len(x)
            f.append({"x": x, "v": v, "m": np.full(k, sim.mass),
                      "id": np.arange(sim.next_id, sim.next_id + k)})
            sim.next_id += k
            self.n_emitted += k

    def state(self) -> dict:
        return {"n_emitted": self.n_emitted, "n_removed": self.n_removed, "n_out_of_domain": self.n_out_of_domain,
                "layers": [e.count for e in self.emitters]}

    def load_state(self, s: dict):
        self.n_emitted, self.n_removed, self.n_out_of_domain = s["n_emitted"], s["n_removed"], s["n_out_of_domain"]
        for e, count in zip(self.emitters, s["layers"], strict=True):
            e.count = int(count)

    def apply(self, sim, t: float):
        """After a step ending at time t: remove, then emit."""
        self.remove(sim)
        self.emit(sim, t)
