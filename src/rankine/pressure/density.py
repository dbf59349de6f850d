"""SPH density summation with Akinci boundary contributions (shared by every pressure solver).

rho_i = sum_j m_j W_ij (self term included) + sum_b rho0 V_b W_ib   [AIA+12 eq. 6]
"""
from __future__ import annotations

import quadrants as qd

from ..kernels.cubic_spline import w


@qd.kernel
def _kernel_density(n: qd.i32, x: qd.template(), m: qd.template(), nbr: qd.template(), cnt: qd.template(),
                    xb: qd.template(), vol: qd.template(), nbrb: qd.template(), cntb: qd.template(),
                    h: qd.f32, rho0: qd.f32, rho: qd.template()):
    for i in range(n):
        xi = x[i]
        s = m[i] * w(0.0, h)
        for k in range(cnt[i]):
            j = nbr[i, k]
            s += m[j] * w((xi - x[j]).norm(), h)
        for k in range(cntb[i]):
            b = nbrb[i, k]
            s += rho0 * vol[b] * w((xi - xb[b]).norm(), h)
        rho[i] = s


def compute_density(sim):
    f, b, nb = sim.fluid, sim.boundary.set, sim.neighbors
    _kernel_density(f.n, f["x"], f["m"], nb.ff.nbr, nb.ff.cnt, b["x"], b["volume"], nb.fb.nbr, nb.fb.cnt,
                    sim.h, sim.rho0, f["rho"])
