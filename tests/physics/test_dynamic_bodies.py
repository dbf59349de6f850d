"""Dynamic rigid bodies, two-way coupled with the fluid (Akinci et al. 2012 loads, MuJoCo dynamics):
Archimedes, momentum exchange, a hinge motor, the restitution of contacts, and resume."""
import csv

import numpy as np
import pytest

import rankine

W, D, H, DEPTH = 0.5, 0.24, 0.5, 0.25         # tank (inner) and water depth [m]
BOX = (0.3, 0.2, 0.16)                         # floating box w x h x L [m]: wide, so it floats upright


def tank_with_box(density, solver="dfsph", r=0.0075):
    w, h, L = BOX
    y0 = DEPTH + (1.0 - density / 1000.0) * h / 2 + 0.005      # 5 mm above where Archimedes puts it
    return {"Configuration": {"particleRadius": r, "timeStepSize": 0.002, "cflMethod": 1,
                              "cflMaxTimeStepSize": 0.005, "simulationMethod": solver, "boundaryHandlingMethod": 0},
            "Materials": [{"id": "Fluid", "viscosity": 0.01}],
            "FluidBlocks": [{"start": [-W / 2, 0, -D / 2], "end": [W / 2, DEPTH, D / 2]}],
            "RigidBodies": [{"shape": "box", "scale": [W, H, D], "translation": [0, H / 2, 0], "isWall": True},
                            {"shape": "box", "scale": [w, h, L], "translation": [0, y0, 0], "isDynamic": True,
                             "density": density}]}


def free_surface(sim, keep_out: float) -> float:
    """Mean height of the water surface away from the box and the walls: the top particle of every column
    (2r x 2r in x and z) whose centre lies farther than keep_out from the middle in x and 3r from the walls,
    plus r (the top of its cube of fluid)."""
    x, r = sim.positions(), sim.r
    cols = np.floor(x[:, [0, 2]] / (2 * r)).astype(int)
    u, inv = np.unique(cols, axis=0, return_inverse=True)
    top = np.full(len(u), -np.inf)
    np.maximum.at(top, inv.reshape(-1), x[:, 1])
    cx, cz = (u[:, 0] + 0.5) * 2 * r, (u[:, 1] + 0.5) * 2 * r
    far = (np.abs(cx) > keep_out) & (np.abs(cx) < W / 2 - 3 * r) & (np.abs(cz) < D / 2 - 3 * r)
    return float(top[far].mean() + r)


@pytest.mark.parametrize("solver", ["dfsph", "iisph"])
def test_a_box_of_half_the_water_s_density_floats_half_submerged(solver):
    w, h, L = BOX
    sim = rankine.build(tank_with_box(500.0, solver))
    assert sim.bodies.dynamic.mass(1) == pytest.approx(500.0 * w * h * L, rel=1e-6)
    drafts, speeds = [], []
    while sim.t < 1.5:
        sim.step()
        if sim.t > 1.25:
            x, q, v, _ = sim.bodies.body_states(sim.t)[1]
            drafts.append(free_surface(sim, w / 2 + 3 * sim.r) - (x[1] - h / 2))
            speeds.append(abs(v[1]))
            assert abs(q[0]) > 0.999                       # upright
    # Archimedes: the draft of a body of half the water's density is half its height
    assert np.mean(drafts) == pytest.approx(h / 2, rel=0.05)
    assert max(speeds) < 0.03                              # settled (the heave started at 0.1 m/s)


def test_a_box_twice_as_dense_as_water_sinks_to_the_floor_and_rests_there():
    w, h, L = BOX
    sim = rankine.build(tank_with_box(2000.0, r=0.01))
    while sim.t < 1.0:
        sim.step()
    x, q, v, _ = sim.bodies.body_states(sim.t)[1]
    bottom = x[1] - h / 2
    # on the floor, one particle diameter above it (the contact gap that lets the fluid out from under it)
    assert bottom == pytest.approx(2 * sim.r, abs=0.5 * sim.r)
    assert np.linalg.norm(v) < 0.01


def _momentum(sim, mass):
    pf = (sim.fluid.numpy("m")[:, None] * sim.velocities()).sum(axis=0)
    return pf, mass * sim.bodies.body_states(sim.t)[1][2]


