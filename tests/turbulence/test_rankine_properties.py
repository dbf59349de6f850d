"""Properties P1-P10 of the refinement's operators on a 16^3 lattice (r = 0.025 m), against values
measured with independent float64 numpy sums on a 24^3 lattice (ours runs the float32 kernels of the
simulator): curl of a solid rotation (P1), the sign and size of the restoration (P2), linearity and
r_c^2 scaling (P3), momentum of one vortex (P4), a uniform delta_omega (P5), rest (P6), near-zero
divergence (P7), no stretching in planar flow and the Laplacian against the analytic one (P8, P9),
the stored vorticity (P10), and the worst-mode gain behind the core-radius limit.

One reference needs care: with scipy's query_pairs(h), which keeps pairs at r = h exactly (the 6
lattice neighbours at 2d along the axes, 31.0 neighbours on average instead of 26), the blob's gain
is +0.41; the simulator uses the strict 0 < r < h, and the same numpy check restricted to r < h gives
+0.352 for P2 (and a largest gain of 2.07 (r_c/d)^2 at sigma = 1.6 d instead of 2.24),
so P2 asserts 0.352; P5's surface value 1.73e-2 is the same either way. Likewise P7: the divergence
of delta_u is 0.35 % of |delta_u|/d with the r = h shell and 2.36 % without it (the same check,
strict), still far below |delta_u|/d; P7 asserts < 3 %."""
import numpy as np
import pytest

from rankine.turbulence.rankine_wang2020 import core_radius
from rankine.turbulence.vorticity import compute_curl

from .lattice import D, N, R, Pairs, centre_index, interior, lattice_sim

NU, DT, BETA = 0.05, 0.005, 0.6


@pytest.fixture(scope="module")
def lat():
    sim = lattice_sim("rankine", beta=BETA, kinematicViscosity=NU)
    return sim, sim.turbulence, Pairs(sim)


def _set(sim, name, arr):
    sim.fluid.set_numpy(name, np.asarray(arr, np.float32))


def _blob(x, sigma=2 * D):
    c = x[centre_index(x)]
    dw = np.zeros_like(x)
    dw[:, 2] = np.exp(-np.sum((x - c) ** 2, 1) / sigma ** 2)
    return dw


def _induced(sim, model, dw, rc):
    _set(sim, "delta_omega", dw)
    model.induced_velocity(sim, rc, capped=False)          # the operator R3 itself, no energy ledger
    return sim.fluid.numpy("delta_u").astype(np.float64)


def test_p1_curl_of_solid_rotation_is_twice_omega(lat):
    sim, _, pr = lat
    v = np.cross([0.0, 0.0, 1.0], pr.x)
    _set(sim, "v", v)
    compute_curl(sim, "v", "omega_prev")
    w = sim.fluid.numpy("omega_prev")[interior(pr.x)]
    assert w[:, 2].mean() == pytest.approx(2.04, abs=0.02)          # float64 numpy on 24^3: 2.04 Omega_z (2 %)
    assert np.abs(w[:, :2]).max() < 1e-4


def test_p2_refinement_raises_vorticity_along_delta_omega(lat):
    sim, model, pr = lat
    rc = core_radius(BETA, NU, DT)
    du = _induced(sim, model, _blob(pr.x), rc)
    gain = pr.curl(du)[centre_index(pr.x), 2]
    assert gain == pytest.approx(0.352, abs=0.01)       # strict r < h (see the module docstring)
    du_flipped = _induced(sim, model, -_blob(pr.x), rc)              # the literal minus sign of eq. 6
    assert pr.curl(du_flipped)[centre_index(pr.x), 2] == pytest.approx(-0.352, abs=0.01)


