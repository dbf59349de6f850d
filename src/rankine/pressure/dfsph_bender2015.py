"""Divergence-free SPH (DFSPH).

[BK15] J. Bender, D. Koschier, "Divergence-free smoothed particle hydrodynamics", SCA 2015.
[BK17] J. Bender, D. Koschier, "Divergence-free SPH for incompressible and viscous fluids",
       IEEE TVCG 23(3), 2017.

Two solves per step, both for pressures kappa = p / rho^2 with the symmetric pressure acceleration
a_i = -sum_j m_j (kappa_i + kappa_j) gradW_ij - sum_b rho0 V_b kappa_i gradW_ib (boundary samples
mirror kappa_i, counted once [AIA+12]):
* divergence solve (before the non-pressure forces): the density change dt D rho/Dt of the current
  velocities (compression only; no source for particles with < 20 neighbours) is driven to zero;
* density solve (after v* = v + dt a): the predicted density rho_i + dt D rho_i/Dt to rho0.
Each is a projected, relaxed Jacobi iteration on the total kappa, as SPlisHSPlasH's
TimeStepDFSPH does: kappa_i <- max(kappa_i + omega res_i alpha_i / dt^2, 0), omega = 0.5, with
res_i the predicted density error under the current kappa and the DFSPH factor
alpha_i = 1 / (|sum_j m_j gradW_ij + sum_b rho0 V_b gradW_ib|^2 + sum_j |m_j gradW_ij|^2)
[BK17 eq. 9, mass form] as the Jacobi diagonal. Iterating on the total kappa (instead of adding
non-negative increments) lets a pressure fall again when it overshot, which keeps large initial
errors (fluid placed against Akinci walls) from blowing up. Warm start: half of the previous step's
kappa. Stop: average compression <= maxError % of rho0 (density; at least minIterations) or
<= maxErrorV % of rho0 per step (divergence; at least one iteration); errors are averaged over all
fluid particles, counting compression only.
"""
from __future__ import annotations

import quadrants as qd

from ..kernels.cubic_spline import grad_w
from ..particles.container import FieldSpec
from ..registry import register

MIN_NEIGHBORS_DIVERGENCE = 20   # [DF] TimeStepDFSPH: particles with fewer neighbours get no divergence source
WARM_START = 0.5                # [DF] warm start with half of the previous pressure
RELAXATION = 0.5                # [DF] relaxed Jacobi factor of TimeStepDFSPH


@qd.kernel
def _kernel_factor(n: qd.i32, x: qd.template(), m: qd.template(), nbr: qd.template(), cnt: qd.template(),
                   xb: qd.template(), vol: qd.template(), nbrb: qd.template(), cntb: qd.template(),
                   h: qd.f32, rho0: qd.f32, alpha: qd.template()):
    # [BK17] eq. 9: alpha_i (mass form, rho_i folded into kappa = p / rho^2)
    for i in range(n):
        xi = x[i]
        g = qd.Vector([0.0, 0.0, 0.0])
        s2 = 0.0
        for k in range(cnt[i]):
            j = nbr[i, k]
            d = xi - x[j]
            gj = m[j] * grad_w(d, d.norm(), h)
            g += gj
            s2 += gj.dot(gj)
        for k in range(cntb[i]):
            b = nbrb[i, k]
            d = xi - xb[b]
            g += rho0 * vol[b] * grad_w(d, d.norm(), h)
        den = g.dot(g) + s2
        a = 0.0
        if den > 1.0e-12:
            a = 1.0 / den
        alpha[i] = a


@qd.func
def _velocity_divergence(i, x, v, m, nbr, cnt, xb, vb, vol, nbrb, cntb, h: qd.f32, rho0: qd.f32):
    """D rho_i / Dt = sum_j m_j (v_i - v_j) . gradW_ij + sum_b rho0 V_b (v_i - v_b) . gradW_ib"""
    xi = x[i]
    vi = v[i]
    s = 0.0
    for k in range(cnt[i]):
        j = nbr[i, k]
        d = xi - x[j]
        s += m[j] * (vi - v[j]).dot(grad_w(d, d.norm(), h))
    for k in range(cntb[i]):
        b = nbrb[i, k]
        d = xi - xb[b]
        s += rho0 * vol[b] * (vi - vb[b]).dot(grad_w(d, d.norm(), h))
    return s


