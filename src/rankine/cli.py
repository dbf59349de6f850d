"""Command line: thin; parses, calls the library, returns an exit code.

  rankine run SCENE -o OUT [--until T] [--steps N] [--arch cpu|cuda] [--threads N]
              [--set KEY=VALUE]... [--resume] [--force] [--quiet] [--no-preview]
  rankine resume OUT [--until T] [--steps N] [--arch cpu|cuda] [--threads N] [--force] [--quiet] [--no-preview]
  rankine scenes

Exit codes: 0 success, 1 the simulation failed (instability), 2 bad input (scene, option, file),
130 interrupted (SIGINT / SIGTERM: the run stops after the current step with a checkpoint),
3 an internal error (a bug: one line, the traceback in a temporary log file).
"""
from __future__ import annotations

import argparse
import signal
import sys
import time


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
    r.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override a scene key, e.g. Configuration.particleRadius=0.03 (repeatable)")
    r.add_argument("--resume", action="store_true", help="continue the run in OUT from its newest checkpoint")
    r.add_argument("--force", action="store_true",
                   help="start over in an output directory of another scene or of an unfinished run; with --resume: "
                        "resume a checkpoint under a changed scene")
    r.add_argument("--quiet", action="store_true", help="no progress bar")
    r.add_argument("--no-preview", action="store_true", help="skip preview.png")
    c = sub.add_parser("resume", help="continue a run directory from its newest checkpoint, with the scene it was started with")
    c.add_argument("out", help="run directory (holds run.json and checkpoints/)")
    c.add_argument("--until", type=float, help="simulated end time [s] (default: the run's own)")
    c.add_argument("--steps", type=int, help="number of further steps (default: to the run's own end)")
    c.add_argument("--arch", choices=["cpu", "cuda"], default="cpu", help="compute backend (default cpu)")
    c.add_argument("--threads", type=_positive_int, default=None, help="CPU threads (default: all cores)")
    c.add_argument("--force", action="store_true", help="resume even if the checkpoint's scene hash differs")
    c.add_argument("--quiet", action="store_true", help="no progress bar")
    c.add_argument("--no-preview", action="store_true", help="skip preview.png")
    sub.add_parser("scenes", help="list the built-in scenes")
    return p


class _Progress:
    """tqdm over simulated time; in a non-TTY log it refreshes every 10 s instead of 0.1 s."""

    def __init__(self, total_time, total_steps, stream):
        self.args = (total_time, total_steps, stream)

    def on_start(self, sim):
        from tqdm import tqdm

        total_time, total_steps, stream = self.args
        tty = stream.isatty()
        self.by_steps = total_time is None
        self.first = sim.step_count
        self.bar = tqdm(total=total_steps if self.by_steps else round(total_time, 6), file=stream,
                        initial=0 if self.by_steps else round(sim.t, 6),
                        unit="step" if self.by_steps else "s", mininterval=0.1 if tty else 10.0,
                        bar_format=("{l_bar}{bar}| {n_fmt}/{total_fmt} steps [{elapsed}<{remaining}{postfix}]" if self.by_steps
                                    else "{l_bar}{bar}| t = {n:.3f}/{total:.3f} s [{elapsed}<{remaining}{postfix}]"),
                        dynamic_ncols=tty)
        self.t0 = time.perf_counter()

    def on_step(self, sim, stats):
        rate = (sim.step_count - self.first) / max(time.perf_counter() - self.t0, 1e-9)
        self.bar.set_postfix_str(f"{rate:.1f} steps/s, {sim.fluid.n} particles, dt {sim.dt:.2e}", refresh=False)
        if self.by_steps:
            self.bar.update(1)
        else:                                   # set n (summed float increments can overshoot the total)
            self.bar.n = min(round(sim.t, 6), self.bar.total)
            self.bar.update(0)

    def on_end(self, sim):
        self.bar.close()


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


def _progress(a, until, steps):
    return [] if a.quiet else [_Progress(until if steps is None else None, steps, sys.stderr)]


def _finish(sim, out, t0) -> int:
    print(f"rankine: {sim.step_count} steps to t = {sim.t:.4g} s, {sim.fluid.n} particles, "
          f"{time.perf_counter() - t0:.1f} s wall; output in {out}")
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
    check_output_dir(a.out, loaded, a.force, a.resume)
    backend.init(a.arch, threads=a.threads)
    until, steps = (a.until, a.steps) if a.resume else end_condition(loaded, a.until, a.steps)
    t0 = time.perf_counter()
    stop = StopOnSignal()
    with _Signals(stop):
        sim = run_to_directory(loaded, a.out, until=until, steps=steps, callbacks=_progress(a, until, steps),
                               force=a.force, preview=not a.no_preview, resume=a.resume, stop=stop)
    return _finish(sim, a.out, t0)


def _cmd_resume(a) -> int:
    from . import backend
    from .api import resume
    from .io.checkpoint import StopOnSignal

    _check_end(a)
    backend.init(a.arch, threads=a.threads)
    t0 = time.perf_counter()
    stop = StopOnSignal()
    with _Signals(stop):
        sim = resume(a.out, until=a.until, steps=a.steps, callbacks=_progress(a, a.until, a.steps), force=a.force,
                     preview=not a.no_preview, stop=stop)
    return _finish(sim, a.out, t0)


def main(argv=None) -> int:
    from .api import OutputExistsError
    from .backend import BackendError
    from .io.checkpoint import RunInterrupted
    from .scene.load import SceneError
    from .sim.simulation import InstabilityError

    try:
        a = _parser().parse_args(argv)
        if a.command == "scenes":
            return _cmd_scenes()
        if a.command == "resume":
            return _cmd_resume(a)
        return _cmd_run(a)
    except SystemExit as exc:          # --help
        return int(exc.code or 0)
    except _UsageError as exc:
        print(f"rankine: error: {exc}", file=sys.stderr)
        return 2
    except (SceneError, OutputExistsError, BackendError, ValueError) as exc:
        print(f"rankine: error: {exc}", file=sys.stderr)
        return 2
    except InstabilityError as exc:
        print(f"rankine: simulation failed: {exc}", file=sys.stderr)
        return 1
    except RunInterrupted as exc:
        out = getattr(a, "out", "OUT")
        print(f"rankine: interrupted ({exc}); checkpoint written: `rankine resume {out}` continues", file=sys.stderr)
        return 130
    except KeyboardInterrupt:
        print("rankine: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:               # a bug: one line here, the traceback in a log file
        log = _crash_log()
        print(f"rankine: internal error: {type(exc).__name__}: {exc} (a bug; the details are in {log})", file=sys.stderr)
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
