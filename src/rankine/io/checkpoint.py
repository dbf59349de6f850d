"""Checkpoints: the full state of a run, written atomically, read back for an exact continuation.

OUT/checkpoints/checkpoint_SSSSSSSSS.npz  (S = the step count) is an uncompressed numpy archive:
every persistent fluid field (``Simulation.state``: x, v, m, id and each method's carried fields,
in the internal order, so the re-sort schedule continues unchanged) and one JSON string ``meta``:
the format version, the scene hash, time, dt, step count, next particle id, emitter bookkeeping,
the stability monitor's state, the frame counter and a sha256 ``checksum`` over the rest of the
meta and every array (name, dtype, shape, bytes). Animated bodies are posed in closed form at the
stored time, static boundaries are rebuilt by build() (their sample count is checked).

Writing: a temporary file in the same directory, flushed and fsync'ed, then renamed over the
final name (and the directory fsync'ed), so a checkpoint is either complete or absent, whatever
moment the process dies or the disk fills. A run writes one at its start (t = 0 for a new run),
then at the interval; the newest ``keep`` are kept. Reading picks the newest checkpoint that
opens, has a known version, every array and a matching checksum; damaged files are skipped with a
one-line warning each (a resumed run renames them to ``*.npz.damaged``).

The scene hash covers the resolved scene except the keys that do not change the physics
(end time, checkpoint settings, stability limits): a run may be resumed with a new stopAt or
speedLimit, but not with another particle radius.
"""
from __future__ import annotations

import contextlib
import copy
import hashlib
import json
import os
import time
from pathlib import Path

import numpy as np

from .output import atomic, writing

VERSION = 2                   # 2: with a checksum; version 1 files (without one) are still read
READABLE = (1, 2)
# Configuration keys a resumed run may change (they decide when to stop or save, not the motion)
RESUME_FREE_KEYS = ("stopAt", "checkpointInterval", "checkpointWallInterval", "checkpointKeep",
                    "enableStateExport", "stateExportFPS", "speedLimit", "densityErrorLimit",
                    "nonConvergedSteps")
PATTERN = "checkpoint_*.npz"


class CheckpointError(ValueError):
    """No usable checkpoint, or one that does not belong to this scene."""


def scene_hash(scene) -> str:
    """sha256 of the resolved scene (a pydantic Scene), without RESUME_FREE_KEYS and comments."""
    d = copy.deepcopy(scene.model_dump(mode="json", by_alias=True))
    for k in RESUME_FREE_KEYS:
        d.get("Configuration", {}).pop(k, None)
    for k in ("description", "variants"):
        d.pop(k, None)
    return hashlib.sha256(json.dumps(d, sort_keys=True).encode()).hexdigest()


def _fsync_dir(path: Path):
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def checksum(meta: dict, arrays: dict[str, np.ndarray]) -> str:
    """sha256 of the meta (without its checksum, as sorted JSON) and of every array's name, dtype,
    shape and bytes."""
    h = hashlib.sha256(json.dumps({k: v for k, v in meta.items() if k != "checksum"}, sort_keys=True).encode())
    for name in sorted(arrays):
        a = np.ascontiguousarray(arrays[name])
        h.update(f"\0{name}\0{a.dtype.str}\0{a.shape}\0".encode())
        h.update(a.tobytes())
    return h.hexdigest()


def write(path: Path, sim, scene_digest: str, extra: dict | None = None) -> Path:
    """Write sim's state to ``path`` atomically (OutputError when the file cannot be written)."""
    path = Path(path)
    with writing(path.parent):
        path.parent.mkdir(exist_ok=True)          # not its parents: a removed run directory is an error
    arrays, meta = sim.state()
    meta = {"version": VERSION, "scene_hash": scene_digest, "written": time.time(), **meta, **(extra or {})}
    meta["checksum"] = checksum(meta, arrays)
    with atomic(path) as tmp:
        with open(tmp, "wb") as fh:
            np.savez(fh, meta=np.array(json.dumps(meta)), **arrays)
            fh.flush()
            os.fsync(fh.fileno())
    _fsync_dir(path.parent)
    return path


