"""Surface meshes of the fluid per frame, with splashsurf (pysplashsurf): ``rankine surface OUT``.

The defaults are splashsurf's recommended quality settings (its README): SPH smoothing length
2 r (kernel support 4 r, as in the simulation), marching-cubes cells of 0.5 r, iso-surface at 0.6
of the rest colour field, weighted Laplacian mesh smoothing (Loeschner et al. 2023) for 25
iterations with mesh clean-up, normals smoothed 10 times. The particle radius is the run's. The
velocity, the density (and, when the run has it, the vorticity) are SPH-interpolated to the
vertices, so a renderer can colour or motion-blur the surface.

OUT/surface/surface_NNNNN.ply   binary PLY (Blender, Houdini, MeshLab): vertices with nx ny nz,
                                vx vy vz, speed, density (and wx wy wz); triangles
             .obj               (--format obj) vertices, normals, triangles (OBJ has no other data)
             .vtk / .vtu        (--format vtk|vtu) legacy VTK 4.2 / XML (ParaView), all arrays
OUT/surface/surface.pvd         (vtu) ParaView collection of the meshes with their simulated times
OUT/surface/surface.FMT.series  (ply, obj, vtk) the same as ParaView's file-series index (a .pvd lists VTK XML only)
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..io.output import atomic
from ..io.vtk import write_pvd, write_series
from .rundir import RunDir, RunDirError

FORMATS = ("ply", "obj", "vtk", "vtu")


@dataclass(frozen=True)
class SurfaceParams:
    smoothing_length: float = 2.0      # in particle radii (support 2x this)
    cube_size: float = 0.5             # in particle radii
    iso: float = 0.6                   # iso value of the normalised colour field
    smoothing_iters: int = 25          # weighted Laplacian mesh smoothing
    normals_iters: int = 10


def reconstruct(x: np.ndarray, radius: float, attributes: dict[str, np.ndarray] | None = None,
                params: SurfaceParams = SurfaceParams(), rest_density: float = 1000.0):
    """(vertices, triangles, {name: per-vertex array}) of the fluid surface around particles x."""
    from ..extras import require

    pysplashsurf = require("pysplashsurf", "surface")

    x = np.ascontiguousarray(x, dtype=np.float64)
    attrs = {k: np.ascontiguousarray(v, dtype=np.float64) for k, v in (attributes or {}).items()}
    if len(x) < 4:
        return np.zeros((0, 3)), np.zeros((0, 3), int), {}
    mesh, _ = pysplashsurf.reconstruction_pipeline(
        x, attributes_to_interpolate=attrs or None, particle_radius=float(radius), rest_density=rest_density,
        smoothing_length=params.smoothing_length, cube_size=params.cube_size, iso_surface_threshold=params.iso,
        mesh_cleanup=True, mesh_smoothing_weights=True, mesh_smoothing_iters=params.smoothing_iters,
        compute_normals=True, normals_smoothing_iters=params.normals_iters, subdomain_grid=True)
    v = np.asarray(mesh.mesh.vertices, float)
    f = np.asarray(mesh.mesh.triangles, np.int64)
    data = {k: np.asarray(a) for k, a in mesh.point_attributes.items()}
    return v, f, data


def write_mesh(path: Path, v, f, data: dict[str, np.ndarray], fmt: str) -> None:
    """Write a triangle mesh with per-vertex arrays (vectors split into x/y/z for PLY, which
    meshio would otherwise drop; OBJ keeps only normals)."""
    import meshio

    cells = [("triangle", np.asarray(f, np.int32 if fmt == "ply" else np.int64))]
    if fmt == "ply":
        pd = {}
        for name, a in data.items():
            a = np.asarray(a, np.float32)
            if a.ndim == 2:
                prefix = {"normals": "n", "velocity": "v", "vorticity": "w"}.get(name, name)
                for c, axis in enumerate("xyz"):
                    pd[f"{prefix}{axis}"] = a[:, c]
            else:
                pd[name] = a
        meshio.Mesh(np.asarray(v, np.float32), cells, point_data=pd).write(path, file_format="ply", binary=True)
    elif fmt == "obj":
        pd = {"obj:vn": np.asarray(data["normals"], float)} if "normals" in data else {}
        meshio.Mesh(np.asarray(v, float), cells, point_data=pd).write(path, file_format="obj")
    else:
        pd = {k: np.asarray(a, np.float32) for k, a in data.items()}
        meshio.Mesh(np.asarray(v, np.float32), cells, point_data=pd).write(
            path, file_format="vtk42" if fmt == "vtk" else "vtu", **({"binary": True} if fmt == "vtk" else {}))


def surface_path(run: RunDir, index: int, fmt: str = "ply") -> Path:
    return run.path / "surface" / f"surface_{index:05d}.{fmt}"


def surface_run(out, fmt: str = "ply", frames: str | None = None, params: SurfaceParams = SurfaceParams(),
                progress=None, skip_existing: bool = False) -> list[Path]:
    """Reconstruct every selected frame of run directory ``out``; returns the mesh files."""
    if fmt not in FORMATS:
        raise RunDirError(f"--format {fmt!r}: choose one of {', '.join(FORMATS)}")
    run = RunDir(out)
    chosen = run.select(frames)
    rho0 = float((run.scene.get("Materials") or [{}])[0].get("density0", 1000.0))
    d = run.path / "surface"
    d.mkdir(exist_ok=True)
    written, index = [], []
    for fr in (progress(chosen) if progress else chosen):
        path = surface_path(run, fr.index, fmt)
        if not (skip_existing and path.exists()):
            x, arrays = run.read_points(fr)
            attrs = {k: arrays[k] for k in ("velocity", "vorticity", "density") if k in arrays}
            v, f, data = reconstruct(x, run.radius, attrs, params, rho0)
            if "velocity" in data:
                data["speed"] = np.linalg.norm(data["velocity"], axis=1)
            with atomic(path) as tmp:
                write_mesh(tmp, v, f, data, fmt)
        written.append(path)
        index.append((fr.time, path.name))
    if fmt == "vtu":
        with atomic(d / "surface.pvd") as tmp:
            write_pvd(tmp, index)
    else:
        with atomic(d / f"surface.{fmt}.series") as tmp:
            write_series(tmp, index)
    return written
