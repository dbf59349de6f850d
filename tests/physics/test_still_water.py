"""Water at rest stays at rest at the scene's own time step.

The tank is SPlisHSPlasH's kind of scene: 0.38 x 0.5 x 0.22 m of water, r = 0.01 m, a radius short
of the side walls of a 0.4 x 0.8 x 0.24 m box, standard viscosity 0.01 m^2/s, the CFL step capped at
5 ms, maxError 0.05 %. Two things used to keep it moving:
* the gap: a block face within 2 r of a wall is moved onto it (snapToWalls), so the water starts in
  contact and at rest density instead of falling and spreading into the gap;
* the explicit viscosity at nu dt lambda_max > 1 (here 1.78, as for nu = 0.01 m^2/s at r = 0.01 m and
  5 ms): it flipped the particle-scale modes every step instead of damping them; it is sub-stepped
  (forces/viscosity_standard.py). Before both, this tank kept an rms speed of 0.04 sqrt(g H) (DFSPH;
  IISPH 0.063 without the sub-steps). A smaller tank (r = 0.02 m, or half the depth) settles
  either way, which is why the test runs this one.
"""
import math

import numpy as np
import pytest

import rankine
from rankine.forces.viscosity_standard import LAMBDA_MAX, substeps
from rankine.kernels.cubic_spline import grad_w_np

R = 0.01
G = 9.81
NU = 0.01                 # m^2/s: nu dt lambda_max = 1.78 at 5 ms


def tank(solver: str, snap: bool = True) -> dict:
    return {"Configuration": {"particleRadius": R, "simulationMethod": solver, "cflMethod": 1,
                              "cflMaxTimeStepSize": 0.005, "maxError": 0.05, "maxIterations": 100},
            "Materials": [{"id": "Fluid", "viscosityMethod": "standard", "viscosity": NU}],
            "RigidBodies": [{"geometryFile": "../models/UnitBox.obj", "translation": [0, 0.4, 0],
                             "scale": [0.4, 0.8, 0.24], "isWall": True, "mapInvert": True}],
            "FluidBlocks": [{"start": [-0.19, 0.0, -0.11], "end": [0.19, 0.5, 0.11], "snapToWalls": snap}]}


def test_lambda_max_is_the_largest_eigenvalue_of_the_viscous_laplacian_on_the_lattice():
    """The Laplacian's symbol over every lattice mode of an 8^3 periodic lattice (spacing d = 2r,
    h = 2d, the simulator's kernel): its largest eigenvalue x d^2 is LAMBDA_MAX."""
    d, h = 1.0, 2.0
    g = np.arange(-2, 3)
    x = np.stack(np.meshgrid(g, g, g, indexing="ij"), -1).reshape(-1, 3) * d
    x = x[(np.linalg.norm(x, axis=1) > 0) & (np.linalg.norm(x, axis=1) < h)]
    r2 = (x ** 2).sum(1)
    fw = np.abs((grad_w_np(x, h) * x).sum(1) / r2)
    outer = 10.0 * d ** 3 * (fw / (r2 + 0.01 * h * h))[:, None, None] * x[:, :, None] * x[:, None, :]
    k = 2 * np.pi * np.stack(np.meshgrid(*[np.arange(8)] * 3, indexing="ij"), -1).reshape(-1, 3) / 8
    symbols = np.einsum("mn,nij->mij", 1 - np.cos(k @ x.T), outer)
    assert np.linalg.eigvalsh(symbols).max() == pytest.approx(LAMBDA_MAX, abs=0.01)
    assert substeps(0.01, 0.005, 0.01) == 2 and substeps(0.01, 0.002, 0.01) == 1 and substeps(0.001, 0.005, 0.01) == 1


def test_a_block_a_radius_short_of_the_walls_is_moved_onto_them_and_starts_at_rest_density(data_dir):
    loaded = rankine.load_scene(tank("dfsph"), base_dir=data_dir / "scenes")
    sim = rankine.build(loaded)
    x = sim.positions()
    assert np.allclose(x.min(0), [-0.2 + R, R, -0.12 + R]) and np.allclose(x.max(0)[[0, 2]], [0.2 - R, 0.12 - R])
    assert any("moved onto it" in w and "snapToWalls" in w for w in loaded.warnings)
    sim.refresh_density()                                    # (re-sorts the particles)
    x, rho = sim.positions(), sim.fluid.numpy("rho") / 1000.0
    below_top = x[:, 1] < x[:, 1].max() - 3 * R              # the top layers lack their upper neighbours
    assert np.abs(rho[below_top] - 1.0).max() < 0.005
    kept = rankine.build(rankine.load_scene(tank("dfsph", snap=False), base_dir=data_dir / "scenes"))
    assert (kept.fluid.n, sim.fluid.n) == (5225, 6000) and np.allclose(kept.positions().min(0)[0], -0.19 + R)