@qd.kernel
def _kernel_source(n: qd.i32, x: qd.template(), v: qd.template(), m: qd.template(), nbr: qd.template(),
                   cnt: qd.template(), xb: qd.template(), vb: qd.template(), vol: qd.template(), nbrb: qd.template(),
                   cntb: qd.template(), h: qd.f32, rho0: qd.f32, dt: qd.f32, rho: qd.template(),
                   divergence: qd.i32, min_nbrs: qd.i32, e: qd.template()):
    # density:    e_i = rho_i + dt D rho_i/Dt - rho0                 [BK17] eq. 12
    # divergence: e_i = dt max(D rho_i/Dt, 0) (0 below min_nbrs)     [BK17] eq. 13
    for i in range(n):
        d = _velocity_divergence(i, x, v, m, nbr, cnt, xb, vb, vol, nbrb, cntb, h, rho0)
        if divergence:
            d = qd.max(d, 0.0)
            if cnt[i] + cntb[i] < min_nbrs:
                d = 0.0
            e[i] = dt * d
        else:
            e[i] = rho[i] + dt * d - rho0


@qd.kernel
def _kernel_pressure_dv(n: qd.i32, x: qd.template(), m: qd.template(), nbr: qd.template(), cnt: qd.template(),
                        xb: qd.template(), vol: qd.template(), nbrb: qd.template(), cntb: qd.template(), h: qd.f32,
                        rho0: qd.f32, dt: qd.f32, kappa: qd.template(), dv: qd.template()):
    # [BK17] eq. 10: dv_i = -dt (sum_j m_j (k_i + k_j) gradW_ij + sum_b rho0 V_b k_i gradW_ib)
    for i in range(n):
        xi = x[i]
        ki = kappa[i]
        acc = qd.Vector([0.0, 0.0, 0.0])
        for k in range(cnt[i]):
            j = nbr[i, k]
            d = xi - x[j]
            acc += m[j] * (ki + kappa[j]) * grad_w(d, d.norm(), h)
        for k in range(cntb[i]):
            b = nbrb[i, k]
            d = xi - xb[b]
            acc += rho0 * vol[b] * ki * grad_w(d, d.norm(), h)
        dv[i] = -dt * acc


@qd.kernel
def _kernel_jacobi(n: qd.i32, x: qd.template(), m: qd.template(), nbr: qd.template(), cnt: qd.template(),
                   xb: qd.template(), vol: qd.template(), nbrb: qd.template(), cntb: qd.template(), h: qd.f32,
                   rho0: qd.f32, dt: qd.f32, e: qd.template(), dv: qd.template(), alpha: qd.template(),
                   kappa: qd.template(), kappa_next: qd.template(), omega: qd.f32) -> qd.types.vector(2, qd.f32):
    # residual res_i = e_i + dt (sum_j m_j (dv_i - dv_j) . gradW_ij + sum_b rho0 V_b dv_i . gradW_ib)
    # projected relaxed Jacobi: kappa_i <- max(kappa_i + omega res_i alpha_i / dt^2, 0)
    err = 0.0
    worst = 0.0
    for i in range(n):
        xi = x[i]
        dvi = dv[i]
        s = 0.0
        for k in range(cnt[i]):
            j = nbr[i, k]
            d = xi - x[j]
            s += m[j] * (dvi - dv[j]).dot(grad_w(d, d.norm(), h))
        for k in range(cntb[i]):
            b = nbrb[i, k]
            d = xi - xb[b]
            s += rho0 * vol[b] * dvi.dot(grad_w(d, d.norm(), h))
        res = e[i] + dt * s
        kappa_next[i] = qd.max(kappa[i] + omega * res * alpha[i] / (dt * dt), 0.0)
        c = qd.max(res, 0.0)
        err += c
        qd.atomic_max(worst, c)
    return qd.Vector([err, worst])


@qd.kernel
def _kernel_add(n: qd.i32, v: qd.template(), dv: qd.template()):
    for i in range(n):
        v[i] += dv[i]


@qd.kernel
def _kernel_scale(n: qd.i32, src: qd.template(), dst: qd.template(), factor: qd.f32):
    for i in range(n):
        dst[i] = factor * src[i]


