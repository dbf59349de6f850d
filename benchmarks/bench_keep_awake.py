"""The CPU wake-up latency request (``backend.stepping``) against none, in one process (A/B).

Usage: python benchmarks/bench_keep_awake.py [--radius 0.01] [--solver dfsph] [--warmup 100] [--steps 400]
           [--launches 1000]

The scene is bench_vs_splishsplash.py's dam break (r = 0.01: 30K fluid particles). quadrants' thread
pool sleeps between parallel loops; where idle CPUs halt and wake slowly, many loops run on one worker
(backend.py). Two tables:

* one pressure pass (DFSPH's kappa pass, the commonest kernel of a step) launched --launches times on
  the state after the warm-up, alternating blocks (--block) with and without the request held: the
  distribution of its time per launch;
* the whole step, alternating blocks of --block / 5 steps with and without the request: median and mean ms.
  The request changes no result, so the run is the same either way.

Needs write access to /dev/cpu_dma_latency (root); it says so and stops otherwise.
"""
from __future__ import annotations

import statistics
import sys
import time
from pathlib import Path

import numpy as np

from rankine import backend

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_vs_splishsplash import ab_parser, build_dam_break  # noqa: E402



def _set(on: bool):
    """Hold the request (on) or drop it now (off)."""
    backend._awake.enabled = on
    if on:
        backend._awake.begin()
        backend._awake.end()
    else:
        with backend._awake.lock:
            backend._awake.release()


def _kappa(sim):
    from rankine.pressure import dfsph_bender2015 as D
    f, b, nb = sim.fluid, sim.boundary.set, sim.neighbors
    t = time.perf_counter()
    D._kernel_kappa(f.n, f["x"], f["v"], f["m"], nb.ff.nbr, nb.ff.span, nb.ff.fw, b["x"], b["v"], b["volume"],
                    nb.fb.nbr, nb.fb.span, nb.fb.fw, sim.rho0, sim.dt, f["rho"], f["alpha"], f["kappa"], 0,
                    D.MIN_NEIGHBORS_DIVERGENCE)
    return (time.perf_counter() - t) * 1e3


def _row(name, ts):
    ts = np.asarray(ts)
    p10, p50, p90 = np.percentile(ts, [10, 50, 90])
    return f"| {name} | {len(ts)} | {ts.min():.3f} | {p10:.3f} | {p50:.3f} | {p90:.3f} | {ts.mean():.3f} |"


def main():
    ap = ab_parser()
    ap.add_argument("--launches", type=int, default=1000)
    ap.add_argument("--block", type=int, default=100,
                    help="launches (and steps / 5) per block of each setting (default 100; the cost of a setting "
                         "builds up: blocks of 10 launches hide most of the difference)")
    a = ap.parse_args()
    sim = build_dam_break(a.radius, a.solver)
    sim.step()
    if backend._awake.fd is None:
        print(f"the CPU wake-up latency request cannot be made here: {backend.keep_awake_status()}")
        return 1
    for k in range(a.warmup - 1):
        sim.step()
    print(f"dam break r={a.radius} {a.solver}: {sim.fluid.n} fluid particles, {sim.boundary.set.n} boundary samples\n")
    print("| kappa pass, 2 threads | launches | min ms | p10 | median | p90 | mean |")
    print("|---|---|---|---|---|---|---|")
    launches = {True: [], False: []}
    if sim.solver.name == "dfsph":
        for k in range(a.launches):
            on = (k // a.block) % 2 == 0
            if k % a.block == 0:
                _set(on)
            launches[on].append(_kappa(sim))
        print(_row("request held", launches[True]))
        print(_row("no request", launches[False]))
    steps = {True: [], False: []}
    block = max(a.block // 5, 1)
    for k in range(a.steps):
        on = (k // block) % 2 == 0
        if k % block == 0:
            _set(on)
        t = time.perf_counter()
        sim.step()
        steps[on].append((time.perf_counter() - t) * 1e3)
    print("\n| whole step | steps | median ms | mean ms |")
    print("|---|---|---|---|")
    for on, name in ((True, "request held"), (False, "no request")):
        print(f"| {name} | {len(steps[on])} | {statistics.median(steps[on]):.2f} | {statistics.mean(steps[on]):.2f} |")
    print(f"\nsteps {a.warmup + 1}-{a.warmup + a.steps}, alternating blocks of {a.block} launches and {block} steps; machine: 2 threads, "
          f"{time.strftime('%Y-%m-%d')}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
