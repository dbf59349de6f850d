"""Compute backend: quadrants initialised once per process.

quadrants (Genesis' maintained fork of Taichi, ``import quadrants as qd``) compiles the particle
kernels for the CPU (LLVM, all cores) or CUDA from one source. It can only be initialised once per
process with one architecture, so every Simulation in a process shares it: asking for another
architecture later is an error, never a silent switch. A CUDA request on a machine without a GPU
fails with a clear message instead of quadrants' default silent CPU fallback.

quadrants compiles a kernel once for every distinct field it is handed (fields are template
arguments), so a new Simulation with new fields re-instantiates its 50-70 kernels: 2-4 s, even with
the on-disk cache. Fields are therefore allocated through ``field()``: when the object that owns
them is collected (its Simulation is gone), they go to a pool, and the next allocation of the same
type and shape takes one back, zeroed, with its kernels already compiled. A second Simulation of the
same scene in a process then builds and takes its first step in milliseconds, and makes no new
field trees. quadrants keeps at most 512 field trees per process (fields allocated between two
kernel launches share one; a Simulation of new shapes makes about eleven) and the process crashes
at the 513th. So before each build ``ensure_room()`` checks the count: with fewer than
TREE_RESERVE left and no field on loan to a living owner (every earlier Simulation is gone), it
calls ``reset()``, which frees every field, pooled or not, and every compiled kernel (kernels reload
from the on-disk cache: the next build takes a few seconds); with Simulations still alive it raises
BackendError saying what to do. ``field()`` refuses (BackendError) to start a tree past the limit,
so a process never reaches the crash. A process may thus build any number of Simulations of
different sizes one after another (a fuzz test, a resolution sweep in one worker). Kernels are compiled
without fast math, so that a kernel instantiated for pooled fields gives the same bits as one for
fresh fields.

A kernel launch looks its arguments up in a per-kernel cache keyed by the id() of every argument,
floats included, and drops an entry only when one of its field arguments dies. A time step (or any
float computed per call) is a new object at a new address most of the time, so over a long run the
caches grow by an entry per launch that sees new addresses: a 20,000-step soak grew from 162 to 229
MB. ``trim_launch_caches()`` empties those caches (the next launch of each kernel re-reads its
argument types, microseconds; nothing is recompiled); Simulation.step calls it every
TRIM_EVERY steps.
"""
from __future__ import annotations

import gc
import heapq
import os
import struct
import threading
import time
import weakref

import quadrants as qd

ARCHES = ("cpu", "cuda")
_state: dict = {}
_pool: dict[tuple, list] = {}     # (dtype, dim, shape) -> heap of (allocation number, field) of collected owners
_generation = [0]                 # bumped by reset(): fields of an earlier generation are gone
_allocated = [0]                  # fields made so far (their allocation numbers)
_on_loan = [0]                    # fields of this generation whose owner is alive
TREE_LIMIT = 512                  # quadrants' field trees per process (the 513th crashes it)
TREE_RESERVE = 64                 # a build starts afresh (reset) with fewer trees than this left


class BackendError(RuntimeError):
    """The requested compute backend cannot be provided."""


def trees() -> int:
    """Field trees quadrants holds in this process (0 before init)."""
    if not _state:
        return 0
    from quadrants.lang import impl
    return int(impl.get_runtime().prog.get_snode_tree_size())


def ensure_room(reserve: int = TREE_RESERVE) -> None:
    """Before a build: make sure at least ``reserve`` field trees are left (see the module notes)."""
    used = trees()
    if used + reserve <= TREE_LIMIT:
        return
    collect()
    if _on_loan[0] == 0:
        reset()
        return
    raise BackendError(f"this process holds {used} of the {TREE_LIMIT} field trees quadrants allows, and "
                       f"{_on_loan[0]} fields still belong to living Simulations; drop the Simulations you no "
                       "longer need (`del sim`), so that the next build can start afresh, or build the rest "
                       "in a new process")