@pytest.mark.parametrize("solver", ["dfsph", "iisph"])
def test_a_body_thrown_into_resting_fluid_without_gravity_conserves_the_total_momentum(solver):
    r = 0.01
    scene = {"Configuration": {"particleRadius": r, "timeStepSize": 0.002, "cflMethod": 1,
                               "cflMaxTimeStepSize": 0.004, "simulationMethod": solver, "gravitation": [0, 0, 0],
                               "boundaryHandlingMethod": 0},
             "Materials": [{"id": "Fluid", "viscosity": 0.0}],
             "FluidBlocks": [{"start": [-0.1, -0.1, -0.1], "end": [0.1, 0.1, 0.1]}],
             "RigidBodies": [{"shape": "box", "scale": [1.2, 1.2, 1.2], "isWall": True},
                             {"shape": "sphere", "scale": [0.05, 0.05, 0.05], "translation": [-0.2, 0.0, 0.0],
                              "isDynamic": True, "density": 800, "velocity": [1.0, 0.0, 0.0]}]}
    sim = rankine.build(scene)
    mass = sim.bodies.dynamic.mass(1)
    pf, pb = _momentum(sim, mass)
    start = pb[0]
    assert start == pytest.approx(mass * 1.0) and abs(pf).max() < 1e-9
    worst = 0.0
    while sim.t < 0.4:
        sim.step()
        pf, pb = _momentum(sim, mass)
        worst = max(worst, np.abs(pf + pb - [start, 0, 0]).max() / start)
    assert pb[0] < 0.6 * start                 # they did exchange it: the body gave the fluid over 40 %
    assert worst < 0.01


@pytest.mark.parametrize("drag", [{"viscosityBoundary": 0.02}, {"xsphBoundary": 0.5}], ids=["standard", "xsph"])
def test_a_plate_sliding_through_resting_fluid_hands_its_momentum_over_by_viscous_drag(drag):
    """A plate (0.16 x 0.04 x 0.16 m, water's density) slides at 0.2 m/s along its own plane through a blob of
    fluid at rest (no gravity, no walls near). Pressure alone, on its thin edges, takes about a fifth of its
    momentum in 0.3 s; a free plate of surface mass M = 40 kg/m^2 in Stokes' first problem keeps
    e^(t/T) erfc(sqrt(t/T)), T = M^2 / (4 rho^2 nu), a quarter at nu = 0.005 m^2/s. So drag must take most of
    it, and unless the plate gets the drag's reaction the fluid gains momentum the plate does not lose.
    (The fluid's own viscosity is 0: its standard form weighs pairs by m_j / rho_j, which is not symmetric
    where the density varies, at the blob's free surface.)"""
    scene = {"Configuration": {"particleRadius": 0.01, "timeStepSize": 0.002, "cflMethod": 1,
                               "cflMaxTimeStepSize": 0.004, "gravitation": [0, 0, 0], "boundaryHandlingMethod": 0},
             "Materials": [{"id": "Fluid", "viscosity": 0.0, **drag}],
             "FluidBlocks": [{"start": [-0.16, -0.08, -0.16], "end": [0.16, 0.08, 0.16]}],
             "RigidBodies": [{"shape": "box", "scale": [1.2, 1.2, 1.2], "isWall": True},
                             {"shape": "box", "scale": [0.16, 0.04, 0.16], "isDynamic": True, "density": 1000,
                              "velocity": [0.2, 0.0, 0.0]}]}
    sim = rankine.build(scene)
    mass = sim.bodies.dynamic.mass(1)
    start = mass * 0.2
    worst = 0.0
    while sim.t < 0.3:
        sim.step()
        pf, pb = _momentum(sim, mass)
        worst = max(worst, np.abs(pf + pb - [start, 0, 0]).max() / start)
    assert pb[0] < 0.5 * start                 # drag took over half of the plate's momentum
    assert worst < 0.01


