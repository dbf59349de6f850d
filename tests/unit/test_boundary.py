"""Akinci boundaries: the flat-wall numbers behind WALL_OFFSET_RADII, and a block at rest in a tank
starting at rest density with boundary particles."""
import numpy as np
import pytest

import rankine
from rankine.geometry.mesh import offset_surface
from rankine.geometry.sampling import sample_surface
from rankine.geometry.triangles import box
from rankine.kernels.cubic_spline import w_np
from rankine.scene.build import WALL_OFFSET_RADII, WALL_SPACING_RADII


@pytest.mark.parametrize("spacing", [1.0, WALL_SPACING_RADII])
def test_flat_akinci_wall_replaces_one_missing_lattice_layer_at_2_2_r(spacing):
    """At the samples' spacing r (obstacles) and 1.5 r (walls, as SPlisHSPlasH samples them), above a
    sample and above the middle of a lattice cell."""
    r = 1.0; h = 4 * r; d = 2 * r; s = spacing * r
    g = np.arange(-16, 17)
    def plane(a, z):
        X, Y = np.meshgrid(g * a, g * a)
        return np.stack([X.ravel(), Y.ravel(), np.full(X.size, -z)], 1)
    V = 1.0 / w_np(np.linalg.norm(plane(s, 0), axis=1), h).sum()       # [AIA+12] eq. 4
    missing_layer = 1000 * d ** 3 * w_np(np.linalg.norm(plane(d, d), axis=1), h).sum()
    for shift in (0.0, 0.5):
        samples = plane(s, (1 + WALL_OFFSET_RADII) * r) + [shift * s, shift * s, 0.0]
        boundary = 1000 * V * w_np(np.linalg.norm(samples, axis=1), h).sum()
        assert abs(boundary - missing_layer) / 1000 < 0.002


def test_box_offset_and_sampling_cover_faces_edges_and_corners():
    v, f = box([0, 0, 0], [1, 0.5, 0.5])
    vo = offset_surface(v, f, 0.1)
    np.testing.assert_allclose(vo.min(0), [-0.1] * 3, atol=1e-12)
    np.testing.assert_allclose(vo.max(0), [1.1, 0.6, 0.6], atol=1e-12)
    p = sample_surface(v, f, 0.05)
    assert len(p) == 21 * 11 * 11 - 19 * 9 * 9      # every surface node of the 0.05 lattice, once
    for corner in v:
        assert np.min(np.linalg.norm(p - corner, axis=1)) < 1e-9


@pytest.mark.parametrize("solver", ["dfsph", "iisph"])
def test_block_at_rest_in_tank_starts_and_stays_at_rest_density(solver):
    """The initial state (solver-independent) and 0.2 s later for each incompressible solver. WCSPH is
    compressed by design (1.3 % at the bottom of this tank, plus ringing from the uncompressed start);
    its density is checked against the Tait profile in tests/physics/test_hydrostatic.py instead."""
    sim = rankine.build("hydrostatic_tank", {"Configuration.particleRadius": 0.0125,
                                             "Configuration.simulationMethod": solver})
    sim.refresh_density()
    for when in ("start", "after 0.2 s"):
        rho = sim.densities() / sim.rho0
        y = sim.positions()[:, 1]
        deep = y < y.max() - sim.h          # particles whose kernel does not reach the free surface
        assert abs(rho.mean() - 1) < 0.01, when
        assert np.abs(rho[deep] - 1).max() < 0.01, when
        while sim.t < 0.2:
            sim.step()
