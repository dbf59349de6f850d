"""Mesh geometry: procedural shapes, even boundary sampling of closed and open meshes, fluid filled
from closed meshes (FluidModels), and no fluid generated inside bodies."""
import math

import numpy as np
import pytest
import trimesh
from scipy.spatial import cKDTree

import rankine
from rankine.geometry import shapes
from rankine.geometry.sampling import sample_surface
from rankine.scene.load import SceneError

R = 0.02


@pytest.mark.parametrize("name, volume", [("sphere", 4 / 3 * math.pi), ("hemisphere", 2 / 3 * math.pi),
                                          ("cylinder", math.pi), ("box", 1.0)])
def test_shapes_are_closed_with_their_volume(name, volume):
    v, f = shapes.make(name, {})
    m = trimesh.Trimesh(v, f, process=True)
    assert m.is_watertight and m.is_winding_consistent
    assert m.volume == pytest.approx(volume, rel=0.02)      # polygonal: 64 segments, icosphere level 3


def test_propeller_blades_and_pitch():
    v, f = shapes.make("propeller", {"blades": 4, "pitch": 0.4})
    m = trimesh.Trimesh(v, f, process=True)
    parts = m.split(only_watertight=True)
    assert len(parts) == 5                                   # hub + 4 blades, each closed
    radial = np.hypot(v[:, 0], v[:, 2])
    assert radial.max() == pytest.approx(1.0, abs=0.05)
    with pytest.raises(ValueError, match="unknown key"):
        shapes.make("propeller", {"blade": 3})


def nn_spacing(p):
    d, _ = cKDTree(p).query(p, k=2)
    return d[:, 1]


@pytest.mark.parametrize("name", ["sphere", "hemisphere", "cylinder", "propeller"])
def test_curved_surfaces_are_sampled_evenly(name):
    v, f = shapes.make(name, {})
    v = v * 0.2
    p = sample_surface(v, f, R)
    d = nn_spacing(p)
    area = trimesh.Trimesh(v, f).area
    assert d.min() >= 0.5 * R - 1e-9                         # merged closer than half a spacing
    assert d.max() < 1.5 * R                                 # no holes a fluid particle fits through
    if name != "propeller":                                  # (its buried hub/blade overlap is dropped)
        assert len(p) == pytest.approx(area / R ** 2, rel=0.15)
    # the samples lie on the surface
    from rankine.geometry.sampling import inside_mesh
    assert np.abs(inside_mesh(p, v, f)).max() < 1e-6


def test_open_mesh_is_sampled_without_gaps(tmp_path):
    """A box without its lid (non-watertight), written as STL and read back."""
    b = trimesh.creation.box(extents=[0.4, 0.3, 0.4])
    keep = b.face_normals[:, 1] < 0.5
    open_box = trimesh.Trimesh(b.vertices, b.faces[keep])
    assert not open_box.is_watertight
    path = tmp_path / "open.stl"
    open_box.export(path)
    from rankine.geometry.mesh import load_mesh
    v, f = load_mesh(path, "test")
    p = sample_surface(v, f, R)
    d = nn_spacing(p)
    assert d.max() <= R * 1.0001 and d.min() >= 0.5 * R
    top = p[:, 1] > 0.15 - 1e-6                               # only the rim of the walls at the open top
    assert np.all(np.abs(p[top][:, [0, 2]]).max(axis=1) >= 0.2 - 1e-6)


def _sphere_file(tmp_path, radius=0.15):
    m = trimesh.creation.icosphere(subdivisions=4, radius=radius)
    path = tmp_path / "ball.obj"
    m.export(path)
    return path, m.volume


def test_fluid_model_fills_a_closed_mesh(tmp_path):
    """Lattice sites inside a ball of radius 0.15 m at spacing 0.02 m: the count converges to the
    volume (measured: +14 % at spacing 0.04, +1.6 % at 0.02, -0.5 % at 0.01)."""
    path, volume = _sphere_file(tmp_path)
    scene = {"Configuration": {"particleRadius": 0.01, "boundaryHandlingMethod": 0},
             "FluidModels": [{"particleFile": str(path), "translation": [0.5, 0.5, 0.5],
                              "initialVelocity": [0.1, 0, 0]}]}
    sim = rankine.build(scene)
    x = sim.positions()
    assert sim.fluid.n * 0.02 ** 3 == pytest.approx(volume, rel=0.03)
    assert np.all(np.linalg.norm(x - 0.5, axis=1) < 0.15)
    assert np.allclose(sim.velocities(), [0.1, 0, 0])


def test_fluid_model_needs_a_closed_mesh(tmp_path):
    b = trimesh.creation.box(extents=[0.4, 0.3, 0.4])
    open_box = trimesh.Trimesh(b.vertices, b.faces[b.face_normals[:, 1] < 0.5])
    path = tmp_path / "open.obj"
    open_box.export(path)
    scene = {"Configuration": {"particleRadius": R}, "FluidModels": [{"particleFile": str(path)}]}
    with pytest.raises(SceneError, match="FluidModels.0.particleFile.*not closed"):
        rankine.build(scene)


def test_no_fluid_is_generated_inside_a_body(tmp_path):
    path, _ = _sphere_file(tmp_path)
    scene = {"Configuration": {"particleRadius": R, "boundaryHandlingMethod": 0},
             "FluidBlocks": [{"start": [0, 0, 0], "end": [0.6, 0.6, 0.6]}],
             "RigidBodies": [{"shape": "box", "translation": [0.3, 0.3, 0.3], "scale": [0.6, 0.6, 0.6], "isWall": True},
                             {"geometryFile": str(path), "translation": [0.3, 0.3, 0.3]}]}
    from rankine.scene.load import load_scene
    ld = load_scene(scene)
    sim = rankine.build(ld)
    x = sim.positions()
    dist = np.linalg.norm(x - 0.3, axis=1)
    assert dist.min() > 0.15 + R                              # outside the ball
    d, _ = cKDTree(sim.boundary_positions()).query(x)
    assert d.min() >= 1.2 * R * (1 - 1e-5)                    # FLUID_CLEARANCE_RADII from every sample
    assert any("not generated" in w for w in ld.warnings)
    # the block's other particles are all there: the tank (walls 2.2 r from the samples) lost none
    expected = (0.6 / (2 * R)) ** 3
    lost = expected - sim.fluid.n
    ball = 4 / 3 * math.pi * (0.15 + 1.2 * R) ** 3 / (2 * R) ** 3
    assert lost == pytest.approx(ball, rel=0.15)
