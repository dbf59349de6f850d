"""Standard SPH viscosity (SPlisHSPlasH's "Standard viscosity").

[Mon05] J. J. Monaghan, "Smoothed particle hydrodynamics", Rep. Prog. Phys. 68 (2005): the
Laplacian of the velocity from a first-derivative kernel,
a_i = 2(d+2) nu sum_j (m_j/rho_j) (v_ij . x_ij) / (|x_ij|^2 + 0.01 h^2) gradW_ij
    + 2(d+2) nu_b sum_b (rho0 V_b / rho_i) ((v_i - v_b) . x_ib) / (|x_ib|^2 + 0.01 h^2) gradW_ib,
with nu the kinematic viscosity [m^2/s] and d = 3.

Explicit, this Laplacian is stable only while nu dt lambda_max <= 2, and free of oscillation while
nu dt lambda_max <= 1, where lambda_max = LAMBDA_MAX / (2r)^2 is its largest eigenvalue on the
particle lattice (14.25 / (2r)^2, the mode that alternates from one particle to the next; measured
on the 2r lattice with h = 4r, tests/physics/test_still_water.py). At r = 0.01 m, nu = 0.01 m^2/s and
dt = 5 ms (SPlisHSPlasH's usual cflMaxTimeStepSize) nu dt lambda_max = 1.78: particle-scale motion
flips sign every step instead of decaying, and water at rest never settles (rms speed 0.04 sqrt(g H)
in a tank, against 0.005 at dt = 2 ms or nu = 0.001). So when the largest dt of the step (the
CFL bound, known before the time step is chosen) gives nu dt lambda_max > 1, the viscosity is
applied in m = ceil(nu dt lambda_max) explicit sub-steps of dt / m on a copy of the velocities,
and the acceleration written is their net change over dt. Slow (physical) modes get the same
viscosity as one step would give them; the particle-scale modes are damped instead of flipped.
With m = 1 the result is the single explicit step, bit for bit.

Dynamic bodies get the boundary term's reaction: each sample b of a dynamic body takes -m_i a_ib from every
particle i it slows or drags (summed per body into a force and a torque, boundary/dynamic.py), so the fluid and
the bodies exchange momentum through viscosity as they do through pressure [AIA+12].

[AIA+12] N. Akinci, M. Ihmsen, G. Akinci, B. Solenthaler, M. Teschner, "Versatile rigid-fluid coupling for
         incompressible SPH", ACM TOG 31(4), 2012.
"""
from __future__ import annotations

import math

import quadrants as qd

from ..boundary.akinci2012 import add_body_load
from ..kernels.cubic_spline import LAPLACIAN_EPS, laplacian_term
from ..neighbors.grid import PairFactor, PairIndex
from ..particles.container import FieldSpec
from ..sim.stage import Stage

DIM = 3
LAMBDA_MAX = 14.25     # largest eigenvalue of the discrete Laplacian above x (2r)^2, on the 2r lattice


def substeps(nu: float, dt: float, r: float) -> int:
    """Explicit sub-steps for nu dt lambda_max <= 1 (see the module notes)."""
    return max(1, math.ceil(nu * dt * LAMBDA_MAX / (2.0 * r) ** 2 - 1e-9))


@qd.kernel
def _kernel_viscosity(n: qd.i32, x: qd.template(), v: qd.template(), vf: qd.template(), m: qd.template(),
                      rho: qd.template(), nbr: PairIndex, off: qd.template(), fw: PairFactor, xb: qd.template(),
                      vb: qd.template(), vol: qd.template(), nbrb: PairIndex, offb: qd.template(), fwb: PairFactor,
                      h: qd.f32, rho0: qd.f32, nu: qd.f32, nu_b: qd.f32, couple: qd.i32, dyn: qd.template(),
                      center: qd.template(), loads: qd.template(), share: qd.f32, a: qd.template()):
    # vf: fluid volumes m / rho; fw, fwb: the lists' stored gradient factors, gradW_ij = fw x_ij.
    # couple: a dynamic body's sample b gets the opposite of the force m_i a_ib it puts on particle i
    # [AIA+12], times share (1 / the sub-step count: the acceleration written is the sub-steps' mean)
    c = 2.0 * (DIM + 2.0)
    eps = LAPLACIAN_EPS * h * h
    for i in range(n):
        xi = x[i]
        vi = v[i]
        acc = qd.Vector([0.0, 0.0, 0.0])
        for k in range(off[i][0], off[i][1]):
            j = nbr[k]
            d = xi - x[j]
            acc += laplacian_term(vf[j] * fw[k], vi - v[j], d, eps)      # V_j gradW_ij = V_j fw x_ij
        accb = qd.Vector([0.0, 0.0, 0.0])
        if nu_b > 0.0:
            for k in range(offb[i][0], offb[i][1]):
                b = nbrb[k]
                d = xi - xb[b]
                ab = laplacian_term(rho0 * vol[b] / rho[i] * fwb[k], vi - vb[b], d, eps)
                accb += ab
                if couple != 0:
                    body = dyn[b]
                    if body >= 0:
                        add_body_load(loads, body, (-share * m[i] * c * nu_b) * ab, xb[b], center[body])
        a[i] += c * (nu * acc + nu_b * accb)


@qd.kernel
def _kernel_start(n: qd.i32, v: qd.template(), w: qd.template(), a: qd.template()):
    for i in range(n):
        w[i] = v[i]
        a[i] = qd.Vector([0.0, 0.0, 0.0])


@qd.kernel
def _kernel_substep(n: qd.i32, w: qd.template(), a: qd.template(), dt: qd.f32):
    for i in range(n):
        w[i] += dt * a[i]
        a[i] = qd.Vector([0.0, 0.0, 0.0])


@qd.kernel
def _kernel_net(n: qd.i32, w: qd.template(), v: qd.template(), inv_dt: qd.f32, a: qd.template()):
    for i in range(n):
        a[i] += (w[i] - v[i]) * inv_dt


class StandardViscosity(Stage):
    name = "viscosity"
    writes = "acceleration"

    def __init__(self, nu: float, nu_boundary: float):
        self.nu = float(nu)
        self.nu_b = float(nu_boundary)

    def declare(self, fluid):
        fluid.add_field(FieldSpec("v_viscous", dim=3, owner="viscosity", doc="velocities of the viscous sub-steps"))
        fluid.add_field(FieldSpec("a_viscous", dim=3, owner="viscosity", doc="acceleration of one viscous sub-step"))

    def apply(self, sim):
        f = sim.fluid
        dt = sim.timestep.upper_bound(sim)
        m = substeps(self.nu + self.nu_b, dt, sim.r)
        if m == 1:
            self._accelerate(sim, f["v"], f["a"], 1.0)
            return
        w, a = f["v_viscous"], f["a_viscous"]
        _kernel_start(f.n, f["v"], w, a)
        for _ in range(m):
            self._accelerate(sim, w, a, 1.0 / m)
            _kernel_substep(f.n, w, a, dt / m)
        _kernel_net(f.n, w, f["v"], 1.0 / dt, f["a"])

    def _accelerate(self, sim, v, a, share):
        f, b, nb = sim.fluid, sim.boundary.set, sim.neighbors
        _kernel_viscosity(f.n, f["x"], v, f["V"], f["m"], f["rho"], nb.ff.nbr, nb.ff.span, nb.ff.fw, b["x"], b["v"],
                          b["volume"], nb.fb.nbr, nb.fb.span, nb.fb.fw, sim.h, sim.rho0, self.nu, self.nu_b,
                          *sim.bodies.reaction_args(), share, a)
