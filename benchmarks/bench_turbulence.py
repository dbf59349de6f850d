"""Turbulence models: cost per step, and energy/enstrophy over a dam break, rankine vs SPlisHSPlasH.

Usage:
  python -m benchmarks turbulence cost   [--radius 0.0063] [--warmup 100] [--steps 60] [--models none,rankine,...]
                                               [--no-splishsplash]
  python -m benchmarks turbulence kernels [--radius 0.0063] [--warmup 100]
  python -m benchmarks turbulence curves [--radius 0.0063] [--until 1.0] [--models ...] [--splishsplash]
                                               [--out benchmarks/results/turbulence_curves]

Models are named as the material's vorticityMethod, with block entries after '@' joined by '+'
(rankine@beta=0.2, micropolar@vorticity=0.4), or a preset: rankine_literal (two-sided delta_omega,
nu 0.05 in eq. 2 and r_c, no limits, no energy budget), vorticity_refinement_splishsplash (eq. 2 without its limit).

The scene is the dam break of bench_vs_splishsplash.py (DFSPH, Akinci boundaries, fixed dt 2 ms,
maxError 0.05 %, standard viscosity 0.01); r = 0.0063 m gives 113K fluid particles. Models:
none, rankine (Wang et al. 2020, defaults: beta 0.6), micropolar (Bender et al. 2017,
SPlisHSPlasH defaults), vorticity_confinement (epsilon 0.01), vorticity_refinement (Liu et al.
2021, coefficient 1, nu 0.05). Each run is its own subprocess with 2 threads.

cost: median ms per step (the --steps after --warmup untimed steps) with each model; for rankine also the model's
own stage time; for SPlisHSPlasH (pysplishsplash 2.19: vorticityMethod 1 micropolar, 2 vorticity
confinement, 3 vorticity refinement) the step time with and without the model. The cost of a model
is (ms with - ms without) / ms without, from the same run of this script.

kernels: the best of 30 calls of each kernel of the Rankine refinement (R1's two loops, R3 + R4, R5).

curves: kinetic energy, enstrophy (sum m |omega|^2, the SPH curl with V_j = m_j / rho_j; the
baseline computes it with Configuration.computeVorticity) and the energy each model added, at
every 0.1 s; a CSV per model and a PNG of both curves in --out. A run the stability monitor stops (InstabilityError)
keeps its rows up to then, and the table says where and why it stopped.
"""
from __future__ import annotations

import argparse
import json
import os
import shutil
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from bench_vs_splishsplash import BOX, SPLISH, _run, scene  # noqa: E402
from plot_results import draw  # noqa: E402
from record import save  # noqa: E402

MODELS = ["none", "rankine", "micropolar", "vorticity_confinement", "vorticity_refinement"]
SPLISH_IDS = {"none": 0, "micropolar": 1, "vorticity_confinement": 2, "vorticity_refinement": 3}
BLOCKS = {"rankine": "Wang et al. 2020", "micropolar": "Bender et al. 2017",
          "vorticity_confinement": "Vorticity confinement", "vorticity_refinement": "Liu et al. 2021"}
# the paper's method taken literally: two-sided delta_omega, one nu (0.05) in eq. 2 and r_c, no limits
PRESETS = {"rankine_literal": ("rankine", {"deltaOmega": "signed", "idealViscosity": 0.05, "limitCoreRadius": False,
                                            "limitDiffusion": False, "limitEnergy": "none"}),
           "vorticity_refinement_splishsplash": ("vorticity_refinement", {"limitDiffusion": False})}


def model_params(spec: str) -> tuple[str, dict]:
    """'rankine', 'rankine@beta=0.2', 'micropolar@vorticity=0.4', or a preset: the method and its block's entries."""
    if spec in PRESETS:
        return PRESETS[spec][0], dict(PRESETS[spec][1])
    method, _, rest = spec.partition("@")
    params = {}
    for item in filter(None, rest.split("+")):
        k, _, v = item.partition("=")
        params[k] = json.loads(v) if v[:1].isdigit() or v in ("true", "false") else v
    return method, params