def motor_scene(target=None, sequence=None):
    joint = {"bodyID1": 0, "bodyID2": 1, "position": [0, 0.1, 0], "axis": [0, 1, 0]}     # body2 relative to body1
    joint.update({"target": target} if sequence is None else {"targetSequence": sequence, "repeatSequence": True})
    return {"Configuration": {"particleRadius": 0.0125, "timeStepSize": 0.002, "cflMethod": 1,
                              "cflMaxTimeStepSize": 0.005, "boundaryHandlingMethod": 0},
            "Materials": [{"id": "Fluid", "viscosity": 0.01}],
            "FluidBlocks": [{"start": [-0.3, 0, -0.3], "end": [0.3, 0.2, 0.3]}],
            "RigidBodies": [{"id": 0, "shape": "box", "scale": [0.6, 0.4, 0.6], "translation": [0, 0.2, 0],
                             "isWall": True},
                            {"id": 1, "shape": "box", "scale": [0.4, 0.1, 0.05], "translation": [0, 0.1, 0],
                             "isDynamic": True, "density": 2000}],
            "TargetVelocityMotorHingeJoints": [joint]}


def test_a_hinge_motor_reaches_and_holds_its_target_velocity_in_still_water():
    sim = rankine.build(motor_scene(target=3.0))
    held, load = [], []
    while sim.t < 1.0:
        sim.step()
        _, _, _, w = sim.bodies.body_states(sim.t)[1]
        if sim.t > 0.2:
            held.append(w)
            load.append(sim.bodies.dynamic.last_loads[0][4])
    held = np.array(held)
    np.testing.assert_allclose(held[:, 1], 3.0, rtol=0.02)
    assert np.abs(held[:, [0, 2]]).max() < 1e-6              # about the hinge axis only
    assert np.mean(load) < -0.5                              # against the water's drag (torque opposite the spin)
    assert sim.last_stats["angular_momentum_y"] > 0.5        # which it stirs up in the paddle's direction


def test_a_motor_follows_its_target_sequence():
    seq = [0.0, 2.0, 0.4, -2.0]                              # 2 -> -2 rad/s over 0.4 s, repeated
    sim = rankine.build(motor_scene(sequence=seq))
    got = []
    while sim.t < 0.7:
        sim.step()
        got.append((sim.t, sim.bodies.body_states(sim.t)[1][3][1]))
    for t, w in got:
        if t > 0.05:
            tau = t % 0.4
            assert w == pytest.approx(2.0 - 10.0 * tau, abs=0.05 + 10.0 * 0.006)   # a step's lag at the ramp


def _pair(restitution):
    return {"Configuration": {"particleRadius": 0.01, "timeStepSize": 0.002, "gravitation": [0, 0, 0],
                              "boundaryHandlingMethod": 0},
            "FluidBlocks": [{"start": [0.3, -0.4, -0.4], "end": [0.4, -0.3, -0.3]}],        # far off, in a corner
            "RigidBodies": [{"shape": "box", "scale": [1, 1, 1], "isWall": True},
                            {"shape": "sphere", "scale": [0.05] * 3, "translation": [-0.2, 0, 0], "isDynamic": True,
                             "density": 500, "velocity": [1.0, 0, 0], "restitution": restitution},
                            {"shape": "sphere", "scale": [0.05] * 3, "translation": [0.0, 0, 0], "isDynamic": True,
                             "density": 500, "restitution": restitution}]}


@pytest.mark.parametrize("e", [0.5, 0.8])
def test_two_bodies_collide_in_air_with_the_given_restitution(e):
    sim = rankine.build(_pair(e))
    while sim.t < 0.3:
        sim.step()
    states = sim.bodies.body_states(sim.t)
    v1, v2 = states[1][2], states[2][2]
    assert (v2[0] - v1[0]) / 1.0 == pytest.approx(e, rel=0.10)      # rebound speed ratio
    assert v1[0] + v2[0] == pytest.approx(1.0, rel=1e-3)            # equal masses: momentum kept


def _rows(path):
    with open(path) as f:
        return list(csv.DictReader(f))


def test_a_run_with_bodies_resumed_after_a_stop_ends_where_the_uninterrupted_run_ends(tmp_path):
    from rankine.api import resume, run_to_directory
    scene = tank_with_box(700.0, r=0.0125)
    scene["Configuration"].update(dataExportFPS=50, checkpointInterval=0.05)
    scene["RigidBodies"][1]["translation"][1] += 0.05                 # dropped into the water
    scene["RigidBodies"][1].update(rotationAxis=[0, 0, 1], rotationAngle=0.2)
    run_to_directory(scene, tmp_path / "a", until=0.2, preview=False)
    run_to_directory(scene, tmp_path / "b", until=0.12, preview=False)
    resume(tmp_path / "b", until=0.2, preview=False)
    a, b = _rows(tmp_path / "a" / "bodies.csv"), _rows(tmp_path / "b" / "bodies.csv")
    assert a == b
    moving = [r for r in a if r["body"] == "1"]
    assert float(moving[-1]["y"]) < float(moving[0]["y"]) - 0.02     # it did fall


