"""Implicit incompressible SPH (IISPH).

[II14] M. Ihmsen, J. Cornelis, B. Solenthaler, C. Horvath, M. Teschner, "Implicit incompressible
       SPH", IEEE TVCG 20(3), 2014 (Algorithm 1 and eqs. 5-16).
[AIA+12] N. Akinci et al., "Versatile rigid-fluid coupling for incompressible SPH", SIGGRAPH 2012.

Step order: the skeleton has already computed densities, the
non-pressure accelerations and v_adv = v + dt a (the fluid's ``v``). ``solve`` then

  predict advection, per particle i (psi_b = rho0 V_b is a boundary sample's mass):
    d_ii   = -dt^2 (sum_j m_j / rho_i^2 gradW_ij + sum_b psi_b / rho_i^2 gradW_ib)
    rho_adv = rho_i + dt D rho_i/Dt (v_adv)
    a_ii   = sum_j m_j (d_ii - d_ji) . gradW_ij + sum_b psi_b d_ii . gradW_ib,
             d_ji = -dt^2 m_i / rho_i^2 gradW_ji
    p^0    = 0.5 p_last (warm start)
  relaxed Jacobi, omega = 0.5, until the average compression <= maxError % of rho0 (at least
  minIterations, at most maxIterations):
    sum_j d_ij p_j = -dt^2 sum_j m_j p_j / rho_j^2 gradW_ij                          (first pass)
    s_i  = sum_j m_j (sum d_ij p_j|_i - d_jj p_j - (sum d_jk p_k|_j - d_ji p_i)) . gradW_ij
           + sum_b psi_b sum d_ij p_j|_i . gradW_ib
    p_i <- max((1 - omega) p_i + omega / a_ii (rho0 - rho_adv_i - s_i), 0)           (second pass)
  The error is the true linear residual of the current iterate, measured in the same pass before the
  update: rho_i(p) = rho_adv_i + a_ii p_i + s_i is the density that pressure field p gives, and
  e_i = max(rho_i(p) - rho0, 0) over every particle (DFSPH's measure). SPlisHSPlasH instead counts
  only particles with p_i > 0 and mixes the new p_i with the old p_j, which under-reports. The
  pass's update is kept, also in the last pass ([II14] Algorithm 1 and [DF] stop after it), so the
  final pressure is one update past the reported error; iterations count passes.
  integration: v = v_adv + dt a_p with a_p = -sum_j m_j (p_i/rho_i^2 + p_j/rho_j^2) gradW_ij
  - sum_b psi_b p_i/rho_i^2 gradW_ib (the pressure force shared with DFSPH and WCSPH).

The pressure is the [II14] form with dt^2 inside d_ii; SPlisHSPlasH's normalised densities and dt^2
pulled out are the same iteration. The two Jacobi passes read only the previous iterate (double
buffer), so an iteration is deterministic and independent of the thread count.
"""
from __future__ import annotations

import quadrants as qd

from .. import backend
from ..kernels.reduce import fixed, from_fixed
from ..neighbors.grid import PairFactor, PairIndex, pair_gradient
from ..particles.container import FieldSpec
from ..registry import register
from .density import apply_pressure, velocity_divergence
from .solver import PressureSolver

OMEGA = 0.5          # [II14] relaxation
WARM_START = 0.5     # [II14] / SPlisHSPlasH: p^0 = 0.5 p_last
EPS_AII = 1.0e-9     # a particle without neighbours has a_ii = 0 and no pressure


