"""Neighbour lists (and the density sums their walks make) against a brute-force (cKDTree) reference, and
sorting that permutes every field."""
import numpy as np
import quadrants as qd
from scipy.spatial import cKDTree

from rankine.kernels.cubic_spline import w_np
from rankine.neighbors.grid import NeighborList, UniformGrid
from rankine.particles.container import FieldSpec, ParticleSet


def _pairs_reference(x, y, h, same):
    t = cKDTree(y.astype(np.float64))
    out = set()
    for i, p in enumerate(x.astype(np.float64)):
        for j in t.query_ball_point(p, h * (1 - 1e-6)):
            if not (same and j == i) and np.sum((p - y[j]) ** 2) < h * h:
                out.add((i, j))
    return out


def _field(a):
    f = qd.Vector.field(3, qd.f32, len(a))
    f.from_numpy(a.astype(np.float32))
    return f


def _density(n, mass=1.0):
    """(m, weight, scale, rho, V) for a build: unit masses (and weights) unless given."""
    m = qd.field(qd.f32, n)
    m.fill(mass)
    rho, vol = qd.field(qd.f32, n), qd.field(qd.f32, n)
    return m, m, 1.0, rho, vol


def _density_reference(x, ys, h, mass, weights):
    rho = np.full(len(x), mass * w_np(0.0, h))
    for y, wy, same in zip(ys, weights, (True, False)):
        for i, j in _pairs_reference(x, y, h, same):
            rho[i] += wy * w_np(np.linalg.norm(x[i].astype(np.float64) - y[j]), h)
    return rho


def test_fluid_fluid_and_fluid_boundary_lists_match_brute_force():
    rng = np.random.default_rng(3)
    h = 0.1
    x = rng.uniform(0, 1, size=(3000, 3)).astype(np.float32)
    y = rng.uniform(-0.2, 1.2, size=(2000, 3)).astype(np.float32)   # some outside the grid box
    xf, yf = _field(x), _field(y)
    gx = UniformGrid([0, 0, 0], [1, 1, 1], h, len(x)); gx.build(len(x), xf)
    gy = UniformGrid([0, 0, 0], [1, 1, 1], h, len(y)); gy.build(len(y), yf)
    ff = NeighborList(len(x))               # starts with room for 16 pairs: must grow itself
    m, _, _, rho, vol = dens = _density(len(x), mass=2.0)
    ff.build(len(x), xf, gx, True, dens)
    fb = NeighborList(len(x), slack=None)
    wb = qd.field(qd.f32, len(y)); wb.fill(0.5)
    fb.build(len(x), xf, gy, False, (m, wb, 3.0, rho, vol))
    # rho = 2 W(0) + sum_j 2 W_ij + sum_b 3 * 0.5 W_ib, V = 2 / rho
    ref = _density_reference(x, (x, y), h, 2.0, (2.0, 1.5))
    np.testing.assert_allclose(rho.to_numpy(), ref, rtol=2e-5)
    np.testing.assert_allclose(vol.to_numpy(), 2.0 / ref, rtol=2e-5)
    try:
        NeighborList(len(x)).build(len(x), xf, gy, False, (m, wb, 3.0, rho, vol))
        raise AssertionError("a second list with slack must be refused: its re-walks would add twice")
    except ValueError as e:
        assert "slack None" in str(e)
    for lst, other, same in ((ff, x, True), (fb, y, False)):
        i, j = lst.numpy_pairs(len(x))
        got = set(zip(i.tolist(), j.tolist()))
        ref = _pairs_reference(x, other, h, same)
        d = np.linalg.norm(x[[a for a, _ in got ^ ref]] - other[[b for _, b in got ^ ref]], axis=1) if got ^ ref else []
        assert all(abs(v - h) < 1e-5 for v in d), f"{len(got ^ ref)} pairs differ away from r = h"
    span = ff.span.to_numpy()[: len(x)]
    assert ff.max_count == (span[:, 1] - span[:, 0]).max()
    # a second build reuses the rooms of the first (count + slack): same pairs in the same order
    before = ff.numpy_pairs(len(x))
    refills = ff.refills
    ff.build(len(x), xf, gx, True, dens)
    after = ff.numpy_pairs(len(x))
    assert ff.refills == refills and all(np.array_equal(a, b) for a, b in zip(before, after))
    # particles reordered (a re-sort): permuting the counts with them keeps every room fitting
    order = np.random.default_rng(4).permutation(len(x)).astype(np.int32)
    perm = qd.field(qd.i32, len(x)); perm.from_numpy(order)
    ff.permute(len(x), perm)
    xp = _field(x[order]); gp = UniformGrid([0, 0, 0], [1, 1, 1], h, len(x)); gp.build(len(x), xp)
    ff.build(len(x), xp, gp, True, dens)
    assert ff.refills == refills
    i, j = ff.numpy_pairs(len(x))
    assert set(zip(order[i].tolist(), order[j].tolist())) == set(zip(*[a.tolist() for a in before]))
    # squeezed to half the size, every count outgrows its room: the second walk places the runs again
    xq = (0.5 * x).astype(np.float32)
    gq = UniformGrid([0, 0, 0], [1, 1, 1], h, len(x)); gq.build(len(x), _field(xq))
    ff.build(len(x), _field(xq), gq, True, dens)
    assert ff.refills == refills + 1
    i, j = ff.numpy_pairs(len(x))
    got, ref = set(zip(i.tolist(), j.tolist())), _pairs_reference(xq, xq, h, True)
    assert len(ref) > 6 * len(before[0])
    assert all(abs(np.linalg.norm(xq[a] - xq[b]) - h) < 1e-5 for a, b in got ^ ref)
    # the sums of the refilled walk are whole (fluid-fluid part only: no boundary list here)
    np.testing.assert_allclose(rho.to_numpy(), _density_reference(xq, (xq,), h, 2.0, (2.0,)), rtol=2e-5)


