"""Two scene files stepped alternately in one process: ms per step, iterations and error of each.

Usage: python benchmarks/bench_ab_scenes.py SCENE_A SCENE_B [--warmup 100] [--steps 100]

For a change that is a scene setting (wall sampling, a tolerance, a solver option): this machine's
speed drifts by 10-30 % over tens of seconds, so two processes are hard to compare; here step k of
A and step k of B run back to back (which goes first alternates), so drift hits both alike. Each
Simulation has its own fields, so the two also share the caches; their absolute times are a little
higher than alone.
"""
from __future__ import annotations

import argparse
import statistics
import time

from rankine import backend


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("scenes", nargs=2)
    ap.add_argument("--warmup", type=int, default=100)
    ap.add_argument("--steps", type=int, default=100)
    a = ap.parse_args()
    backend.init("cpu", threads=2)
    import rankine
    sims = [rankine.build(p) for p in a.scenes]
    res = [[], []]
    for k in range(a.warmup + a.steps):
        for i in ((0, 1) if k % 2 == 0 else (1, 0)):
            t = time.perf_counter()
            st = sims[i].step()
            ms = (time.perf_counter() - t) * 1e3
            if k >= a.warmup:
                res[i].append((ms, st["pressure_iterations"], st["divergence_iterations"], st["density_error_avg"]))
    print("| scene | fluid particles | boundary samples | median ms | mean ms | iterations density + divergence | "
          "solver density error % |")
    print("|---|---|---|---|---|---|---|")
    for i, p in enumerate(a.scenes):
        r = res[i]
        print(f"| {p} | {sims[i].fluid.n} | {sims[i].boundary.set.n} | {statistics.median(x[0] for x in r):.2f} | "
              f"{statistics.mean(x[0] for x in r):.2f} | {statistics.mean(x[1] for x in r):.2f} + "
              f"{statistics.mean(x[2] for x in r):.2f} | {statistics.mean(x[3] for x in r):.4f} |")
    print(f"\nsteps {a.warmup + 1}-{a.warmup + a.steps}; keep-awake: {backend.keep_awake_status()}; "
          f"{time.strftime('%Y-%m-%d')}")


if __name__ == "__main__":
    main()
