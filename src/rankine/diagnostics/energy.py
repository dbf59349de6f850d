"""Energy and momentum diagnostics of the fluid, in one pass, accumulated in f64: kinetic energy
1/2 sum m|v|^2 and potential energy -sum m g.x [J], and the angular momentum about the fluid's
centre of mass [kg m^2/s]."""
from __future__ import annotations

import quadrants as qd

from .. import backend
from ..neighbors.grid import vec3


@qd.kernel
def _kernel_moments(n: qd.i32, x: qd.template(), v: qd.template(), m: qd.template(),
                    g: vec3, serial: qd.template()) -> qd.types.vector(12, qd.f64):
    # [kinetic, potential, sum m, sum m x (3), sum m v (3), sum m x cross v (3)]
    s = qd.Vector([qd.f64(0.0)] * 12)
    qd.loop_config(serialize=serial)
    for i in range(n):
        mi = qd.f64(m[i])
        xi = qd.Vector([qd.f64(x[i][0]), qd.f64(x[i][1]), qd.f64(x[i][2])])
        vi = qd.Vector([qd.f64(v[i][0]), qd.f64(v[i][1]), qd.f64(v[i][2])])
        gd = qd.Vector([qd.f64(g[0]), qd.f64(g[1]), qd.f64(g[2])])
        l = xi.cross(vi)
        s += qd.Vector([0.5 * mi * vi.dot(vi), -mi * gd.dot(xi), mi, mi * xi[0], mi * xi[1], mi * xi[2],
                        mi * vi[0], mi * vi[1], mi * vi[2], mi * l[0], mi * l[1], mi * l[2]])
    return s


def fluid_diagnostics(sim) -> tuple[float, float, tuple[float, float, float]]:
    """(kinetic energy, potential energy, angular momentum about the centre of mass)."""
    f = sim.fluid
    if f.n == 0:
        return 0.0, 0.0, (0.0, 0.0, 0.0)
    s = [float(c) for c in _kernel_moments(f.n, f["x"], f["v"], f["m"], vec3(*[float(c) for c in sim.gravity]),
                                                backend.serial(f.n))]
    ek, ep, mass, mx, p, lo = s[0], s[1], s[2], s[3:6], s[6:9], s[9:12]
    c = [mx[k] / mass for k in range(3)]
    # sum m (x - c) x v = sum m x x v - c x sum m v
    cxp = [c[1] * p[2] - c[2] * p[1], c[2] * p[0] - c[0] * p[2], c[0] * p[1] - c[1] * p[0]]
    return ek, ep, (lo[0] - cxp[0], lo[1] - cxp[1], lo[2] - cxp[2])


def energies(sim) -> tuple[float, float]:
    """(kinetic, potential) energy [J]."""
    ek, ep, _ = fluid_diagnostics(sim)
    return ek, ep


def angular_momentum(sim) -> tuple[float, float, float]:
    """L = sum m (x - x_c) x v about the fluid's centre of mass x_c [kg m^2/s]."""
    return fluid_diagnostics(sim)[2]