@pytest.mark.slow
@pytest.mark.parametrize("solver", ["dfsph", "iisph"])
def test_tank_at_rest_stays_at_rest_at_the_scenes_own_5_ms_step(solver, data_dir):
    sim = rankine.build(rankine.load_scene(tank(solver), base_dir=data_dir / "scenes"))
    H = sim.positions()[:, 1].max() + R
    top = []
    while sim.t < 1.5:
        sim.step()
        top.append(sim.positions()[:, 1].max())
    v = sim.fluid.numpy("v")
    rms = math.sqrt((v ** 2).sum(1).mean())
    assert sim.dt == pytest.approx(0.005)                    # the scene's step, not a smaller one
    assert rms <= 0.01 * math.sqrt(G * H), f"rms speed {rms / math.sqrt(G * H):.4f} sqrt(g H)"
    assert max(top[-100:]) + R < H + 2 * R                   # nothing thrown above the surface
    # the exported pressure of this snapshot against rho g (H - y), more than 2h from walls and surface:
    # measured mean 1.004 (DFSPH, both solves' pressure) and 0.997 (IISPH), per particle 4.5 % and
    # 5.0 % RMS (the aim: 5 %; IISPH ends its density solve at the 100-iteration cap here, docs/validation.md)
    ratio, surface = _inner_pressure_ratio(sim)
    assert abs(ratio.mean() - 1.0) < 0.03, ratio.mean()
    assert math.sqrt(((ratio - 1.0) ** 2).mean()) < (0.05 if solver == "dfsph" else 0.055)
    # what sensors flush with the walls read: the floor carries the water's weight, rho g H at its centre (a
    # uniform load: 2 %), a side wall rho g (H - y) (5 %: the particles' layering modulates it over a spacing)
    ys = np.array([0.1, 0.2, 0.3])
    floor = sim.wall_pressure([[0.0, 0.0, 0.0]], [0.0, 1.0, 0.0])[0] / (1000.0 * G * surface)
    side = sim.wall_pressure([[0.2, y, 0.0] for y in ys], [-1.0, 0.0, 0.0]) / (1000.0 * G * (surface - ys))
    assert abs(floor - 1.0) < 0.02, floor
    assert np.all(np.abs(side - 1.0) < 0.05), side


def _inner_pressure_ratio(sim):
    """p / rho g (H - y) of the particles more than 2h from the walls and the snapshot's free surface."""
    x, p = sim.positions(), sim.fluid.numpy("p")
    h, surface = 4 * R, x[:, 1].max() + R
    inner = ((np.abs(x[:, 0]) < 0.2 - 2 * h) & (np.abs(x[:, 2]) < 0.12 - 2 * h) & (x[:, 1] > 2 * h)
             & (x[:, 1] < surface - 2 * h))
    return p[inner] / (1000.0 * G * (surface - x[inner, 1])), surface


@pytest.mark.slow
def test_dfsph_pressure_holds_from_step_to_step_at_2_ms_with_enough_minimum_iterations(data_dir):
    """At a 2 ms step the density solve's tolerance (0.05 % of rho0) is looser than what one step of gravity
    compresses an unsupported layer (eta d / (g dt^2) = 0.25, against 0.04 at 5 ms), so with SPlisHSPlasH's
    minIterations 2 it stops with its warm start half drained and the pressure flickers (the floor read
    0.28-3.69 rho g H over 60 steps, docs/validation.md). 20 minimum iterations let the Jacobi sweeps carry the
    support through this 25-layer column every step: the floor must read the water's weight in every step."""
    scene = tank("dfsph")
    scene["Configuration"].update({"cflMaxTimeStepSize": 0.002, "minIterations": 20})
    sim = rankine.build(rankine.load_scene(scene, base_dir=data_dir / "scenes"))
    floor = []
    while sim.t < 1.5:
        sim.step()
        if sim.t > 1.38:
            floor.append(sim.wall_pressure([[0.0, 0.0, 0.0]], [0.0, 1.0, 0.0])[0])
    ratio, surface = _inner_pressure_ratio(sim)
    floor = np.array(floor) / (1000.0 * G * surface)
    assert sim.dt == pytest.approx(0.002) and len(floor) >= 55
    assert np.all(np.abs(floor - 1.0) < 0.02), (floor.min(), floor.max())
    assert abs(ratio.mean() - 1.0) < 0.03, ratio.mean()
    # per particle: measured 5.0 % RMS (5.5 % at 3 s, 6.4 % at 1 s; 4.5 % at 5 ms): the particles' layering
    assert math.sqrt(((ratio - 1.0) ** 2).mean()) < 0.055
