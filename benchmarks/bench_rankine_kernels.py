"""The Rankine refinement's kernels, one by one, on a flowing dam break.

Usage: python benchmarks/bench_rankine_kernels.py [--radius 0.0063] [--warmup 60] [--launches 30]

The scene is bench_vs_splishsplash.py's DFSPH dam break with vorticityMethod rankine (r = 0.0063:
115K fluid particles). After --warmup steps each stage of the refinement is launched --launches times
on that state and its best and median time printed: R1 (the dissipated vorticity), R3 + R4 (the
induced velocity, added to v: v drifts a little over the launches, which does not change the work),
R5 (the curl of the refined velocity), the fresh-particle check, and the whole stage.
"""
from __future__ import annotations

import statistics
import sys
import time
from pathlib import Path

from rankine import backend

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_vs_splishsplash import ab_parser, build_dam_break  # noqa: E402


def _time(fn, launches):
    ts = []
    for _ in range(launches):
        t0 = time.perf_counter()
        fn()
        ts.append((time.perf_counter() - t0) * 1e3)
    return min(ts), statistics.median(ts)


def main():
    ap = ab_parser(radius=0.0063, warmup=60)
    ap.add_argument("--launches", type=int, default=30)
    a = ap.parse_args()
    from rankine.turbulence.vorticity import compute_curl
    sim = build_dam_break(a.radius, a.solver, vorticity="rankine")
    for _ in range(a.warmup):
        st = sim.step()
    model = sim.turbulence
    rc = model.core_radius(sim.dt)
    rows = [("R1 dissipated vorticity", lambda: model.dissipated(sim, sim.dt)),
            ("R3 + R4 induced velocity", lambda: model.induced_velocity(sim, rc)),
            ("R5 curl of the refined velocity", lambda: compute_curl(sim, "v", "omega_prev")),
            ("fresh-particle check", lambda: model.start_fresh(sim)),
            ("whole stage (apply)", lambda: model.apply(sim))]
    print(f"dam break r={a.radius}: {sim.fluid.n} fluid particles; step {a.warmup}: {st['step_ms']:.1f} ms, "
          f"of it the refinement {st['turbulence_ms']:.1f} ms\n")
    print("| kernel | best ms | median ms |")
    print("|---|---|---|")
    for name, fn in rows:
        best, med = _time(fn, a.launches)
        print(f"| {name} | {best:.2f} | {med:.2f} |")
    print(f"\n{a.launches} launches each; keep-awake: {backend.keep_awake_status()}; {time.strftime('%Y-%m-%d')}")


if __name__ == "__main__":
    main()
