"""SPH vorticity operators shared by the turbulence models (docs/turbulence.md).

All sums run over fluid neighbours of the same phase with 0 < r < h (the fluid-fluid list, with
the kernel gradient factors it stored at this step's positions); boundary particles take no part.
x_ij = x_i - x_j, gradW_ij = grad_i W(x_ij), V_j = m_j / rho_j.

* curl (paper eq. 1):            omega_i = sum_j V_j (v_i - v_j) x gradW_ij   (+2 Omega for v = Omega x x)
* dissipated vorticity (R1), from the ideal vorticity of the vorticity equation (paper eq. 2,
  explicit Euler, Lagrangian) and the actual one omega_act = curl(v):
      omega_ideal_i = w_i + dt ((grad v)_i w_i + nu lap(w)_i),   w = the stored omega_prev,
      (grad v)_i = sum_j V_j (v_j - v_i) (x) gradW_ij            (component (a, b) = d v_a / d x_b),
      lap(w)_i   = 2 (d + 2) sum_j V_j ((w_i - w_j) . x_ij) / (r^2 + 0.01 h^2) gradW_ij   (L1 form),
  or, for the "frozen" ablation, omega_ideal_i = w_i; then either
  delta_omega_i = omega_ideal_i - omega_act_i (signed; the Rankine refinement's default "lost" form
  is in rankine_wang2020.py).
The Rankine refinement (Wang et al. 2020) and the stream-function refinement (Liu et al. 2021) share
R1; they differ in how delta_omega is turned back into velocity.
"""
from __future__ import annotations

import quadrants as qd

from ..kernels.cubic_spline import LAPLACIAN_EPS, laplacian_term
from ..neighbors.grid import PairFactor, PairIndex
from ..particles.container import FieldSpec
from ..sim.stage import TurbulenceModel

DIM = 3
# Sums without a kernel weight (the Rankine and Biot-Savart sums) stop at r < (1 - CUTOFF_BAND) h.
# On a lattice of spacing h/2 the axis neighbours at 2 spacings sit at r = h exactly, and float32
# rounding includes some of them and not their mirror images, leaving a spurious 2e-3 m/s for a
# uniform delta_omega; the band makes the set symmetric. Kernel-weighted sums do
# not care (W and gradW vanish at h).
CUTOFF_BAND = 1.0e-4
# eq. 2 is an explicit Euler step of nu lap(omega), stable for nu dt <= 2 / |lambda_max| = 0.134 d^2
# (lambda_max = -14.9 / d^2 for the L1 Laplacian on the lattice of spacing d); the limit keeps half of it
DIFFUSION_LIMIT = 0.067


def stable_diffusion(spacing: float, dt: float) -> float:
    """The largest nu [m^2/s] of the explicit eq. 2 step that is stable with a margin of 2."""
    return DIFFUSION_LIMIT * spacing * spacing / dt


@qd.func
def curl(i, x, v, vol, nbr: qd.template(), off, fw: qd.template()):
    # vol: the particle volumes m / rho; fw: the list's stored gradient factors
    xi = x[i]
    vi = v[i]
    w = qd.Vector([0.0, 0.0, 0.0])
    for k in range(off[i][0], off[i][1]):
        j = nbr[k]
        w += (vol[j] * fw[k]) * (vi - v[j]).cross(xi - x[j])      # V_j gradW_ij = V_j fw x_ij
    return w


@qd.kernel
def _kernel_curl(n: qd.i32, x: qd.template(), v: qd.template(), vol: qd.template(), nbr: PairIndex,
                 off: qd.template(), fw: PairFactor, out: qd.template()):
    for i in range(n):
        out[i] = curl(i, x, v, vol, nbr, off, fw)


@qd.kernel
def _kernel_curl_fresh(n: qd.i32, x: qd.template(), v: qd.template(), vol: qd.template(), nbr: PairIndex,
                       off: qd.template(), fw: PairFactor, out: qd.template(), fresh: qd.template()):
    # omega_prev of a new particle (initial or emitted) is the curl of its velocity
    for i in range(n):
        if fresh[i] != 0:
            out[i] = curl(i, x, v, vol, nbr, off, fw)
            fresh[i] = 0


def compute_curl(sim, velocity: str, out: str):
    """out = SPH curl of the fluid field ``velocity`` (eq. 1)."""
    f, nb = sim.fluid, sim.neighbors
    _kernel_curl(f.n, f["x"], f[velocity], f["V"], nb.ff.nbr, nb.ff.span, nb.ff.fw, f[out])


