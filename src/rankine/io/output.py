"""Run-directory writers (callbacks of Simulation.run).

OUT/scene.json                 the resolved scene, every default filled in
OUT/stats.csv                  one row per step (columns: Simulation.stats_columns())
OUT/frames/particles_NNNNN.vtu frame k = the state at the first step end with t >= k / dataExportFPS
                               (frame 0 = the initial state); .bgeo / .ply beside it when enabled
OUT/frames/bodies_NNNNN.vtu    the body meshes posed at frame k's time (only with animated bodies)
OUT/boundary.vtu               the wall/obstacle meshes as placed (triangles)
OUT/boundary_particles.vtu     the Akinci boundary samples with their volumes
"""
from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np

from .bgeo import write_bgeo
from .ply import write_ply
from .vtk import write_meshes_vtu, write_points_vtu


def frame_arrays(sim) -> dict[str, np.ndarray]:
    f = sim.fluid
    return {spec.export: f.numpy(name) for name, spec in f.specs.items() if spec.export}


class FrameWriter:
    def __init__(self, out: Path, fps: float, vtk=True, bgeo=False, ply=False, attributes=("velocity", "density")):
        self.dir = Path(out) / "frames"
        self.fps = float(fps)
        self.vtk, self.bgeo, self.ply = vtk, bgeo, ply
        self.attributes = list(attributes)
        self.next_frame = 0
        self.written: list[Path] = []

    def _write(self, sim):
        self.dir.mkdir(parents=True, exist_ok=True)
        k = self.next_frame
        arrays = frame_arrays(sim)
        x = sim.positions()
        stem = self.dir / f"particles_{k:05d}"
        if self.vtk:
            write_points_vtu(stem.with_suffix(".vtu"), x, arrays)
            self.written.append(stem.with_suffix(".vtu"))
        sub = {a: arrays[a] for a in self.attributes if a in arrays}
        if self.bgeo:
            write_bgeo(stem.with_suffix(".bgeo"), x, sub)
        if self.ply:
            write_ply(stem.with_suffix(".ply"), x, sub)
        if sim.bodies:
            write_meshes_vtu(self.dir / f"bodies_{k:05d}.vtu", sim.bodies.posed_meshes(sim.t))
        self.next_frame += 1

    def on_start(self, sim):
        if sim.step_count == 0 and self.next_frame == 0:
            sim.refresh_density()
            self._write(sim)
        else:
            self.next_frame = int(math.floor(sim.t * self.fps + 1e-9)) + 1

    def on_step(self, sim, stats):
        if sim.t >= self.next_frame / self.fps - 1e-9:
            self._write(sim)


class StatsWriter:
    def __init__(self, out: Path):
        self.path = Path(out) / "stats.csv"
        self._f = None

    def on_start(self, sim):
        self.columns = sim.stats_columns()
        new = not self.path.exists() or self.path.stat().st_size == 0
        self._f = open(self.path, "a", newline="")
        self._w = csv.DictWriter(self._f, fieldnames=self.columns, extrasaction="ignore")
        if new:
            self._w.writeheader()

    def on_step(self, sim, stats):
        self._w.writerow({k: (f"{v:.9g}" if isinstance(v, float) else v) for k, v in stats.items()})
        self._f.flush()

    def on_end(self, sim):
        if self._f:
            self._f.close()
            self._f = None


def write_static(out: Path, sim) -> None:
    """scene.json, boundary.vtu and boundary_particles.vtu (written once per run directory)."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    if sim.scene is not None:
        resolved = sim.scene.scene.model_dump(mode="json", by_alias=True)
        (out / "scene.json").write_text(json.dumps(resolved, indent=2))
    write_meshes_vtu(out / "boundary.vtu", sim.meshes)
    b = sim.boundary.set
    if b.n:
        write_points_vtu(out / "boundary_particles.vtu", b.numpy("x"),
                         {"volume": b.numpy("volume"), "body": b.numpy("body")})


def standard_writers(out: Path, sim) -> list:
    cfg = sim.config
    attrs = [a.strip() for a in cfg.particleAttributes.split(";") if a.strip()]
    return [StatsWriter(out),
            FrameWriter(out, cfg.dataExportFPS, vtk=cfg.enableVTKExport, bgeo=cfg.enablePartioExport,
                        ply=cfg.enablePLYExport, attributes=attrs)]
