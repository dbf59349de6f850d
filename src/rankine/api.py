"""High-level entry: run a scene into an output directory, or resume one (what ``rankine run`` and
``rankine resume`` call).

OUT/run.json records what was asked: the scene exactly as run (its JSON with the overrides
applied, and the directory its mesh paths are relative to), the end condition, the scene hash and
the run's status (running, finished, failed, interrupted). ``resume(OUT)`` needs nothing else.
"""
from __future__ import annotations

import contextlib
import json
import shutil
from pathlib import Path

from .scene.splishsplash import methods_in_use
from .io import checkpoint
from .io.output import (OutputError, atomic, frame_arrays, remove_frames_from, remove_partial,
                        standard_writers, truncate_stats, write_static)
from .io.vtk import write_points_vtu
from .sim.stability import InstabilityError

RUN_FORMAT = 1


class OutputExistsError(ValueError):
    pass


def _read_run(out: Path) -> dict | None:
    try:
        return json.loads((Path(out) / "run.json").read_text())
    except (OSError, json.JSONDecodeError):
        return None


def _write_run(out: Path, info: dict) -> None:
    with atomic(Path(out) / "run.json") as tmp:
        tmp.write_text(json.dumps(info, indent=1))


def _old_hash(out: Path) -> str | None:
    """The scene hash of the run in OUT (run.json, or an older run's scene.json), or None."""
    info = _read_run(out)
    if info and "scene_hash" in info:
        return info["scene_hash"]
    try:
        from .scene.schema import Scene
        return checkpoint.scene_hash(Scene.model_validate(json.loads((Path(out) / "scene.json").read_text())))
    except Exception:
        return "unreadable" if (Path(out) / "scene.json").exists() else None


def check_output_dir(out, loaded, force: bool, resume: bool = False) -> None:
    """Refuse to start a run in a directory that holds another scene's run, or an interrupted run
    of this scene (which --resume continues), unless force."""
    out = Path(out)
    if resume:
        found = checkpoint.newest(out)
        if found is None:
            raise checkpoint.CheckpointError(f"{out}: no checkpoint to resume from (looked in {out / 'checkpoints'})")
        _, _, meta = found
        if meta["scene_hash"] != checkpoint.scene_hash(loaded.scene) and not force:
            raise checkpoint.CheckpointError(
                f"{out}: its checkpoint is of a different scene than {loaded.source} (only the end time, checkpoint "
                "settings and stability limits may change on resume); pass --force to resume it under this scene "
                "anyway")
        return
    if force:
        return
    old = _old_hash(out)
    if old is None:
        return
    if old != checkpoint.scene_hash(loaded.scene):
        raise OutputExistsError(f"{out} already holds the output of a different scene; "
                                "choose another -o directory or pass --force")
    info = _read_run(out) or {}
    found = checkpoint.newest(out)
    if info.get("status") != "finished" and found is not None:
        raise OutputExistsError(f"{out} holds an unfinished run of this scene (checkpoint at t = "
                                f"{found[2]['t']:.6g} s, step {found[2]['step_count']}); `rankine resume {out}` "
                                "continues it, --force starts over")


def end_condition(loaded, until=None, steps=None) -> tuple[float | None, int | None]:
    """(until, steps) of a run: as given, else the scene's Configuration.stopAt."""
    if until is None and steps is None:
        stop = loaded.scene.Configuration.stopAt
        if stop is None or stop <= 0:
            raise ValueError(f"{loaded.source}: no end time: give --until or --steps, or set Configuration.stopAt")
        until = stop
    return until, steps


def _clear_outputs(out: Path) -> None:
    for name in ("frames", "checkpoints"):
        shutil.rmtree(out / name, ignore_errors=True)
    for name in ("stats.csv", "bodies.csv", "sensors.csv", "failed_state.vtu", "preview.png", "run.json"):
        (out / name).unlink(missing_ok=True)


def checkpoint_interval(cfg) -> float:
    """Simulated seconds between checkpoints: checkpointInterval, else SPlisHSPlasH's
    1 / stateExportFPS when enableStateExport is on, else 1 s (rankine default)."""
    if cfg.checkpointInterval is not None:
        return cfg.checkpointInterval
    if cfg.enableStateExport:
        return 1.0 / cfg.stateExportFPS
    return 1.0


def output_remedy(out: Path, failed: Path) -> str:
    """What to do after the file ``failed`` of the run in ``out`` could not be written."""
    out = Path(out)
    if Path(failed) == out:
        return "choose another output directory (-o) or make its parent writable, and run the scene again"
    if not out.is_dir():
        return (f"the output directory {out} is gone (removed while the run wrote to it, with its checkpoints); "
                "run the scene again")
    found = checkpoint.newest(out)
    if found is None:
        return f"no checkpoint was written yet: free space (or make {out} writable) and run the scene again"
    return (f"free space (or make {out} writable) and run `rankine resume {out}`: it continues from the "
            f"checkpoint at t = {found[2]['t']:.6g} s (step {found[2]['step_count']}) and ends where an "
            "uninterrupted run ends")


