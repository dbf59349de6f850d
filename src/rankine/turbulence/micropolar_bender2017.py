"""Micropolar SPH ("MPSPH" in the Rankine paper's comparison).

[BKKW17] J. Bender, D. Koschier, T. Kugelstadt, M. Weiler, "A micropolar material model for
         turbulent SPH fluids", SCA 2017 (TVCG 2019: "Turbulent micropolar SPH fluids with foam").
Restated in our notation, with SPlisHSPlasH's parameter names and defaults:
``vorticity`` = nu_t (transfer coefficient [m^2/s], 0.01), ``viscosityOmega`` = zeta (angular
viscosity [-], an XSPH-like smoothing of omega, 0.1), ``inertiaInverse`` = 1/Theta [-] (0.5). Each
particle carries an angular velocity omega (persistent, starts at 0, exported as ``angular_velocity``).
As the first non-pressure model (after gravity), with fluid neighbours only:

  a_i     += nu_t sum_j (m_j/rho_i) (omega_i - omega_j) x gradW_ij                    (nu_t curl omega)
  alpha_i  = (1/Theta) nu_t sum_j (m_j/rho_i) (v_i - v_j) x gradW_ij - 2 (1/Theta) nu_t omega_i
           - (1/Theta) (zeta/dt) sum_j (m_j/rho_j) (omega_i - omega_j) W_ij
  omega_i += dt alpha_i   (explicit Euler after the loop; v follows through a_i)

dt is the current step size at the time of the stage (the previous step's under CFL, as in
SPlisHSPlasH). The exported ``vorticity`` is the SPH curl of v with V_j = m_j/rho_j, for the
enstrophy diagnostic (the same definition for every model).
"""
from __future__ import annotations

import quadrants as qd

from ..kernels.cubic_spline import grad_w, w
from ..neighbors.grid import PairIndex
from ..particles.container import FieldSpec
from ..registry import register
from ..sim.stage import TurbulenceModel
from .vorticity import AccelerationWork, work_terms


@qd.kernel
def _kernel_micropolar(n: qd.i32, x: qd.template(), v: qd.template(), m: qd.template(), rho: qd.template(),
                       nbr: PairIndex, off: qd.template(), h: qd.f32, dt: qd.f32, nu_t: qd.f32, zeta: qd.f32,
                       inv_theta: qd.f32, omega: qd.template(), a: qd.template(), alpha: qd.template(),
                       curl_v: qd.template()) -> qd.types.vector(2, qd.f64):
    work = qd.Vector([qd.f64(0.0), qd.f64(0.0)])
    for i in range(n):
        xi = x[i]
        vi = v[i]
        oi = omega[i]
        inv_rho = 1.0 / rho[i]
        curl_o = qd.Vector([0.0, 0.0, 0.0])
        curl_vi = qd.Vector([0.0, 0.0, 0.0])     # m_j / rho_i form, as [BKKW17]
        curl_out = qd.Vector([0.0, 0.0, 0.0])    # m_j / rho_j form, for output
        smooth = qd.Vector([0.0, 0.0, 0.0])
        for k in range(off[i][0], off[i][1]):
            j = nbr[k]
            d = xi - x[j]
            r = d.norm()
            g = grad_w(d, r, h)
            vij = (vi - v[j]).cross(g)
            curl_o += m[j] * inv_rho * (oi - omega[j]).cross(g)
            curl_vi += m[j] * inv_rho * vij
            curl_out += m[j] / rho[j] * vij
            smooth += m[j] / rho[j] * (oi - omega[j]) * w(r, h)
        at = nu_t * curl_o
        work += work_terms(m[i], vi, at)
        a[i] += at
        alpha[i] = inv_theta * (nu_t * curl_vi - 2.0 * nu_t * oi) - inv_theta * (zeta / dt) * smooth
        curl_v[i] = curl_out
    return work


@qd.kernel
def _kernel_integrate(n: qd.i32, dt: qd.f32, alpha: qd.template(), omega: qd.template()):
    for i in range(n):
        omega[i] += dt * alpha[i]


@register("turbulence", "micropolar")
class Micropolar(TurbulenceModel):
    """[BKKW17] as an acceleration-writing non-pressure stage. ``params``: "Bender et al. 2017"."""

    name = "micropolar"
    writes = "acceleration"
    vorticity_field = "vorticity"

    @classmethod
    def from_material(cls, material, spacing: float):
        """The stage for a material whose vorticityMethod is this model (build.py)."""
        return cls(material.micropolar)

    def __init__(self, params):
        self.nu_t = float(params.vorticity)
        self.zeta = float(params.viscosityOmega)
        self.inv_theta = float(params.inertiaInverse)
        self.work = AccelerationWork()
        self.stats = {}

    def declare(self, fluid):
        fluid.add_field(FieldSpec("omega", dim=3, persistent=True, export="angular_velocity", owner="micropolar",
                                  unit="1/s", doc="micropolar angular velocity"))
        fluid.add_field(FieldSpec("omega_alpha", dim=3, owner="micropolar", unit="1/s^2", doc="angular acceleration"))
        fluid.add_field(FieldSpec("vorticity", dim=3, export="vorticity", owner="micropolar", unit="1/s",
                                  doc="SPH curl of v"))

    def apply(self, sim):
        f, nb = sim.fluid, sim.neighbors
        dt = sim.dt
        work = _kernel_micropolar(f.n, f["x"], f["v"], f["m"], f["rho"], nb.ff.nbr, nb.ff.span, sim.h, dt, self.nu_t,
                                  self.zeta, self.inv_theta, f["omega"], f["a"], f["omega_alpha"], f["vorticity"])
        _kernel_integrate(f.n, dt, f["omega_alpha"], f["omega"])
        self.work.record(work)

    def energy(self, dt: float) -> float:
        return self.work.energy(dt)
