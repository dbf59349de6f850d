"""Still water at the scene's own time step, rankine beside SPlisHSPlasH 2.19 on the same scene file.

    python -m benchmarks still-water [--until 3.0] [--solvers dfsph,iisph] [--skip-splishsplash]

The tank a new user builds from SPlisHSPlasH's examples: 0.38 x 0.5 x 0.22 m of water a radius short of the
side walls of a 0.4 x 0.8 x 0.24 m box (UnitBox.obj, a wall), r = 0.01 m, standard viscosity 0.01 m^2/s,
DFSPH or IISPH with maxError 0.05 % (at most 100 iterations), the CFL step capped at 5 ms
(cflMaxTimeStepSize, as SPlisHSPlasH's own scenes), Akinci boundaries (boundaryHandlingMethod 0) in both.
Both codes run the same JSON file; each fills the block its own way (rankine moves a block face within 2 r of a
wall onto it: snapToWalls). Every step each code reports

* the rms speed of the fluid over sqrt(g H), H the water's initial height (top layer + r);
* the solver iterations (density solve, plus DFSPH's divergence solve);
* the highest particle above the water's initial surface, in particle radii.

Writes benchmarks/results/still_water.json; ``python -m benchmarks plot`` draws still_water.png.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from record import save  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
BOX = ROOT / "src" / "rankine" / "scenes" / "models" / "UnitBox.obj"
R, G = 0.01, 9.81
SOLVER_IDS = {"dfsph": 4, "iisph": 3}


def scene(solver: str) -> dict:
    # pysplishsplash 2.19 reads a solver's settings only from its block ("DFSPH", "IISPH")
    block = {"maxIterations": 100, "maxError": 0.05}
    if solver == "dfsph":
        block.update(maxIterationsV=100, maxErrorV=0.1, enableDivergenceSolver=True)
    return {"Configuration": {"particleRadius": R, "timeStepSize": 0.005, "cflMethod": 1, "cflFactor": 1,
                              "cflMaxTimeStepSize": 0.005, "simulationMethod": SOLVER_IDS[solver],
                              "boundaryHandlingMethod": 0, "gravitation": [0, -G, 0], "stopAt": 100.0,
                              solver.upper(): block, "enableVTKExport": False, "enablePartioExport": False},
            "Materials": [{"id": "Fluid", "density0": 1000, "viscosityMethod": 1, "viscosity": 0.01}],
            "RigidBodies": [{"geometryFile": "UnitBox.obj", "translation": [0, 0.4, 0], "scale": [0.4, 0.8, 0.24],
                             "isDynamic": False, "isWall": True, "mapInvert": True}],
            "FluidBlocks": [{"denseMode": 0, "start": [-0.19, 0.0, -0.11], "end": [0.19, 0.5, 0.11]}]}


SPLISH = r'''
import json, math, os, sys, time
import numpy as np
import pysplishsplash as sph
from pysplishsplash import Exec
until, R, G = float(sys.argv[2]), float(sys.argv[4]), float(sys.argv[5])
state = {"rows": [], "H": None, "t0": time.perf_counter()}
def cb():
    sim = sph.Simulation.getCurrent()
    fm = sim.getFluidModel(0)
    n = fm.numActiveParticles()
    x = np.array([fm.getPosition(i) for i in range(n)])
    v = np.array([fm.getVelocity(i) for i in range(n)])
    if state["H"] is None:
        state["H"] = float(x[:, 1].max() + R)          # after the first step: the block as filled (it has not moved)
    H = state["H"]
    ts = sim.getTimeStep()
    its = ts.getValueInt(ts.SOLVER_ITERATIONS)
    try:
        its += ts.getValueInt(ts.SOLVER_ITERATIONS_V)
    except AttributeError:
        pass
    t = sph.TimeManager.getCurrent().getTime()
    state["rows"].append([t, float(np.sqrt((v ** 2).sum(1).mean()) / math.sqrt(G * H)), its,
                          float((x[:, 1].max() + R - H) / R)])
    if t >= until - 1e-9:
        wall = time.perf_counter() - state["t0"]
        print("RESULT", json.dumps({"n": n, "H": H, "rows": state["rows"], "wall_s": wall}), flush=True)
        os._exit(0)          # pysplishsplash 2.19 segfaults in its teardown
base = Exec.SimulatorBase()
base.init(sceneFile=sys.argv[1], useGui=False, outputDir=sys.argv[3], stopAt=until + 1.0)
base.setTimeStepCB(cb)
base.run()
'''


def run_rankine(path: Path, until: float) -> dict:
    import numpy as np

    import rankine
    sim = rankine.build(str(path))
    H = float(sim.positions()[:, 1].max() + R)
    rows, t0 = [], time.perf_counter()
    while sim.t < until - 1e-9:
        st = sim.step()
        x, v = sim.positions(), sim.velocities()
        rows.append([sim.t, float(np.sqrt((v ** 2).sum(1).mean()) / math.sqrt(G * H)),
                     st["pressure_iterations"] + st["divergence_iterations"], float((x[:, 1].max() + R - H) / R)])
    return {"n": sim.fluid.n, "H": H, "rows": rows, "wall_s": time.perf_counter() - t0}


def run_splishsplash(path: Path, until: float) -> dict:
    env = dict(os.environ, LD_PRELOAD="/lib/x86_64-linux-gnu/libGLdispatch.so.0", OMP_NUM_THREADS="2")
    out = tempfile.mkdtemp(prefix="rk_still_")
    p = subprocess.run([sys.executable, "-c", SPLISH, str(path), str(until), out, str(R), str(G)],
                       capture_output=True, text=True, env=env, timeout=4 * 3600)
    for line in p.stdout.splitlines():
        if line.startswith("RESULT "):
            return json.loads(line[7:])
    return {"error": (p.stderr or p.stdout).strip().splitlines()[-3:]}


def summary(res: dict, after: float) -> dict:
    rows = [r for r in res.get("rows", []) if r[0] >= after]
    if not rows:
        return {}
    return {"rms_mean": sum(r[1] for r in rows) / len(rows), "rms_max": max(r[1] for r in rows),
            "its_mean": sum(r[2] for r in rows) / len(rows), "its_max": max(r[2] for r in rows),
            "above_max": max(r[3] for r in rows)}


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m benchmarks still-water")
    ap.add_argument("--until", type=float, default=3.0, help="simulated time [s]")
    ap.add_argument("--solvers", default="dfsph,iisph")
    ap.add_argument("--after", type=float, default=1.5, help="the summary's window starts here [s]")
    ap.add_argument("--skip-splishsplash", action="store_true")
    a = ap.parse_args(argv)
    tmp = Path(tempfile.mkdtemp(prefix="rk_still_scene_"))
    shutil.copy(BOX, tmp / "UnitBox.obj")
    results = []
    for solver in a.solvers.split(","):
        path = tmp / f"tank_{solver}.json"
        path.write_text(json.dumps(scene(solver), indent=1))
        rk = run_rankine(path, a.until)
        sp = None if a.skip_splishsplash else run_splishsplash(path, a.until)
        results.append({"solver": solver, "rankine": rk, "splishsplash": sp,
                        "summary": {"rankine": summary(rk, a.after), "splishsplash": summary(sp or {}, a.after)}})
    print(f"still water, r = {R} m, CFL capped at 5 ms, maxError 0.05 %; from t = {a.after:g} s to {a.until:g} s:")
    print("| solver | code | particles | rms speed / sqrt(g H): mean, max | iterations a step: mean, max "
          "| highest particle above the surface [r] |")
    print("|---|---|---|---|---|---|")
    for res in results:
        for code, name in (("rankine", "rankine"), ("splishsplash", "SPlisHSPlasH 2.19")):
            s, run = res["summary"][code], res[code] or {}
            if not s:
                print(f"| {res['solver']} | {name} | - | {run.get('error', 'not run')} | | |")
                continue
            print(f"| {res['solver'].upper()} | {name} | {run['n']:,} | {s['rms_mean']:.4f}, {s['rms_max']:.4f} | "
                  f"{s['its_mean']:.1f}, {s['its_max']} | {s['above_max']:+.2f} |")
    save("still_water", vars(a), results)
    return 0
