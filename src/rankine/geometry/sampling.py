"""Sampling of fluid volumes (lattice of spacing 2r) and of boundary surfaces (spacing about r)."""
from __future__ import annotations

import numpy as np

from .triangles import close_pairs, face_normals, facets, is_watertight, merge_vertices, parts, sorted_edges


def rotation_matrix(axis, angle: float) -> np.ndarray:
    """Rodrigues rotation about ``axis`` by ``angle`` radians."""
    a = np.asarray(axis, dtype=np.float64)
    nrm = np.linalg.norm(a)
    if nrm == 0 or angle == 0:
        return np.eye(3)
    a = a / nrm
    k = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + np.sin(angle) * k + (1 - np.cos(angle)) * k @ k


def lattice_box(lo, hi, spacing: float, anchor=(0, 0, 0)) -> np.ndarray:
    """Cubic lattice of the given spacing filling the box [lo, hi].

    Along each axis n = floor(extent / spacing) sites (at least one) are placed at spacing; the
    outer sites sit spacing/2 inside the faces (the particle 'cells' tile the box) at the face the
    axis is anchored to (``anchor`` -1: the low face, +1: the high face) or, with 0, the lattice is
    centred in the box (exactly spacing/2 inside both faces for an extent that is a multiple of the
    spacing).
    """
    lo = np.asarray(lo, dtype=np.float64)
    hi = np.asarray(hi, dtype=np.float64)
    ext = hi - lo
    if np.any(ext < 0):
        raise ValueError(f"box end {hi.tolist()} lies below its start {lo.tolist()}")
    n = np.maximum(np.floor(ext / spacing + 1e-6).astype(np.int64), 1)
    share = 0.5 * (1.0 + np.asarray(anchor, dtype=np.float64))      # of the leftover, below the lattice
    off = lo + 0.5 * spacing + share * (ext - n * spacing)
    axes = [off[k] + spacing * np.arange(n[k]) for k in range(3)]
    g = np.meshgrid(*axes, indexing="ij")
    return np.stack([a.ravel() for a in g], axis=1)


# Poisson-disk minimum distance as a fraction of the spacing: point-cloud-utils' maximal Poisson
# sampling at radius rho puts 0.65 / rho^2 points per unit area (measured on a sphere), so 0.8 gives
# about the square lattice's 1 / spacing^2; the Akinci volumes correct what remains.
POISSON_RADIUS = 0.8
# a planar facet narrower than this many spacings is sampled as part of the curved remainder
LATTICE_MIN_WIDTH = 4.0
POISSON_SEED = 1        # fixed: the same scene gives the same samples (point-cloud-utils' 0 means "the clock")


def sample_surface(vertices: np.ndarray, faces: np.ndarray, spacing: float, mode: str = "auto") -> np.ndarray:
    """Points on a triangle mesh's surface at about ``spacing`` apart (open meshes too).

    Coplanar, edge-connected triangles are grouped into planar facets; each facet at least
    LATTICE_MIN_WIDTH spacings wide gets a square lattice whose step divides the facet's extent
    exactly, so rectangular faces are sampled edge to edge (corners included) with no gaps. The
    rest (curved parts, thin strips) gets Poisson-disk samples (point-cloud-utils) at
    POISSON_RADIUS * spacing ('auto'); mode 'lattice' or 'poisson' samples everything one way.
    Points closer than half a spacing (shared edges between facets) are merged. When the mesh is
    made of several closed parts that overlap, samples buried inside another part are dropped.
    Planar meshes (boxes, walls) need numpy alone (triangles.py); point-cloud-utils is imported
    only for curved parts and for meshes of several parts.
    """
    v, f = merge_vertices(vertices, faces)
    pts, rest = _lattice_facets(v, f, spacing, mode)
    if len(rest):
        pts.append(_poisson(v, f[rest], POISSON_RADIUS * spacing))
    pts = np.concatenate(pts) if pts else np.zeros((0, 3))
    if len(pts) == 0:
        return pts
    a, b = close_pairs(pts, None, 0.5 * spacing)
    drop = np.zeros(len(pts), dtype=bool)
    # keep the lower index of each close pair (greedy, in index order)
    for k in np.lexsort((b, a)):
        if not drop[a[k]]:
            drop[b[k]] = True
    pts = pts[~drop]
    return _drop_buried(v, f, pts, spacing)


def _poisson(vertices, faces, radius: float) -> np.ndarray:
    import point_cloud_utils as pcu

    v = np.ascontiguousarray(vertices, dtype=np.float64)
    f = np.ascontiguousarray(faces, dtype=np.int32)
    tri = v[f]
    areas = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
    if areas.sum() <= 0:
        return np.zeros((0, 3))
    centre = (areas[:, None] * tri.mean(axis=1)).sum(axis=0, keepdims=True) / areas.sum()
    # a patch much smaller than one Poisson disk crashes point-cloud-utils (segfault, measured at
    # 1e-3 of the disk's area), one a little smaller makes it return a scalar: such a patch is one
    # sample at its area-weighted centre
    if areas.sum() < 0.05 * np.pi * radius ** 2:
        return centre
    fi, bc = pcu.sample_mesh_poisson_disk(v, f, num_samples=-1, radius=float(radius),
                                          random_seed=POISSON_SEED)
    fi, bc = np.atleast_1d(fi), np.asarray(bc).reshape(-1, 3)
    if fi.size == 0 or len(bc) != fi.size:
        return centre
    return np.asarray(pcu.interpolate_barycentric_coords(f, fi, bc, v)).reshape(-1, 3)


