"""Weakly compressible SPH (WCSPH) with the Tait equation of state.

[BT07] M. Becker, M. Teschner, "Weakly compressible SPH for free surface flows", SCA 2007.

Pressure from the density of this step (clamped at rest density, as SPlisHSPlasH does, so the free
surface does not pull):  p_i = k ((max(rho_i, rho0) / rho0)^gamma - 1)  [BT07 eq. 6], with
``stiffness`` k [Pa] and ``exponent`` gamma. It is applied with the symmetric pressure force shared
with DFSPH and IISPH, v* += dt a_p, after the non-pressure forces (symplectic Euler).

WCSPH is explicit: the step must resolve sound, c = sqrt(k gamma / rho0) (dp/drho at rest). The
CFL condition therefore uses |v|_max + c (``sound_speed``); with a fixed step (cflMethod 0) a step
above 0.4 (2r) / c draws a warning when the scene loads. The defaults (k = 50 kPa, gamma = 7) are
SPlisHSPlasH's: c = 18.7 m/s for water, and 0.5 m of water is compressed by about 1.3 %.
"""
from __future__ import annotations

import math

import quadrants as qd

from ..kernels.reduce import fixed, from_fixed
from ..particles.container import FieldSpec
from ..registry import register
from .density import apply_pressure
from .solver import PressureSolver


def sound_speed(stiffness: float, exponent: float, rho0: float) -> float:
    return math.sqrt(stiffness * exponent / rho0)


@qd.kernel
def _kernel_tait(n: qd.i32, rho: qd.template(), rho0: qd.f32, k: qd.f32, gamma: qd.f32, p: qd.template(),
                 kappa: qd.template()) -> qd.types.vector(2, qd.i64):
    err = qd.i64(0)
    worst = qd.i64(0)
    for i in range(n):
        r = qd.max(rho[i], rho0)
        pi = k * (qd.pow(r / rho0, gamma) - 1.0)
        p[i] = pi
        kappa[i] = pi / (rho[i] * rho[i])
        ef = fixed(r - rho0)
        err += ef
        qd.atomic_max(worst, ef)
    return qd.Vector([err, worst])


@register("pressure", "wcsph")
class WCSPH(PressureSolver):
    """[BT07] WCSPH: one hook, ``solve`` (Tait pressure, pressure force); no iterations."""

    name = "wcsph"
    block = "WCSPH"

    def declare(self, fluid):
        fluid.add_field(FieldSpec("kappa", owner="wcsph", doc="p / rho^2"))

    def solve(self, sim):
        f = sim.fluid
        if f.n == 0:
            return
        s = _kernel_tait(f.n, f["rho"], sim.rho0, self.p.stiffness, self.p.exponent, f["p"], f["kappa"])
        apply_pressure(sim, f["kappa"])
        self.stats.update(pressure_iterations=0, divergence_iterations=0, divergence_error=0.0,
                          density_error_avg=100.0 * from_fixed(s[0]) / f.n / sim.rho0,
                          density_error_max=100.0 * from_fixed(s[1]) / sim.rho0)

    def sound_speed(self, sim) -> float:
        return sound_speed(self.p.stiffness, self.p.exponent, sim.rho0)
