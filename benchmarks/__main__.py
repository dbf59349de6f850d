"""One entry point for the benchmarks, run from the repository root:

    python -m benchmarks vs-splishsplash [options]   the dam break against SPlisHSPlasH 2.19
    python -m benchmarks turbulence MODE [options]   the turbulence models: cost, kernels, curves
    python -m benchmarks scenes [options]            the paper's scenes: step time and memory
    python -m benchmarks soak [options]              a long run's memory, open files and step time
    python -m benchmarks bodies [options]            dynamic bodies on DamBreakWithObjects, against SPlisHSPlasH
    python -m benchmarks still-water [options]       a tank at rest at the scene's own step, against SPlisHSPlasH
    python -m benchmarks lobovsky [options]          the Lobovsky dam break wall pressure, both codes and the experiment
    python -m benchmarks compat [options]            which of SPlisHSPlasH's scene files run (docs/compatibility.md)
    python -m benchmarks gpu time SCENE [options]    a scene timed on CUDA (what gpu.sh runs)
    python -m benchmarks figures FIG --out DIR       the paper's Fig. 2, 3 or 4: runs, grid, curves, movies
    python -m benchmarks plot [options]              the plots, from the result files (no simulation)

Each prints its table and writes its result, with the commit, the date, the CPU model, the cores, the library
versions and the exact settings (record.py), into benchmarks/results/. ``python -m benchmarks NAME --help`` lists
a benchmark's options. SPlisHSPlasH's side needs ``pip install -e ".[bench]"``.
"""
from __future__ import annotations

import importlib
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

COMMANDS = {"vs-splishsplash": "bench_vs_splishsplash", "turbulence": "bench_turbulence", "scenes": "bench_scenes",
            "soak": "soak", "compat": "compat_splishsplash", "bodies": "bench_bodies",
            "still-water": "bench_still_water", "lobovsky": "bench_lobovsky", "gpu": "gpu_check",
            "plot": "plot_results", "figures": "paper_figures"}


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] in ("-h", "--help") or argv[0] not in COMMANDS:
        print(__doc__.strip())
        if argv and argv[0] not in ("-h", "--help"):
            print(f"\nunknown benchmark {argv[0]!r}; one of: {', '.join(COMMANDS)}", file=sys.stderr)
            return 2
        return 0
    return importlib.import_module(COMMANDS[argv[0]]).main(argv[1:]) or 0


if __name__ == "__main__":
    sys.exit(main())