RANKINE_COST = r'''
import json, sys, statistics
import rankine
from rankine import backend
backend.init("cpu", threads=2)
sim = rankine.build(sys.argv[1])
ms, turb, its = [], [], []
steps, warmup = int(sys.argv[2]), int(sys.argv[3])
for k in range(warmup + steps):
    st = sim.step()
    if k >= warmup:
        ms.append(st["step_ms"]); turb.append(st["turbulence_ms"])
        its.append(st["pressure_iterations"] + st["divergence_iterations"])
print("RESULT", json.dumps({"n": sim.fluid.n, "ms": statistics.median(ms), "turb_ms": statistics.median(turb),
                            "its": statistics.mean(its)}))
'''

RANKINE_KERNELS = r'''
import json, sys, time
import numpy as np
import rankine
from rankine import backend
from rankine.turbulence import rankine_wang2020 as rw, vorticity as vo
backend.init("cpu", threads=2)
sim = rankine.build(sys.argv[1])
for _ in range(int(sys.argv[2])):
    sim.step()
m, f, nb = sim.turbulence, sim.fluid, sim.neighbors
dt, rc = sim.dt, m.core_radius(sim.dt)
parts = {
    "R1 eq. 2 and curl": lambda: vo.ideal_and_actual(sim, dt, m.ideal_nu(dt), True, "omega_ideal", "omega_act"),
    "R1 kernel average": lambda: rw._kernel_lost(f.n, f["V"], f["m"], nb.ff.nbr, nb.ff.span, nb.ff.fw, sim.h,
                                                 sim.rho0, f["omega_ideal"], f["omega_act"], False,
                                                 f["energy_lost"], f["delta_omega"], f["energy_cap"]),
    "R3 + R4": lambda: m.induced_velocity(sim, rc),
    "R5 curl": lambda: vo.compute_curl(sim, "v", "omega_prev"),
}
best = {}
for name, fn in parts.items():
    ts = []
    for _ in range(30):
        backend.sync(); t0 = time.perf_counter(); fn(); backend.sync(); ts.append((time.perf_counter() - t0) * 1e3)
    best[name] = min(ts)
print("RESULT", json.dumps({"n": f.n, "best_ms": best}))
'''

RANKINE_CURVES = r'''
import json, os, sys, csv
import rankine
from rankine import backend
backend.init("cpu", threads=2)
sim = rankine.build(sys.argv[1])
until, out = float(sys.argv[2]), sys.argv[3]
rows, added, stopped = [], 0.0, None
next_t = 0.0
while sim.t < until - 1e-9:
    try:
        st = sim.step()
    except rankine.InstabilityError as e:         # keep the rows so far: where a model blows up is a result
        stopped = str(e).split(";")[0]
        break
    added += st["turbulence_energy"]
    if sim.t >= next_t - 1e-9:
        rows.append({"time": sim.t, "kinetic_energy": st["kinetic_energy"], "enstrophy": st["enstrophy"],
                     "added_energy": added, "step_ms": st["step_ms"]})
        next_t += 0.1
if rows:
    with open(out, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0])); w.writeheader(); w.writerows(rows)
elif os.path.exists(out):                         # no stale CSV of an earlier run beside this run's results
    os.remove(out)
print("RESULT", json.dumps({"rows": rows, "n": sim.fluid.n, "stopped": stopped}))
'''


SPLISH_CURVES = r'''
import json, os, sys
import numpy as np
from scipy.spatial import cKDTree
import pysplishsplash as sph
from pysplishsplash import Exec
from rankine.kernels.cubic_spline import grad_w_np
until, out = float(sys.argv[2]), sys.argv[3]
sc = json.load(open(sys.argv[1]))
h = 4 * sc["Configuration"]["particleRadius"]
rows, state = [], {"next": 0.0}
def sample(t):
    fm = sph.Simulation.getCurrent().getFluidModel(0)
    n = fm.numActiveParticles()
    x = np.array([np.array(fm.getPosition(i)) for i in range(n)])
    v = np.array([np.array(fm.getVelocity(i)) for i in range(n)])
    rho = np.fromiter((fm.getDensity(i) for i in range(n)), float, n)
    m = np.fromiter((fm.getMass(i) for i in range(n)), float, n)
    pairs = cKDTree(x).query_pairs(h, output_type="ndarray")
    I, J = np.concatenate([pairs[:, 0], pairs[:, 1]]), np.concatenate([pairs[:, 1], pairs[:, 0]])
    d = x[I] - x[J]
    keep = np.einsum("pa,pa->p", d, d) < h * h
    I, J, d = I[keep], J[keep], d[keep]
    c = (m[J] / rho[J])[:, None] * np.cross(v[I] - v[J], grad_w_np(d, h))      # the SPH curl, eq. 1
    w = np.stack([np.bincount(I, c[:, k], n) for k in range(3)], 1)
    rows.append({"time": t, "kinetic_energy": float(0.5 * m @ (v * v).sum(1)),
                 "enstrophy": float(m @ (w * w).sum(1)), "added_energy": float("nan"), "step_ms": float("nan")})
def cb():
    t = sph.TimeManager.getCurrent().getTime()
    if t >= state["next"] - 1e-9:
        sample(t)
        state["next"] += 0.1
    if t >= until - 1e-9:
        import csv
        with open(out, "w", newline="") as fh:
            wr = csv.DictWriter(fh, fieldnames=list(rows[0])); wr.writeheader(); wr.writerows(rows)
        print("RESULT", json.dumps({"rows": rows, "n": len(rows), "stopped": None}), flush=True)
        os._exit(0)          # pysplishsplash 2.19 segfaults in its teardown
base = Exec.SimulatorBase()
base.init(sceneFile=sys.argv[1], useGui=False, outputDir=sys.argv[4], stopAt=until + 0.01)
base.setTimeStepCB(cb)
base.run()
'''