def _drop_buried(vertices, faces, pts: np.ndarray, spacing: float) -> np.ndarray:
    """Drop samples lying more than a quarter spacing inside another closed part of the mesh."""
    split = parts(faces)
    closed = [g for g in split if is_watertight(faces[g])]
    if len(split) < 2 or len(closed) < 1:
        return pts
    keep = np.ones(len(pts), dtype=bool)
    for g in closed:
        keep &= ~(inside_mesh(pts, vertices, faces[g]) < -0.25 * spacing)
    return pts[keep]


def inside_mesh(points: np.ndarray, vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Signed distance of points to a closed mesh (negative inside)."""
    import point_cloud_utils as pcu

    sd, _, _ = pcu.signed_distance_to_mesh(np.ascontiguousarray(points, dtype=np.float64),
                                           np.ascontiguousarray(vertices, dtype=np.float64),
                                           np.ascontiguousarray(faces, dtype=np.int32))
    return sd


def lattice_in_mesh(vertices: np.ndarray, faces: np.ndarray, spacing: float, invert: bool = False) -> np.ndarray:
    """The lattice sites of spacing ``spacing`` inside a closed mesh (outside it, within its bounding
    box, when ``invert``); the lattice is aligned with the mesh's bounding box like lattice_box."""
    lo, hi = np.min(vertices, axis=0), np.max(vertices, axis=0)
    x = lattice_box(lo, hi, spacing)
    sd = inside_mesh(x, vertices, faces)
    return x[sd > 0] if invert else x[sd < 0]


def _lattice_facets(vertices, faces, spacing: float, mode: str):
    """Lattice samples of the wide planar facets, and the faces left for Poisson sampling."""
    if mode == "poisson":
        return [], np.arange(len(faces))
    normals = face_normals(vertices, faces)
    groups = [list(g) for g in facets(vertices, faces, normals)]
    grouped = np.zeros(len(faces), dtype=bool)
    for g in groups:
        grouped[g] = True
    groups += [[k] for k in np.nonzero(~grouped)[0]]
    pts, rest = [], []
    for g in groups:
        tri = vertices[faces[g]]                      # (t, 3, 3)
        nrm = normals[g[0]]
        # lattice axis along a boundary edge of the facet (not a diagonal between its triangles)
        uniq, counts = np.unique(sorted_edges(faces[g])[0], axis=0, return_counts=True)
        a, b = uniq[np.argmax(counts == 1)] if np.any(counts == 1) else uniq[0]
        e = vertices[b] - vertices[a]
        length = np.linalg.norm(e)
        if not length > 1e-100:               # a collapsed facet (a body scaled to nothing): no samples
            continue
        u = e / length
        v = np.cross(nrm, u)
        o = tri[0, 0]
        uv = np.stack([(tri - o) @ u, (tri - o) @ v], axis=-1)   # (t, 3, 2)
        lo = uv.reshape(-1, 2).min(axis=0)
        hi = uv.reshape(-1, 2).max(axis=0)
        ext = hi - lo
        if mode == "auto" and ext.min() < LATTICE_MIN_WIDTH * spacing:
            rest.extend(g)
            continue
        n = np.maximum(np.ceil(ext / spacing - 1e-6).astype(np.int64), 1)
        step = np.where(ext > 0, ext / n, spacing)
        gu = lo[0] + step[0] * np.arange(n[0] + 1)
        gv = lo[1] + step[1] * np.arange(n[1] + 1)
        P = np.stack(np.meshgrid(gu, gv, indexing="ij"), axis=-1).reshape(-1, 2)
        inside = np.zeros(len(P), dtype=bool)
        tol = 1e-6 * max(float(ext.max()), spacing)
        for t in uv:
            a, b, c = t
            d = (b[1] - c[1]) * (a[0] - c[0]) + (c[0] - b[0]) * (a[1] - c[1])
            if abs(d) < 1e-30:
                continue
            l1 = ((b[1] - c[1]) * (P[:, 0] - c[0]) + (c[0] - b[0]) * (P[:, 1] - c[1])) / d
            l2 = ((c[1] - a[1]) * (P[:, 0] - c[0]) + (a[0] - c[0]) * (P[:, 1] - c[1])) / d
            l3 = 1 - l1 - l2
            edge = tol / max(np.linalg.norm(b - a), np.linalg.norm(c - b), np.linalg.norm(a - c))
            inside |= (l1 >= -edge) & (l2 >= -edge) & (l3 >= -edge)
        Q = P[inside]
        pts.append(o + Q[:, :1] * u + Q[:, 1:2] * v)
    return pts, np.asarray(rest, dtype=np.int64)
