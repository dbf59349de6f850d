"""Run-directory writers (callbacks of Simulation.run).

OUT/scene.json                 the resolved scene, every default filled in
OUT/stats.csv                  one row per step (columns: Simulation.stats_columns())
OUT/frames/particles_NNNNN.vtu frame k = the state at the first step end with t >= k / dataExportFPS
                               (frame 0 = the initial state); .bgeo / .ply beside it when enabled
OUT/frames/bodies_NNNNN.vtu    the body meshes posed at frame k's time (only with animated bodies)
OUT/bodies.csv                 per frame, every rigid body's pose and velocity: time, body (its index in
                               RigidBodies), x, y, z (its translation point, moved) [m], qw, qx, qy, qz
                               (orientation), vx, vy, vz [m/s], wx, wy, wz [rad/s]
OUT/sensors.csv                one row per step with the scene's PressureSensors: time [s], then each sensor's
                               reading [Pa] under its name
OUT/frames/particles.pvd       ParaView collection of the frames with their simulated times
                               (bodies.pvd likewise)
OUT/boundary.vtu               the wall/obstacle meshes as placed (triangles)
OUT/boundary_particles.vtu     the Akinci boundary samples with their volumes

Every file is written under a temporary name and renamed into place when complete, so a run killed
at any moment leaves each earlier file whole (and no half-written frame under a final name).
stats.csv is appended row by row with unbuffered writes; a row that cannot be written whole is cut
off again, and a resumed run cuts the file back to its checkpoint's step.

Any OSError while writing (a full disk, a quota, a removed or read-only directory, an I/O error) is
raised as OutputError naming the file; the temporary file is removed, the final one left as it was.
"""
from __future__ import annotations

import contextlib
import csv
import io
import json
import math
import os
from pathlib import Path

import numpy as np

from .bgeo import write_bgeo
from .ply import write_ply
from .vtk import read_pvd, write_meshes_vtu, write_points_vtu, write_pvd


class OutputError(Exception):
    """A file could not be written (the machine's fault, not the scene's): ``path``, the OSError
    ``cause`` and what to do (``remedy``)."""

    def __init__(self, path, cause: OSError, remedy: str = ""):
        self.path, self.cause, self.remedy = Path(path), cause, remedy
        why = cause.strerror or str(cause) or type(cause).__name__
        super().__init__(f"cannot write {self.path}: {why}" + (f"; {remedy}" if remedy else ""))

    def with_remedy(self, remedy: str) -> "OutputError":
        return OutputError(self.path, self.cause, remedy)


@contextlib.contextmanager
def writing(path: Path):
    """Turn an OSError of the block into OutputError(path)."""
    try:
        yield
    except OSError as exc:
        raise OutputError(path, exc) from exc


@contextlib.contextmanager
def atomic(path: Path):
    """Yield a temporary path beside ``path``; rename it over ``path`` when the block succeeds. An
    OSError becomes OutputError(path), and the temporary file is removed in every case."""
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    try:
        with writing(path):
            yield tmp
            os.replace(tmp, path)
    finally:
        with contextlib.suppress(OSError):
            tmp.unlink(missing_ok=True)


def remove_partial(out: Path) -> None:
    """Delete temporary files a killed run left behind."""
    for p in list(Path(out).glob("*.tmp")) + list(Path(out).glob("*/*.tmp")):
        p.unlink(missing_ok=True)


BODY_HEADER = "time,body,x,y,z,qw,qx,qy,qz,vx,vy,vz,wx,wy,wz"


def _read_lines(path: Path) -> list[str]:
    try:
        return path.read_text().splitlines()
    except FileNotFoundError:
        return []


def reopen_csv(path: Path, header: str, keep_until: float | None = None) -> AppendedFile:
    """``path`` written anew (atomically) with ``header`` and, given ``keep_until`` (a resumed run's time [s]),
    its complete rows up to that time, then opened for appending (bodies.csv, sensors.csv)."""
    kept = []
    if keep_until is not None:
        kept = [ln for ln in _read_lines(path)[1:]
                if ln.count(",") == header.count(",") and float(ln.split(",", 1)[0]) <= keep_until]
    with atomic(path) as tmp:
        tmp.write_text(header + "\n" + "".join(line + "\n" for line in kept))
    return AppendedFile(path)


def frame_index(path: Path) -> int | None:
    """k of frames/particles_k.* or frames/bodies_k.vtu, else None."""
    stem = Path(path).name.split(".")[0]
    head, _, k = stem.rpartition("_")
    return int(k) if head in ("particles", "bodies") and k.isdigit() else None


