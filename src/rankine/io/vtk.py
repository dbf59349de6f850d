"""VTK XML unstructured grids (.vtu) through meshio, and ParaView .pvd collections that give each
frame its simulated time."""
from __future__ import annotations

from pathlib import Path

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


def write_pvd(path, entries: list[tuple[float, str]]) -> None:
    """A ParaView collection: (time [s], file name relative to the .pvd) per time step."""
    rows = "\n".join(f'    <DataSet timestep="{t:.9g}" part="0" file="{name}"/>' for t, name in entries)
    Path(path).write_text('<?xml version="1.0"?>\n<VTKFile type="Collection" version="0.1">\n  <Collection>\n'
                          f"{rows}\n  </Collection>\n</VTKFile>\n")


def write_series(path, entries: list[tuple[float, str]]) -> None:
    """ParaView's file-series index (``NAME.EXT.series``, JSON) for files a .pvd cannot list (PLY, OBJ,
    legacy VTK: a .pvd holds VTK XML files only): (time [s], file name relative to the index)."""
    import json

    files = [{"name": name, "time": float(f"{t:.9g}")} for t, name in entries]
    Path(path).write_text(json.dumps({"file-series-version": "1.0", "files": files}, indent=1) + "\n")


def read_pvd(path) -> list[tuple[float, str]]:
    """The (time, file) entries of a .pvd written by write_pvd (or ParaView); [] if unreadable."""
    import xml.etree.ElementTree as ET

    try:
        root = ET.parse(path).getroot()
    except (OSError, ET.ParseError):
        return []
    return [(float(d.get("timestep", "nan")), d.get("file", "")) for d in root.iter("DataSet")]
