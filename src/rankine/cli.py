"""Command line: thin; parses, calls the library, returns an exit code.

  rankine run SCENE -o OUT [--until T] [--steps N] [--arch cpu|cuda] [--threads N] [--keep-awake]
              [--set KEY=VALUE]... [--resume] [--force] [--quiet] [--no-preview]
  rankine resume OUT [--until T] [--steps N] [--arch cpu|cuda] [--threads N] [--keep-awake] [--force] [--quiet]
                 [--no-preview]
  rankine surface OUT [--format ply|obj|vtk|vtu] [--frames A:B:S] [--smoothing-length L] [--cube-size C]
                  [--iso I] [--smoothing-iters N] [--quiet]
  rankine render OUT [--surface] [--color speed|vorticity|density] [--camera VIEW|X,Y,Z[:FX,FY,FZ]] [--fps N]
                 [--size WxH] [--frames A:B:S] [--clim LO,HI] [-o DIR] [--no-movie] [--quiet]
  rankine compare OUT_A OUT_B ... -o DIR [--times T1,T2,...] [--columns N] [--color C] [--camera VIEW] [--surface]
                  [--quiet]
  rankine sweep SCENE --vary KEY=V1,V2,... [--vary ...] -o DIR [--set KEY=VALUE]... [--until T] [--steps N] [--quiet]
                [--scheduler ADDRESS] [--workers N] [--no-compare]
  rankine scenes

Exit codes: 0 success, 1 the simulation failed (instability), 2 bad input (scene, option, file),
3 an internal error (a bug: one line, the traceback in a temporary log file),
74 an output file could not be written (disk full, quota, directory removed or read-only, I/O
error; EX_IOERR of sysexits.h: one line naming the file, the cause and what to do),
130 interrupted (SIGINT / SIGTERM: the run stops after the current step with a checkpoint).
"""
from __future__ import annotations

import argparse
import signal
import sys
import time

from .progress import RunProgress, items_bar


EXIT_OUTPUT = 74                 # sysexits.h EX_IOERR


class _Parser(argparse.ArgumentParser):
    def error(self, message):
        raise _UsageError(message)


class _UsageError(Exception):
    pass


