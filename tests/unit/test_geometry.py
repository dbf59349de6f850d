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


# -- the numpy mesh operations (geometry/triangles.py) against trimesh and brute force ------------------

def test_close_pairs_match_brute_force():
    from rankine.geometry.triangles import close_pairs
    rng = np.random.default_rng(3)
    a = rng.uniform(0, 1, (700, 3))
    b = np.concatenate([rng.uniform(-0.2, 0.6, (500, 3)), a[:5] + 1e-12])   # exact near-duplicates too
    r = 0.07
    d2 = ((a[:, None, :] - b[None, :, :]) ** 2).sum(-1)
    ref = set(zip(*np.nonzero(d2 <= r * r)))
    i, j = close_pairs(a, b, r)
    assert set(zip(i.tolist(), j.tolist())) == {(int(p), int(q)) for p, q in ref} and len(i) == len(ref) > 100
    # within one set: each pair once, i < j, the same set as scipy's query_pairs (distance <= r)
    i, j = close_pairs(a, None, r)
    ref = cKDTree(a).query_pairs(r)
    assert set(zip(i.tolist(), j.tolist())) == ref and len(i) == len(ref) > 100 and np.all(i < j)
    assert len(close_pairs(a, a + 10.0, r)[0]) == 0                     # nothing near: empty, no error


@pytest.mark.parametrize("name", ["box", "cylinder", "hemisphere", "propeller"])
def test_mesh_operations_agree_with_trimesh(name):
    from rankine.geometry import triangles as T
    v, f = shapes.make(name, {})
    v = v * np.array([1.6, 1.0, 0.6]) + 0.3
    m = trimesh.Trimesh(v, f, process=True)
    mv, mf = T.merge_vertices(v, f)
    assert np.array_equal(mv, m.vertices) and np.array_equal(mf, m.faces)      # same order as trimesh
    np.testing.assert_allclose(T.face_normals(mv, mf), m.face_normals, atol=1e-12)
    assert T.is_watertight(mf) == m.is_watertight
    assert sorted(len(p) for p in T.parts(mf)) == sorted(len(p.faces) for p in m.split(only_watertight=False))
    mine = {tuple(sorted(g)) for g in T.facets(mv, mf)}
    theirs = {tuple(sorted(g)) for g in m.facets}
    if name in ("box", "cylinder"):                        # exactly planar facets: the same groups
        assert mine == theirs
    # every facet is coplanar and edge-connected, and planar caps / box faces are found
    n = T.face_normals(mv, mf)
    assert all(np.all(n[list(g)] @ n[g[0]] > 1 - 1e-9) for g in mine)
    assert len(mine) >= (6 if name == "box" else 1)


def test_obj_reader_polygons_negative_indices_and_errors(tmp_path):
    from rankine.geometry.mesh import GeometryError, load_mesh
    p = tmp_path / "quad.obj"
    p.write_text("# a square as one quad and a triangle with negative indices\nv 0 0 0\nv 1 0 0\nv 1 1 0\n"
                 "v 0 1 0\nvt 0 0\nvn 0 0 1\nf 1/1/1 2/1/1 3/1/1 4/1/1\nf -4 -2 -1\no ignored\n")
    v, f = load_mesh(p, "RigidBodies.0.geometryFile")
    assert v.shape == (4, 3) and f.tolist() == [[0, 1, 2], [0, 2, 3], [0, 2, 3]]
    bad = tmp_path / "bad.obj"
    bad.write_text("v 0 0 0\nv 1 0 0\nv 1 1 0\nf 1 2 7\n")
    with pytest.raises(GeometryError, match=r"RigidBodies.0.geometryFile: cannot read mesh .*bad.obj: line 4"):
        load_mesh(bad, "RigidBodies.0.geometryFile")
    bad.write_text("v 0 0 zero\n")
    with pytest.raises(GeometryError, match="line 1"):
        load_mesh(bad, "here")
    bad.write_text("v 0 0 0\n")
    with pytest.raises(GeometryError, match="no triangles"):
        load_mesh(bad, "here")


def test_box_scene_builds_without_trimesh_or_scipy():
    # the usual wall boxes are sampled with numpy alone: trimesh would add about 76 MB of resident memory
    import subprocess
    import sys
    code = ("import sys, rankine; rankine.build('dam_break', {'Configuration.particleRadius': 0.05}); "
            "print(sorted(m for m in ('trimesh', 'scipy', 'point_cloud_utils') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr[-2000:]
    assert out.stdout.strip().splitlines()[-1] == "[]"
