"""The benchmarks' one entry point and the result files it writes (no benchmark is run: they are long)."""
from __future__ import annotations

import csv
import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "benchmarks"))
import record  # noqa: E402


def _bench(*args):
    return subprocess.run([sys.executable, "-m", "benchmarks", *args], cwd=ROOT, capture_output=True, text=True,
                          timeout=120)


def test_entry_point_lists_every_benchmark_and_refuses_an_unknown_one():
    r = _bench()
    assert r.returncode == 0
    for name in ("vs-splishsplash", "turbulence", "scenes", "soak", "compat", "bodies", "still-water", "gpu", "plot"):
        assert f"python -m benchmarks {name}" in r.stdout
    bad = _bench("nope")
    assert bad.returncode == 2 and "unknown benchmark 'nope'" in bad.stderr


@pytest.mark.parametrize("name", ["vs-splishsplash", "turbulence", "scenes", "soak", "compat", "bodies", "still-water",
                                  "gpu", "plot"])
def test_every_benchmark_answers_help_under_its_entry_point_name(name):
    r = _bench(name, "--help")
    assert r.returncode == 0, r.stderr
    assert r.stdout.startswith(f"usage: python -m benchmarks {name}")


def test_result_file_carries_machine_software_and_settings(tmp_path):
    settings = {"radius": 0.01, "steps": 3, "inside": str(ROOT / "docs" / "x.md"), "outside": "/elsewhere/run/y.csv"}
    path = record.save("example", settings, {"ms": 1.5}, tmp_path / "example.json")
    doc = record.load(path)
    assert doc["benchmark"] == "example"
    assert doc["settings"] == {"radius": 0.01, "steps": 3, "inside": "docs/x.md",      # no machine's directories
                               "outside": "<outside the repository>/y.csv"}
    assert doc["results"] == {"ms": 1.5}
    m, s = doc["machine"], doc["software"]
    assert m["cores_usable"] >= 1 and m["cores_total"] >= m["cores_usable"]
    assert m["cpu"] and m["date"][:2] == "20" and isinstance(m["keep_awake"], bool)
    assert len(s["commit"].split("+")[0]) in (40, 7) or s["commit"] == "unknown"
    import numpy
    import rankine
    assert s["rankine"] == rankine.__version__ and s["numpy"] == numpy.__version__
    assert not list(tmp_path.glob("*.part"))                    # written atomically
    (tmp_path / "bad.json").write_text(json.dumps({"results": 1}))
    with pytest.raises(ValueError, match="not a benchmark result file"):
        record.load(tmp_path / "bad.json")


def test_plot_draws_from_result_files_alone(tmp_path):
    for model, scale in (("none", 1.0), ("rankine", 1.2)):
        with open(tmp_path / f"turbulence_dam_break_30k_1s_{model}.csv", "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=["time", "kinetic_energy", "enstrophy", "added_energy", "step_ms"])
            w.writeheader()
            for k in range(5):
                w.writerow({"time": 0.1 * k, "kinetic_energy": scale * k, "enstrophy": scale * k * k,
                            "added_energy": 0.0, "step_ms": 1.0})
    r = _bench("plot", "--results", str(tmp_path))
    assert r.returncode == 0, r.stderr
    png = tmp_path / "turbulence_dam_break_30k_1s.png"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 10_000
