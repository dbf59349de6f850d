"""What every benchmark writes beside its table: the result as JSON, with the machine and the software that made it.

``save(name, settings, results)`` writes ``benchmarks/results/<name>.json``:

    {"benchmark": name, "settings": {...the exact arguments...}, "machine": {...}, "software": {...},
     "results": ...}

``machine``: the date (UTC), the CPU model, the cores this process may use and the machine's total, the OS, and
whether the CPU wake-up latency request was on (``RANKINE_KEEP_AWAKE``). ``software``: the git commit (with
``+dirty`` when the working tree had changes), and the versions of Python, rankine, quadrants, numpy and, when
installed, pysplishsplash. ``plot_results.py`` and docs/performance.md read these files back.
"""
from __future__ import annotations

import datetime
import json
import os
import platform
import subprocess
from importlib import metadata
from pathlib import Path

HERE = Path(__file__).resolve().parent
RESULTS = HERE / "results"
PACKAGES = ("rankine", "quadrants", "numpy", "pysplishsplash")


def cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def commit() -> str:
    def git(*args):
        return subprocess.run(["git", *args], cwd=HERE, capture_output=True, text=True, timeout=10).stdout.strip()
    try:
        rev = git("rev-parse", "HEAD")
        return (rev + ("+dirty" if git("status", "--porcelain", "--untracked-files=no") else "")) if rev else "unknown"
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def versions() -> dict:
    out = {"python": platform.python_version()}
    for name in PACKAGES:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = None
    return out


def run_info() -> dict:
    """The machine and the software of this run."""
    usable = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    return {"machine": {"date": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
                        "cpu": cpu_model(), "cores_usable": usable, "cores_total": os.cpu_count(),
                        "os": f"{platform.system()} {platform.release()}", "arch": platform.machine(),
                        "keep_awake": os.environ.get("RANKINE_KEEP_AWAKE", "0") == "1"},
            "software": {"commit": commit(), **versions()}}


def portable(value):
    """A setting as it can be recorded: an absolute path inside the repository made relative to it, one outside
    reduced to its last component (a result file names no machine's directories)."""
    if isinstance(value, str) and value.startswith("/"):
        p = Path(value)
        try:
            return str(p.resolve().relative_to(HERE.parent))
        except ValueError:
            return f"<outside the repository>/{p.name}"
    return value


def save(name: str, settings: dict, results, out: Path | str | None = None) -> Path:
    """Write the result file of one benchmark run (atomically) and return its path."""
    path = Path(out) if out is not None else RESULTS / f"{name}.json"
    path.parent.mkdir(parents=True, exist_ok=True)
    doc = {"benchmark": name, "settings": {k: portable(v) for k, v in settings.items()}, **run_info(),
           "results": results}
    tmp = path.with_name(path.name + ".part")
    tmp.write_text(json.dumps(doc, indent=1, default=float) + "\n")
    os.replace(tmp, path)
    print(f"\nresult: {path}")
    return path


def load(path: Path | str) -> dict:
    """A result file written by save()."""
    doc = json.loads(Path(path).read_text())
    missing = {"benchmark", "settings", "machine", "software", "results"} - set(doc)
    if missing:
        raise ValueError(f"{path}: not a benchmark result file (missing {sorted(missing)})")
    return doc