@qd.kernel
def _kernel_predict_advection(n: qd.i32, x: qd.template(), v: qd.template(), m: qd.template(), nbr: PairIndex,
                              off: qd.template(), fw: PairFactor, xb: qd.template(), vb: qd.template(),
                              vol: qd.template(), nbrb: PairIndex, offb: qd.template(), fwb: PairFactor,
                              rho0: qd.f32, dt: qd.f32, rho: qd.template(), dii: qd.template(), aii: qd.template(),
                              rho_adv: qd.template(), p: qd.template(), warm: qd.f32):
    dt2 = dt * dt
    for i in range(n):
        xi = x[i]
        inv2 = 1.0 / (rho[i] * rho[i])
        d = qd.Vector([0.0, 0.0, 0.0])
        for k in range(off[i][0], off[i][1]):
            d -= dt2 * m[nbr[k]] * inv2 * pair_gradient(xi, x, nbr, fw, k)
        for k in range(offb[i][0], offb[i][1]):
            d -= dt2 * rho0 * vol[nbrb[k]] * inv2 * pair_gradient(xi, xb, nbrb, fwb, k)
        a = 0.0
        for k in range(off[i][0], off[i][1]):
            g = pair_gradient(xi, x, nbr, fw, k)
            dji = dt2 * m[i] * inv2 * g                     # -dt^2 m_i/rho_i^2 gradW_ji
            a += m[nbr[k]] * (d - dji).dot(g)
        for k in range(offb[i][0], offb[i][1]):
            a += rho0 * vol[nbrb[k]] * d.dot(pair_gradient(xi, xb, nbrb, fwb, k))
        dii[i] = d
        aii[i] = a
        rho_adv[i] = rho[i] + dt * velocity_divergence(i, x, v, m, nbr, off, fw, xb, vb, vol, nbrb, offb, fwb, rho0)
        p[i] = warm * p[i]


@qd.kernel
def _kernel_dij_p(n: qd.i32, x: qd.template(), m: qd.template(), nbr: PairIndex, off: qd.template(),
                  fw: PairFactor, dt: qd.f32, rho: qd.template(), p: qd.template(), dij_p: qd.template()):
    dt2 = dt * dt
    for i in range(n):
        xi = x[i]
        s = qd.Vector([0.0, 0.0, 0.0])
        for k in range(off[i][0], off[i][1]):
            j = nbr[k]
            s -= dt2 * m[j] * p[j] / (rho[j] * rho[j]) * pair_gradient(xi, x, nbr, fw, k)
        dij_p[i] = s


@qd.kernel
def _kernel_jacobi(n: qd.i32, x: qd.template(), m: qd.template(), nbr: PairIndex, off: qd.template(),
                   fw: PairFactor, xb: qd.template(), vol: qd.template(), nbrb: PairIndex, offb: qd.template(),
                   fwb: PairFactor, rho0: qd.f32, dt: qd.f32, rho: qd.template(), dii: qd.template(),
                   aii: qd.template(), rho_adv: qd.template(), dij_p: qd.template(), p: qd.template(),
                   p_next: qd.template(), omega: qd.f32) -> qd.types.vector(2, qd.i64):
    # returns (sum e_i, max e_i) of the residuals in fixed point (kernels/reduce.py)
    dt2 = dt * dt
    err = qd.i64(0)
    worst = qd.i64(0)
    for i in range(n):
        xi = x[i]
        pi = p[i]
        ci = dij_p[i]
        inv2 = 1.0 / (rho[i] * rho[i])
        s = 0.0
        for k in range(off[i][0], off[i][1]):
            j = nbr[k]
            g = pair_gradient(xi, x, nbr, fw, k)
            dji = dt2 * m[i] * inv2 * g
            s += m[j] * (ci - dii[j] * p[j] - (dij_p[j] - dji * pi)).dot(g)
        for k in range(offb[i][0], offb[i][1]):
            s += rho0 * vol[nbrb[k]] * ci.dot(pair_gradient(xi, xb, nbrb, fwb, k))
        a = aii[i]
        e = qd.max(rho_adv[i] + a * pi + s - rho0, 0.0)      # residual of the current iterate
        pn = 0.0
        if qd.abs(a) > EPS_AII * dt2:
            pn = qd.max((1.0 - omega) * pi + omega / a * (rho0 - rho_adv[i] - s), 0.0)
        p_next[i] = pn
        ef = fixed(e)
        err += ef
        qd.atomic_max(worst, ef)
    return qd.Vector([err, worst])


