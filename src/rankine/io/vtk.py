"""VTK XML unstructured grids (.vtu) through meshio: ParaView opens them directly."""
from __future__ import annotations

import numpy as np


def write_points_vtu(path, points: np.ndarray, point_data: dict[str, np.ndarray]) -> None:
    import meshio

    pts = np.asarray(points, dtype=np.float32).reshape(-1, 3)
    cells = [("vertex", np.arange(len(pts), dtype=np.int64).reshape(-1, 1))]
    meshio.Mesh(pts, cells, point_data={k: np.asarray(v) for k, v in point_data.items()}).write(
        str(path), file_format="vtu", binary=True)


def write_meshes_vtu(path, meshes: list[tuple[np.ndarray, np.ndarray]]) -> None:
    """Several triangle meshes in one file, with a ``body`` point array."""
    import meshio

    if not meshes:
        return
    pts, tris, body, off = [], [], [], 0
    for k, (v, f) in enumerate(meshes):
        pts.append(np.asarray(v, np.float32)); tris.append(np.asarray(f, np.int64) + off)
        body.append(np.full(len(v), k, np.int32)); off += len(v)
    meshio.Mesh(np.concatenate(pts), [("triangle", np.concatenate(tris))],
                point_data={"body": np.concatenate(body)}).write(str(path), file_format="vtu", binary=True)
