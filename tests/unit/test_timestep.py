"""The time step rules against their definitions: SPlisHSPlasH's cflMethod 2 (Simulation::updateTimeStepSize:
the last dt times 0.9 after a density solve of more than 10 iterations, times 1.1 after one of fewer than
5, never above the CFL step of cflMethod 1)."""
import math


import rankine

SCENE = ("dam_break", {"Configuration.particleRadius": 0.03, "Configuration.cflMethod": 2,
                       "Configuration.timeStepSize": 0.001, "Configuration.cflMaxTimeStepSize": 0.005})


def _cfl(sim, speed):
    c = sim.config
    if speed < 1e-12:
        return c.cflMaxTimeStepSize
    return min(max(c.cflFactor * 0.4 * 2 * c.particleRadius / speed, c.cflMinTimeStepSize), c.cflMaxTimeStepSize)


def test_cfl_method_2_scales_the_last_step_by_the_solver_iterations():
    sim = rankine.build(*SCENE)
    assert math.isclose(sim.dt, 0.001)
    seen = {"grow": 0, "keep": 0, "shrink": 0, "cfl": 0}
    prev_dt, prev_its = sim.dt, 0              # SPlisHSPlasH starts with no iterations counted: the first step grows
    for _ in range(150):
        st = sim.step()
        factor = 0.9 if prev_its > 10 else 1.1 if prev_its < 5 else 1.0
        cfl = _cfl(sim, sim.timestep.max_speed)
        want = min(prev_dt * factor, cfl)
        assert math.isclose(st["dt"], want, rel_tol=1e-9), (st["step"], st["dt"], prev_dt, prev_its, cfl)
        seen["cfl" if cfl < prev_dt * factor else {0.9: "shrink", 1.0: "keep", 1.1: "grow"}[factor]] += 1
        prev_dt, prev_its = st["dt"], st["pressure_iterations"]
    # the dam break exercises every branch of the rule (its solver needs few iterations at rest, more in the surge)
    assert seen["grow"] > 0 and seen["cfl"] + seen["shrink"] > 0, seen


def test_cfl_method_2_is_not_warned_about():
    loaded = rankine.load_scene(*SCENE)
    assert not [w for w in loaded.warnings if "cflMethod" in w], loaded.warnings
