"""The Lobovsky et al. (2014) dam break (H = 300 mm): pressure on the downstream wall, rankine and SPlisHSPlasH 2.19
against the experiment.

    python -m benchmarks lobovsky [--radius 0.005] [--solvers dfsph,iisph] [--skip-splishsplash]

The built-in scene ``lobovsky_2014`` (the experiment's 1610 x 600 x 150 mm tank, a 600 x 300 x 150 mm column, dry
bed, Akinci walls, CFL step capped at 1 ms, maxError 0.05 %), run to T = t sqrt(g / H) = 7. Every step both codes
read the scene's PressureSensors (3, 15, 30 and 80 mm above the bed on the downstream wall's centre line) with the
same functions (rankine.post.probes.wall_sensor and wall_pressure_at: the fluid's normal force on the wall's
boundary samples within h / 2 of the sensor over their area). For SPlisHSPlasH the force uses its stored DFSPH
multipliers, which hold the applied k = rho0 p / rho^2 times dt^2 (density solve) and times dt (divergence solve);
its block is inset 1.5 r from the walls: touching them, its first step throws the water up at 6-9 m/s. The summary
per sensor, on the signal averaged over 0.1 in T (the experiment's curves are medians of many repetitions):

* the impact: the first T at which P = p / (rho g H) passes 0.3, against the experiment's;
* the level after the impact: the mean P over 3 <= T <= 5.7 over the experiment's;
* the RMS difference from the experiment's curve over 3 <= T <= 7, in rho g H.

Writes benchmarks/results/lobovsky.json; ``python -m benchmarks plot`` draws lobovsky.png.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from record import save  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "tests" / "data" / "validation" / "lobovsky_2014_h300_pressure.csv"
SCENE = ROOT / "src" / "rankine" / "scenes" / "lobovsky_2014.json"
H, G, RHO0 = 0.3, 9.81, 1000.0
SENSORS = [[s["position"], s["normal"]] for s in json.loads(SCENE.read_text())["PressureSensors"]]   # sensors 1-4
HEIGHTS = tuple(c[1] for c, _ in SENSORS)     # above the bed [m]
T_END = 7.0


def experiment() -> dict[int, np.ndarray]:
    d = np.genfromtxt(DATA, delimiter=",", comments="#", skip_header=5)
    return {int(s): d[d[:, 0] == s, 1:] for s in np.unique(d[:, 0])}


def smoothed(T, P, grid):
    k = np.ones(int(round(0.1 / (grid[1] - grid[0]))))
    return np.convolve(np.interp(grid, T, P), k, mode="same") / np.convolve(np.ones(len(grid)), k, mode="same")


def compare(rows: list) -> dict:
    """Per sensor with data (1, 3, 4): impact time, level after the impact and RMS difference."""
    a = np.array(rows)
    grid = np.arange(0.05, T_END, 0.01)
    out = {}
    for s, d in experiment().items():
        sm = smoothed(a[:, 0], a[:, s], grid)
        after, late = (grid >= 3.0) & (grid <= 5.7), (grid >= 3.0) & (grid <= T_END)
        level_exp = float(np.interp(grid[after], d[:, 0], d[:, 1]).mean())
        out[s] = {"impact": float(grid[np.argmax(sm > 0.3)]) if (sm > 0.3).any() else None,
                  "impact_exp": float(d[np.argmax(d[:, 1] > 0.3), 0]),
                  "level": float(sm[after].mean()), "level_exp": level_exp,
                  "level_ratio": float(sm[after].mean() / level_exp),
                  "rms": float(np.sqrt(np.mean((sm[late] - np.interp(grid[late], d[:, 0], d[:, 1])) ** 2))),
                  "peak": float(sm.max()), "peak_exp": float(d[:, 1].max())}
    return out


def run_rankine(radius: float, solver: str) -> dict:
    import rankine
    sim = rankine.build("lobovsky_2014", {"Configuration.particleRadius": radius,
                                          "Configuration.simulationMethod": solver})
    rows, t0 = [], time.perf_counter()
    while sim.t < T_END * np.sqrt(H / G):
        sim.step()
        p = sim.read_sensors() / (RHO0 * G * H)
        rows.append([round(sim.t * np.sqrt(G / H), 5)] + [round(float(v), 4) for v in p])
    return {"n": sim.fluid.n, "rows": rows, "wall_s": time.perf_counter() - t0}


SPLISH = r'''
import json, os, sys, time
import numpy as np
import pysplishsplash as sph
from pysplishsplash import Exec
from rankine.post.probes import wall_pressure_at, wall_sensor
scene, until, sensors = sys.argv[1], float(sys.argv[2]), json.loads(sys.argv[3])
H, G, RHO0 = float(sys.argv[4]), float(sys.argv[5]), 1000.0
h = 4 * json.load(open(scene))["Configuration"]["particleRadius"]
st = {"rows": [], "t0": time.perf_counter()}
def cb():
    sim = sph.Simulation.getCurrent()
    fm = sim.getFluidModel(0)
    n = fm.numActiveParticles()
    if "xb" not in st:
        bm = sim.getBoundaryModel(0)
        st["xb"] = np.array([bm.getPosition(j) for j in range(bm.numberOfParticles())], dtype=float)
        st["vb"] = np.array([bm.getVolume(j) for j in range(bm.numberOfParticles())], dtype=float)
        st["m"] = np.array([fm.getMass(i) for i in range(n)], dtype=float)
        st["sensors"] = [wall_sensor(st["xb"], c, nn, h / 2, h) for c, nn in sensors]
    dt = sph.TimeManager.getCurrent().getTimeStepSize()
    dt_div = st.get("dt", dt)                   # its divergence solve ran before this step's CFL update
    st["dt"] = dt
    x = np.array(fm.getFieldBuffer("position"), dtype=float).reshape(-1, 3)[:n]
    rho = np.array(fm.getFieldBuffer("density"), dtype=float)[:n]
    k = (np.array(fm.getFieldBuffer("p / rho^2"), dtype=float)[:n] / dt ** 2
         + np.array(fm.getFieldBuffer("p_v / rho^2"), dtype=float)[:n] / dt_div)
    p = k * rho * rho / RHO0                    # its a_i = -sum_j V_j (k_i + k_j) gradW: k = rho0 p / rho^2
    P = wall_pressure_at(x, st["m"], rho, p, st["xb"], st["vb"], RHO0, st["sensors"], h) / (RHO0 * G * H)
    t = sph.TimeManager.getCurrent().getTime()
    st["rows"].append([round(t * (G / H) ** 0.5, 5)] + [round(float(v), 4) for v in P])
    if t >= until - 1e-9:
        wall = time.perf_counter() - st["t0"]
        print("RESULT", json.dumps({"n": n, "rows": st["rows"], "wall_s": wall}), flush=True)
        os._exit(0)          # pysplishsplash 2.19 segfaults in its teardown
base = Exec.SimulatorBase()
base.init(sceneFile=scene, useGui=False, outputDir=os.path.dirname(scene) + "/out", stopAt=until + 1.0)
base.setTimeStepCB(cb)
base.run()
'''


def splishsplash_scene(radius: float) -> dict:
    s = json.loads(SCENE.read_text())
    c = s["Configuration"]
    inset = 1.5 * radius
    block = {"maxIterations": 100, "maxError": c["maxError"], "maxIterationsV": 100, "maxErrorV": c["maxErrorV"],
             "enableDivergenceSolver": True}
    return {"Configuration": {"particleRadius": radius, "timeStepSize": c["cflMaxTimeStepSize"], "cflMethod": 1,
                              "cflFactor": c["cflFactor"], "cflMaxTimeStepSize": c["cflMaxTimeStepSize"],
                              "simulationMethod": 4, "boundaryHandlingMethod": 0, "gravitation": c["gravitation"],
                              "stopAt": 100.0, "DFSPH": block, "enableVTKExport": False,
                              "enablePartioExport": False},
            "Materials": [{"id": "Fluid", "density0": RHO0, "viscosityMethod": 1, "viscosity": 0.0}],
            "RigidBodies": [dict(s["RigidBodies"][0], geometryFile="UnitBox.obj", isDynamic=False)],
            "FluidBlocks": [{"denseMode": 0, "start": [inset, inset, inset],
                             "end": [0.6 - inset, 0.3, 0.15 - inset]}]}


def run_splishsplash(radius: float) -> dict:
    tmp = Path(tempfile.mkdtemp(prefix="rk_lobovsky_"))
    (tmp / "UnitBox.obj").write_bytes((SCENE.parent / "models" / "UnitBox.obj").read_bytes())
    path = tmp / "lobovsky.json"
    path.write_text(json.dumps(splishsplash_scene(radius), indent=1))
    env = dict(os.environ, LD_PRELOAD="/lib/x86_64-linux-gnu/libGLdispatch.so.0", OMP_NUM_THREADS="2")
    until = T_END * np.sqrt(H / G)
    p = subprocess.run([sys.executable, "-c", SPLISH, str(path), str(until), json.dumps(SENSORS), str(H), str(G)],
                       capture_output=True, text=True, env=env, timeout=4 * 3600)
    for line in p.stdout.splitlines():
        if line.startswith("RESULT "):
            return json.loads(line[7:])
    return {"error": (p.stderr or p.stdout).strip().splitlines()[-3:]}


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m benchmarks lobovsky")
    ap.add_argument("--radius", type=float, default=0.005, help="particle radius [m] (the scene's own: 0.005)")
    ap.add_argument("--solvers", default="dfsph,iisph", help="rankine's solvers")
    ap.add_argument("--skip-splishsplash", action="store_true")
    a = ap.parse_args(argv)
    runs = {f"rankine {s.upper()}": run_rankine(a.radius, s) for s in a.solvers.split(",")}
    if not a.skip_splishsplash:
        runs["SPlisHSPlasH 2.19 DFSPH"] = run_splishsplash(a.radius)
    for run in runs.values():
        if "rows" in run:
            run["summary"] = compare(run["rows"])
    print(f"Lobovsky et al. 2014, H = 300 mm, r = {a.radius} m; P = p / (rho g H), averaged over 0.1 in T:")
    print("| code | particles | sensor | impact T (exp) | mean P, 3 <= T <= 5.7 (exp) | RMS difference, 3 <= T <= 7 |")
    print("|---|---|---|---|---|---|")
    for name, run in runs.items():
        if "summary" not in run:
            print(f"| {name} | - | | {run.get('error')} | | |")
            continue
        for s, m in run["summary"].items():
            imp = "-" if m["impact"] is None else f"{m['impact']:.2f}"
            print(f"| {name} | {run['n']:,} | {s} | {imp} ({m['impact_exp']:.2f}) | {m['level']:.3f} "
                  f"({m['level_exp']:.3f}, x{m['level_ratio']:.2f}) | {m['rms']:.3f} |")
    save("lobovsky", vars(a), runs)
    return 0


if __name__ == "__main__":
    sys.exit(main())
