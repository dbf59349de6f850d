"""The comparison models on the 16^3 lattice of lattice.py: vorticity confinement's sign
(docs/turbulence.md), the micropolar angular velocity relaxing to half the curl, the
stream-function refinement's gain, and the angular-momentum diagnostic."""
import numpy as np
import pytest

from rankine.diagnostics.energy import angular_momentum

from .lattice import D, Pairs, centre_index, interior, lattice_sim


def _lamb_oseen(x, gamma=1.0, sigma=0.15):
    rr = np.sqrt(x[:, 0] ** 2 + x[:, 1] ** 2) + 1e-12
    vt = gamma / (2 * np.pi * rr) * (1 - np.exp(-rr ** 2 / sigma ** 2))
    return np.stack([-vt * x[:, 1] / rr, vt * x[:, 0] / rr, np.zeros_like(rr)], 1)


@pytest.mark.parametrize("compat, expected", [(False, +6.666), (True, -6.666)])
def test_confinement_spins_vortex_up_and_splishsplash_sign_damps_it(compat, expected):
    """An independent numpy check: mean a . v/|v| on the ring r ~ 0.12 m of a Lamb-Oseen tube, epsilon = 1."""
    sim = lattice_sim("vorticity_confinement", vorticity=1.0, splishsplashSign=compat)
    x = sim.positions()
    v = _lamb_oseen(x)
    sim.fluid.set_numpy("v", v.astype(np.float32))
    sim.fluid["a"].fill(0.0)
    sim.turbulence.apply(sim)
    a = sim.fluid.numpy("a")                 # a was zeroed: it holds the model's acceleration
    ring = interior(x) & (np.abs(np.hypot(x[:, 0], x[:, 1]) - 0.12) < 0.03)
    along = np.mean(np.einsum("ia,ia->i", a[ring], v[ring]) / np.linalg.norm(v[ring], axis=1))
    assert along == pytest.approx(expected, rel=0.03)
    sim.dt = 0.005
    assert np.sign(sim.turbulence.energy(0.005)) == np.sign(expected)


def test_micropolar_angular_velocity_relaxes_to_half_the_curl():
    """Theta d omega/dt = nu_t (curl v - 2 omega): for a rigid rotation (curl 2.04 Omega on the
    lattice) omega tends to 1.02 Omega, and a uniform omega exerts no force (curl omega = 0)."""
    sim = lattice_sim("micropolar", vorticity=1.0, viscosityOmega=0.0, inertiaInverse=10.0)   # no smoothing
    x = sim.positions()
    sim.fluid.set_numpy("v", np.cross([0.0, 0.0, 1.0], x).astype(np.float32))
    sim.dt = 0.01                         # relaxation rate 2 nu_t / Theta = 20 /s: 0.8 per application
    for _ in range(60):
        sim.fluid["a"].fill(0.0)
        sim.turbulence.apply(sim)
    inner = interior(x, margin=2.5)       # full neighbourhoods: uniform curl, uniform omega
    w = sim.fluid.numpy("omega")[inner]
    assert w[:, 2].mean() == pytest.approx(1.02, abs=0.02)
    deep = interior(x, margin=4.5)        # neighbours with uniform omega: no force (scale nu_t Omega / d = 20)
    assert np.abs(sim.fluid.numpy("a")[deep]).max() < 1e-3   # a was zeroed before the last application


def test_stream_function_refinement_gain():
    """The Liu 2021 velocity from a delta_omega blob (sigma = 2d): curl at the centre +0.362 of delta_omega
    with coefficient 1 (0.388 with the r = h shell included; the same numpy check made strict
    gives 0.362; see test_rankine_properties)."""
    from rankine.turbulence.vorticity import compute_curl
    from rankine.turbulence.vorticity_refinement_liu2021 import _kernel_stream

    sim = lattice_sim("vorticity_refinement")
    pr = Pairs(sim)
    c = pr.x[centre_index(pr.x)]
    dw = np.zeros_like(pr.x)
    dw[:, 2] = np.exp(-np.sum((pr.x - c) ** 2, 1) / (2 * D) ** 2)
    f, nb = sim.fluid, sim.neighbors
    f.set_numpy("delta_omega", dw.astype(np.float32))
    _kernel_stream(f.n, f["x"], f["m"], f["rho"], nb.ff.nbr, nb.ff.span, sim.h, f["delta_omega"], f["psi"])
    compute_curl(sim, "psi", "delta_u")
    du = f.numpy("delta_u").astype(np.float64)
    assert pr.curl(du)[centre_index(pr.x), 2] == pytest.approx(0.362, abs=0.01)


def test_angular_momentum_about_centre_of_mass():
    sim = lattice_sim("none")
    x = sim.positions().astype(np.float64)
    m = sim.fluid.numpy("m").astype(np.float64)
    omega = np.array([0.0, 0.0, 2.0])
    shift = np.array([1.0, -0.5, 0.25])                 # a translation adds nothing about the centre of mass
    sim.fluid.set_numpy("v", (np.cross(omega, x) + shift).astype(np.float32))
    L = angular_momentum(sim)
    expected = 2.0 * np.sum(m * (x[:, 0] ** 2 + x[:, 1] ** 2))
    assert L[2] == pytest.approx(expected, rel=1e-5)
    assert abs(L[0]) < 1e-5 * expected and abs(L[1]) < 1e-5 * expected
