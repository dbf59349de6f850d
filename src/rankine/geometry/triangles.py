"""The few triangle-mesh operations the samplers need, in numpy alone.

trimesh imports scipy, networkx, Pillow, meshio and rich on its own import: about 76 MB of resident
memory and 0.5 s that a simulation process would carry for its whole run (measured with
``ru_maxrss`` after ``import numpy`` against ``import numpy, trimesh``). So the boxes, OBJ files and
planar walls of the usual scenes are read, merged and sampled here; trimesh and point-cloud-utils
are imported only for what this module does not do (other mesh formats, the curved procedural
shapes, Poisson sampling of curved surfaces, inside tests).

Conventions follow trimesh's ``process=True`` (so a mesh gives the same samples either way):
vertices closer than 1e-8 in every coordinate (rounded to 8 decimals) are merged, unreferenced
vertices dropped, the survivors kept in the order of their first appearance.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

MERGE_DIGITS = 8          # trimesh's tol.merge = 1e-8
PARALLEL_COS = 1.0 - 1e-10  # adjacent faces whose unit normals agree to this are one planar facet


class ObjError(ValueError):
    """An OBJ file line that cannot be read."""


def load_obj(path: Path):
    """(vertices, faces) of a Wavefront OBJ file: ``v`` lines and ``f`` lines (indices 1-based or
    negative, ``v/vt/vn`` forms, polygons split into fans); every other line is ignored."""
    verts, faces = [], []
    with open(path, encoding="utf-8", errors="replace") as fh:
        for lineno, line in enumerate(fh, 1):
            parts = line.split()
            if not parts:
                continue
            try:
                if parts[0] == "v":
                    verts.append([float(c) for c in parts[1:4]])
                    if len(verts[-1]) != 3:
                        raise ValueError("a vertex needs 3 coordinates")
                elif parts[0] == "f":
                    idx = [int(c.split("/")[0]) for c in parts[1:]]
                    if len(idx) < 3:
                        raise ValueError("a face needs at least 3 vertices")
                    idx = [k - 1 if k > 0 else len(verts) + k for k in idx]
                    if min(idx) < 0 or max(idx) >= len(verts):
                        raise ValueError("a face refers to a vertex not defined before it")
                    faces += [[idx[0], idx[k], idx[k + 1]] for k in range(1, len(idx) - 1)]
            except ValueError as exc:
                raise ObjError(f"line {lineno}: {exc} ({line.strip()[:60]!r})") from None
    return np.asarray(verts, dtype=np.float64).reshape(-1, 3), np.asarray(faces, dtype=np.int64).reshape(-1, 3)


def merge_vertices(vertices: np.ndarray, faces: np.ndarray):
    """Merge coincident vertices (trimesh's ``process=True``): returns (vertices, faces)."""
    v = np.asarray(vertices, dtype=np.float64)
    f = np.asarray(faces, dtype=np.int64)
    if len(f) == 0:
        return v[:0], f
    used = np.zeros(len(v), dtype=bool)
    used[f] = True
    ref = np.nonzero(used)[0]
    key = np.round(v[ref] * 10.0 ** MERGE_DIGITS).astype(np.int64)
    _, first, inverse = np.unique(key, axis=0, return_index=True, return_inverse=True)
    order = np.argsort(first)                     # the unique rows in order of first appearance
    rank = np.empty_like(order)
    rank[order] = np.arange(len(order))
    new = np.zeros(len(v), dtype=np.int64)
    new[ref] = rank[inverse.ravel()]
    return v[ref[first[order]]], new[f]


def face_normals(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Unit normals (right-handed winding); zero for degenerate triangles."""
    t = vertices[faces]
    n = np.cross(t[:, 1] - t[:, 0], t[:, 2] - t[:, 0])
    norm = np.linalg.norm(n, axis=1)
    return np.divide(n, norm[:, None], out=np.zeros_like(n), where=norm[:, None] > 0)


def sorted_edges(faces: np.ndarray):
    """(sorted vertex pairs of every face edge, the face of each), three per face."""
    e = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    return np.sort(e, axis=1), np.tile(np.arange(len(faces)), 3)


def face_adjacency(faces: np.ndarray) -> np.ndarray:
    """(m, 2) pairs of faces sharing an edge."""
    e, owner = sorted_edges(faces)
    order = np.lexsort((e[:, 1], e[:, 0]))
    e, owner = e[order], owner[order]
    same = np.all(e[1:] == e[:-1], axis=1)
    return np.stack([owner[:-1][same], owner[1:][same]], axis=1)


def components(n: int, pairs: np.ndarray) -> np.ndarray:
    """Connected-component label of each of n nodes joined by ``pairs``: the smallest node of its
    component (min-label propagation with pointer jumping)."""
    label = np.arange(n)
    if len(pairs) == 0:
        return label
    a, b = pairs[:, 0], pairs[:, 1]
    while True:
        m = np.minimum(label[a], label[b])
        new = label.copy()
        np.minimum.at(new, a, m)
        np.minimum.at(new, b, m)
        while True:                               # jump to the root of every chain
            nxt = new[new]
            if np.array_equal(nxt, new):
                break
            new = nxt
        if np.array_equal(new, label):
            return label
        label = new


def _groups(label: np.ndarray, min_len: int = 1) -> list[np.ndarray]:
    """The nodes of each label, ascending, groups ordered by their smallest node."""
    order = np.argsort(label, kind="stable")
    cuts = np.nonzero(np.diff(label[order]))[0] + 1
    groups = [g for g in np.split(order, cuts) if len(g) >= min_len]
    return sorted(groups, key=lambda g: g[0])


def facets(vertices: np.ndarray, faces: np.ndarray, normals: np.ndarray | None = None) -> list[np.ndarray]:
    """Groups (two faces or more) of edge-connected coplanar faces, as face indices."""
    if normals is None:
        normals = face_normals(vertices, faces)
    adj = face_adjacency(faces)
    if len(adj):
        adj = adj[np.einsum("ij,ij->i", normals[adj[:, 0]], normals[adj[:, 1]]) > PARALLEL_COS]
    return _groups(components(len(faces), adj), min_len=2)


def is_watertight(faces: np.ndarray) -> bool:
    """Every edge shared by exactly two faces (a closed surface)."""
    if len(faces) == 0:
        return False
    e, _ = sorted_edges(np.asarray(faces))
    _, counts = np.unique(e, axis=0, return_counts=True)
    return bool(np.all(counts == 2))


def parts(faces: np.ndarray) -> list[np.ndarray]:
    """The edge-connected parts of a mesh, as face indices."""
    return _groups(components(len(faces), face_adjacency(faces)))


def box(lo, hi):
    """Closed axis-aligned box [lo, hi] as (vertices, faces): 8 corners (corner k has x, y, z from the
    bits 4, 2, 1 of k), 12 triangles with outward normals, in trimesh.creation.box's order (so that
    a box samples the same either way)."""
    lo, hi = np.asarray(lo, dtype=np.float64), np.asarray(hi, dtype=np.float64)
    corner = np.array([[(k >> 2) & 1, (k >> 1) & 1, k & 1] for k in range(8)], dtype=np.float64)
    v = lo + corner * (hi - lo)
    f = np.array([[1, 3, 0], [4, 1, 0], [0, 3, 2], [2, 4, 0], [1, 7, 3], [5, 1, 4],
                  [5, 7, 1], [3, 7, 2], [6, 4, 2], [2, 7, 6], [6, 5, 4], [7, 5, 6]])
    return v, f


def close_pairs(a: np.ndarray, b: np.ndarray | None, radius: float):
    """(i, j) with |a_i - b_j| <= radius (b None: pairs i < j within a), through a grid of cells of
    size ``radius``: the points of a, in cell order, visit the 27 cells around theirs one cell slot
    at a time, so the memory is a few arrays of len(a), never the candidate pairs."""
    a = np.asarray(a, dtype=np.float64)
    same = b is None
    b = a if same else np.asarray(b, dtype=np.float64)
    if len(a) == 0 or len(b) == 0:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    # one empty cell of margin on every side, so a neighbour cell's key is the cell's key plus a constant
    lo = np.minimum(a.min(axis=0), b.min(axis=0)) - radius
    dims = np.floor((np.maximum(a.max(axis=0), b.max(axis=0)) - lo) / radius).astype(np.int64) + 3

    def key(x):
        c = np.floor((x - lo) / radius).astype(np.int64)
        return (c[:, 0] * dims[1] + c[:, 1]) * dims[2] + c[:, 2]

    kb = key(b)
    order = np.argsort(kb, kind="stable")
    cells, first, count = np.unique(kb[order], return_index=True, return_counts=True)
    ka = kb if same else key(a)
    a_order = order if same else np.argsort(ka, kind="stable")
    ka = ka[a_order]
    r2 = radius * radius
    out_i, out_j = [np.zeros(0, np.int64)], [np.zeros(0, np.int64)]
    for ox in (-1, 0, 1):
        for oy in (-1, 0, 1):
            for oz in (-1, 0, 1):
                q = ka + (ox * dims[1] + oy) * dims[2] + oz
                pos = np.minimum(np.searchsorted(cells, q), len(cells) - 1)
                hit = cells[pos] == q
                idx, s0, n = a_order[hit], first[pos[hit]], count[pos[hit]]
                slot = 0
                while len(idx):
                    j = order[s0 + slot]
                    d = a[idx] - b[j]
                    near = np.einsum("ij,ij->i", d, d) <= r2
                    if same:
                        near &= idx < j
                    out_i.append(idx[near])
                    out_j.append(j[near])
                    slot += 1
                    more = n > slot
                    idx, s0, n = idx[more], s0[more], n[more]
    return np.concatenate(out_i), np.concatenate(out_j)