def field(dtype, shape: int, owner, dim: int = 1):
    """A zeroed field of ``shape`` entries: scalars (dim 1), vectors of ``dim`` or 3x3 matrices (dim 9),
    returned to the pool when ``owner`` is collected. Nothing else may keep it past its owner.
    The pool hands out the earliest-made field of the kind first: a Simulation that allocates in the
    same order as the one before it gets every field in the same role, so each kernel finds its
    instance for exactly that combination of fields already compiled."""
    key = (str(dtype), int(dim), int(shape))
    free = _pool.get(key)
    if free:
        number, f = heapq.heappop(free)
        _kernel_zero(f)
    else:
        if trees() >= TREE_LIMIT:
            raise BackendError(f"quadrants' limit of {TREE_LIMIT} field trees in one process is reached; drop the "
                               "Simulations you no longer need (`del sim`) before building another, or use a "
                               "new process")
        number = _allocated[0]
        _allocated[0] += 1
        if dim == 1:
            f = qd.field(dtype, shape=shape)
        elif dim == 9:
            f = qd.Matrix.field(3, 3, dtype, shape=shape)
        else:
            f = qd.Vector.field(dim, dtype, shape=shape)
    _on_loan[0] += 1
    weakref.finalize(owner, _give_back, _generation[0], key, number, f).atexit = False
    return f


@qd.kernel
def _kernel_zero(f: qd.template()):
    # (field.fill is recompiled at every call for vector fields: quadrants cannot cache its tuple argument)
    for i in qd.grouped(f):
        f[i] = 0                 # broadcast to vectors and matrices; also clears NaN left by a blown-up run


def _give_back(generation: int, key: tuple, number: int, f):
    if generation == _generation[0]:
        _on_loan[0] -= 1
        heapq.heappush(_pool.setdefault(key, []), (number, f))


def collect() -> None:
    """Collect unreachable Simulations now (cycles keep them until the garbage collector runs), so
    that their fields are in the pool for the next one."""
    gc.collect()