@qd.kernel
def _kernel_pressure(n: qd.i32, kappa: qd.template(), rho: qd.template(), p: qd.template()):
    for i in range(n):
        p[i] = kappa[i] * rho[i] * rho[i]


@register("pressure", "dfsph")
class DFSPH:
    """[BK15] DFSPH: hooks ``pre_forces`` (factor + divergence solve) and ``solve`` (density solve)."""

    name = "dfsph"

    def __init__(self, params):
        self.p = params
        self.stats = {}

    def declare(self, fluid):
        fluid.add_field(FieldSpec("alpha", owner="dfsph", doc="DFSPH factor"))
        fluid.add_field(FieldSpec("e", owner="dfsph", doc="density error without pressure [kg/m^3]"))
        fluid.add_field(FieldSpec("dv", dim=3, owner="dfsph", doc="pressure velocity change [m/s]"))
        fluid.add_field(FieldSpec("kappa_next", owner="dfsph", doc="Jacobi update of kappa"))
        fluid.add_field(FieldSpec("kappa_density", persistent=True, owner="dfsph",
                                  doc="p/rho^2 of the density solve (warm start)"))
        fluid.add_field(FieldSpec("kappa_divergence", persistent=True, owner="dfsph",
                                  doc="p/rho^2 of the divergence solve (warm start)"))

    def _solve(self, sim, kappa_name: str, divergence: bool, eta: float, min_it: int, max_it: int):
        """Projected relaxed Jacobi on kappa; v += dv(kappa) at the end. Returns (iters, avg, max)."""
        f, b, nb = sim.fluid, sim.boundary.set, sim.neighbors
        n, dt = f.n, sim.dt
        geo = (f["x"], f["m"], nb.ff.nbr, nb.ff.cnt, b["x"], b["volume"], nb.fb.nbr, nb.fb.cnt, sim.h, sim.rho0, dt)
        _kernel_source(n, f["x"], f["v"], f["m"], nb.ff.nbr, nb.ff.cnt, b["x"], b["v"], b["volume"], nb.fb.nbr,
                       nb.fb.cnt, sim.h, sim.rho0, dt, f["rho"], int(divergence), MIN_NEIGHBORS_DIVERGENCE, f["e"])
        kappa, nxt = f[kappa_name], f["kappa_next"]
        _kernel_scale(n, kappa, kappa, WARM_START)
        it = 0
        while True:
            _kernel_pressure_dv(n, *geo, kappa, f["dv"])
            s = _kernel_jacobi(n, *geo, f["e"], f["dv"], f["alpha"], kappa, nxt, RELAXATION)
            avg, worst = float(s[0]) / n, float(s[1])
            if (avg <= eta and it >= min_it) or it >= max_it:
                break
            _kernel_scale(n, nxt, kappa, 1.0)
            it += 1
        _kernel_add(n, f["v"], f["dv"])
        return it, avg, worst

    def pre_forces(self, sim):
        f, b, nb = sim.fluid, sim.boundary.set, sim.neighbors
        _kernel_factor(f.n, f["x"], f["m"], nb.ff.nbr, nb.ff.cnt, b["x"], b["volume"], nb.fb.nbr, nb.fb.cnt,
                       sim.h, sim.rho0, f["alpha"])
        self.stats["divergence_iterations"] = 0
        self.stats["divergence_error"] = 0.0
        if not self.p.enableDivergenceSolver or f.n == 0:
            return
        eta = self.p.maxErrorV / 100.0 * sim.rho0
        it, avg, _ = self._solve(sim, "kappa_divergence", True, eta, 1, self.p.maxIterationsV)
        self.stats["divergence_iterations"] = it
        self.stats["divergence_error"] = 100.0 * avg / sim.rho0

    def solve(self, sim):
        f = sim.fluid
        if f.n == 0:
            return
        eta = self.p.maxError / 100.0 * sim.rho0
        it, avg, worst = self._solve(sim, "kappa_density", False, eta, self.p.minIterations, self.p.maxIterations)
        _kernel_pressure(f.n, f["kappa_density"], f["rho"], f["p"])
        self.stats["pressure_iterations"] = it
        self.stats["density_error_avg"] = 100.0 * avg / sim.rho0
        self.stats["density_error_max"] = 100.0 * worst / sim.rho0
