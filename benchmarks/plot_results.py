"""Draw the plots of docs/turbulence.md from the result files in benchmarks/results/ (no simulation).

  python -m benchmarks plot [--results benchmarks/results]

turbulence_dam_break_30k_1s.png: kinetic energy and enstrophy over time of every rankine model run
on the 30K dam break (turbulence_dam_break_30k_1s_<model>.csv, written by bench_turbulence.py
curves), with SPlisHSPlasH 2.19's runs of the same scene dashed.
vs_splishsplash.png: ms per step of rankine and SPlisHSPlasH for each solver and resolution, and the
iterations per step, from vs_splishsplash.json (written by bench_vs_splishsplash.py); drawn when that
file is there.
bodies_dambreak.png: the paths (x and height of the centre of mass over time) of DamBreakWithObjects'
dynamic bodies in rankine and in SPlisHSPlasH, from bodies_dambreak.json (bench_bodies.py); drawn when that
file is there.
still_water.png: the rms speed, the solver iterations and the highest particle above the surface over time, of
rankine and SPlisHSPlasH on the still-water tank, from still_water.json (bench_still_water.py); drawn when that
file is there.
lobovsky.png: the pressure at sensors 1, 3 and 4 of the Lobovsky dam break in both codes and in the experiment,
from lobovsky.json (bench_lobovsky.py); drawn when that file is there.
"""
from __future__ import annotations

import argparse
import csv
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from record import load  # noqa: E402

STEM = "turbulence_dam_break_30k_1s"


def _rows(path: Path) -> list[dict]:
    with open(path) as f:
        return [{k: float(v) for k, v in r.items()} for r in csv.DictReader(f)]


def draw(runs: dict[str, list[dict]], out: Path) -> Path:
    """Kinetic energy and enstrophy over time of each run (rows with time, kinetic_energy, enstrophy);
    names starting with splishsplash_ dashed."""
    import matplotlib
    import matplotlib.figure

    fig = matplotlib.figure.Figure(figsize=(12, 5.5))
    axs = fig.subplots(1, 2)
    colours = matplotlib.colormaps["tab20"].colors
    for k, (name, rows) in enumerate(runs.items()):
        style = dict(ls="--" if name.startswith("splishsplash_") else "-", color=colours[k % len(colours)])
        t = [r["time"] for r in rows]
        axs[0].plot(t, [r["kinetic_energy"] for r in rows], label=name.replace("_", " "), **style)
        axs[1].plot(t, [r["enstrophy"] for r in rows], **style)
    axs[0].set(xlabel="t [s]", ylabel="kinetic energy [J]")
    axs[1].set(xlabel="t [s]", ylabel="enstrophy sum m |omega|^2 [kg/s^2]")
    fig.legend(*axs[0].get_legend_handles_labels(), loc="lower center", ncol=5, fontsize=8, frameon=False)
    fig.tight_layout(rect=(0, 0.12, 1, 1))
    fig.savefig(out, dpi=110)
    return out


def turbulence(results: Path) -> Path:
    runs = {p.stem[len(STEM) + 1:]: _rows(p) for p in sorted(results.glob(f"{STEM}_*.csv"))}
    if not runs:
        raise SystemExit(f"no {STEM}_*.csv in {results}: run `python -m benchmarks turbulence curves` first")
    return draw(runs, results / f"{STEM}.png")


def performance(results: Path) -> Path | None:
    """vs_splishsplash.png from vs_splishsplash.json; None when there is no such file."""
    import matplotlib
    import matplotlib.figure

    path = results / "vs_splishsplash.json"
    if not path.exists():
        return None
    doc = load(path)
    rows = [r for r in doc["results"] if "ms" in r["rankine"] and "ms" in r["splishsplash"]]
    labels = [f"{r['solver'].upper()}\n{r['rankine'].get('n', 0) / 1e3:.0f}K" for r in rows]
    x = range(len(rows))
    fig = matplotlib.figure.Figure(figsize=(10, 4.2))
    axs = fig.subplots(1, 2)
    for k, (code, colour) in enumerate((("rankine", "tab:blue"), ("splishsplash", "tab:orange"))):
        name = "rankine" if code == "rankine" else "SPlisHSPlasH 2.19"
        xs = [i + (k - 0.5) * 0.38 for i in x]
        axs[0].bar(xs, [r[code]["ms"] for r in rows], 0.38, color=colour, label=name)
        axs[1].bar(xs, [r[code].get("its", 0) + r[code].get("its_v", 0) for r in rows], 0.38, color=colour)
    for i, r in zip(x, rows):                  # rankine's time as a share of SPlisHSPlasH's, over each pair
        top = max(r["rankine"]["ms"], r["splishsplash"]["ms"])
        axs[0].annotate(f"{r['rankine']['ms'] / r['splishsplash']['ms']:.2f}x", (i, top), ha="center", va="bottom",
                        fontsize=8)
    m = doc["machine"]
    title = f"{m.get('cpu', '?')}, {doc['settings'].get('threads', '?')} threads, {m.get('date', '?')[:10]}"
    axs[0].set(ylabel="ms per step (median; label: rankine / SPlisHSPlasH)", title=title, xticks=list(x),
               xticklabels=labels)
    axs[1].set(ylabel="solver iterations per step (density + divergence)", xticks=list(x), xticklabels=labels)
    axs[0].title.set_fontsize(8)
    fig.legend(*axs[0].get_legend_handles_labels(), loc="lower center", ncol=2, frameon=False)
    fig.tight_layout(rect=(0, 0.08, 1, 1))
    out = results / "vs_splishsplash.png"
    fig.savefig(out, dpi=110)
    return out


