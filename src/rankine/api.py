"""High-level entry: run a scene into an output directory (what ``rankine run`` calls)."""
from __future__ import annotations

import json
from pathlib import Path

from .io.output import frame_arrays, standard_writers, write_static
from .io.vtk import write_points_vtu
from .sim.stability import InstabilityError


class OutputExistsError(ValueError):
    pass


def check_output_dir(out: Path, loaded, force: bool) -> None:
    """Refuse to write a run into a directory that holds another scene's run (unless force)."""
    sj = Path(out) / "scene.json"
    if force or not sj.exists():
        return
    try:
        old = json.loads(sj.read_text())
    except (OSError, json.JSONDecodeError):
        old = None
    if old != loaded.scene.model_dump(mode="json", by_alias=True):
        raise OutputExistsError(f"{out} already holds the output of a different scene; "
                                "choose another -o directory or pass --force")


def end_condition(loaded, until=None, steps=None) -> tuple[float | None, int | None]:
    """(until, steps) of a run: as given, else the scene's Configuration.stopAt."""
    if until is None and steps is None:
        stop = loaded.scene.Configuration.stopAt
        if stop is None or stop <= 0:
            raise ValueError(f"{loaded.source}: no end time: give --until or --steps, or set Configuration.stopAt")
        until = stop
    return until, steps


def run_to_directory(scene, out, until=None, steps=None, callbacks=(), overrides=None, force=True,
                     preview=True):
    """Build ``scene`` (anything load_scene takes), run it, write frames, stats and a picture."""
    from .scene.build import build
    from .scene.load import LoadedScene, load_scene

    loaded = scene if isinstance(scene, LoadedScene) else load_scene(scene, overrides)
    out = Path(out)
    check_output_dir(out, loaded, force)
    if out.exists() and force:
        for old in list((out / "frames").glob("particles_*")) + [out / "stats.csv"]:
            if old.exists():
                old.unlink()
    sim = build(loaded)
    write_static(out, sim)
    until, steps = end_condition(loaded, until, steps)
    try:
        sim.run(until=until, steps=steps, callbacks=[*standard_writers(out, sim), *callbacks])
    except InstabilityError as exc:
        failed = out / "failed_state.vtu"
        write_points_vtu(failed, sim.positions(), frame_arrays(sim))
        raise InstabilityError(f"{exc}. The state of that step is in {failed}; the frames and stats.csv rows "
                               "before it are complete") from None
    if preview:
        from .post.preview import write_preview
        write_preview(out / "preview.png", sim)
    return sim
