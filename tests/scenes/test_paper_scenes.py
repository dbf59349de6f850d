"""The paper's three scenes at CI scale (particleRadius 0.025 m), a few hundred steps each: no NaN,
nothing leaves a closed tank or the domain, no fluid inside a (moving) body, the density solve
converges every step, and the density after the run is close to rest density."""
import functools

import numpy as np
import pytest

import rankine
from rankine.geometry.sampling import inside_mesh
from rankine.scene.load import builtin_scenes, load_scene

CI = ["Configuration.particleRadius=0.025"]
# the propeller and stirring files cap the step at 1 ms for their 67-72 layer columns; at CI scale (11-12
# layers) 4 ms is stable and lets the runs reach the blades' entry into the water and the stirred flow
CI_SCENE = {name: CI + ["Configuration.cflMaxTimeStepSize=0.004"] for name in ("propeller", "stirring")}
STEPS = {"tunnel_hemisphere": 400, "propeller": 400, "stirring": 300}


@functools.cache
def run(name):
    ld = load_scene(name, CI_SCENE.get(name, CI))
    sim = rankine.build(ld)
    n0 = sim.fluid.n
    rows = [sim.step() for _ in range(STEPS[name])]
    return ld, sim, n0, rows


def test_paper_scenes_are_built_in():
    assert {"tunnel_hemisphere", "propeller", "stirring"} <= set(builtin_scenes())


@pytest.mark.parametrize("name", sorted(STEPS))
def test_paper_scene_runs_at_ci_scale(name):
    ld, sim, n0, rows = run(name)
    cfg = ld.scene.Configuration
    x = sim.positions()
    assert np.isfinite(x).all() and np.isfinite(sim.velocities()).all()
    last = rows[-1]
    assert last["n_out_of_domain"] == 0
    assert last["n_fluid"] == n0 + last["n_emitted"] - last["n_removed"]
    if name == "tunnel_hemisphere":
        assert last["n_emitted"] > 0 and last["n_removed"] > 0      # water comes in and leaves
    else:
        assert last["n_removed"] == 0                                # closed tanks lose nothing
    # no fluid inside an obstacle at its current pose
    for i, (v, f) in enumerate(sim.bodies.posed_meshes(sim.t)):
        if ld.scene.RigidBodies[i].isWall:
            continue
        assert inside_mesh(x, v, f).min() > 0, f"fluid inside body {i}"
    # inside the tank/channel: the walls' samples sit 1.2 r behind its surface, where fluid at rest keeps
    # its centre r in front; a particle pressed against a wall may pass the surface by a fraction of r
    # (measured: 0.05 r in the tunnel at CI scale) but never the half radius, let alone the samples
    tank = ld.scene.RigidBodies[0]
    lo = np.asarray(tank.translation) - 0.5 * np.asarray(tank.scale)
    hi = np.asarray(tank.translation) + 0.5 * np.asarray(tank.scale)
    r = cfg.particleRadius
    assert np.all(x > lo - 0.5 * r) and np.all(x < hi + 0.5 * r)
    # the density solve converged in every step
    for st in rows:
        assert st["pressure_iterations"] < cfg.DFSPH.maxIterations
        assert st["density_error_avg"] <= cfg.DFSPH.maxError * (1 + 1e-6)
    # and the density, recomputed after the last step, is near rest (average compression)
    sim.refresh_density()
    compression = np.maximum(sim.densities() / sim.rho0 - 1.0, 0.0).mean()
    assert compression < 0.005


def test_propeller_is_lowered_at_its_declared_speed():
    ld, sim, _, rows = run("propeller")
    # lowered at 0.1 m/s: after 1.6 s its center is 0.16 m lower
    pose = sim.bodies.bodies[0][3].pose(sim.t)
    assert pose.c[1] == pytest.approx(0.68 - 0.1 * sim.t, abs=1e-6)
    assert np.allclose(pose.u, [0, -0.1, 0])


def test_stirring_stick_moves_at_uniform_speed_and_drives_the_water():
    ld, sim, _, rows = run("stirring")
    motion = sim.bodies.bodies[0][3]
    speeds = [np.linalg.norm(motion.pose(t).u) for t in (0.1, 1.0, 3.0, 7.9)]
    assert np.allclose(speeds, 2 * np.pi * 0.3 / 3.7699, rtol=1e-9)
    # the stick moves counter-clockwise about +y (positive period): the water follows
    assert rows[-1]["angular_momentum_y"] > 0


def test_spinning_propeller_does_not_let_fluid_through_its_blades():
    """The propeller submerged and spinning from the start (5 rad/s: blade tips at 1.25 m/s, blades
    0.015 m thick at r = 0.025 m): no fluid particle inside a blade or the hub at any checked step,
    the CFL step resolving the tip speed, and the water turning clockwise with it."""
    ld = load_scene("propeller", CI_SCENE["propeller"] + ["RigidBodies.1.translation=[0, 0.3, 0]",
                                       'RigidBodies.1.animation.phases=[{"angularVelocity": -5.0}]'])
    sim = rankine.build(ld)
    for k in range(150):
        st = sim.step()
        assert st["dt"] <= 0.5 * 0.4 * 0.05 / max(sim.bodies.max_speed, 1e-9) * (1 + 1e-6)
        if k % 10 == 9:
            v, f = sim.bodies.posed_meshes(sim.t)[1]
            assert inside_mesh(sim.positions(), v, f).min() > 0, f"fluid inside the propeller at step {k}"
    assert sim.bodies.max_speed == pytest.approx(5.0 * 0.25, rel=0.02)
    assert st["angular_momentum_y"] < 0
