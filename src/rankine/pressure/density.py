"""The SPH terms every pressure solver shares, with Akinci boundary contributions [AIA+12]:

* (the density summation rho_i = sum_j m_j W_ij (self term included) + sum_b rho0 V_b W_ib [AIA+12 eq. 6]
  and the particle volume V_i = m_i / rho_i are summed by the neighbour lists' walks as they build,
  neighbors/grid.py);
* the density's rate of change  D rho_i/Dt = sum_j m_j (v_i - v_j).gradW_ij + sum_b rho0 V_b (v_i - v_b).gradW_ib;
The gradient passes form gradW from the factors the neighbour lists stored at this step's positions.
* the symmetric pressure acceleration on kappa = p / rho^2,
  a_i = -sum_j m_j (kappa_i + kappa_j) gradW_ij - sum_b rho0 V_b kappa_i gradW_ib
  (boundary samples mirror kappa_i, counted once [AIA+12]), applied as v_i += dt a_i.
"""
from __future__ import annotations

import quadrants as qd

from ..neighbors.grid import PairFactor, PairIndex


@qd.func
def velocity_divergence(i, x, v, m, nbr: qd.template(), off, fw: qd.template(), xb, vb, vol, nbrb: qd.template(), offb,
                        fwb: qd.template(), rho0: qd.f32):
    """D rho_i / Dt = sum_j m_j (v_i - v_j) . gradW_ij + sum_b rho0 V_b (v_i - v_b) . gradW_ib
    (fw, fwb: the lists' stored gradient factors)"""
    xi = x[i]
    vi = v[i]
    s = 0.0
    # the scalar factors are multiplied first: gradW_ij = fw x_ij costs no vector product here
    for k in range(off[i][0], off[i][1]):
        j = nbr[k]
        s += m[j] * fw[k] * (vi - v[j]).dot(xi - x[j])
    for k in range(offb[i][0], offb[i][1]):
        b = nbrb[k]
        s += rho0 * vol[b] * fwb[k] * (vi - vb[b]).dot(xi - xb[b])
    return s


@qd.kernel
def _kernel_pressure_velocity(n: qd.i32, x: qd.template(), v: qd.template(), m: qd.template(), nbr: PairIndex,
                              off: qd.template(), fw: PairFactor, xb: qd.template(), vol: qd.template(),
                              nbrb: PairIndex, offb: qd.template(), fwb: PairFactor, rho0: qd.f32, dt: qd.f32,
                              kappa: qd.template(), total: qd.template(), accumulate: qd.i32):
    # v_i -= dt (sum_j m_j (k_i + k_j) gradW_ij + sum_b rho0 V_b k_i gradW_ib)   ([BK17] eqs. 10-11);
    # with accumulate, also total_i += k_i (DFSPH's sum over the step, in the same pass)
    for i in range(n):
        xi = x[i]
        ki = kappa[i]
        if accumulate:
            total[i] += ki
        acc = qd.Vector([0.0, 0.0, 0.0])
        for k in range(off[i][0], off[i][1]):
            j = nbr[k]
            acc += (m[j] * (ki + kappa[j]) * fw[k]) * (xi - x[j])
        for k in range(offb[i][0], offb[i][1]):
            b = nbrb[k]
            acc += (rho0 * vol[b] * ki * fwb[k]) * (xi - xb[b])
        v[i] -= dt * acc


def apply_pressure(sim, kappa, total=None):
    """v += dt a_p(kappa) for the field ``kappa`` = p / rho^2 (in the fluid set); with ``total``, also
    total += kappa."""
    f, b, nb = sim.fluid, sim.boundary.set, sim.neighbors
    _kernel_pressure_velocity(f.n, f["x"], f["v"], f["m"], nb.ff.nbr, nb.ff.span, nb.ff.fw, b["x"], b["volume"],
                              nb.fb.nbr, nb.fb.span, nb.fb.fw, sim.rho0, sim.dt, kappa,
                              kappa if total is None else total, int(total is not None))
