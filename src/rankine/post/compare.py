"""Side-by-side comparison of runs: ``rankine compare OUT_A OUT_B ... -o DIR``.

DIR/grid.png    one row per run, one column per time (the frame nearest to it in each run), every
                picture with the same camera and colour range, rows labelled by what differs
                between the runs' scenes (e.g. "vorticityMethod=rankine, beta=0.2"), as in the
                paper's Fig. 2
DIR/curves.png  over simulated time, one line per run: kinetic energy [J], enstrophy [kg/s^2],
                the energy the turbulence model added (cumulative) [J], pressure-solver iterations
                per step and wall time per step [ms] (these two as running means over 25 steps;
                the y range of the step time leaves out the first steps' kernel compilation)
DIR/summary.csv one row per run: its label, steps, final time, final kinetic energy and enstrophy,
                total added energy, mean iterations and median ms per step
DIR/sensors.png when runs have PressureSensors (sensors.csv): one panel per sensor name, its pressure
                [Pa] over simulated time, one line per run that has it
"""
from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np

from ..io.output import atomic
from .render import COLORS, FLUID_CMAP, Scene, color_range, draw, parse_camera, plotter, save_png
from .rundir import RunDir, RunDirError, differences

CURVES = [("kinetic_energy", "kinetic energy [J]", None), ("enstrophy", "enstrophy [kg/s^2]", None),
          ("turbulence_energy", "energy added by the model,\ncumulative [J]", "cumulative"),
          ("pressure_iterations", "pressure iterations per step\n(mean of 25 steps)", "mean"),
          ("step_ms", "wall time per step [ms]\n(mean of 25 steps)", "mean")]
MEAN_STEPS = 25


def _running_mean(y: np.ndarray, k: int) -> np.ndarray:
    if len(y) < k:
        return y
    c = np.cumsum(np.insert(np.nan_to_num(y), 0, 0.0))
    out = np.empty_like(y, dtype=float)
    out[k - 1:] = (c[k:] - c[:-k]) / k
    out[: k - 1] = c[1:k] / np.arange(1, k)
    return out


def _times(runs: list[RunDir], times: list[float] | None, columns: int) -> list[float]:
    if times:
        return list(times)
    end = min(r.require_frames()[-1].time for r in runs)
    start = max(r.require_frames()[0].time for r in runs)
    if columns == 1:
        return [end]
    return list(np.linspace(start, end, columns))


def grid(runs: list[RunDir], labels: list[str], path: Path, times=None, columns: int = 4, color: str = "speed",
         camera: str | None = None, cell=(480, 320), surface: bool = False, progress=None,
         panels: list[Path] | None = None, opacity: float = 1.0) -> Path:
    """The picture grid (rows: runs, columns: times); ``panels``, one path per run and time (row by row),
    also saves each picture on its own."""
    from matplotlib.figure import Figure         # no pyplot: no backend switch, no global state

    ts = _times(runs, times, columns)
    picks = [[r.nearest(t) for t in ts] for r in runs]
    if surface:
        from .surface import surface_run
        for r, row in zip(runs, picks):
            for fr in row:
                surface_run(r.path, "ply", str(fr.index), skip_existing=True)
    ranges = [color_range(r, row, color) for r, row in zip(runs, picks)]     # reads each frame once
    lo, hi = min(c[0] for c in ranges), max(c[1] for c in ranges)
    cam = parse_camera(camera, runs[0], cell[0] / cell[1])
    pv, pl = plotter(cell)
    images = []
    try:
        todo = [(r, fr) for r, row in zip(runs, picks) for fr in row]
        for r, fr in (progress(todo) if progress else todo):
            draw(pl, pv, Scene(r, fr, color, surface, (lo, hi), cam, annotate=False, opacity=opacity), cell)
            images.append(pl.screenshot(return_img=True))
    finally:
        pl.close()
    for p, image in zip(panels or (), images):
        save_png(p, image)
    rows, cols = len(runs), len(ts)
    height = 2.3 * rows + 0.9                    # 0.9 in at the bottom for the colour bar
    fig = Figure(figsize=(3.2 * cols, height))
    axes = fig.subplots(rows, cols, squeeze=False)
    for i in range(rows):
        for j in range(cols):
            ax = axes[i][j]
            ax.imshow(images[i * cols + j])
            ax.set_xticks([])
            ax.set_yticks([])
            for s in ax.spines.values():
                s.set_visible(False)
            ax.set_title(f"t = {picks[i][j].time:.3f} s", fontsize=8, loc="left")
            if j == 0:
                ax.set_ylabel(labels[i].replace(", ", "\n"), fontsize=8)
    fig.tight_layout(rect=(0, 0.9 / height, 1, 1))
    import matplotlib.cm as cm
    import matplotlib.colors as mcolors
    bar_ax = fig.add_axes((0.3, 0.5 / height, 0.4, 0.15 / height))
    fig.colorbar(cm.ScalarMappable(mcolors.Normalize(lo, hi), FLUID_CMAP), cax=bar_ax, orientation="horizontal",
                 label=COLORS[color][1])
    with atomic(path) as tmp:
        fig.savefig(tmp, dpi=110, format="png")
    return path