@qd.kernel
def _kernel_dissipated(n: qd.i32, x: qd.template(), v: qd.template(), vol: qd.template(), nbr: PairIndex,
                       off: qd.template(), fw: PairFactor, h: qd.f32, dt: qd.f32, nu: qd.f32, eq2: qd.i32,
                       signed: qd.i32, w_prev: qd.template(), out: qd.template(), act_out: qd.template()):
    # signed: out = ideal - act (act_out unused); else out = ideal, act_out = act
    # fw: the list's stored gradient factors, gradW_ij = fw x_ij
    c = 2.0 * (DIM + 2.0)
    eps = LAPLACIAN_EPS * h * h
    for i in range(n):
        xi = x[i]
        vi = v[i]
        wi = w_prev[i]
        # G = sum_j V_j (v_i - v_j) (x) gradW_ij holds both velocity sums: the curl is its antisymmetric
        # part, act = (G_yz - G_zy, G_zx - G_xz, G_xy - G_yx), and (grad v)_i w_i = -G w_i
        G = qd.Matrix.zero(qd.f32, 3, 3)
        lap = qd.Vector([0.0, 0.0, 0.0])
        for k in range(off[i][0], off[i][1]):
            j = nbr[k]
            d = xi - x[j]
            vf = vol[j] * fw[k]          # V_j gradW_ij = vf x_ij
            G += ((vi - v[j]) * vf).outer_product(d)
            lap += laplacian_term(vf, wi - w_prev[j], d, eps)
        act = qd.Vector([G[1, 2] - G[2, 1], G[2, 0] - G[0, 2], G[0, 1] - G[1, 0]])
        stretch = -(G @ wi)
        ideal = wi
        if eq2:
            ideal = wi + dt * (stretch + nu * c * lap)
        if signed != 0:
            out[i] = ideal - act
        else:
            out[i] = ideal
            act_out[i] = act


def dissipated_vorticity(sim, dt: float, nu: float, eq2: bool, w_prev: str = "omega_prev", out: str = "delta_omega"):
    """R1, signed: out = omega_ideal - omega_act, from omega_ideal (eq. 2 on ``w_prev``) and omega_act = curl(v)."""
    f, nb = sim.fluid, sim.neighbors
    _kernel_dissipated(f.n, f["x"], f["v"], f["V"], nb.ff.nbr, nb.ff.span, nb.ff.fw, sim.h, dt, nu, int(eq2), 1,
                       f[w_prev], f[out], f[out])


def ideal_and_actual(sim, dt: float, nu: float, eq2: bool, ideal: str, act: str, w_prev: str = "omega_prev"):
    """R1's two parts: ideal = omega_ideal (eq. 2 on ``w_prev``), act = curl(v)."""
    f, nb = sim.fluid, sim.neighbors
    _kernel_dissipated(f.n, f["x"], f["v"], f["V"], nb.ff.nbr, nb.ff.span, nb.ff.fw, sim.h, dt, nu, int(eq2), 0,
                       f[w_prev], f[ideal], f[act])


@qd.kernel
def _kernel_add_velocity(n: qd.i32, v: qd.template(), m: qd.template(), du: qd.template(), scale: qd.f32) -> qd.f64:
    # v += scale du; returns the kinetic energy added, sum m (v . du' + |du'|^2 / 2) with du' = scale du
    e = qd.f64(0.0)
    for i in range(n):
        d = scale * du[i]
        e += qd.f64(m[i] * (v[i].dot(d) + 0.5 * d.dot(d)))
        v[i] += d
    return e


def add_velocity(sim, du: str, scale: float = 1.0) -> float:
    """v += scale * du for every (active) fluid particle; returns the kinetic energy this added [J]."""
    f = sim.fluid
    return float(_kernel_add_velocity(f.n, f["v"], f["m"], f[du], scale))


@qd.func
def work_terms(m: qd.f32, v, a):
    """One particle's (m v . a, m |a|^2 / 2) in f64, summed by a force model's kernel (AccelerationWork)."""
    ad = qd.Vector([qd.f64(a[0]), qd.f64(a[1]), qd.f64(a[2])])
    vd = qd.Vector([qd.f64(v[0]), qd.f64(v[1]), qd.f64(v[2])])
    md = qd.f64(m)
    return qd.Vector([md * vd.dot(ad), 0.5 * md * ad.dot(ad)])