def init(arch: str = "cpu", threads: int | None = None, debug: bool = False, keep_awake: bool | None = None) -> str:
    """Initialise quadrants for ``arch`` ("cpu" or "cuda"); idempotent for the same arch. ``keep_awake``
    (CPU only; default: off unless RANKINE_KEEP_AWAKE=1): hold a zero CPU wake-up latency request while
    Simulations step (``stepping``), a machine-wide power setting, so only when asked for."""
    if arch not in ARCHES:
        raise BackendError(f"unknown arch {arch!r}; choose one of {', '.join(ARCHES)}")
    if keep_awake is not None:
        _awake.enabled = bool(keep_awake)
    if _state:
        if _state["arch"] != arch:
            raise BackendError(
                f"the backend was already initialised for {_state['arch']!r} in this process; "
                f"{arch!r} needs a new process")
        return arch
    cache = os.environ.get("RANKINE_KERNEL_CACHE",
                           os.path.join(os.path.expanduser("~"), ".cache", "rankine", "kernels"))
    # fast_math off: with it, LLVM may compile a kernel differently (reassociating sums) for a different
    # combination of field trees, so a Simulation given pooled fields would round differently from a
    # fresh one (measured: boundary volumes 2e-11 apart); without it every combination gives the same
    # bits. Cost on the 30K dam break: within this machine's noise (63-67 against 65-76 ms a step).
    kw = dict(default_fp=qd.f32, default_ip=qd.i32, log_level="error", offline_cache=True, fast_math=False,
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
    _pool.clear()
    _on_loan[0] = 0
    _generation[0] += 1
    qd.reset()
    _state.clear()
    init(settings["arch"], settings["threads"], settings["debug"])


# A parallel loop hands its work to quadrants' thread pool and waits for it: about 50 us a launch on this
# 2-core machine, and a one-field loop over 30,000 particles then takes 90 us against 20 us on the calling
# thread alone. Light loops (a few operations an element, run every step) over
# fewer elements than this therefore run serially on the CPU; on the GPU they never do.
SERIAL_BELOW = 100_000


def serial(n: int) -> bool:
    """Whether a light kernel over n elements runs on the calling thread (its ``serial`` template argument)."""
    return _state.get("arch") == "cpu" and n < SERIAL_BELOW


# quadrants' thread pool puts its workers to sleep on a condition variable after every parallel loop
# and wakes them for the next. Where an idle CPU halts and takes long to wake (a virtual machine's vCPU
# above all: on this one cpuidle haltpoll never polls), the next loop often starts and ends on one
# worker: the 30K dam break's kappa pass took 1.0 ms in half of its launches and 1.9 ms in the other
# half, against 2.0 ms on one thread. OpenMP, which SPlisHSPlasH
# uses, spins between its parallel regions instead. So while a Simulation steps on the CPU, rankine
# holds a Linux PM QoS request for a CPU wake-up latency of 0 us (/dev/cpu_dma_latency): idle CPUs then
# poll instead of halting. It is dropped KEEP_AWAKE_IDLE_S after the last step ends (a script that
# steps, then stops to look at the results, lets the CPUs sleep again) and by the kernel when the
# process ends. Writing the device needs root or a udev rule; without access nothing changes and
# ``keep_awake_status()`` says why.
KEEP_AWAKE_DEVICE = "/dev/cpu_dma_latency"
KEEP_AWAKE_IDLE_S = 0.5


class _KeepAwake:
    def __init__(self):
        self.enabled = os.environ.get("RANKINE_KEEP_AWAKE", "0") == "1"
        self.lock = threading.Lock()
        self.fd: int | None = None
        self.pid = os.getpid()
        self.failed: str | None = None
        self.busy = 0
        self.last = 0.0
        self.held = False                # the request was made at least once

    def _active(self) -> bool:
        return self.enabled and _state.get("arch") == "cpu"

    def _forked(self):
        # a forked child shares the parent's request; it makes its own (the watcher thread is not copied)
        if self.pid != os.getpid():
            self.pid, self.fd, self.busy, self.failed = os.getpid(), None, 0, None

    def begin(self):
        if not self._active():
            return
        with self.lock:
            self._forked()
            self.busy += 1
            if self.fd is None and self.failed is None:
                try:
                    fd = os.open(KEEP_AWAKE_DEVICE, os.O_WRONLY)
                    os.write(fd, struct.pack("i", 0))
                except OSError as exc:
                    self.failed = f"{KEEP_AWAKE_DEVICE}: {exc.strerror}"
                    return
                self.fd, self.held = fd, True
                threading.Thread(target=self._watch, name="rankine-keep-awake", daemon=True).start()

    def end(self):
        if not self._active():
            return
        with self.lock:
            self.busy = max(self.busy - 1, 0)
            self.last = time.monotonic()

    def _watch(self):
        while True:
            time.sleep(KEEP_AWAKE_IDLE_S / 4)
            with self.lock:
                if self.fd is None or self.pid != os.getpid():
                    return
                if self.busy == 0 and time.monotonic() - self.last > KEEP_AWAKE_IDLE_S:
                    self.release()
                    return

    def release(self):
        if self.fd is not None:
            os.close(self.fd)
            self.fd = None

    def status(self) -> str:
        if _state.get("arch") != "cpu":
            return "off (not the CPU backend)"
        if not self.enabled:
            return "off"
        if self.failed:
            return f"unavailable ({self.failed})"
        return "held while stepping" if self.held else "not requested yet"


_awake = _KeepAwake()


class stepping:
    """Context of one simulation step: holds the CPU wake-up latency request (see above) on the CPU."""

    def __enter__(self):
        _awake.begin()

    def __exit__(self, *exc):
        _awake.end()


TRIM_EVERY = 500                # steps between trim_launch_caches() calls (Simulation.step)


def launch_caches():
    """The per-kernel launch caches (quadrants' TemplateMapper) of every kernel rankine has defined."""
    import sys

    for name, module in list(sys.modules.items()):
        if module is None or not (name == "rankine" or name.startswith("rankine.")):
            continue
        for obj in list(vars(module).values()):
            mapper = getattr(getattr(obj, "_primal", None), "mapper", None)
            if mapper is not None and hasattr(mapper, "_mapping_cache"):
                yield mapper


def trim_launch_caches() -> int:
    """Empty every kernel's launch cache (see the module's docstring); returns how many entries went."""
    dropped = 0
    for mapper in launch_caches():
        dropped += len(mapper._mapping_cache)
        mapper._mapping_cache.clear()
        mapper._mapping_cache_tracker.clear()
    gc.collect()                         # an entry's weak references and their callback form a cycle
    return dropped


def keep_awake_status() -> str:
    """Whether the CPU wake-up latency request is in use: "held while stepping", "unavailable (why)",
    "off", ..."""
    return _awake.status()


def arch() -> str | None:
    """The initialised architecture, or None before init()."""
    return _state.get("arch")


def sync() -> None:
    """Wait for queued kernels (needed for honest timings on CUDA; cheap on CPU)."""
    if _state.get("arch") == "cuda":
        qd.sync()
