"""Dynamic rigid bodies on SPlisHSPlasH's DamBreakWithObjects: the coupling's cost and the bodies' paths in both
codes.

    python -m benchmarks bodies [--until 3.0] [--radius R] [--skip-splishsplash]

The scene file ships with SPlisHSPlasH 2.19 (pysplishsplash's data/Scenes); both codes run it unchanged (rankine at
``--radius`` if given, which changes both). Four bodies: the tank (a wall), a sphere (200 kg/m^3), a cylinder (700
kg/m^3) and a torus (100 kg/m^3), dropped into a dam break. Each code reports the centre of mass of every dynamic
body every SAMPLE_S = 0.01 s of simulated time; rankine also the share of its step spent in the coupling (the
``bodies`` stage: the fluid's loads on the bodies, MuJoCo's sub-steps, placing the samples, the boundary grid).
SPlisHSPlasH runs twice, with the scene's own boundary method (2: Bender et al. 2019 volume maps) and with Akinci et
al. 2012 particles (boundaryHandlingMethod 0, rankine's method), both with its own rigid-body solver; rankine samples
the bodies with Akinci particles and runs MuJoCo. The paths are compared, not expected to agree: a dam break is
chaotic, and the codes differ in contacts and collision shapes.

Writes benchmarks/results/bodies_dambreak.json; ``python -m benchmarks plot`` draws bodies_dambreak.png."""
from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from record import save  # noqa: E402

SPLISH = r'''
import json, os, sys, time
import pysplishsplash as sph
from pysplishsplash import Exec
until, sample = float(sys.argv[2]), float(sys.argv[4])
state = {"t0": time.perf_counter(), "paths": {}, "next": 0.0}
def cb():
    sim = sph.Simulation.getCurrent()
    t = sph.TimeManager.getCurrent().getTime()
    if t >= state["next"] - 1e-9:                  # every `sample` seconds of simulated time
        state["next"] += sample
        for k in range(sim.numberOfBoundaryModels()):
            rb = sim.getBoundaryModel(k).getRigidBodyObject()
            if rb.isDynamic():
                p = rb.getPosition()
                state["paths"].setdefault(str(k), []).append([t, float(p[0]), float(p[1]), float(p[2])])
    if t >= until - 1e-9:
        print("RESULT", json.dumps({"wall_s": time.perf_counter() - state["t0"], "paths": state["paths"]}), flush=True)
        os._exit(0)          # pysplishsplash 2.19 segfaults in its teardown
base = Exec.SimulatorBase()
base.init(sceneFile=sys.argv[1], useGui=False, outputDir=sys.argv[3], stopAt=until + 1.0)
base.setTimeStepCB(cb)
base.run()
'''


SAMPLE_S = 0.01          # the paths are recorded at this interval of simulated time [s]


def shipped_scene() -> Path:
    return Path(sys.prefix) / "bin" / "data" / "Scenes" / "DamBreakWithObjects.json"


def run_rankine(scene: Path, until: float, radius: float | None) -> dict:
    import rankine
    overrides = [f"Configuration.particleRadius={radius}"] if radius else []
    t_build = time.perf_counter()
    sim = rankine.build(str(scene), overrides)
    build_s = time.perf_counter() - t_build
    dyn = sim.bodies.dynamic
    paths = {str(i): [] for i in dyn.dynamic}
    step_ms, bodies_ms, parts = [], [], {"loads": [], "mujoco": [], "place": []}
    t0, sample = time.perf_counter(), 0.0
    while sim.t < until - 1e-9:
        st = sim.step()
        if sim.t >= sample - 1e-9:
            sample += SAMPLE_S
            for i in dyn.dynamic:
                paths[str(i)].append([sim.t, *map(float, dyn.center_of_mass(i))])
        if sim.step_count > 10:                              # after the kernels' first compilation
            step_ms.append(st["step_ms"])
            bodies_ms.append(st["ms_bodies"])
            for k in parts:
                parts[k].append(dyn.ms[k])
    return {"n_fluid": sim.fluid.n, "n_boundary": sim.boundary.n, "steps": sim.step_count, "build_s": build_s,
            "wall_s": time.perf_counter() - t0, "step_ms": statistics.median(step_ms),
            "bodies_ms": statistics.median(bodies_ms),
            "bodies_share": statistics.median(b / s for b, s in zip(bodies_ms, step_ms)),
            "parts_ms": {k: statistics.median(v) for k, v in parts.items()}, "paths": paths,
            "mass": {str(i): dyn.mass(i) for i in dyn.dynamic}}