def curves(runs: list[RunDir], labels: list[str], path: Path) -> Path:
    import matplotlib
    from matplotlib.figure import Figure
    from matplotlib.lines import Line2D

    fig = Figure(figsize=(8, 2.2 * len(CURVES)))
    axes = fig.subplots(len(CURVES), 1, sharex=True)
    palette = matplotlib.rcParams["axes.prop_cycle"].by_key()["color"]
    top = {}
    for k, (r, label) in enumerate(zip(runs, labels)):
        st = r.stats()
        if "time" not in st:
            continue
        for ax, (col, title, how) in zip(axes, CURVES):
            y = st.get(col)
            if y is None or not np.any(np.isfinite(y)):
                continue                      # e.g. no enstrophy without a model: no line, same colours
            if col == "step_ms":              # the first steps compile kernels: keep them off the scale
                top[col] = max(top.get(col, 0.0), 1.5 * float(np.nanpercentile(y[len(y) // 10:], 95)))
            y = np.nancumsum(y) if how == "cumulative" else _running_mean(y, MEAN_STEPS) if how == "mean" else y
            ax.plot(st["time"], y, label=label, lw=1.2, color=palette[k % len(palette)])
    for ax, (col, title, _) in zip(axes, CURVES):
        ax.set_ylabel(title, fontsize=8)
        ax.grid(alpha=0.3)
        if col in top and top[col] > 0:
            ax.set_ylim(0, top[col])
    handles = [Line2D([], [], color=palette[k % len(palette)], label=lab) for k, lab in enumerate(labels)]
    axes[0].legend(handles=handles, fontsize=7, loc="best")
    axes[-1].set_xlabel("simulated time [s]")
    fig.tight_layout()
    with atomic(path) as tmp:
        fig.savefig(tmp, dpi=110, format="png")
    return path


def sensor_curves(runs: list[RunDir], labels: list[str], path: Path) -> Path | None:
    """DIR/sensors.png (see the module's docstring); None when no run has sensors."""
    import matplotlib
    from matplotlib.figure import Figure

    tables = [r.stats("sensors.csv") for r in runs]
    names = list(dict.fromkeys(k for t in tables for k in t if k != "time"))
    if not names:
        return None
    fig = Figure(figsize=(8, 2.2 * len(names)))
    axes = np.atleast_1d(fig.subplots(len(names), 1, sharex=True))
    palette = matplotlib.rcParams["axes.prop_cycle"].by_key()["color"]
    for ax, name in zip(axes, names):
        for k, (t, label) in enumerate(zip(tables, labels)):
            if name in t:
                ax.plot(t["time"], t[name], label=label, lw=1.0, color=palette[k % len(palette)])
        ax.set_ylabel(f"{name} [Pa]", fontsize=8)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7, loc="best")
    axes[-1].set_xlabel("simulated time [s]")
    fig.tight_layout()
    with atomic(path) as tmp:
        fig.savefig(tmp, dpi=110, format="png")
    return path


def summary(runs: list[RunDir], labels: list[str], path: Path) -> Path:
    cols = ["run", "label", "steps", "time", "kinetic_energy", "enstrophy", "added_energy", "mean_iterations",
            "median_step_ms"]
    with atomic(path) as tmp, open(tmp, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(cols)
        for r, label in zip(runs, labels):
            st = r.stats()
            if "time" not in st or not len(st["time"]):
                w.writerow([r.path, label] + [""] * (len(cols) - 2))
                continue

            def last(k):
                return f"{st[k][-1]:.6g}" if k in st else ""
            w.writerow([r.path, label, len(st["time"]), last("time"), last("kinetic_energy"), last("enstrophy"),
                        f"{np.nansum(st.get('turbulence_energy', np.zeros(1))):.6g}",
                        f"{np.nanmean(st.get('pressure_iterations', np.full(1, math.nan))):.3g}",
                        f"{np.nanmedian(st.get('step_ms', np.full(1, math.nan))):.4g}"])
    return path


def compare(outs, dest, times=None, columns: int = 4, color: str = "speed", camera: str | None = None,
            surface: bool = False, progress=None, labels: list[str] | None = None,
            panels: list[Path] | None = None, opacity: float = 1.0) -> dict[str, Path]:
    """Write DIR/grid.png, DIR/curves.png, DIR/summary.csv and, with sensors, DIR/sensors.png for the run
    directories ``outs``; the rows are labelled ``labels`` or, by default, by what differs between the runs'
    scenes."""
    if not outs:
        raise RunDirError("compare needs at least one run directory")
    runs = [RunDir(o) for o in outs]
    if labels is not None and len(labels) != len(runs):
        raise RunDirError(f"{len(labels)} labels for {len(runs)} runs")
    labels = list(labels) if labels is not None else differences(runs)
    dest = Path(dest)
    dest.mkdir(parents=True, exist_ok=True)
    out = {"grid": grid(runs, labels, dest / "grid.png", times, columns, color, camera, surface=surface,
                        progress=progress, panels=panels, opacity=opacity),
           "curves": curves(runs, labels, dest / "curves.png"),
           "summary": summary(runs, labels, dest / "summary.csv")}
    sensors = sensor_curves(runs, labels, dest / "sensors.png")
    if sensors is not None:
        out["sensors"] = sensors
    return out
