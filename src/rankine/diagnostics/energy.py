"""Energy diagnostics: kinetic 1/2 sum m|v|^2 and potential -sum m g.x (J), accumulated in f64."""
from __future__ import annotations

import quadrants as qd

from ..neighbors.grid import vec3


@qd.kernel
def _kernel_energy(n: qd.i32, x: qd.template(), v: qd.template(), m: qd.template(), g: vec3) -> qd.types.vector(2, qd.f64):
    ek = qd.f64(0.0)
    ep = qd.f64(0.0)
    for i in range(n):
        ek += qd.f64(0.5 * m[i] * v[i].dot(v[i]))
        ep += qd.f64(-m[i] * g.dot(x[i]))
    return qd.Vector([ek, ep])


def energies(sim) -> tuple[float, float]:
    f = sim.fluid
    if f.n == 0:
        return 0.0, 0.0
    e = _kernel_energy(f.n, f["x"], f["v"], f["m"], vec3(*[float(c) for c in sim.gravity]))
    return float(e[0]), float(e[1])