def remove_frames_from(out: Path, first: int) -> None:
    """Delete frames k >= first (a resumed run writes them again)."""
    for p in (Path(out) / "frames").glob("*"):
        k = frame_index(p)
        if k is not None and k >= first:
            p.unlink()


def truncate_stats(out: Path, last_step: int) -> None:
    """Keep stats.csv's header and its complete rows up to step ``last_step`` (a resumed run
    appends the rest); a row cut short by a kill is dropped."""
    path = Path(out) / "stats.csv"
    if not path.exists():
        return
    lines = path.read_text().splitlines(keepends=True)
    if not lines:
        return
    header, rows = lines[0], lines[1:]
    ncol = len(header.split(","))
    def step_of(row: str) -> int | None:
        cells = row.split(",")
        if not row.endswith("\n") or len(cells) != ncol or not cells[0].isdigit():
            return None
        return int(cells[0])

    kept = [r for r in rows if (k := step_of(r)) is not None and k <= last_step]
    with atomic(path) as tmp:
        tmp.write_text(header + "".join(kept))


def frame_arrays(sim) -> dict[str, np.ndarray]:
    f = sim.fluid
    return {spec.export: f.numpy(name) for name, spec in f.specs.items() if spec.export}


class FrameWriter:
    def __init__(self, out: Path, fps: float, vtk=True, bgeo=False, ply=False, attributes=("velocity", "density"),
                 next_frame: int | None = None):
        self.dir = Path(out) / "frames"
        self.fps = float(fps)
        self.vtk, self.bgeo, self.ply = vtk, bgeo, ply
        self.attributes = list(attributes)
        self.resumed_frame = next_frame       # a resumed run's counter, from its checkpoint
        self.next_frame = 0
        self.written: list[Path] = []
        self._bodies: AppendedFile | None = None
        self.index: dict[str, list[tuple[float, str]]] = {"particles": [], "bodies": []}

    def _record(self, kind: str, t: float, name: str):
        self.index[kind].append((t, name))
        with atomic(self.dir / f"{kind}.pvd") as tmp:
            write_pvd(tmp, self.index[kind])

    def _write(self, sim):
        with writing(self.dir):
            self.dir.mkdir(exist_ok=True)          # not its parents: a removed run directory is an error
        k = self.next_frame
        arrays = frame_arrays(sim)
        x = sim.positions()
        stem = self.dir / f"particles_{k:05d}"
        if self.vtk:
            with atomic(stem.with_suffix(".vtu")) as tmp:
                write_points_vtu(tmp, x, arrays)
            self.written.append(stem.with_suffix(".vtu"))
            self._record("particles", sim.t, stem.with_suffix(".vtu").name)
        sub = {a: arrays[a] for a in self.attributes if a in arrays}
        if self.bgeo:
            with atomic(stem.with_suffix(".bgeo")) as tmp:
                write_bgeo(tmp, x, sub)
        if self.ply:
            with atomic(stem.with_suffix(".ply")) as tmp:
                write_ply(tmp, x, sub)
        if sim.bodies:
            with atomic(self.dir / f"bodies_{k:05d}.vtu") as tmp:
                write_meshes_vtu(tmp, sim.bodies.posed_meshes(sim.t))
            self._record("bodies", sim.t, f"bodies_{k:05d}.vtu")
        if sim.bodies.placements:
            self._body_rows(sim)
        self.next_frame += 1

    def _body_rows(self, sim):
        """Append this frame's rows to OUT/bodies.csv, the frame's rows whole or not at all."""
        if self._bodies is None:
            self._bodies = reopen_csv(self.dir.parent / "bodies.csv", BODY_HEADER)
        self._bodies.append("".join(
            ",".join([repr(float(sim.t)), str(i)] + [f"{float(c):.9g}" for c in (*x, *q, *v, *w)]) + "\n"
            for i, (x, q, v, w) in enumerate(sim.bodies.body_states(sim.t))))

    def on_start(self, sim):
        if self.resumed_frame is not None:
            self.next_frame = self.resumed_frame
            for kind in self.index:
                self.index[kind] = [(t, name) for t, name in read_pvd(self.dir / f"{kind}.pvd")
                                    if (frame_index(name) or 0) < self.next_frame]
            if sim.bodies.placements:   # keep the body rows of the frames before the checkpoint (exact: repr(t))
                self._bodies = reopen_csv(self.dir.parent / "bodies.csv", BODY_HEADER, sim.t)
        elif sim.step_count == 0 and self.next_frame == 0:
            sim.refresh_density()
            self._write(sim)
        else:
            self.next_frame = int(math.floor(sim.t * self.fps + 1e-9)) + 1

    def on_step(self, sim, stats):
        if sim.t >= self.next_frame / self.fps - 1e-9:
            self._write(sim)

    def on_end(self, sim):
        if self._bodies is not None:
            self._bodies.close()
            self._bodies = None


