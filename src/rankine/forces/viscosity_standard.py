"""Standard SPH viscosity (SPlisHSPlasH's "Standard viscosity").

[Mon05] J. J. Monaghan, "Smoothed particle hydrodynamics", Rep. Prog. Phys. 68 (2005): the
Laplacian of the velocity from a first-derivative kernel,
a_i = 2(d+2) nu sum_j (m_j/rho_j) (v_ij . x_ij) / (|x_ij|^2 + 0.01 h^2) gradW_ij
    + 2(d+2) nu_b sum_b (rho0 V_b / rho_i) ((v_i - v_b) . x_ib) / (|x_ib|^2 + 0.01 h^2) gradW_ib,
with nu the kinematic viscosity [m^2/s] and d = 3.
"""
from __future__ import annotations

import quadrants as qd

from ..kernels.cubic_spline import grad_w

DIM = 3
EPS_H2 = 0.01   # [Mon05] regulariser 0.01 h^2


@qd.kernel
def _kernel_viscosity(n: qd.i32, x: qd.template(), v: qd.template(), m: qd.template(), rho: qd.template(),
                      nbr: qd.template(), cnt: qd.template(), xb: qd.template(), vb: qd.template(),
                      vol: qd.template(), nbrb: qd.template(), cntb: qd.template(), h: qd.f32, rho0: qd.f32,
                      nu: qd.f32, nu_b: qd.f32, a: qd.template()):
    c = 2.0 * (DIM + 2.0)
    eps = EPS_H2 * h * h
    for i in range(n):
        xi = x[i]
        vi = v[i]
        acc = qd.Vector([0.0, 0.0, 0.0])
        for k in range(cnt[i]):
            j = nbr[i, k]
            d = xi - x[j]
            r2 = d.dot(d)
            acc += (m[j] / rho[j]) * (vi - v[j]).dot(d) / (r2 + eps) * grad_w(d, qd.sqrt(r2), h)
        accb = qd.Vector([0.0, 0.0, 0.0])
        if nu_b > 0.0:
            for k in range(cntb[i]):
                b = nbrb[i, k]
                d = xi - xb[b]
                r2 = d.dot(d)
                accb += (rho0 * vol[b] / rho[i]) * (vi - vb[b]).dot(d) / (r2 + eps) * grad_w(d, qd.sqrt(r2), h)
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
        _kernel_viscosity(*sim.pair_args(), self.nu, self.nu_b, sim.fluid["a"])