def _positive_int(text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a whole number: {text!r}") from None
    if n < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1, got {n}")
    return n


KEEP_AWAKE_HELP = ("ask Linux for a 0 us CPU wake-up latency while stepping on the CPU (/dev/cpu_dma_latency, "
                   "where it may: a machine-wide power setting, held only while stepping; faster on virtual "
                   "machines whose idle cores wake late; default off, or RANKINE_KEEP_AWAKE=1)")


def _parser() -> argparse.ArgumentParser:
    p = _Parser(prog="rankine", description="SPH fluid simulator with the Rankine-vortex turbulence refinement")
    sub = p.add_subparsers(dest="command", required=True)
    r = sub.add_parser("run", help="run a scene file or built-in scene into an output directory")
    r.add_argument("scene", help="scene file (.json, SPlisHSPlasH format or superset) or built-in scene name")
    r.add_argument("-o", "--out", required=True, help="output directory")
    r.add_argument("--until", type=float, help="simulated end time [s] (default: Configuration.stopAt)")
    r.add_argument("--steps", type=int, help="number of steps to run")
    r.add_argument("--arch", choices=["cpu", "cuda"], default="cpu", help="compute backend (default cpu)")
    r.add_argument("--threads", type=_positive_int, default=None, help="CPU threads (default: all cores)")
    r.add_argument("--keep-awake", action="store_true", help=KEEP_AWAKE_HELP)
    r.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override a scene key, e.g. Configuration.particleRadius=0.03 (repeatable)")
    r.add_argument("--resume", action="store_true", help="continue the run in OUT from its newest checkpoint")
    r.add_argument("--force", action="store_true",
                   help="start over in an output directory of another scene or of an unfinished run; with --resume: "
                        "resume a checkpoint under a changed scene")
    r.add_argument("--quiet", action="store_true", help="no progress bar")
    r.add_argument("--no-preview", action="store_true", help="skip preview.png")
    c = sub.add_parser("resume", help="continue a run directory from its newest checkpoint, with the scene it was "
                                      "started with")
    c.add_argument("out", help="run directory (holds run.json and checkpoints/)")
    c.add_argument("--until", type=float, help="simulated end time [s] (default: the run's own)")
    c.add_argument("--steps", type=int, help="number of further steps (default: to the run's own end)")
    c.add_argument("--arch", choices=["cpu", "cuda"], default="cpu", help="compute backend (default cpu)")
    c.add_argument("--threads", type=_positive_int, default=None, help="CPU threads (default: all cores)")
    c.add_argument("--keep-awake", action="store_true", help=KEEP_AWAKE_HELP)
    c.add_argument("--force", action="store_true", help="resume even if the checkpoint's scene hash differs")
    c.add_argument("--quiet", action="store_true", help="no progress bar")
    c.add_argument("--no-preview", action="store_true", help="skip preview.png")
    s = sub.add_parser("surface", help="surface meshes of a run's frames (splashsurf)")
    s.add_argument("out", help="run directory")
    s.add_argument("--format", default="ply", help="ply (default), obj, vtk or vtu")
    s.add_argument("--frames", help="frame index or slice A:B:S (default all)")
    s.add_argument("--smoothing-length", type=float, default=2.0, help="SPH smoothing length in particle radii (2.0)")
    s.add_argument("--cube-size", type=float, default=0.5, help="marching-cubes cell in particle radii (0.5)")
    s.add_argument("--iso", type=float, default=0.6, help="iso value of the colour field (0.6)")
    s.add_argument("--smoothing-iters", type=int, default=25, help="weighted Laplacian mesh smoothing iterations (25)")
    s.add_argument("--quiet", action="store_true", help="no progress bar")
    d = sub.add_parser("render", help="pictures (PNG per frame) and a movie (MP4) of a run")
    d.add_argument("out", help="run directory")
    d.add_argument("--surface", action="store_true", help="draw the surface meshes (made when missing) instead of "
                                                          "particles")
    from .post.render import COLORS
    d.add_argument("--color", default="speed", choices=list(COLORS), help="speed (default), vorticity or density")
    d.add_argument("--camera", help="iso (default), front, side, top, or X,Y,Z[:FX,FY,FZ] (position[:focal point], m)")
    d.add_argument("--fps", type=float, help="movie frames per second (default: the run's dataExportFPS, real time)")
    d.add_argument("--size", default="1280x720", help="picture size WxH in pixels (1280x720)")
    d.add_argument("--frames", help="frame index or slice A:B:S (default all)")
    d.add_argument("--clim", help="colour range LO,HI (default 0 .. the 99.5th percentile over the frames)")
    d.add_argument("-o", "--output", help="directory of the pictures and movie (default OUT/render)")
    d.add_argument("--no-movie", action="store_true", help="pictures only")
    d.add_argument("--quiet", action="store_true", help="no progress bar")
    m = sub.add_parser("compare", help="picture grid and energy plots of several runs")
    m.add_argument("outs", nargs="+", help="run directories")
    m.add_argument("-o", "--output", required=True,
                   help="directory for grid.png, curves.png, summary.csv (and sensors.png)")
    m.add_argument("--times", help="simulated times of the grid's columns, T1,T2,... [s] (default: evenly spaced)")
    m.add_argument("--columns", type=_positive_int, default=4, help="number of times when --times is not given (4)")
    m.add_argument("--color", default="speed", choices=list(COLORS), help="speed (default), vorticity or density")
    m.add_argument("--camera", help="as for render")
    m.add_argument("--surface", action="store_true", help="surfaces instead of particles")
    m.add_argument("--quiet", action="store_true", help="no progress bar")
    w = sub.add_parser("sweep", help="run every combination of parameter values on Dask, then compare")
    w.add_argument("scene", help="scene file or built-in scene name")
    w.add_argument("--vary", action="append", default=[], metavar="KEY=V1,V2,...", required=True,
                   help="a scene key and its values (repeatable: every combination is run)")
    w.add_argument("-o", "--out", required=True, help="sweep directory (runs/, sweep.csv, compare/)")
    w.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="an override for every run (repeatable)")
    w.add_argument("--until", type=float, help="simulated end time [s] (default: Configuration.stopAt)")
    w.add_argument("--steps", type=_positive_int, help="number of steps per run")
    w.add_argument("--scheduler", help="address of an existing Dask scheduler (default: a local cluster)")
    w.add_argument("--workers", type=_positive_int, help="local cluster workers (default: one per core, at most one "
                                                         "per run)")
    w.add_argument("--no-compare", action="store_true", help="skip the comparison")
    w.add_argument("--quiet", action="store_true", help="no progress bar or per-run lines (failed runs are still "
                                                        "reported)")
    sub.add_parser("scenes", help="list the built-in scenes")
    return p


def _cmd_scenes() -> int:
    import json

    from .scene.load import builtin_scenes

    for name, path in builtin_scenes().items():
        try:
            data = json.loads(path.read_text())
        except (OSError, ValueError):
            data = {}
        print(f"{name:20s} {data.get('description', '')}")
        for line in data.get("variants", []):
            print(f"{'':20s}   {line}")
    return 0


