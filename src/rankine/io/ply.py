"""Binary little-endian PLY point files (Blender, Houdini and MeshLab open them).

Vector attributes are written as separate scalar properties (velocity -> vx, vy, vz), since
PLY has no vector type (meshio's writer silently drops them).
"""
from __future__ import annotations

import numpy as np

_VEC_NAMES = {"velocity": ("vx", "vy", "vz")}


def write_ply(path, points: np.ndarray, attributes: dict[str, np.ndarray]) -> None:
    pts = np.asarray(points, dtype="<f4").reshape(-1, 3)
    n = len(pts)
    names, cols, types = ["x", "y", "z"], [pts[:, 0], pts[:, 1], pts[:, 2]], ["float"] * 3
    for name, arr in attributes.items():
        a = np.asarray(arr)
        if a.ndim == 2:
            sub = _VEC_NAMES.get(name, tuple(f"{name}_{c}" for c in "xyz"[: a.shape[1]]))
            for k, s in enumerate(sub):
                names.append(s); cols.append(a[:, k]); types.append("float")
        else:
            names.append(name); cols.append(a)
            types.append("int" if np.issubdtype(a.dtype, np.integer) else "float")
    dt = np.dtype([(nm, "<i4" if t == "int" else "<f4") for nm, t in zip(names, types)])
    rec = np.empty(n, dtype=dt)
    for nm, c in zip(names, cols):
        rec[nm] = c
    head = ["ply", "format binary_little_endian 1.0", f"element vertex {n}"]
    head += [f"property {t} {nm}" for nm, t in zip(names, types)] + ["end_header"]
    with open(path, "wb") as f:
        f.write(("\n".join(head) + "\n").encode())
        f.write(rec.tobytes())
