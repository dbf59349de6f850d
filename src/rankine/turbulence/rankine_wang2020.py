"""The Rankine-vortex turbulence refinement.

[P] X. Wang, S. Liu, X. Ban, Y. Xu, J. Zhou, J. Kosinka, "Robust turbulence simulation for
    particle-based fluids using the Rankine vortex model", IEEE VRW 2020, pp. 657-658.
Every choice the 2-page paper leaves open is resolved in ../shared/ALGORITHM.md (sections 3, 6, 7, 12);
the tags A1..A16 below refer to its table of ambiguities.

Each step, as the first non-pressure stage (DFSPH: after the divergence solve; IISPH: at the start
of the step), on the current velocities v and the length dt of the step just simulated:

  R1  delta_omega_i = omega_ideal_i - curl(v)_i: the vorticity the solver lost since the last
      refinement; omega_ideal from the vorticity equation (eq. 2) on the stored omega_prev
      (``turbulence/vorticity.py``; ``idealModel`` "eq2", or "frozen" = omega_prev, A2).
  R2  core radius r_c = beta sqrt(4 alpha nu dt), alpha = 1.25643 (Oseen), eqs. 4-5.
  R3  delta_u_i = sum_j phi(r) (delta_omega_j / 2) x x_ij over fluid neighbours with 0 < r < h,
      phi = (r_c / r)^2 outside the core (eq. 6) and 1 inside it (the solid-body branch of eq. 3,
      ``core``; A6). The sign makes the refinement raise the vorticity along delta_omega (A1).
      No kernel or volume weight (A8); the sum stops 1e-4 h short of h (``CUTOFF_BAND``, A5).
  R4  v_i += delta_u_i.
  R5  omega_prev_i = curl(v)_i of the refined velocity (A3).

omega_prev starts as the curl of the initial velocity (A13), and is a persistent particle field
(re-sorted with the particles). beta = 0 gives r_c = 0: R3 and R4 are skipped and the run is
bit-identical to the base solver.

Stability. Two project decisions, each a scene option that is on by default:
* ``limitCoreRadius`` (ALGORITHM.md section 6): R puts back a fraction G <= 2.24 (r_c/d)^2 of each
  step's loss (d = 2r, the particle spacing), and G > 1 lets vorticity grow. r_c does not shrink
  with the particle size, so the paper's defaults (beta 0.6, nu 0.05 m^2/s) exceed G = 1 at fine
  resolution or large dt. G = 1 is marginal: in a 115K dam break (d = 12.6 mm, dt 2 ms) r_c limited
  to G = 1 still blew up within 25 steps, so r_c is limited to G_max = GAIN_TARGET = 0.5,
  r_c <= d sqrt(0.5 / 2.24) = 0.47 d.
* ``limitDiffusion``: eq. 2 is an explicit Euler step of nu Laplacian(omega), stable only for
  nu dt <= 2 / |lambda_max| = 0.134 d^2 (lambda_max = -14.9 / d^2 for the L1 Laplacian on the
  lattice). The paper's nu = 0.05 m^2/s exceeds it at fine resolution (0.63 d^2 at d = 12.6 mm,
  dt 2 ms), and the ideal vorticity then oscillates and grows at the particle scale. nu in eq. 2 is
  limited to nu dt <= DIFFUSION_LIMIT d^2 = 0.067 d^2 (half the bound); r_c keeps the full nu.
The scene loader warns when either limit acts at the scene's largest step, and by how much; turning a
limit off gives the literal method (the warning stays). Both limits are inactive at the paper-scale
resolution d = 0.05 m with dt <= 2.5 ms (gain 0.41 at dt 5 ms; diffusion 0.1 d^2 at 5 ms is limited).
"""
from __future__ import annotations

import math

import quadrants as qd

from ..neighbors.grid import PairIndex
from .vorticity import CUTOFF_BAND, VorticityRestoring

ALPHA_OSEEN = 1.25643
GAIN_BOUND = 2.24          # largest per-step gain / (r_c/d)^2 on a lattice (Gaussian blob, sigma = 2d)
GAIN_TARGET = 0.5          # the limited r_c keeps the gain bound at this value
DIFFUSION_LIMIT = 0.067    # nu dt / d^2 allowed in eq. 2 (half the explicit-Euler bound 0.134)