def _finish(fig, axs, results: Path, name: str, ncol: int) -> Path:
    """The legend of the first panel under the panels, the figure saved as results/name.png."""
    fig.legend(*axs[0].get_legend_handles_labels(), loc="lower center", ncol=ncol, frameon=False, fontsize=8)
    fig.tight_layout(rect=(0, 0.08, 1, 1))
    out = results / f"{name}.png"
    fig.savefig(out, dpi=110)
    return out


def bodies(results: Path) -> Path | None:
    """bodies_dambreak.png from bodies_dambreak.json; None when there is no such file."""
    import matplotlib
    import matplotlib.figure

    path = results / "bodies_dambreak.json"
    if not path.exists():
        return None
    doc = load(path)
    rk = doc["results"]["rankine"]
    others = [(list(((doc["results"].get(key) or {}).get("paths") or {}).values()), ls)
              for key, ls in (("splishsplash", "--"), ("splishsplash_akinci", ":"))]
    fig = matplotlib.figure.Figure(figsize=(10, 4.2))
    axs = fig.subplots(1, 2)
    names = {1: "sphere, 200 kg/m^3", 2: "cylinder, 700 kg/m^3", 3: "torus, 100 kg/m^3"}
    for k, (i, path_rk) in enumerate(rk["paths"].items()):
        colour = f"C{k}"
        label = f"RigidBodies.{i}" + (f" ({names[int(i)]})" if int(i) in names else "")
        for c, ax in ((1, axs[0]), (2, axs[1])):
            ax.plot([p[0] for p in path_rk], [p[c] for p in path_rk], color=colour, label=label)
            for paths, ls in others:
                if k < len(paths):
                    ax.plot([p[0] for p in paths[k]], [p[c] for p in paths[k]], color=colour, ls=ls)
    axs[0].set(xlabel="t [s]", ylabel="x of the centre of mass [m]")
    axs[1].set(xlabel="t [s]", ylabel="height y of the centre of mass [m]")
    fig.suptitle(f"DamBreakWithObjects: rankine (solid, {rk['n_fluid']:,} particles, Akinci boundaries) and "
                 "SPlisHSPlasH 2.19 (dashed: its volume maps; dotted: Akinci boundaries)", fontsize=9)
    return _finish(fig, axs, results, "bodies_dambreak", 3)


def still_water(results: Path) -> Path | None:
    """still_water.png from still_water.json; None when there is no such file."""
    import matplotlib
    import matplotlib.figure

    path = results / "still_water.json"
    if not path.exists():
        return None
    doc = load(path)
    fig = matplotlib.figure.Figure(figsize=(12, 3.8))
    axs = fig.subplots(1, 3)
    for k, res in enumerate(doc["results"]):
        for code, ls, name in (("rankine", "-", "rankine"), ("splishsplash", "--", "SPlisHSPlasH 2.19")):
            rows = (res.get(code) or {}).get("rows")
            if not rows:
                continue
            t = [r[0] for r in rows]
            label = f"{name}, {res['solver'].upper()}"
            for c, ax in enumerate(axs, start=1):
                ax.plot(t, [r[c] for r in rows], color=f"C{k}", ls=ls, lw=1, label=label)
    axs[0].axhline(0.01, color="grey", lw=0.8, ls=":")
    axs[0].set(xlabel="t [s]", ylabel="rms speed / sqrt(g H)", yscale="log", title="aim: 0.01 (dotted)")
    axs[1].set(xlabel="t [s]", ylabel="solver iterations a step (density + divergence)")
    axs[2].axhline(2.0, color="grey", lw=0.8, ls=":")
    axs[2].set(xlabel="t [s]", ylabel="highest particle above the surface [r]", title="aim: 2 r (dotted)")
    for ax in axs:
        ax.title.set_fontsize(9)
    return _finish(fig, axs, results, "still_water", 4)


def lobovsky(results: Path) -> Path | None:
    """lobovsky.png from lobovsky.json: each code's sensors (averaged over 0.1 in T) and the experiment's curves."""
    import matplotlib
    import matplotlib.figure
    import numpy as np

    from bench_lobovsky import HEIGHTS, experiment, smoothed

    path = results / "lobovsky.json"
    if not path.exists():
        return None
    doc = load(path)
    exp = experiment()
    fig = matplotlib.figure.Figure(figsize=(12, 3.8))
    axs = fig.subplots(1, len(exp), sharey=True)
    grid = np.arange(0.05, 7.0, 0.01)
    for ax, (s, d) in zip(axs, exp.items()):
        ax.plot(d[:, 0], d[:, 1], color="k", lw=1.6, label="experiment (Lobovsky et al. 2014)")
        for k, (name, run) in enumerate(doc["results"].items()):
            if run.get("rows"):
                a = np.array(run["rows"])
                ax.plot(grid, smoothed(a[:, 0], a[:, s], grid), color=f"C{k}", lw=1,
                        label=f"{name} ({run['n']:,} particles)")
        ax.set(xlabel="T = t sqrt(g / H)", title=f"sensor {s}, {1000 * HEIGHTS[s - 1]:g} mm above the bed")
        ax.title.set_fontsize(9)
    axs[0].set_ylabel("P = p / (rho g H)")
    return _finish(fig, axs, results, "lobovsky", 4)


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m benchmarks plot", description=__doc__.splitlines()[0])
    ap.add_argument("--results", default=str(HERE / "results"))
    results = Path(ap.parse_args(argv).results)
    print(turbulence(results))
    for extra in (performance(results), bodies(results), still_water(results), lobovsky(results)):
        if extra is not None:
            print(extra)


if __name__ == "__main__":
    main()
