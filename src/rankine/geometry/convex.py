"""Convex parts of a concave body, for MuJoCo's contacts (it collides convex shapes only).

``convex_parts(v, f)`` returns the vertex arrays of convex pieces whose union approximates the closed mesh
(v, f): CoACD (Wei et al. 2022, the ``coacd`` package, the 'bodies' extra) with a concavity threshold of
0.1 of the mesh's size, at most 16 parts of at most 64 vertices, a fixed seed; a closed mesh (after merging
its duplicate vertices) is decomposed as it is, another is remeshed first (CoACD's preprocessing, 10-15x
slower). A decomposition takes about 1 s for a closed torus of 800 triangles, so each result is kept on
disk under the mesh's hash (``$RANKINE_CACHE_DIR``, default ``~/.cache/rankine``, in ``convex/``) and read
back by later runs.
``is_concave(v, f)``: the convex hull holds more than 2 % more volume than the mesh.
"""
from __future__ import annotations

import hashlib
import os
from pathlib import Path

import numpy as np

PARAMS = {"threshold": 0.1, "max_convex_hull": 16, "resolution": 1000, "mcts_iterations": 50, "mcts_max_depth": 2,
          "mcts_nodes": 10, "max_ch_vertex": 64, "seed": 0}
CONCAVE_EXCESS = 0.02


def cache_dir() -> Path:
    root = os.environ.get("RANKINE_CACHE_DIR") or (Path.home() / ".cache" / "rankine")
    return Path(root) / "convex"


def is_concave(v: np.ndarray, f: np.ndarray) -> bool:
    import trimesh
    m = trimesh.Trimesh(np.asarray(v, float), np.asarray(f, np.int64), process=False)
    return bool(m.convex_hull.volume > (1.0 + CONCAVE_EXCESS) * abs(m.volume))


def convex_parts(v: np.ndarray, f: np.ndarray) -> list[np.ndarray]:
    from ..extras import require
    v, f = np.ascontiguousarray(v, np.float64), np.ascontiguousarray(f, np.int64)
    key = hashlib.sha1(v.tobytes() + f.tobytes() + repr(sorted(PARAMS.items())).encode()).hexdigest()
    path = cache_dir() / f"{key}.npz"
    if path.exists():
        with np.load(path) as d:
            return [d[f"part{k}"] for k in range(int(d["n"]))]
    coacd = require("coacd", "bodies")
    import trimesh
    m = trimesh.Trimesh(v, f)                                  # duplicate vertices merged
    coacd.set_log_level("error")
    parts = [np.asarray(p[0], np.float64) for p in coacd.run_coacd(
        coacd.Mesh(m.vertices, m.faces), preprocess_mode="off" if m.is_watertight else "on", **PARAMS)]
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(f".{os.getpid()}.tmp.npz")
        np.savez(tmp, n=len(parts), **{f"part{k}": p for k, p in enumerate(parts)})
        os.replace(tmp, path)
    except OSError:
        pass                     # a read-only cache only costs the next run the decomposition again
    return parts