PIVOT = np.array([0.0, 0.8, 0.0])
ROD = (0.05, 0.4, 0.05)                     # a rod hanging from its top end


def _air(bodies, joints):
    return {"Configuration": {"particleRadius": 0.05, "timeStepSize": 0.002, "boundaryHandlingMethod": 0},
            "FluidBlocks": [{"start": [0.3, 0.0, 0.3], "end": [0.5, 0.1, 0.5]}],           # far off, on the floor
            "RigidBodies": [{"id": 0, "shape": "box", "scale": [1.0, 1.0, 1.0], "translation": [0, 0.5, 0],
                             "isWall": True}, *bodies], **joints}


def _rod(angle, density=500.0):
    c = PIVOT + np.array([np.sin(angle), -np.cos(angle), 0.0]) * ROD[1] / 2
    return {"id": 1, "shape": "box", "scale": list(ROD), "translation": c.tolist(), "rotationAxis": [0, 0, 1],
            "rotationAngle": angle, "isDynamic": True, "density": density}


def _angle(sim):
    c = sim.bodies.dynamic.center_of_mass(1) - PIVOT
    return float(np.arctan2(c[0], -c[1]))


@pytest.mark.parametrize("block", ["HingeJoints", "BallJoints", "UniversalJoints"])
def test_a_rod_on_a_hinge_ball_or_universal_joint_swings_with_the_compound_pendulum_s_period(block):
    joint = {"bodyID1": 1, "bodyID2": 0, "position": PIVOT.tolist(), "axis": [0, 0, 1], "axis1": [0, 0, 1],
             "axis2": [1, 0, 0]}
    sim = rankine.build(_air([_rod(0.1)], {block: [joint]}))
    crossings, last = [], _angle(sim)
    while sim.t < 3.0:
        sim.step()
        a = _angle(sim)
        if last > 0 >= a:                                  # downward zero crossings, interpolated
            crossings.append(sim.t - sim.dt * a / (a - last))
        last = a
        # the joint holds the rod's top end at the pivot
        d = np.linalg.norm(sim.bodies.dynamic.center_of_mass(1) - PIVOT)
        assert d == pytest.approx(ROD[1] / 2, rel=1e-3)
    w, L = ROD[0], ROD[1]
    period = 2 * np.pi * np.sqrt(((L ** 2 + w ** 2) / 12 + (L / 2) ** 2) / (9.81 * L / 2))
    assert np.diff(crossings).mean() == pytest.approx(period, rel=0.01)


def test_an_angle_motor_turns_a_rod_to_its_target_and_holds_it_against_gravity():
    joint = {"bodyID1": 0, "bodyID2": 1, "position": PIVOT.tolist(), "axis": [0, 0, 1], "target": 0.5}
    sim = rankine.build(_air([_rod(0.0)], {"TargetAngleMotorHingeJoints": [joint]}))
    while sim.t < 1.0:
        sim.step()
    assert _angle(sim) == pytest.approx(0.5, abs=0.01)


def test_a_position_motor_lifts_a_slider_to_its_target():
    body = {"id": 1, "shape": "box", "scale": [0.1, 0.1, 0.1], "translation": [0, 0.5, 0], "isDynamic": True,
            "density": 500.0}
    joint = {"bodyID1": 0, "bodyID2": 1, "position": [0, 0.5, 0], "axis": [0, 1, 0], "target": 0.1}
    sim = rankine.build(_air([body], {"TargetPositionMotorSliderJoints": [joint]}))
    while sim.t < 1.0:
        sim.step()
    c = sim.bodies.dynamic.center_of_mass(1)
    assert c[1] == pytest.approx(0.6, abs=0.002) and abs(c[0]) < 1e-6 and abs(c[2]) < 1e-6
