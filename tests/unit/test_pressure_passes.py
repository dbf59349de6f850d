"""The optimised pressure passes (CSR lists with stored kernel gradient factors) against plain numpy sums.

The lists store the factor f of every pair's gradW_ij = f x_ij when they are built, and the
DFSPH/IISPH passes form the gradients from it instead of recomputing the kernel. Here the passes'
results on a disturbed dam break (fluid against walls, irregular after some steps) are compared
with brute-force numpy sums over cKDTree pairs in float64: the pair sets, the stored gradients, the
DFSPH factor, D rho/Dt, the pressure acceleration and the viscosity.
"""
import numpy as np
import pytest
import quadrants as qd
from scipy.spatial import cKDTree

import rankine
from rankine.kernels.cubic_spline import grad_w_np, w, w_np
from rankine.neighbors.grid import PairIndex
from rankine.pressure.density import apply_pressure
from rankine.pressure.dfsph_bender2015 import _kernel_factor, _kernel_kappa
from rankine.forces.viscosity_standard import StandardViscosity


@pytest.fixture(scope="module")
def sim():
    s = rankine.build("dam_break", {"Configuration.particleRadius": 0.025})
    for _ in range(30):
        s.step()
    s.neighbors.update(s.fluid, s.boundary, s.rho0)      # lists (and densities) at the current positions
    return s


@qd.kernel
def _kernel_plain_density(n: qd.i32, x: qd.template(), m: qd.template(), nbr: PairIndex, off: qd.template(),
                          xb: qd.template(), vol: qd.template(), nbrb: PairIndex, offb: qd.template(),
                          h: qd.f32, rho0: qd.f32, rho: qd.template(), vol_f: qd.template()):
    # the plain density pass over the finished lists [AIA+12 eq. 6], the reference for the walks' sums
    for i in range(n):
        xi = x[i]
        s = m[i] * w(0.0, h)
        for k in range(off[i][0], off[i][1]):
            j = nbr[k]
            s += m[j] * w((xi - x[j]).norm(), h)
        for k in range(offb[i][0], offb[i][1]):
            b = nbrb[k]
            s += rho0 * vol[b] * w((xi - xb[b]).norm(), h)
        rho[i] = s
        vol_f[i] = m[i] / s


def test_density_summed_in_the_walks_equals_the_plain_pass(sim):
    """The lists' walks sum rho and V as they build; the plain pass over the finished lists must give the
    same bits (same terms, same order), and both must match brute force."""
    rho, vol = sim.fluid.numpy("rho").copy(), sim.fluid.numpy("V").copy()
    f, b, nb = sim.fluid, sim.boundary.set, sim.neighbors
    _kernel_plain_density(f.n, f["x"], f["m"], nb.ff.nbr, nb.ff.span, b["x"], b["volume"], nb.fb.nbr, nb.fb.span,
                          sim.h, sim.rho0, f["rho"], f["V"])
    np.testing.assert_array_equal(sim.fluid.numpy("rho"), rho)
    np.testing.assert_array_equal(sim.fluid.numpy("V"), vol)
    n, h = sim.fluid.n, sim.h
    x = sim.fluid.numpy("x").astype(np.float64)
    xb = sim.boundary.set.numpy("x").astype(np.float64)
    m = sim.fluid.numpy("m").astype(np.float64)
    ref = m * w_np(0.0, h)
    i, j = _pairs(x, x, h, True)
    ref += _sum(i, m[j] * w_np(np.linalg.norm(x[i] - x[j], axis=1), h), n)
    i, b = _pairs(x, xb, h, False)
    ref += _sum(i, sim.rho0 * sim.boundary.set.numpy("volume")[b] * w_np(np.linalg.norm(x[i] - xb[b], axis=1), h), n)
    np.testing.assert_allclose(rho, ref, rtol=1e-5)
    assert (rho < 0.9 * sim.rho0).any() and (rho > 0.99 * sim.rho0).any()     # a free surface and a bulk


def _pairs(x, y, h, same):
    pairs = cKDTree(y).query_ball_point(x, h)
    i = np.repeat(np.arange(len(x)), [len(p) for p in pairs])
    j = np.concatenate([np.asarray(p, dtype=np.int64) for p in pairs])
    d = x[i] - y[j]
    keep = (np.einsum("ij,ij->i", d, d) < h * h) & ~((i == j) if same else np.zeros(len(i), bool))
    return i[keep], j[keep]


def _sum(i, vals, n):
    out = np.zeros((n,) + vals.shape[1:])
    np.add.at(out, i, vals)
    return out


def test_lists_and_stored_gradients_match_brute_force(sim):
    n, h = sim.fluid.n, sim.h
    x = sim.fluid.numpy("x").astype(np.float64)
    xb = sim.boundary.set.numpy("x").astype(np.float64)
    for lst, y, same in ((sim.neighbors.ff, x, True), (sim.neighbors.fb, xb, False)):
        i, j = lst.numpy_pairs(n)
        _, k = lst.numpy_slots(n)
        ri, rj = _pairs(x, y, h, same)
        got, ref = set(zip(i.tolist(), j.tolist())), set(zip(ri.tolist(), rj.tolist()))
        diff = got ^ ref
        assert all(abs(np.linalg.norm(x[a] - y[b]) - h) < 1e-5 for a, b in diff), f"{len(diff)} pairs differ"
        assert len(ref) > 10 * n if same else len(ref) > n
        g = lst.fw.to_numpy()[k, None] * (x[i] - y[j])
        np.testing.assert_allclose(g, grad_w_np(x[i] - y[j], h), rtol=1e-3, atol=1e-4 * np.abs(g).max())


