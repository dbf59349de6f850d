"""Standard SPH viscosity (SPlisHSPlasH's "Standard viscosity").

[Mon05] J. J. Monaghan, "Smoothed particle hydrodynamics", Rep. Prog. Phys. 68 (2005): the
Laplacian of the velocity from a first-derivative kernel,
a_i = 2(d+2) nu sum_j (m_j/rho_j) (v_ij . x_ij) / (|x_ij|^2 + 0.01 h^2) gradW_ij
    + 2(d+2) nu_b sum_b (rho0 V_b / rho_i) ((v_i - v_b) . x_ib) / (|x_ib|^2 + 0.01 h^2) gradW_ib,
with nu the kinematic viscosity [m^2/s] and d = 3.
"""
from __future__ import annotations

import quadrants as qd

from ..kernels.cubic_spline import LAPLACIAN_EPS, laplacian_term
from ..neighbors.grid import PairFactor, PairIndex

DIM = 3


@qd.kernel
def _kernel_viscosity(n: qd.i32, x: qd.template(), v: qd.template(), vf: qd.template(), rho: qd.template(),
                      nbr: PairIndex, off: qd.template(), fw: PairFactor, xb: qd.template(), vb: qd.template(),
                      vol: qd.template(), nbrb: PairIndex, offb: qd.template(), fwb: PairFactor, h: qd.f32,
                      rho0: qd.f32, nu: qd.f32, nu_b: qd.f32, a: qd.template()):
    # vf: fluid volumes m / rho; fw, fwb: the lists' stored gradient factors, gradW_ij = fw x_ij
    c = 2.0 * (DIM + 2.0)
    eps = LAPLACIAN_EPS * h * h
    for i in range(n):
        xi = x[i]
        vi = v[i]
        acc = qd.Vector([0.0, 0.0, 0.0])
        for k in range(off[i][0], off[i][1]):
            j = nbr[k]
            d = xi - x[j]
            acc += laplacian_term(vf[j] * fw[k], vi - v[j], d, eps)      # V_j gradW_ij = V_j fw x_ij
        accb = qd.Vector([0.0, 0.0, 0.0])
        if nu_b > 0.0:
            for k in range(offb[i][0], offb[i][1]):
                b = nbrb[k]
                d = xi - xb[b]
                accb += laplacian_term(rho0 * vol[b] / rho[i] * fwb[k], vi - vb[b], d, eps)
        a[i] += c * (nu * acc + nu_b * accb)


class StandardViscosity:
    name = "viscosity"
    writes = "acceleration"

    def __init__(self, nu: float, nu_boundary: float):
        self.nu = float(nu)
        self.nu_b = float(nu_boundary)

    def declare(self, fluid):
        pass

    def apply(self, sim):
        f, b, nb = sim.fluid, sim.boundary.set, sim.neighbors
        _kernel_viscosity(f.n, f["x"], f["v"], f["V"], f["rho"], nb.ff.nbr, nb.ff.span, nb.ff.fw, b["x"], b["v"],
                          b["volume"], nb.fb.nbr, nb.fb.span, nb.fb.fw, sim.h, sim.rho0, self.nu, self.nu_b, f["a"])
