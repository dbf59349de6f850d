"""A resting cubic lattice (r = 0.025 m, spacing d = 0.05 m, h = 0.1 m),
16^3 particles centred on the origin, no walls, no gravity, and numpy helpers for pair sums."""
import numpy as np

import rankine
from rankine.kernels.cubic_spline import grad_w_np

R = 0.025
D = 2 * R
N = 16


def lattice_sim(method="rankine", **params):
    block = {"rankine": "Wang et al. 2020", "vorticity_refinement": "Liu et al. 2021",
             "micropolar": "Bender et al. 2017", "vorticity_confinement": "Vorticity confinement"}.get(method)
    mat = {"id": "Fluid", "viscosityMethod": 0, "vorticityMethod": method}
    if block:
        mat[block] = params
    half = N * R
    scene = {"Configuration": {"particleRadius": R, "gravitation": [0, 0, 0], "cflMethod": 0,
                               "timeStepSize": 0.005, "boundaryHandlingMethod": 0},
             "Materials": [mat],
             "FluidBlocks": [{"start": [-half] * 3, "end": [half] * 3}]}
    sim = rankine.build(scene)
    sim.refresh_density()
    return sim


def interior(x, margin=2.5):
    return np.all(np.abs(x) < (N / 2 - margin) * D, axis=1)


def centre_index(x):
    return int(np.argmin(np.linalg.norm(x - D / 2, axis=1)))


class Pairs:
    """Directed fluid pairs i <- j (0 < r < h) of the simulation's own neighbour list."""

    def __init__(self, sim):
        self.x = sim.positions().astype(np.float64)
        self.n = len(self.x)
        self.I, self.J = sim.neighbors.ff.numpy_pairs(self.n)
        self.xij = self.x[self.I] - self.x[self.J]
        self.g = grad_w_np(self.xij, sim.h)
        rho = sim.densities().astype(np.float64)
        self.V = sim.fluid.numpy("m").astype(np.float64) / rho

    def sum_i(self, vals):
        return np.stack([np.bincount(self.I, vals[:, k], self.n) for k in range(vals.shape[1])], 1)

    def curl(self, v):
        return self.sum_i(self.V[self.J, None] * np.cross(v[self.I] - v[self.J], self.g))

    def div(self, v):
        return np.bincount(self.I, self.V[self.J] * np.einsum("pa,pa->p", v[self.J] - v[self.I], self.g), self.n)
