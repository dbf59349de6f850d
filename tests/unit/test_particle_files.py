"""FluidModels read from particle files: BGEO (plain and gzip, with partio's particle primitive), PLY, legacy VTK."""
from __future__ import annotations

import gzip
import json
import struct

import numpy as np
import pytest

import rankine
from rankine.geometry.sampling import rotation_matrix
from rankine.io.bgeo import read_bgeo, write_bgeo
from rankine.io.points import PointFileError, is_particle_file, read_points
from rankine.scene.load import SceneError

R = 0.02


def _grid(n=6, spacing=2 * R):
    g = np.arange(n) * spacing
    return np.array(np.meshgrid(g, g, g, indexing="ij")).reshape(3, -1).T.astype(np.float32)


def _partio_like(path, x, v):
    """A gzip-compressed classic BGEO as partio writes it: the points, then one particle primitive."""
    write_bgeo(path, x, {"velocity": v, "id": np.arange(len(x), dtype=np.int32)})
    raw = bytearray(path.read_bytes()[:-2])                 # drop the 00 ff trailer
    raw[13:17] = struct.pack(">i", 1)                       # nPrims = 1
    raw[33:37] = struct.pack(">i", 1)                       # nPrimAttrib = 1
    prim = struct.pack(">h", 7) + b"generic" + struct.pack(">hi", 1, 4) + b"\0" * 4   # attribute table
    prim += struct.pack(">i", 0x8000) + struct.pack(">i", len(x)) + b"\0" * (4 * len(x)) + b"\x00\xff"
    path.write_bytes(gzip.compress(bytes(raw) + prim))


def _scene(tmp_path, name, **model):
    scene = {"Configuration": {"particleRadius": R, "cflMethod": 0, "timeStepSize": 0.002, "gravitation": [0, -9.81, 0],
                               "boundaryHandlingMethod": 0},
             "Materials": [{"id": "Fluid"}],
             "RigidBodies": [{"shape": "box", "translation": [0, 0, 0], "scale": [2, 2, 2], "isWall": True}],
             "FluidModels": [{"particleFile": name, **model}]}
    p = tmp_path / "scene.json"
    p.write_text(json.dumps(scene))
    return p


def test_gzip_bgeo_with_a_particle_primitive_reads_its_points_and_velocities(tmp_path):
    x = _grid(3)
    v = np.tile(np.float32([0.5, -1.0, 0.25]), (len(x), 1))
    _partio_like(tmp_path / "p.bgeo", x, v)
    assert (tmp_path / "p.bgeo").read_bytes()[:2] == b"\x1f\x8b"
    pts, attrs = read_bgeo(tmp_path / "p.bgeo")
    np.testing.assert_array_equal(pts, x)
    np.testing.assert_array_equal(attrs["velocity"], v)
    np.testing.assert_array_equal(attrs["id"], np.arange(len(x)))


def test_particle_file_is_placed_as_splishsplash_places_it(tmp_path):
    x = _grid(6) - 0.1
    v = np.tile(np.float32([1.0, 0.0, 0.0]), (len(x), 1))
    _partio_like(tmp_path / "fluid.bgeo", x, v)
    t, axis, angle, scale = [0.1, -0.2, 0.05], [0, 1, 0], np.pi / 2, [1.0, 1.0, 1.0]
    sim = rankine.build(str(_scene(tmp_path, "fluid.bgeo", translation=t, rotationAxis=axis, rotationAngle=angle,
                                   scale=scale, initialVelocity=[0, 0.5, 0])))
    Rm = rotation_matrix(axis, angle)
    want_x = (x.astype(np.float64) * scale) @ Rm.T + t
    want_v = v.astype(np.float64) @ Rm.T + [0, 0.5, 0]          # (1, 0, 0) turned about y by 90 deg: (0, 0, -1)
    from scipy.spatial import cKDTree
    d, k = cKDTree(want_x).query(sim.positions())             # the simulation orders particles its own way
    assert d.max() < 1e-6 and len(set(k)) == len(want_x)
    np.testing.assert_allclose(sim.velocities(), want_v[k], atol=1e-6)
    np.testing.assert_allclose(want_v[0], [0, 0.5, -1], atol=1e-12)


def test_a_file_denser_than_the_particle_radius_is_thinned_to_it(tmp_path):
    x = _grid(12, spacing=R)                                    # half the spacing 2r: 8x the particles per volume
    _partio_like(tmp_path / "dense.bgeo", x, np.zeros_like(x))
    loaded = rankine.load_scene(str(_scene(tmp_path, "dense.bgeo")))
    sim = rankine.build(loaded)
    assert sim.fluid.n == 6 ** 3
    assert any("thinned from 1,728 to 216 particles" in w for w in loaded.warnings), loaded.warnings
    sim.refresh_density()
    inner = np.all(np.abs(sim.positions() - sim.positions().mean(0)) < 2.5 * R, axis=1)
    assert abs(np.median(sim.densities()[inner]) / 1000.0 - 1) < 0.05      # a lattice at spacing 2r


def test_ply_point_cloud_and_legacy_vtk_points(tmp_path):
    x = _grid(2).astype(np.float64)
    v = np.arange(len(x) * 3, dtype=np.float64).reshape(-1, 3) / 10
    ply = tmp_path / "c.ply"
    ply.write_text("ply\nformat ascii 1.0\nelement vertex 8\nproperty float x\nproperty float y\nproperty float z\n"
                   "property float vx\nproperty float vy\nproperty float vz\nend_header\n"
                   + "".join(" ".join(f"{c:.6g}" for c in (*p, *q)) + "\n" for p, q in zip(x, v)))
    assert is_particle_file(ply)
    px, pv = read_points(ply)
    np.testing.assert_allclose(px, x, atol=1e-7)
    np.testing.assert_allclose(pv, v, atol=1e-7)
    mesh = tmp_path / "m.ply"
    mesh.write_text("ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
                    "element face 1\nproperty list uchar int vertex_indices\nend_header\n"
                    "0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n")
    assert not is_particle_file(mesh)                           # a PLY with faces is a mesh to fill
    asc = tmp_path / "a.vtk"
    asc.write_text("# vtk DataFile Version 3.0\npoints\nASCII\nDATASET POLYDATA\nPOINTS 8 float\n"
                   + " ".join(f"{c:.6g}" for c in x.ravel()) + "\n")
    np.testing.assert_allclose(read_points(asc)[0], x, atol=1e-7)
    binf = tmp_path / "b.vtk"
    binf.write_bytes(b"# vtk DataFile Version 3.0\npoints\nBINARY\nDATASET UNSTRUCTURED_GRID\nPOINTS 8 double\n"
                     + x.astype(">f8").tobytes() + b"\n")
    np.testing.assert_array_equal(read_points(binf)[0], x)


@pytest.mark.parametrize("content, message", [(b"not a particle file", "not a classic BGEO"),
                                              (None, "particle file not found")])
def test_bad_particle_file_is_a_scene_error_naming_the_key(tmp_path, content, message):
    if content is not None:
        (tmp_path / "bad.bgeo").write_bytes(content)
    loaded = rankine.load_scene(str(_scene(tmp_path, "bad.bgeo")))
    with pytest.raises(SceneError, match=rf"FluidModels\.0\.particleFile: .*{message}"):
        rankine.build(loaded)


def test_truncated_vtk_is_refused(tmp_path):
    f = tmp_path / "t.vtk"
    f.write_text("# vtk DataFile Version 3.0\npoints\nASCII\nDATASET POLYDATA\nPOINTS 8 float\n0 0 0\n")
    with pytest.raises(PointFileError, match="truncated POINTS"):
        read_points(f)