def read(path: Path) -> tuple[dict[str, np.ndarray], dict]:
    """(arrays, meta) of one checkpoint; CheckpointError when it is damaged or of another version."""
    try:
        with np.load(path, allow_pickle=False) as z:
            meta = json.loads(str(z["meta"]))
            arrays = {k: z[k] for k in z.files if k != "meta"}
    except Exception as exc:                     # a truncated zip raises several kinds
        raise CheckpointError(f"{path}: not a readable checkpoint ({type(exc).__name__}: {exc})") from None
    if meta.get("version") not in READABLE:
        raise CheckpointError(f"{path}: checkpoint format {meta.get('version')}, this rankine reads "
                              + " and ".join(map(str, READABLE)))
    if meta["version"] >= 2 and meta.get("checksum") != checksum(meta, arrays):
        raise CheckpointError(f"{path}: damaged (its checksum does not match its contents)")
    n = meta.get("n_fluid")
    if any(len(a) != n for a in arrays.values()):
        raise CheckpointError(f"{path}: array lengths do not match its particle count {n}")
    return arrays, meta


def listing(out: Path) -> list[Path]:
    """The checkpoint files of a run directory, oldest first."""
    return sorted((Path(out) / "checkpoints").glob(PATTERN))


def newest(out: Path, warnings: list | None = None, set_aside: bool = False) -> tuple[Path, dict, dict] | None:
    """(path, arrays, meta) of the newest valid checkpoint in OUT, or None. Each damaged one newer
    than it adds a line to ``warnings``; ``set_aside`` renames those to ``*.npz.damaged`` (a resumed
    run does, so that the damaged file is not tried again and the pruning keeps good ones)."""
    for p in reversed(listing(out)):
        try:
            arrays, meta = read(p)
        except CheckpointError as exc:
            note = "trying an older one"
            if set_aside:
                with contextlib.suppress(OSError):
                    p.rename(p.with_name(p.name + ".damaged"))
                    note = f"set aside as {p.name}.damaged; trying an older one"
            if warnings is not None:
                warnings.append(f"{exc}; {note}")
            continue
        return p, arrays, meta
    return None


class CheckpointWriter:
    """Run callback: a checkpoint every ``interval`` simulated seconds (0: none), every
    ``wall_interval`` wall-clock seconds (0: none), when the run ends normally or is interrupted
    (RunInterrupted, raised after a complete step) and never for a failed step; keeps ``keep``."""

    def __init__(self, out: Path, scene_digest: str, interval: float, wall_interval: float, keep: int,
                 frames=None):
        self.dir = Path(out) / "checkpoints"
        self.digest = scene_digest
        self.interval = float(interval)
        self.wall_interval = float(wall_interval)
        self.keep = max(int(keep), 1)
        self.frames = frames           # the FrameWriter, whose counter goes into the checkpoint
        self.last_step = None
        self.failed = False
        self.written: list[Path] = []

    def on_start(self, sim):
        """A checkpoint of the starting state unless one exists (a resumed run starts from one), so
        that a run is resumable from its first step on."""
        self.next_time = (np.floor(sim.t / self.interval + 1e-9) + 1) * self.interval if self.interval > 0 else None
        self.wall0 = time.monotonic()
        self.last_step = sim.step_count
        if not self._path(sim).exists():
            self.save(sim)

    def _path(self, sim) -> Path:
        return self.dir / f"checkpoint_{sim.step_count:09d}.npz"

    def save(self, sim) -> Path:
        extra = {"next_frame": self.frames.next_frame if self.frames is not None else None}
        p = write(self._path(sim), sim, self.digest, extra)
        self.written.append(p)
        self.last_step = sim.step_count
        self.wall0 = time.monotonic()
        for old in listing(self.dir.parent)[: -self.keep]:
            with contextlib.suppress(OSError):
                old.unlink(missing_ok=True)
        return p

    def on_step(self, sim, stats):
        due = self.next_time is not None and sim.t >= self.next_time - 1e-9
        if due:
            while self.next_time <= sim.t + 1e-9:
                self.next_time += self.interval
        if due or (self.wall_interval > 0 and time.monotonic() - self.wall0 >= self.wall_interval):
            self.save(sim)

    def on_error(self, sim, exc):
        if isinstance(exc, RunInterrupted):
            if self.last_step != sim.step_count:
                self.save(sim)
        else:
            self.failed = True

    def on_end(self, sim):
        if not self.failed and self.last_step != sim.step_count:
            self.save(sim)


class RunInterrupted(Exception):
    """Raised between steps when SIGINT / SIGTERM asked the run to stop (the state is consistent)."""


class StopOnSignal:
    """Run callback (last in the list): after a signal handler set ``requested``, stop after the
    current step's outputs and checkpoint (RunInterrupted)."""

    def __init__(self):
        self.requested = None

    def on_step(self, sim, stats):
        if self.requested:
            raise RunInterrupted(f"{self.requested} at step {sim.step_count}, t = {sim.t:.6g} s")
