"""Soak: a long run of a small scene with frames and checkpoints, watching the process's health.

    python -m benchmarks soak [--steps 20000] [--out DIR] [--every 500]

Runs the built-in hydrostatic tank (water at rest, r = 0.02 m by default: 1,200 particles) through ``rankine.api.
run_to_directory`` for ``--steps`` steps, with frames at the scene's rate and a checkpoint every
simulated second, and samples every ``--every`` steps: resident memory (VmRSS), open file handles
(/proc/self/fd) and the median step time of the window. Writes benchmarks/results/soak.csv (one row
per sample) and soak.json (the machine, versions and the end-against-warm-up ratios), and prints
the table. The warm-up is the first sample after 10 % of the steps; "end" is the last sample.
"""
from __future__ import annotations

import argparse
import csv
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from record import RESULTS, save  # noqa: E402


def rss_mb() -> float:
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024.0
    return float("nan")


def open_files() -> int:
    return len(os.listdir("/proc/self/fd"))


class Probe:
    def __init__(self, every: int):
        self.every, self.rows, self.window = every, [], []

    def on_step(self, sim, stats):
        self.window.append(float(stats["step_ms"]))
        if sim.step_count % self.every == 0:
            self.rows.append({"step": sim.step_count, "time": sim.t, "rss_mb": rss_mb(), "open_files": open_files(),
                              "median_step_ms": float(np.median(self.window)), "wall_s": time.perf_counter()})
            self.window = []
            r = self.rows[-1]
            print(f"{r['step']:>7d} {r['time']:9.3f} s {r['rss_mb']:9.1f} MB {r['open_files']:6d} fds "
                  f"{r['median_step_ms']:8.2f} ms", flush=True)


def main(argv=None):
    p = argparse.ArgumentParser(prog="python -m benchmarks soak", description=__doc__.splitlines()[0])
    p.add_argument("--steps", type=int, default=20000)
    p.add_argument("--every", type=int, default=500)
    p.add_argument("--radius", type=float, default=0.02)
    p.add_argument("--out", help="run directory (default: a temporary one, removed afterwards)")
    a = p.parse_args(argv)

    import rankine
    from rankine.api import run_to_directory
    from rankine.io import checkpoint

    loaded = rankine.load_scene("hydrostatic_tank", {"Configuration.particleRadius": a.radius,
                                                     "Configuration.checkpointInterval": 1.0})
    tmp = None if a.out else tempfile.TemporaryDirectory(prefix="rankine-soak-")
    out = Path(a.out or tmp.name) / "run"
    probe = Probe(a.every)
    print(f"{'step':>7s} {'t':>11s} {'RSS':>12s} {'files':>10s} {'step':>11s}")
    sim = run_to_directory(loaded, out, steps=a.steps, callbacks=[probe], preview=False, force=True)
    frames = len(list((out / "frames").glob("particles_*.vtu")))
    ckpts = len(checkpoint.listing(out))
    rows = probe.rows
    warm = next(r for r in rows if r["step"] >= 0.1 * a.steps)
    end = rows[-1]
    ratios = {k: end[k] / warm[k] for k in ("rss_mb", "open_files", "median_step_ms")}
    info = {"steps": sim.step_count, "particles": sim.fluid.n, "simulated_s": sim.t, "frames": frames,
            "checkpoints_kept": ckpts, "warm_up": warm, "end": end, "end_over_warm_up": ratios}
    RESULTS.mkdir(exist_ok=True)
    with open(RESULTS / "soak.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    save("soak", {**vars(a), "out": None}, info)
    print(f"\n{sim.step_count} steps, {sim.fluid.n} particles, {sim.t:.1f} s simulated, {frames} frames")
    print(f"{'':16s} {'warm-up':>10s} {'end':>10s} {'end/warm-up':>12s}")
    for k, label in (("rss_mb", "RSS [MB]"), ("open_files", "open files"), ("median_step_ms", "step [ms]")):
        print(f"{label:16s} {warm[k]:10.2f} {end[k]:10.2f} {ratios[k]:12.3f}")
    if tmp is not None:
        tmp.cleanup()


if __name__ == "__main__":
    main()