def core_radius(beta: float, nu: float, dt: float) -> float:
    """R2: r_c = beta sqrt(4 alpha nu dt) [m]."""
    return beta * math.sqrt(4.0 * ALPHA_OSEEN * nu * dt)


def stable_core_radius(spacing: float) -> float:
    """The r_c at which the gain bound 2.24 (r_c/d)^2 reaches GAIN_TARGET."""
    return spacing * math.sqrt(GAIN_TARGET / GAIN_BOUND)


def stable_diffusion(spacing: float, dt: float) -> float:
    """The largest nu [m^2/s] of the explicit eq. 2 step that is stable with a margin of 2."""
    return DIFFUSION_LIMIT * spacing * spacing / dt


def gain_bound(rc: float, spacing: float) -> float:
    return GAIN_BOUND * (rc / spacing) ** 2


@qd.kernel
def _kernel_induced_velocity(n: qd.i32, x: qd.template(), nbr: PairIndex, off: qd.template(), h: qd.f32,
                             rc: qd.f32, core: qd.i32, dw: qd.template(), du: qd.template(), v: qd.template(),
                             m: qd.template()) -> qd.f64:
    # R3 and R4 in one pass (delta_u reads positions and delta_omega only, so v can change here);
    # returns the kinetic energy added, sum m (v . du + |du|^2 / 2)
    rc2 = rc * rc
    cut2 = (h * (1.0 - CUTOFF_BAND)) ** 2
    e = qd.f64(0.0)
    for i in range(n):
        xi = x[i]
        u = qd.Vector([0.0, 0.0, 0.0])
        for k in range(off[i][0], off[i][1]):
            j = nbr[k]
            d = xi - x[j]
            r2 = qd.max(d.dot(d), 1.0e-30)
            # phi: (r_c / r)^2 outside the core, 1 inside it (with ``core``), 0 beyond the cut-off
            phi = qd.select(core != 0 and r2 <= rc2, 1.0, rc2 / r2)
            u += qd.select(r2 < cut2, phi, 0.0) * dw[j].cross(d)
        u *= 0.5                         # (delta_omega_j / 2) x x_ij, halved once (exact in floating point)
        du[i] = u
        e += qd.f64(m[i] * (v[i].dot(u) + 0.5 * u.dot(u)))
        v[i] += u
    return e


class RankineRefinement(VorticityRestoring):
    """[P] as a velocity-writing non-pressure stage. ``params``: the scene's "Wang et al. 2020" block."""

    name = "rankine"

    def __init__(self, params, spacing: float):
        super().__init__()
        self.beta = float(params.beta)
        self.nu = float(params.kinematicViscosity)
        self.core = bool(params.core)
        self.eq2 = params.idealModel == "eq2"
        self.limit = bool(params.limitCoreRadius)
        self.limit_diffusion = bool(params.limitDiffusion)
        self.spacing = float(spacing)
        self.stats = {"rankine_core_radius": 0.0}

    def core_radius(self, dt: float) -> float:
        rc = core_radius(self.beta, self.nu, dt)
        return min(rc, stable_core_radius(self.spacing)) if self.limit else rc

    def diffusion(self, dt: float) -> float:
        """nu used in eq. 2 (limited unless limitDiffusion is false)."""
        return min(self.nu, stable_diffusion(self.spacing, dt)) if self.limit_diffusion else self.nu

    ideal_nu = diffusion

    def induced_velocity(self, sim, rc: float) -> float:
        """R3 + R4: delta_u from the field delta_omega with core radius rc, added to v; returns the kinetic
        energy added [J]."""
        f, nb = sim.fluid, sim.neighbors
        return float(_kernel_induced_velocity(f.n, f["x"], nb.ff.nbr, nb.ff.span, sim.h, rc, int(self.core),
                                              f["delta_omega"], f["delta_u"], f["v"], f["m"]))

    def refine(self, sim, dt: float) -> float:
        """R2-R4; beta = 0 (r_c = 0) leaves v untouched."""
        rc = self.core_radius(dt)
        self.stats = {"rankine_core_radius": rc}
        if rc <= 0.0:
            sim.fluid["delta_u"].fill(0.0)
            return 0.0
        return self.induced_velocity(sim, rc)
