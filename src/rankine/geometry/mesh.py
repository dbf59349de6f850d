"""Loading and placing boundary meshes (OBJ read here, PLY, STL and the rest through trimesh)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from .sampling import rotation_matrix
from .triangles import face_normals, load_obj


class GeometryError(ValueError):
    """A mesh file is missing, unreadable or empty."""


def load_mesh(path: Path, where: str):
    path = Path(path)
    if not path.is_file():
        raise GeometryError(f"{where}: mesh file not found: {path}")
    try:
        if path.suffix.lower() == ".obj":
            v, f = load_obj(path)
        else:
            import trimesh

            m = trimesh.load(str(path), force="mesh", process=False)
            if not hasattr(m, "faces"):
                raise ValueError("no triangle mesh in the file")
            v, f = np.asarray(m.vertices, dtype=np.float64), np.asarray(m.faces, dtype=np.int64)
    except Exception as exc:
        raise GeometryError(f"{where}: cannot read mesh {path}: {exc}") from None
    if len(f) == 0:
        raise GeometryError(f"{where}: mesh {path} has no triangles")
    if not np.all(np.isfinite(v)):
        raise GeometryError(f"{where}: mesh {path} has non-finite vertex coordinates")
    return v, f


def place(vertices: np.ndarray, translation, scale, axis, angle: float) -> np.ndarray:
    """SPlisHSPlasH's placement: x' = R (S x) + t."""
    R = rotation_matrix(axis, angle)
    scaled = np.asarray(vertices) * np.asarray(scale, dtype=np.float64)
    return scaled @ R.T + np.asarray(translation, dtype=np.float64)


def offset_surface(vertices: np.ndarray, faces: np.ndarray, distance: float) -> np.ndarray:
    """Move every vertex so that each incident face plane moves by ``distance`` along its normal.

    For each vertex the displacement d solves n_f . d = distance for its distinct incident face
    normals in the least-squares sense (exact at box corners and on flat parts, about distance * n
    on smooth parts), capped at 3 |distance|. Positive distance moves along the outward normals.
    """
    if distance == 0:
        return np.asarray(vertices, dtype=np.float64)
    out = np.array(vertices, dtype=np.float64)
    fn = face_normals(out, np.asarray(faces))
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
