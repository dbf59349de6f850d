"""The GPU check of benchmarks/gpu.sh (one process per architecture: quadrants takes one per process).

  python -m benchmarks gpu compare --out DIR     CUDA against CPU on a small dam break
  python -m benchmarks gpu time SCENE --steps N  one paper scene at full resolution on CUDA

``compare`` runs the same 40 fixed-dt steps (DFSPH + Rankine, r = 0.03 m, 2.5K particles) on each
architecture in a child process and compares the states by particle id: float32 on both, but the
GPU adds in another order and fuses multiply-adds, so the check is a tolerance (position within
1e-3 r on average and 1e-2 r at most, velocity within 1e-3 of the fastest speed, the same
pressure iterations in at least 90 % of the steps), not bit equality.
``time`` prints one table row: scene, particles, steps/s, median ms per step, ms per stage, peak
GPU memory (nvidia-smi), iterations per step.
"""
from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from record import save  # noqa: E402

SMALL = {"Configuration.particleRadius": 0.03, "Configuration.cflMethod": 0, "Configuration.timeStepSize": 0.002,
         "Materials.0.vorticityMethod": "rankine"}


def child_small(arch: str, out: Path, steps: int = 40):
    import rankine
    from rankine import backend

    backend.init(arch)
    sim = rankine.build(rankine.load_scene("dam_break", SMALL))
    its = [sim.step()["pressure_iterations"] for _ in range(steps)]
    np.savez(out, x=sim.by_id("x"), v=sim.by_id("v"), its=np.array(its))


def gpu_memory_mb() -> float:
    try:
        r = subprocess.run(["nvidia-smi", "--query-gpu=memory.used", "--format=csv,noheader,nounits"],
                           capture_output=True, text=True, timeout=10)
        return float(r.stdout.strip().splitlines()[0])
    except Exception:
        return float("nan")


def cmd_compare(out: Path) -> int:
    out.mkdir(parents=True, exist_ok=True)
    res = {}
    for arch in ("cpu", "cuda"):
        t0 = time.perf_counter()
        p = subprocess.run([sys.executable, __file__, "child", arch, str(out / f"{arch}.npz")],
                           capture_output=True, text=True)
        print(f"{arch}: exit {p.returncode} in {time.perf_counter() - t0:.1f} s", flush=True)
        if p.returncode:
            print(p.stderr[-3000:])
            return 1
        res[arch] = np.load(out / f"{arch}.npz")
    a, b = res["cpu"], res["cuda"]
    r = SMALL["Configuration.particleRadius"]
    dx = np.linalg.norm(a["x"] - b["x"], axis=1)
    dv = np.linalg.norm(a["v"] - b["v"], axis=1)
    vmax = np.linalg.norm(a["v"], axis=1).max()
    same_its = float(np.mean(a["its"] == b["its"]))
    ok = dx.mean() < 1e-3 * r and dx.max() < 1e-2 * r and dv.max() < 1e-3 * max(vmax, 1e-6) and same_its >= 0.9
    print(f"CUDA vs CPU after {len(a['its'])} steps: |dx| mean {dx.mean():.3g} m, max {dx.max():.3g} m (r = {r} m); "
          f"|dv| max {dv.max():.3g} m/s (fastest {vmax:.3g} m/s); same iterations in {100 * same_its:.0f} % of steps: "
          f"{'PASS' if ok else 'FAIL'}", flush=True)
    return 0 if ok else 1


def cmd_time(scene: str, steps: int, warmup: int, out: Path | None = None) -> int:
    import rankine
    from rankine import backend

    backend.init("cuda")
    t0 = time.perf_counter()
    sim = rankine.build(rankine.load_scene(scene))
    build_s = time.perf_counter() - t0
    failed = None
    rows = []
    t0 = time.perf_counter()
    try:
        for _ in range(warmup):
            sim.step()
        t0 = time.perf_counter()
        for _ in range(steps):
            rows.append(sim.step())
    except rankine.InstabilityError as exc:       # the full-resolution propeller stops at step 12 (README)
        failed = str(exc).splitlines()[0]
    backend.sync()
    wall = time.perf_counter() - t0
    if not rows:
        print(json.dumps({"scene": scene, "fluid": sim.fluid.n, "failed": failed}), flush=True)
        return 1
    ms = np.array([r["step_ms"] for r in rows])
    stages = {k[3:]: float(np.median([r[k] for r in rows])) for k in rows[0] if k.startswith("ms_")}
    result = {"scene": scene, "fluid": sim.fluid.n, "boundary": sim.boundary.n, "build_s": round(build_s, 1),
                      "steps_timed": len(rows), "failed": failed,
                      "steps_per_s": round(len(rows) / wall, 2), "median_ms": round(float(np.median(ms)), 2),
                      "dt_ms": round(1e3 * float(np.median([r["dt"] for r in rows])), 3),
                      "iterations": round(float(np.mean([r["pressure_iterations"] + r["divergence_iterations"]
                                                          for r in rows])), 1),
                      "gpu_memory_mb": gpu_memory_mb(), "ms_per_stage": {k: round(v, 2) for k, v in stages.items()}}
    print(json.dumps(result), flush=True)
    if out is not None:
        save(f"gpu_{scene}", {"scene": scene, "steps": steps, "warmup": warmup, "arch": "cuda"}, result,
             out / f"gpu_{scene}.json")
    return 0


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m benchmarks gpu")
    sub = ap.add_subparsers(dest="cmd", required=True)
    c = sub.add_parser("compare")
    c.add_argument("--out", default="gpu_out")
    t = sub.add_parser("time")
    t.add_argument("scene")
    t.add_argument("--steps", type=int, default=30)
    t.add_argument("--warmup", type=int, default=5)
    t.add_argument("--out", help="also write the result as DIR/gpu_SCENE.json (benchmarks/record.py)")
    ch = sub.add_parser("child")
    ch.add_argument("arch")
    ch.add_argument("path")
    a = ap.parse_args(argv)
    if a.cmd == "child":
        child_small(a.arch, Path(a.path))
        return 0
    if a.cmd == "compare":
        return cmd_compare(Path(a.out))
    return cmd_time(a.scene, a.steps, a.warmup, Path(a.out) if a.out else None)


if __name__ == "__main__":
    sys.exit(main())
