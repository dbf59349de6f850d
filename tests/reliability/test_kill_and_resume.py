"""A run killed at a random moment (SIGKILL: no chance to clean up) or asked to stop (SIGTERM) leaves
every earlier file whole; `rankine resume` then finishes it with the same final state, frames and
stats rows as a run that was never interrupted. Output directories are protected (--force)."""
import csv
import random
import signal
import subprocess
import sys
import time
from functools import cache
from pathlib import Path

import meshio
import numpy as np
import pytest

from rankine.io import checkpoint

ARGS = ["dam_break", "--until", "0.6", "--quiet", "--no-preview", "--threads", "2",
        "--set", "Configuration.particleRadius=0.03", "--set", "Configuration.checkpointInterval=0.05",
        "--set", "Configuration.dataExportFPS=50"]


def rankine(*args, **kw):
    return subprocess.run([sys.executable, "-m", "rankine.cli", *args], capture_output=True, text=True, **kw)


def start(out: Path):
    return subprocess.Popen([sys.executable, "-m", "rankine.cli", "run", ARGS[0], "-o", str(out), *ARGS[1:]],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def wait_for_checkpoint(proc, out: Path, timeout=120):
    """Until the run has checkpointed after its first step (the one at t = 0 is written before it)."""
    t0 = time.time()
    while not [p for p in checkpoint.listing(out) if not p.name.endswith("_000000000.npz")]:
        assert proc.poll() is None, proc.communicate()
        assert time.time() - t0 < timeout
        time.sleep(0.05)


@cache
def reference(root: Path) -> Path:
    out = root / "reference"
    r = rankine("run", ARGS[0], "-o", str(out), *ARGS[1:])
    assert r.returncode == 0, r.stderr
    return out


@pytest.fixture(scope="module")
def ref(tmp_path_factory):
    return reference(tmp_path_factory.mktemp("ref"))


def rows(out):
    with open(out / "stats.csv") as f:
        return list(csv.DictReader(f))


def same_as_reference(out, ref):
    _, a, ma = checkpoint.newest(out)
    _, b, mb = checkpoint.newest(ref)
    assert ma["step_count"] == mb["step_count"] and ma["t"] == mb["t"]
    assert all(np.array_equal(a[k], b[k]) for k in b)
    ra, rb = rows(out), rows(ref)
    assert [int(r["step"]) for r in ra] == list(range(1, len(rb) + 1))      # no step missing or twice
    assert [(r["time"], r["dt"], r["pressure_iterations"]) for r in ra] == \
        [(r["time"], r["dt"], r["pressure_iterations"]) for r in rb]
    fa = sorted(p.name for p in (out / "frames").iterdir())
    assert fa == sorted(p.name for p in (ref / "frames").iterdir())
    last = fa[-1]
    assert np.array_equal(meshio.read(out / "frames" / last).points, meshio.read(ref / "frames" / last).points)


def test_twenty_sigkills_at_random_moments_and_inside_checkpoint_writes(tmp_path, ref):
    """One run killed 20 times (SIGKILL: no chance to clean up), resumed after each kill, with a
    checkpoint after every step so that kills land inside checkpoint writes: every other kill waits
    for a checkpoint's temporary file to appear and kills at once, the others at a random moment of
    the stepping. After every kill, every checkpoint under its final name verifies (checksum) and
    the stats rows are whole and consecutive; the run resumed to its end equals the uninterrupted one."""
    out = tmp_path / "run"
    rng = random.Random(29)
    every_step = ["--set", "Configuration.checkpointInterval=0.001"]

    def newest_step():
        return max((int(p.name[len("checkpoint_"):-len(".npz")]) for p in checkpoint.listing(out)), default=-1)

    inside = 0
    for kill in range(20):
        cmd = (["run", ARGS[0], "-o", str(out), *ARGS[1:], *every_step] if kill == 0 else
               ["resume", str(out), "--quiet", "--no-preview", "--threads", "2"])
        before = newest_step()
        proc = subprocess.Popen([sys.executable, "-m", "rankine.cli", *cmd], stdout=subprocess.DEVNULL,
                                stderr=subprocess.PIPE, text=True)
        while newest_step() <= before + 1:                  # stepping (a checkpoint after its first step)
            assert proc.poll() is None, proc.communicate()
            time.sleep(0.005)
        if kill % 2 == 0:
            deadline = time.monotonic() + 5.0
            while time.monotonic() < deadline and not list((out / "checkpoints").glob("*.tmp")):
                pass
        else:
            time.sleep(rng.uniform(0.0, 0.2))
        proc.send_signal(signal.SIGKILL)
        proc.wait()
        inside += bool(list((out / "checkpoints").glob("*.tmp")))     # died inside a checkpoint write
        for p in checkpoint.listing(out):
            checkpoint.read(p)                              # whole and verified, or absent
        killed = rows(out)
        assert [int(r["step"]) for r in killed] == list(range(1, len(killed) + 1))
        assert len(killed) < len(rows(ref))                 # still unfinished: the next kill is mid-run too
    assert inside >= 3, f"only {inside} of 20 kills landed inside a checkpoint write"
    r = rankine("resume", str(out), "--quiet", "--no-preview", "--threads", "2")
    assert r.returncode == 0, r.stderr
    assert "Traceback" not in r.stderr
    same_as_reference(out, ref)


def test_sigterm_stops_after_a_step_with_a_checkpoint(tmp_path, ref):
    out = tmp_path / "run"
    proc = start(out)
    wait_for_checkpoint(proc, out)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130 and "SIGTERM" in err and f"rankine resume {out}" in err and "Traceback" not in err
    meta = checkpoint.newest(out)[2]
    assert meta["step_count"] == int(rows(out)[-1]["step"])     # checkpointed at the step it stopped after
    r = rankine("resume", str(out), "--quiet", "--no-preview", "--threads", "2")
    assert r.returncode == 0, r.stderr
    same_as_reference(out, ref)


def test_output_directory_of_another_scene_needs_force(tmp_path, ref):
    other = ["--set", "Materials.0.viscosity=0.05"]
    r = rankine("run", ARGS[0], "-o", str(ref), *ARGS[1:], *other, "--steps", "1")
    assert r.returncode == 2 and "different scene" in r.stderr and "--force" in r.stderr
    r = rankine("run", ARGS[0], "-o", str(ref), *ARGS[1:], *other, "--resume")
    assert r.returncode == 2 and "different scene" in r.stderr
    copy = tmp_path / "copy"
    r = rankine("run", ARGS[0], "-o", str(copy), *ARGS[1:3], "--set", "Configuration.particleRadius=0.03", "--steps",
                "2")
    assert r.returncode == 0
    r = rankine("run", ARGS[0], "-o", str(copy), *ARGS[1:3], "--set", "Configuration.particleRadius=0.04",
                "--steps", "2", "--force")
    assert r.returncode == 0 and not list((copy / "frames").glob("particles_0000[2-9]*"))
    assert rows(copy)[-1]["step"] == "2" and len(rows(copy)) == 2       # the old run's rows are gone
    r = rankine("resume", str(tmp_path / "nothing"))
    assert r.returncode == 2 and "run.json" in r.stderr


def test_finished_run_of_the_same_scene_is_simply_rerun(tmp_path):
    out = tmp_path / "run"
    cmd = ["run", "dam_break", "-o", str(out), "--steps", "3", "--quiet", "--no-preview",
           "--set", "Configuration.particleRadius=0.04"]
    assert rankine(*cmd).returncode == 0
    r = rankine(*cmd)
    assert r.returncode == 0 and len(rows(out)) == 3


def test_a_run_with_dynamic_bodies_killed_and_resumed_ends_with_the_same_bodies(tmp_path, data_dir):
    """SIGKILL during a run of SPlisHSPlasH's DamBreakWithObjects (three dynamic bodies, MuJoCo): the resumed run
    writes the same bodies.csv, bit for bit, as one that was never interrupted (MuJoCo's state is in the
    checkpoints)."""
    scene = str(data_dir / "scenes" / "DamBreakWithObjects.json")
    args = ["--until", "1.0", "--quiet", "--no-preview", "--threads", "2", "--set",
            "Configuration.particleRadius=0.05", "--set", "Configuration.checkpointInterval=0.05", "--set",
            "Configuration.dataExportFPS=50"]
    r = rankine("run", scene, "-o", str(tmp_path / "ref"), *args)
    assert r.returncode == 0, r.stderr
    out = tmp_path / "killed"
    proc = subprocess.Popen([sys.executable, "-m", "rankine.cli", "run", scene, "-o", str(out), *args],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    wait_for_checkpoint(proc, out)
    time.sleep(random.Random(7).uniform(0.3, 1.0))
    assert proc.poll() is None, "the run ended before the kill"
    proc.send_signal(signal.SIGKILL)
    proc.communicate()
    r = rankine("resume", str(out), "--quiet", "--no-preview", "--threads", "2")
    assert r.returncode == 0, r.stderr
    assert (out / "bodies.csv").read_text() == (tmp_path / "ref" / "bodies.csv").read_text()
    body1 = [row for row in csv.DictReader(open(out / "bodies.csv")) if row["body"] == "1"]
    assert float(body1[-1]["y"]) < float(body1[0]["y"]) - 0.5          # the sphere fell into the water
