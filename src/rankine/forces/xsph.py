"""XSPH velocity smoothing.

[Mon89] J. J. Monaghan, "On the problem of penetration in particle methods", J. Comput. Phys. 82
(1989): v_i <- v_i + c sum_j (m_j/rho_j) (v_j - v_i) W_ij, written (as SPlisHSPlasH does) as the
acceleration a_i += (c/dt) sum_j ..., plus a boundary part with coefficient c_b and rho0 V_b / rho_i, whose
reaction -m_i a_ib goes to the dynamic body of sample b (as the standard viscosity's, viscosity_standard.py).
"""
from __future__ import annotations

import quadrants as qd

from ..boundary.akinci2012 import add_body_load
from ..kernels.cubic_spline import w
from ..neighbors.grid import PairIndex
from ..sim.stage import Stage


@qd.kernel
def _kernel_xsph(n: qd.i32, x: qd.template(), v: qd.template(), m: qd.template(), rho: qd.template(),
                 nbr: PairIndex, off: qd.template(), xb: qd.template(), vb: qd.template(), vol: qd.template(),
                 nbrb: PairIndex, offb: qd.template(), h: qd.f32, rho0: qd.f32, c: qd.f32, cb: qd.f32,
                 dt: qd.f32, couple: qd.i32, dyn: qd.template(), center: qd.template(), loads: qd.template(),
                 a: qd.template()):
    # couple: a dynamic body's sample b gets the opposite of the force m_i a_ib it puts on particle i
    for i in range(n):
        xi = x[i]
        vi = v[i]
        acc = qd.Vector([0.0, 0.0, 0.0])
        for k in range(off[i][0], off[i][1]):
            j = nbr[k]
            acc += c * (m[j] / rho[j]) * (v[j] - vi) * w((xi - x[j]).norm(), h)
        if cb > 0.0:
            for k in range(offb[i][0], offb[i][1]):
                b = nbrb[k]
                ab = cb * (rho0 * vol[b] / rho[i]) * (vb[b] - vi) * w((xi - xb[b]).norm(), h)
                acc += ab
                if couple != 0:
                    body = dyn[b]
                    if body >= 0:
                        add_body_load(loads, body, (-m[i] / dt) * ab, xb[b], center[body])
        a[i] += acc / dt


class XSPH(Stage):
    name = "xsph"
    writes = "acceleration"

    def __init__(self, c: float, c_boundary: float):
        self.c = float(c)
        self.cb = float(c_boundary)

    def declare(self, fluid):
        pass

    def apply(self, sim):
        _kernel_xsph(*sim.pair_args(), self.c, self.cb, sim.dt, *sim.bodies.reaction_args(), sim.fluid["a"])
