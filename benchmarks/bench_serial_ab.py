"""Light kernels on the calling thread against all kernels parallel, in one process (A/B by steps).

Usage: python benchmarks/bench_serial_ab.py [--radius 0.01] [--solver dfsph] [--warmup 100] [--steps 400]

The scene is bench_vs_splishsplash.py's dam break (r = 0.01: 30K fluid particles).

``backend.serial`` runs the light per-step kernels (predict, advect, gravity, the CFL speed, the grid's
count/place/sort/gather, prefix sums, ...) serially below ``backend.SERIAL_BELOW`` elements, because a
parallel launch costs ~50 us of thread-pool hand-off on this machine (benchmarks/bench_launch.py).
This machine's speed drifts by 10-30 % over tens of seconds, so two processes cannot be compared
reliably; here one simulation alternates pairs of steps with the threshold at its value and at 0 (all
parallel; both kernel instances are compiled before timing) and prints the median and mean step of
each. Both settings give the same bits, so the run itself is the same either way.
"""
from __future__ import annotations

import statistics
import sys
import time
from pathlib import Path

from rankine import backend

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_vs_splishsplash import ab_parser, build_dam_break  # noqa: E402


def main():
    a = ab_parser().parse_args()
    sim = build_dam_break(a.radius, a.solver)
    below = backend.SERIAL_BELOW
    for k in range(a.warmup):
        backend.SERIAL_BELOW = below if k % 2 else 0
        sim.step()
    times = {True: [], False: []}
    for k in range(a.steps):
        on = (k // 2) % 2 == 0
        backend.SERIAL_BELOW = below if on else 0
        t = time.perf_counter()
        sim.step()
        times[on].append((time.perf_counter() - t) * 1e3)
    backend.SERIAL_BELOW = below
    print(f"dam break ({a.solver}), r = {a.radius} m, {sim.fluid.n:,} fluid particles, steps {a.warmup}-{a.warmup + a.steps}\n")
    print("| light kernels | steps | median ms/step | mean ms/step |\n|---|---|---|---|")
    for on, label in ((True, f"serial below {below:,} elements (shipped)"), (False, "all parallel")):
        print(f"| {label} | {len(times[on])} | {statistics.median(times[on]):.2f} | {statistics.mean(times[on]):.2f} |")


if __name__ == "__main__":
    main()
