"""Loading and placing boundary meshes (OBJ, PLY, STL through trimesh)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from .sampling import rotation_matrix


class GeometryError(ValueError):
    """A mesh file is missing, unreadable or empty."""


def load_mesh(path: Path, where: str):
    import trimesh

    path = Path(path)
    if not path.is_file():
        raise GeometryError(f"{where}: mesh file not found: {path}")
    try:
        m = trimesh.load(str(path), force="mesh", process=False)
    except Exception as exc:
        raise GeometryError(f"{where}: cannot read mesh {path}: {exc}") from None
    if not hasattr(m, "faces") or len(m.faces) == 0:
        raise GeometryError(f"{where}: mesh {path} has no triangles")
    v = np.asarray(m.vertices, dtype=np.float64)
    if not np.all(np.isfinite(v)):
        raise GeometryError(f"{where}: mesh {path} has non-finite vertex coordinates")
    return v, np.asarray(m.faces, dtype=np.int64)


def place(vertices: np.ndarray, translation, scale, axis, angle: float) -> np.ndarray:
    """SPlisHSPlasH's placement: x' = R (S x) + t."""
    R = rotation_matrix(axis, angle)
    return (np.asarray(vertices) * np.asarray(scale, dtype=np.float64)) @ R.T + np.asarray(translation, dtype=np.float64)


def box_mesh(lo, hi):
    """Closed axis-aligned box as (vertices, faces), outward normals."""
    import trimesh

    lo = np.asarray(lo, dtype=np.float64)
    hi = np.asarray(hi, dtype=np.float64)
    b = trimesh.creation.box(extents=hi - lo)
    return np.asarray(b.vertices) + 0.5 * (lo + hi), np.asarray(b.faces)


def offset_surface(vertices: np.ndarray, faces: np.ndarray, distance: float) -> np.ndarray:
    """Move every vertex so that each incident face plane moves by ``distance`` along its normal.

    For each vertex the displacement d solves n_f . d = distance for its distinct incident face
    normals in the least-squares sense (exact at box corners and on flat parts, about distance * n
    on smooth parts), capped at 3 |distance|. Positive distance moves along the outward normals.
    """
    import trimesh

    if distance == 0:
        return np.asarray(vertices, dtype=np.float64)
    m = trimesh.Trimesh(vertices=vertices, faces=faces, process=False)
    fn = np.asarray(m.face_normals)
    out = np.array(m.vertices, dtype=np.float64)
    incident = [[] for _ in range(len(out))]
    for fi, tri in enumerate(np.asarray(faces)):
        for vi in tri:
            incident[vi].append(fi)
    for vi, fl in enumerate(incident):
        if not fl:
            continue
        N = np.unique(np.round(fn[fl], 6), axis=0)
        d = np.linalg.lstsq(N, np.full(len(N), distance), rcond=None)[0]
        lim = 3.0 * abs(distance)
        nd = np.linalg.norm(d)
        if nd > lim:
            d *= lim / nd
        out[vi] += d
    return out
