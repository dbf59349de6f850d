"""Standard SPH viscosity (SPlisHSPlasH's "Standard viscosity").

[Mon05] J. J. Monaghan, "Smoothed particle hydrodynamics", Rep. Prog. Phys. 68 (2005): the
Laplacian of the velocity from a first-derivative kernel,
a_i = 2(d+2) nu sum_j (m_j/rho_j) (v_ij . x_ij) / (|x_ij|^2 + 0.01 h^2) gradW_ij
    + 2(d+2) nu_b sum_b (rho0 V_b / rho_i) ((v_i - v_b) . x_ib) / (|x_ib|^2 + 0.01 h^2) gradW_ib,
with nu the kinematic viscosity [m^2/s] and d = 3.
"""
from __future__ import annotations

import quadrants as qd

DIM = 3


@qd.kernel
def _kernel_viscosity(n: qd.i32, v: qd.template(), vf: qd.template(), rho: qd.template(), nbr: qd.template(),
                      off: qd.template(), gw: qd.template(), lw: qd.template(), vb: qd.template(), vol: qd.template(),
                      nbrb: qd.template(), offb: qd.template(), gwb: qd.template(), lwb: qd.template(), rho0: qd.f32,
                      nu: qd.f32, nu_b: qd.f32, a: qd.template()):
    # vf: fluid volumes m / rho; gw, lw: the list's stored gradW_ij and the factor with
    # x_ij / (r^2 + 0.01 h^2) = lw gradW_ij
    c = 2.0 * (DIM + 2.0)
    for i in range(n):
        vi = v[i]
        acc = qd.Vector([0.0, 0.0, 0.0])
        for k in range(off[i][0], off[i][1]):
            j = nbr[k]
            g = gw[k]
            acc += vf[j] * (vi - v[j]).dot(g) * lw[k] * g
        accb = qd.Vector([0.0, 0.0, 0.0])
        if nu_b > 0.0:
            for k in range(offb[i][0], offb[i][1]):
                b = nbrb[k]
                g = gwb[k]
                accb += (rho0 * vol[b] / rho[i]) * (vi - vb[b]).dot(g) * lwb[k] * g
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
        _kernel_viscosity(f.n, f["v"], f["V"], f["rho"], nb.ff.nbr, nb.ff.span, nb.ff.grad, nb.ff.lap, b["v"],
                          b["volume"], nb.fb.nbr, nb.fb.span, nb.fb.grad, nb.fb.lap, sim.rho0, self.nu, self.nu_b, f["a"])
