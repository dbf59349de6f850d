"""Concave bodies collide as their convex parts (collisionShape 'parts' / 'auto', CoACD), not as their hull.

A ring (a torus, tube radius 0.03 m, hole radius 0.09 m) dropped onto a thin pole (radius 0.03 m, 0.5 m tall)
centred in its hole: colliding as its parts it slides down the pole to the floor, where its centre rests at
the tube radius plus the contact gap 2 r (0.05 m); colliding as its hull (a disc) it stays on the pole's top
(0.5 m plus the same). The decomposition is cached on disk under the mesh's hash and read back.
"""
import numpy as np
import pytest
import trimesh

import rankine
from rankine.geometry import convex

R = 0.01


def ring_scene(tmp_path, shape: str) -> dict:
    trimesh.creation.torus(0.12, 0.03, major_sections=32, minor_sections=12).export(tmp_path / "ring.obj")
    return {"Configuration": {"particleRadius": R, "cflMaxTimeStepSize": 0.005},
            "RigidBodies": [
                {"shape": "box", "translation": [0, 0.5, 0], "scale": [1, 1, 1], "isWall": True},
                {"shape": "cylinder", "translation": [0, 0.25, 0], "scale": [0.03, 0.5, 0.03]},
                {"geometryFile": "ring.obj", "translation": [0, 0.62, 0], "rotationAxis": [1, 0, 0],
                 "rotationAngle": np.pi / 2, "isDynamic": True, "density": 500, "restitution": 0.0,
                 "collisionShape": shape}],
            "FluidBlocks": [{"start": [-0.45, 0, -0.45], "end": [-0.35, 0.1, -0.35]}]}


def _drop(tmp_path, shape):
    loaded = rankine.load_scene(ring_scene(tmp_path, shape), base_dir=tmp_path)
    sim = rankine.build(loaded)
    while sim.t < 0.8:
        sim.step()
    return sim.bodies.dynamic.center_of_mass(2), loaded.warnings


@pytest.fixture
def cache(tmp_path, monkeypatch):
    monkeypatch.setenv("RANKINE_CACHE_DIR", str(tmp_path / "cache"))
    return tmp_path / "cache" / "convex"


def test_a_ring_slides_down_a_pole_as_its_convex_parts_and_rests_on_it_as_its_hull(tmp_path, cache):
    pytest.importorskip("coacd")
    down, _ = _drop(tmp_path, "auto")                       # the torus is concave: parts
    assert len(list(cache.glob("*.npz"))) == 1              # decomposed once, kept
    on_top, _ = _drop(tmp_path, "hull")
    assert abs(down[1] - (0.03 + 2 * R)) < 0.01, down       # on the floor
    assert abs(np.hypot(down[0], down[2])) < 0.09           # around the pole
    assert abs(on_top[1] - (0.5 + 0.03 + 2 * R)) < 0.01, on_top


def test_a_collision_shape_without_dynamic_bodies_has_no_effect_and_says_so(tmp_path):
    scene = ring_scene(tmp_path, "hull")
    scene["RigidBodies"][2]["isDynamic"] = False
    loaded = rankine.load_scene(scene, base_dir=tmp_path)
    rankine.build(loaded)
    assert any("RigidBodies.2.collisionShape: has no effect" in w for w in loaded.warnings)


def test_the_decomposition_is_read_back_from_the_cache(tmp_path, cache):
    pytest.importorskip("coacd")
    m = trimesh.creation.torus(0.12, 0.03, major_sections=32, minor_sections=12)
    assert convex.is_concave(m.vertices, m.faces)
    assert not convex.is_concave(m.convex_hull.vertices, m.convex_hull.faces)
    first = convex.convex_parts(m.vertices, m.faces)
    (path,) = cache.glob("*.npz")
    with np.load(path) as d:
        d_parts = [d[f"part{k}"] for k in range(int(d["n"]))]
    assert 2 <= len(first) <= convex.PARAMS["max_convex_hull"]
    assert all(np.array_equal(a, b) for a, b in zip(first, d_parts))
    again = convex.convex_parts(m.vertices, m.faces)
    assert len(again) == len(first) and all(np.array_equal(a, b) for a, b in zip(first, again))
