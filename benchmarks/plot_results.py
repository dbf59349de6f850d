"""Draw the plots of docs/turbulence.md from the result files in benchmarks/results/ (no simulation).

  python -m benchmarks plot [--results benchmarks/results]

turbulence_dam_break_30k_1s.png: kinetic energy and enstrophy over time of every rankine model run
on the 30K dam break (turbulence_dam_break_30k_1s_<model>.csv, written by bench_turbulence.py
curves), with SPlisHSPlasH 2.19's runs of the same scene dashed.
"""
from __future__ import annotations

import argparse
import csv
from pathlib import Path

HERE = Path(__file__).resolve().parent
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


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m benchmarks plot", description=__doc__.splitlines()[0])
    ap.add_argument("--results", default=str(HERE / "results"))
    print(turbulence(Path(ap.parse_args(argv).results)))


if __name__ == "__main__":
    main()