def _runs(lst, n):
    span = lst.span.to_numpy()[:n]
    nbr, fw = lst.nbr.to_numpy(), lst.fw.to_numpy()
    return [(nbr[a:b], fw[a:b]) for a, b in span]


def test_particles_that_outgrow_their_rooms_are_walked_again_alone():
    # a few particles crowd together (a splash): only they are walked again, into the free end of the
    # pair storage, and every run then holds what a list built from scratch holds, in the same order
    rng = np.random.default_rng(5)
    h = 0.1
    x = rng.uniform(0, 1, size=(3000, 3)).astype(np.float32)
    grid = UniformGrid([0, 0, 0], [1, 1, 1], h, len(x))
    ff = NeighborList(len(x))
    dens = _density(len(x))
    for _ in range(2):                                   # the second build has rooms (count + slack)
        grid.build(len(x), _field(x))
        ff.build(len(x), _field(x), grid, True, dens)
    refills = ff.refills
    moved = x.copy()
    moved[:20] = 0.5 + rng.uniform(-0.01, 0.01, size=(20, 3))   # 20 particles into one small ball
    grid.build(len(x), _field(moved))
    ff.build(len(x), _field(moved), grid, True, dens)
    assert ff.refills == refills and ff.relocated >= 20          # no second full walk
    fresh = NeighborList(len(x))
    dens_fresh = _density(len(x))
    grid.build(len(x), _field(moved))
    fresh.build(len(x), _field(moved), grid, True, dens_fresh)
    for a, b in zip(_runs(ff, len(x)), _runs(fresh, len(x))):
        assert all(np.array_equal(u, v) for u, v in zip(a, b))
    # the movers' densities come whole from their second walk, bit for bit those of the fresh list
    np.testing.assert_array_equal(dens[3].to_numpy(), dens_fresh[3].to_numpy())
    assert dens[3].to_numpy()[:20].min() > 5 * dens[3].to_numpy()[20:].mean()
    span = ff.span.to_numpy()[: len(x)]
    assert span[:20, 0].min() >= ff.start.to_numpy()[len(x)]    # the movers' runs sit past every room


def test_permute_moves_every_persistent_field_together():
    ps = ParticleSet(10)
    ps.add_field(FieldSpec("x", dim=3, persistent=True))
    ps.add_field(FieldSpec("id", dtype="i32", persistent=True))
    ps.add_field(FieldSpec("tmp"))
    ps.resize(10)
    x = np.arange(30, dtype=np.float32).reshape(10, 3)
    ps.set_numpy("x", x); ps.set_numpy("id", np.arange(10))
    perm = qd.field(qd.i32, 10); order = np.array([3, 1, 4, 0, 9, 2, 6, 5, 8, 7], np.int32); perm.from_numpy(order)
    ps.permute(perm)
    np.testing.assert_array_equal(ps.numpy("id"), order)
    np.testing.assert_array_equal(ps.numpy("x"), x[order])
    ps.resize(25)                          # growth keeps persistent data
    np.testing.assert_array_equal(ps.numpy("id")[:10], order)
