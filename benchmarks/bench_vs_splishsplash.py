"""Side-by-side: the same SPlisHSPlasH-format dam break in rankine and in SPlisHSPlasH.

Usage: python -m benchmarks vs-splishsplash [--radii 0.01,0.0063] [--solvers dfsph,iisph]
           [--warmup 100] [--steps 100] [--repeat 1] [--max-error 0.05] [--rankine-max-error E]
           [--rankine-mass-factor F] [--keep-awake rankine|both|none]

Both run the same scene file (Akinci boundary particles, boundaryHandlingMethod 0; DFSPH
(simulationMethod 4) or IISPH (3); fixed dt 2 ms; maxError 0.05 % (--max-error), maxErrorV 0.1 %, both in
the solver's block, the only place pysplishsplash 2.19 reads them from; standard
viscosity 0.01) in their own subprocess with 2 threads. The fluid block is inset from the walls
(fluid_block: SPlisHSPlasH's layers 3r from its wall samples, where it starts without a pressure kick; rankine
does either way; in both the block then drops about 1.5 r onto the floor), and the table shows that both did: the
fastest particle after the first step (g dt = 0.0196 m/s when no pressure acts) and the particles more than 2r
outside the tank at the end (past both codes' wall samples, which lie within 1.2 r of the surface). Both first run
--warmup steps untimed (0.2 s of the column's collapse), then over the --steps timed steps: ms per step
(median; rankine's is the wall time of the whole Simulation.step call, stats included; with
--repeat, the median over alternating runs), ratio, the ratio per particle (the two codes fill the
block with slightly different lattices), iterations per step of the density and of the
divergence solve (each code's own count of error evaluations), the density error and rankine's
stage breakdown. The density error is measured the same way in both, from the particles' SPH
densities: the mean of max(rho - rho0, 0) in % of rho0 ("measured"), averaged over every 10th
timed step; rankine's solver-reported average of its last step is shown beside it. Start-up is
rankine's import, scene build and first step (kernels from the on-disk cache of an earlier run).
Both codes give a fluid particle the mass rho0 (2r)^3 (pysplishsplash 2.19's FluidModel.getMass reads
back 1.000 rho0 (2r)^3 for a fluid block; the 0.8 in its FluidModel::initMasses source is not applied to
blocks); --rankine-mass-factor changes rankine's. SPlisHSPlasH is pysplishsplash 2.19 from PyPI; its import needs
LD_PRELOAD=/lib/x86_64-linux-gnu/libGLdispatch.so.0. rankine holds its CPU wake-up latency request while
it steps, as it does by default (backend.py; --keep-awake none turns it off, --keep-awake both gives
SPlisHSPlasH the same request for its whole run); the footer says whether it could.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))
from record import save  # noqa: E402
BOX = ROOT / "src" / "rankine" / "scenes" / "models" / "UnitBox.obj"


SOLVER_IDS = {"dfsph": 4, "iisph": 3, "wcsph": 0}


# the tank's inside [m], from the origin: the wall x = 0 behind the dam, the floor, two z walls
TANK = (1.6, 1.0, 0.6)
WALL_GAP_RADII = 3.0        # SPlisHSPlasH's fluid layers this far from its wall samples start at rest


def fluid_block(r: float) -> dict:
    """The dam's block [0, 0.5] x [0, 0.8] x [0, 0.6] m, inset from the walls as SPlisHSPlasH needs.

    SPlisHSPlasH (pysplishsplash 2.19) fills a block with layers start + 2r (i + 1), i < round(L / 2r) - 1, and
    samples its walls on the mesh surface. Measured there at the start of the 30K dam break: with the block on
    the walls (layers 2r from them) the first step's density error is 0.8 % and the fluid then expands, its
    median density 12 % under rho0 at step 50; with layers 3r from the walls it starts at rest (0.00 %, fastest
    particle g dt after one step). At r = 6.3 mm the block on the walls also left its last z layer 1.24 r from
    the far wall: fastest particle 9 m/s after one step, 80 particles out of the box by step 140. So the block
    starts r inside the wall at x = 0 and the floor (layers 3r from them, the last layers at least r inside
    x = 0.5 and y = 0.8), and its z extent holds a whole number of layers centred between the z walls, each
    at least 3r from them. rankine centres its own lattice in the block and keeps
    its wall samples 1.2 r behind the surface; it starts without a pressure kick either way. "At rest" is no
    pressure kick, not contact: in both codes this block starts about 1.5 r above where it rests on the floor, drops
    onto it in the first 0.05 s and jets up the back corners (fastest particle 4.4 / 4.3 m/s at step 35 at 115K;
    results_2026-12-16_cpu2_turbulence_stop22.txt), long before the timed window."""
    d, gap = 2 * r, WALL_GAP_RADII * r

    def axis(lo: float, hi: float, free_hi: bool) -> tuple[float, float]:
        # SPlisHSPlasH's layers at lo + gap + 2r k inside [lo, hi], the last at least r (free side) or gap (wall)
        # short of hi, centred between two walls; start and end a whole number of layers apart (no rounding)
        n = math.floor((hi - lo - gap - (r if free_hi else gap)) / d + 1e-9) + 1
        first = lo + gap if free_hi else (lo + hi - (n - 1) * d) / 2
        return first - d, first + n * d

    (x0, x1), (y0, y1), (z0, z1) = axis(0.0, 0.5, True), axis(0.0, 0.8, True), axis(0.0, TANK[2], False)
    return {"denseMode": 0, "start": [x0, y0, z0], "end": [x1, y1, z1]}


def scene(r: float, box: str, solver: str, max_error: float = 0.05) -> dict:
    # pysplishsplash 2.19 reads the solver settings only from the solver's block ("DFSPH", "IISPH"): the same
    # keys flat in Configuration (as in SPlisHSPlasH's own older example scenes) are silently ignored and it
    # runs at its default maxError 0.01 %. Both scripts print the tolerance their solver ended up with.
    block = {"maxIterations": 100, "maxError": max_error}
    if solver == "dfsph":
        block.update(maxIterationsV=100, maxErrorV=0.1, enableDivergenceSolver=True)
    return {
        "Configuration": {"particleRadius": r, "timeStepSize": 0.002, "cflMethod": 0,
                          "simulationMethod": SOLVER_IDS[solver],
                          "boundaryHandlingMethod": 0, "gravitation": [0, -9.81, 0], "stopAt": 10.0,
                          solver.upper(): block, "dataExportFPS": 25, "enableVTKExport": False},
        "Materials": [{"id": "Fluid", "density0": 1000, "viscosityMethod": 1, "viscosity": 0.01}],
        "RigidBodies": [{"geometryFile": box, "translation": [t / 2 for t in TANK], "scale": list(TANK),
                         "isDynamic": False, "isWall": True, "mapInvert": True}],
        "FluidBlocks": [fluid_block(r)],
    }


HEALTH = r'''
def tank(path):    # the tank's inside, widened by 2r: past both codes' wall samples (within 1.2 r of the surface)
    sc = json.load(open(path))
    rb, r = sc["RigidBodies"][0], sc["Configuration"]["particleRadius"]
    c, e = np.array(rb["translation"]), np.array(rb["scale"]) / 2 + 2 * r
    return c - e, c + e
def escaped(x, box):
    return int(((x < box[0]) | (x > box[1])).any(axis=1).sum())
'''

RANKINE = r'''
import time
t_start = time.perf_counter()
import json, sys, statistics, resource
import numpy as np
import rankine
from rankine import backend
backend.init("cpu", threads=2)
HEALTH
box = tank(sys.argv[1])
t0 = time.perf_counter()
sim = rankine.build(sys.argv[1])
build_s = time.perf_counter() - t0
warmup, steps = int(sys.argv[3]), int(sys.argv[2])
ms, its_d, its_v, errs, stages = [], [], [], [], {}
for k in range(warmup + steps):
    t0 = time.perf_counter()
    st = sim.step()
    wall = (time.perf_counter() - t0) * 1e3
    if k == 0:
        startup_s = time.perf_counter() - t_start     # import + build + first step (kernels from the cache)
        kick = float(np.linalg.norm(sim.velocities(), axis=1).max())
    if k >= warmup:
        ms.append(wall); its_d.append(st["pressure_iterations"]); its_v.append(st["divergence_iterations"])
        for key, v in st.items():
            if key.startswith("ms_"):
                stages.setdefault(key[3:], []).append(v)
        if (k - warmup) % 10 == 9:
            rho = sim.densities()
            errs.append(float(100 * np.maximum(rho - sim.rho0, 0).mean() / sim.rho0))
print("RESULT", json.dumps({"n": sim.fluid.n, "nb": sim.boundary.n, "ms": statistics.median(ms),
      "max_error": float(sim.solver.p.maxError),
      "its": statistics.mean(its_d), "its_v": statistics.mean(its_v), "err": st["density_error_avg"],
      "build_s": build_s, "startup_s": startup_s, "err_measured": statistics.mean(errs),
      "stages": {k: statistics.median(v) for k, v in stages.items()}, "keep_awake": backend.keep_awake_status(),
      "kick": kick, "escaped": escaped(sim.positions(), box),
      "rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}))
'''.replace("HEALTH", HEALTH)

SPLISH = r'''
import json, os, sys, time, statistics, resource
import numpy as np
import pysplishsplash as sph
from pysplishsplash import Exec
HEALTH
box = tank(sys.argv[1])
steps, warmup = int(sys.argv[2]), int(sys.argv[4])
if os.environ.get("BENCH_KEEP_AWAKE") == "1":     # the request rankine makes while it steps, for the whole run
    import struct
    _fd = os.open("/dev/cpu_dma_latency", os.O_WRONLY)
    os.write(_fd, struct.pack("i", 0))
times, its_d, its_v, errs = [], [], [], []
state = {"t": None, "k": 0}
def cb():
    now = time.perf_counter()
    state["k"] += 1
    if state["k"] == 1:
        fm = sph.Simulation.getCurrent().getFluidModel(0)
        state["kick"] = max(float(np.linalg.norm(fm.getVelocity(i))) for i in range(fm.numActiveParticles()))
    if state["k"] > warmup:                       # the step that just ended is in the timed window
        times.append((now - state["t"]) * 1e3)
        ts = sph.Simulation.getCurrent().getTimeStep()
        its_d.append(ts.getValueInt(ts.SOLVER_ITERATIONS))
        try:
            its_v.append(ts.getValueInt(ts.SOLVER_ITERATIONS_V))
        except AttributeError:                    # IISPH has no divergence solve
            its_v.append(0)
        if (state["k"] - warmup) % 10 == 0:
            fm = sph.Simulation.getCurrent().getFluidModel(0)
            rho0, n = fm.getDensity0(), fm.numActiveParticles()
            rho = np.fromiter((fm.getDensity(i) for i in range(n)), float, n)
            errs.append(float(100 * np.maximum(rho - rho0, 0).mean() / rho0))
    if state["k"] >= warmup + steps:
        sim = sph.Simulation.getCurrent()
        fm = sim.getFluidModel(0)
        nb = sum(sim.getBoundaryModel(k).numberOfParticles() for k in range(sim.numberOfBoundaryModels()))
        ts = sim.getTimeStep()
        print("RESULT", json.dumps({"n": fm.numActiveParticles(), "nb": nb, "ms": statistics.median(times),
              "max_error": ts.getValueFloat(ts.MAX_ERROR),
              "err_measured": statistics.mean(errs), "its": statistics.mean(its_d), "its_v": statistics.mean(its_v),
              "kick": state["kick"], "escaped": escaped(np.array([np.array(fm.getPosition(i)) for i in
                                                                  range(fm.numActiveParticles())]), box),
              "rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}), flush=True)
        os._exit(0)          # pysplishsplash 2.19 segfaults in its teardown here
    state["t"] = time.perf_counter()              # the error sampling above is not part of the next step
base = Exec.SimulatorBase()
base.init(sceneFile=sys.argv[1], useGui=False, outputDir=sys.argv[3], stopAt=10.0)
base.setTimeStepCB(cb)
state["t"] = time.perf_counter()
base.run()
'''.replace("HEALTH", HEALTH)


def _run(code, args, env):
    p = subprocess.run([sys.executable, "-c", code, *args], capture_output=True, text=True, env=env, timeout=4 * 3600)
    for line in p.stdout.splitlines():
        if line.startswith("RESULT "):
            return json.loads(line[7:])
    return {"error": (p.stderr or p.stdout).strip().splitlines()[-3:]}


def _combine(runs):
    """The first run's results with ms and start-up the medians over the runs (each run's ms kept), RSS the
    largest."""
    ok = [r for r in runs if "ms" in r]
    if not ok:
        return runs[0]
    out = dict(ok[0])
    out["ms_runs"] = [r["ms"] for r in ok]
    out["ms"] = statistics.median(out["ms_runs"])
    out["rss_mb"] = max(r["rss_mb"] for r in ok)
    if "startup_s" in out:                   # the first run may have compiled the kernels
        out["startup_s"] = statistics.median(r["startup_s"] for r in ok)
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m benchmarks vs-splishsplash")
    ap.add_argument("--radii", default="0.01,0.0063")
    ap.add_argument("--steps", type=int, default=100, help="timed steps, after the warm-up")
    ap.add_argument("--warmup", type=int, default=100,
                    help="steps run before the timed window (default 100 = 0.2 s, the column's first collapse)")
    ap.add_argument("--solvers", default="dfsph,iisph")
    ap.add_argument("--max-error", type=float, default=0.05,
                    help="the scene's maxError [%%] for both codes (default 0.05; 0.01 is both codes' default)")
    ap.add_argument("--rankine-max-error", type=float, default=None,
                    help="run rankine with this maxError [%%] instead of --max-error (to compare at the same "
                         "measured density error; the table says so)")
    ap.add_argument("--rankine-mass-factor", type=float, default=None,
                    help="run rankine with this Configuration.particleMassFactor (default 1: the 2r lattice at rest "
                         "density, as SPlisHSPlasH's fluid blocks)")
    ap.add_argument("--repeat", type=int, default=1,
                    help="run each pair this many times, alternating rankine and SPlisHSPlasH, and report the median "
                         "of the runs' medians (this machine is shared: single runs vary by 20-30 %%)")
    ap.add_argument("--keep-awake", choices=["rankine", "both", "none"], default="rankine",
                    help="which code runs with a 0 us CPU wake-up latency request (backend.py; opt-in in rankine): "
                         "rankine (this benchmark's default, RANKINE_KEEP_AWAKE=1), both (SPlisHSPlasH holds it "
                         "for its whole run too) or none")
    a = ap.parse_args(argv)
    tmp = Path(tempfile.mkdtemp(prefix="rk_bench_"))
    shutil.copy(BOX, tmp / "UnitBox.obj")
    env = dict(os.environ, OMP_NUM_THREADS="2")
    env_rk = dict(env, RANKINE_KEEP_AWAKE="0" if a.keep_awake == "none" else "1")
    env_sp = dict(env, LD_PRELOAD="/lib/x86_64-linux-gnu/libGLdispatch.so.0",
                  BENCH_KEEP_AWAKE="1" if a.keep_awake == "both" else "0")
    rows = []
    nan = float("nan")
    for solver in a.solvers.split(","):
        for r in [float(v) for v in a.radii.split(",")]:
            f = tmp / f"dambreak_{solver}_{r}.json"
            f.write_text(json.dumps(scene(r, str(tmp / "UnitBox.obj"), solver, a.max_error), indent=1))
            frk = f
            if a.rankine_max_error is not None or a.rankine_mass_factor is not None:
                s = scene(r, str(tmp / "UnitBox.obj"), solver,
                          a.max_error if a.rankine_max_error is None else a.rankine_max_error)
                if a.rankine_mass_factor is not None:
                    s["Configuration"]["particleMassFactor"] = a.rankine_mass_factor
                frk = tmp / f"dambreak_{solver}_{r}_rk.json"
                frk.write_text(json.dumps(s, indent=1))
            rks, sps = [], []
            for _ in range(a.repeat):
                rks.append(_run(RANKINE, [str(frk), str(a.steps), str(a.warmup)], env_rk))
                sps.append(_run(SPLISH, [str(f), str(a.steps), str(tmp / "out"), str(a.warmup)], env_sp))
                print(f"# {solver} r={r}: rankine {rks[-1]}\n# {solver} r={r}: splishsplash {sps[-1]}", flush=True)
            rk, sp = _combine(rks), _combine(sps)
            rows.append((solver, r, rk, sp))
    print("\n| scene | fluid particles (rk / sph) | boundary samples (rk / sph) | solver | rankine ms/step | "
          "SPlisHSPlasH ms/step | ratio | ratio per particle | "
          "iterations/step density + divergence (rk / sph) | density err % measured (rk / sph) | "
          "rankine solver err % | RSS MB (rk / sph) | "
          "rankine start-up s | maxError % run (rk / sph) | fastest after step 1 m/s (rk / sph) | "
          "through the walls at the end (rk / sph) |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for solver, r, rk, sp in rows:
        ratio = rk.get("ms", nan) / sp["ms"] if "ms" in sp and "ms" in rk else nan
        per = ratio * sp.get("n", nan) / rk.get("n", nan) if rk.get("n") else nan
        print(f"| dam break r={r} | {rk.get('n')} / {sp.get('n')} | {rk.get('nb')} / {sp.get('nb')} | "
              f"{solver.upper()} | "
              f"{rk.get('ms', nan):.1f} | {sp.get('ms', nan):.1f} | {ratio:.2f} | {per:.2f} | "
              f"{rk.get('its', nan):.1f} + {rk.get('its_v', nan):.1f} / {sp.get('its', nan):.1f} + "
              f"{sp.get('its_v', nan):.1f} | "
              f"{rk.get('err_measured', nan):.3f} / {sp.get('err_measured', nan):.3f} | {rk.get('err', nan):.4f} | "
              f"{rk.get('rss_mb', 0):.0f} / {sp.get('rss_mb', 0):.0f} | {rk.get('startup_s', nan):.1f} | "
              f"{rk.get('max_error', nan):.3g} / {sp.get('max_error', nan):.3g} | "
              f"{rk.get('kick', nan):.3f} / {sp.get('kick', nan):.3f} | {rk.get('escaped')} / {sp.get('escaped')} |")
    for solver, r, rk, sp in rows:
        if "stages" in rk:
            print(f"\nrankine {solver} stages at r={r} (median ms): "
                  + ", ".join(f"{k} {v:.1f}" for k, v in rk["stages"].items()))
    if a.repeat > 1:
        for solver, r, rk, sp in rows:
            print(f"\nms per step of each run at {solver} r={r}: rankine "
                  f"{[round(v, 1) for v in rk.get('ms_runs', [])]}, "
                  f"SPlisHSPlasH {[round(v, 1) for v in sp.get('ms_runs', [])]}")
    if a.rankine_max_error is not None:
        print(f"\nrankine ran with maxError {a.rankine_max_error} % (SPlisHSPlasH with the scene's {a.max_error} %)")
    if a.rankine_mass_factor is not None:
        print(f"\nrankine ran with particleMassFactor {a.rankine_mass_factor} "
              "(SPlisHSPlasH's fluid blocks: rho0 (2r)^3)")
    awake = next((rk.get("keep_awake") for _, _, rk, _ in rows if rk.get("keep_awake")), "?")
    print(f"\nCPU wake-up latency request: rankine {awake}; SPlisHSPlasH "
          f"{'held for its whole run' if a.keep_awake == 'both' else 'none (its OpenMP threads spin between loops)'}")
    print(f"\n{a.warmup} warm-up steps, then {a.steps} timed steps; the measured density error is the mean over "
          "every 10th timed step")
    print(f"\nmachine: {os.cpu_count()} cores, {time.strftime('%Y-%m-%d')}, OMP_NUM_THREADS=2 / quadrants 2 threads")
    save("vs_splishsplash", {**vars(a), "threads": 2},
         [{"solver": solver, "radius": r, "rankine": rk, "splishsplash": sp} for solver, r, rk, sp in rows])


if __name__ == "__main__":
    main()