class AppendedFile:
    """A text file appended in whole pieces: unbuffered writes; a piece a full disk cut short is truncated
    away again before OutputError is raised (stats.csv, bodies.csv)."""

    def __init__(self, path: Path):
        self.path = Path(path)
        with writing(self.path):
            self.new = not self.path.exists() or self.path.stat().st_size == 0
            self._f = open(self.path, "ab", buffering=0)

    def append(self, text: str):
        data = memoryview(text.encode())
        start = self._f.seek(0, os.SEEK_END)
        with writing(self.path):
            try:
                while data:
                    data = data[self._f.write(data):]
            except OSError:
                with contextlib.suppress(OSError):
                    self._f.truncate(start)
                raise

    def close(self):
        self._f.close()


class SensorWriter:
    """sensors.csv: one row per step, the time and every PressureSensor's reading [Pa] (Simulation.read_sensors),
    each row whole or not at all; a resumed run keeps the rows up to its checkpoint's time."""

    def __init__(self, out: Path, resumed: bool):
        self.path = Path(out) / "sensors.csv"
        self.resumed = resumed
        self._file: AppendedFile | None = None

    def on_start(self, sim):
        self._file = reopen_csv(self.path, ",".join(["time"] + [s["name"] for s in sim.sensors]),
                                sim.t if self.resumed else None)

    def on_step(self, sim, stats):
        self._file.append(",".join([repr(float(sim.t))] + [f"{v + 0.0:.9g}" for v in sim.read_sensors()]) + "\n")

    def on_end(self, sim):
        if self._file is not None:
            self._file.close()
            self._file = None


class StatsWriter:
    """stats.csv, one row per step, each row written whole or not at all (AppendedFile)."""

    def __init__(self, out: Path):
        self.path = Path(out) / "stats.csv"
        self._file = None

    def on_start(self, sim):
        self.columns = sim.stats_columns()
        self._file = AppendedFile(self.path)
        self._buf = io.StringIO()
        self._w = csv.DictWriter(self._buf, fieldnames=self.columns, extrasaction="ignore")
        if self._file.new:
            self._w.writeheader()
            self._append()

    def _append(self):
        text = self._buf.getvalue()
        self._buf.seek(0)
        self._buf.truncate()
        self._file.append(text)

    def on_step(self, sim, stats):
        self._w.writerow({k: (f"{v:.9g}" if isinstance(v, float) else v) for k, v in stats.items()})
        self._append()

    def on_end(self, sim):
        if self._file:
            self._file.close()
            self._file = None


def write_static(out: Path, sim) -> None:
    """scene.json, boundary.vtu and boundary_particles.vtu (written once per run directory)."""
    out = Path(out)
    with writing(out):
        out.mkdir(parents=True, exist_ok=True)
    if sim.scene is not None:
        resolved = sim.scene.scene.model_dump(mode="json", by_alias=True)
        with atomic(out / "scene.json") as tmp:
            tmp.write_text(json.dumps(resolved, indent=2))
    if sim.meshes:
        with atomic(out / "boundary.vtu") as tmp:
            write_meshes_vtu(tmp, sim.meshes)
    b = sim.boundary.set
    if b.n:
        with atomic(out / "boundary_particles.vtu") as tmp:
            write_points_vtu(tmp, b.numpy("x"), {"volume": b.numpy("volume"), "body": b.numpy("body")})


def standard_writers(out: Path, sim, next_frame: int | None = None, resumed: bool = False) -> list:
    """stats.csv, frames (``next_frame``: the counter of a resumed run) and, with PressureSensors, sensors.csv."""
    cfg = sim.config
    attrs = [a.strip() for a in cfg.particleAttributes.split(";") if a.strip()]
    return [StatsWriter(out),
            FrameWriter(out, cfg.dataExportFPS, vtk=cfg.enableVTKExport, bgeo=cfg.enablePartioExport,
                        ply=cfg.enablePLYExport, attributes=attrs, next_frame=next_frame),
            *([SensorWriter(out, resumed)] if sim.sensors else [])]