def _scene_file(tmp: Path, r: float, model: str, splish: bool, speed_limit: float | None = None) -> Path:
    s = scene(r, str(tmp / "UnitBox.obj"), "dfsph")
    if speed_limit is not None and not splish:
        s["Configuration"]["speedLimit"] = speed_limit
    mat = s["Materials"][0]
    method, params = model_params(model)
    if splish:
        mat["vorticityMethod"] = SPLISH_IDS[method]
    else:
        mat["vorticityMethod"] = method
        if method == "none":
            s["Configuration"]["computeVorticity"] = True
    if params:
        mat[BLOCKS[method]] = params
    f = tmp / f"dam_{'sph' if splish else 'rk'}_{model.replace('@', '_').replace('=', '')}_{r}.json"
    f.write_text(json.dumps(s, indent=1))
    return f


def cost(a, tmp, env):
    rows = {}
    for model in a.models.split(","):
        rk = _run(RANKINE_COST, [str(_scene_file(tmp, a.radius, model, False)), str(a.steps), str(a.warmup)], env)
        sp = {}
        if model_params(model)[0] in SPLISH_IDS and not a.no_splishsplash:
            sp = _run(SPLISH, [str(_scene_file(tmp, a.radius, model, True)), str(a.steps), str(tmp / "out"),
                               str(a.warmup)],
                      dict(env, LD_PRELOAD="/lib/x86_64-linux-gnu/libGLdispatch.so.0"))
        rows[model] = (rk, sp)
        print(f"# {model}: rankine {rk} | splishsplash {sp}", flush=True)
    nan = float("nan")
    rk0, sp0 = rows["none"][0].get("ms", nan), rows["none"][1].get("ms", nan)
    print(f"\ndam break r = {a.radius} m, {rows['none'][0].get('n')} fluid particles (rankine), DFSPH, dt 2 ms, "
          f"median of {a.steps} steps after {a.warmup} warm-up steps")
    print("\n| model | rankine ms/step | rankine cost (step) | rankine model stage ms (share of step) | "
          "SPlisHSPlasH ms/step | SPlisHSPlasH cost (step) |")
    print("|---|---|---|---|---|---|")
    for model, (rk, sp) in rows.items():
        ms = rk.get("ms", nan)
        sms = sp.get("ms", nan) if sp else nan
        stage = rk.get("turb_ms", nan)
        print(f"| {model} | {ms:.1f} | {(ms - rk0) / rk0:+.1%} | {stage:.1f} ({stage / ms:.1%}) | "
              f"{sms:.1f} | {(sms - sp0) / sp0:+.1%} |")
    return {model: {"rankine": rk, "splishsplash": sp} for model, (rk, sp) in rows.items()}


def kernels(a, tmp, env):
    """Best of 30 calls of each kernel of the Rankine refinement, after --warmup steps."""
    res = _run(RANKINE_KERNELS, [str(_scene_file(tmp, a.radius, "rankine", False)), str(a.warmup)], env)
    if "best_ms" not in res:
        print(f"failed: {res.get('error')}")
        return res
    print(f"\ndam break r = {a.radius} m, {res['n']} fluid particles, DFSPH, after {a.warmup} steps: best of 30 calls")
    print("\n| kernel | ms |\n|---|---|")
    for name, ms in res["best_ms"].items():
        print(f"| {name} | {ms:.2f} |")
    print(f"| sum | {sum(res['best_ms'].values()):.2f} |")
    return res