def _reference(sim, kappa):
    """alpha, D rho/Dt and the pressure velocity change of kappa, summed in numpy over cKDTree pairs."""
    n, h, rho0, dt = sim.fluid.n, sim.h, sim.rho0, sim.dt
    x = sim.fluid.numpy("x").astype(np.float64)
    v = sim.fluid.numpy("v").astype(np.float64)
    m = sim.fluid.numpy("m").astype(np.float64)
    xb = sim.boundary.set.numpy("x").astype(np.float64)
    vb = sim.boundary.set.numpy("v").astype(np.float64)
    vol = sim.boundary.set.numpy("volume").astype(np.float64)
    i, j = _pairs(x, x, h, True)
    ib, b = _pairs(x, xb, h, False)
    gj = m[j, None] * grad_w_np(x[i] - x[j], h)
    gb = rho0 * vol[b, None] * grad_w_np(x[ib] - xb[b], h)
    g = _sum(i, gj, n) + _sum(ib, gb, n)
    den = np.einsum("ij,ij->i", g, g) + _sum(i, np.einsum("ij,ij->i", gj, gj), n)
    alpha = np.where(den > 1e-12, 1.0 / np.maximum(den, 1e-30), 0.0)
    div = _sum(i, np.einsum("ij,ij->i", v[i] - v[j], gj), n) + _sum(ib, np.einsum("ij,ij->i", v[ib] - vb[b], gb), n)
    acc = _sum(i, (kappa[i] + kappa[j])[:, None] * gj, n) + _sum(ib, kappa[ib, None] * gb, n)
    return alpha, div, -dt * acc


def test_dfsph_passes_match_numpy_sums(sim):
    f, b, nb = sim.fluid, sim.boundary.set, sim.neighbors
    n, dt = f.n, sim.dt
    rng = np.random.default_rng(5)
    kappa = rng.uniform(0, 2e-3, n)
    alpha_ref, div_ref, dv_ref = _reference(sim, kappa)

    _kernel_factor(n, f["x"], f["m"], nb.ff.nbr, nb.ff.span, nb.ff.fw, b["x"], b["volume"], nb.fb.nbr, nb.fb.span,
                   nb.fb.fw, sim.rho0, f["alpha"])
    alpha = f.numpy("alpha")
    np.testing.assert_allclose(alpha, alpha_ref, rtol=2e-3)

    # the divergence mode's kappa is dt max(D rho/Dt, 0) alpha / dt^2: D rho/Dt read back from it
    _kernel_kappa(n, f["x"], f["v"], f["m"], nb.ff.nbr, nb.ff.span, nb.ff.fw, b["x"], b["v"], b["volume"], nb.fb.nbr,
                  nb.fb.span, nb.fb.fw, sim.rho0, dt, f["rho"], f["alpha"], f["kappa"], 1, 0)
    got = f.numpy("kappa") * dt / np.maximum(alpha, 1e-30)
    ref = np.maximum(div_ref, 0.0)
    scale = np.abs(div_ref).max()
    assert scale > 0
    np.testing.assert_allclose(got, ref, atol=2e-3 * scale)

    v0 = f.numpy("v").copy()
    f.set_numpy("kappa", kappa.astype(np.float32))
    apply_pressure(sim, f["kappa"])
    dv = f.numpy("v") - v0
    f.set_numpy("v", v0)
    np.testing.assert_allclose(dv, dv_ref, atol=2e-3 * np.abs(dv_ref).max())


def test_viscosity_matches_numpy_sum(sim):
    """[Mon05] a_i = 10 nu sum_j V_j (v_ij . x_ij) / (r^2 + 0.01 h^2) gradW_ij + the boundary term."""
    f, n, h, rho0 = sim.fluid, sim.fluid.n, sim.h, sim.rho0
    nu, nu_b = 0.01, 0.02
    x = f.numpy("x").astype(np.float64)
    v = f.numpy("v").astype(np.float64)
    m = f.numpy("m").astype(np.float64)
    rho = f.numpy("rho").astype(np.float64)
    xb = sim.boundary.set.numpy("x").astype(np.float64)
    vb = sim.boundary.set.numpy("v").astype(np.float64)
    vol = sim.boundary.set.numpy("volume").astype(np.float64)
    i, j = _pairs(x, x, h, True)
    ib, b = _pairs(x, xb, h, False)
    xij, xib = x[i] - x[j], x[ib] - xb[b]
    tf = (m[j] / rho[j]) * np.einsum("ij,ij->i", v[i] - v[j], xij) / (np.einsum("ij,ij->i", xij, xij) + 0.01 * h * h)
    tb = (rho0 * vol[b] / rho[ib]) * np.einsum("ij,ij->i", v[ib] - vb[b], xib) / (
        np.einsum("ij,ij->i", xib, xib) + 0.01 * h * h)
    ref = 10.0 * (nu * _sum(i, tf[:, None] * grad_w_np(xij, h), n) + nu_b * _sum(ib, tb[:, None] * grad_w_np(xib, h),
                                                                                 n))
    f["a"].fill(0.0)
    StandardViscosity(nu, nu_b).apply(sim)
    got = f.numpy("a")
    assert np.abs(ref).max() > 0
    np.testing.assert_allclose(got, ref, atol=2e-3 * np.abs(ref).max())
