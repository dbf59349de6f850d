"""Kinematic bodies: declared motions against their closed forms, sample velocities against the
body's analytic velocity field, finite differences of the poses, and the CFL bound on body speed."""
import math

import numpy as np
import pytest

import rankine
from rankine.boundary.rigid import Motion, MotionError
from rankine.geometry.sampling import rotation_matrix
from rankine.scene.schema import Animation


def motion(phases, center=(0.0, 0.0, 0.0)):
    return Motion(Animation.model_validate({"center": list(center), "phases": phases}), center)


def fd_velocity(m, x_rest, t, dt=1e-5):
    return (m.pose(t + dt).apply(x_rest) - m.pose(t - dt).apply(x_rest)) / (2 * dt)


POINTS = np.array([[0.3, 0.1, -0.2], [1.0, 0.5, 0.25], [-0.4, -0.3, 0.6]])


def test_twist_is_a_screw_about_the_moving_center():
    c0 = np.array([0.5, 0.2, 0.0])
    m = motion([{"velocity": [0.1, -0.2, 0.0], "angularVelocity": 2.0, "axis": [0, 0, 1]}], c0)
    t = 0.7
    p = m.pose(t)
    ref = c0 + np.array([0.1, -0.2, 0.0]) * t + (POINTS - c0) @ rotation_matrix([0, 0, 1], 2.0 * t).T
    assert np.allclose(p.apply(POINTS), ref, atol=1e-12)
    x = p.apply(POINTS)
    v = p.velocity(x)
    assert np.allclose(v, np.array([0.1, -0.2, 0]) + np.cross([0, 0, 2.0], x - p.c), atol=1e-12)
    assert np.allclose(v, fd_velocity(m, POINTS, t), atol=1e-6)


def test_phases_compose_lower_then_rotate():
    """The propeller's motion: down at 0.1 m/s for 2 s, then 5 rad/s about the (moved) center."""
    c0 = np.array([0.0, 0.7, 0.0])
    m = motion([{"duration": 2.0, "velocity": [0, -0.1, 0]},
                {"angularVelocity": -5.0, "axis": [0, 1, 0]}], c0)
    p = m.pose(2.0)
    assert np.allclose(p.c, [0.0, 0.5, 0.0], atol=1e-12)
    t = 2.3
    p = m.pose(t)
    ref = np.array([0, 0.5, 0]) + (POINTS + [0, -0.2, 0] - [0, 0.5, 0]) @ rotation_matrix([0, 1, 0], -5.0 * 0.3).T
    assert np.allclose(p.apply(POINTS), ref, atol=1e-12)
    assert np.allclose(p.velocity(p.apply(POINTS)), fd_velocity(m, POINTS, t), atol=1e-5)
    # continuity across the phase boundary, velocity switches
    assert np.allclose(m.pose(2.0 - 1e-9).apply(POINTS), m.pose(2.0 + 1e-9).apply(POINTS), atol=1e-7)
    assert np.allclose(m.pose(1.9).velocity(POINTS), [0, -0.1, 0])


def test_circle_keeps_orientation_and_speed():
    c0 = np.array([0.3, 0.4, 0.0])
    m = motion([{"type": "circle", "circleCenter": [0, 0, 0], "axis": [0, 1, 0], "radius": 0.3,
                 "period": 4.0, "duration": 8.0}], c0)
    for t in (0.0, 1.0, 2.5, 3.9):
        p = m.pose(t)
        th = 2 * math.pi * t / 4.0
        ref_c = np.array([0.3 * math.cos(th), 0.4, -0.3 * math.sin(th)])   # right-handed about +y
        assert np.allclose(p.c, ref_c, atol=1e-12)
        assert np.allclose(p.R, np.eye(3))
        assert np.linalg.norm(p.u) == pytest.approx(2 * math.pi * 0.3 / 4.0, rel=1e-12)
        assert np.allclose(p.velocity(p.apply(POINTS)), fd_velocity(m, POINTS, t), atol=1e-6)
    # after its duration the body rests where it stopped (two revolutions: back at the start)
    assert np.allclose(m.pose(9.0).c, c0, atol=1e-9)
    assert np.allclose(m.pose(9.0).u, 0)


