"""Instability detection: a run that goes wrong stops with a message naming the step, the time, the
quantity and the worst particle, a saved state and exit code 1; stats before it stay complete."""
import csv
import re

import pytest

import rankine
from rankine.cli import main

SMALL = {"Configuration.particleRadius": 0.04}


def run_until_error(overrides, steps=200):
    sim = rankine.build("dam_break", {**SMALL, **overrides})
    with pytest.raises(rankine.InstabilityError) as e:
        for _ in range(steps):
            sim.step()
    return sim, str(e.value)


def test_speed_above_the_scene_bound_stops_the_run():
    sim, msg = run_until_error({"Configuration.speedLimit": 0.5})
    assert f"step {sim.step_count}" in msg and "t = " in msg
    assert "above the limit 0.5 m/s" in msg and "worst particle id" in msg
    assert sim.velocities().max() > 0  # the falling column passed 0.5 m/s


def test_default_speed_bound_is_derived_from_the_scene():
    sim = rankine.build("dam_break", SMALL)
    sim.step()
    # free fall over the domain height (1.0 m tank + margins + half again for splashes): ~5.7 m/s, x5
    assert 20 < sim.monitor.speed_limit(sim) < 40


def test_non_converged_solve_for_several_steps_stops_the_run():
    sim, msg = run_until_error({"Configuration.maxIterations": 1, "Configuration.maxError": 1e-4,
                                "Configuration.nonConvergedSteps": 3, "Configuration.densityErrorLimit": 1e9})
    assert sim.step_count == 3 and "hit maxIterations 1" in msg and "in 3 consecutive steps" in msg


def test_density_error_far_beyond_tolerance_stops_the_run():
    sim, msg = run_until_error({"Configuration.maxIterations": 1, "Configuration.nonConvergedSteps": 0,
                                "Configuration.densityErrorLimit": 0.1})
    assert "average density error" in msg and "above the limit 0.1 %" in msg
    assert sim.last_stats["density_error_avg"] <= 0.1        # the step before was within it


def test_blow_up_through_the_cli_saves_the_state_and_exits_1(tmp_path, capsys):
    """WCSPH at a fixed step 5x its acoustic limit explodes; the CLI stops it."""
    from rankine.io import checkpoint

    out = tmp_path / "boom"
    scene = ["dam_break", "-o", str(out), "--until", "1.0", "--quiet", "--no-preview",
             "--set", "Configuration.particleRadius=0.04", "--set", "Configuration.simulationMethod=0",
             "--set", "Configuration.cflMethod=0", "--set", "Configuration.checkpointInterval=0.02"]
    rc = main(["run", *scene, "--set", "Configuration.timeStepSize=0.01"])
    err = capsys.readouterr().err
    assert rc == 1
    assert "simulation failed: step" in err and "worst particle id" in err and "failed_state.vtu" in err
    assert "Traceback" not in err
    assert (out / "failed_state.vtu").exists()
    rows = list(csv.DictReader(open(out / "stats.csv")))
    assert [int(r["step"]) for r in rows] == list(range(1, len(rows) + 1))   # complete up to the failure
    import meshio
    assert len(meshio.read(out / "frames" / "particles_00000.vtu").points) > 0
    # stats.csv holds every step before the failing one; the last good state is the newest checkpoint,
    # from before the failing step, named in the message
    failed = int(re.search(r"simulation failed: step (\d+)", err).group(1))
    assert len(rows) == failed - 1
    meta = checkpoint.newest(out)[2]
    assert meta["step_count"] < failed and f"checkpoint at t = {meta['t']:.6g} s" in err


def test_a_run_stopped_by_a_limit_resumes_from_its_last_good_state_with_the_limit_changed(tmp_path, capsys):
    from rankine.io import checkpoint

    out = tmp_path / "tight"
    scene = ["dam_break", "-o", str(out), "--until", "0.3", "--quiet", "--no-preview",
             "--set", "Configuration.particleRadius=0.04", "--set", "Configuration.checkpointInterval=0.02"]
    assert main(["run", *scene, "--set", "Configuration.speedLimit=1.0"]) == 1
    assert "above the limit 1 m/s" in capsys.readouterr().err
    good = checkpoint.newest(out)[2]
    # the limit does not change the physics: no --force needed, the scene hash is the same
    assert main(["run", *scene, "--set", "Configuration.speedLimit=0", "--resume"]) == 0, capsys.readouterr().err
    rows = list(csv.DictReader(open(out / "stats.csv")))
    assert [int(r["step"]) for r in rows] == list(range(1, len(rows) + 1)) and float(rows[-1]["time"]) >= 0.3 - 1e-9
    assert float(rows[good["step_count"]]["max_speed"]) > 1.0