class _Signals:
    """SIGINT / SIGTERM: the first asks the run to stop after the current step (with a checkpoint);
    a second SIGINT interrupts at once."""

    def __init__(self, stop):
        self.stop = stop

    def __enter__(self):
        self.old = {s: signal.signal(s, self._handle) for s in (signal.SIGINT, signal.SIGTERM)}
        return self

    def _handle(self, signum, frame):
        if self.stop.requested and signum == signal.SIGINT:
            raise KeyboardInterrupt
        self.stop.requested = signal.Signals(signum).name
        print(f"\nrankine: {self.stop.requested}: stopping after this step (a checkpoint is written; "
              "Ctrl-C again to abort at once)", file=sys.stderr)

    def __exit__(self, *exc):
        for s, h in self.old.items():
            signal.signal(s, h)


def _check_end(a):
    if a.until is not None and a.until <= 0:
        raise _UsageError("--until must be positive")
    if a.steps is not None and a.steps <= 0:
        raise _UsageError("--steps must be positive")


class _NewWarnings:
    """Prints the warnings the scene build added (fluid not generated, bodies without samples,
    the checkpoint resumed from) once the run starts."""

    def __init__(self, skip: int = 0):
        self.skip = skip

    def on_start(self, sim):
        ws = getattr(sim.scene, "warnings", [])
        for w in ws[self.skip:]:
            print(f"rankine: warning: {w}", file=sys.stderr)
        self.skip = len(ws)


def _progress(a, until, steps, printed: int = 0):
    return [_NewWarnings(printed)] + ([] if a.quiet else [RunProgress(until if steps is None else None, steps,
                                                                      sys.stderr)])


def _finish(sim, out, t0) -> int:
    from . import backend

    awake = "" if backend.arch() != "cpu" else f" (CPU wake-up latency request: {backend.keep_awake_status()})"
    print(f"rankine: {sim.step_count} steps to t = {sim.t:.4g} s, {sim.fluid.n} particles, "
          f"{time.perf_counter() - t0:.1f} s wall{awake}; output in {out}")
    return 0


def _cmd_run(a) -> int:
    from . import backend
    from .api import check_output_dir, end_condition, run_to_directory
    from .io.checkpoint import StopOnSignal
    from .scene.load import load_scene

    _check_end(a)
    loaded = load_scene(a.scene, a.overrides)
    for w in loaded.warnings:
        print(f"rankine: warning: {w}", file=sys.stderr)
    if not a.quiet:
        from .scene.splishsplash import methods_in_use
        print("rankine: methods: " + ", ".join(f"{k} {v}" for k, v in methods_in_use(loaded.scene).items()),
              file=sys.stderr)
    check_output_dir(a.out, loaded, a.force, a.resume)
    backend.init(a.arch, threads=a.threads, keep_awake=True if a.keep_awake else None)
    until, steps = (a.until, a.steps) if a.resume else end_condition(loaded, a.until, a.steps)
    t0 = time.perf_counter()
    stop = StopOnSignal()
    with _Signals(stop):
        sim = run_to_directory(loaded, a.out, until=until, steps=steps,
                               callbacks=_progress(a, until, steps, len(loaded.warnings)),
                               force=a.force, preview=not a.no_preview, resume=a.resume, stop=stop)
    return _finish(sim, a.out, t0)


def _cmd_resume(a) -> int:
    from . import backend
    from .api import resume
    from .io.checkpoint import StopOnSignal

    _check_end(a)
    backend.init(a.arch, threads=a.threads, keep_awake=True if a.keep_awake else None)
    t0 = time.perf_counter()
    stop = StopOnSignal()
    with _Signals(stop):
        sim = resume(a.out, until=a.until, steps=a.steps, callbacks=_progress(a, a.until, a.steps), force=a.force,
                     preview=not a.no_preview, stop=stop)
    return _finish(sim, a.out, t0)


def _bar(a, what):
    return None if a.quiet else items_bar(what, "picture" if what != "surface" else "frame")


def _floats(text: str, n: int | None, what: str) -> list[float]:
    try:
        vals = [float(v) for v in text.split(",")]
    except ValueError:
        raise _UsageError(f"{what} {text!r}: expected comma-separated numbers") from None
    if n is not None and len(vals) != n:
        raise _UsageError(f"{what} {text!r}: expected {n} numbers")
    return vals


def _cmd_surface(a) -> int:
    from .post.surface import SurfaceParams, surface_run

    params = SurfaceParams(a.smoothing_length, a.cube_size, a.iso, a.smoothing_iters)
    if min(a.smoothing_length, a.cube_size, a.iso) <= 0 or a.smoothing_iters < 0:
        raise _UsageError("--smoothing-length, --cube-size and --iso must be positive, --smoothing-iters >= 0")
    paths = surface_run(a.out, a.format, a.frames, params, progress=_bar(a, "surface"))
    print(f"rankine: {len(paths)} surface meshes in {paths[0].parent}" if paths else "rankine: no frames")
    return 0


