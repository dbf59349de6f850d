"""Vorticity diagnostic for runs without a turbulence model (``Configuration.computeVorticity``).

Computes the SPH curl of v (eq. 1 of the Rankine paper, V_j = m_j / rho_j) at the point of the
step where a turbulence model would run (after the divergence solve), exports it as ``vorticity``
and gives the enstrophy column, so a baseline run is measured exactly like a run with a model.
"""
from __future__ import annotations

from ..particles.container import FieldSpec
from ..sim.stage import Stage
from ..turbulence.vorticity import compute_curl


class VorticityDiagnostic(Stage):
    name = "vorticity"
    writes = "nothing"
    vorticity_field = "vorticity"

    def declare(self, fluid):
        fluid.add_field(FieldSpec("vorticity", dim=3, export="vorticity", owner="diagnostics", unit="1/s",
                                  doc="SPH curl of v"))

    def apply(self, sim):
        compute_curl(sim, "v", "vorticity")
