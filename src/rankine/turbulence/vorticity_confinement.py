"""Vorticity confinement for SPH.

[FSJ01] R. Fedkiw, J. Stam, H. W. Jensen, "Visual simulation of smoke", SIGGRAPH 2001.
[MM13]  M. Macklin, M. Mueller, "Position based fluids", SIGGRAPH 2013 (the particle form).
Parameter ``vorticity`` = epsilon [m/s]
(SPlisHSPlasH's name and default 0.01). Two neighbour passes over fluid neighbours:

  omega_i = s sum_j V_j (v_i - v_j) x gradW_ij               (s = +1: the curl, [FSJ01]/[MM13];
                                                             the shared curl, V_j = m_j/rho_j)
  eta_i   = sum_j (m_j/rho_i) |omega_j| gradW_ij,  N_i = eta_i / |eta_i|
  a_i    += epsilon N_i x omega_i

SPlisHSPlasH's VorticityConfinement uses s = -1 (minus the curl), which makes the force point
against the rotation, so it damps vortices (measured on a Lamb-Oseen tube: tests/turbulence/test_comparison_models.py).
rankine uses s = +1; ``splishsplashSign: true`` gives SPlisHSPlasH's behaviour for comparison.
SPlisHSPlasH weights the curl with m_j/rho_i; the two agree at uniform density. The exported
``vorticity`` is the curl (s = +1).
"""
from __future__ import annotations

import quadrants as qd

from ..kernels.cubic_spline import grad_w
from ..neighbors.grid import PairIndex
from ..particles.container import FieldSpec
from ..registry import register
from ..sim.stage import TurbulenceModel
from .vorticity import AccelerationWork, compute_curl, work_terms


@qd.kernel
def _kernel_confinement(n: qd.i32, x: qd.template(), m: qd.template(), rho: qd.template(), nbr: PairIndex,
                        off: qd.template(), h: qd.f32, eps: qd.f32, sign: qd.f32, omega: qd.template(),
                        v: qd.template(), a: qd.template()) -> qd.types.vector(2, qd.f64):
    work = qd.Vector([qd.f64(0.0), qd.f64(0.0)])
    for i in range(n):
        xi = x[i]
        eta = qd.Vector([0.0, 0.0, 0.0])
        for k in range(off[i][0], off[i][1]):
            j = nbr[k]
            d = xi - x[j]
            eta += m[j] * omega[j].norm() * grad_w(d, d.norm(), h)
        eta = eta / rho[i]
        at = qd.Vector([0.0, 0.0, 0.0])
        en = eta.norm()
        if en > 1.0e-12:
            at = eps * (eta / en).cross(sign * omega[i])
        work += work_terms(m[i], v[i], at)
        a[i] += at
    return work


@register("turbulence", "vorticity_confinement")
class VorticityConfinement(TurbulenceModel):
    """[FSJ01]/[MM13] as an acceleration-writing stage. ``params``: the "Vorticity confinement" block."""

    name = "vorticity_confinement"
    writes = "acceleration"
    vorticity_field = "vorticity"

    @classmethod
    def from_material(cls, material, spacing: float):
        """The stage for a material whose vorticityMethod is this model (build.py)."""
        return cls(material.confinement)

    def __init__(self, params):
        self.eps = float(params.vorticity)
        self.sign = -1.0 if params.splishsplashSign else 1.0
        self.work = AccelerationWork()
        self.stats = {}

    def declare(self, fluid):
        fluid.add_field(FieldSpec("vorticity", dim=3, export="vorticity", owner="vorticity_confinement", unit="1/s",
                                  doc="SPH curl of v"))

    def apply(self, sim):
        f, nb = sim.fluid, sim.neighbors
        compute_curl(sim, "v", "vorticity")
        work = _kernel_confinement(f.n, f["x"], f["m"], f["rho"], nb.ff.nbr, nb.ff.span, sim.h, self.eps, self.sign,
                            f["vorticity"], f["v"], f["a"])
        self.work.record(work)

    def energy(self, dt: float) -> float:
        return self.work.energy(dt)
