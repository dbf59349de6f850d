"""Checkpoints resume exactly: a run of 2N steps equals a run of N steps resumed for N, bit for bit
(every persistent field, time, dt, counters), for each solver, a turbulence model, an animated body
and an emitter with a sink; frames and stats rows are neither lost nor written twice."""
import csv
import json

import meshio
import numpy as np
import pytest

import rankine
from rankine.api import resume, run_to_directory
from rankine.io import checkpoint
from rankine.io.output import truncate_stats

CASES = {
    # fixed dt, DFSPH + the paper's refinement
    "dfsph_rankine_fixed_dt": ("dam_break", {"Configuration.particleRadius": 0.03, "Configuration.cflMethod": 0,
                                             "Configuration.timeStepSize": 0.002,
                                             "Materials.0.vorticityMethod": "rankine"}),
    # IISPH + micropolar, CFL step (dt depends on the state: must also continue exactly)
    "iisph_micropolar_cfl": ("dam_break", {"Configuration.particleRadius": 0.03,
                                           "Configuration.simulationMethod": "iisph",
                                           "Materials.0.vorticityMethod": "micropolar"}),
    # cflMethod 2: dt follows the density solve's iteration count, which the checkpoint must carry
    "dfsph_cfl_iterations": ("dam_break", {"Configuration.particleRadius": 0.03, "Configuration.cflMethod": 2}),
    # an animated body (the stick) with the Rankine refinement
    "animated_body": ("stirring", {"Configuration.particleRadius": 0.04}),
    # an emitter, a sink and removal at the domain: the particle count changes
    "emitter_and_sink": ("tunnel_hemisphere", {"Configuration.particleRadius": 0.035}),
}
STEPS = 30


def final(out):
    path, arrays, meta = checkpoint.newest(out)
    return arrays, meta


def stats_rows(out):
    with open(out / "stats.csv") as f:
        return list(csv.DictReader(f))


def physics_columns(rows):
    """Every column but the timings (ms), which differ between any two runs."""
    return [{k: v for k, v in r.items() if not (k.startswith("ms_") or k.endswith("_ms"))} for r in rows]


def assert_same_state(a, b):
    (xa, ma), (xb, mb) = a, b
    assert set(xa) == set(xb)
    for k in xa:
        assert xa[k].dtype == xb[k].dtype and np.array_equal(xa[k], xb[k]), k
    for k in ("t", "dt", "step_count", "next_id", "n_fluid", "sort_steps", "sources", "monitor", "next_frame"):
        assert ma[k] == mb[k], k


@pytest.mark.parametrize("case", CASES)
def test_resumed_run_equals_the_uninterrupted_one_bit_for_bit(case, tmp_path):
    scene, ov = CASES[case]
    ov = {**ov, "Configuration.dataExportFPS": 100.0}
    whole, halves = tmp_path / "whole", tmp_path / "halves"
    run_to_directory(rankine.load_scene(scene, ov), whole, steps=2 * STEPS, preview=False)
    run_to_directory(rankine.load_scene(scene, ov), halves, steps=STEPS, preview=False)
    first_half = final(halves)
    assert first_half[1]["step_count"] == STEPS
    resume(halves, steps=STEPS, preview=False)
    assert_same_state(final(whole), final(halves))
    assert physics_columns(stats_rows(whole)) == physics_columns(stats_rows(halves))
    assert [int(r["step"]) for r in stats_rows(halves)] == list(range(1, 2 * STEPS + 1))
    frames = sorted(p.name for p in (whole / "frames").iterdir())
    assert frames == sorted(p.name for p in (halves / "frames").iterdir())
    last = [n for n in frames if n.startswith("particles_")][-1]
    a, b = meshio.read(whole / "frames" / last), meshio.read(halves / "frames" / last)
    assert np.array_equal(a.points, b.points)
    assert all(np.array_equal(a.point_data[k], b.point_data[k]) for k in a.point_data)
    if case == "emitter_and_sink":
        assert final(whole)[1]["sources"]["n_emitted"] > 0      # the emitter did emit in this window
    if case == "animated_body":
        assert any(name.startswith("bodies_") for name in frames)


def small_run(tmp_path, **kw):
    ov = {"Configuration.particleRadius": 0.04, "Configuration.checkpointInterval": 0.05}
    return run_to_directory(rankine.load_scene("dam_break", ov), tmp_path, preview=False, **kw)


def test_checkpoints_are_written_on_the_interval_and_at_the_end_and_only_the_newest_kept(tmp_path):
    small_run(tmp_path, until=0.26)
    names = [p.name for p in checkpoint.listing(tmp_path)]
    assert len(names) == 2                                   # checkpointKeep 2 (of 0.05 ... 0.25 and the end)
    arrays, meta = final(tmp_path)
    assert meta["t"] >= 0.26 - 1e-9 and meta["version"] == checkpoint.VERSION
    assert meta["scene_hash"] == json.loads((tmp_path / "run.json").read_text())["scene_hash"]
    older = checkpoint.read(checkpoint.listing(tmp_path)[0])[1]
    assert 0.25 - 1e-9 <= older["t"] < 0.26
    assert not list((tmp_path / "checkpoints").glob("*.tmp"))
    assert json.loads((tmp_path / "run.json").read_text())["status"] == "finished"


def test_a_damaged_newest_checkpoint_is_skipped_for_the_older_one(tmp_path):
    small_run(tmp_path, until=0.12)
    newest, older = checkpoint.listing(tmp_path)[-1], checkpoint.listing(tmp_path)[0]
    newest.write_bytes(newest.read_bytes()[:1000])          # as if the disk had lost its tail
    warnings = []
    path, _, meta = checkpoint.newest(tmp_path, warnings)
    assert path == older and "not a readable checkpoint" in warnings[0]


def test_scene_hash_ignores_end_time_and_limits_but_not_physics():
    base = rankine.load_scene("dam_break").scene
    h = checkpoint.scene_hash(base)
    assert checkpoint.scene_hash(rankine.load_scene("dam_break", {"Configuration.stopAt": 9.0,
                                                                  "Configuration.speedLimit": 3.0}).scene) == h
    assert checkpoint.scene_hash(rankine.load_scene("dam_break", {"Configuration.particleRadius": 0.02}).scene) != h


def test_resume_refuses_another_scenes_checkpoint_unless_forced(tmp_path):
    small_run(tmp_path, until=0.05)
    other = rankine.load_scene("dam_break", {"Configuration.particleRadius": 0.04,
                                             "Materials.0.viscosity": 0.05})
    with pytest.raises(checkpoint.CheckpointError, match="different scene"):
        run_to_directory(other, tmp_path, until=0.1, resume=True, force=False, preview=False)
    sim = run_to_directory(other, tmp_path, until=0.1, resume=True, force=True, preview=False)
    assert sim.t >= 0.1 - 1e-9


def test_truncate_stats_drops_rows_after_the_checkpoint_and_a_torn_last_row(tmp_path):
    (tmp_path / "stats.csv").write_text("step,time\n1,0.1\n2,0.2\n3,0.3\n4,0.")
    truncate_stats(tmp_path, 3)
    assert (tmp_path / "stats.csv").read_text() == "step,time\n1,0.1\n2,0.2\n3,0.3\n"
    truncate_stats(tmp_path, 1)
    assert (tmp_path / "stats.csv").read_text() == "step,time\n1,0.1\n"