def curves(a, tmp, env):
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    results = {}
    models = a.models.split(",")
    for model in ([] if a.no_rankine else models):
        res = _run(RANKINE_CURVES, [str(_scene_file(tmp, a.radius, model, False, a.speed_limit)), str(a.until),
                                    str(out / f"{model}.csv")], env)
        results[model] = res.get("rows", [])
        why = f"; stopped: {res['stopped']}" if res.get("stopped") else res.get("error", "")
        print(f"# {model}: {len(results[model])} rows {why}", flush=True)
    if a.splishsplash:
        for model in models:
            if model_params(model)[0] not in SPLISH_IDS:
                continue
            name = f"splishsplash_{model}"
            res = _run(SPLISH_CURVES, [str(_scene_file(tmp, a.radius, model, True)), str(a.until),
                                       str(out / f"{name}.csv"), str(tmp / "out")],
                       dict(env, LD_PRELOAD="/lib/x86_64-linux-gnu/libGLdispatch.so.0"))
            results[name] = res.get("rows", [])
            print(f"# {name}: {len(results[name])} rows {res.get('error', '')}", flush=True)
    models = list(results)
    times = [r["time"] for r in max(results.values(), key=len)]
    for key, unit in (("kinetic_energy", "J"), ("enstrophy", "kg/s^2"), ("added_energy", "J")):
        print(f"\n{key} [{unit}] at t [s] (nan: the run had stopped)")
        print("| t | " + " | ".join(models) + " |")
        print("|---" * (len(models) + 1) + "|")
        for k, t in enumerate(times):
            vals = [results[m][k][key] if k < len(results[m]) else float("nan") for m in models]
            print(f"| {t:.2f} | " + " | ".join(f"{v:.4g}" for v in vals) + " |")
    print(f"\nplot: {draw(results, out / 'energy_enstrophy.png')}")
    return results


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m benchmarks turbulence")
    ap.add_argument("mode", choices=["cost", "curves", "kernels"])
    ap.add_argument("--radius", type=float, default=0.0063)
    ap.add_argument("--steps", type=int, default=60, help="cost: timed steps, after the warm-up")
    ap.add_argument("--warmup", type=int, default=100,
                    help="cost: untimed steps first (0.2 s of the column's collapse)")
    ap.add_argument("--until", type=float, default=1.0)
    ap.add_argument("--out", default=str(HERE / "results" / "turbulence_curves"))
    ap.add_argument("--models", default=",".join(MODELS), help="the models to run (cost: none must be among them)")
    ap.add_argument("--no-splishsplash", action="store_true", help="cost: rankine only")
    ap.add_argument("--speed-limit", type=float, help="curves: Configuration.speedLimit of rankine's runs [m/s] "
                    "(0: the speed check off; default: the monitor's own)")
    ap.add_argument("--no-rankine", action="store_true", help="curves: SPlisHSPlasH's runs only (with --splishsplash)")
    ap.add_argument("--splishsplash", action="store_true",
                    help="curves: also SPlisHSPlasH 2.19's models on the same scene "
                         "(its energy added is not known: nan)")
    a = ap.parse_args(argv)
    tmp = Path(tempfile.mkdtemp(prefix="rk_turb_"))
    shutil.copy(BOX, tmp / "UnitBox.obj")
    env = dict(os.environ, OMP_NUM_THREADS="2")
    results = {"cost": cost, "curves": curves, "kernels": kernels}[a.mode](a, tmp, env)
    print(f"\nmachine: {os.cpu_count()} cores, {time.strftime('%Y-%m-%d')}, OMP_NUM_THREADS=2 / quadrants 2 threads, "
          f"CPU wake-up latency request {'on' if env.get('RANKINE_KEEP_AWAKE') == '1' else 'off'} (RANKINE_KEEP_AWAKE)")
    save(f"turbulence_{a.mode}", {**vars(a), "threads": 2}, results,
         Path(a.out) / "results.json" if a.mode == "curves" else None)


if __name__ == "__main__":
    main()
