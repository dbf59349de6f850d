"""Compute backend: quadrants initialised once per process.

quadrants (Genesis' maintained fork of Taichi, ``import quadrants as qd``) compiles the particle
kernels for the CPU (LLVM, all cores) or CUDA from one source. It can only be initialised once per
process with one architecture, so every Simulation in a process shares it: asking for another
architecture later is an error, never a silent switch. A CUDA request on a machine without a GPU
fails with a clear message instead of quadrants' default silent CPU fallback.

quadrants keeps at most 512 field trees per process (fields allocated between two kernel launches
share one; a Simulation makes about ten). A process that builds many Simulations one after another
(a test session, a parameter sweep in one worker) calls ``reset()`` between them: it frees every
field and compiled kernel (kernels reload from the on-disk cache), so earlier Simulations must not
be used afterwards.
"""
from __future__ import annotations

import os

import quadrants as qd

ARCHES = ("cpu", "cuda")
_state: dict = {}


class BackendError(RuntimeError):
    """The requested compute backend cannot be provided."""


def init(arch: str = "cpu", threads: int | None = None, debug: bool = False) -> str:
    """Initialise quadrants for ``arch`` ("cpu" or "cuda"); idempotent for the same arch."""
    if arch not in ARCHES:
        raise BackendError(f"unknown arch {arch!r}; choose one of {', '.join(ARCHES)}")
    if _state:
        if _state["arch"] != arch:
            raise BackendError(
                f"the backend was already initialised for {_state['arch']!r} in this process; "
                f"{arch!r} needs a new process")
        return arch
    cache = os.environ.get("RANKINE_KERNEL_CACHE",
                           os.path.join(os.path.expanduser("~"), ".cache", "rankine", "kernels"))
    kw = dict(default_fp=qd.f32, default_ip=qd.i32, log_level="error", offline_cache=True,
              offline_cache_file_path=cache, debug=debug)
    if threads:
        kw["cpu_max_num_threads"] = int(threads)
    if arch == "cuda":
        try:
            qd.init(arch=qd.cuda, enable_fallback=False, **kw)
        except Exception as exc:  # quadrants raises RuntimeError("Arch=[cuda] is not supported")
            raise BackendError(f"--arch cuda was requested but no usable CUDA GPU was found ({exc})") from None
    else:
        qd.init(arch=qd.cpu, **kw)
    _state.update(arch=arch, threads=threads, debug=debug)
    return arch


def reset() -> None:
    """Free all fields and kernels of this process and initialise again with the same settings.
    Simulations built before are invalid afterwards."""
    if not _state:
        return
    settings = dict(_state)
    qd.reset()
    _state.clear()
    init(settings["arch"], settings["threads"], settings["debug"])


def arch() -> str | None:
    """The initialised architecture, or None before init()."""
    return _state.get("arch")


def sync() -> None:
    """Wait for queued kernels (needed for honest timings on CUDA; cheap on CPU)."""
    if _state.get("arch") == "cuda":
        qd.sync()
