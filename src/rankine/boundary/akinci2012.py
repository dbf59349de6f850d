"""Boundary particles after Akinci et al. 2012.

[AIA+12] N. Akinci, M. Ihmsen, G. Akinci, B. Solenthaler, M. Teschner, "Versatile rigid-fluid
coupling for incompressible SPH", ACM TOG 31(4), 2012.

Wall surfaces are sampled with particles about r apart. Each sample b gets the volume
V_b = 1 / sum_k W(x_b - x_k) over the boundary samples k (self included) of its group [AIA+12 eq. 4,
with psi_b = rho0 V_b], which corrects for uneven sampling. The static bodies form one group (walls
built from several pieces meet without double density at their seams); each animated body is a group
of its own, so its volumes, computed once at rest, stay right wherever it moves. Fluid particles see a sample as a
particle of mass rho0 V_b that mirrors their own pressure (p_b/rho_b^2 = p_i/rho_i^2, counted once) and
moves with the body's velocity v_b. The pair sums live in the solvers' kernels; this module owns
the samples, their volumes and their search grid.
"""
from __future__ import annotations

import numpy as np
import quadrants as qd

from ..kernels.cubic_spline import w
from ..neighbors.grid import PairFactor, PairIndex, UniformGrid, cell3, column, ivec3, vec3
from ..particles.container import FieldSpec, ParticleSet


@qd.kernel
def _kernel_volume(n: qd.i32, xb: qd.template(), group: qd.template(), h: qd.f32, lo: vec3, inv_cell: qd.f32,
                   dims: ivec3, cstart: qd.template(), order: qd.template(), ys: qd.template(), vol: qd.template()):
    # [AIA+12] eq. 4: V_b = 1 / sum_k W_bk over boundary samples of the same group (self term included),
    # summed straight from the grid (cell order, as a neighbour list would hold them): one pass, no pair storage
    h2 = h * h
    for b in range(n):
        xi = xb[b]
        c = cell3(xi, lo, inv_cell, dims)
        s = w(0.0, h)
        for gx in range(qd.max(c[0] - 1, 0), qd.min(c[0] + 2, dims[0])):
            for gy in range(qd.max(c[1] - 1, 0), qd.min(c[1] + 2, dims[1])):
                cr = column(gx, gy, c, dims, cstart)
                for t in range(cr[0], cr[1]):
                    j = order[t]
                    d = xi - ys[t]
                    if d.dot(d) < h2 and j != b and group[j] == group[b]:
                        s += w(d.norm(), h)
        vol[b] = 1.0 / s


class Boundary:
    """All boundary samples of a scene, their volumes and their grid."""

    def __init__(self, points: np.ndarray, body: np.ndarray, h: float, lo, hi, group: np.ndarray | None = None):
        n = len(points)
        self.set = ParticleSet(max(n, 1))
        for spec in (FieldSpec("x", dim=3, persistent=True, export="position", owner="boundary", unit="m"),
                     FieldSpec("v", dim=3, persistent=True, export="velocity", owner="boundary", unit="m/s"),
                     FieldSpec("volume", persistent=True, export="volume", owner="boundary", unit="m^3"),
                     FieldSpec("body", dtype="i32", persistent=True, export="body", owner="boundary"),
                     FieldSpec("group", dtype="i32", persistent=True, owner="boundary",
                               doc="volume group: 0 static, k+1 the animated body k"),
                     FieldSpec("x0", dim=3, persistent=True, owner="boundary", unit="m",
                               doc="rest position (animated bodies)")):
            self.set.add_field(spec)
        self.set.resize(n)
        self.h = float(h)
        self.grid = UniformGrid(lo, hi, h, max(n, 1))
        if n:
            self.set.set_numpy("x", points.astype(np.float32))
            self.set.set_numpy("body", body.astype(np.int32))
            self.set.set_numpy("group", np.zeros(n, np.int32) if group is None else group.astype(np.int32))
            self.update()

    @property
    def n(self) -> int:
        return self.set.n

    def update(self):
        """Rebuild the grid and the volumes."""
        if self.n == 0:
            return
        x = self.set["x"]
        self.grid.build(self.n, x)
        g = self.grid
        _kernel_volume(self.n, x, self.set["group"], self.h, *g.args, g.start, g.order, g.sorted_x, self.set["volume"])


LOAD_SCALE = 2.0 ** 24          # fixed-point units per N (and per N m) of the body loads


@qd.func
def add_body_load(out: qd.template(), d: qd.i32, f, xb, center):
    """Add the force f [N] on a dynamic body d, acting at its sample xb, and its torque about the body's
    centre of mass, to the body's fixed-point sums (the same in every run and at any thread count)."""
    t = (xb - center).cross(f)
    for c in qd.static(range(3)):
        qd.atomic_add(out[6 * d + c], qd.cast(f[c] * LOAD_SCALE, qd.i64))
        qd.atomic_add(out[6 * d + 3 + c], qd.cast(t[c] * LOAD_SCALE, qd.i64))


@qd.kernel
def _kernel_body_loads(n: qd.i32, x: qd.template(), m: qd.template(), nbrb: PairIndex, offb: qd.template(),
                       fwb: PairFactor, xb: qd.template(), vol: qd.template(), rho0: qd.f32, k1: qd.template(),
                       w1: qd.f32, k2: qd.template(), w2: qd.f32, dyn: qd.template(), center: qd.template(),
                       out: qd.template()):
    # [AIA+12] eq. 11: the pressure force of fluid particle i on boundary sample b is the opposite of the
    # sample's force on the particle, F_b<-i = m_i rho0 V_b kappa_i gradW_ib (kappa = p / rho^2, the kappa
    # applied over the step: w1 k1 + w2 k2), summed per dynamic body d.
    for i in range(n):
        xi = x[i]
        ki = w1 * k1[i] + w2 * k2[i]
        for k in range(offb[i][0], offb[i][1]):
            b = nbrb[k]
            d = dyn[b]
            if d >= 0:
                add_body_load(out, d, (m[i] * rho0 * vol[b] * ki * fwb[k]) * (xi - xb[b]), xb[b], center[d])
