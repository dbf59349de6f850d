"""The paper's scenes: particles and wall time per step at a chosen resolution.

Usage:
  python -m benchmarks scenes [--scenes tunnel_hemisphere,propeller,stirring]
                                    [--radius 0.025] [--steps 300] [--warmup 5] [--threads 2]

Each (scene, radius) runs in its own subprocess (so peak RSS is its own): build, `warmup` steps
(kernel compilation, first neighbour lists), then `steps` timed steps. Printed per scene: fluid
particles at the start and the end, boundary samples, build time, median and mean ms per step, ms
per simulated second, simulated time covered, the slowest stages (mean ms), pressure iterations
per step, the average density error, and peak RSS. --radius 0 uses each scene's own (paper)
resolution. Nothing is asserted; this prints a table.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from record import save  # noqa: E402


def one(scene: str, radius: float, steps: int, warmup: int, threads: int) -> dict:
    import resource

    import numpy as np

    import rankine
    from rankine import backend
    from rankine.scene.load import load_scene

    backend.init("cpu", threads=threads)
    over = [f"Configuration.particleRadius={radius}"] if radius > 0 else []
    t0 = time.perf_counter()
    ld = load_scene(scene, over)
    sim = rankine.build(ld)
    build_s = time.perf_counter() - t0
    n0, nb = sim.fluid.n, sim.boundary.n
    for _ in range(warmup):
        sim.step()
    t_start = sim.t
    rows = []
    t1 = time.perf_counter()
    for _ in range(steps):
        rows.append(sim.step())
    wall = time.perf_counter() - t1
    ms = np.array([r["step_ms"] for r in rows])
    stages = {k[3:]: float(np.mean([r[k] for r in rows])) for k in rows[0] if k.startswith("ms_")}
    top = sorted(stages.items(), key=lambda kv: -kv[1])[:4]
    return {"scene": scene, "radius": ld.scene.Configuration.particleRadius, "n_fluid_start": n0,
            "n_fluid_end": sim.fluid.n, "n_boundary": nb, "build_s": build_s, "median_ms": float(np.median(ms)),
            "mean_ms": float(ms.mean()), "sim_time": sim.t - t_start, "wall_s": wall,
            "ms_per_sim_s": wall * 1e3 / max(sim.t - t_start, 1e-12),
            "iterations": float(np.mean([r["pressure_iterations"] for r in rows])),
            "density_error": float(np.mean([r["density_error_avg"] for r in rows])),
            "top_stages": top, "rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m benchmarks scenes")
    ap.add_argument("--scenes", default="tunnel_hemisphere,propeller,stirring")
    ap.add_argument("--radius", type=float, default=0.025)
    ap.add_argument("--steps", type=int, default=300)
    ap.add_argument("--warmup", type=int, default=5)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--one", action="store_true", help=argparse.SUPPRESS)
    a = ap.parse_args(argv)
    if a.one:
        print("RESULT " + json.dumps(one(a.scenes, a.radius, a.steps, a.warmup, a.threads)))
        return
    env = {**os.environ, "OMP_NUM_THREADS": str(a.threads)}
    print(f"# bench_scenes.py --radius {a.radius} --steps {a.steps} --warmup {a.warmup} --threads {a.threads}")
    print("| scene | r [m] | fluid particles (start / end) | boundary samples | build s | median ms/step | "
          "mean ms/step | simulated s | wall s per simulated s | iterations/step | density error % | "
          "slowest stages (mean ms) | peak RSS MB |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    results = []
    for scene in a.scenes.split(","):
        out = subprocess.run([sys.executable, __file__, "--one", "--scenes", scene, "--radius", str(a.radius),
                              "--steps", str(a.steps), "--warmup", str(a.warmup), "--threads", str(a.threads)],
                             env=env,
                             capture_output=True, text=True)
        line = next((ln for ln in out.stdout.splitlines() if ln.startswith("RESULT ")), None)
        if line is None:
            results.append({"scene": scene, "failed": out.stderr.strip()[-2000:] or out.returncode})
            print(f"| {scene} | failed: "
                  f"{out.stderr.strip().splitlines()[-1] if out.stderr.strip() else out.returncode} |")
            continue
        r = json.loads(line[7:])
        results.append({"scene": scene, **r})
        stages = ", ".join(f"{k} {v:.1f}" for k, v in r["top_stages"])
        print(f"| {scene} | {r['radius']:g} | {r['n_fluid_start']:,} / {r['n_fluid_end']:,} | {r['n_boundary']:,} | "
              f"{r['build_s']:.1f} | {r['median_ms']:.1f} | {r['mean_ms']:.1f} | {r['sim_time']:.3f} | "
              f"{r['ms_per_sim_s'] / 1e3:.0f} | {r['iterations']:.1f} | {r['density_error']:.3f} | {stages} | "
              f"{r['rss_mb']:.0f} |", flush=True)
    save("scenes", {k: v for k, v in vars(a).items() if k != "one"}, results)


if __name__ == "__main__":
    main()