def test_p3_linear_in_delta_omega_and_quadratic_in_core_radius(lat):
    sim, model, pr = lat
    dw = _blob(pr.x)
    du1 = _induced(sim, model, dw, 1e-3)
    du2 = _induced(sim, model, dw, 2e-3)
    assert np.linalg.norm(du2) / np.linalg.norm(du1) == pytest.approx(4.0, rel=1e-4)
    du_double = _induced(sim, model, 2 * dw, 1e-3)
    assert np.abs(du_double - 2 * du1).max() <= 1e-6 * np.abs(du1).max()
    # beta = 0: r_c = 0, nothing is induced
    assert core_radius(0.0, NU, DT) == 0.0
    assert np.abs(_induced(sim, model, dw, 0.0)).max() == 0.0


def test_p4_one_vortex_conserves_momentum_inside_not_at_the_surface(lat):
    sim, model, pr = lat
    m = sim.fluid.numpy("m").astype(np.float64)
    rc = 0.02
    k_in = centre_index(pr.x)
    k_out = int(np.argmax(pr.x[:, 2] + 1e-6 * pr.x[:, 0] + 1e-7 * pr.x[:, 1]))
    results = {}
    for label, k in (("interior", k_in), ("surface", k_out)):
        dw = np.zeros_like(pr.x)
        dw[k] = [0.3, -0.2, 1.0]
        du = _induced(sim, model, dw, rc)
        P = (m[:, None] * du).sum(0)
        L = (m[:, None] * np.cross(pr.x - pr.x[k], du)).sum(0)
        results[label] = (P, L, dw[k])
    P, L, w = results["interior"]
    assert np.abs(P).max() < 1e-8                                    # exactly 0 (float32 round-off)
    assert np.linalg.norm(np.cross(L, w)) < 1e-3 * np.linalg.norm(L) * np.linalg.norm(w)   # L parallel to dw
    assert L.dot(w) > 0
    P, _, _ = results["surface"]
    # float64 numpy: about 1e-3 kg m/s with m = 0.1 kg; ours m = 0.125 kg
    assert 5e-4 < np.linalg.norm(P) < 5e-3


def test_p5_uniform_delta_omega_moves_only_the_surface(lat):
    sim, model, pr = lat
    m = sim.fluid.numpy("m").astype(np.float64)
    du = _induced(sim, model, np.tile([0.0, 0.0, 1.0], (pr.n, 1)), 0.02)
    inner = interior(pr.x)
    assert np.abs(du[inner]).max() < 1e-6                             # 1e-17 in float64 with a strict r < h
    assert np.abs(du[~inner]).max() == pytest.approx(1.7e-2, rel=0.1)
    assert np.abs((m[:, None] * du).sum(0)).max() < 1e-6


def test_p6_rest_and_rigid_motion_give_no_refinement(lat):
    sim, model, pr = lat
    _set(sim, "v", np.zeros_like(pr.x))
    model.initialise(sim)
    model.apply(sim)
    assert np.abs(sim.fluid.numpy("delta_u")).max() == 0.0 and np.abs(sim.velocities()).max() == 0.0
    _set(sim, "v", np.tile([0.3, -0.1, 0.2], (pr.n, 1)))             # translation: curl 0
    compute_curl(sim, "v", "omega_prev")
    assert np.abs(sim.fluid.numpy("omega_prev")).max() < 1e-4
    _set(sim, "v", np.cross([0.0, 0.0, 1.0], pr.x))                  # rigid rotation, omega_prev = curl v
    model.initialise(sim)
    model.dissipated(sim, DT)
    dw = sim.fluid.numpy("delta_omega")[interior(pr.x)]
    assert np.abs(dw).max() < 1e-4 * 2.0


def test_p7_induced_velocity_is_nearly_divergence_free(lat):
    sim, model, pr = lat
    du = _induced(sim, model, _blob(pr.x), core_radius(BETA, NU, DT))
    inner = interior(pr.x)
    ratio = np.abs(pr.div(du)[inner]).max() / (np.abs(du).max() / D)
    assert ratio < 0.03                         # 2.36 % with the strict r < h (module docstring)


