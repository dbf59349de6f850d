"""Particle files read as fluid (``FluidModels`` with a ``particleFile`` of points, as SPlisHSPlasH reads them).

* BGEO: classic Houdini v5, plain or gzip-compressed (SPlisHSPlasH's ``data/models/*.bgeo``; ``io/bgeo.py``);
  its ``velocity`` (or ``v``) point attribute, when present, is the particles' initial velocity.
* PLY: a point cloud (a PLY that has vertices and no faces; a PLY with faces is a mesh to fill), ASCII or
  binary, read with trimesh; ``vx, vy, vz`` vertex properties, when present, are the initial velocity.
* VTK: legacy ``.vtk`` files (POLYDATA or UNSTRUCTURED_GRID), ASCII or BINARY, their POINTS.
"""
from __future__ import annotations

import re
from pathlib import Path

import numpy as np

BGEO_SUFFIXES = (".bgeo", ".bhclassic")


class PointFileError(ValueError):
    """A particle file that cannot be read (the message names the file and the problem)."""


def is_particle_file(path: Path) -> bool:
    """Whether ``path`` holds particles (BGEO, legacy VTK, a PLY without faces) rather than a mesh to fill."""
    suffix = Path(path).suffix.lower()
    if suffix in BGEO_SUFFIXES or suffix == ".vtk":
        return True
    if suffix == ".ply" and Path(path).is_file():
        head = _ply_header(Path(path))
        faces = re.search(rb"^element\s+face\s+(\d+)", head, re.M)
        return faces is None or int(faces.group(1)) == 0
    return False


def read_points(path: Path) -> tuple[np.ndarray, np.ndarray | None]:
    """The positions [m] (n x 3, float64) and, when the file has them, the velocities [m/s] of a particle file."""
    path = Path(path)
    if not path.is_file():
        raise PointFileError(f"particle file not found: {path}")
    suffix = path.suffix.lower()
    try:
        if suffix in BGEO_SUFFIXES:
            from .bgeo import read_bgeo
            x, attrs = read_bgeo(path)
            v = attrs.get("velocity", attrs.get("v"))
            v = np.asarray(v, np.float64) if v is not None and np.ndim(v) == 2 and np.shape(v)[1] == 3 else None
        elif suffix == ".ply":
            x, v = _read_ply(path)
        elif suffix == ".vtk":
            x, v = _read_vtk(path), None
        else:
            raise PointFileError(f"{path}: not a particle file (BGEO, PLY or legacy VTK)")
    except PointFileError:
        raise
    except (OSError, ValueError, KeyError, IndexError, EOFError) as exc:
        raise PointFileError(f"cannot read particle file {path}: {exc}") from None
    x = np.asarray(x, np.float64).reshape(-1, 3)
    if len(x) == 0:
        raise PointFileError(f"particle file {path} holds no particles")
    if not np.isfinite(x).all() or (v is not None and not np.isfinite(v).all()):
        raise PointFileError(f"particle file {path} has non-finite positions or velocities")
    return x, v


def _ply_header(path: Path) -> bytes:
    with open(path, "rb") as f:
        head = f.read(4096)
    if not head.startswith(b"ply"):
        raise PointFileError(f"{path}: not a PLY file")
    return head.split(b"end_header", 1)[0]


def _read_ply(path: Path):
    import trimesh
    cloud = trimesh.load(str(path), process=False)
    x = np.asarray(cloud.vertices, np.float64)
    v = None
    props = getattr(cloud, "metadata", {}).get("_ply_raw", {}).get("vertex", {}).get("data")
    names = (props.keys() if isinstance(props, dict) else getattr(getattr(props, "dtype", None), "names", None)) or ()
    if all(k in names for k in ("vx", "vy", "vz")):
        v = np.stack([np.asarray(props[k]).reshape(-1) for k in ("vx", "vy", "vz")], axis=1).astype(np.float64)
    return x, v


_VTK_TYPES = {"float": ">f4", "double": ">f8", "int": ">i4", "unsigned_int": ">u4", "short": ">i2", "long": ">i8"}


def _read_vtk(path: Path) -> np.ndarray:
    buf = path.read_bytes()
    lines = buf.split(b"\n", 4)
    if len(lines) < 5 or not lines[0].startswith(b"# vtk DataFile"):
        raise PointFileError(f"{path}: not a legacy VTK file (no '# vtk DataFile' header)")
    binary = lines[2].strip().upper() == b"BINARY"
    m = re.search(rb"^POINTS\s+(\d+)\s+(\w+)\s*\n", buf, re.M)
    if m is None:
        raise PointFileError(f"{path}: no POINTS section")
    n, typ = int(m.group(1)), m.group(2).decode().lower()
    if typ not in _VTK_TYPES:
        raise PointFileError(f"{path}: POINTS of type {typ} are not supported")
    start = m.end()
    if binary:
        dt = np.dtype(_VTK_TYPES[typ])
        if len(buf) < start + 3 * n * dt.itemsize:
            raise PointFileError(f"{path}: truncated POINTS ({n} announced)")
        return np.frombuffer(buf, dt, 3 * n, start).astype(np.float64).reshape(n, 3)
    words = buf[start:].split(None, 3 * n)
    if len(words) < 3 * n:
        raise PointFileError(f"{path}: truncated POINTS ({n} announced)")
    return np.array([float(w) for w in words[:3 * n]], np.float64).reshape(n, 3)
