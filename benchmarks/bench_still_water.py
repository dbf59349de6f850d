"""Still water at the scene's own time step, rankine beside SPlisHSPlasH 2.19 on the same scene file.

    python -m benchmarks still-water [--until 3.0] [--solvers dfsph,iisph] [--skip-splishsplash]
    python -m benchmarks still-water --dam-break [--until 8.0] [--solvers dfsph,iisph] [--radius 0.01]
    python -m benchmarks still-water --pressure [--cap 0.002] [--until 1.5]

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

``--dam-break`` runs rankine's built-in ``dam_break`` (a 0.5 x 0.8 x 0.6 m column in a 1.6 x 1.0 x 0.6 m tank, r =
0.01 m, 30,000 particles, CFL step capped at 5 ms) to 8 s and, every 0.25 s from 2 s, measures how still the water
is once the wave has broken. The tank's first standing wave (period about 2.2 s) is still swinging then: in real
water it would take minutes to decay, so the water cannot be at rest. What is measured separates it from noise:

* the rms speed over sqrt(g H) (H the mean depth), split into the large-scale flow (the velocity averaged over a
  sphere of radius 2h, h = 4 r the kernel's support) and the particle-scale rest (v minus that average);
* the largest distance from a particle to its nearest neighbour, in r (a particle thrown more than 2 r above the
  surface is more than 4 r from every other);
* the exported pressure over rho g (eta - y) of the particles more than 2 h from the walls and the local surface
  eta (the top of the particles in each 2h x 2h column), mean and RMS of the ratio.

Writes benchmarks/results/dam_break_calm.json.

``--pressure`` runs rankine alone on the same tank with the CFL step capped at ``--cap`` (2 ms) and asks whether the
pressure holds from step to step, for DFSPH at minIterations 2 (SPlisHSPlasH's default), 5, 10 and 20, DFSPH at
maxError 0.01 %, and IISPH at its defaults. For each: the pressure a sensor flush with the floor's centre reads
(Simulation.wall_pressure) over rho g H in each of the last PRESSURE_STEPS steps, the snapshot's exported pressure
over rho g (H - y) of the particles more than 2 h from the walls and the free surface (mean and RMS), the density
solve's iterations over those steps and the rms speed over sqrt(g H). Writes
benchmarks/results/still_water_pressure.json.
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


def calm(sim) -> dict:
    """The stillness measures of the docstring for the current state of a dam_break simulation."""
    import numpy as np
    from scipy.spatial import cKDTree

    from rankine.kernels.cubic_spline import w_np
    x, v, p, r, h = sim.positions(), sim.velocities(), sim.pressures(), sim.r, sim.h
    tree = cKDTree(x)
    nearest = tree.query(x, k=2)[0][:, 1]
    smooth = np.zeros_like(v)
    for i, near in enumerate(tree.query_ball_point(x, 2 * h)):
        w = w_np(np.linalg.norm(x[near] - x[i], axis=1), 2 * h)
        smooth[i] = (w[:, None] * v[near]).sum(0) / w.sum()
    cells = [tuple(c) for c in np.floor(x[:, [0, 2]] / (2 * h)).astype(int)]
    top: dict = {}
    for c, y in zip(cells, x[:, 1]):
        top[c] = max(top.get(c, -1.0), y)
    eta = np.array([top[c] for c in cells]) + r
    H = float(np.mean(list(top.values()))) + r
    lo, hi = sim.boundary.set.numpy("x").min(0), sim.boundary.set.numpy("x").max(0)
    inner = (np.all(x[:, [0, 2]] > lo[[0, 2]] + 2 * h, axis=1) & np.all(x[:, [0, 2]] < hi[[0, 2]] - 2 * h, axis=1)
             & (x[:, 1] > 2 * h) & (x[:, 1] < eta - 2 * h))
    ratio = p[inner] / (1000.0 * G * (eta[inner] - x[inner, 1]))
    u = math.sqrt(G * H)
    rms = lambda a: float(np.sqrt((a ** 2).sum(1).mean())) / u  # noqa: E731
    return {"t": sim.t, "H": H, "rms": rms(v), "rms_large": rms(smooth), "rms_particle": rms(v - smooth),
            "nearest_max_r": float(nearest.max() / r), "p_mean": float(ratio.mean()),
            "p_rms": float(np.sqrt(((ratio - 1.0) ** 2).mean())), "n_inner": int(inner.sum()),
            "surface_range": [float(eta.min()), float(eta.max())]}


def run_dam_break(solver: str, radius: float, until: float) -> dict:
    import rankine
    sim = rankine.build("dam_break", {"Configuration.particleRadius": radius, "Configuration.simulationMethod": solver})
    rows, t0, nxt = [], time.perf_counter(), 2.0
    while sim.t < until - 1e-9:
        sim.step()
        if sim.t >= nxt - 1e-9:
            rows.append(calm(sim))
            nxt += 0.25
    return {"solver": solver, "n": sim.fluid.n, "radius": radius, "rows": rows, "wall_s": time.perf_counter() - t0}


PRESSURE_STEPS = 60
PRESSURE_VARIANTS = [("dfsph", {"minIterations": 2}), ("dfsph", {"minIterations": 5}), ("dfsph", {"minIterations": 10}),
                     ("dfsph", {"minIterations": 20}), ("dfsph", {"maxError": 0.01}), ("iisph", {})]


def run_pressure(path: Path, solver: str, settings: dict, cap: float, until: float) -> dict:
    import numpy as np

    import rankine
    data = json.loads(path.read_text())
    data["Configuration"]["cflMaxTimeStepSize"] = cap
    data["Configuration"][solver.upper()].update(settings)
    path.write_text(json.dumps(data, indent=1))
    sim = rankine.build(str(path))
    floor, its = [], []
    while sim.t < until - 1e-9:
        st = sim.step()
        floor.append(float(sim.wall_pressure([[0.0, 0.0, 0.0]], [0.0, 1.0, 0.0])[0]))
        its.append(st["pressure_iterations"])
        floor, its = floor[-PRESSURE_STEPS:], its[-PRESSURE_STEPS:]
    x, p, v = sim.positions(), sim.fluid.numpy("p"), sim.velocities()
    h, surface = 4 * R, float(x[:, 1].max() + R)
    inner = ((np.abs(x[:, 0]) < 0.2 - 2 * h) & (np.abs(x[:, 2]) < 0.12 - 2 * h) & (x[:, 1] > 2 * h)
             & (x[:, 1] < surface - 2 * h))
    ratio = p[inner] / (1000.0 * G * (surface - x[inner, 1]))
    fl = np.array(floor) / (1000.0 * G * surface)
    return {"solver": solver, "settings": settings, "dt": sim.dt, "floor_min": float(fl.min()),
            "floor_max": float(fl.max()), "floor_mean": float(fl.mean()), "p_mean": float(ratio.mean()),
            "p_rms": float(np.sqrt(((ratio - 1.0) ** 2).mean())), "its_min": min(its), "its_max": max(its),
            "its_mean": sum(its) / len(its), "rms": float(np.sqrt((v ** 2).sum(1).mean()) / math.sqrt(G * surface))}


def main_pressure(a) -> int:
    tmp = Path(tempfile.mkdtemp(prefix="rk_still_scene_"))
    shutil.copy(BOX, tmp / "UnitBox.obj")
    results = []
    for solver, settings in PRESSURE_VARIANTS:
        path = tmp / f"tank_{solver}.json"
        path.write_text(json.dumps(scene(solver), indent=1))
        results.append(run_pressure(path, solver, settings, a.cap, a.until))
    print(f"still water, r = {R} m, CFL capped at {a.cap * 1e3:g} ms, at t = {a.until:g} s (floor and iterations over "
          f"the last {PRESSURE_STEPS} steps):")
    print("| solver | settings | floor / rho g H: min-max | p / rho g (H - y): mean, RMS | iterations: min-max, mean "
          "| rms speed / sqrt(g H) |")
    print("|---|---|---|---|---|---|")
    for r in results:
        print(f"| {r['solver'].upper()} | {json.dumps(r['settings'])} | {r['floor_min']:.2f}-{r['floor_max']:.2f} | "
              f"{r['p_mean']:.3f}, {100 * r['p_rms']:.1f} % | {r['its_min']}-{r['its_max']}, {r['its_mean']:.1f} | "
              f"{r['rms']:.4f} |")
    save("still_water_pressure", vars(a), results)
    return 0


def main_dam_break(a) -> int:
    results = [run_dam_break(s, a.radius, a.until) for s in a.solvers.split(",")]
    print(f"built-in dam_break, r = {a.radius} m, from 2 s to {a.until:g} s every 0.25 s (rms speeds over sqrt(g H)):")
    print("| solver | t [s] | rms speed | large-scale | particle-scale | farthest nearest neighbour [r] "
          "| p / rho g (eta - y): mean, RMS |")
    print("|---|---|---|---|---|---|---|")
    for res in results:
        for row in res["rows"][::2]:                                     # every 0.5 s in the table
            print(f"| {res['solver'].upper()} | {row['t']:.2f} | {row['rms']:.4f} | {row['rms_large']:.4f} | "
                  f"{row['rms_particle']:.4f} | {row['nearest_max_r']:.2f} | {row['p_mean']:.3f}, {row['p_rms']:.3f} |")
    save("dam_break_calm", vars(a), results)
    return 0


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m benchmarks still-water")
    ap.add_argument("--until", type=float, default=3.0, help="simulated time [s]")
    ap.add_argument("--solvers", default="dfsph,iisph")
    ap.add_argument("--after", type=float, default=1.5, help="the summary's window starts here [s]")
    ap.add_argument("--skip-splishsplash", action="store_true")
    ap.add_argument("--dam-break", action="store_true", help="the built-in dam break's stillness after it settles")
    ap.add_argument("--radius", type=float, default=0.01, help="--dam-break: particle radius [m]")
    ap.add_argument("--pressure", action="store_true", help="whether the pressure holds from step to step at --cap")
    ap.add_argument("--cap", type=float, default=0.002, help="--pressure: the CFL step's cap [s]")
    a = ap.parse_args(argv)
    if a.pressure:
        if a.until == 3.0:
            a.until = 1.5
        return main_pressure(a)
    if a.dam_break:
        if a.until == 3.0:
            a.until = 8.0
        return main_dam_break(a)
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