def run_to_directory(scene, out, until=None, steps=None, callbacks=(), overrides=None, force=False,
                     preview=True, resume=False, stop=None):
    """Build ``scene`` (anything load_scene takes), run it, write frames, stats, checkpoints and a
    picture into ``out``. Like ``rankine run``, an OUT that holds another scene's run or an unfinished
    run is refused (OutputExistsError) unless ``force`` (which deletes it). ``resume=True`` continues from
    OUT's newest checkpoint instead (the frames and stats rows after it are written again, never twice).
    ``stop``: a checkpoint.StopOnSignal the caller's signal handlers set (the run then stops after a
    complete step, with a checkpoint, raising RunInterrupted). A file that cannot be written (full disk,
    removed or read-only directory) raises OutputError naming it, with what to do; nothing half-written
    is left under a final name and the newest checkpoint stays intact."""
    from .scene.load import LoadedScene, load_scene

    loaded = scene if isinstance(scene, LoadedScene) else load_scene(scene, overrides)
    out = Path(out)
    check_output_dir(out, loaded, force, resume)
    try:
        return _run(loaded, out, until, steps, callbacks, force, preview, resume, stop)
    except OutputError as exc:
        with contextlib.suppress(OutputError, OSError):
            info = _read_run(out)
            if info is not None:
                _write_run(out, {**info, "status": "output error"})
        raise exc.with_remedy(output_remedy(out, exc.path)) from None


def _run(loaded, out: Path, until, steps, callbacks, force, preview, resume, stop):
    from .scene.build import build

    digest = checkpoint.scene_hash(loaded.scene)
    info = _read_run(out) if resume else None
    if not resume and out.exists():
        _clear_outputs(out)
    remove_partial(out)
    sim = build(loaded)
    next_frame = None
    if resume:
        path, arrays, meta = checkpoint.newest(out, loaded.warnings, set_aside=True)
        sim.load_state(arrays, meta)
        next_frame = meta.get("next_frame")
        truncate_stats(out, sim.step_count)
        remove_frames_from(out, next_frame if next_frame is not None else 10 ** 9)
        (out / "failed_state.vtu").unlink(missing_ok=True)
        loaded.warnings.append(f"resuming from {path.name}: step {sim.step_count}, t = {sim.t:.6g} s")
    write_static(out, sim)
    if resume and until is None and steps is None and info:
        until = info.get("until")
        if info.get("steps_target") is not None:
            steps = max(int(info["steps_target"]) - sim.step_count, 0)
    until, steps = end_condition(loaded, until, steps)
    run_info = {"format": RUN_FORMAT, "source": loaded.source, "base_dir": str(loaded.base_dir),
                "scene": loaded.raw, "scene_hash": digest, "methods": methods_in_use(loaded.scene), "until": until,
                "steps_target": None if steps is None else sim.step_count + steps, "status": "running"}
    _write_run(out, run_info)
    cfg = sim.config
    writers = standard_writers(out, sim, next_frame, resumed=bool(resume))
    saver = checkpoint.CheckpointWriter(out, digest, checkpoint_interval(cfg), cfg.checkpointWallInterval,
                                        cfg.checkpointKeep, frames=writers[1])
    tail = [stop] if stop is not None else []
    try:
        sim.run(until=until, steps=steps, callbacks=[*writers, saver, *callbacks, *tail])
    except InstabilityError as exc:
        failed = out / "failed_state.vtu"
        with atomic(failed) as tmp:
            write_points_vtu(tmp, sim.positions(), frame_arrays(sim))
        _write_run(out, {**run_info, "status": "failed"})
        last = checkpoint.newest(out)
        good = (f"; the last good state is the checkpoint at t = {last[2]['t']:.6g} s (after changing the scene "
                f"file, `rankine run SCENE -o {out} --resume --force` continues from it under the changed scene)"
                ) if last else ""
        raise InstabilityError(f"{exc}. The state of that step is in {failed}{good}; the frames and stats.csv rows "
                               "before it are complete") from None
    except checkpoint.RunInterrupted:
        _write_run(out, {**run_info, "status": "interrupted"})
        raise
    _write_run(out, {**run_info, "status": "finished"})
    if preview:
        from .post.preview import write_preview
        with atomic(out / "preview.png") as tmp:
            write_preview(tmp, sim)
    return sim


def resume(out, until=None, steps=None, callbacks=(), preview=True, force=False, stop=None):
    """Continue the run in ``out`` from its newest checkpoint, with the scene it was started with
    (OUT/run.json), to its original end (or ``until`` [s] / ``steps`` more steps)."""
    from .scene.load import load_scene

    out = Path(out)
    info = _read_run(out)
    if info is None or "scene" not in info:
        raise checkpoint.CheckpointError(f"{out}: not a rankine run directory (no readable run.json); "
                                         "`rankine run SCENE -o OUT --resume` resumes with a given scene")
    loaded = load_scene(info["scene"], base_dir=info.get("base_dir"), name=info.get("source"))
    return run_to_directory(loaded, out, until=until, steps=steps, callbacks=callbacks, force=force,
                            preview=preview, resume=True, stop=stop)
