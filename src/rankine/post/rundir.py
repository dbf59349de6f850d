"""Reading a run directory (what ``rankine run`` wrote) for surfaces, pictures and comparisons."""
from __future__ import annotations

import csv
import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..io.output import frame_index
from ..io.vtk import read_pvd


class RunDirError(ValueError):
    """Not a run directory, or one without what a command needs."""


@dataclass
class Frame:
    index: int
    time: float
    path: Path


class RunDir:
    def __init__(self, out):
        self.path = Path(out)
        sj = self.path / "scene.json"
        if not sj.exists():
            raise RunDirError(f"{self.path}: not a rankine run directory (no scene.json)")
        try:
            self.scene = json.loads(sj.read_text())
        except (OSError, json.JSONDecodeError) as exc:
            raise RunDirError(f"{sj}: unreadable ({exc})") from None
        cfg = self.scene.get("Configuration", {})
        self.radius = float(cfg.get("particleRadius", 0.025))
        self.gravity = np.asarray(cfg.get("gravitation", [0.0, -9.81, 0.0]), float)
        self.fps = float(cfg.get("dataExportFPS", 25.0))
        self.frames = self._frames("particles")
        self.body_frames = {f.index: f for f in self._frames("bodies")}

    @property
    def name(self) -> str:
        return self.path.name

    def _frames(self, kind: str) -> list[Frame]:
        d = self.path / "frames"
        entries = read_pvd(d / f"{kind}.pvd")
        if entries:
            frames = [Frame(frame_index(name), t, d / name) for t, name in entries]
        else:                      # runs from before the .pvd index: frame k at k / fps
            frames = [Frame(frame_index(p), frame_index(p) / self.fps, p) for p in d.glob(f"{kind}_*.vtu")]
        return sorted((f for f in frames if f.path.exists()), key=lambda f: f.index)

    def require_frames(self) -> list[Frame]:
        if not self.frames:
            raise RunDirError(f"{self.path}: no particle frames (frames/particles_*.vtu); "
                              "was it run with enableVTKExport?")
        return self.frames

    def select(self, spec: str | None) -> list[Frame]:
        """Frames by a slice 'a:b:step' of frame indices (None: all)."""
        frames = self.require_frames()
        if not spec:
            return frames
        try:
            parts = [int(p) if p else None for p in spec.split(":")]
            if len(parts) == 1:
                parts = [parts[0], parts[0] + 1]
            sl = slice(*parts)
        except (ValueError, TypeError):
            raise RunDirError(f"--frames {spec!r}: expected a frame index or a slice like 0:100:2") from None
        chosen = [f for f in frames if f.index in set(range(*sl.indices(frames[-1].index + 1)))]
        if not chosen:
            raise RunDirError(f"--frames {spec!r}: no frame of {self.path} (it has 0..{frames[-1].index})")
        return chosen

    def nearest(self, t: float) -> Frame:
        return min(self.require_frames(), key=lambda f: abs(f.time - t))

    @staticmethod
    def read_points(frame: Frame) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        import meshio

        m = meshio.read(frame.path)
        return np.asarray(m.points, float), {k: np.asarray(v) for k, v in m.point_data.items()}

    def boundary_meshes(self, frame: Frame | None = None) -> list[tuple[np.ndarray, np.ndarray, int]]:
        """(vertices, triangles, body index) of every body: posed at ``frame`` when the run has
        animated bodies, else as placed."""
        import meshio

        path = self.path / "boundary.vtu"
        if frame is not None and frame.index in self.body_frames:
            path = self.body_frames[frame.index].path
        if not path.exists():
            return []
        m = meshio.read(path)
        tris = next((c.data for c in m.cells if c.type == "triangle"), None)
        if tris is None:
            return []
        body = np.asarray(m.point_data.get("body", np.zeros(len(m.points), int))).astype(int)
        out = []
        for b in np.unique(body):
            used = np.nonzero(body == b)[0]
            remap = -np.ones(len(m.points), int)
            remap[used] = np.arange(len(used))
            keep = np.all(body[tris] == b, axis=1)
            out.append((np.asarray(m.points)[used], remap[tris[keep]], int(b)))
        return out

    def is_wall(self, body: int) -> bool:
        bodies = self.scene.get("RigidBodies", [])
        if 0 <= body < len(bodies):
            return bool(bodies[body].get("isWall") or bodies[body].get("mapInvert"))
        return False

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """The box of the boundary meshes and the first frame's fluid."""
        pts = [m[0] for m in self.boundary_meshes()]
        if self.frames:
            pts.append(self.read_points(self.frames[0])[0])
        if not pts:
            return np.zeros(3), np.ones(3)
        allp = np.concatenate(pts)
        return allp.min(axis=0), allp.max(axis=0)

    def stats(self, name: str = "stats.csv") -> dict[str, np.ndarray]:
        """stats.csv (or another of the run's CSV files, e.g. sensors.csv) as columns of floats (empty cells
        and 'nan' as NaN); {} when the run has no such file."""
        path = self.path / name
        if not path.exists():
            return {}
        with open(path) as f:
            rows = list(csv.DictReader(f))
        cols: dict[str, list[float]] = {}
        for r in rows:
            for k, v in r.items():
                try:
                    cols.setdefault(k, []).append(float(v) if v not in ("", None) else math.nan)
                except ValueError:
                    cols.setdefault(k, []).append(math.nan)
        return {k: np.asarray(v) for k, v in cols.items()}


def flatten(d, prefix: str = "") -> dict[str, object]:
    """{'Materials.0.Wang et al. 2020.beta': 0.6, ...} of a nested scene dict."""
    out = {}
    items = d.items() if isinstance(d, dict) else enumerate(d) if isinstance(d, list) else None
    if items is None:
        return {prefix: d}
    for k, v in items:
        key = f"{prefix}.{k}" if prefix else str(k)
        if isinstance(v, (dict, list)) and v:
            out.update(flatten(v, key))
        else:
            out[key] = v
    return out


def _active(scene: dict) -> dict[str, object]:
    """flatten(scene) without the parameter blocks of turbulence models the material does not use."""
    from ..scene.schema import VORTICITY_BLOCKS

    flat = flatten(scene)
    for i, m in enumerate(scene.get("Materials", [])):
        unused = [b for method, b in VORTICITY_BLOCKS.items() if method != m.get("vorticityMethod")]
        flat = {k: v for k, v in flat.items() if not any(k.startswith(f"Materials.{i}.{b}.") for b in unused)}
    return flat


def differences(runs: list[RunDir]) -> list[str]:
    """A label per run: the scene keys whose values differ between the runs (short names), leaving
    out the parameters of turbulence models a run does not use."""
    flats = [_active(r.scene) for r in runs]
    keys = sorted({k for f in flats for k in f})
    # a key differs when the runs that have it disagree (a model's block only counts where used)
    differ = [k for k in keys if len({json.dumps(f[k], sort_keys=True) for f in flats if k in f}) > 1
              and not k.startswith(("description", "variants"))]
    labels = []
    for r, f in zip(runs, flats):
        parts = [f"{k.split('.')[-1]}={_short(f[k])}" for k in differ if k in f]
        labels.append(", ".join(parts) if parts else r.name)
    if len(set(labels)) < len(labels):
        labels = [f"{r.name}: {lab}" if lab != r.name else lab for r, lab in zip(runs, labels)]
    return labels


def _short(v) -> str:
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)
