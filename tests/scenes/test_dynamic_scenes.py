"""SPlisHSPlasH's scenes with dynamic bodies and motors run unchanged; bad body and joint setups fail clearly."""
import numpy as np
import pytest

import rankine
from rankine.geometry.mesh import load_mesh, place
from rankine.scene.load import SceneError, load_scene


def _volume(v, f):
    t = v[f]
    return float(np.einsum("ij,ij->i", t[:, 0], np.cross(t[:, 1], t[:, 2])).sum() / 6.0)


def test_dam_break_with_objects_runs_unchanged_and_its_bodies_fall_freely_until_they_hit_the_water(data_dir):
    path = data_dir / "scenes" / "DamBreakWithObjects.json"
    loaded = load_scene(path, {"Configuration.particleRadius": 0.05})
    sim = rankine.build(loaded)
    dyn = sim.bodies.dynamic
    assert dyn.dynamic == [1, 2, 3]
    for i in dyn.dynamic:              # mass = density x the closed mesh's volume (as placed: scaled)
        rb = loaded.scene.RigidBodies[i]
        v, f = load_mesh(data_dir / "models" / rb.geometryFile.split("/")[-1], "test")
        v = place(v, rb.translation, rb.scale, rb.rotationAxis, rb.rotationAngle)
        assert dyn.mass(i) == pytest.approx(rb.density * abs(_volume(v, f)), rel=1e-6)
    c0 = dyn.center_of_mass(1)
    while sim.t < 0.2:
        sim.step()
    # the sphere starts 2 m up, 0.5 m above the water: 0.2 s of free fall (semi-implicit Euler, 1 ms sub-steps)
    drop = c0[1] - dyn.center_of_mass(1)[1]
    assert drop == pytest.approx(0.5 * 9.81 * sim.t ** 2, rel=0.02)
    assert np.isfinite(sim.positions()).all()


def test_motor_scene_2_runs_unchanged_and_its_paddle_follows_the_target_sequence(data_dir):
    loaded = load_scene(data_dir / "scenes" / "MotorScene2.json", {"Configuration.particleRadius": 0.05})
    sim = rankine.build(loaded)
    while sim.t < 0.5:
        sim.step()
    w = sim.bodies.body_states(sim.t)[1][3]
    # targetSequence [0, -5, 1, 5, 2, -5]: -5 rad/s at t = 0 to 5 rad/s at t = 1, linear, for body2 (the static
    # tank) relative to body1 (the paddle), SPlisHSPlasH's convention: the paddle turns the other way about +y
    # (in pysplishsplash 2.19, MotorScene's paddle turns at +6 rad/s for target -6)
    assert w[1] == pytest.approx(5.0 - 10.0 * sim.t, abs=0.1)
    assert abs(w[0]) < 1e-6 and abs(w[2]) < 1e-6


def _scene(**extra):
    scene = {"Configuration": {"particleRadius": 0.05},
             "FluidBlocks": [{"start": [-0.4, 0, -0.4], "end": [0.0, 0.4, 0.4]}],
             "RigidBodies": [{"shape": "box", "scale": [1, 1, 1], "translation": [0, 0.5, 0], "isWall": True},
                             {"shape": "box", "scale": [0.2, 0.2, 0.2], "translation": [0.25, 0.6, 0],
                              "isDynamic": True, "density": 500}]}
    scene.update(extra)
    return scene


@pytest.mark.parametrize("extra, expected", [
    ({"HingeJoints": [{"bodyID1": 1, "bodyID2": 7}]}, r"HingeJoints\.0\.bodyID2: no RigidBodies entry has id 7"),
    ({"HingeJoints": [{"bodyID1": 1, "bodyID2": 1}]}, r"HingeJoints\.0: bodyID1 and bodyID2 name the same body"),
    ({"SpringJoints": [{"bodyID1": 1, "bodyID2": 0}]}, r"SpringJoints: not supported"),
    ({"TargetVelocityMotorHingeJoints": [{"bodyID1": 1, "bodyID2": 0, "targetSequence": [0, 1, 0, 2]}]},
     r"targetSequence must be pairs"),
])
def test_bad_joints_name_the_key(extra, expected):
    with pytest.raises(SceneError, match=expected):
        rankine.build(_scene(**extra))


def test_a_body_cannot_be_both_dynamic_and_animated():
    scene = _scene()
    scene["RigidBodies"][1]["animation"] = {"phases": [{"angularVelocity": 1.0}]}
    with pytest.raises(SceneError, match=r"RigidBodies\.1: a body is either dynamic .* or animated"):
        rankine.build(scene)


def test_a_dynamic_body_needs_a_closed_mesh(tmp_path):
    (tmp_path / "plate.obj").write_text("v 0 0 0\nv 0.2 0 0\nv 0 0 0.2\nv 0.2 0 0.2\nf 1 2 3\nf 2 4 3\n")
    scene = _scene()
    scene["RigidBodies"][1] = {"geometryFile": "plate.obj", "translation": [0.1, 0.6, 0], "isDynamic": True}
    path = tmp_path / "s.json"
    import json
    path.write_text(json.dumps(scene))
    with pytest.raises(SceneError, match=r"RigidBodies\.1\.isDynamic: the mesh is not closed"):
        rankine.build(str(path))


def test_joints_that_close_a_loop_are_refused():
    scene = _scene()
    scene["RigidBodies"].append({"shape": "box", "scale": [0.1] * 3, "translation": [0.25, 0.8, 0],
                                 "isDynamic": True})
    scene["HingeJoints"] = [{"bodyID1": 1, "bodyID2": 2, "position": [0.25, 0.7, 0]},
                            {"bodyID1": 2, "bodyID2": 1, "position": [0.25, 0.7, 0]}]
    with pytest.raises(SceneError, match=r"HingeJoints\.1: .*(loop|two parents)"):
        rankine.build(scene)


def test_body_keys_without_dynamic_bodies_are_named_as_without_effect():
    scene = _scene()
    scene["RigidBodies"][1].pop("isDynamic")
    scene["RigidBodies"][1]["restitution"] = 0.3
    loaded = load_scene(scene)
    assert any("without effect" in w and "RigidBodies.1.density" in w and "RigidBodies.1.restitution" in w
               for w in loaded.warnings)


def test_motor_scene_turns_its_paddle_the_way_splishsplash_does(data_dir):
    """MotorScene: TargetVelocityMotorHingeJoints {bodyID1: the paddle, bodyID2: the tank, axis +y, target -6}. In
    pysplishsplash 2.19 the paddle turns at +6 rad/s about +y (measured: 6.000 at 0.1, 0.2 and 0.3 s). The paddle
    hangs 0.05 m above the floor, closer than the contact gap at r = 0.05 m: the jointed tank must not hold it."""
    sim = rankine.build(load_scene(data_dir / "scenes" / "MotorScene.json", {"Configuration.particleRadius": 0.05}))
    while sim.t < 0.2:
        sim.step()
    w = sim.bodies.body_states(sim.t)[1][3]
    np.testing.assert_allclose(w, [0.0, 6.0, 0.0], atol=1e-3)