def _lamb_oseen(x, gamma=1.0, sigma=0.15):
    rr = np.sqrt(x[:, 0] ** 2 + x[:, 1] ** 2) + 1e-12
    vt = gamma / (2 * np.pi * rr) * (1 - np.exp(-rr ** 2 / sigma ** 2))
    v = np.stack([-vt * x[:, 1] / rr, vt * x[:, 0] / rr, np.zeros_like(rr)], 1)
    wz = gamma / (np.pi * sigma ** 2) * np.exp(-rr ** 2 / sigma ** 2)
    return v, wz


def test_p8_p9_planar_tube_no_stretching_and_laplacian_matches(lat):
    """On a z-invariant Lamb-Oseen tube the stretching term vanishes (P8) and the L1 Laplacian matches
    the analytic one within about 35 % (P9). R1 with omega_prev = the analytic vorticity and v = the
    analytic velocity gives delta_omega = w + dt (G w + nu lap w) - curl v; two runs (nu = 0 and
    nu > 0) separate the terms."""
    sim, model, pr = lat
    sigma = 0.15
    v, wz = _lamb_oseen(pr.x, sigma=sigma)
    w = np.zeros_like(pr.x)
    w[:, 2] = wz
    _set(sim, "v", v)
    _set(sim, "omega_prev", w)
    inner = interior(pr.x)
    curl = pr.curl(v)
    dt = 0.01
    model.limit_diffusion = False          # the operator itself, not the stability limit
    model.signed = True                    # delta_omega = ideal - actual, linear in the terms
    model.nu_ideal = 0.0
    model.dissipated(sim, dt)
    stretch = (sim.fluid.numpy("delta_omega") - w + curl) / dt
    assert np.abs(stretch[inner]).max() < 1e-3 * (wz ** 2).max()        # 4.6e-17 of |w|^2 in float64
    model.nu_ideal = 1.0
    model.dissipated(sim, dt)
    lap = (sim.fluid.numpy("delta_omega") - w + curl) / dt - stretch
    model.nu_ideal = 0.0
    model.signed = False
    model.limit_diffusion = True
    rr2 = pr.x[:, 0] ** 2 + pr.x[:, 1] ** 2
    lap_an = wz * (4 / sigma ** 2) * (rr2 / sigma ** 2 - 1)
    err = np.abs(lap[inner, 2] - lap_an[inner]).max() / np.abs(lap_an).max()
    assert err < 0.40                                                   # 0.343 in float64 numpy (24^3)


def test_p10_stored_vorticity_is_curl_of_refined_velocity(lat):
    sim, model, pr = lat
    v, _ = _lamb_oseen(pr.x)
    _set(sim, "v", v)
    model.initialise(sim)
    _set(sim, "v", 0.9 * v)                                            # some vorticity "lost"
    sim.dt = DT
    model.apply(sim)
    after = sim.velocities().astype(np.float64)
    assert np.abs(sim.fluid.numpy("delta_u")).max() > 0
    np.testing.assert_allclose(sim.fluid.numpy("omega_prev"), pr.curl(after), atol=2e-4)
    for dt in (1e-3, 1e-6):                                            # R again on the unchanged v, dt -> 0
        model.dissipated(sim, dt)
        scale = np.abs(sim.fluid.numpy("omega_prev")).max()
        assert np.abs(sim.fluid.numpy("delta_omega")).max() < 2e-2 * scale * dt / 1e-3 + 1e-5 * scale


def test_gain_bound_is_the_worst_lattice_mode(lat):
    """The core-radius limit rests on the largest fraction G of a delta_omega mode that R3 puts back
    into the SPH curl. Over solenoidal plane waves delta_omega = e cos(k . x), e perpendicular to k, the
    largest G / (r_c/d)^2 on the lattice is at wavelength 4d = 2h along an axis: 4.42, twice the 2.24 of a
    Gaussian blob that earlier versions used. GAIN_BOUND must be that value (the warning's numbers)."""
    from rankine.turbulence.rankine_wang2020 import GAIN_BOUND

    sim, model, pr = lat
    inner = interior(pr.x, margin=3.0)
    rc = 0.3 * D
    gains = {}
    for k_dir, e in (((1, 0, 0), (0, 0, 1)), ((1, 1, 0), (0, 0, 1)), ((1, 1, 1), (1, -1, 0))):
        kd = np.array(k_dir, float) / np.linalg.norm(k_dir)
        e = np.array(e, float) / np.linalg.norm(e)
        for wavelength in (8.0, 5.33, 4.5, 4.0, 3.5, 3.2, 2.67):
            phase = 2 * np.pi / (wavelength * D) * (pr.x @ kd)
            dw = np.cos(phase)[:, None] * e[None, :]
            c = pr.curl(_induced(sim, model, dw, rc))
            gains[(k_dir, wavelength)] = (c[inner] * dw[inner]).sum() / (dw[inner] ** 2).sum() / (rc / D) ** 2
    worst = max(gains, key=gains.get)
    assert worst == ((1, 0, 0), 4.0), gains
    assert gains[worst] == pytest.approx(GAIN_BOUND, rel=0.01)