class AccelerationWork:
    """The energy an acceleration a_t adds when v* = v + dt a is formed: sum m (v . a dt + |a dt|^2 / 2).
    The step size is chosen after the non-pressure stages, so a force model's kernel returns the two
    sums of ``work_terms`` at its stage and the energy is evaluated once dt is known."""

    def __init__(self):
        self.p = self.q = 0.0

    def record(self, sums):
        self.p, self.q = float(sums[0]), float(sums[1])

    def energy(self, dt: float) -> float:
        return self.p * dt + self.q * dt * dt


@qd.kernel
def _kernel_enstrophy(n: qd.i32, m: qd.template(), w: qd.template()) -> qd.f64:
    e = qd.f64(0.0)
    for i in range(n):
        e += qd.f64(m[i] * w[i].dot(w[i]))
    return e


def enstrophy(sim, w: str) -> float:
    """sum_i m_i |omega_i|^2 [kg/s^2] of the fluid field ``w``."""
    f = sim.fluid
    return float(_kernel_enstrophy(f.n, f["m"], f[w])) if f.n else 0.0


class VorticityRestoring(TurbulenceModel):
    """The loop the Rankine refinement and the Liu 2021 refinement share, as a velocity-writing stage:
    a particle's omega_prev starts as the curl of its velocity at its first step (the initial fluid at
    step 0, emitted particles at theirs: the flag ``vorticity_fresh`` is 1 until then); each step R1 gives
    delta_omega, the subclass's ``refine(sim, dt)`` turns it into delta_u and adds it to v (returning the kinetic
    energy added), and R5 stores the curl of the refined velocity in omega_prev.
    nu of eq. 2 is ``nu_ideal``, limited by ``ideal_nu(dt)`` to the explicit step's stable value unless
    ``limit_diffusion`` is false. Subclasses set ``name`` and may override ``declare``."""

    writes = "velocity"
    vorticity_field = "omega_prev"
    eq2 = True

    def __init__(self, nu_ideal: float, spacing: float, limit_diffusion: bool):
        self.nu_ideal = float(nu_ideal)
        self.spacing = float(spacing)
        self.limit_diffusion = bool(limit_diffusion)
        self.added = 0.0
        self.stats: dict = {}

    def declare(self, fluid):
        fluid.add_field(FieldSpec("omega_prev", dim=3, persistent=True, export="vorticity", owner=self.name,
                                  unit="1/s", doc="curl of the refined velocity (R5), carried to the next step"))
        fluid.add_field(FieldSpec("vorticity_fresh", dtype="i32", persistent=True, owner=self.name, initial=1,
                                  doc="1 for a particle whose omega_prev is not set yet (initial or just emitted)"))
        fluid.add_field(FieldSpec("delta_omega", dim=3, export="delta_omega", owner=self.name, unit="1/s",
                                  doc="dissipated vorticity omega_ideal - omega_actual (R1)"))
        fluid.add_field(FieldSpec("delta_u", dim=3, export="delta_u", owner=self.name, unit="m/s",
                                  doc="refinement velocity"))



    def ideal_nu(self, dt: float) -> float:
        """nu [m^2/s] used in eq. 2: nu_ideal, limited unless limit_diffusion is false."""
        nu = self.nu_ideal
        return min(nu, stable_diffusion(self.spacing, dt)) if self.limit_diffusion else nu

    def start_fresh(self, sim):
        """omega_prev = curl of the current velocity for the particles flagged fresh."""
        f, nb = sim.fluid, sim.neighbors
        _kernel_curl_fresh(f.n, f["x"], f["v"], f["V"], nb.ff.nbr, nb.ff.span, nb.ff.fw, f["omega_prev"],
                           f["vorticity_fresh"])

    def initialise(self, sim):
        """omega_prev = curl of the current velocity for every particle (start the history now)."""
        sim.fluid["vorticity_fresh"].fill(1)
        self.start_fresh(sim)

    def dissipated(self, sim, dt: float):
        """R1 into the field delta_omega."""
        dissipated_vorticity(sim, dt, self.ideal_nu(dt), self.eq2)

    def refine(self, sim, dt: float) -> float:
        raise NotImplementedError

    def apply(self, sim):
        self.start_fresh(sim)
        dt = sim.dt                      # the step just simulated: the interval over which the loss happened
        self.dissipated(sim, dt)
        self.added = self.refine(sim, dt)
        compute_curl(sim, "v", "omega_prev")

    def energy(self, dt: float) -> float:
        return self.added
