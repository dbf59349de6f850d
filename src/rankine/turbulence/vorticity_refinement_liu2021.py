"""Vorticity refinement with a stream function: the sister method of the Rankine paper.

[LWB+21] S. Liu, X. Wang, X. Ban, Y. Xu, J. Zhou, J. Kosinka, A. Telea, "Turbulent details simulation
         for SPH fluids via vorticity refinement", CGF 40(1), 2021 (SPlisHSPlasH ships it as
         VorticityRefinement_Liu2021).
The same R1 as the Rankine refinement
(``turbulence/vorticity.py``), then, over fluid neighbours (0 < r < h):

  psi_i   = (1 / 4 pi) sum_j V_j delta_omega_j / (r + 0.1 h)   (Biot-Savart, truncated)
  dv_i    = sum_j V_j (psi_i - psi_j) x gradW_ij               (curl psi: the shared SPH curl)
  v_i    += coefficient dv_i
  omega_prev_i = curl(v)_i of the refined velocity

Parameters (the "Liu et al. 2021" block): ``vorticity`` = the coefficient [-] (1.0),
``kinematicViscosity`` = nu [m^2/s] of eq. 2 (0.05; SPlisHSPlasH's spelling ``kinetmaticViscosity``
is accepted), ``limitDiffusion`` (true): nu in eq. 2 limited to the explicit step's stable value, as
for the Rankine refinement, so that the comparison measures the methods and not a missing limit
(false: SPlisHSPlasH's unlimited eq. 2; at r = 6.3 mm, dt 2 ms, nu dt / d^2 = 0.63 and the 113K
dam break blew up at t = 0.55 s). omega_prev starts as the curl of the initial velocity, like the
Rankine refinement (SPlisHSPlasH starts it at 0).
"""
from __future__ import annotations

import math

import quadrants as qd

from ..neighbors.grid import PairIndex
from ..particles.container import FieldSpec
from ..registry import register
from .vorticity import CUTOFF_BAND, VorticityRestoring, add_velocity, compute_curl

EPS_R = 0.1   # regulariser 0.1 h in the Biot-Savart denominator


@qd.kernel
def _kernel_stream(n: qd.i32, x: qd.template(), m: qd.template(), rho: qd.template(), nbr: PairIndex,
                   off: qd.template(), h: qd.f32, dw: qd.template(), psi: qd.template()):
    c = 1.0 / (4.0 * math.pi)
    cut = h * (1.0 - CUTOFF_BAND)
    for i in range(n):
        xi = x[i]
        s = qd.Vector([0.0, 0.0, 0.0])
        for k in range(off[i][0], off[i][1]):
            j = nbr[k]
            r = (xi - x[j]).norm()
            if r < cut:
                s += (m[j] / rho[j]) * dw[j] / (r + EPS_R * h)
        psi[i] = c * s


@register("turbulence", "vorticity_refinement")
class VorticityRefinement(VorticityRestoring):
    """[LWB+21] as a velocity-writing stage. ``params``: the "Liu et al. 2021" block."""

    name = "vorticity_refinement"

    @classmethod
    def from_material(cls, material, spacing: float):
        """The stage for a material whose vorticityMethod is this model (build.py)."""
        return cls(material.refinement, spacing)

    def __init__(self, params, spacing: float):
        super().__init__(params.kinematicViscosity, spacing, params.limitDiffusion)
        self.coefficient = float(params.vorticity)

    def declare(self, fluid):
        super().declare(fluid)
        fluid.add_field(FieldSpec("psi", dim=3, owner=self.name, unit="m^2/s", doc="stream function"))

    def refine(self, sim, dt: float) -> float:
        f, nb = sim.fluid, sim.neighbors
        _kernel_stream(f.n, f["x"], f["m"], f["rho"], nb.ff.nbr, nb.ff.span, sim.h, f["delta_omega"], f["psi"])
        compute_curl(sim, "psi", "delta_u")                   # dv = curl psi, the same SPH curl as eq. 1
        return add_velocity(sim, "delta_u", self.coefficient)
