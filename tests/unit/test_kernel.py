"""Cubic spline: normalisation, gradient antisymmetry, quadrants kernels against the numpy twins."""
import numpy as np
import quadrants as qd

from rankine.kernels.cubic_spline import grad_w, grad_w_np, w, w_np

H = 0.1


def test_normalisation_integrates_to_one():
    # radial integral 4 pi int_0^h W(r) r^2 dr with a fine midpoint rule
    r = (np.arange(200000) + 0.5) * H / 200000
    integral = 4 * np.pi * np.sum(w_np(r, H) * r ** 2) * (H / 200000)
    assert abs(integral - 1.0) < 1e-6


def test_lattice_sum_gives_rest_density():
    # on a cubic lattice of spacing 2r with h = 4r, sum_j (2r)^3 W_ij = 0.99997
    d = H / 2
    g = np.arange(-3, 4) * d
    P = np.stack(np.meshgrid(g, g, g, indexing="ij"), -1).reshape(-1, 3)
    s = d ** 3 * w_np(np.linalg.norm(P, axis=1), H).sum()
    assert abs(s - 0.99997) < 5e-5


def test_gradient_is_antisymmetric_and_matches_finite_differences():
    rng = np.random.default_rng(0)
    rij = rng.uniform(-H, H, size=(500, 3))
    g = grad_w_np(rij, H)
    np.testing.assert_allclose(grad_w_np(-rij, H), -g, atol=1e-12)
    eps = 1e-7
    for k in range(3):
        e = np.zeros(3); e[k] = eps
        fd = (w_np(np.linalg.norm(rij + e, axis=1), H) - w_np(np.linalg.norm(rij - e, axis=1), H)) / (2 * eps)
        inside = np.linalg.norm(rij, axis=1) < 0.99 * H
        np.testing.assert_allclose(g[inside, k], fd[inside], rtol=1e-4, atol=1e-3)


@qd.kernel
def _eval(n: qd.i32, r: qd.template(), out_w: qd.template(), out_g: qd.template(), h: qd.f32):
    for i in range(n):
        out_w[i] = w(r[i].norm(), h)
        out_g[i] = grad_w(r[i], r[i].norm(), h)


def test_quadrants_kernel_matches_numpy():
    rng = np.random.default_rng(1)
    rij = rng.uniform(-H, H, size=(256, 3)).astype(np.float32)
    rf = qd.Vector.field(3, qd.f32, 256); wf = qd.field(qd.f32, 256); gf = qd.Vector.field(3, qd.f32, 256)
    rf.from_numpy(rij)
    _eval(256, rf, wf, gf, H)
    np.testing.assert_allclose(wf.to_numpy(), w_np(np.linalg.norm(rij.astype(float), axis=1), H), rtol=2e-5, atol=1e-2)
    np.testing.assert_allclose(gf.to_numpy(), grad_w_np(rij.astype(float), H), rtol=2e-4, atol=1.0)