@qd.kernel
def _kernel_finish(n: qd.i32, latest: qd.template(), rho: qd.template(), p: qd.template(), kappa: qd.template(),
                   p_out: qd.template(), serial: qd.template()):
    qd.loop_config(serialize=serial)
    for i in range(n):
        pi = latest[i]
        p[i] = pi
        p_out[i] = pi
        kappa[i] = pi / (rho[i] * rho[i])


@register("pressure", "iisph")
class IISPH(PressureSolver):
    """[II14] IISPH: one hook, ``solve`` (predict advection, relaxed Jacobi, pressure force)."""

    name = "iisph"
    block = "IISPH"

    def declare(self, fluid):
        fluid.add_field(FieldSpec("iisph_p", persistent=True, owner="iisph", unit="Pa",
                                  doc="pressure iterate (the last step's warm-starts the next)"))
        fluid.add_field(FieldSpec("iisph_p_next", owner="iisph", unit="Pa", doc="Jacobi double buffer"))
        fluid.add_field(FieldSpec("iisph_dii", dim=3, owner="iisph", doc="d_ii [m / Pa]"))
        fluid.add_field(FieldSpec("iisph_dij_p", dim=3, owner="iisph", unit="m", doc="sum_j d_ij p_j"))
        fluid.add_field(FieldSpec("iisph_aii", owner="iisph", doc="diagonal a_ii [kg/m^3 / Pa]"))
        fluid.add_field(FieldSpec("iisph_rho_adv", owner="iisph", unit="kg/m^3", doc="predicted density"))
        fluid.add_field(FieldSpec("kappa", owner="iisph", doc="p / rho^2 of the final pressure"))

    def solve(self, sim):
        f, b, nb = sim.fluid, sim.boundary.set, sim.neighbors
        n, dt = f.n, sim.dt
        if n == 0:
            return
        p, p_next = f["iisph_p"], f["iisph_p_next"]     # swapped after every iteration
        ff, fb = nb.ff, nb.fb
        _kernel_predict_advection(n, f["x"], f["v"], f["m"], ff.nbr, ff.span, ff.fw, b["x"], b["v"], b["volume"],
                                  fb.nbr, fb.span, fb.fw, sim.rho0, dt, f["rho"], f["iisph_dii"], f["iisph_aii"],
                                  f["iisph_rho_adv"], p, WARM_START)
        eta = self.p.maxError / 100.0 * sim.rho0
        it = 0
        avg = worst = 0.0
        while True:
            _kernel_dij_p(n, f["x"], f["m"], ff.nbr, ff.span, ff.fw, dt, f["rho"], p, f["iisph_dij_p"])
            s = _kernel_jacobi(n, f["x"], f["m"], ff.nbr, ff.span, ff.fw, b["x"], b["volume"], fb.nbr, fb.span,
                               fb.fw, sim.rho0, dt, f["rho"], f["iisph_dii"], f["iisph_aii"], f["iisph_rho_adv"],
                               f["iisph_dij_p"], p, p_next, OMEGA)
            avg, worst = from_fixed(s[0]) / n, from_fixed(s[1])      # of p, the iterate before this update
            p, p_next = p_next, p
            it += 1
            if (avg <= eta and it >= self.p.minIterations) or it >= self.p.maxIterations:
                break
        _kernel_finish(n, p, f["rho"], f["iisph_p"], f["kappa"], f["p"], backend.serial(n))
        apply_pressure(sim, f["kappa"])
        self.stats.update(pressure_iterations=it, density_error_avg=100.0 * avg / sim.rho0,
                          density_error_max=100.0 * worst / sim.rho0, divergence_iterations=0, divergence_error=0.0)
