"""Divergence-free SPH (DFSPH).

[BK15] J. Bender, D. Koschier, "Divergence-free smoothed particle hydrodynamics", SCA 2015.
[BK17] J. Bender, D. Koschier, "Divergence-free SPH for incompressible and viscous fluids",
       IEEE TVCG 23(3), 2017.

Two solves per step, each the Jacobi-style iteration of [BK15] Algorithms 2 and 3 that updates
velocities directly, on pressures kappa = p / rho^2 with the symmetric pressure acceleration
a_i = -sum_j m_j (kappa_i + kappa_j) gradW_ij - sum_b rho0 V_b kappa_i gradW_ib (boundary samples
mirror kappa_i, counted once [AIA+12]):
* divergence solve (before the non-pressure forces): kappa^v_i = (1/dt) max(D rho_i/Dt, 0) alpha_i,
  no source for particles with fewer than 20 neighbours ([DF]);
* density solve (after v* = v + dt a): kappa_i = max(rho*_i - rho0, 0) alpha_i / dt^2 with
  rho*_i = rho_i + dt D rho_i/Dt;
with the DFSPH factor alpha_i = 1 / (|sum_j m_j gradW_ij + sum_b rho0 V_b gradW_ib|^2 +
sum_j |m_j gradW_ij|^2) [BK17 eq. 9, mass form]. Each iteration adds kappa to the step's total,
which warm-starts the next step at half its value ([DF]), except for the particles that the
starting velocities expand by more than SEPARATING = 1 % of rho0 within the step (and, in the
divergence solve, the particles with fewer than 20 neighbours, which get no source there):
* Without that exception, a particle that the last step stopped against a wall or another particle
  is pushed away again by half of that pressure, although nothing compresses it any more, and the
  solve cannot take the push back (it only acts on compression). The wall bounce becomes elastic:
  in the dam break at dt 2 ms the run-up jet left the wall at 4.6 m/s, and splash particles thrown
  back from the lid reached 19 m/s (30K particles) and 65 m/s (115K, where the stability monitor
  stopped the run at 0.53 s). With it: 9.5 m/s at 30K over 0.35-0.75 s, against 11.5 m/s in
  SPlisHSPlasH 2.19 on the same scene (benchmarks: the vs-splishsplash scene).
* [DF]'s newer code warm-starts only the particles the starting velocities compress (e > 0). That
  stops the bounce as well, but resting water sits at e ~ 0, where the rule flips from step to step:
  a tank at rest at dt 5 ms kept an rms speed of 0.026 sqrt(g H) (tests/physics/test_still_water.py
  asks for 0.01). The 1 % margin lies far outside the resting water's e (the solve's tolerance,
  0.05 %) and far inside a separating particle's (tens of percent), so resting water keeps its warm
  start and is unchanged.
Each iteration measures e from the current velocities, then applies the kappa made from
it ([BK15] Algorithms 2 and 3: the loop test follows the update); it stops when the average
e <= maxError % of rho0 (density solve, at least minIterations) or <= maxErrorV % of rho0
(divergence solve, e = dt D rho/Dt, at least one iteration), averaged over all fluid particles.
The reported error is that of the last measurement, before its update; iterations count
measurements (as [DF] counts them), not the warm start. The exported pressure is what both solves
applied in the step, p = (kappa + kappa^v) rho^2: the density solve stops on its average error with
part of the support left to the next divergence solve, so its kappa alone read 0.95 rho g (H - y) in
a tank at rest at dt 5 ms (per particle 6.6 % RMS), the sum 0.98 (5.2 %).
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

MIN_NEIGHBORS_DIVERGENCE = 20   # [DF] TimeStepDFSPH: particles with fewer neighbours get no divergence source
SEPARATING = 0.01               # no warm start where the start expands a particle by more than this x rho0
WARM_START = 0.5                # [DF] warm start with half of the previous step's pressure


@qd.kernel
def _kernel_factor(n: qd.i32, x: qd.template(), m: qd.template(), nbr: PairIndex, off: qd.template(),
                   fw: PairFactor, xb: qd.template(), vol: qd.template(), nbrb: PairIndex, offb: qd.template(),
                   fwb: PairFactor, rho0: qd.f32, alpha: qd.template()):
    # [BK17] eq. 9: alpha_i (mass form, rho_i folded into kappa = p / rho^2)
    for i in range(n):
        xi = x[i]
        g = qd.Vector([0.0, 0.0, 0.0])
        s2 = 0.0
        for k in range(off[i][0], off[i][1]):
            gj = m[nbr[k]] * pair_gradient(xi, x, nbr, fw, k)
            g += gj
            s2 += gj.dot(gj)
        for k in range(offb[i][0], offb[i][1]):
            g += rho0 * vol[nbrb[k]] * pair_gradient(xi, xb, nbrb, fwb, k)
        den = g.dot(g) + s2
        a = 0.0
        if den > 1.0e-12:
            a = 1.0 / den
        alpha[i] = a


DEFICIENT = -1.0e30             # _signed_error of a particle the divergence solve leaves out


@qd.func
def _signed_error(i, x, v, m, nbr: qd.template(), off, fw: qd.template(), xb, vb, vol, nbrb: qd.template(), offb,
                  fwb: qd.template(), rho0: qd.f32, dt: qd.f32, rho, divergence: qd.i32, min_nbrs: qd.i32):
    """The density error [kg/m^3] the current velocities make in one step, signed (< 0: expanding):
    density solve    [BK15] Alg. 3: rho_i + dt D rho_i/Dt - rho0
    divergence solve [BK15] Alg. 2: dt D rho_i/Dt, DEFICIENT below min_nbrs neighbours"""
    d = velocity_divergence(i, x, v, m, nbr, off, fw, xb, vb, vol, nbrb, offb, fwb, rho0)
    e = rho[i] + dt * d - rho0
    if divergence:
        e = DEFICIENT
        if off[i][1] - off[i][0] + offb[i][1] - offb[i][0] >= min_nbrs:
            e = dt * d
    return e


@qd.kernel
def _kernel_kappa(n: qd.i32, x: qd.template(), v: qd.template(), m: qd.template(), nbr: PairIndex,
                  off: qd.template(), fw: PairFactor, xb: qd.template(), vb: qd.template(), vol: qd.template(),
                  nbrb: PairIndex, offb: qd.template(), fwb: PairFactor, rho0: qd.f32, dt: qd.f32, rho: qd.template(),
                  alpha: qd.template(), kappa: qd.template(), divergence: qd.i32,
                  min_nbrs: qd.i32) -> qd.types.vector(2, qd.i64):
    # e_i = max(_signed_error, 0): the compression the current velocities make in one step, in kg/m^3
    # kappa_i = e_i alpha_i / dt^2 (for the divergence solve this is (1/dt) D rho_i/Dt alpha_i)
    # returns (sum e_i, max e_i) in fixed point (kernels/reduce.py: the same in every run)
    err = qd.i64(0)
    worst = qd.i64(0)
    for i in range(n):
        e = qd.max(_signed_error(i, x, v, m, nbr, off, fw, xb, vb, vol, nbrb, offb, fwb, rho0, dt, rho, divergence,
                                 min_nbrs), 0.0)
        kappa[i] = e * alpha[i] / (dt * dt)
        ef = fixed(e)
        err += ef
        qd.atomic_max(worst, ef)
    return qd.Vector([err, worst])


@qd.kernel
def _kernel_warm_start(n: qd.i32, x: qd.template(), v: qd.template(), m: qd.template(), nbr: PairIndex,
                       off: qd.template(), fw: PairFactor, xb: qd.template(), vb: qd.template(), vol: qd.template(),
                       nbrb: PairIndex, offb: qd.template(), fwb: PairFactor, rho0: qd.f32, dt: qd.f32,
                       rho: qd.template(), total: qd.template(), kappa: qd.template(), factor: qd.f32,
                       divergence: qd.i32, min_nbrs: qd.i32, separating: qd.f32):
    # kappa = factor x the last step's total, except where the starting velocities expand the particle by
    # more than ``separating`` [kg/m^3] within the step (and for particles the divergence solve leaves out)
    for i in range(n):
        e = _signed_error(i, x, v, m, nbr, off, fw, xb, vb, vol, nbrb, offb, fwb, rho0, dt, rho, divergence, min_nbrs)
        k = 0.0
        if e > -separating:
            k = factor * total[i]
        kappa[i] = k
        total[i] = 0.0


@qd.kernel
def _kernel_pressure(n: qd.i32, density: qd.template(), divergence: qd.template(), w: qd.f32, rho: qd.template(),
                     p: qd.template(), serial: qd.template()):
    # the density solve applies dt a_p(kappa) in the step and the divergence solve dt_divergence a_p(kappa^v):
    # the pressure of the step (its mean over dt) is (kappa + w kappa^v) rho^2, w = dt_divergence / dt
    qd.loop_config(serialize=serial)
    for i in range(n):
        p[i] = (density[i] + w * divergence[i]) * rho[i] * rho[i]


@register("pressure", "dfsph")
class DFSPH(PressureSolver):
    """[BK15] DFSPH: hooks ``pre_forces`` (factor + divergence solve) and ``solve`` (density solve)."""

    name = "dfsph"
    block = "DFSPH"

    def declare(self, fluid):
        fluid.add_field(FieldSpec("alpha", owner="dfsph", doc="DFSPH factor"))
        fluid.add_field(FieldSpec("kappa", owner="dfsph", doc="this iteration's p/rho^2"))
        fluid.add_field(FieldSpec("kappa_density", persistent=True, owner="dfsph",
                                  doc="p/rho^2 of the density solve, summed over the step (warm start)"))
        fluid.add_field(FieldSpec("kappa_divergence", persistent=True, owner="dfsph",
                                  doc="kappa^v of the divergence solve, summed over the step (warm start)"))

    def _iterate(self, sim, total_name: str, divergence: bool, eta: float, min_it: int, max_it: int):
        """Warm start, then per iteration kappa from the error e the current velocities make and
        v -= dt a_p(kappa), until the average e measured before the last update is at most eta [kg/m^3].
        Returns (iterations, average error, largest error)."""
        f, b, nb = sim.fluid, sim.boundary.set, sim.neighbors
        n, dt = f.n, sim.dt
        total = f[total_name]
        _kernel_warm_start(n, f["x"], f["v"], f["m"], nb.ff.nbr, nb.ff.span, nb.ff.fw, b["x"], b["v"], b["volume"],
                           nb.fb.nbr, nb.fb.span, nb.fb.fw, sim.rho0, dt, f["rho"], total, f["kappa"], WARM_START,
                           int(divergence), MIN_NEIGHBORS_DIVERGENCE, SEPARATING * sim.rho0)
        self._apply(sim, total)
        it = 0
        while True:
            s = _kernel_kappa(n, f["x"], f["v"], f["m"], nb.ff.nbr, nb.ff.span, nb.ff.fw, b["x"], b["v"], b["volume"],
                              nb.fb.nbr, nb.fb.span, nb.fb.fw, sim.rho0, dt, f["rho"], f["alpha"], f["kappa"],
                              int(divergence), MIN_NEIGHBORS_DIVERGENCE)
            avg, worst = from_fixed(s[0]) / n, from_fixed(s[1])
            self._apply(sim, total)
            it += 1
            if (avg <= eta and it >= min_it) or it >= max_it:
                return it, avg, worst

    def _apply(self, sim, total):
        apply_pressure(sim, sim.fluid["kappa"], total)

    def pre_forces(self, sim):
        f, b, nb = sim.fluid, sim.boundary.set, sim.neighbors
        _kernel_factor(f.n, f["x"], f["m"], nb.ff.nbr, nb.ff.span, nb.ff.fw, b["x"], b["volume"], nb.fb.nbr,
                       nb.fb.span, nb.fb.fw, sim.rho0, f["alpha"])
        self.stats["divergence_iterations"] = 0
        self.stats["divergence_error"] = 0.0
        self.dt_divergence = sim.dt          # the divergence solve runs before the step's dt is chosen
        if not self.p.enableDivergenceSolver or f.n == 0:
            return
        # maxErrorV % of rho0 / dt on D rho/Dt is maxErrorV % of rho0 on e = dt D rho/Dt
        it, avg, _ = self._iterate(sim, "kappa_divergence", True, self.p.maxErrorV / 100.0 * sim.rho0,
                                   1, self.p.maxIterationsV)
        self.stats["divergence_iterations"] = it
        self.stats["divergence_error"] = 100.0 * avg / sim.rho0

    def applied_kappa(self, sim) -> tuple:
        # the divergence solve applied kappa^v over the last step's dt, the density solve kappa over this one's
        f = sim.fluid
        return f["kappa_density"], 1.0, f["kappa_divergence"], self.dt_divergence / sim.dt

    def solve(self, sim):
        f = sim.fluid
        if f.n == 0:
            return
        it, avg, worst = self._iterate(sim, "kappa_density", False, self.p.maxError / 100.0 * sim.rho0,
                                       self.p.minIterations, self.p.maxIterations)
        density, _, divergence, w = self.applied_kappa(sim)              # the pressure the step applied
        _kernel_pressure(f.n, density, divergence, float(w), f["rho"], f["p"], backend.serial(f.n))
        self.stats["pressure_iterations"] = it
        self.stats["density_error_avg"] = 100.0 * avg / sim.rho0
        self.stats["density_error_max"] = 100.0 * worst / sim.rho0