def _fill(sim):
    """numpy (float64) h^2 sum_j (m_j / rho0) K_ij / SUPPORT_SUM over the fluid list, i included."""
    from rankine.turbulence.rankine_wang2020 import SUPPORT_SUM

    P, h = Pairs(sim), sim.h
    V0 = sim.fluid.numpy("m").astype(np.float64) / sim.rho0
    K = -np.einsum("pa,pa->p", P.g, P.xij) / np.einsum("pa,pa->p", P.xij, P.xij)
    return P, h * h * (V0 * 96.0 / (np.pi * h ** 5) + np.bincount(P.I, V0[P.J] * K, P.n)) / SUPPORT_SUM


def test_r1_average_is_whole_inside_and_tapers_where_the_support_is_cut(lat):
    """R1's kernel average: weight K_ij = -gradW_ij . x_ij / r^2 (the list's stored factor), K(0) =
    96 / (pi h^5) for i itself, scaled by the support's fill min(1, h^2 sum_j (m_j / rho0) K_ij /
    SUPPORT_SUM), the share of a whole support that fluid occupies; SUPPORT_SUM is that sum on the
    resting lattice. About 0.84 on a free face (the weight favours the nearest neighbours, most of
    which a face keeps), about 3/4 next to a wall, 0.3 for a lone particle; a uniform loss is given
    back in proportion."""
    from rankine.turbulence.rankine_wang2020 import _kernel_lost

    sim, model, _ = lat
    P, fill = _fill(sim)
    assert fill[interior(P.x)] == pytest.approx(1.0, rel=1e-3)
    face = np.sum(np.abs(P.x) > (N / 2 - 1) * D, axis=1) == 1          # on one free face, not an edge
    assert 0.75 < np.median(fill[face]) < 0.9
    f, nb = sim.fluid, sim.neighbors
    ideal = np.zeros((P.n, 3)); ideal[:, 2] = 1.0
    _set(sim, "omega_ideal", ideal)
    _set(sim, "omega_act", np.zeros((P.n, 3)))
    _kernel_lost(f.n, f["V"], f["m"], nb.ff.nbr, nb.ff.span, nb.ff.fw, sim.h, sim.rho0, f["omega_ideal"],
                 f["omega_act"], False, f["energy_lost"], f["delta_omega"], f["energy_cap"])
    dw = f.numpy("delta_omega")
    assert np.allclose(dw[:, :2], 0.0, atol=1e-6)
    assert np.allclose(dw[:, 2], np.minimum(fill, 1.0), rtol=2e-3)

    import rankine
    L = 0.4                     # a closed box of water, 8 particles a side
    box = rankine.build({"Configuration": {"particleRadius": R, "gravitation": [0, 0, 0]},
                         "RigidBodies": [{"shape": "box", "translation": [L / 2] * 3, "scale": [L] * 3,
                                          "isWall": True}],
                         "FluidBlocks": [{"start": [0, 0, 0], "end": [L] * 3}]})
    box.refresh_density()
    P, fill = _fill(box)
    near = np.sum((P.x < D) | (P.x > L - D), axis=1) == 1             # the layer on one wall, not an edge
    assert 0.65 < np.median(fill[near]) < 0.85