def _cmd_render(a) -> int:
    from .post.render import render_run

    try:
        w, h = (int(v) for v in a.size.lower().split("x"))
    except ValueError:
        raise _UsageError(f"--size {a.size!r}: expected WxH, e.g. 1280x720") from None
    clim = tuple(_floats(a.clim, 2, "--clim")) if a.clim else None
    if a.fps is not None and a.fps <= 0:
        raise _UsageError("--fps must be positive")
    pngs, mp4 = render_run(a.out, surface=a.surface, color=a.color, camera=a.camera, fps=a.fps, size=(w, h),
                           frames=a.frames, outdir=a.output, movie=not a.no_movie, clim=clim,
                           progress=_bar(a, "render"))
    print(f"rankine: {len(pngs)} pictures in {pngs[0].parent}" + (f", movie {mp4}" if mp4 else ""))
    return 0


def _cmd_compare(a) -> int:
    from .post.compare import compare

    times = _floats(a.times, None, "--times") if a.times else None
    paths = compare(a.outs, a.output, times=times, columns=a.columns, color=a.color, camera=a.camera,
                    surface=a.surface, progress=_bar(a, "compare"))
    print("rankine: " + ", ".join(str(p) for p in paths.values()))
    return 0


def _cmd_sweep(a) -> int:
    from .post.sweep import sweep

    def bar(total):
        from tqdm import tqdm
        return tqdm(total=total, desc="sweep", unit="run", file=sys.stderr,
                    mininterval=0.1 if sys.stderr.isatty() else 10.0)

    table, results = sweep(a.scene, a.vary, a.out, sets=a.overrides, until=a.until, steps=a.steps,
                           scheduler=a.scheduler, workers=a.workers, compare_runs=not a.no_compare,
                           progress=bar, quiet=a.quiet)
    failed = [v for v in table if results.get(v.out, (1,))[0] != 0]
    print(f"rankine: sweep of {len(table)} runs, {len(table) - len(failed)} finished, {len(failed)} failed; "
          f"table in {a.out}/sweep.csv")
    return 1 if failed else 0


def main(argv=None) -> int:
    from .api import OutputExistsError
    from .backend import BackendError
    from .extras import MissingExtra
    from .io.checkpoint import RunInterrupted
    from .io.output import OutputError
    from .scene.load import SceneError
    from .sim.simulation import InstabilityError

    try:
        a = _parser().parse_args(argv)
        if a.command == "scenes":
            return _cmd_scenes()
        commands = {"resume": _cmd_resume, "surface": _cmd_surface, "render": _cmd_render,
                    "compare": _cmd_compare, "sweep": _cmd_sweep, "run": _cmd_run}
        return commands[a.command](a)
    except SystemExit as exc:          # --help
        return int(exc.code or 0)
    except _UsageError as exc:
        print(f"rankine: error: {exc}", file=sys.stderr)
        return 2
    except (SceneError, OutputExistsError, BackendError, MissingExtra, ValueError) as exc:
        print(f"rankine: error: {exc}", file=sys.stderr)
        return 2
    except InstabilityError as exc:
        print(f"rankine: simulation failed: {exc}", file=sys.stderr)
        return 1
    except OutputError as exc:
        print(f"rankine: output error: {exc}", file=sys.stderr)
        return EXIT_OUTPUT
    except BrokenPipeError:                # `rankine scenes | head`: the reader left
        import os
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except OSError as exc:                 # a write outside the run's own writers (a tool's output)
        where = f"{exc.filename}: " if exc.filename else ""
        print(f"rankine: output error: {where}{exc.strerror or exc}; free space or fix the directory and run "
              "the command again", file=sys.stderr)
        return EXIT_OUTPUT
    except RunInterrupted as exc:
        out = getattr(a, "out", "OUT")
        print(f"rankine: interrupted ({exc}); checkpoint written: `rankine resume {out}` continues", file=sys.stderr)
        return 130
    except KeyboardInterrupt:
        print("rankine: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:               # a bug: one line here, the traceback in a log file
        log = _crash_log()
        print(f"rankine: internal error: {type(exc).__name__}: {exc} (a bug; the details are in {log})",
              file=sys.stderr)
        return 3


def _crash_log() -> str:
    import os
    import tempfile
    import traceback

    fd, path = tempfile.mkstemp(prefix="rankine-crash-", suffix=".log")
    with os.fdopen(fd, "w") as f:
        f.write(" ".join(sys.argv) + "\n\n" + traceback.format_exc())
    return path


def main_entry():
    sys.exit(main())
if __name__ == "__main__":
    main_entry()