def run_splishsplash(scene: Path, until: float, radius: float | None, boundary: int | None = None) -> dict:
    """SPlisHSPlasH on the scene file, at ``radius`` and with boundaryHandlingMethod ``boundary`` where given."""
    src = scene
    if radius or boundary is not None:
        data = json.loads(scene.read_text())
        if radius:
            data["Configuration"]["particleRadius"] = radius
        if boundary is not None:
            data["Configuration"]["boundaryHandlingMethod"] = boundary
        src = scene.parent / f"_bench_{scene.stem}.json"        # beside the original: its ../models paths hold
        src.write_text(json.dumps(data))
    out = tempfile.mkdtemp(prefix="rk_bodies_")
    env = dict(os.environ, LD_PRELOAD="/lib/x86_64-linux-gnu/libGLdispatch.so.0")
    try:
        p = subprocess.run([sys.executable, "-c", SPLISH, str(src), str(until), out, str(SAMPLE_S)],
                           capture_output=True, text=True, env=env, timeout=4 * 3600)
    finally:
        if src != scene:
            src.unlink(missing_ok=True)
    for line in p.stdout.splitlines():
        if line.startswith("RESULT "):
            return json.loads(line[7:])
    return {"error": (p.stderr or p.stdout).strip().splitlines()[-3:]}


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m benchmarks bodies")
    ap.add_argument("--scene", default=str(shipped_scene()))
    ap.add_argument("--until", type=float, default=3.0, help="simulated time [s]")
    ap.add_argument("--radius", type=float, default=None, help="particle radius [m] (default: the scene's, 0.025)")
    ap.add_argument("--skip-splishsplash", action="store_true")
    a = ap.parse_args(argv)
    scene = Path(a.scene)
    rk = run_rankine(scene, a.until, a.radius)
    sp = None if a.skip_splishsplash else run_splishsplash(scene, a.until, a.radius)
    sp0 = None if a.skip_splishsplash else run_splishsplash(scene, a.until, a.radius, boundary=0)
    print(f"DamBreakWithObjects to t = {a.until:g} s: rankine {rk['n_fluid']:,} fluid particles, {rk['steps']} steps, "
          f"{rk['wall_s']:.0f} s wall")
    print(f"coupling (the bodies stage): {rk['bodies_ms']:.2f} of {rk['step_ms']:.1f} ms a step "
          f"({100 * rk['bodies_share']:.1f} %): loads {rk['parts_ms']['loads']:.2f} ms, MuJoCo "
          f"{rk['parts_ms']['mujoco']:.2f} ms, samples {rk['parts_ms']['place']:.2f} ms")
    print("| body | rankine: centre of mass at the end [m] | SPlisHSPlasH, volume maps | SPlisHSPlasH, Akinci |")
    print("|---|---|---|---|")
    others = [list((o or {}).get("paths", {}).values()) for o in (sp, sp0)]
    fmt = lambda p: "(" + ", ".join(f"{c:.3f}" for c in p[-1][1:]) + ")" if p else "-"   # noqa: E731
    for k, (i, path) in enumerate(rk["paths"].items()):
        cells = [fmt(o[k]) if k < len(o) else "-" for o in others]
        print(f"| RigidBodies.{i} | {fmt(path)} | {' | '.join(cells)} |")
    for name, o in (("volume maps", sp), ("Akinci", sp0)):
        if o and "error" in o:
            print(f"SPlisHSPlasH ({name}) failed:", o["error"])
        elif o:
            print(f"SPlisHSPlasH ({name}): {o['wall_s']:.0f} s wall")
    save("bodies_dambreak", {"scene": scene.name, "until": a.until, "radius": a.radius},
         {"rankine": rk, "splishsplash": sp, "splishsplash_akinci": sp0})
    return 0