def test_circle_radius_mismatch_is_an_error():
    with pytest.raises(MotionError, match="radius"):     # checked when the motion is made
        motion([{"type": "circle", "circleCenter": [0, 0, 0], "radius": 0.5, "period": 2.0}], (0.3, 0, 0))


def test_keyframes_interpolate_linearly():
    m = motion([{"type": "keyframes", "axis": [0, 0, 1], "keyframes": [
        {"time": 0.0, "translation": [0, 0, 0], "angle": 0.0},
        {"time": 1.0, "translation": [1.0, 0, 0], "angle": 0.5},
        {"time": 3.0, "translation": [1.0, 2.0, 0], "angle": 0.5}]}])
    p = m.pose(0.5)
    assert np.allclose(p.c, [0.5, 0, 0])
    assert np.allclose(p.R, rotation_matrix([0, 0, 1], 0.25))
    assert np.allclose(p.u, [1.0, 0, 0]) and np.allclose(p.w, [0, 0, 0.5])
    assert np.allclose(m.pose(2.0).c, [1.0, 1.0, 0]) and np.allclose(m.pose(2.0).u, [0, 1.0, 0])
    assert np.allclose(m.pose(5.0).c, [1.0, 2.0, 0]) and np.allclose(m.pose(5.0).u, 0)
    assert np.allclose(m.pose(1.5).velocity(m.pose(1.5).apply(POINTS)), fd_velocity(m, POINTS, 1.5), atol=1e-6)


def _spin_scene(omega, speed=None):
    r = 0.025
    anim = {"phases": [{"angularVelocity": omega, "axis": [0, 1, 0]}]}
    if speed is not None:
        anim = {"phases": [{"velocity": [speed, 0, 0]}]}
    return {"Configuration": {"particleRadius": r, "timeStepSize": 0.004, "cflMethod": 1,
                              "cflMaxTimeStepSize": 0.005, "boundaryHandlingMethod": 0},
            "Materials": [{"id": "Fluid", "viscosity": 0.01}],
            "FluidBlocks": [{"start": [-0.4, 0.0, -0.4], "end": [0.4, 0.3, 0.4]}],
            "RigidBodies": [
                {"shape": "box", "scale": [0.8, 0.5, 0.8], "translation": [0, 0.25, 0], "isWall": True},
                {"shape": "box", "scale": [0.5, 0.2, 0.06], "translation": [0, 0.15, 0], "animation": anim}]}


def test_moving_samples_carry_the_body_velocity():
    sim = rankine.build(_spin_scene(3.0))
    for _ in range(5):
        sim.step()
    b = sim.boundary.set
    x, v, body = b.numpy("x"), b.numpy("v"), b.numpy("body")
    paddle = body == 1
    ref = np.cross([0, 3.0, 0], x[paddle] - [0, 0.15, 0])
    assert np.abs(v[paddle] - ref).max() < 1e-5
    assert np.abs(v[~paddle]).max() == 0.0
    # the samples sit where the pose puts their rest positions
    pose = sim.bodies.bodies[0][3].pose(sim.t)
    assert np.abs(x[paddle] - pose.apply(b.numpy("x0")[paddle])).max() < 1e-5
    # the walls' volumes did not change when the paddle moved (each body is its own volume group)
    vol0 = rankine.build(_spin_scene(3.0)).boundary.set.numpy("volume")
    assert np.array_equal(b.numpy("volume"), vol0)


def test_cfl_accounts_for_body_speed():
    sim = rankine.build(_spin_scene(0.0, speed=3.0))
    sim.step()
    sim.step()
    bound = 0.5 * 0.4 * 2 * 0.025 / 3.0          # cflFactor 0.4 (2r) / v_body
    assert sim.bodies.max_speed == pytest.approx(3.0, rel=1e-6)
    assert sim.dt <= bound * (1 + 1e-6)
